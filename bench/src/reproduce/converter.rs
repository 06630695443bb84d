//! The boost converter (paper Sec. II, eqs. 1–6, Fig. 7) and the test-bench motor's figures (Sec. V-B, Figs. 21–23).

#![allow(clippy::wildcard_imports)]

use super::*;

pub(super) fn converter(out: &mut Out) {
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
        out.row(format!("eq6.tmax.k{k}"), format!("maximum conversion ratio at K = {k} (D' = {dp:.4})"))
            .paper(format!("{paper}"))
            .ours(sim, "-")
            .agreement(if close(sim, paper, 1e-3) { Agreement::Agrees } else { Agreement::Differs })
            .why("steady state of the plant's averaged boost ODE with the pack replaced by R_b = R/K")
            .check(format!("within 0.1 % of 1/√(2K) = {t:.4}"), close(sim, t, 1e-3));
    }
    let t06 = bldc::max_conversion_ratio(0.6).1;
    out.row("eq6.k_over_half", "maximum conversion ratio at K = 0.6")
        .paper("< 1 (no regeneration for K > 0.5)")
        .ours(t06, "-")
        .agreement(Agreement::Agrees)
        .why("1/√(2K) at K = 0.6")
        .check("below 1", t06 < 1.0);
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

pub(super) fn bench_motor(out: &mut Out) {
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
    out
        .row("fig22.v_at_50pct_30kph", "DC-bus voltage at 50 % duty and 30 km/h, test-bench motor")
        .paper("72 V (rated)")
        .ours(v50_30, "V")
        .agreement(Agreement::Differs)
        .why(format!(
            "missing parameters: with K_e ≈ 0.22 V·s/rad (estimated from Table II) and 2800 rpm at 60 km/h the line EMF at 30 km/h is {emf30:.1} V, and even an unloaded boost at D = 0.5 gives at most 2× that; 72 V needs K_e ≥ 0.245 or a higher gear ratio"
        ))
        .check(format!("below the lossless bound 2 × {emf30:.1} V"), v50_30 < 2.0 * emf30);
    out.row("fig21.duty_for_72v_at_60kph", "smallest duty that lifts the bus to 72 V at 60 km/h")
        .paper("reaches and exceeds 72 V by duty adjustment")
        .ours(reaches_72_at_60, "-")
        .agreement(Agreement::TrendAgrees)
        .why("the same model at 60 km/h")
        .check("a duty in 0..0.9 exists", reaches_72_at_60.is_finite());
}

pub(super) fn fig23(out: &mut Out) -> Result<(), BenchError> {
    let p = PlantParams::bench_motor();
    let profile = Profile::Braking { initial_speed_mps: 70.0 / 3.6, deceleration_mps2: 1.5, cruise_s: 1.0 };
    let scn = scenario("fig23", p, profile, None, Strategy::Paper);
    let r = simulate(&scn, Strategy::Paper, |x| x.plant.battery.initial_soc = 0.6)?;
    let t = col(&r, Column::TS);
    let speed = col(&r, Column::SpeedKph);
    let cur = col(&r, Column::ArmatureCurrentA);
    let peak = cur.iter().map(|c| -c).fold(0.0, f64::max);
    let handover = t.iter().enumerate().rev().find(|(i, _)| -cur[*i] > 0.05 * peak).map_or(f64::NAN, |(i, _)| speed[i]);
    out
        .row("fig23.handover_speed", "speed below which regen current stays under 5 % of its peak, braking from 70 km/h (bench motor)")
        .paper("regen region 70 → ~30 km/h, mechanical braking below")
        .ours(handover, "km/h")
        .agreement(Agreement::Differs)
        .why("our controller fades regen out between 10 and 5 km/h; the paper's bench hands over near 30 km/h without saying why (its converter or a calibration); both hand over to friction at low speed")
        .check("below 30 km/h", handover < 30.0);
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

pub(super) fn waveforms(out: &mut Out) {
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
    out.row("report.fig4.hall_states", "distinct Hall sectors in one electrical cycle, 60° each")
        .paper("6")
        .ours((sectors.len() - 1) as f64, "count")
        .agreement(Agreement::Agrees)
        .why("Hall X is high while phase X's EMF is positive (the report's script)")
        .check("6", sectors.len() - 1 == 6);
}
