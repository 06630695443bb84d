//! The urban cycle (Sec. V-A, Figs. 15–19) and the strategies compared on it.
//!
//! The paper's "about 50 %" (Sec. V-D) is its eq. 16: energy into the battery over the kinetic
//! energy lost in the decelerations. Our own measure, the share of the wheel braking energy, has a
//! smaller denominator (it leaves out what drag and rolling resistance take while braking), so
//! every row that holds a recovery against the paper's figure gives eq. 16 beside it.

#![allow(clippy::wildcard_imports)]

use super::*;

pub(super) fn urban_cycle(out: &mut Out, quick: bool) -> Result<(), BenchError> {
    let p = PlantParams::paper_vehicle();
    let scn =
        scenario("ECE-15, SOC 0.9, paper strategy", p.clone(), Profile::Cycle(Cycle::ece15()), None, Strategy::Paper);
    let r = simulate(&scn, Strategy::Paper, |_| {})?;
    let d = decomposition(out, &scn, &r)?;
    headline(out, &scn, &r, &d);
    // SOC rises in each deceleration (paper Fig. 19).
    let t = col(&r, Column::TS);
    let soc = col(&r, Column::Soc);
    let mut rises = 0;
    for (a, b) in DECELERATIONS {
        let at = |x: f64| t.iter().position(|&tt| tt >= x).map_or(f64::NAN, |i| soc[i]);
        if at(b) > at(a) {
            rises += 1;
        }
    }
    out.row("fig19.soc_rises", "decelerations of ECE-15 in which SOC rises (SOC 0.9, paper strategy)")
        .paper("\"in stages of decelerating, the SOC curve rises slightly\" (Sec. V-F); ECE-15 has four")
        .ours(f64::from(rises), "count")
        .agreement(Agreement::trend(rises == 4))
        .on(&[&r])
        .why("SOC at the start and end of each deceleration")
        .check("4, one per deceleration", Check::Near { target: 4.0, tol: 0.5 });
    let speed = col(&r, Column::SpeedKph);
    out.figures.push(Figure {
        name: "fig15_speed".into(),
        svg: chart(
            "Paper Fig. 15: ECE-15 speed, trace and driven (SOC 0.9, paper strategy)",
            "time (s)",
            "speed (km/h)",
            &t,
            &[
                Series { label: "trace (regulation table)", y: col(&r, Column::RefSpeedKph), color: "#aaa" },
                Series { label: "driven", y: speed, color: "#1f77b4" },
            ],
        ),
    });
    fig16_claims(out, &scn, &r)?;
    // Cut at standstill: there the brake hold, not braking, sets the forces.
    let (fd, ffr, ff, reg) = (
        col_moving(&r, Column::DemandForceN),
        col_moving(&r, Column::FrictionForceRearN),
        col_moving(&r, Column::FrictionForceFrontN),
        col_moving(&r, Column::RegenForceN),
    );
    out.figures.push(Figure {
        name: "fig16_force_distribution".into(),
        svg: chart(
            "Paper Fig. 16: braking force distribution over ECE-15 (SOC 0.9, paper strategy)",
            "time (s)",
            "braking force at the wheels (N, magnitude)",
            &t,
            &[
                Series { label: "(a) demand", y: fd, color: "#000" },
                Series { label: "(b) rear friction", y: ffr, color: "#ff7f0e" },
                Series { label: "(c) front friction", y: ff, color: "#d62728" },
                Series { label: "(d) regen", y: reg, color: "#2ca02c" },
            ],
        ),
    });
    // Fig. 17: cumulative energies, the paper's measure's two terms and ours.
    {
        let (cum_b, cum_c) = cumulative_energy_kj(&r);
        let cum_k = cumulative_kinetic_drop_kj(&r, scn.plant.vehicle.mass_kg);
        out.figures.push(Figure {
            name: "fig17_energy_recovery".into(),
            svg: chart(
                "Paper Fig. 17: cumulative energies over ECE-15 (SOC 0.9, paper strategy)",
                "time (s)",
                "cumulative energy (kJ, all positive)",
                &t,
                &[
                    Series { label: "kinetic energy lost (eq. 17, eq. 16's denominator)", y: cum_k, color: "#000" },
                    Series { label: "wheel braking (friction + motor, our denominator)", y: cum_b, color: "#d62728" },
                    Series { label: "into the pack while charging (terminal V·I)", y: cum_c, color: "#2ca02c" },
                ],
            ),
        });
    }
    out.figures.push(Figure {
        name: "fig18_dc_bus_current".into(),
        svg: chart(
            "Paper Fig. 18: pack (DC-bus) current over ECE-15 (SOC 0.9, paper strategy)",
            "time (s)",
            "pack current (A), + discharging, − charging",
            &t,
            &[Series { label: "pack current", y: col(&r, Column::PackCurrentA), color: "#8c564b" }],
        ),
    });
    out.figures.push(Figure {
        name: "fig19_soc".into(),
        svg: chart(
            "Paper Fig. 19: SOC over ECE-15 (from 0.9, paper strategy)",
            "time (s)",
            "SOC (0–1)",
            &t,
            &[Series { label: "SOC", y: soc, color: "#9467bd" }],
        ),
    });

    report_soc(out, &scn, &t)?;

    // Comparison of strategies: the paper has no baselines, so these rows check our model.
    let cycles: Vec<(&str, Cycle, f64)> = if quick {
        vec![("ECE-15", Cycle::ece15(), 0.7)]
    } else {
        // NEDC from the paper's SOC 0.9: from 0.7 the 1.2 kWh pack empties before the EUDC.
        vec![("ECE-15", Cycle::ece15(), 0.7), ("NEDC", Cycle::nedc(), 0.9)]
    };
    for (cname, cycle, soc0) in cycles {
        compare_strategies(out, &p, cname, cycle, soc0)?;
    }
    top_speed(out, &p)?;
    mc_pm8(out, &r, &d);
    Ok(())
}

