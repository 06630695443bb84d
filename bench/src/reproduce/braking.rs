//! Braking at fixed pedals (Sec. V-A, Figs. 12–14).

#![allow(clippy::wildcard_imports)]

use super::*;

pub(super) fn pedal_runs(out: &mut Out, quick: bool) -> Result<(), BenchError> {
    let p = PlantParams::paper_vehicle();
    let mut series_speed = Vec::new();
    let mut series_force = Vec::new();
    let mut series_soc = Vec::new();
    let mut t_axis = Vec::new();
    for (label, pct, color) in [("light (8 %)", 8.0, "#2ca02c"), ("50 %", 50.0, "#ff7f0e"), ("full", 100.0, "#d62728")]
    {
        let profile = Profile::BrakePedal { initial_speed_mps: 20.0, brake_pct: pct, at_s: 1.0 };
        let scn = scenario(label, p.clone(), profile, Some(if quick { 8.0 } else { 20.0 }), Strategy::Paper);
        let r = simulate(&scn, Strategy::Paper, |_| {})?;
        let share = metric(&r, Metric::EnergyRegenJ) / metric(&r, Metric::EnergyBrakingJ).max(1.0);
        if pct < 10.0 {
            let regen_force: f64 = col(&r, Column::RegenForceN).iter().sum();
            let friction: f64 =
                col(&r, Column::FrictionForceFrontN).iter().chain(col(&r, Column::FrictionForceRearN).iter()).sum();
            let regen_share = regen_force / (regen_force + friction).max(1.0);
            out
                .row("fig12.light_pedal.regen_share", "share of the braking force from regen, light pedal from 20 m/s, SOC 0.9")
                .paper("purely regenerative (1.0)")
                .ours(regen_share, "-")
                .agreement(Agreement::Differs)
                .why("at the paper's SOC 0.9 the cell-voltage headroom caps charging at ≈ 30 A, and the fuzzy ratio at SOC 0.9 is below 1: friction supplies the rest")
                .check("within 0..1 and above zero", regen_share > 0.0 && regen_share < 1.0);
            let soc_up = metric(&r, Metric::SocDelta);
            out.row("fig12.light_pedal.soc_rise", "SOC change during light-pedal braking from 20 m/s")
                .paper("appreciable SOC increment")
                .ours(soc_up, "-")
                .agreement(Agreement::TrendAgrees)
                .why("SOC rises while regenerating")
                .check("positive", soc_up > 0.0);
        }
        out.row(
            format!("fig12_14.recovered.{}", pct as u32),
            format!("regenerated share of wheel braking energy, {label} pedal from 20 m/s"),
        )
        .paper("(plotted, not tabulated)")
        .ours(share, "-")
        .agreement(Agreement::TrendAgrees)
        .why("stronger braking shifts the demand to friction (paper Figs. 12–14)")
        .check("within 0..1", (0.0..=1.0).contains(&share));
        if t_axis.is_empty() {
            t_axis = col(&r, Column::TS);
        }
        let fit = |mut v: Vec<f64>| {
            v.resize(t_axis.len(), f64::NAN);
            v
        };
        series_speed.push(Series { label, y: fit(col(&r, Column::SpeedKph)), color });
        let friction: Vec<f64> = col(&r, Column::FrictionForceFrontN)
            .iter()
            .zip(col(&r, Column::FrictionForceRearN))
            .map(|(f, r)| f + r)
            .collect();
        series_force.push(Series {
            label: ["regen, light", "regen, 50 %", "regen, full"][series_force.len() / 2],
            y: fit(col(&r, Column::RegenForceN)),
            color,
        });
        series_force.push(Series {
            label: ["friction, light", "friction, 50 %", "friction, full"][series_force.len() / 2],
            y: fit(friction),
            color: "#999",
        });
        series_soc.push(Series { label, y: fit(col(&r, Column::Soc)), color });
    }
    out.figures.push(Figure {
        name: "fig12_14_regen_vs_friction".into(),
        svg: chart(
            "Paper Figs. 12–14: regenerative vs friction braking force",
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
