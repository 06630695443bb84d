//! The vehicle's force equations (eqs. 20–22) and the front/rear braking distribution (Sec. III-B, Figs. 9–11).

#![allow(clippy::wildcard_imports)]

use super::*;

pub(super) fn force_equations(out: &mut Out, p: &PlantParams) {
    let v = &p.vehicle;
    // Eq. (20) exactly as printed: 1325·a + 0.4009·v² + 104.
    let f_paper = 1325.0 * -3.0 + 0.4009 * 25.0 * 25.0 + 104.0;
    out.row("eq21.force.printed", "brake force at 25 m/s, −3 m/s², eq. (20) as printed")
        .paper("−3620.43 (eq. 21)")
        .ours(f_paper, "N")
        .agreement(Agreement::value((f_paper - -3620.43).abs() < 0.01))
        .why("1325·(−3) + 0.4009·25² + 104 = −3620.4375, printed truncated")
        .check("within 0.01 N of the printed −3620.43", Check::Near { target: -3620.43, tol: 0.01 });
    let f_ours_rolling = required_force_n(v, 0.4009, 25.0, -3.0);
    out.row("eq20.rolling_term", "C_r·m·g of eq. (20)")
        .paper("104 (eq. 20)")
        .ours(f_ours_rolling - (1325.0 * -3.0 + 0.4009 * 625.0), "N")
        .agreement(Agreement::value(((f_ours_rolling - (1325.0 * -3.0 + 0.4009 * 625.0)) - 104.0).abs() < 0.02))
        .why("0.008·1325·9.81 = 103.99, printed rounded")
        .check("within 0.02 N of the printed 104", Check::Near { target: 104.0, tol: 0.02 });
    let c = 0.5 * v.air_density_kgpm3 * v.drag_coefficient * v.frontal_area_m2;
    out.row("eq20.aero_coefficient", "½ρC_dA of eq. (20)")
        .paper("0.4009 (eq. 20)")
        .ours(c, "kg/m")
        .agreement(Agreement::Differs)
        .why("½·1.2·0.30·2.57 = 0.4626; the printed 0.4009 would need ρ = 1.04 kg/m³")
        .check(
            "within 1e-4 of ½ · 1.2 · 0.30 · 2.57 = 0.4626 (the paper's ρ, C_d and A, by hand)",
            Check::Near { target: 0.4626, tol: 1e-4 },
        );
    let f = required_force_n(v, c, 25.0, -3.0);
    out.row("eq21.force.consistent_coefficient", "brake force at 25 m/s, −3 m/s², with 0.4626")
        .paper("−3620.43 (eq. 21)")
        .ours(f, "N")
        .agreement(Agreement::Differs)
        .why("the consistent coefficient gives 38.5 N less braking force")
        .check(
            "within 0.1 N of −3581.9 (by hand: 1325 · (−3) + 0.4626 · 25² + 104)",
            Check::Near { target: -3581.9, tol: 0.1 },
        );
    let t = -f_paper * v.wheel_radius_m;
    out.row("eq22.torque", "brake torque F_x·r of eq. (22)")
        .paper("1080.7 (eq. 22, from 3602.43 × 0.3)")
        .ours(t, "N·m")
        .agreement(Agreement::Differs)
        .why("eq. (22) swaps digits: 3602.43 instead of eq. (21)'s 3620.43; 3620.43 × 0.3 = 1086.13")
        .check("within 0.01 of 3620.43 × 0.3 = 1086.13", Check::Near { target: 1086.13, tol: 0.01 });
}

