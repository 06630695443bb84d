//! Braking at fixed pedals (Sec. V-A, Figs. 12–14).

#![allow(clippy::wildcard_imports)]

use super::*;

pub(super) fn pedal_runs(out: &mut Out) -> Result<(), BenchError> {
    let p = PlantParams::paper_vehicle();
    let mut series_speed = Vec::new();
    let mut series_force = Vec::new();
    let mut series_soc = Vec::new();
    let mut t_axis = Vec::new();
    let mut shares = Vec::new();
    // Friction in a light tint of each run's colour.
    for (label, pct, color, tint) in [
        ("light (8 %)", 8.0, "#2ca02c", "#98df8a"),
        ("50 %", 50.0, "#ff7f0e", "#ffbb78"),
        ("full", 100.0, "#d62728", "#ff9896"),
    ] {
        // Every run lasts until the car has stopped (the profile's own length), so that no share
        // depends on where a window ends.
        let profile = Profile::BrakePedal { initial_speed_mps: 20.0, brake_pct: pct, at_s: 1.0 };
        let scn = scenario(label, p.clone(), profile, None, Strategy::Paper);
        let r = simulate(&scn, Strategy::Paper, |_| {})?;
        let share = metric(&r, Metric::EnergyRegenJ) / metric(&r, Metric::EnergyBrakingJ).max(1.0);
        shares.push(share);
        if pct < 10.0 {
            // The regen force's share of the braking work at the wheels, from the 10 ms table
            // (force × speed: the standstill hold does no work); checked against the ledger's
            // motor braking work over friction plus motor.
            let (mut regen_w, mut all_w) = (0.0, 0.0);
            for i in 0..r.table.len() {
                let v = col_i(&r, Column::SpeedKph, i) / 3.6;
                let reg = col_i(&r, Column::RegenForceN, i);
                regen_w += reg * v;
                all_w +=
                    (reg + col_i(&r, Column::FrictionForceFrontN, i) + col_i(&r, Column::FrictionForceRearN, i)) * v;
            }
            let regen_share = regen_w / all_w.max(1e-9);
            let braking = metric(&r, Metric::EnergyBrakingJ);
            let ledger_share = (braking - metric(&r, Metric::EnergyFrictionJ)) / braking.max(1.0);
            out
                .row("fig12.light_pedal.regen_share", "regen's share of the wheel braking work, light pedal from 20 m/s to standstill, SOC 0.9")
                .paper("purely regenerative (1.0)")
                .ours(regen_share, "-")
                .agreement(Agreement::Differs)
                .why("at the paper's SOC 0.9 the cell-voltage headroom caps charging at ≈ 30 A, and the fuzzy ratio at SOC 0.9 is below 1: friction supplies the rest")
                .check(
                    format!("within 0.02 of the ledger's motor braking work over all wheel braking work ({ledger_share:.4})"),
                    Check::Near { target: ledger_share, tol: 0.02 },
                );
            let soc_up = metric(&r, Metric::SocDelta);
            out.row("fig12.light_pedal.soc_rise", "SOC change during light-pedal braking from 20 m/s")
                .paper("appreciable SOC increment")
                .ours(soc_up, "-")
                .agreement(Agreement::TrendAgrees)
                .why("SOC rises while regenerating")
                .check("positive", Check::Sign { positive: true });
        }
        let (check_text, check) = cycle::table_share_check(&r, 1.0);
        out.row(
            format!("fig12_14.recovered.{}", pct as u32),
            format!("regenerated share of wheel braking energy, {label} pedal from 20 m/s to standstill"),
        )
        .paper("(plotted, not tabulated)")
        .ours(share, "-")
        .agreement(Agreement::TrendAgrees)
        .why("chemical energy into the pack over wheel braking energy, from the plant's ledger")
        .check(check_text, check);
        if t_axis.len() < r.table.len() {
            t_axis = col(&r, Column::TS);
        }
        // Forces while moving (a gap at standstill, where the hold sets them).
        let friction: Vec<f64> = col_moving(&r, Column::FrictionForceFrontN)
            .iter()
            .zip(col_moving(&r, Column::FrictionForceRearN))
            .map(|(f, r)| f + r)
            .collect();
        series_force.push(Series {
            label: ["regen, light", "regen, 50 %", "regen, full"][series_force.len() / 2],
            y: col_moving(&r, Column::RegenForceN),
            color,
        });
        series_force.push(Series {
            label: ["friction, light", "friction, 50 %", "friction, full"][series_force.len() / 2],
            y: friction,
            color: tint,
        });
        series_speed.push(Series { label, y: col(&r, Column::SpeedKph), color });
        series_soc.push(Series { label, y: col(&r, Column::Soc), color });
    }
    out.row("fig12_14.trend", "regenerated share at full pedal minus at the light pedal")
        .paper("stronger braking shifts the demand to friction")
        .ours(shares[2] - shares[0], "-")
        .agreement(if shares[2] < shares[0] { Agreement::TrendAgrees } else { Agreement::TrendDiffers })
        .why(format!("shares {:.3} (light), {:.3} (50 %), {:.3} (full)", shares[0], shares[1], shares[2]))
        .check("negative", Check::Sign { positive: false });
    // The runs differ in length: pad the shorter ones (a gap, not a line at zero).
    for s in series_force.iter_mut().chain(series_speed.iter_mut()).chain(series_soc.iter_mut()) {
        s.y.resize(t_axis.len(), f64::NAN);
    }
    out.figures.push(Figure {
        name: "fig12_14_regen_vs_friction".into(),
        svg: chart(
            "Paper Figs. 12–14: regenerative vs friction braking force, until standstill",
            "time (s)",
            "N",
            &t_axis,
            &series_force,
        ),
    });
    out.figures.push(Figure {
        name: "fig12_14_soc".into(),
        svg: chart(
            "Paper Figs. 12–14: SOC during the three brakings (from 0.9)",
            "time (s)",
            "SOC",
            &t_axis,
            &series_soc,
        ),
    });
    out.figures.push(Figure {
        name: "fig12_14_pedal_speed".into(),
        svg: chart(
            "Paper Figs. 12–14: speed, light / 50 % / full pedal from 20 m/s",
            "time (s)",
            "km/h",
            &t_axis,
            &series_speed,
        ),
    });
    Ok(())
}
