//! The course report's outcomes.

#![allow(clippy::wildcard_imports)]

use super::*;

pub(super) fn outcomes(out: &mut Out, quick: bool) -> Result<(), BenchError> {
    let p = PlantParams::paper_vehicle();
    let speeds: &[f64] = if quick { &[30.0, 60.0, 90.0] } else { &[30.0, 45.0, 60.0, 75.0, 90.0, 105.0, 120.0] };
    let mut frac_v = Vec::new();
    for &v in speeds {
        let scn = scenario(
            "v",
            p.clone(),
            Profile::Braking { initial_speed_mps: v / 3.6, deceleration_mps2: 0.2 * 9.81, cruise_s: 0.5 },
            None,
            Strategy::Paper,
        );
        let r = simulate(&scn, Strategy::Paper, |x| x.plant.battery.initial_soc = 0.6)?;
        frac_v.push(metric(&r, Metric::EnergyRecoveryRatio));
    }
    let zs: &[f64] = if quick { &[0.1, 0.3, 0.5] } else { &[0.1, 0.2, 0.3, 0.4, 0.5, 0.6] };
    let mut frac_z = Vec::new();
    for &z in zs {
        let scn = scenario(
            "z",
            p.clone(),
            Profile::Braking { initial_speed_mps: 60.0 / 3.6, deceleration_mps2: z * 9.81, cruise_s: 0.5 },
            None,
            Strategy::Paper,
        );
        let r = simulate(&scn, Strategy::Paper, |x| x.plant.battery.initial_soc = 0.6)?;
        frac_z.push(metric(&r, Metric::EnergyRecoveryRatio));
    }
    let last = frac_z.len() - 1;
    out.row("report.outcome1.decel", "recovered share at z = 0.5 minus at z = 0.1 (60 km/h, SOC 0.6)")
        .paper("aggressive decelerations shift demand to friction")
        .ours(frac_z[last] - frac_z[0], "-")
        .agreement(Agreement::TrendAgrees)
        .why("grid of braking events through the bench")
        .check("negative", Check::Sign { positive: false });
    let (best_i, best_share) =
        frac_v.iter().copied().enumerate().fold((0, f64::NEG_INFINITY), |b, (i, v)| if v > b.1 { (i, v) } else { b });
    let top = frac_v[frac_v.len() - 1];
    out
        .row("report.outcome1.speed", "recovered share at the highest initial speed minus the largest share (z = 0.2, SOC 0.6)")
        .paper("higher initial speeds recover a larger fraction, until electrical limits saturate")
        .ours(top - best_share, "-")
        .agreement(Agreement::TrendDiffers)
        .why(format!(
            "recovered shares {:?} at {:?} km/h, largest at {} km/h: above the motor's base speed (89 km/h) and with the 322.7 N·m regen cap, the share falls again rather than levelling off; at low speed the EMF is too low to push current into the pack",
            frac_v.iter().map(|f| (f * 1000.0).round() / 1000.0).collect::<Vec<_>>(),
            speeds,
            speeds[best_i]
        ))
        .check("negative: the share falls beyond its best speed", Check::Sign { positive: false });
    // Battery resistance (K) and current limits.
    let base = scenario(
        "k",
        p.clone(),
        Profile::Braking { initial_speed_mps: 60.0 / 3.6, deceleration_mps2: 0.2 * 9.81, cruise_s: 0.5 },
        None,
        Strategy::Paper,
    );
    // One braking event from SOC 0.6 with a plant event applied at t = 0.
    let with_event = |event: bench::scenario::EventSpec| -> Result<f64, BenchError> {
        let r = simulate(&base, Strategy::Paper, |x| {
            x.plant.battery.initial_soc = 0.6;
            x.events.push(bench::scenario::EventSpec { at_s: Some(0.0), ..event });
        })?;
        Ok(metric(&r, Metric::EnergyRecoveryRatio))
    };
    let scales: &[f64] = if quick { &[1.0, 2.0, 3.0] } else { &[1.0, 1.5, 2.0, 2.5, 3.0] };
    let mut share_r = Vec::new();
    for &scale in scales {
        share_r.push(with_event(bench::scenario::EventSpec {
            battery_resistance_scale: Some(scale),
            ..Default::default()
        })?);
    }
    let by_r = [share_r[0], share_r[share_r.len() - 1]];
    out
        .row("report.outcome2.resistance", "recovered share with 3× pack resistance minus with 1× (60 km/h, z = 0.2)")
        .paper("high battery resistance limits the boost and the recovery")
        .ours(by_r[1] - by_r[0], "-")
        .agreement(Agreement::TrendAgrees)
        .why("pack resistance scaled by an event; K = R/R_b falls, but the headroom current (V_max − V_oc)/R_b falls with it")
        .check("negative", Check::Sign { positive: false });
    let limits: &[f64] = if quick { &[20.0, 100.0, 200.0] } else { &[20.0, 50.0, 100.0, 150.0, 200.0] };
    let mut share_i = Vec::new();
    for &limit in limits {
        share_i.push(with_event(bench::scenario::EventSpec { max_charge_a: Some(limit), ..Default::default() })?);
    }
    let by_i = [share_i[0], share_i[share_i.len() - 1]];
    out.row("report.outcome2.current_limit", "recovered share with a 200 A BMS charge limit minus with 20 A")
        .paper("current limits cap the recovery")
        .ours(by_i[1] - by_i[0], "-")
        .agreement(Agreement::TrendAgrees)
        .why("BMS limit overridden by an event")
        .check("positive", Check::Sign { positive: true });
    for (name, title, x_label, x, y, color) in [
        (
            "report_outcome2_resistance",
            "Report outcome 2: recovered share vs pack resistance (60 km/h, z = 0.2, SOC 0.6)",
            "pack resistance (× nominal)",
            scales,
            share_r,
            "#8c564b",
        ),
        (
            "report_outcome2_current_limit",
            "Report outcome 2: recovered share vs BMS charge limit (60 km/h, z = 0.2, SOC 0.6)",
            "charge limit (A)",
            limits,
            share_i,
            "#9467bd",
        ),
        (
            "report_outcome_speed",
            "Recovered share vs initial speed (z = 0.2, SOC 0.6)",
            "initial speed (km/h)",
            speeds,
            frac_v,
            "#2ca02c",
        ),
        ("report_outcome_decel", "Recovered share vs braking strength (60 km/h, SOC 0.6)", "z", zs, frac_z, "#d62728"),
    ] {
        out.figures.push(Figure {
            name: name.into(),
            svg: chart(title, x_label, "share", x, &[Series { label: "recovered share", y, color }]),
        });
    }
    Ok(())
}
