//! The fuzzy controller (Sec. III-C, Table I, Fig. 10).

#![allow(clippy::wildcard_imports)]

use super::*;

pub(super) fn fuzzy(out: &mut Out) {
    use controller::fuzzy::{force_memberships, infer, output_membership, soc_memberships, speed_memberships};
    let colors = ["#1f77b4", "#2ca02c", "#d62728"];
    // Fig. 10(a)–(c) as the controller uses the sets: the outer ones open (1 beyond their centre).
    let sets = |x: &[f64], f: &dyn Fn(f32) -> Vec<f32>, labels: &'static [&'static str]| -> Vec<Series<'static>> {
        labels
            .iter()
            .enumerate()
            .map(|(k, &label)| Series {
                label,
                y: x.iter().map(|&v| f64::from(f(v as f32)[k])).collect(),
                color: colors[if labels.len() == 2 { k * 2 } else { k }],
            })
            .collect()
    };
    let xf: Vec<f64> = (0..=200).map(|i| i as f64 * 10.0).collect();
    out.figures.push(Figure {
        name: "fig10a_membership_force".into(),
        svg: chart(
            "Fig. 10(a): front braking force sets as used (report's bells; L open below 400 N, H above 1500 N)",
            "front braking force (N)",
            "membership (0–1)",
            &xf,
            &sets(&xf, &|v| force_memberships(v).to_vec(), &["L", "M", "H"]),
        ),
    });
    let xs: Vec<f64> = (0..=200).map(|i| i as f64 / 200.0).collect();
    out.figures.push(Figure {
        name: "fig10b_membership_soc".into(),
        svg: chart(
            "Fig. 10(b): SOC sets as used (report's bells; L open below 0.1, H above 0.85)",
            "SOC",
            "membership (0–1)",
            &xs,
            &sets(&xs, &|v| soc_memberships(v).to_vec(), &["L", "M", "H"]),
        ),
    });
    let xv: Vec<f64> = (0..=200).map(|i| i as f64 * 0.5).collect();
    out.figures.push(Figure {
        name: "fig10c_membership_speed".into(),
        svg: chart(
            "Fig. 10(c): speed sets as used (report's bells, read in km/h; L open below 12, H above 332)",
            "speed (km/h)",
            "membership (0–1)",
            &xv,
            &sets(&xv, &|v| speed_memberships(v).to_vec(), &["L", "H"]),
        ),
    });
    // Fig. 10(d): the eleven output sets (their shape is our choice; the paper's is a picture).
    let xy: Vec<f64> = (0..=400).map(|i| i as f64 / 400.0).collect();
    const MF: [&str; 11] = ["MF0", "MF1", "MF2", "MF3", "MF4", "MF5", "MF6", "MF7", "MF8", "MF9", "MF10"];
    const CYCLE: [&str; 4] = ["#1f77b4", "#2ca02c", "#d62728", "#9467bd"];
    let outputs: Vec<Series> = (0..11u8)
        .map(|k| Series {
            label: MF[usize::from(k)],
            y: xy.iter().map(|&y| f64::from(output_membership(k, y as f32))).collect(),
            color: CYCLE[usize::from(k) % 4],
        })
        .collect();
    out.figures.push(Figure {
        name: "fig10d_output_sets".into(),
        svg: chart(
            "Fig. 10(d): output sets of the regen ratio (triangles of half-width 0.1: our choice)",
            "regen ratio",
            "membership (0–1)",
            &xy,
            &outputs,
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
        svg: chart(
            "Fuzzy regen ratio vs speed at SOC 0.5 (Table I: printed low-speed half, our high-speed reading)",
            "speed (km/h)",
            "regen ratio (0–1)",
            &xv,
            &surface,
        ),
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
        svg: chart(
            "Fuzzy regen ratio vs SOC at F_front 600 N (Table I: printed low-speed half, our high-speed reading)",
            "SOC (0–1)",
            "regen ratio (0–1)",
            &xs,
            &soc_curve,
        ),
    });
    let lo = f64::from(infer(600.0, 0.5, 10.0).ratio);
    let hi = f64::from(infer(600.0, 0.5, 60.0).ratio);
    out.row("fig10.trend.speed", "fuzzy ratio at 60 km/h minus at 10 km/h (F 600 N, SOC 0.5)")
        .paper("\"when speed is high, we can increase the ratio of the regenerative braking force to the biggest value\" (Sec. III-C2)")
        .ours(hi - lo, "-")
        .agreement(Agreement::trend(hi > lo))
        .why("Mamdani inference with the report's membership sets and Table I: its low-speed half as printed, its high-speed half as we read it (printed garbled), so the trend is partly our reading")
        .check("positive", Check::Sign { positive: true });
    let mid = f64::from(infer(600.0, 0.5, 60.0).ratio);
    let edge = f64::from(infer(600.0, 0.95, 60.0).ratio.max(infer(600.0, 0.05, 60.0).ratio));
    out.row("fig10.trend.soc", "fuzzy ratio at SOC 0.5 minus the larger of SOC 0.05 and 0.95 (60 km/h)")
        .paper("below 10 % and above 90 % SOC \"the regenerative braking force should be a smaller proportion\" / \"lower\" (Sec. III-C2)")
        .ours(mid - edge, "-")
        .agreement(Agreement::trend(mid > edge))
        .why("as above; at 60 km/h the rules that fire are mostly the high-speed half, our reading")
        .check("positive", Check::Sign { positive: true });
    let (ff, soc, kph) = (400.0, 0.48, 332.0);
    let mf10 = f64::from(infer(ff, soc, kph).ratio);
    let second = Reference::at(f64::from(ff), f64::from(soc), f64::from(kph));
    let alone = Reference::centroid(&{
        let mut only = [0.0; 11];
        only[10] = 1.0;
        only
    });
    out
        .row("table1.centroid_compression", "ratio of rule (H, M, L) → MF10 at its antecedents' centres")
        .paper("MF10 = 1.0 (Sec. III-C2; that rule (H, M, L) fires MF10 is our reading of Table I's garbled half)")
        .ours(mf10, "-")
        .agreement(Agreement::Differs)
        .why(format!(
            "at SOC 0.48 only the SOC set M fires ({:.3}, L and H {:.3}); at 400 N force L fires fully and M at {:.3}; at 332 km/h speed H is {:.3}; so (H, M, L) → MF10 fires at 1 and (H, M, M) → MF9 at {:.3}. MF10's triangle is cut at the universe's edge, so alone its centroid is {alone:.3} (half a triangle), and MF9 pulls it lower",
            second.soc[1],
            second.soc[0].max(second.soc[2]),
            second.force[1],
            second.speed[1],
            second.sets[9]
        ))
        .check(
            format!("within 1e-3 of a second implementation in f64 (bells, min/max, centroid on the same 201 samples): {:.4}", second.ratio),
            Check::Near { target: second.ratio, tol: 1e-3 },
        );
}