/// The motor the paper's simulation used, ADVISOR's MC_PM8 efficiency map, read as ADVISOR and the
/// paper's Simulink model read it: at each 10 ms row of a run, the power at the DC bus is the
/// motor's braking power less the map's loss at that torque and speed. The runs are the plant's
/// (its circuit's losses shaped the currents the controller asked for); the map, scaled onto the
/// paper's motor by our choice ([`plant::loss_map::MapScaling::paper_vehicle`]), replaces only
/// their loss. The plant cannot step with the map (plant::loss_map says why).
fn mc_pm8(out: &mut Out, stock: &Sim, d: &Decomposition) {
    let p = PlantParams::paper_vehicle();
    let scaling = plant::loss_map::MapScaling::paper_vehicle();
    let map = plant::loss_map::LossMap::mc_pm8(scaling);
    let table = plant::loss_map::EfficiencyTable::mc_pm8();
    // Second method: the efficiency, not the loss, interpolated (bilinear on the same grid), and
    // generating efficiency 2 − 1/η. Written here from the data file, not through LossMap.
    let rpm: Vec<f64> = table.speed_rpm.iter().map(|n| n * scaling.speed_scale).collect();
    let nm: Vec<f64> = table.torque_lbf_in.iter().map(|x| x * 4.448 / 3.281 / 12.0 * scaling.torque_scale).collect();
    let eta = |t_nm: f64, w_radps: f64| {
        let n = w_radps * 30.0 / std::f64::consts::PI;
        let (ri, rw) = plant::battery::locate(&rpm, n);
        let (ci, cw) = plant::battery::locate(&nm, t_nm.abs().clamp(nm[0], nm[nm.len() - 1]));
        let e = |r: usize| table.efficiency[r][ci] + (table.efficiency[r][ci + 1] - table.efficiency[r][ci]) * cw;
        e(ri) + (e(ri + 1) - e(ri)) * rw
    };
    // Braking work at the motor, bus energy by the map (two ways) and by the plant's circuit (the
    // terminal energy into the pack while charging), J.
    let energies = |r: &Sim| {
        let (mut mech, mut by_loss, mut by_eta, mut circuit) = (0.0, 0.0, 0.0, 0.0);
        for i in 0..r.table.len() {
            let (f, v) = (col_i(r, Column::RegenForceN, i), col_i(r, Column::SpeedKph, i) / 3.6);
            circuit += (-col_i(r, Column::PackCurrentA, i)).max(0.0) * col_i(r, Column::PackVoltageV, i) * 0.01;
            if f > 0.0 && v > 0.0 {
                let w = f * v;
                let omega_m = v / p.vehicle.wheel_radius_m * p.motor.gear_ratio;
                let t_m = f * p.vehicle.wheel_radius_m / p.motor.gear_ratio;
                mech += w * 0.01;
                by_loss += (w - map.loss_w(t_m, omega_m)).max(0.0) * 0.01;
                // Where the map's loss is below a full T² fade (the first column), the efficiency
                // read at the first column is the nearer reading; both are ADVISOR's numbers.
                by_eta += (w * (2.0 - 1.0 / eta(t_m, omega_m))).max(0.0) * 0.01;
            }
        }
        (mech, by_loss, by_eta, circuit)
    };
    let scale = format!("torque × {:.2}, speed × {:.3}", scaling.torque_scale, scaling.speed_scale);
    for (id, what, r, papers_case) in [
        ("mc_pm8.ece15", "ECE-15 from SOC 0.9, paper strategy", stock, true),
        ("mc_pm8.ece15.ratio_one_soc0.7", "ECE-15 from SOC 0.7, ratio forced to 1", &d.route_run, false),
    ] {
        let ke = metric(r, Metric::EnergyKineticDropJ);
        let (mech, by_loss, by_eta, circuit) = energies(r);
        let pct = |e: f64| 100.0 * e / ke;
        out.row(
            format!("{id}.eq16_bus"),
            format!("eq. 16 at the DC bus, {what}, the machine losing what ADVISOR's MC_PM8 map (the paper's motor model) says at the run's torque and speed"),
        )
        .paper(if papers_case { "about 50 % (Sec. V-D, with this map)" } else { "- (its about 50 % is for its strategy from SOC 0.9)" })
        .ours(pct(by_loss), "%")
        .agreement(if papers_case { Agreement::value((pct(by_loss) - 50.0).abs() <= 5.0) } else { Agreement::SelfCheck })
        .on(&[r])
        .why(format!(
            "energy the map puts on the bus over the kinetic energy lost; the same run with the plant's circuit losses puts {:.1} % there (terminal energy). The map turns {:.1} % of the motor's braking work into bus energy, the circuit {:.1} %{}. Scaled {scale}, our choice; read quasi-statically, so the currents are the circuit's",
            pct(circuit),
            100.0 * by_loss / mech,
            100.0 * circuit / mech,
            if papers_case {
                ": at this light braking the scaled map sits in its first torque columns, where MC_PM8's efficiency is 0.2–0.7"
            } else {
                ""
            }
        ))
        .check(
            format!("within 3 % of the same sum with the map's efficiency, not its loss, interpolated (T·ω·(2 − 1/η) at each row: {:.2} %)", pct(by_eta)),
            Check::near_rel(pct(by_eta), 0.03),
        );
    }
}

