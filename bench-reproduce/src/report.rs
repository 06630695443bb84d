//! The course report's outcomes.
//!
//! Each outcome is a grid of brakings. A grid point whose run broke a hardware limit is no
//! recovery a controller may claim: it is drawn apart in the figure, named in the row, and left
//! out of the trend the row measures.

#![allow(clippy::wildcard_imports)]

use super::*;

/// One grid point: its x, its recovered share of wheel braking energy, and its run.
struct Point {
    x: f64,
    share: f64,
    run: Sim,
}

fn passing(points: &[Point]) -> Vec<&Point> {
    points.iter().filter(|p| p.run.passed()).collect()
}

/// The grid points whose run broke a limit, for the explanation: "105 (charge_limit_exceeded_s
/// = 1.2 (max 0.02))".
fn broken_note(points: &[Point], unit: &str) -> String {
    let broken: Vec<String> = points
        .iter()
        .filter(|p| !p.run.passed())
        .map(|p| {
            let what: Vec<String> =
                p.run.broken.iter().map(|b| b.split(": ").last().unwrap_or(b).to_string()).collect();
            format!("{} {unit} ({})", p.x, what.join(", "))
        })
        .collect();
    if broken.is_empty() {
        "every grid run passed its verdicts".into()
    } else {
        format!("left out, as their runs broke a hardware limit: {}", broken.join("; "))
    }
}

/// A figure of a grid: the points whose runs passed, and apart those that broke a limit.
fn grid_figure(out: &mut Out, name: &str, title: &str, x_label: &str, points: &[Point], color: &str) {
    let x: Vec<f64> = points.iter().map(|p| p.x).collect();
    let ok: Vec<f64> = points.iter().map(|p| if p.run.passed() { p.share } else { f64::NAN }).collect();
    let bad: Vec<f64> = points.iter().map(|p| if p.run.passed() { f64::NAN } else { p.share }).collect();
    let mut series = vec![Series { label: "runs that passed every verdict", y: ok, color }];
    if bad.iter().any(|v| v.is_finite()) {
        // A lone broken point would draw nothing as a polyline: join it to its passing neighbour.
        let joined: Vec<f64> = (0..points.len())
            .map(|i| {
                let near_bad = |j: usize| points.get(j).is_some_and(|p| !p.run.passed());
                if !points[i].run.passed() || (i > 0 && near_bad(i - 1)) || near_bad(i + 1) {
                    points[i].share
                } else {
                    f64::NAN
                }
            })
            .collect();
        series.push(Series { label: "runs that broke a hardware limit: no valid recovery", y: joined, color: "#aaa" });
    }
    out.figures.push(Figure {
        name: name.into(),
        svg: chart(title, x_label, "share of wheel braking energy (0–1)", &x, &series),
    });
}