/// The inference written again in f64 from the report's formulas, for the Table I row's check.
struct Reference {
    force: [f64; 3],
    soc: [f64; 3],
    speed: [f64; 2],
    sets: [f64; 11],
    ratio: f64,
}

impl Reference {
    fn at(ff: f64, soc: f64, kph: f64) -> Self {
        use controller::fuzzy::{FORCE, Level, RULES, SOC, SPEED};
        // gbell with open outer shoulders.
        let bell = |b: &controller::fuzzy::Bell, x: f64, open: i8| {
            let (a, bb, c) = (f64::from(b.a), f64::from(b.b), f64::from(b.c));
            if (open < 0 && x <= c) || (open > 0 && x >= c) {
                1.0
            } else {
                1.0 / (1.0 + ((x - c) / a).abs().powf(2.0 * bb))
            }
        };
        let force = [bell(&FORCE[0], ff, -1), bell(&FORCE[1], ff, 0), bell(&FORCE[2], ff, 1)];
        let socs = [bell(&SOC[0], soc, -1), bell(&SOC[1], soc, 0), bell(&SOC[2], soc, 1)];
        let speed = [bell(&SPEED[0], kph, -1), bell(&SPEED[1], kph, 1)];
        let level = |l: Level| match l {
            Level::L => 0,
            Level::M => 1,
            Level::H => 2,
        };
        let mut sets = [0.0f64; 11];
        for r in RULES {
            let w = speed[if r.speed == Level::L { 0 } else { 1 }].min(socs[level(r.soc)]).min(force[level(r.force)]);
            let k = usize::from(r.output);
            sets[k] = sets[k].max(w);
        }
        Reference { force, soc: socs, speed, sets, ratio: Self::centroid(&sets) }
    }

    /// Centroid of the max of the clipped triangles on y = i/200.
    fn centroid(sets: &[f64; 11]) -> f64 {
        let (mut num, mut den) = (0.0, 0.0);
        for i in 0..=200 {
            let y = f64::from(i) / 200.0;
            let agg =
                (0..11).map(|k| sets[k].min((1.0 - (y - k as f64 / 10.0).abs() / 0.1).max(0.0))).fold(0.0, f64::max);
            num += agg * y;
            den += agg;
        }
        num / den
    }
}

/// Table I as the controller holds it: the printed low-speed half and our reading of the
/// high-speed half, whose printed antecedents repeat.
pub fn table1_markdown() -> String {
    use controller::fuzzy::{Level, RULES};
    let name = |l: Level| match l {
        Level::L => "L",
        Level::M => "M",
        Level::H => "H",
    };
    let mut s = String::from(
        "\n## Table I as reconstructed\n\nThe low-speed rules are printed in the paper; the high-speed rules' antecedents are printed repeated, and we read their output column in the low-speed half's antecedent order.\n\n| # | speed | SOC | front force | output | source |\n|---|---|---|---|---|---|\n",
    );
    for (i, r) in RULES.iter().enumerate() {
        s.push_str(&format!(
            "| {} | {} | {} | {} | MF{} | {} |\n",
            i + 1,
            name(r.speed),
            name(r.soc),
            name(r.force),
            r.output,
            if r.speed == Level::L { "printed" } else { "reconstructed" }
        ));
    }
    s
}