/// The headline: the paper's eq. 16 and our own measure over the same run.
fn headline(out: &mut Out, scn: &Scenario, r: &Sim, d: &Decomposition) {
    let eq16 = eq16_pct(r);
    let wheel = wheel_pct(r);
    // Second method: the body's kinetic-energy drops summed from the 10 ms speed samples.
    let ke_table = cumulative_kinetic_drop_kj(r, scn.plant.vehicle.mass_kg).last().copied().unwrap_or(f64::NAN) * 1e3;
    let eq16_table = 100.0 * metric(r, Metric::EnergyRegenJ) / ke_table;
    out.row(
        "eq16.regen_over_kinetic",
        "paper eq. 16: energy into the pack (eq. 18) over the kinetic energy lost (eq. 17), ECE-15 from SOC 0.9, paper strategy",
    )
    .paper("about 50 % (Sec. V-D, Fig. 17)")
    .ours(eq16, "%")
    .agreement(Agreement::Differs)
    .on(&[r])
    .why(format!(
        "{:.1} points below the paper's figure, by the paper's own measure (ours, over the wheel braking energy, is {wheel:.1} %: row fig17.recovered_fraction). Measured one change at a time (decompose.ece15.*, all by eq. 16): the regen ratio is the lever — forced to 1 it gives {:.1} %; the high SOC is the other — from SOC 0.8 or below the same strategy gives {:.1} %, since above 0.8 the SOC input enters the report's narrow H bell (0.85 ± 0.02) and the ratio falls; both together, ratio 1 from SOC 0.7, give {:.1} % with every verdict passing, the paper's figure. Lifting the BMS charge limit is no lever (it lets the cells exceed their maximum voltage), and without copper and converter losses the share falls ({:.1} %)",
        50.0 - eq16,
        d.ratio_one.eq16,
        d.soc_08.eq16,
        d.route.eq16,
        d.lossless.eq16
    ))
    .check(
        format!("within 2 % of E_bat over the kinetic-energy drops summed from the 10 ms speed samples ({eq16_table:.2} %)"),
        Check::near_rel(eq16_table, 0.02),
    );
    out.row("fig17.recovered_fraction", "our measure: energy into the pack over the wheel braking energy (friction plus motor), ECE-15 from SOC 0.9, paper strategy")
        .paper("(none: the paper's about 50 % is eq. 16, row eq16.regen_over_kinetic)")
        .ours(wheel, "%")
        .agreement(Agreement::SelfCheck)
        .on(&[r])
        .why(format!(
            "{:.1} points above eq. 16's {eq16:.1} % over the same run: the wheel braking energy ({:.1} kJ) leaves out what drag and rolling resistance took during the decelerations, which the kinetic energy lost ({:.1} kJ) holds",
            wheel - eq16,
            metric(r, Metric::EnergyBrakingJ) / 1e3,
            metric(r, Metric::EnergyKineticDropJ) / 1e3
        ))
        .check(
            format!("at least 5 points below the ratio-1 run's {:.1} % of wheel braking energy (the regen ratio binds)", d.ratio_one.wheel),
            Check::at_most(d.ratio_one.wheel - 5.0),
        );
}

/// Report SOC plot: regen + friction vs friction only, ≈ 200 s from SOC 0.700.
fn report_soc(out: &mut Out, scn: &Scenario, t: &[f64]) -> Result<(), BenchError> {
    let mut runs = Vec::new();
    let mut soc_series = Vec::new();
    for (s, label, color) in
        [(Strategy::Paper, "regen + friction", "#2ca02c"), (Strategy::FrictionOnly, "friction only", "#d62728")]
    {
        let r = simulate(scn, s, |x| {
            x.plant.battery.initial_soc = 0.7;
            x.name = format!("ECE-15, SOC 0.7, {}", s.name());
        })?;
        soc_series.push(Series { label, y: col(&r, Column::Soc), color });
        runs.push(r);
    }
    out.figures.push(Figure {
        name: "report_soc_regen_vs_friction".into(),
        svg: chart(
            "Report: SOC over ECE-15 from 0.700, with and without regen",
            "time (s)",
            "SOC (0–1)",
            t,
            &soc_series,
        ),
    });
    let checks: Vec<f64> = runs.iter().map(|r| soc_by_charge(&scn.plant, 0.7, r)).collect();
    out.row("report.soc.regen", "SOC after ECE-15 (195 s) from 0.700, regen + friction")
        .paper("0.692 (report, SOC plot)")
        .ours(metric(&runs[0], Metric::SocEnd), "-")
        .agreement(Agreement::Differs)
        .on(&[&runs[0]])
        .why("the report's vehicle and pack are not given (its SOC falls 0.008 where ours falls 0.098 with the paper's 1.2 kWh pack)")
        .check(
            format!("within 0.002 of 0.7 less the charge integrated from the 10 ms pack current ({:.4})", checks[0]),
            Check::Near { target: checks[0], tol: 0.002 },
        );
    out.row("report.soc.friction_only", "SOC after ECE-15 from 0.700, friction only")
        .paper("0.681 (report, SOC plot)")
        .ours(metric(&runs[1], Metric::SocEnd), "-")
        .agreement(Agreement::Differs)
        .on(&[&runs[1]])
        .why("as above")
        .check(
            format!("within 0.002 of the charge integrated from the 10 ms pack current ({:.4})", checks[1]),
            Check::Near { target: checks[1], tol: 0.002 },
        );
    let gain = metric(&runs[0], Metric::SocEnd) - metric(&runs[1], Metric::SocEnd);
    out.row("report.soc.difference", "SOC gained by regen over ECE-15 from 0.700")
        .paper("regen ends higher: 0.692 against 0.681 (+0.011)")
        .ours(gain, "-")
        .agreement(Agreement::trend(gain > 0.0))
        .on(&[&runs[0], &runs[1]])
        .why("the sign agrees; the size (0.015 against 0.011) follows from our pack (1.2 kWh), which the report does not give")
        .check("positive", Check::Sign { positive: true });
    Ok(())
}