pub(super) fn outcomes(out: &mut Out, quick: bool) -> Result<(), BenchError> {
    let p = PlantParams::paper_vehicle();
    let braking = |v_kph: f64, z: f64| Profile::Braking {
        initial_speed_mps: v_kph / 3.6,
        deceleration_mps2: z * 9.81,
        cruise_s: 0.5,
    };
    let run_point = |name: String, profile: Profile, x: f64, event: Option<bench::scenario::EventSpec>| {
        let scn = scenario(&name, p.clone(), profile, None, Strategy::Paper);
        simulate(&scn, Strategy::Paper, |s| {
            s.plant.battery.initial_soc = 0.6;
            if let Some(e) = event {
                s.events.push(bench::scenario::EventSpec { at_s: Some(0.0), ..e });
            }
        })
        .map(|run| Point { x, share: metric(&run, Metric::EnergyRecoveryRatio), run })
    };

    let speeds: &[f64] = if quick { &[30.0, 60.0, 90.0] } else { &[30.0, 45.0, 60.0, 75.0, 90.0, 105.0, 120.0] };
    let by_speed: Vec<Point> = speeds
        .iter()
        .map(|&v| run_point(format!("braking from {v} km/h, z 0.2, SOC 0.6"), braking(v, 0.2), v, None))
        .collect::<Result<_, _>>()?;
    let zs: &[f64] = if quick { &[0.1, 0.3, 0.5] } else { &[0.1, 0.2, 0.3, 0.4, 0.5, 0.6] };
    let by_z: Vec<Point> = zs
        .iter()
        .map(|&z| run_point(format!("braking from 60 km/h, z {z}, SOC 0.6"), braking(60.0, z), z, None))
        .collect::<Result<_, _>>()?;

    let ok_z = passing(&by_z);
    if let (Some(first), Some(last)) = (ok_z.first(), ok_z.last()) {
        let d = last.share - first.share;
        out.row(
            "report.outcome1.decel",
            format!("recovered share at z = {} minus at z = {} (60 km/h, SOC 0.6)", last.x, first.x),
        )
        .paper("(report, Outcomes) \"extremely aggressive decelerations shift more of the braking demand to friction brakes\"")
        .ours(d, "-")
        .agreement(Agreement::trend(d < 0.0))
        .on(&[&first.run, &last.run])
        .why(format!(
            "shares {:?} at z {:?}; {}",
            by_z.iter().map(|p| (p.share * 1000.0).round() / 1000.0).collect::<Vec<_>>(),
            zs,
            broken_note(&by_z, "")
        ))
        .check("negative", Check::Sign { positive: false });
    }
    let ok_v = passing(&by_speed);
    if let Some(top) = ok_v.last() {
        let best = ok_v.iter().copied().fold(*top, |b, p| if p.share > b.share { p } else { b });
        let d = top.share - best.share;
        out.row(
            "report.outcome1.speed",
            format!("recovered share at the highest initial speed whose run passed ({} km/h) minus the largest share (z = 0.2, SOC 0.6)", top.x),
        )
        .paper("(report, Outcome 1) \"higher initial speeds recover a larger fraction\", until the limits saturate it")
        .ours(d, "-")
        .agreement(if d < -0.005 { Agreement::Differs } else { Agreement::StatedTrend })
        .on(&[&top.run, &best.run])
        .why(format!(
            "shares {:?} at {:?} km/h, the largest at {} km/h: the share rises from 30 km/h, where the EMF is too low to push much current into the pack, and falls again past it rather than levelling off, as the pack's charge limit (≈ 145 A at SOC 0.6) caps the regen power while the braking power grows with speed; {}. Above base speed (89 km/h at this SOC) the diodes rectify whatever the controller asks, and the pack takes more than its charge limit",
            by_speed.iter().map(|p| (p.share * 1000.0).round() / 1000.0).collect::<Vec<_>>(),
            speeds,
            best.x,
            broken_note(&by_speed, "km/h")
        ))
        .check("negative: the share falls beyond its best speed", Check::Sign { positive: false });
    }
    // Battery resistance (K) and current limits: one braking event from SOC 0.6 with a plant
    // event applied at t = 0.
    let scales: &[f64] = if quick { &[1.0, 2.0, 3.0] } else { &[1.0, 1.5, 2.0, 2.5, 3.0] };
    let by_r: Vec<Point> = scales
        .iter()
        .map(|&k| {
            let e = bench::scenario::EventSpec { battery_resistance_scale: Some(k), ..Default::default() };
            run_point(format!("60 km/h, z 0.2, SOC 0.6, pack resistance × {k}"), braking(60.0, 0.2), k, Some(e))
        })
        .collect::<Result<_, _>>()?;
    let ok_r = passing(&by_r);
    if let (Some(first), Some(last)) = (ok_r.first(), ok_r.last()) {
        let d = last.share - first.share;
        out.row(
            "report.outcome2.resistance",
            format!("recovered share with {}× pack resistance minus with {}× (60 km/h, z = 0.2)", last.x, first.x),
        )
        .paper("(report, Outcome 2) high battery resistance limits the boost and the recovery")
        .ours(d, "-")
        .agreement(Agreement::trend(d < 0.0))
        .on(&[&first.run, &last.run])
        .why(format!(
            "pack resistance scaled by an event; K = R/R_b falls, but the headroom current (V_max − V_oc)/R_b falls with it; {}",
            broken_note(&by_r, "×")
        ))
        .check("negative", Check::Sign { positive: false });
    }
    let limits: &[f64] = if quick { &[20.0, 100.0, 200.0] } else { &[20.0, 50.0, 100.0, 150.0, 200.0] };
    let by_i: Vec<Point> = limits
        .iter()
        .map(|&a| {
            let e = bench::scenario::EventSpec { max_charge_a: Some(a), ..Default::default() };
            run_point(format!("60 km/h, z 0.2, SOC 0.6, BMS charge limit {a} A"), braking(60.0, 0.2), a, Some(e))
        })
        .collect::<Result<_, _>>()?;
    let ok_i = passing(&by_i);
    if let (Some(first), Some(last)) = (ok_i.first(), ok_i.last()) {
        let d = last.share - first.share;
        out.row(
            "report.outcome2.current_limit",
            format!("recovered share with a {} A BMS charge limit minus with {} A (60 km/h, z = 0.2)", last.x, first.x),
        )
        .paper("(report, Outcome 2) current limits cap the recovery")
        .ours(d, "-")
        .agreement(Agreement::trend(d > 0.0))
        .on(&[&first.run, &last.run])
        .why(format!(
            "BMS limit overridden by an event; a limit above what the cells' voltage headroom allows lets the terminal exceed its maximum; {}",
            broken_note(&by_i, "A")
        ))
        .check("positive", Check::Sign { positive: true });
    }
    grid_figure(
        out,
        "report_outcome2_resistance",
        "Report outcome 2: recovered share vs pack resistance (60 km/h, z = 0.2, SOC 0.6)",
        "pack resistance (× nominal)",
        &by_r,
        "#8c564b",
    );
    grid_figure(
        out,
        "report_outcome2_current_limit",
        "Report outcome 2: recovered share vs BMS charge limit (60 km/h, z = 0.2, SOC 0.6)",
        "BMS charge limit (A)",
        &by_i,
        "#9467bd",
    );
    grid_figure(
        out,
        "report_outcome_speed",
        "Report outcome 1: recovered share vs initial speed (z = 0.2, SOC 0.6)",
        "initial speed (km/h)",
        &by_speed,
        "#2ca02c",
    );
    grid_figure(
        out,
        "report_outcome_decel",
        "Report outcome 1: recovered share vs braking strength (60 km/h, SOC 0.6)",
        "braking strength z (deceleration / g)",
        &by_z,
        "#d62728",
    );
    Ok(())
}
