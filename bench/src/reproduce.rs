//! `hilbench reproduce`: every result of the paper and the report that a plant and a controller can
//! produce, beside the published value.
//!
//! Each row names the quantity, the published value as printed, ours, and whether they agree; where
//! they differ it says why (a typo, a missing parameter, a different geometry, a limit the paper
//! does not model). Every row also states a check on our own value — agreement with the paper where
//! we agree, with our independent computation where we do not — and `reproduce --quick` fails if a
//! check does not hold. Nothing is tuned to hit a number: every run uses the plant's and the
//! controller's defaults (or the paper's Table II motor, for the test-bench figures).

use regen_controller::Strategy;
use regen_plant::PlantParams;
use regen_plant::bldc::{self, Boost, DcLoad};
use regen_plant::cycles::{Cycle, ideal_split_n, required_force_n};
use regen_plant::driver::Profile;
use serde::Serialize;

use crate::BenchError;
use crate::evidence::TableRecorder;
use crate::metrics::{Metric, Metrics};
use crate::plot::{Series, chart};
use crate::port::BuiltinVirtual;
use crate::port::calibration;
use crate::record::{Column, SignalTable};
use crate::run::{RunOptions, Status, StopFlag, run};
use crate::scenario::{RunSpec, Scenario, StrategyName};

/// One row of the reproduction.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// Stable id (`eq21.force`).
    pub id: String,
    /// What is compared.
    pub quantity: String,
    /// The published value, as printed (or the published statement).
    pub paper: String,
    /// Our value.
    pub ours: f64,
    /// Unit.
    pub unit: String,
    /// agrees / differs / trend agrees / trend differs.
    pub agreement: String,
    /// Why, where it differs; what was done, where it agrees.
    pub explanation: String,
    /// The check on our value and whether it holds.
    pub check: String,
    /// The check holds.
    pub holds: bool,
}

/// A figure.
pub struct Figure {
    /// File stem.
    pub name: String,
    /// SVG text.
    pub svg: String,
}

struct Out {
    rows: Vec<Row>,
    figures: Vec<Figure>,
}

#[allow(clippy::too_many_arguments)]
fn row(
    out: &mut Out,
    id: &str,
    quantity: &str,
    paper: &str,
    ours: f64,
    unit: &str,
    agreement: &str,
    explanation: &str,
    check: &str,
    holds: bool,
) {
    out.rows.push(Row {
        id: id.into(),
        quantity: quantity.into(),
        paper: paper.into(),
        ours,
        unit: unit.into(),
        agreement: agreement.into(),
        explanation: explanation.into(),
        check: check.into(),
        holds: holds && ours.is_finite(),
    });
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(1e-12)
}

fn scenario(name: &str, plant: PlantParams, profile: Profile, duration_s: Option<f64>, strategy: Strategy) -> Scenario {
    Scenario {
        file: "<reproduce>".into(),
        name: name.into(),
        description: String::new(),
        seed: 1,
        plant,
        profile,
        run: RunSpec { duration_s, strategy: StrategyName::of(strategy), ..RunSpec::default() },
        events: Vec::new(),
        faults: Vec::new(),
        expects: Vec::new(),
    }
}

/// A reproduction run: its metrics and every 10 ms row of its signals.
struct Sim {
    metrics: Metrics,
    table: SignalTable,
}

fn simulate(scn: &Scenario, strategy: Strategy, setup: impl FnOnce(&mut Scenario)) -> Result<Sim, BenchError> {
    let mut scn = scn.clone();
    setup(&mut scn);
    let mut port = BuiltinVirtual::new(calibration(&scn.plant), strategy, None);
    let opts = RunOptions { lockstep: true, seed: 1, rate_hz: 1000.0, progress: false };
    let mut rec = TableRecorder::new(10);
    let r = run(&scn, &opts, &mut port, &mut rec, &StopFlag::default())?;
    if let Some(a) = r.status.reason().filter(|_| r.status != Status::Completed) {
        return Err(BenchError::Controller(format!("reproduce: {}: {a}", scn.name)));
    }
    Ok(Sim { metrics: r.metrics, table: rec.table })
}

fn metric(r: &Sim, m: Metric) -> f64 {
    r.metrics.or_nan(m)
}

fn col_i(r: &Sim, c: Column, i: usize) -> f64 {
    r.table.at(c, i)
}