/// The four strategies on one cycle from `soc0`: shares of wheel braking energy (eq. 16 beside
/// for the paper's) and the range gain of regen.
fn compare_strategies(out: &mut Out, p: &PlantParams, cname: &str, cycle: Cycle, soc0: f64) -> Result<(), BenchError> {
    let key = cname.to_lowercase();
    let base = scenario(cname, p.clone(), Profile::Cycle(cycle), None, Strategy::Paper);
    let mut runs = Vec::new();
    for s in Strategy::ALL {
        let r = simulate(&base, s, |x| {
            x.plant.battery.initial_soc = soc0;
            x.name = format!("{cname}, SOC {soc0}, {}", s.name());
        })?;
        runs.push((s, r));
    }
    let find = |s: Strategy| runs.iter().find(|x| x.0 == s).map(|x| &x.1);
    let (Some(paper), Some(fo)) = (find(Strategy::Paper), find(Strategy::FrictionOnly)) else {
        return Ok(());
    };
    // Only the part of the cycle that both runs drive as traced means the same distance.
    let n = traced_rows(paper).min(traced_rows(fo));
    let dist_km = distance_km(paper, n);
    let whole = n == paper.table.len().min(fo.table.len());
    let trace_note = if whole {
        "both follow the whole trace".to_string()
    } else {
        // Where the paper strategy's run falls more than 3 km/h behind: what the trace asks, and
        // what the pack and the motor have left there.
        let k = traced_rows(paper).min(paper.table.len().saturating_sub(2));
        let ref_kph = col_i(paper, Column::RefSpeedKph, k);
        let ref_accel = (col_i(paper, Column::RefSpeedKph, k + 1) - ref_kph) / 3.6 / 0.01;
        let m = &p.motor;
        let emf = m.ke_vs_per_rad * m.gear_ratio * col_i(paper, Column::SpeedKph, k) / 3.6 / p.vehicle.wheel_radius_m;
        format!(
            "of the cycle's {:.2} km the paper strategy's run follows the trace for {:.2}, the friction-only run for {:.2}; where the first falls behind, the trace asks for {ref_kph:.0} km/h rising at {ref_accel:.2} m/s², the pack (SOC {:.2}) is at {:.0} V against the inverter's {:.0} V floor and the motor's EMF is {emf:.0} V",
            cycle_km(&base),
            distance_km(paper, traced_rows(paper)),
            distance_km(fo, traced_rows(fo)),
            col_i(paper, Column::Soc, k),
            col_i(paper, Column::PackVoltageV, k),
            m.min_voltage_v
        )
    };
    for (s, r) in &runs {
        let (check_text, check) = table_share_check(r, 100.0);
        let mut why = format!(
            "regen {:.1} kJ, friction {:.1} kJ, SOC {soc0} → {:.3}; {trace_note}",
            metric(r, Metric::EnergyRegenJ) / 1e3,
            metric(r, Metric::EnergyFrictionJ) / 1e3,
            metric(r, Metric::SocEnd)
        );
        if *s == Strategy::Paper {
            why = format!(
                "by eq. 16 {:.1} % (the paper's measure; its about 50 % is for ECE-15 from SOC 0.9, row eq16.regen_over_kinetic); {why}",
                eq16_pct(r)
            );
        }
        out.row(
            format!("compare.{key}.{}.recovery", s.name()),
            format!("{cname} from SOC {soc0}, {}: energy into the pack over the wheel braking energy", s.name()),
        )
        .paper("(the paper compares no strategies)")
        .ours(wheel_pct(r), "%")
        .agreement(Agreement::SelfCheck)
        .on(&[r])
        .why(why)
        .check(check_text, check);
    }
    // Range follows the chemical energy drawn per km, which is what SOC counts; the terminal
    // energy (the 10 ms V·I) is the second method, apart from it by the pack's I²R.
    let gain = 100.0 * (soc_used(fo, n) / soc_used(paper, n).max(1e-9) - 1.0);
    let gain_terminal = 100.0 * (pack_energy_out_j(fo, n) / pack_energy_out_j(paper, n).max(1.0) - 1.0);
    out.row(
        format!("compare.{key}.range_gain"),
        format!("{cname} from SOC {soc0}: range gain of the paper's strategy over friction only, from the SOC used per km where both follow the trace"),
    )
    .paper("regen \"can prolong the driving distance\" (abstract); its \"up to 15 %\" is a citation in the introduction, not a result")
    .ours(gain, "%")
    .agreement(Agreement::trend(gain > 0.0))
    .on(&[paper, fo])
    .why(format!("SOC used over the first {dist_km:.2} km, which both runs follow, friction only over paper strategy, minus 1; {trace_note}"))
    .check(
        format!("within 2.5 points of the same gain from the terminal energy (10 ms V·I) over that stretch ({gain_terminal:.2} %; the pack's I²R separates them)"),
        Check::Near { target: gain_terminal, tol: 2.5 },
    );
    Ok(())
}

fn cycle_km(scn: &Scenario) -> f64 {
    match &scn.profile {
        Profile::Cycle(c) => c.distance_m() / 1e3,
        _ => f64::NAN,
    }
}

/// Rows from the start while the run follows its trace (within 3 km/h).
fn traced_rows(r: &Sim) -> usize {
    let (v, v_ref) = (col(r, Column::SpeedKph), col(r, Column::RefSpeedKph));
    v.iter().zip(&v_ref).position(|(a, b)| (a - b).abs() > 3.0).unwrap_or(v.len())
}

fn distance_km(r: &Sim, n: usize) -> f64 {
    (0..n).map(|i| col_i(r, Column::SpeedKph, i) / 3.6 * 0.01).sum::<f64>() / 1e3
}

/// Terminal energy out of the pack over the first `n` rows (charging counts negative).
fn pack_energy_out_j(r: &Sim, n: usize) -> f64 {
    (0..n).map(|i| col_i(r, Column::PackVoltageV, i) * col_i(r, Column::PackCurrentA, i) * 0.01).sum()
}

fn soc_used(r: &Sim, n: usize) -> f64 {
    let soc = col(r, Column::Soc);
    soc.first().copied().unwrap_or(f64::NAN) - soc.get(n.saturating_sub(1)).copied().unwrap_or(f64::NAN)
}

