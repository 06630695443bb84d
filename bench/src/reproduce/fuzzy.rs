//! The fuzzy controller (Sec. III-C, Table I, Fig. 10).

#![allow(clippy::wildcard_imports)]

use super::*;

pub(super) fn fuzzy(out: &mut Out) {
    use controller::fuzzy::{FORCE, SOC, SPEED, infer};
    let xf: Vec<f64> = (0..=200).map(|i| i as f64 * 10.0).collect();
    let bells = |set: &[controller::fuzzy::Bell], x: &[f64], scale: f64| -> Vec<Vec<f64>> {
        set.iter().map(|b| x.iter().map(|&v| f64::from(b.eval((v * scale) as f32))).collect()).collect()
    };
    let f = bells(&FORCE, &xf, 1.0);
    out.figures.push(Figure {
        name: "fig10a_membership_force".into(),
        svg: chart(
            "Fig. 10(a): front braking force sets",
            "front braking force (N)",
            "membership",
            &xf,
            &[
                Series { label: "L", y: f[0].clone(), color: "#1f77b4" },
                Series { label: "M", y: f[1].clone(), color: "#2ca02c" },
                Series { label: "H", y: f[2].clone(), color: "#d62728" },
            ],
        ),
    });
    let xs: Vec<f64> = (0..=200).map(|i| i as f64 / 200.0).collect();
    let s = bells(&SOC, &xs, 1.0);
    out.figures.push(Figure {
        name: "fig10b_membership_soc".into(),
        svg: chart(
            "Fig. 10(b): SOC sets",
            "SOC",
            "membership",
            &xs,
            &[
                Series { label: "L", y: s[0].clone(), color: "#1f77b4" },
                Series { label: "M", y: s[1].clone(), color: "#2ca02c" },
                Series { label: "H", y: s[2].clone(), color: "#d62728" },
            ],
        ),
    });
    let xv: Vec<f64> = (0..=200).map(|i| i as f64 * 0.5).collect();
    let v = bells(&SPEED, &xv, 1.0);
    out.figures.push(Figure {
        name: "fig10c_membership_speed".into(),
        svg: chart(
            "Fig. 10(c): speed sets (read in km/h)",
            "speed (km/h)",
            "membership",
            &xv,
            &[
                Series { label: "L", y: v[0].clone(), color: "#1f77b4" },
                Series { label: "H", y: v[1].clone(), color: "#d62728" },
            ],
        ),
    });
    let surface: Vec<Series> =
        [(300.0, "#1f77b4", "F 300 N"), (850.0, "#2ca02c", "F 850 N"), (1500.0, "#d62728", "F 1500 N")]
            .iter()
            .map(|&(ff, c, l)| Series {
                label: l,
                y: xv.iter().map(|&sp| f64::from(infer(ff, 0.5, sp as f32).ratio)).collect(),
                color: c,
            })
            .collect();
    out.figures.push(Figure {
        name: "fuzzy_surface_speed".into(),
        svg: chart("Fuzzy regen ratio vs speed at SOC 0.5", "speed (km/h)", "ratio", &xv, &surface),
    });
    let soc_curve: Vec<Series> = [(10.0, "#1f77b4", "10 km/h"), (60.0, "#d62728", "60 km/h")]
        .iter()
        .map(|&(sp, c, l)| Series {
            label: l,
            y: xs.iter().map(|&so| f64::from(infer(600.0, so as f32, sp).ratio)).collect(),
            color: c,
        })
        .collect();
    out.figures.push(Figure {
        name: "fuzzy_surface_soc".into(),
        svg: chart("Fuzzy regen ratio vs SOC at F_front 600 N", "SOC", "ratio", &xs, &soc_curve),
    });
    let lo = f64::from(infer(600.0, 0.5, 10.0).ratio);
    let hi = f64::from(infer(600.0, 0.5, 60.0).ratio);
    out.row("fig10.trend.speed", "fuzzy ratio at 60 km/h minus at 10 km/h (F 600 N, SOC 0.5)")
        .paper("higher speed → more regen")
        .ours(hi - lo, "-")
        .agreement(Agreement::TrendAgrees)
        .why("Mamdani inference with the report's sets and Table I as reconstructed")
        .check("positive", hi > lo);
    let mid = f64::from(infer(600.0, 0.5, 60.0).ratio);
    let edge = f64::from(infer(600.0, 0.95, 60.0).ratio.max(infer(600.0, 0.05, 60.0).ratio));
    out.row("fig10.trend.soc", "fuzzy ratio at SOC 0.5 minus the larger of SOC 0.05 and 0.95 (60 km/h)")
        .paper("less regen at low and high SOC")
        .ours(mid - edge, "-")
        .agreement(Agreement::TrendAgrees)
        .why("as above")
        .check("positive", mid > edge);
    let mf10 = f64::from(infer(400.0, 0.48, 332.0).ratio);
    out
        .row("table1.centroid_compression", "ratio of rule (H, M, L) → MF10 at its antecedents' centres")
        .paper("1.0 (MF10)")
        .ours(mf10, "-")
        .agreement(Agreement::Differs)
        .why("the report's SOC bells overlap (M is 0.16 at SOC 0.1 and 0.25 at 0.85), so neighbouring rules fire and the centroid stays inside 0..1")
        .check("within 0.05 of 0.96", (mf10 - 0.96).abs() < 0.05);
}