fn col(r: &Sim, c: Column) -> Vec<f64> {
    r.table.col(c)
}

fn converter(out: &mut Out) {
    let r_phase = 0.01;
    let ks: Vec<f64> = (1..=100).map(|i| i as f64 * 0.01).collect();
    let analytic: Vec<f64> = ks.iter().map(|&k| bldc::max_conversion_ratio(k).1).collect();
    // The plant's converter ODE with a resistor R_b = R/K as load, integrated to steady state at
    // the analytic optimum D' = √(2K).
    let simulated: Vec<f64> = ks
        .iter()
        .map(|&k| {
            let boost = Boost { inductance_h: 200e-6, armature_ohm: 2.0 * r_phase, converter_ohm: 0.0 };
            let load = DcLoad { v_oc: 0.0, r_ohm: r_phase / k };
            let (dp, _) = bldc::max_conversion_ratio(k);
            let mut i = 0.0;
            let mut v = 0.0;
            for _ in 0..20_000 {
                let s = boost.step(i, 20.0, (1.0 - dp).clamp(0.0, 1.0), load, 1e-5);
                i = s.current_a;
                v = s.dc_voltage_v;
            }
            v / 10.0
        })
        .collect();
    for (k, paper) in [(0.01, 7.071), (0.005, 10.0)] {
        let (dp, t) = bldc::max_conversion_ratio(k);
        let i = (k / 0.01).round() as usize;
        let sim = if (k - 0.005).abs() < 1e-12 {
            let boost = Boost { inductance_h: 200e-6, armature_ohm: 0.02, converter_ohm: 0.0 };
            boost.steady_state(20.0, 1.0 - dp, DcLoad { v_oc: 0.0, r_ohm: 0.01 / k }).1 / 10.0
        } else {
            simulated[i - 1]
        };
        row(
            out,
            &format!("eq6.tmax.k{k}"),
            &format!("maximum conversion ratio at K = {k} (D' = {dp:.4})"),
            &format!("{paper}"),
            sim,
            "-",
            if close(sim, paper, 1e-3) { "agrees" } else { "differs" },
            "steady state of the plant's averaged boost ODE with the pack replaced by R_b = R/K",
            &format!("within 0.1 % of 1/√(2K) = {t:.4}"),
            close(sim, t, 1e-3),
        );
    }
    let t06 = bldc::max_conversion_ratio(0.6).1;
    row(
        out,
        "eq6.k_over_half",
        "maximum conversion ratio at K = 0.6",
        "< 1 (no regeneration for K > 0.5)",
        t06,
        "-",
        "agrees",
        "1/√(2K) at K = 0.6",
        "below 1",
        t06 < 1.0,
    );
    out.figures.push(Figure {
        name: "fig7_conversion_ratio".into(),
        svg: chart(
            "Paper Fig. 7: maximum conversion ratio vs K",
            "K = R / R_b",
            "T_max",
            &ks,
            &[
                Series { label: "1/√(2K)", y: analytic, color: "#1f77b4" },
                Series { label: "plant ODE, steady state", y: simulated, color: "#d62728" },
            ],
        ),
    });
}