pub(super) fn distribution(out: &mut Out, p: &PlantParams) {
    let v = &p.vehicle;
    for (z, paper) in [(0.1, 37.8), (0.3, 33.0)] {
        let (f, r) = ideal_split_n(v, z);
        let share = 100.0 * r / (f + r);
        // Second method: the rear force that eq. (12)'s I-curve pairs with this front force.
        let by_curve = 100.0 * i_curve_rear_n(v, f) / (z * v.mass_kg * v.gravity_mps2);
        out
            .row(format!("fig9.rear_share.z{z}"), format!("rear brake's share of braking on the I-curve at z = {z}"))
            .paper(format!("{paper} (Sec. IV)"))
            .ours(share, "%")
            .agreement(Agreement::Differs)
            .why("the report's geometry (h_g 0.5 m, L 2.6 m, b 1.3 m) gives (a − z·h_g)/L; the paper's shares fit a/L ≈ 0.402, h_g/L ≈ 0.24 instead")
            .check(
                format!("within 0.05 % of the share eq. (12)'s I-curve gives at the same front force ({by_curve:.2} %)"),
                Check::Near { target: by_curve, tol: 0.05 },
            );
    }
    // The geometry the paper's two shares imply.
    let hg_l = (0.378 - 0.33) / 0.2;
    let a_l = 0.378 + 0.1 * hg_l;
    out.row("fig9.fitted_geometry.a_over_l", "a/L that makes the paper's 37.8 % and 33 % exact")
        .paper("(not given)")
        .ours(a_l, "-")
        .agreement(Agreement::SelfCheck)
        .why("solved from share(z) = a/L − z·h_g/L at z = 0.1 and 0.3")
        .check("within 1e-3 of 0.402 (by hand from the two printed shares)", Check::Near { target: 0.402, tol: 1e-3 });
    out.row("fig9.fitted_geometry.hg_over_l", "h_g/L that makes the paper's shares exact")
        .paper("(not given)")
        .ours(hg_l, "-")
        .agreement(Agreement::SelfCheck)
        .why("as above; the report's is 0.5/2.6 = 0.192")
        .check("within 1e-3 of 0.24 (by hand)", Check::Near { target: 0.24, tol: 1e-3 });
    let g = v.mass_kg * v.gravity_mps2;
    let fronts: Vec<f64> = (0..=60).map(|i| i as f64 * 100.0).collect();
    let i_curve: Vec<f64> = fronts.iter().map(|&ff| i_curve_rear_n(v, ff)).collect();
    let mut series = vec![Series { label: "I-curve", y: i_curve, color: "#1f77b4" }];
    let colors = ["#2ca02c", "#ff7f0e", "#9467bd", "#8c564b"];
    for ((z, label), c) in
        [(0.1f64, "z = 0.1"), (0.3, "z = 0.3"), (0.5, "z = 0.5"), (0.7, "z = 0.7")].into_iter().zip(colors)
    {
        series.push(Series {
            label,
            y: fronts.iter().map(|f| if z * g - f >= 0.0 { z * g - f } else { f64::NAN }).collect(),
            color: c,
        });
    }
    // Paper Fig. 11's lock lines for an adhesion φ: the front wheels lock on the f-line
    // F_f = φ·(G·b + (F_f + F_r)·h_g)/L, the rear on the r-line F_r = φ·(G·a − F_f·h_g)/(L + φ·h_g).
    let (a, b, hg, l) = (v.wheelbase_m - v.cg_to_rear_axle_m, v.cg_to_rear_axle_m, v.cg_height_m, v.wheelbase_m);
    let phi = 0.6;
    let positive = |x: f64| if (0.0..=6000.0).contains(&x) { x } else { f64::NAN };
    series.push(Series {
        label: "f-line φ 0.6 (front locks)",
        y: fronts.iter().map(|&ff| positive((ff * (l - phi * hg) - phi * g * b) / (phi * hg))).collect(),
        color: "#e377c2",
    });
    series.push(Series {
        label: "r-line φ 0.6 (rear locks)",
        y: fronts.iter().map(|&ff| positive(phi * (g * a - ff * hg) / (l + phi * hg))).collect(),
        color: "#17becf",
    });
    // ECE R13 (docs/reference/plant-data.md §7): for 0.15 ≤ z ≤ 0.8 each axle may use at most
    // (z + 0.07)/0.85 of adhesion. The front axle's bound caps the front force, so it sets the
    // least rear force at each z: it is the one that binds. The rear axle's bound lies above the
    // I-curve (where both axles use the same adhesion), which the rule "front locks first" keeps
    // the rear below, so it never binds. Both resampled onto the front-force axis.
    let resample = |curve: &[(f64, f64)]| -> Vec<f64> {
        fronts
            .iter()
            .map(|&ff| {
                curve.windows(2).find(|w| (w[0].0 <= ff && ff <= w[1].0) || (w[1].0 <= ff && ff <= w[0].0)).map_or(
                    f64::NAN,
                    |w| {
                        let t = if (w[1].0 - w[0].0).abs() > 1e-9 { (ff - w[0].0) / (w[1].0 - w[0].0) } else { 0.0 };
                        w[0].1 + t * (w[1].1 - w[0].1)
                    },
                )
            })
            .collect()
    };
    let r13 = |front_axle: bool| -> Vec<(f64, f64)> {
        (15..=80)
            .map(|k| {
                let z = f64::from(k) / 100.0;
                let k_max = (z + 0.07) / 0.85;
                if front_axle {
                    let front = (k_max * g * (b + z * hg) / l).min(z * g);
                    (front, z * g - front)
                } else {
                    let rear = (k_max * g * (a - z * hg) / l).min(z * g);
                    (z * g - rear, rear)
                }
            })
            .collect()
    };
    series.push(Series { label: "R13 front bound (binds)", y: resample(&r13(true)), color: "#7f7f7f" });
    series.push(Series { label: "R13 rear bound (never binds)", y: resample(&r13(false)), color: "#c7c7c7" });
    // The strategy: below z = 0.1 all braking on the driven front axle, then the I-curve.
    let strategy = controller::Controller::new(calibration(p), Strategy::Paper);
    let light_front = strategy.distribution_n(0.099).0;
    series.push(Series {
        label: "strategy, z < 0.1",
        y: fronts.iter().map(|&ff| if ff <= f64::from(light_front) { 0.0 } else { f64::NAN }).collect(),
        color: "#000",
    });
    out.figures.push(Figure {
        name: "fig9_i_curve".into(),
        svg: chart(
            "Paper Figs. 9/11: ideal distribution, lock lines, ECE R13 and the strategy",
            "front braking force (N, magnitude)",
            "rear braking force (N, magnitude)",
            &fronts,
            &series,
        ),
    });
}
/// Rear force on the I-curve for a given front force (paper eq. 12, the report's Fig. 9 script).
fn i_curve_rear_n(v: &plant::params::VehicleParams, front_n: f64) -> f64 {
    let g = v.mass_kg * v.gravity_mps2;
    let b = v.cg_to_rear_axle_m;
    0.5 * (g / v.cg_height_m * (b * b + 4.0 * v.cg_height_m * v.wheelbase_m * front_n / g).sqrt()
        - (g * b / v.cg_height_m + 2.0 * front_n))
}
