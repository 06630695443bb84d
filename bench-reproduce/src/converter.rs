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
            .paper(format!("T_max = 1/√(2K) (eq. 6) = {paper}"))
            .ours(sim, "-")
            .agreement(Agreement::value(close(sim, paper, 1e-3)))
            .why("steady state of the plant's averaged boost ODE with the pack replaced by R_b = R/K")
            .check(format!("within 0.1 % of 1/√(2K) = {t:.4}"), Check::near_rel(t, 1e-3));
    }
    // K = 0.6 from the plant's converter, not the closed form: the best steady-state ratio over
    // a grid of D'.
    let t06 = {
        let boost = Boost { inductance_h: 200e-6, armature_ohm: 2.0 * r_phase, converter_ohm: 0.0 };
        let load = DcLoad { v_oc: 0.0, r_ohm: r_phase / 0.6 };
        (1..=1000).map(|i| boost.steady_state(20.0, 1.0 - f64::from(i) / 1000.0, load).1 / 10.0).fold(0.0, f64::max)
    };
    out.row("eq6.k_over_half", "largest steady-state conversion ratio of the plant's converter at K = 0.6, over D' in 0.001..1")
        .paper("\"smaller than 1 for the case where K > 0.5\" (after eq. 6)")
        .ours(t06, "-")
        .agreement(Agreement::trend(t06 < 1.0))
        .why(format!(
            "no regeneration into a load of R/0.6. Eq. 6's 1/√(2K) = {:.4} would need D' = √(2K) = {:.3}, beyond 1 (a negative duty): the best the converter can do is D' = 1, no switching at all",
            bldc::max_conversion_ratio(0.6).1,
            bldc::max_conversion_ratio(0.6).0
        ))
        .check(
            format!("within 0.1 % of eq. 4 at D' = 1, 2/(1 + 2K) = {:.4}", bldc::conversion_ratio(1.0, 0.6)),
            Check::near_rel(bldc::conversion_ratio(1.0, 0.6), 1e-3),
        );
    out.figures.push(Figure {
        name: "fig7_conversion_ratio".into(),
        svg: chart(
            "Paper Fig. 7: maximum conversion ratio vs K",
            "K = R / R_b",
            "T_max = V_dc / V_emf",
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
    // The motor's rating (paper Table II): 72 V, 200 A, 2800 rpm; at 2800 rpm the rated 72 V is the
    // line EMF when K_e = 72 / (2800 · 2π / 60).
    let (rated_v, rated_rpm) = (72.0, 2800.0);
    let ke_rated = rated_v / (rated_rpm * 2.0 * std::f64::consts::PI / 60.0);
    // The bench's figure gives the bus voltage without its load; we assume a 10 Ω measuring load.
    let load = DcLoad { v_oc: 0.0, r_ohm: 10.0 };
    let duties: Vec<f64> = (0..=90).map(|i| i as f64 / 100.0).collect();
    let boost = Boost {
        inductance_h: 2.0 * m.phase_inductance_h,
        armature_ohm: 2.0 * m.phase_resistance_ohm,
        converter_ohm: m.converter_resistance_ohm,
    };
    let emf = |ke: f64, kph: f64| ke * m.gear_ratio * kph / 3.6 / r;
    // Within the motor's range: no point above twice the rated voltage or the 200 A rating.
    let curve = |e: f64| -> Vec<f64> {
        duties
            .iter()
            .map(|&d| {
                let (i, v) = boost.steady_state(e, d, load);
                if i <= m.max_current_a && v <= 2.0 * rated_v { v } else { f64::NAN }
            })
            .collect()
    };
    let series = vec![
        Series { label: "30 km/h, K_e 0.22", y: curve(emf(m.ke_vs_per_rad, 30.0)), color: "#1f77b4" },
        Series { label: "60 km/h, K_e 0.22", y: curve(emf(m.ke_vs_per_rad, 60.0)), color: "#d62728" },
        Series { label: "30 km/h, K_e 0.2456 (rated)", y: curve(emf(ke_rated, 30.0)), color: "#2ca02c" },
    ];
    out.figures.push(Figure {
        name: "fig21_22_bus_voltage_vs_duty".into(),
        svg: chart(
            "Paper Figs. 21–22: DC-bus voltage vs duty, bench motor (10 Ω load, gear 5.28; to 200 A, 144 V)",
            "low-side duty D (0–1)",
            "DC-bus voltage (V)",
            &duties,
            &series,
        ),
    });
    // Second method: the averaged ODE stepped to steady state, against the closed form.
    let settle = |e: f64, d: f64| {
        let mut i = 0.0;
        let mut v = 0.0;
        for _ in 0..20_000 {
            let st = boost.step(i, e, d, load, 1e-5);
            i = st.current_a;
            v = st.dc_voltage_v;
        }
        v
    };
    for (id, ke, what) in [
        ("fig22.v_at_50pct_30kph", m.ke_vs_per_rad, "K_e 0.22 V·s/rad, estimated from Table II"),
        ("fig22.v_at_50pct_30kph.ke_rated", ke_rated, "K_e 0.2456 V·s/rad, the rated 72 V at the rated 2800 rpm"),
    ] {
        let e30 = emf(ke, 30.0);
        let v = boost.steady_state(e30, 0.5, load).1;
        let reached = close(v, rated_v, 0.02);
        // The gear ratio that would make it exactly 72 V: the bus voltage rises with the EMF, so
        // bisect on G.
        let v_at_gear = |g: f64| boost.steady_state(ke * g * 30.0 / 3.6 / r, 0.5, load).1;
        let (mut lo, mut hi) = (1.0, 20.0);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if v_at_gear(mid) < rated_v {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        out.row(id, format!("DC-bus voltage at 50 % duty and 30 km/h, test-bench motor, {what}, our gear ratio {}", m.gear_ratio))
            .paper("\"at 30 km/h, 50 % of the PWM duty can make the dc bus voltage reach the rated voltage\" (72 V)")
            .ours(v, "V")
            .agreement(Agreement::value(reached))
            .why(format!(
                "the line EMF at 30 km/h is {e30:.1} V and a boost at D = 0.5 doubles it less its copper loss. Two of our choices decide it, neither given by the paper: the 10 Ω measuring load, and the gear ratio {g} (which puts the rated 2800 rpm at 60 km/h, the bench's top test speed, so that 30 km/h is half the rated speed); 72 V exactly needs G = {lo:.2} with this K_e. {}",
                if reached {
                    "With the rating's K_e and our gear, the paper's 72 V is reached (within 2 %): an agreement that holds only for that gear"
                } else {
                    "With our estimated K_e and gear it falls short"
                },
                g = m.gear_ratio
            ))
            .check(
                "within 0.1 % of the averaged ODE stepped to steady state (a second method)",
                Check::near_rel(settle(e30, 0.5), 1e-3),
            );
    }
    let e60 = emf(m.ke_vs_per_rad, 60.0);
    let reaches_72_at_60 =
        duties.iter().find(|&&d| boost.steady_state(e60, d, load).1 >= rated_v).copied().unwrap_or(f64::NAN);
    // Closed form: V = E·D'·R_L / (R + D'²·R_L) = 72 has roots in D'; the larger D' is the
    // smallest duty.
    let (rl, rs) = (load.r_ohm, boost.armature_ohm + boost.converter_ohm);
    let disc = (e60 * rl).powi(2) - 4.0 * rated_v * rl * rated_v * rs;
    let d_exact = 1.0 - (e60 * rl + disc.max(0.0).sqrt()) / (2.0 * rated_v * rl);
    out.row(
        "fig21.duty_for_72v_at_60kph",
        "smallest duty that lifts the bus to 72 V at 60 km/h (K_e 0.22, our gear 5.28)",
    )
    .paper(
        "\"through adjusting the PWM duty, the dc bus voltage can reach and is even over the rated voltage\" (60 km/h)",
    )
    .ours(reaches_72_at_60, "-")
    .agreement(Agreement::trend(reaches_72_at_60.is_finite()))
    .why("the same model at 60 km/h, on a duty grid of 0.01")
    .check(
        format!("within one grid step above the closed-form root D = {d_exact:.4}"),
        Check::Within { lo: d_exact - 1e-9, hi: d_exact + 0.01 },
    );
}

pub(super) fn fig23(out: &mut Out) -> Result<(), BenchError> {
    let p = PlantParams::bench_motor();
    let cal = calibration(&p);
    let profile = Profile::Braking { initial_speed_mps: 70.0 / 3.6, deceleration_mps2: 1.5, cruise_s: 1.0 };
    let scn = scenario("bench motor, 70 km/h at 1.5 m/s², SOC 0.6", p, profile, None, Strategy::Paper);
    let r = simulate(&scn, Strategy::Paper, |x| x.plant.battery.initial_soc = 0.6)?;
    let t = col(&r, Column::TS);
    let speed = col(&r, Column::SpeedKph);
    let charging: Vec<f64> = col(&r, Column::PackCurrentA).iter().map(|c| -c).collect();
    let winding: Vec<f64> = col(&r, Column::ArmatureCurrentA).iter().map(|c| -c).collect();
    // The handover to friction is where the motor stops braking: its force, not the pack current
    // (which falls with D' however constant the torque is held; row fig23.dc_over_winding_current).
    let force = col(&r, Column::RegenForceN);
    let peak = force.iter().copied().fold(0.0, f64::max);
    let handover =
        t.iter().enumerate().rev().find(|(i, _)| force[*i] > 0.05 * peak).map_or(f64::NAN, |(i, _)| speed[i]);
    let (fade_zero, fade_full) = (f64::from(cal.regen.fade_zero_kph), f64::from(cal.regen.fade_full_kph));
    out
        .row("fig23.handover_speed", "speed below which the motor's braking force stays under 5 % of its peak, braking from 70 km/h (bench motor)")
        .paper("regen region 70 → \"about 30 km/h\"; \"the EV will switch to mechanical braking if the speed is too low\"")
        .ours(handover, "km/h")
        .agreement(Agreement::Differs)
        .on(&[&r])
        .why("our controller fades regen out between its calibration's 10 and 5 km/h; the paper's bench hands over near 30 km/h without saying why (its converter or a calibration); both hand over to friction at low speed")
        .check(
            format!("within the controller's fade band, {fade_zero}–{fade_full} km/h (its calibration; without the fade the motor brakes on below it)"),
            Check::Within { lo: fade_zero, hi: fade_full },
        );
    // The charge balance of the converter (paper eq. 3): the pack gets D'·i_a. Where the trace
    // passes 30 km/h, as a ratio and against the duty the controller sent.
    let at30 = speed.iter().position(|&v| v <= 30.0).unwrap_or(0);
    let ratio = charging[at30] / winding[at30].max(1e-9);
    // Second method, the volt-second balance (eq. 1) at quasi-steady state: D'·V_dc = E − R'·i_a,
    // from the measured speed, winding current and bus voltage.
    let m = &scn.plant.motor;
    let emf = m.ke_vs_per_rad * m.gear_ratio * speed[at30] / 3.6 / scn.plant.vehicle.wheel_radius_m;
    let r_loop = 2.0 * m.phase_resistance_ohm + m.converter_resistance_ohm;
    let d_prime = (emf - r_loop * winding[at30]) / col_i(&r, Column::PackVoltageV, at30);
    out.row("fig23.dc_over_winding_current", "pack charging current over winding current at 30 km/h, same braking")
        .paper("(Fig. 23 plots the dc current falling with speed; \"the dc current will descend to 0 when EV stops\")")
        .ours(ratio, "-")
        .agreement(Agreement::SelfCheck)
        .on(&[&r])
        .why(format!(
            "why the DC current falls through the regen region while the winding current, and so the torque, is held: the pack receives D'·i_a, and D' ≈ (E − R'·i)/V_dc shrinks with the EMF; at 30 km/h the winding carries {:.0} A and the pack {:.0} A",
            winding[at30], charging[at30]
        ))
        .check(
            format!("within 0.01 of D' from the volt-second balance (eq. 1), (E − R'·i_a)/V_dc with the measured speed, current and bus voltage ({d_prime:.3})"),
            Check::Near { target: d_prime, tol: 0.01 },
        );
    out.figures.push(Figure {
        name: "fig23_braking_from_70".into(),
        svg: chart(
            "Paper Fig. 23: braking from 70 km/h, test-bench motor (gear 5.28, SOC 0.6)",
            "time (s)",
            "V, A (+ = charging), km/h",
            &t,
            &[
                Series { label: "bus voltage (V)", y: col(&r, Column::PackVoltageV), color: "#1f77b4" },
                Series { label: "DC charging current (A)", y: charging, color: "#2ca02c" },
                Series { label: "winding current (A)", y: winding, color: "#98df8a" },
                Series { label: "speed (km/h)", y: speed, color: "#d62728" },
            ],
        ),
    });
    Ok(())
}

/// Paper Figs. 5–6 at switching level: one commutation state, the low-side switch under PWM,
/// against the averaged model the plant integrates.
pub(super) fn switching(out: &mut Out) {
    let p = PlantParams::paper_vehicle();
    let m = &p.motor;
    let boost = Boost {
        inductance_h: 2.0 * m.phase_inductance_h,
        armature_ohm: 2.0 * m.phase_resistance_ohm,
        converter_ohm: m.converter_resistance_ohm,
    };
    let pack = plant::battery::Battery::new(&p.battery).electrics();
    let load = DcLoad { v_oc: pack.ocv_v, r_ohm: pack.r_charge_ohm };
    // 40 km/h, duty 0.6, 20 kHz, a 1 mF DC link (our choices: the paper gives no switching
    // frequency or link capacitor).
    let (kph, duty, f_sw, steps) = (40.0, 0.6, 20_000.0, 400u32);
    let emf = m.ke_vs_per_rad * m.gear_ratio * kph / 3.6 / p.vehicle.wheel_radius_m;
    let sw = bldc::SwitchedBoost { boost, dc_link_capacitance_f: 1e-3, switching_hz: f_sw };
    let periods = 2000;
    let samples = sw.simulate(emf, duty, load, periods, steps);
    let last = &samples[samples.len() - 20 * steps as usize..];
    let mean = last.iter().map(|s| s.current_a).sum::<f64>() / last.len() as f64;
    let (i_avg, _) = boost.steady_state(emf, duty, load);
    let one = &samples[samples.len() - steps as usize..];
    let (lo, hi) =
        one.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), s| (a.min(s.current_a), b.max(s.current_a)));
    // Closed form of the ripple: during the on-time the current rises at (E − R·ī) / 2L.
    let ripple_cf = (emf - (boost.armature_ohm + boost.converter_ohm) * i_avg) * duty / f_sw / boost.inductance_h;
    out.row("fig5.mean_current", format!("mean generating current at switching level, 40 km/h, D = {duty}, 20 kHz, SOC 0.9 pack"))
        .paper("(waveforms, Fig. 5: no value printed)")
        .ours(mean, "A")
        .agreement(Agreement::SelfCheck)
        .why("PWM of the low-side switch with the diode into a 1 mF DC link across the pack, RK4 at 400 steps per period over 100 ms from rest, mean over the last 20 periods")
        .check(
            format!("within 1 % of the averaged model's steady state (the plant's), {i_avg:.2} A"),
            Check::near_rel(i_avg, 0.01),
        );
    out.row("fig5.ripple", "peak-to-peak current ripple in one PWM period, same point")
        .paper("(waveforms, Fig. 5: no value printed)")
        .ours(hi - lo, "A")
        .agreement(Agreement::SelfCheck)
        .why("the averaged model has no ripple; the switching model shows what it averages")
        .check(format!("within 5 % of (E − R·ī)·D·T / 2L = {ripple_cf:.2} A"), Check::near_rel(ripple_cf, 0.05));
    let window = &samples[samples.len() - 5 * steps as usize..];
    let t0 = window[0].t_s;
    let t_us: Vec<f64> = window.iter().map(|s| (s.t_s - t0) * 1e6).collect();
    out.figures.push(Figure {
        name: "fig5_switching".into(),
        svg: chart(
            "Paper Fig. 5: one commutation state at switching level (40 km/h, D 0.6, 20 kHz)",
            "time (µs)",
            "current (A), + = generating",
            &t_us,
            &[
                Series { label: "winding current", y: window.iter().map(|s| s.current_a).collect(), color: "#d62728" },
                Series { label: "averaged model", y: vec![i_avg; window.len()], color: "#1f77b4" },
                Series {
                    label: "low-side gate (on = +5 A)",
                    y: window.iter().map(|s| lo - 8.0 + if s.switch_on { 5.0 } else { 0.0 }).collect(),
                    color: "#555",
                },
            ],
        ),
    });
    out.figures.push(Figure {
        name: "fig5_dc_link".into(),
        svg: chart(
            "Paper Fig. 5: DC-link voltage at switching level (1 mF across the pack)",
            "time (µs)",
            "DC-link voltage (V)",
            &t_us,
            &[Series { label: "DC link", y: window.iter().map(|s| s.dc_link_v).collect(), color: "#8c564b" }],
        ),
    });
}

pub(super) fn waveforms(out: &mut Out) {
    let theta: Vec<f64> = (0..=720).map(|i| i as f64 * 0.5).collect();
    let e: Vec<[f64; 3]> = theta.iter().map(|d| bldc::phase_emfs(d.to_radians())).collect();
    let h: Vec<[bool; 3]> = theta.iter().map(|d| bldc::hall_signals(d.to_radians())).collect();
    let mut sectors: Vec<u8> = theta.iter().map(|d| bldc::hall_sector(d.to_radians())).collect();
    sectors.dedup();
    // The report's script (its appendix, `trap_emf`) draws 60° flat tops, against its own text
    // ("the expected 120° trapezoidal shape") and the paper's Fig. 4; the plant's is the 120°
    // one. Both cross zero at 0° and 180°, so the Hall signals are the same.
    let script = |deg: f64| {
        let d = deg.rem_euclid(360.0);
        match d {
            d if d < 60.0 => d / 60.0,
            d if d < 120.0 => 1.0,
            d if d < 240.0 => 1.0 - (d - 120.0) / 60.0,
            d if d < 300.0 => -1.0,
            d => -1.0 + (d - 300.0) / 60.0,
        }
    };
    let series = vec![
        Series {
            label: "Hall A (+2.5)",
            y: h.iter().map(|x| f64::from(u8::from(x[0])) + 2.5).collect(),
            color: "#1f77b4",
        },
        Series { label: "EMF A (120° flat tops)", y: e.iter().map(|x| x[0]).collect(), color: "#1f77b4" },
        Series { label: "EMF B", y: e.iter().map(|x| x[1]).collect(), color: "#2ca02c" },
        Series { label: "EMF C", y: e.iter().map(|x| x[2]).collect(), color: "#d62728" },
        Series {
            label: "EMF A, report's script (60° tops)",
            y: theta.iter().map(|&d| script(d)).collect(),
            color: "#bbb",
        },
    ];
    out.figures.push(Figure {
        name: "report_fig4_emf_hall".into(),
        svg: chart(
            "Report Fig. 4: 120° trapezoidal back-EMF and Hall A over one electrical cycle",
            "electrical angle (deg)",
            "EMF (per unit); Hall A (0/1, +2.5)",
            &theta,
            &series,
        ),
    });
    let flat_deg = theta.iter().zip(&e).filter(|(_, x)| x[0] >= 1.0 - 1e-12).count() as f64 * 0.5;
    out.row("report.fig4.flat_top", "length of phase A's positive flat top, per electrical cycle")
        .paper("\"the expected 120° trapezoidal shape\" (report, Results; the paper's Fig. 4)")
        .ours(flat_deg, "deg")
        .agreement(Agreement::value((flat_deg - 120.0).abs() <= 1.0))
        .why("the plant's trapezoid (plant::bldc::trapezoid); the report's own script draws 60°, against its text")
        .check("120° to within one 0.5° sample", Check::Near { target: 120.0, tol: 1.0 });
    out.row("report.fig4.hall_states", "distinct Hall sectors in one electrical cycle, 60° each")
        .paper("\"the Hall signal has six states\" (report; the paper's Fig. 3)")
        .ours((sectors.len() - 1) as f64, "count")
        .agreement(Agreement::value(sectors.len() == 7))
        .why("Hall X is high while phase X's EMF is positive (the report's script)")
        .check("6, the printed count", Check::Near { target: 6.0, tol: 0.5 });
    // Fig. 3: the Hall sequence; a valid one changes exactly one signal at each 60° step.
    let codes: Vec<[bool; 3]> = (0..6).map(|s| bldc::hall_signals((f64::from(s) * 60.0 + 30.0).to_radians())).collect();
    let one_bit =
        (0..6).filter(|&k| codes[k].iter().zip(&codes[(k + 1) % 6]).filter(|(a, b)| a != b).count() == 1).count();
    let distinct = {
        let mut c: Vec<u8> = codes.iter().map(|x| u8::from(x[0]) << 2 | u8::from(x[1]) << 1 | u8::from(x[2])).collect();
        c.sort_unstable();
        c.dedup();
        c.len()
    };
    out.row("report.fig3.hall_sequence", "60° steps of one electrical cycle at which exactly one Hall signal changes")
        .paper("six states, \"one-to-one\" with the six sectors (paper Fig. 3)")
        .ours(one_bit as f64, "count")
        .agreement(Agreement::value(one_bit == 6 && distinct == 6))
        .why(format!("{distinct} distinct codes; 000 and 111 never occur"))
        .check(
            "6: a Gray sequence over six distinct codes",
            Check::Near { target: if distinct == 6 { 6.0 } else { f64::NAN }, tol: 0.5 },
        );
    let stack = |k: usize, off: f64| -> Vec<f64> { h.iter().map(|x| f64::from(u8::from(x[k])) + off).collect() };
    out.figures.push(Figure {
        name: "report_fig3_hall_sequence".into(),
        svg: chart(
            "Report Fig. 3: Hall sequence over one electrical cycle",
            "electrical angle (deg)",
            "signal, 0/1 (stacked)",
            &theta,
            &[
                Series { label: "Hall A (+4)", y: stack(0, 4.0), color: "#1f77b4" },
                Series { label: "Hall B (+2)", y: stack(1, 2.0), color: "#2ca02c" },
                Series { label: "Hall C", y: stack(2, 0.0), color: "#d62728" },
            ],
        ),
    });
}