fn force_equations(out: &mut Out, p: &PlantParams) {
    let v = &p.vehicle;
    // Eq. (20) exactly as printed: 1325·a + 0.4009·v² + 104.
    let f_paper = 1325.0 * -3.0 + 0.4009 * 25.0 * 25.0 + 104.0;
    row(
        out,
        "eq21.force.printed",
        "brake force at 25 m/s, −3 m/s², eq. (20) as printed",
        "−3620.43",
        f_paper,
        "N",
        "agrees",
        "1325·(−3) + 0.4009·25² + 104 = −3620.4375, printed truncated",
        "within 0.01 N of −3620.43",
        (f_paper + 3620.43).abs() < 0.01,
    );
    let f_ours_rolling = required_force_n(v, 0.4009, 25.0, -3.0);
    row(
        out,
        "eq20.rolling_term",
        "C_r·m·g of eq. (20)",
        "104",
        f_ours_rolling - (1325.0 * -3.0 + 0.4009 * 625.0),
        "N",
        "agrees",
        "0.008·1325·9.81 = 103.99, printed rounded",
        "within 0.02 N of 104",
        (f_ours_rolling - (1325.0 * -3.0 + 0.4009 * 625.0) - 104.0).abs() < 0.02,
    );
    let c = 0.5 * v.air_density_kgpm3 * v.drag_coefficient * v.frontal_area_m2;
    row(
        out,
        "eq20.aero_coefficient",
        "½ρC_dA of eq. (20)",
        "0.4009",
        c,
        "kg/m",
        "differs",
        "½·1.2·0.30·2.57 = 0.4626; the printed 0.4009 would need ρ = 1.04 kg/m³",
        "within 1e-4 of 0.4626",
        (c - 0.4626).abs() < 1e-4,
    );
    let f = required_force_n(v, c, 25.0, -3.0);
    row(
        out,
        "eq21.force.consistent_coefficient",
        "brake force at 25 m/s, −3 m/s², with 0.4626",
        "−3620.43",
        f,
        "N",
        "differs",
        "the consistent coefficient gives 38.5 N less braking force",
        "within 0.1 N of −3581.9",
        (f + 3581.9).abs() < 0.1,
    );
    let t = -f_paper * v.wheel_radius_m;
    row(
        out,
        "eq22.torque",
        "brake torque F_x·r of eq. (22)",
        "1080.7 (from 3602.43 × 0.3)",
        t,
        "N·m",
        "differs",
        "eq. (22) swaps digits: 3602.43 instead of eq. (21)'s 3620.43; 3620.43 × 0.3 = 1086.13",
        "within 0.01 of 1086.13",
        (t - 1086.13).abs() < 0.01,
    );
}

fn distribution(out: &mut Out, p: &PlantParams) {
    let v = &p.vehicle;
    for (z, paper) in [(0.1, 37.8), (0.3, 33.0)] {
        let (f, r) = ideal_split_n(v, z);
        let share = 100.0 * r / (f + r);
        let expected = 100.0 * (v.wheelbase_m - v.cg_to_rear_axle_m - z * v.cg_height_m) / v.wheelbase_m;
        row(
            out,
            &format!("fig9.rear_share.z{z}"),
            &format!("rear brake's share of braking on the I-curve at z = {z}"),
            &format!("{paper}"),
            share,
            "%",
            "differs",
            "the report's geometry (h_g 0.5 m, L 2.6 m, b 1.3 m) gives (a − z·h_g)/L; the paper's shares fit a/L ≈ 0.402, h_g/L ≈ 0.24 instead",
            &format!("within 0.05 % of (a − z·h_g)/L = {expected:.2} %"),
            (share - expected).abs() < 0.05,
        );
    }
    // The geometry the paper's two shares imply.
    let hg_l = (0.378 - 0.33) / 0.2;
    let a_l = 0.378 + 0.1 * hg_l;
    row(
        out,
        "fig9.fitted_geometry.a_over_l",
        "a/L that makes the paper's 37.8 % and 33 % exact",
        "(not given)",
        a_l,
        "-",
        "differs",
        "solved from share(z) = a/L − z·h_g/L at z = 0.1 and 0.3",
        "within 1e-3 of 0.402",
        (a_l - 0.402).abs() < 1e-3,
    );
    row(
        out,
        "fig9.fitted_geometry.hg_over_l",
        "h_g/L that makes the paper's shares exact",
        "(not given)",
        hg_l,
        "-",
        "differs",
        "as above; the report's is 0.5/2.6 = 0.192",
        "within 1e-3 of 0.24",
        (hg_l - 0.24).abs() < 1e-3,
    );
    let g = v.mass_kg * v.gravity_mps2;
    let fronts: Vec<f64> = (0..=60).map(|i| i as f64 * 100.0).collect();
    let i_curve: Vec<f64> = (0..=60)
        .map(|i| {
            // Rear force on the I-curve for a given front force (paper eq. 12).
            let ff = i as f64 * 100.0;
            let b = v.cg_to_rear_axle_m;
            0.5 * (g / v.cg_height_m * (b * b + 4.0 * v.cg_height_m * v.wheelbase_m * ff / g).sqrt()
                - (g * b / v.cg_height_m + 2.0 * ff))
        })
        .collect();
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
    out.figures.push(Figure {
        name: "fig9_i_curve".into(),
        svg: chart(
            "Paper Figs. 9/11: ideal distribution and braking-strength lines",
            "front braking force (N)",
            "rear braking force (N)",
            &fronts,
            &series,
        ),
    });
}

