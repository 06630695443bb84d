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
            "below the ratio-1 run's by at least 5 points (the fuzzy ratio binds)",
            d.ratio_one - ratio >= 0.05,
        );
    let ratio_e = metric(&r, Metric::EnergyRegenJ) / metric(&r, Metric::EnergyKineticDropJ).max(1.0);
    out.row("eq16.regen_over_kinetic", "E_bat / E_kin (paper eq. 16 with kinetic-energy drops) over ECE-15")
        .paper("about 50 %")
        .ours(ratio_e * 100.0, "%")
        .agreement(Agreement::Differs)
        .why("as above; eq. 16's denominator also counts drag and rolling losses during the decelerations")
        .check("within 20..45 %", (20.0..=45.0).contains(&(ratio_e * 100.0)));
    // SOC rises in each deceleration (paper Fig. 19).
    let t = col(&r, Column::TS);
    let soc = col(&r, Column::Soc);
    let mut rises = 0;
    for (a, b) in [(23.0, 28.0), (85.0, 96.0), (155.0, 163.0), (176.0, 188.0)] {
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
        .check("4", rises == 4);
    let speed = col(&r, Column::SpeedKph);
    let (fd, ffr, ff, reg) = (
        col(&r, Column::DemandForceN),
        col(&r, Column::FrictionForceRearN),
        col(&r, Column::FrictionForceFrontN),
        col(&r, Column::RegenForceN),
    );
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
    for s in [Strategy::Paper, Strategy::FrictionOnly] {
        let r = simulate(&scn, s, |x| x.plant.battery.initial_soc = 0.7)?;
        socs.push(metric(&r, Metric::SocEnd));
    }
    out
        .row("report.soc.regen", "SOC after ECE-15 (195 s) from 0.700, regen + friction")
        .paper("0.692")
        .ours(socs[0], "-")
        .agreement(Agreement::Differs)
        .why("the report's vehicle and pack details are not given (its SOC falls 0.008 where ours falls 0.098 with the paper's 1.2 kWh pack)")
        .check("below 0.7", socs[0] < 0.7);
    out.row("report.soc.friction_only", "SOC after ECE-15 from 0.700, friction only")
        .paper("0.681")
        .ours(socs[1], "-")
        .agreement(Agreement::Differs)
        .why("as above")
        .check("below the regen run's", socs[1] < socs[0]);
    out.row("report.soc.difference", "SOC gained by regen over ECE-15 from 0.700")
        .paper("0.011")
        .ours(socs[0] - socs[1], "-")
        .agreement(Agreement::TrendAgrees)
        .why("regen leaves the pack fuller; the size of the gain follows from our pack (1.2 kWh)")
        .check("positive", socs[0] > socs[1]);

    // Comparison of strategies.
    let cycles: Vec<(&str, Cycle)> = if quick {
        vec![("ECE-15", Cycle::ece15())]
    } else {
        vec![("ECE-15", Cycle::ece15()), ("NEDC", Cycle::nedc())]
    };
    for (cname, cycle) in cycles {
        let base = scenario(cname, p.clone(), Profile::Cycle(cycle), None, Strategy::Paper);
        let fo = simulate(&base, Strategy::FrictionOnly, |x| x.plant.battery.initial_soc = 0.7)?;
        let used_fo = fo.metrics.or_nan(Metric::SocDelta).abs();
        let mut by = Vec::new();
        for s in Strategy::ALL {
            let r = if s == Strategy::FrictionOnly {
                None
            } else {
                Some(simulate(&base, s, |x| x.plant.battery.initial_soc = 0.7)?)
            };
            let r = r.as_ref().unwrap_or(&fo);
            let used = metric(r, Metric::SocDelta).abs();
            let gain = 100.0 * (used_fo / used.max(1e-9) - 1.0);
            by.push((
                s,
                metric(r, Metric::EnergyRegenJ),
                metric(r, Metric::EnergyRecoveryRatio),
                metric(r, Metric::EnergyFrictionJ),
                gain,
            ));
            out
                .row(format!("compare.{}.{}.recovery", cname.to_lowercase(), s.name()), format!("{cname} from SOC 0.7, {}: recovered share of braking energy", s.name()))
                .paper("(paper: ≈ 50 % for its strategy)")
                .ours(metric(r, Metric::EnergyRecoveryRatio) * 100.0, "%")
                .agreement(Agreement::TrendAgrees)
                .why(format!(
                    "regen {:.1} kJ, friction {:.1} kJ, SOC change {:+.4}, estimated range gain over friction-only {gain:.1} %",
                    metric(r, Metric::EnergyRegenJ) / 1e3,
                    metric(r, Metric::EnergyFrictionJ) / 1e3,
                    metric(r, Metric::SocDelta)
                ))
                .check(
                    "the 10 ms signal table's share (terminal energy into the pack over wheel braking energy) is 0–6 % above it (the pack's I²R; measured 1–3 %), or both are zero",
                    table_share_agrees(r),
                );
        }
        let paper = by.iter().find(|b| b.0 == Strategy::Paper).map_or(0.0, |b| b.4);
        out.row(
            format!("compare.{}.range_gain", cname.to_lowercase()),
            format!("{cname}: estimated range gain of the paper's strategy over friction only"),
        )
        .paper("up to 15 % (paper's introduction); 11–22 % on dyno cycles (Wager et al. 2017)")
        .ours(paper, "%")
        .agreement(Agreement::TrendAgrees)
        .why("range gain = battery energy used without regen / with regen − 1, from the SOC change")
        .check("positive", paper > 0.0);
    }
    Ok(())
}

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
        x.events.push(crate::scenario::EventSpec { at_s: Some(0.0), max_charge_a: Some(600.0), ..Default::default() });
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
        .check("at least 5 points above the stock run", pts(r1) >= 5.0);
    out.row(
        "decompose.ece15.bms_lifted",
        "ECE-15 from SOC 0.9, paper strategy, BMS charge limit lifted to 600 A from t = 0",
    )
    .paper("-")
    .ours(bms * 100.0, "%")
    .agreement(Agreement::Differs)
    .why(format!("{:+.1} points: at the paper strategy's ratios the pack's charge limit seldom binds", pts(bms)))
    .check("within 1 point of the stock run", pts(bms).abs() <= 1.0);
    out.row("decompose.ece15.lossless", "ECE-15 from SOC 0.9, paper strategy, copper and converter losses removed")
        .paper("-")
        .ours(ll * 100.0, "%")
        .agreement(Agreement::Differs)
        .why(format!(
            "{:+.1} points: without those losses the car also drives on less energy, so SOC while braking stays higher ({soc_ll:.3} against {soc_stock:.3}) and the fuzzy sets' SOC \"H\" bell (0.85 ± 0.02) lowers the ratio (median {ratio_ll:.2} against {ratio_stock:.2}): losses are not what holds the paper strategy back",
            pts(ll)
        ))
        .check("moves recovery by less than the ratio-1 lever does", pts(ll).abs() < pts(r1).abs());
    out.row("decompose.ece15.ratio_one_lossless", "ECE-15 from SOC 0.9, ratio forced to 1 and no copper or converter losses")
        .paper("about 50 %")
        .ours(r1_ll * 100.0, "%")
        .agreement(Agreement::TrendAgrees)
        .why(format!("{:+.1} points over the ratio-1 run: with the full ratio the currents are high and I²R losses are the next lever", (r1_ll - r1) * 100.0))
        .check("above the ratio-1 run", r1_ll > r1);
    out.row("decompose.ece15.ratio_one_bms_lifted", "ECE-15 from SOC 0.9, ratio forced to 1 and the BMS limit lifted")
        .paper("-")
        .ours(r1_bms * 100.0, "%")
        .agreement(Agreement::Differs)
        .why(format!(
            "{:+.1} points over the ratio-1 run: the BMS limit binds only once the controller asks for everything",
            (r1_bms - r1) * 100.0
        ))
        .check("above the ratio-1 run", r1_bms > r1);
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

/// The recovered share integrated from the 10 ms signal table — terminal power into the pack while
/// charging over wheel braking power (regen plus friction force times speed) — against the ledger's
/// metric (chemical energy at OCV over the plant's own braking work): a second method, from what a
/// user's log holds. The terminal energy includes the pack's I²R, so it may exceed the chemical
/// share by its few per cent and never fall below it by more than the sampling error.
fn table_share_agrees(r: &Sim) -> bool {
    let (cum_b, cum_c) = cumulative_energy_kj(r);
    let braking = cum_b.last().copied().unwrap_or(0.0);
    let charged = cum_c.last().copied().unwrap_or(0.0);
    let ledger = metric(r, Metric::EnergyRecoveryRatio);
    let table = if braking > 0.0 { charged / braking } else { f64::NAN };
    if ledger == 0.0 {
        return charged == 0.0;
    }
    let rel = table / ledger - 1.0;
    (-0.01..=0.06).contains(&rel)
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