/// Where the EUDC (and so the NEDC) leaves the paper's vehicle behind: the motor (K_e 0.868,
/// gear 1, no field weakening) cannot motor once its EMF approaches the voltage the sagging pack
/// can put across it, whatever the SOC. Measured on the EUDC alone from SOC 0.9, so that an
/// empty pack is not the reason.
fn top_speed(out: &mut Out, p: &PlantParams) -> Result<(), BenchError> {
    let scn =
        scenario("EUDC, SOC 0.9, paper strategy", p.clone(), Profile::Cycle(Cycle::eudc()), None, Strategy::Paper);
    let r = simulate(&scn, Strategy::Paper, |_| {})?;
    let (speed, soc) = (col(&r, Column::SpeedKph), col(&r, Column::Soc));
    let trace_max = col(&r, Column::RefSpeedKph).into_iter().fold(0.0, f64::max);
    let Some((i_max, v_max)) = speed.iter().copied().enumerate().max_by(|a, b| a.1.total_cmp(&b.1)) else {
        return Ok(());
    };
    let mut bp = scn.plant.battery.clone();
    bp.initial_soc = soc[i_max];
    let pack = plant::battery::Battery::new(&bp).electrics();
    let (vp, mp) = (&scn.plant.vehicle, &scn.plant.motor);
    // Quasi-static, from the parameters alone: at full duty the pack is in series with the
    // windings, so the winding current is (V_oc − E) / (2R + R_c + R_d) — the terminal sags by
    // R_d·i under it — within the torque, current and power limits and the power the pack can
    // give above the undervoltage floor, against rolling, drag and iron loss.
    let r_tot = 2.0 * mp.phase_resistance_ohm + mp.converter_resistance_ohm;
    let v_floor = mp.min_voltage_v.max(0.5 * pack.ocv_v);
    let p_avail = (v_floor * (pack.ocv_v - v_floor) / pack.r_discharge_ohm).max(0.0);
    let surplus = |v: f64| {
        let w = v / vp.wheel_radius_m * mp.gear_ratio;
        let emf = mp.ke_vs_per_rad * w;
        let limit = mp.max_torque_nm.min(mp.ke_vs_per_rad * mp.max_current_a).min(mp.max_power_w / w.max(1e-6));
        // (E + R·i)·i ≤ p_avail.
        let i_power = (-emf + (emf * emf + 4.0 * r_tot * p_avail).sqrt()) / (2.0 * r_tot);
        let i_voltage = ((pack.ocv_v - emf) / (r_tot + pack.r_discharge_ohm)).max(0.0);
        let i = i_voltage.min(limit / mp.ke_vs_per_rad).min(i_power);
        let drive_n = mp.ke_vs_per_rad * i * mp.gear_ratio / vp.wheel_radius_m;
        let road_n = vp.rolling_coefficient * vp.mass_kg * vp.gravity_mps2
            + 0.5 * vp.air_density_kgpm3 * vp.drag_coefficient * vp.frontal_area_m2 * v * v
            + mp.iron_loss_w_per_v2 * emf * emf / v;
        drive_n - road_n
    };
    let (mut lo, mut hi) = (1.0, 80.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if surplus(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let limit_kph = lo * 3.6;
    let base_kph = pack.ocv_v / (mp.ke_vs_per_rad * mp.gear_ratio) * vp.wheel_radius_m * 3.6;
    out.row("eudc.top_speed", format!("highest speed the paper's vehicle reaches on the EUDC from SOC 0.9 (its trace: {trace_max:.0} km/h)"))
        .paper("(the paper drives ECE-15 only)")
        .ours(v_max, "km/h")
        .agreement(Agreement::SelfCheck)
        .on(&[&r])
        .why(format!(
            "K_e 0.868 V·s/rad at gear 1 and no field weakening: the EMF equals the pack's {:.1} V OCV (SOC {:.2}) at {base_kph:.0} km/h, and the voltage left to push current, less the pack's sag under it, runs out before that, whatever the strategy; the plant does not model field weakening, so the NEDC's EUDC part is driven below its trace and the range rows compare only the stretch both runs drive as traced",
            pack.ocv_v,
            soc[i_max]
        ))
        .check(
            format!("within 3 km/h of the quasi-static top speed where drive force meets road load, the pack sagging under the current ({limit_kph:.1} km/h)"),
            Check::Near { target: limit_kph, tol: 3.0 },
        );
    Ok(())
}

/// SOC at the end of a run from `soc0` less the charge integrated from its 10 ms pack current
/// (discharge through the coulombic efficiency), at the pack's initial capacity.
fn soc_by_charge(p: &PlantParams, soc0: f64, r: &Sim) -> f64 {
    let mut bp = p.battery.clone();
    bp.initial_soc = soc0;
    let e = plant::battery::Battery::new(&bp).electrics();
    let q: f64 =
        col(r, Column::PackCurrentA).iter().map(|&i| if i > 0.0 { i / e.coulombic_efficiency } else { i } * 0.01).sum();
    soc0 - q / (e.capacity_ah * 3600.0)
}

/// Paper Fig. 16's two claims: "the front-wheel braking force is provided mainly by the electrical
/// braking" (in how many of ECE-15's four decelerations regen does more braking work than the
/// front friction brake), and "the higher the speed is, the greater the proportion of electrical
/// brake is" (how regen's share of the braking force moves with speed).
fn fig16_claims(out: &mut Out, scn: &Scenario, paper: &Sim) -> Result<(), BenchError> {
    let limits = simulate(scn, Strategy::LimitsOnly, |x| x.name = "ECE-15, SOC 0.9, limits-only".into())?;
    // By work (force × speed) and, as a second method, by impulse (force × time).
    let count = |r: &Sim, by_work: bool| -> f64 {
        let t = col(r, Column::TS);
        DECELERATIONS
            .iter()
            .filter(|(a, b)| {
                let (mut reg, mut fr) = (0.0, 0.0);
                for (i, ti) in t.iter().enumerate() {
                    if ti >= a && ti < b {
                        let w = if by_work { col_i(r, Column::SpeedKph, i) } else { 1.0 };
                        reg += col_i(r, Column::RegenForceN, i) * w;
                        fr += col_i(r, Column::FrictionForceFrontN, i) * w;
                    }
                }
                reg > fr
            })
            .count() as f64
    };
    let ours = count(paper, true);
    let lim = count(&limits, true);
    out.row("fig16.front_mainly_electrical", "ECE-15 decelerations in which regen does more braking work than the front friction brake, paper strategy from SOC 0.9")
        .paper("4 of 4 (\"the front-wheel braking force is provided mainly by the electrical braking\")")
        .ours(ours, "count")
        .agreement(Agreement::trend(ours >= 4.0))
        .on(&[paper, &limits])
        .why(format!(
            "the regen ratio (median {:.2} while braking) leaves most front braking to friction; the limits-only strategy, which asks the motor for everything the limits allow, does it in {lim} of 4",
            while_braking(paper).1
        ))
        .check("the same count by impulse (force × time) instead of work", Check::Near { target: count(paper, false), tol: 0.5 });
    // Regen's share of the braking force against speed: a least-squares slope over the 10 ms rows
    // that brake above the controller's fade band (below it the fade, our calibration, would make
    // the trend by itself), and, as a second method, the mean share above the median braking
    // speed minus below it.
    let fade_kph = f64::from(calibration(&scn.plant).regen.fade_full_kph);
    let mut pts = Vec::new();
    for i in 0..paper.table.len() {
        let (reg, ff, fr) = (
            col_i(paper, Column::RegenForceN, i),
            col_i(paper, Column::FrictionForceFrontN, i),
            col_i(paper, Column::FrictionForceRearN, i),
        );
        let v = col_i(paper, Column::SpeedKph, i);
        if reg + ff + fr > 50.0 && v > fade_kph {
            pts.push((v, reg / (reg + ff + fr)));
        }
    }
    let n = pts.len() as f64;
    let (mx, my) = (pts.iter().map(|p| p.0).sum::<f64>() / n, pts.iter().map(|p| p.1).sum::<f64>() / n);
    let slope =
        pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>() / pts.iter().map(|p| (p.0 - mx).powi(2)).sum::<f64>();
    let mut speeds: Vec<f64> = pts.iter().map(|p| p.0).collect();
    speeds.sort_by(f64::total_cmp);
    let median = speeds.get(speeds.len() / 2).copied().unwrap_or(f64::NAN);
    let mean = |above: bool| {
        let s: Vec<f64> = pts.iter().filter(|p| (p.0 > median) == above).map(|p| p.1).collect();
        s.iter().sum::<f64>() / s.len() as f64
    };
    let split = mean(true) - mean(false);
    out.row("fig16.share_rises_with_speed", format!("slope of regen's share of the braking force against speed, ECE-15 braking above {fade_kph} km/h, paper strategy from SOC 0.9"))
        .paper("\"the higher the speed is, the greater the proportion of electrical brake is\" (Sec. V-C)")
        .ours(slope * 10.0, "per 10 km/h")
        .agreement(Agreement::trend(slope > 0.0))
        .on(&[paper])
        .why(format!(
            "{} braking rows; the fuzzy ratio's speed input (set H, the report's bells) raises the ratio with speed. Above the median braking speed ({median:.0} km/h) the mean share is {:.3}, below it {:.3}",
            pts.len(),
            mean(true),
            mean(false)
        ))
        .check(
            format!("the same sign as the second method, the mean share above the median braking speed minus below it ({split:+.3})"),
            Check::Sign { positive: split > 0.0 },
        );
    Ok(())
}

/// ECE-15's four decelerations, s (from the regulation table).
const DECELERATIONS: [(f64, f64); 4] = [(23.0, 28.0), (85.0, 96.0), (155.0, 163.0), (176.0, 188.0)];

/// A decomposition run's recovery, both measures, per cent.
#[derive(Clone, Copy)]
struct Share {
    eq16: f64,
    wheel: f64,
}

impl Share {
    fn of(r: &Sim) -> Self {
        Share { eq16: eq16_pct(r), wheel: wheel_pct(r) }
    }
}

/// Recovery shares of the decomposition runs.
struct Decomposition {
    ratio_one: Share,
    lossless: Share,
    soc_08: Share,
    route: Share,
    /// Ratio 1 from SOC 0.7, the route to the paper's figure.
    route_run: Sim,
}

/// Why ECE-15 recovers less than the paper's ≈ 50 %: the same run with one thing changed at a time
/// (the regen ratio forced to 1, the BMS charge limit lifted, the copper and converter losses
/// removed, a lower starting SOC) and two together, so that the attribution is measured rather
/// than asserted. Shares by eq. 16, the paper's measure, with ours beside.
fn decomposition(out: &mut Out, scn: &Scenario, stock_run: &Sim) -> Result<Decomposition, BenchError> {
    let stock = Share::of(stock_run);
    let lift_bms = |x: &mut Scenario| {
        x.events.push(bench::scenario::EventSpec { at_s: Some(0.0), max_charge_a: Some(600.0), ..Default::default() });
    };
    let lossless = |x: &mut Scenario| {
        // The smallest resistance the parameters accept: copper and converter losses vanish.
        x.plant.motor.phase_resistance_ohm = 1e-6;
        x.plant.motor.converter_resistance_ohm = 0.0;
    };
    let ratio_one = |c: &mut controller::Params| c.regen.ratio_override = Some(1.0);
    let named = |name: &str| {
        let name = format!("ECE-15, {name}");
        move |x: &mut Scenario| x.name = name
    };
    let r1 = simulate_with(scn, Strategy::Paper, named("SOC 0.9, ratio 1"), ratio_one)?;
    let bms = simulate(scn, Strategy::Paper, |x| {
        named("SOC 0.9, BMS limit lifted")(x);
        lift_bms(x);
    })?;
    let ll = simulate(scn, Strategy::Paper, |x| {
        named("SOC 0.9, no copper or converter losses")(x);
        lossless(x);
    })?;
    let r1_bms = simulate_with(
        scn,
        Strategy::Paper,
        |x| {
            named("SOC 0.9, ratio 1, BMS limit lifted")(x);
            lift_bms(x);
        },
        ratio_one,
    )?;
    let r1_ll = simulate_with(
        scn,
        Strategy::Paper,
        |x| {
            named("SOC 0.9, ratio 1, no copper or converter losses")(x);
            lossless(x);
        },
        ratio_one,
    )?;
    let from_soc = |soc: f64| {
        simulate(scn, Strategy::Paper, move |x| {
            x.name = format!("ECE-15, SOC {soc}, paper strategy");
            x.plant.battery.initial_soc = soc;
        })
    };
    let (s08, s07, s05) = (from_soc(0.8)?, from_soc(0.7)?, from_soc(0.5)?);
    let route = simulate_with(
        scn,
        Strategy::Paper,
        |x| {
            named("SOC 0.7, ratio 1")(x);
            x.plant.battery.initial_soc = 0.7;
        },
        ratio_one,
    )?;
    let pts = |x: &Sim| eq16_pct(x) - stock.eq16;
    let (soc_stock, ratio_stock) = while_braking(stock_run);
    let (soc_ll, ratio_ll) = while_braking(&ll);
    let both = |r: &Sim| format!("{:.1} % of the wheel braking energy", wheel_pct(r));
    let whose = "the regen ratio is the paper's fuzzy controller as we rebuilt it: Table I's structure and printed low-speed rules (the paper's), our reading of its garbled high-speed half, the report's membership sets";
    out.row("decompose.ece15.ratio_one", "ECE-15 from SOC 0.9, paper strategy with its regen ratio forced to 1, by eq. 16")
        .paper("-")
        .ours(eq16_pct(&r1), "%")
        .agreement(Agreement::SelfCheck)
        .on(&[&r1])
        .why(format!(
            "{:+.1} points over the stock run ({}): the ratio (median {ratio_stock:.2} while braking in the stock run) is the largest lever; {whose}",
            pts(&r1),
            both(&r1)
        ))
        .check(format!("at least 5 points above the stock run's {:.1} %", stock.eq16), Check::at_least(stock.eq16 + 5.0));
    out.row(
        "decompose.ece15.bms_lifted",
        "ECE-15 from SOC 0.9, paper strategy, BMS charge limit lifted to 600 A from t = 0, by eq. 16",
    )
    .paper("-")
    .ours(eq16_pct(&bms), "%")
    .agreement(Agreement::SelfCheck)
    .on(&[&bms])
    .why(format!(
        "{:+.1} points ({}): at the paper strategy's ratios the charge limit seldom binds. Not a lever a controller has: the BMS limit is what keeps the cells under their maximum voltage, and without it the terminal exceeds it",
        pts(&bms),
        both(&bms)
    ))
    .check("within 1 point of the stock run", Check::Near { target: stock.eq16, tol: 1.0 });
    out.row("decompose.ece15.lossless", "ECE-15 from SOC 0.9, paper strategy, copper and converter losses removed, by eq. 16")
        .paper("-")
        .ours(eq16_pct(&ll), "%")
        .agreement(Agreement::SelfCheck)
        .on(&[&ll])
        .why(format!(
            "{:+.1} points ({}): without those losses the car also drives on less energy, so SOC while braking stays higher ({soc_ll:.3} against {soc_stock:.3}) and the report's SOC \"H\" bell (0.85 ± 0.02) lowers the ratio (median {ratio_ll:.2} against {ratio_stock:.2}): losses are not what holds the paper strategy back",
            pts(&ll),
            both(&ll)
        ))
        .check(
            format!("within 3 points of the stock run (a quarter of the ratio-1 lever's {:.1})", pts(&r1)),
            Check::Near { target: stock.eq16, tol: 3.0 },
        );
    out.row("decompose.ece15.ratio_one_lossless", "ECE-15 from SOC 0.9, ratio forced to 1 and no copper or converter losses, by eq. 16")
        .paper("-")
        .ours(eq16_pct(&r1_ll), "%")
        .agreement(Agreement::SelfCheck)
        .on(&[&r1_ll])
        .why(format!(
            "{:+.1} points over the ratio-1 run ({}): with the full ratio the currents are high and I²R losses are the next lever; but the higher SOC then reaches the cells' maximum voltage",
            eq16_pct(&r1_ll) - eq16_pct(&r1),
            both(&r1_ll)
        ))
        .check("above the ratio-1 run", Check::at_least(eq16_pct(&r1)));
    out.row("decompose.ece15.ratio_one_bms_lifted", "ECE-15 from SOC 0.9, ratio forced to 1 and the BMS limit lifted, by eq. 16")
        .paper("-")
        .ours(eq16_pct(&r1_bms), "%")
        .agreement(Agreement::SelfCheck)
        .on(&[&r1_bms])
        .why(format!(
            "{:+.1} points over the ratio-1 run ({}): the BMS limit binds once the controller asks for everything — and what it protects, the cells' maximum voltage, is what this run breaks",
            eq16_pct(&r1_bms) - eq16_pct(&r1),
            both(&r1_bms)
        ))
        .check("above the ratio-1 run", Check::at_least(eq16_pct(&r1)));
    out.row("decompose.ece15.soc0.8", "ECE-15 from SOC 0.8, paper strategy, by eq. 16")
        .paper("-")
        .ours(eq16_pct(&s08), "%")
        .agreement(Agreement::SelfCheck)
        .on(&[&s08])
        .why(format!(
            "{:+.1} points over the SOC-0.9 run ({}): from 0.9 the SOC input sits in the report's narrow H bell (0.85 ± 0.02), whose rules ask for less regen, until the cycle has used 0.05 of SOC; from 0.8 it stays in M",
            pts(&s08),
            both(&s08)
        ))
        .check("at least 2 points above the SOC-0.9 run", Check::at_least(stock.eq16 + 2.0));
    for (id, soc, r) in [("decompose.ece15.soc0.7", 0.7, &s07), ("decompose.ece15.soc0.5", 0.5, &s05)] {
        out.row(id, format!("ECE-15 from SOC {soc}, paper strategy, by eq. 16"))
            .paper("-")
            .ours(eq16_pct(r), "%")
            .agreement(Agreement::SelfCheck)
            .on(&[r])
            .why(format!(
                "{:+.1} points from the SOC-0.8 run ({}): below 0.8 only the SOC set M fires, so a lower start is no lever",
                eq16_pct(r) - eq16_pct(&s08),
                both(r)
            ))
            .check(
                format!("within 0.5 points of the SOC-0.8 run ({:.1} %)", eq16_pct(&s08)),
                Check::Near { target: eq16_pct(&s08), tol: 0.5 },
            );
    }
    // The route: a second method for its eq. 16 from the 10 ms speed samples.
    let ke_table =
        cumulative_kinetic_drop_kj(&route, scn.plant.vehicle.mass_kg).last().copied().unwrap_or(f64::NAN) * 1e3;
    let route_table = 100.0 * metric(&route, Metric::EnergyRegenJ) / ke_table;
    out.row("decompose.ece15.ratio_one_soc0.7", "ECE-15 from SOC 0.7, ratio forced to 1, by eq. 16: both levers, every verdict judged")
        .paper("about 50 % (for its own strategy from SOC 0.9)")
        .ours(eq16_pct(&route), "%")
        .agreement(Agreement::SelfCheck)
        .on(&[&route])
        .why(format!(
            "{} ({:+.1} points over the stock run): the paper's figure is reached by asking for all the regen the limits allow from a SOC the report's sets call M, {}; not by the paper's strategy at its SOC 0.9",
            both(&route),
            pts(&route),
            if route.passed() { "with every hardware verdict passing" } else { "but the run broke a hardware limit" }
        ))
        .check(
            format!("within 2 % of E_bat over the kinetic-energy drops summed from the 10 ms speed samples ({route_table:.2} %)"),
            Check::near_rel(route_table, 0.02),
        );
    Ok(Decomposition {
        ratio_one: Share::of(&r1),
        lossless: Share::of(&ll),
        soc_08: Share::of(&s08),
        route: Share::of(&route),
        route_run: route,
    })
}

/// Mean SOC and median regen ratio over the rows where regen was asked for.
fn while_braking(r: &Sim) -> (f64, f64) {
    let (cmd, soc, ratio) = (col(r, Column::RegenCurrentCmdA), col(r, Column::Soc), col(r, Column::FuzzyRatio));
    let idx: Vec<usize> = (0..cmd.len()).filter(|&i| cmd[i] > 1.0).collect();
    if idx.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mean_soc = idx.iter().map(|&i| soc[i]).sum::<f64>() / idx.len() as f64;
    let mut ratios: Vec<f64> = idx.iter().map(|&i| ratio[i]).collect();
    ratios.sort_by(f64::total_cmp);
    (mean_soc, ratios[ratios.len() / 2])
}

/// The check of a recovered share: the share integrated from the 10 ms signal table — terminal
/// power into the pack while charging over wheel braking power (regen plus friction force times
/// speed) — against the ledger's metric (chemical energy at OCV over the plant's own braking
/// work): a second method, from what a user's log holds. The terminal energy includes the pack's
/// I²R, so it may exceed the chemical share by its few per cent and never fall below it by more
/// than the sampling error: the ledger's share must lie in [table / 1.06, table / 0.99].
/// `unit` is 1 for a fraction, 100 for per cent.
pub(super) fn table_share_check(r: &Sim, unit: f64) -> (String, Check) {
    let (cum_b, cum_c) = cumulative_energy_kj(r);
    let braking = cum_b.last().copied().unwrap_or(0.0);
    let charged = cum_c.last().copied().unwrap_or(0.0);
    let table = if braking > 0.0 { unit * charged / braking } else { f64::NAN };
    let text = "the 10 ms signal table's share (terminal energy into the pack over wheel braking energy) is 0–6 % above it (the pack's I²R; measured 1–3 %) give or take 0.05 points of sampling, or both are zero";
    if charged == 0.0 {
        return (text.into(), Check::Near { target: 0.0, tol: 1e-12 });
    }
    // The 10 ms sampling adds an absolute error of its own, which dominates a share of a few
    // tenths of a per cent (a full-pedal stop): a floor of 0.05 points.
    let floor = 0.0005 * unit;
    (text.into(), Check::Within { lo: table / 1.06 - floor, hi: table / 0.99 + floor })
}

/// Cumulative wheel braking energy (regen plus friction force times speed) and terminal energy into
/// the pack while charging, kJ, from the 10 ms signal table: Fig. 17's curves, and the second
/// method of the recovery rows.
fn cumulative_energy_kj(r: &Sim) -> (Vec<f64>, Vec<f64>) {
    let t = col(r, Column::TS);
    let dt = t.get(1).copied().unwrap_or(0.01) - t.first().copied().unwrap_or(0.0);
    let (mut braking, mut charged) = (0.0, 0.0);
    let mut cum_b = Vec::with_capacity(t.len());
    let mut cum_c = Vec::with_capacity(t.len());
    for i in 0..t.len() {
        let f = col_i(r, Column::RegenForceN, i)
            + col_i(r, Column::FrictionForceFrontN, i)
            + col_i(r, Column::FrictionForceRearN, i);
        braking += f * col_i(r, Column::SpeedKph, i) / 3.6 * dt / 1e3;
        charged += (-col_i(r, Column::PackCurrentA, i)).max(0.0) * col_i(r, Column::PackVoltageV, i) * dt / 1e3;
        cum_b.push(braking);
        cum_c.push(charged);
    }
    (cum_b, cum_c)
}

/// Cumulative kinetic energy the body lost (paper eq. 17: every decrease of ½mv² between 10 ms
/// samples, summed), kJ.
fn cumulative_kinetic_drop_kj(r: &Sim, mass_kg: f64) -> Vec<f64> {
    let v: Vec<f64> = col(r, Column::SpeedKph).iter().map(|v| v / 3.6).collect();
    let mut acc = 0.0;
    let mut out = Vec::with_capacity(v.len());
    out.push(0.0);
    for w in v.windows(2) {
        acc += (0.5 * mass_kg * (w[0] * w[0] - w[1] * w[1])).max(0.0) / 1e3;
        out.push(acc);
    }
    out.truncate(v.len());
    out
}
