//! The urban cycle (Sec. V-A, Figs. 15–19) and the strategies compared on it.

#![allow(clippy::wildcard_imports)]

use super::*;

pub(super) fn urban_cycle(out: &mut Out, quick: bool) -> Result<(), BenchError> {
    let p = PlantParams::paper_vehicle();
    let scn = scenario("ece15", p.clone(), Profile::Cycle(Cycle::ece15()), None, Strategy::Paper);
    let r = simulate(&scn, Strategy::Paper, |_| {})?;
    let ratio = metric(&r, Metric::EnergyRecoveryRatio);
    let d = decomposition(out, &scn, &r)?;
    out
        .row("fig17.recovered_fraction", "recovered share of braking energy over ECE-15 from SOC 0.9")
        .paper("about 50 %")
        .ours(ratio * 100.0, "%")
        .agreement(Agreement::Differs)
        .why(format!(
            "the paper strategy's fuzzy ratio is what binds: forcing it to 1 recovers {:.1} %, lifting the BMS charge limit {:.1} %, removing copper and converter losses {:.1} %, ratio 1 without those losses {:.1} % (decompose.ece15.* rows)",
            d.ratio_one * 100.0,
            d.bms_lifted * 100.0,
            d.lossless * 100.0,
            d.ratio_one_lossless * 100.0
        ))
        .check(
            format!("at least 5 points below the ratio-1 run's {:.1} % (the fuzzy ratio binds)", d.ratio_one * 100.0),
            Check::at_most(d.ratio_one * 100.0 - 5.0),
        );
    let ratio_e = metric(&r, Metric::EnergyRegenJ) / metric(&r, Metric::EnergyKineticDropJ).max(1.0);
    // Second method: the body's kinetic-energy drops summed from the 10 ms speed samples.
    let m = scn.plant.vehicle.mass_kg;
    let v_t: Vec<f64> = col(&r, Column::SpeedKph).iter().map(|v| v / 3.6).collect();
    let ke_table: f64 = v_t.windows(2).map(|w| (0.5 * m * (w[0] * w[0] - w[1] * w[1])).max(0.0)).sum();
    let ratio_table = metric(&r, Metric::EnergyRegenJ) / ke_table.max(1.0) * 100.0;
    out.row("eq16.regen_over_kinetic", "E_bat / E_kin (paper eq. 16 with kinetic-energy drops) over ECE-15")
        .paper("about 50 %")
        .ours(ratio_e * 100.0, "%")
        .agreement(Agreement::Differs)
        .why("as above; eq. 16's denominator also counts drag and rolling losses during the decelerations")
        .check(
            format!("within 2 % of E_bat over the kinetic-energy drops summed from the 10 ms speed samples ({ratio_table:.2} %)"),
            Check::near_rel(ratio_table, 0.02),
        );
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
    out.row("fig19.soc_rises", "decelerations of ECE-15 in which SOC rises")
        .paper("4 of 4")
        .ours(f64::from(rises), "count")
        .agreement(if rises == 4 { Agreement::Agrees } else { Agreement::Differs })
        .why("SOC at the start and end of each deceleration")
        .check("4, the paper's count", Check::Near { target: 4.0, tol: 0.5 });
    let speed = col(&r, Column::SpeedKph);
    out.figures.push(Figure {
        name: "fig15_speed".into(),
        svg: chart(
            "Paper Fig. 15: ECE-15 speed",
            "time (s)",
            "km/h",
            &t,
            &[Series { label: "speed", y: speed, color: "#1f77b4" }],
        ),
    });
    fig16_claim(out, &scn, &r)?;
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
            "Paper Fig. 16: braking force distribution over ECE-15",
            "time (s)",
            "N",
            &t,
            &[
                Series { label: "(a) demand", y: fd, color: "#000" },
                Series { label: "(b) rear friction", y: ffr, color: "#ff7f0e" },
                Series { label: "(c) front friction", y: ff, color: "#d62728" },
                Series { label: "(d) regen", y: reg, color: "#2ca02c" },
            ],
        ),
    });
    // Fig. 17: cumulative braking energy at the wheels and energy into the pack while charging.
    {
        let (cum_b, cum_c) = cumulative_energy_kj(&r);
        out.figures.push(Figure {
            name: "fig17_energy_recovery".into(),
            svg: chart(
                "Paper Fig. 17: braking energy and energy into the pack while charging, ECE-15",
                "time (s)",
                "kJ",
                &t,
                &[
                    Series { label: "wheel braking", y: cum_b, color: "#d62728" },
                    Series {
                        label: "into the pack (terminal energy; the ratio counts chemical)",
                        y: cum_c,
                        color: "#2ca02c",
                    },
                ],
            ),
        });
    }
    out.figures.push(Figure {
        name: "fig18_dc_bus_current".into(),
        svg: chart(
            "Paper Fig. 18: pack (DC-bus) current",
            "time (s)",
            "A",
            &t,
            &[Series { label: "pack current", y: col(&r, Column::PackCurrentA), color: "#8c564b" }],
        ),
    });
    out.figures.push(Figure {
        name: "fig19_soc".into(),
        svg: chart(
            "Paper Fig. 19: SOC over ECE-15",
            "time (s)",
            "SOC",
            &t,
            &[Series { label: "SOC", y: soc, color: "#9467bd" }],
        ),
    });

    // Report SOC plot: regen + friction vs friction only, ≈ 200 s from SOC 0.700.
    let mut socs = Vec::new();
    let mut soc_series = Vec::new();
    let mut soc_checks = Vec::new();
    for (s, label, color) in
        [(Strategy::Paper, "regen + friction", "#2ca02c"), (Strategy::FrictionOnly, "friction only", "#d62728")]
    {
        let r = simulate(&scn, s, |x| x.plant.battery.initial_soc = 0.7)?;
        socs.push(metric(&r, Metric::SocEnd));
        soc_checks.push(soc_by_charge(&scn.plant, 0.7, &r));
        soc_series.push(Series { label, y: col(&r, Column::Soc), color });
    }
    out.figures.push(Figure {
        name: "report_soc_regen_vs_friction".into(),
        svg: chart("Report: SOC over ECE-15 from 0.700, with and without regen", "time (s)", "SOC", &t, &soc_series),
    });
    out
        .row("report.soc.regen", "SOC after ECE-15 (195 s) from 0.700, regen + friction")
        .paper("0.692")
        .ours(socs[0], "-")
        .agreement(Agreement::Differs)
        .why("the report's vehicle and pack details are not given (its SOC falls 0.008 where ours falls 0.098 with the paper's 1.2 kWh pack)")
        .check(
            format!("within 0.002 of 0.7 less the charge integrated from the 10 ms pack current ({:.4})", soc_checks[0]),
            Check::Near { target: soc_checks[0], tol: 0.002 },
        );
    out.row("report.soc.friction_only", "SOC after ECE-15 from 0.700, friction only")
        .paper("0.681")
        .ours(socs[1], "-")
        .agreement(Agreement::Differs)
        .why("as above")
        .check(
            format!("within 0.002 of the charge integrated from the 10 ms pack current ({:.4})", soc_checks[1]),
            Check::Near { target: soc_checks[1], tol: 0.002 },
        );
    out.row("report.soc.difference", "SOC gained by regen over ECE-15 from 0.700")
        .paper("0.011")
        .ours(socs[0] - socs[1], "-")
        .agreement(Agreement::TrendAgrees)
        .why("regen leaves the pack fuller; the size of the gain follows from our pack (1.2 kWh)")
        .check("positive", Check::Sign { positive: true });

    // Comparison of strategies.
    let cycles: Vec<(&str, Cycle)> = if quick {
        vec![("ECE-15", Cycle::ece15())]
    } else {
        vec![("ECE-15", Cycle::ece15()), ("NEDC", Cycle::nedc())]
    };
    for (cname, cycle) in cycles {
        let key = cname.to_lowercase();
        let base = scenario(cname, p.clone(), Profile::Cycle(cycle), None, Strategy::Paper);
        let mut runs = Vec::new();
        for s in Strategy::ALL {
            let r = simulate(&base, s, |x| x.plant.battery.initial_soc = 0.7)?;
            let (check_text, check) = table_share_check(&r, 100.0);
            out.row(
                format!("compare.{key}.{}.recovery", s.name()),
                format!("{cname} from SOC 0.7, {}: recovered share of braking energy", s.name()),
            )
            .paper("(paper: ≈ 50 % for its strategy)")
            .ours(metric(&r, Metric::EnergyRecoveryRatio) * 100.0, "%")
            .agreement(Agreement::TrendAgrees)
            .why(format!(
                "regen {:.1} kJ, friction {:.1} kJ, SOC change {:+.4}",
                metric(&r, Metric::EnergyRegenJ) / 1e3,
                metric(&r, Metric::EnergyFrictionJ) / 1e3,
                metric(&r, Metric::SocDelta)
            ))
            .check(check_text, check);
            runs.push((s, r));
        }
        let find = |s: Strategy| runs.iter().find(|x| x.0 == s).map(|x| &x.1);
        let (Some(paper), Some(fo)) = (find(Strategy::Paper), find(Strategy::FrictionOnly)) else {
            continue;
        };
        // Only the part of the cycle that both runs drive as traced means the same distance.
        let n = traced_rows(paper).min(traced_rows(fo));
        let dist_km = distance_km(paper, n);
        // Range follows the chemical energy drawn per km, which is what SOC counts; the terminal
        // energy (the 10 ms V·I) is the second method, apart from it by the pack's I²R.
        let gain = 100.0 * (soc_used(fo, n) / soc_used(paper, n).max(1e-9) - 1.0);
        let gain_terminal = 100.0 * (pack_energy_out_j(fo, n) / pack_energy_out_j(paper, n).max(1.0) - 1.0);
        let whole = n == paper.table.len().min(fo.table.len());
        out.row(
            format!("compare.{key}.range_gain"),
            format!("{cname}: range gain of the paper's strategy over friction only, from the SOC used per km where both follow the trace"),
        )
        .paper("up to 15 % (paper's introduction); 11–22 % on dyno cycles (Wager et al. 2017)")
        .ours(gain, "%")
        .agreement(Agreement::TrendAgrees)
        .why(format!(
            "SOC used over the first {dist_km:.2} km ({}), friction only over paper strategy, minus 1",
            if whole {
                "the whole cycle".to_string()
            } else {
                format!(
                    "of the cycle's {:.2} km: there, at SOC {:.2} and {:.2}, one run falls more than 3 km/h behind the trace",
                    cycle_km(&base),
                    col_i(paper, Column::Soc, n.saturating_sub(1)),
                    col_i(fo, Column::Soc, n.saturating_sub(1))
                )
            }
        ))
        .check(
            format!("within 2.5 points of the same gain from the terminal energy (10 ms V·I) over that stretch ({gain_terminal:.2} %; the pack's I²R separates them)"),
            Check::Near { target: gain_terminal, tol: 2.5 },
        );
    }
    top_speed(out, &p)?;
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
/// gear 1, no field weakening) cannot motor once its EMF approaches the pack's voltage, whatever
/// the SOC. Measured on the EUDC alone from SOC 0.9, so that an empty pack is not the reason.
fn top_speed(out: &mut Out, p: &PlantParams) -> Result<(), BenchError> {
    let scn = scenario("EUDC", p.clone(), Profile::Cycle(Cycle::eudc()), None, Strategy::Paper);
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
        .agreement(Agreement::Differs)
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

/// Paper Fig. 16's claim, "front braking is mainly electrical": in how many of ECE-15's four
/// decelerations regen does more braking work than the front friction brake.
fn fig16_claim(out: &mut Out, scn: &Scenario, paper: &Sim) -> Result<(), BenchError> {
    let limits = simulate(scn, Strategy::LimitsOnly, |_| {})?;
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
        .paper("4 of 4 (\"front braking mainly electrical\")")
        .ours(ours, "count")
        .agreement(if ours >= 4.0 { Agreement::Agrees } else { Agreement::Differs })
        .why(format!(
            "the fuzzy ratio (median ≈ 0.3 while braking) leaves most front braking to friction; the limits-only strategy, which asks the motor for everything the limits allow, does it in {lim} of 4"
        ))
        .check("the same count by impulse (force × time) instead of work", Check::Near { target: count(paper, false), tol: 0.5 });
    Ok(())
}

/// ECE-15's four decelerations, s (from the regulation table).
const DECELERATIONS: [(f64, f64); 4] = [(23.0, 28.0), (85.0, 96.0), (155.0, 163.0), (176.0, 188.0)];

/// Recovery shares of the decomposition runs.
struct Decomposition {
    ratio_one: f64,
    bms_lifted: f64,
    lossless: f64,
    ratio_one_lossless: f64,
}

/// Why ECE-15 recovers less than the paper's ≈ 50 %: the same run with one thing changed at a time
/// (the fuzzy ratio forced to 1, the BMS charge limit lifted, the copper and converter losses
/// removed) and two together, so that the attribution is measured rather than asserted.
fn decomposition(out: &mut Out, scn: &Scenario, stock_run: &Sim) -> Result<Decomposition, BenchError> {
    let stock = metric(stock_run, Metric::EnergyRecoveryRatio);
    let lift_bms = |x: &mut Scenario| {
        x.events.push(bench::scenario::EventSpec { at_s: Some(0.0), max_charge_a: Some(600.0), ..Default::default() });
    };
    let lossless = |x: &mut Scenario| {
        // The smallest resistance the parameters accept: copper and converter losses vanish.
        x.plant.motor.phase_resistance_ohm = 1e-6;
        x.plant.motor.converter_resistance_ohm = 0.0;
    };
    let ratio_one = |c: &mut controller::Params| c.regen.ratio_override = Some(1.0);
    let share = |r: &Sim| metric(r, Metric::EnergyRecoveryRatio);
    let r1 = share(&simulate_with(scn, Strategy::Paper, |_| {}, ratio_one)?);
    let bms = share(&simulate(scn, Strategy::Paper, lift_bms)?);
    let ll_run = simulate(scn, Strategy::Paper, lossless)?;
    let ll = share(&ll_run);
    let r1_bms = share(&simulate_with(scn, Strategy::Paper, lift_bms, ratio_one)?);
    let r1_ll = share(&simulate_with(scn, Strategy::Paper, lossless, ratio_one)?);
    let pts = |x: f64| (x - stock) * 100.0;
    let (soc_stock, ratio_stock) = while_braking(stock_run);
    let (soc_ll, ratio_ll) = while_braking(&ll_run);
    out.row("decompose.ece15.ratio_one", "ECE-15 from SOC 0.9, paper strategy with its fuzzy ratio forced to 1")
        .paper("about 50 % (the paper's own strategy)")
        .ours(r1 * 100.0, "%")
        .agreement(Agreement::TrendAgrees)
        .why(format!(
            "{:+.1} points over the stock run: the fuzzy ratio (median {ratio_stock:.2} while braking in the stock run) is the largest lever",
            pts(r1)
        ))
        .check(format!("at least 5 points above the stock run's {:.1} %", stock * 100.0), Check::at_least(stock * 100.0 + 5.0));
    out.row(
        "decompose.ece15.bms_lifted",
        "ECE-15 from SOC 0.9, paper strategy, BMS charge limit lifted to 600 A from t = 0",
    )
    .paper("-")
    .ours(bms * 100.0, "%")
    .agreement(Agreement::Differs)
    .why(format!("{:+.1} points: at the paper strategy's ratios the pack's charge limit seldom binds", pts(bms)))
    .check("within 1 point of the stock run", Check::Near { target: stock * 100.0, tol: 1.0 });
    out.row("decompose.ece15.lossless", "ECE-15 from SOC 0.9, paper strategy, copper and converter losses removed")
        .paper("-")
        .ours(ll * 100.0, "%")
        .agreement(Agreement::Differs)
        .why(format!(
            "{:+.1} points: without those losses the car also drives on less energy, so SOC while braking stays higher ({soc_ll:.3} against {soc_stock:.3}) and the fuzzy sets' SOC \"H\" bell (0.85 ± 0.02) lowers the ratio (median {ratio_ll:.2} against {ratio_stock:.2}): losses are not what holds the paper strategy back",
            pts(ll)
        ))
        .check(
            format!("within 3 points of the stock run (a quarter of the ratio-1 lever's {:.1})", pts(r1)),
            Check::Near { target: stock * 100.0, tol: 3.0 },
        );
    out.row("decompose.ece15.ratio_one_lossless", "ECE-15 from SOC 0.9, ratio forced to 1 and no copper or converter losses")
        .paper("about 50 %")
        .ours(r1_ll * 100.0, "%")
        .agreement(Agreement::TrendAgrees)
        .why(format!("{:+.1} points over the ratio-1 run: with the full ratio the currents are high and I²R losses are the next lever", (r1_ll - r1) * 100.0))
        .check("above the ratio-1 run", Check::at_least(r1 * 100.0));
    out.row("decompose.ece15.ratio_one_bms_lifted", "ECE-15 from SOC 0.9, ratio forced to 1 and the BMS limit lifted")
        .paper("-")
        .ours(r1_bms * 100.0, "%")
        .agreement(Agreement::Differs)
        .why(format!(
            "{:+.1} points over the ratio-1 run: the BMS limit binds only once the controller asks for everything",
            (r1_bms - r1) * 100.0
        ))
        .check("above the ratio-1 run", Check::at_least(r1 * 100.0));
    Ok(Decomposition { ratio_one: r1, bms_lifted: bms, lossless: ll, ratio_one_lossless: r1_ll })
}

/// Mean SOC and median fuzzy ratio over the rows where regen was asked for.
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