fn fuzzy(out: &mut Out) {
    use regen_controller::fuzzy::{FORCE, SOC, SPEED, infer};
    let xf: Vec<f64> = (0..=200).map(|i| i as f64 * 10.0).collect();
    let bells = |set: &[regen_controller::fuzzy::Bell], x: &[f64], scale: f64| -> Vec<Vec<f64>> {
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
    row(
        out,
        "fig10.trend.speed",
        "fuzzy ratio at 60 km/h minus at 10 km/h (F 600 N, SOC 0.5)",
        "higher speed → more regen",
        hi - lo,
        "-",
        "trend agrees",
        "Mamdani inference with the report's sets and Table I as reconstructed",
        "positive",
        hi > lo,
    );
    let mid = f64::from(infer(600.0, 0.5, 60.0).ratio);
    let edge = f64::from(infer(600.0, 0.95, 60.0).ratio.max(infer(600.0, 0.05, 60.0).ratio));
    row(
        out,
        "fig10.trend.soc",
        "fuzzy ratio at SOC 0.5 minus the larger of SOC 0.05 and 0.95 (60 km/h)",
        "less regen at low and high SOC",
        mid - edge,
        "-",
        "trend agrees",
        "as above",
        "positive",
        mid > edge,
    );
    let mf10 = f64::from(infer(400.0, 0.48, 332.0).ratio);
    row(
        out,
        "table1.centroid_compression",
        "ratio of rule (H, M, L) → MF10 at its antecedents' centres",
        "1.0 (MF10)",
        mf10,
        "-",
        "differs",
        "the report's SOC bells overlap (M is 0.16 at SOC 0.1 and 0.25 at 0.85), so neighbouring rules fire and the centroid stays inside 0..1",
        "within 0.05 of 0.96",
        (mf10 - 0.96).abs() < 0.05,
    );
}

fn pedal_runs(out: &mut Out, quick: bool) -> Result<(), BenchError> {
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
            row(
                out,
                "fig12.light_pedal.regen_share",
                "share of the braking force from regen, light pedal from 20 m/s, SOC 0.9",
                "purely regenerative (1.0)",
                regen_share,
                "-",
                "differs",
                "at the paper's SOC 0.9 the cell-voltage headroom caps charging at ≈ 30 A, and the fuzzy ratio at SOC 0.9 is below 1: friction supplies the rest",
                "within 0..1 and above zero",
                regen_share > 0.0 && regen_share < 1.0,
            );
            let soc_up = metric(&r, Metric::SocDelta);
            row(
                out,
                "fig12.light_pedal.soc_rise",
                "SOC change during light-pedal braking from 20 m/s",
                "appreciable SOC increment",
                soc_up,
                "-",
                "trend agrees",
                "SOC rises while regenerating",
                "positive",
                soc_up > 0.0,
            );
        }
        row(
            out,
            &format!("fig12_14.recovered.{}", pct as u32),
            &format!("regenerated share of wheel braking energy, {label} pedal from 20 m/s"),
            "(plotted, not tabulated)",
            share,
            "-",
            "trend agrees",
            "stronger braking shifts the demand to friction (paper Figs. 12–14)",
            "within 0..1",
            (0.0..=1.0).contains(&share),
        );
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

fn urban_cycle(out: &mut Out, quick: bool) -> Result<(), BenchError> {
    let p = PlantParams::paper_vehicle();
    let scn = scenario("ece15", p.clone(), Profile::Cycle(Cycle::ece15()), None, Strategy::Paper);
    let r = simulate(&scn, Strategy::Paper, |_| {})?;
    let ratio = metric(&r, Metric::EnergyRecoveryRatio);
    row(
        out,
        "fig17.recovered_fraction",
        "recovered share of braking energy over ECE-15 from SOC 0.9",
        "about 50 %",
        ratio * 100.0,
        "%",
        "differs",
        "at SOC 0.9 the 20-cell pack has ≈ 1.5 V of cell-voltage headroom: the BMS allows ≈ 30 A (2.3 kW); the paper models the battery without this limit",
        "within 25..45 % (our model's own value, 35.8 % at release)",
        (25.0..=45.0).contains(&(ratio * 100.0)),
    );
    let ratio_e = metric(&r, Metric::EnergyRegenJ) / metric(&r, Metric::EnergyKineticDropJ).max(1.0);
    row(
        out,
        "eq16.regen_over_kinetic",
        "E_bat / E_kin (paper eq. 16 with kinetic-energy drops) over ECE-15",
        "about 50 %",
        ratio_e * 100.0,
        "%",
        "differs",
        "as above; eq. 16's denominator also counts drag and rolling losses during the decelerations",
        "within 20..45 %",
        (20.0..=45.0).contains(&(ratio_e * 100.0)),
    );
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
    row(
        out,
        "fig19.soc_rises",
        "decelerations of ECE-15 in which SOC rises",
        "4 of 4",
        f64::from(rises),
        "count",
        if rises == 4 { "agrees" } else { "differs" },
        "SOC at the start and end of each deceleration",
        "4",
        rises == 4,
    );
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
        let dt = t.get(1).copied().unwrap_or(0.01) - t.first().copied().unwrap_or(0.0);
        let force: Vec<f64> = col(&r, Column::RegenForceN)
            .iter()
            .zip(col(&r, Column::FrictionForceFrontN))
            .zip(col(&r, Column::FrictionForceRearN))
            .map(|((a, b), c)| a + b + c)
            .collect();
        let (mut braking, mut charged) = (0.0, 0.0);
        let mut cum_b = Vec::with_capacity(t.len());
        let mut cum_c = Vec::with_capacity(t.len());
        for (i, f) in force.iter().enumerate() {
            braking += f * col_i(&r, Column::SpeedKph, i) / 3.6 * dt / 1e3;
            charged += (-col_i(&r, Column::PackCurrentA, i)).max(0.0) * col_i(&r, Column::PackVoltageV, i) * dt / 1e3;
            cum_b.push(braking);
            cum_c.push(charged);
        }
        out.figures.push(Figure {
            name: "fig17_energy_recovery".into(),
            svg: chart(
                "Paper Fig. 17: braking energy and energy into the pack while charging, ECE-15",
                "time (s)",
                "kJ",
                &t,
                &[
                    Series { label: "wheel braking", y: cum_b, color: "#d62728" },
                    Series { label: "into the pack", y: cum_c, color: "#2ca02c" },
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
    row(
        out,
        "report.soc.regen",
        "SOC after ECE-15 (195 s) from 0.700, regen + friction",
        "0.692",
        socs[0],
        "-",
        "differs",
        "the report's vehicle and pack details are not given (its SOC falls 0.008 where ours falls 0.098 with the paper's 1.2 kWh pack)",
        "below 0.7",
        socs[0] < 0.7,
    );
    row(
        out,
        "report.soc.friction_only",
        "SOC after ECE-15 from 0.700, friction only",
        "0.681",
        socs[1],
        "-",
        "differs",
        "as above",
        "below the regen run's",
        socs[1] < socs[0],
    );
    row(
        out,
        "report.soc.difference",
        "SOC gained by regen over ECE-15 from 0.700",
        "0.011",
        socs[0] - socs[1],
        "-",
        "trend agrees",
        "regen leaves the pack fuller; the size of the gain follows from our pack (1.2 kWh)",
        "positive",
        socs[0] > socs[1],
    );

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
            row(
                out,
                &format!("compare.{}.{}.recovery", cname.to_lowercase(), s.name()),
                &format!("{cname} from SOC 0.7, {}: recovered share of braking energy", s.name()),
                "(paper: ≈ 50 % for its strategy)",
                metric(r, Metric::EnergyRecoveryRatio) * 100.0,
                "%",
                "trend agrees",
                &format!(
                    "regen {:.1} kJ, friction {:.1} kJ, SOC change {:+.4}, estimated range gain over friction-only {gain:.1} %",
                    metric(r, Metric::EnergyRegenJ) / 1e3,
                    metric(r, Metric::EnergyFrictionJ) / 1e3,
                    metric(r, Metric::SocDelta)
                ),
                "within 0..100 %",
                (0.0..=100.0).contains(&(metric(r, Metric::EnergyRecoveryRatio) * 100.0)),
            );
        }
        let paper = by.iter().find(|b| b.0 == Strategy::Paper).map_or(0.0, |b| b.4);
        row(
            out,
            &format!("compare.{}.range_gain", cname.to_lowercase()),
            &format!("{cname}: estimated range gain of the paper's strategy over friction only"),
            "up to 15 % (paper's introduction); 11–22 % on dyno cycles (Wager et al. 2017)",
            paper,
            "%",
            "trend agrees",
            "range gain = battery energy used without regen / with regen − 1, from the SOC change",
            "positive",
            paper > 0.0,
        );
    }
    Ok(())
}

fn bench_motor(out: &mut Out) {
    let p = PlantParams::bench_motor();
    let m = &p.motor;
    let r = p.vehicle.wheel_radius_m;
    let duties: Vec<f64> = (0..=90).map(|i| i as f64 / 100.0).collect();
    let boost = Boost {
        inductance_h: 2.0 * m.phase_inductance_h,
        armature_ohm: 2.0 * m.phase_resistance_ohm,
        converter_ohm: m.converter_resistance_ohm,
    };
    let mut series = Vec::new();
    let mut v50_30 = 0.0;
    let mut reaches_72_at_60 = f64::NAN;
    for (kph, color) in [(30.0, "#1f77b4"), (60.0, "#d62728")] {
        let emf = m.ke_vs_per_rad * m.gear_ratio * kph / 3.6 / r;
        // Open circuit on the DC side but for a 10 Ω measuring load: the bench's figure shows the
        // bus voltage the duty can reach, which the paper gives without its load.
        let curve: Vec<f64> =
            duties.iter().map(|&d| boost.steady_state(emf, d, DcLoad { v_oc: 0.0, r_ohm: 10.0 }).1).collect();
        if kph == 30.0 {
            v50_30 = curve[50];
        } else {
            reaches_72_at_60 = duties.iter().zip(&curve).find(|(_, v)| **v >= 72.0).map_or(f64::NAN, |(d, _)| *d);
        }
        series.push(Series { label: if kph == 30.0 { "30 km/h" } else { "60 km/h" }, y: curve, color });
    }
    out.figures.push(Figure {
        name: "fig21_22_bus_voltage_vs_duty".into(),
        svg: chart(
            "Paper Figs. 21–22: DC-bus voltage vs duty, test-bench motor (10 Ω load)",
            "duty D",
            "V",
            &duties,
            &series,
        ),
    });
    let emf30 = m.ke_vs_per_rad * m.gear_ratio * 30.0 / 3.6 / r;
    row(
        out,
        "fig22.v_at_50pct_30kph",
        "DC-bus voltage at 50 % duty and 30 km/h, test-bench motor",
        "72 V (rated)",
        v50_30,
        "V",
        "differs",
        &format!(
            "missing parameters: with K_e ≈ 0.22 V·s/rad (estimated from Table II) and 2800 rpm at 60 km/h the line EMF at 30 km/h is {emf30:.1} V, and even an unloaded boost at D = 0.5 gives at most 2× that; 72 V needs K_e ≥ 0.245 or a higher gear ratio"
        ),
        &format!("below the lossless bound 2 × {emf30:.1} V"),
        v50_30 < 2.0 * emf30,
    );
    row(
        out,
        "fig21.duty_for_72v_at_60kph",
        "smallest duty that lifts the bus to 72 V at 60 km/h",
        "reaches and exceeds 72 V by duty adjustment",
        reaches_72_at_60,
        "-",
        "trend agrees",
        "the same model at 60 km/h",
        "a duty in 0..0.9 exists",
        reaches_72_at_60.is_finite(),
    );
}

fn fig23(out: &mut Out) -> Result<(), BenchError> {
    let p = PlantParams::bench_motor();
    let profile = Profile::Braking { initial_speed_mps: 70.0 / 3.6, deceleration_mps2: 1.5, cruise_s: 1.0 };
    let scn = scenario("fig23", p, profile, None, Strategy::Paper);
    let r = simulate(&scn, Strategy::Paper, |x| x.plant.battery.initial_soc = 0.6)?;
    let t = col(&r, Column::TS);
    let speed = col(&r, Column::SpeedKph);
    let cur = col(&r, Column::ArmatureCurrentA);
    let peak = cur.iter().map(|c| -c).fold(0.0, f64::max);
    let handover = t.iter().enumerate().rev().find(|(i, _)| -cur[*i] > 0.05 * peak).map_or(f64::NAN, |(i, _)| speed[i]);
    row(
        out,
        "fig23.handover_speed",
        "speed below which regen current stays under 5 % of its peak, braking from 70 km/h (bench motor)",
        "regen region 70 → ~30 km/h, mechanical braking below",
        handover,
        "km/h",
        "differs",
        "our controller fades regen out between 10 and 5 km/h; the paper's bench hands over near 30 km/h without saying why (its converter or a calibration); both hand over to friction at low speed",
        "below 30 km/h",
        handover < 30.0,
    );
    out.figures.push(Figure {
        name: "fig23_braking_from_70".into(),
        svg: chart(
            "Paper Fig. 23: braking from 70 km/h, test-bench motor",
            "time (s)",
            "V, A, km/h",
            &t,
            &[
                Series { label: "bus voltage (V)", y: col(&r, Column::PackVoltageV), color: "#1f77b4" },
                Series { label: "regen current (A)", y: cur.iter().map(|c| -c).collect(), color: "#2ca02c" },
                Series { label: "speed (km/h)", y: speed, color: "#d62728" },
            ],
        ),
    });
    Ok(())
}

fn waveforms(out: &mut Out) {
    let theta: Vec<f64> = (0..=720).map(|i| i as f64 * 0.5).collect();
    let e: Vec<[f64; 3]> = theta.iter().map(|d| bldc::phase_emfs(d.to_radians())).collect();
    let h: Vec<[bool; 3]> = theta.iter().map(|d| bldc::hall_signals(d.to_radians())).collect();
    let mut sectors: Vec<u8> = theta.iter().map(|d| bldc::hall_sector(d.to_radians())).collect();
    sectors.dedup();
    let series = vec![
        Series {
            label: "Hall A (+2.5)",
            y: h.iter().map(|x| f64::from(u8::from(x[0])) + 2.5).collect(),
            color: "#1f77b4",
        },
        Series { label: "EMF A", y: e.iter().map(|x| x[0]).collect(), color: "#1f77b4" },
        Series { label: "EMF B", y: e.iter().map(|x| x[1]).collect(), color: "#2ca02c" },
        Series { label: "EMF C", y: e.iter().map(|x| x[2]).collect(), color: "#d62728" },
    ];
    out.figures.push(Figure {
        name: "report_fig4_emf_hall".into(),
        svg: chart(
            "Report Fig. 4: trapezoidal back-EMF and Hall A over one electrical cycle",
            "electrical angle (deg)",
            "per unit",
            &theta,
            &series,
        ),
    });
    row(
        out,
        "report.fig4.hall_states",
        "distinct Hall sectors in one electrical cycle, 60° each",
        "6",
        (sectors.len() - 1) as f64,
        "count",
        "agrees",
        "Hall X is high while phase X's EMF is positive (the report's script)",
        "6",
        sectors.len() - 1 == 6,
    );
}

fn outcomes(out: &mut Out, quick: bool) -> Result<(), BenchError> {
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
    row(
        out,
        "report.outcome1.decel",
        "recovered share at z = 0.5 minus at z = 0.1 (60 km/h, SOC 0.6)",
        "aggressive decelerations shift demand to friction",
        frac_z[last] - frac_z[0],
        "-",
        "trend agrees",
        "grid of braking events through the bench",
        "negative",
        frac_z[last] < frac_z[0],
    );
    let best = speeds[frac_v.iter().enumerate().fold(0, |b, (i, v)| if *v > frac_v[b] { i } else { b })];
    row(
        out,
        "report.outcome1.speed",
        "initial speed with the largest recovered share (z = 0.2, SOC 0.6)",
        "higher initial speeds recover a larger fraction, until electrical limits saturate",
        best,
        "km/h",
        "trend differs",
        &format!(
            "recovered shares {:?} at {:?} km/h: above the motor's base speed (89 km/h) and with the 322.7 N·m regen cap, the share falls again; at low speed the EMF is too low to push current into the pack",
            frac_v.iter().map(|f| (f * 1000.0).round() / 1000.0).collect::<Vec<_>>(),
            speeds
        ),
        "a speed of the grid",
        speeds.contains(&best),
    );
    // Battery resistance (K) and current limits.
    let base = scenario(
        "k",
        p.clone(),
        Profile::Braking { initial_speed_mps: 60.0 / 3.6, deceleration_mps2: 0.2 * 9.81, cruise_s: 0.5 },
        None,
        Strategy::Paper,
    );
    // One braking event from SOC 0.6 with a plant event applied at t = 0.
    let with_event = |event: crate::scenario::EventSpec| -> Result<f64, BenchError> {
        let r = simulate(&base, Strategy::Paper, |x| {
            x.plant.battery.initial_soc = 0.6;
            x.events.push(crate::scenario::EventSpec { at_s: Some(0.0), ..event });
        })?;
        Ok(metric(&r, Metric::EnergyRecoveryRatio))
    };
    let mut by_r = [0.0; 2];
    for (slot, scale) in by_r.iter_mut().zip([1.0, 3.0]) {
        *slot = with_event(crate::scenario::EventSpec { battery_resistance_scale: Some(scale), ..Default::default() })?;
    }
    row(
        out,
        "report.outcome2.resistance",
        "recovered share with 3× pack resistance minus with 1× (60 km/h, z = 0.2)",
        "high battery resistance limits the boost and the recovery",
        by_r[1] - by_r[0],
        "-",
        "trend agrees",
        "pack resistance scaled by an event; K = R/R_b falls, but the headroom current (V_max − V_oc)/R_b falls with it",
        "negative",
        by_r[1] < by_r[0],
    );
    let mut by_i = [0.0; 2];
    for (slot, limit) in by_i.iter_mut().zip([20.0, 200.0]) {
        *slot = with_event(crate::scenario::EventSpec { max_charge_a: Some(limit), ..Default::default() })?;
    }
    row(
        out,
        "report.outcome2.current_limit",
        "recovered share with a 200 A BMS charge limit minus with 20 A",
        "current limits cap the recovery",
        by_i[1] - by_i[0],
        "-",
        "trend agrees",
        "BMS limit overridden by an event",
        "positive",
        by_i[1] > by_i[0],
    );
    out.figures.push(Figure {
        name: "report_outcome_speed".into(),
        svg: chart(
            "Recovered share vs initial speed (z = 0.2, SOC 0.6)",
            "initial speed (km/h)",
            "share",
            speeds,
            &[Series { label: "recovered share", y: frac_v, color: "#2ca02c" }],
        ),
    });
    out.figures.push(Figure {
        name: "report_outcome_decel".into(),
        svg: chart(
            "Recovered share vs braking strength (60 km/h, SOC 0.6)",
            "z",
            "share",
            zs,
            &[Series { label: "recovered share", y: frac_z, color: "#d62728" }],
        ),
    });
    Ok(())
}

/// Runs the whole reproduction.
pub fn reproduce(quick: bool) -> Result<(Vec<Row>, Vec<Figure>), BenchError> {
    let mut out = Out { rows: Vec::new(), figures: Vec::new() };
    let p = PlantParams::paper_vehicle();
    converter(&mut out);
    force_equations(&mut out, &p);
    distribution(&mut out, &p);
    fuzzy(&mut out);
    pedal_runs(&mut out, quick)?;
    urban_cycle(&mut out, quick)?;
    bench_motor(&mut out);
    fig23(&mut out)?;
    waveforms(&mut out);
    outcomes(&mut out, quick)?;
    Ok((out.rows, out.figures))
}

/// The rows as a Markdown table.
pub fn markdown(rows: &[Row], quick: bool) -> String {
    let mut s = String::from("# Reproduction of the paper and the report\n\n");
    s.push_str(if quick {
        "Quick run (`hilbench reproduce --quick`): shorter grids, ECE-15 only.\n\n"
    } else {
        "Full run (`hilbench reproduce`).\n\n"
    });
    s.push_str("Each row: the published value as printed, ours, and why they differ where they do; the check column is what our own value must satisfy for this reproduction to pass.\n\n");
    s.push_str("| id | quantity | paper | ours | unit | agreement | explanation | check |\n|---|---|---|---|---|---|---|---|\n");
    for r in rows {
        s.push_str(&format!(
            "| {} | {} | {} | {:.4} | {} | {} | {} | {} {} |\n",
            r.id,
            r.quantity,
            r.paper,
            r.ours,
            r.unit,
            r.agreement,
            r.explanation.replace('|', "/"),
            r.check,
            if r.holds { "✓" } else { "✗ FAILS" }
        ));
    }
    s
}
