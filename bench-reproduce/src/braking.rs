//! Braking at fixed pedals (Sec. V-A, Figs. 12–14), and the current loop's constant-torque claim
//! (Secs. III-C3 and V-E).

#![allow(clippy::wildcard_imports)]

use super::*;

pub(super) fn pedal_runs(out: &mut Out) -> Result<(), BenchError> {
    let p = PlantParams::paper_vehicle();
    let mut series_speed = Vec::new();
    let mut series_soc = Vec::new();
    let mut t_axis = Vec::new();
    let mut shares = Vec::new();
    let mut runs = Vec::new();
    for (fig, label, pct, color) in [
        ("fig12_light_pedal_forces", "light (8 %)", 8.0, "#2ca02c"),
        ("fig13_half_pedal_forces", "50 %", 50.0, "#ff7f0e"),
        ("fig14_full_pedal_forces", "full", 100.0, "#d62728"),
    ] {
        // Every run lasts until the car has stopped (the profile's own length), so that no share
        // depends on where a window ends.
        let profile = Profile::BrakePedal { initial_speed_mps: 20.0, brake_pct: pct, at_s: 1.0 };
        let scn = scenario(&format!("{label} pedal from 20 m/s, SOC 0.9"), p.clone(), profile, None, Strategy::Paper);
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
                .paper("\"the braking is just purely regenerative\" (1.0)")
                .ours(regen_share, "-")
                .agreement(Agreement::value((regen_share - 1.0).abs() < 0.05))
                .on(&[&r])
                .why("at the paper's SOC 0.9 the cell-voltage headroom caps charging at ≈ 30 A, and the regen ratio at SOC 0.9 is below 1: friction supplies the rest")
                .check(
                    format!("within 0.02 of the ledger's motor braking work over all wheel braking work ({ledger_share:.4})"),
                    Check::Near { target: ledger_share, tol: 0.02 },
                );
            let soc_up = metric(&r, Metric::SocDelta);
            out.row("fig12.light_pedal.soc_rise", "SOC change during light-pedal braking from 20 m/s")
                .paper("\"an appreciable SOC increment\"")
                .ours(soc_up, "-")
                .agreement(Agreement::trend(soc_up > 0.0))
                .on(&[&r])
                .why("SOC rises while regenerating")
                .check("positive", Check::Sign { positive: true });
        }
        let (check_text, check) = cycle::table_share_check(&r, 1.0);
        out.row(
            format!("fig12_14.recovered.{}", pct as u32),
            format!("regenerated share of wheel braking energy, {label} pedal from 20 m/s to standstill"),
        )
        .paper("(plotted as forces, no share printed)")
        .ours(share, "-")
        .agreement(Agreement::SelfCheck)
        .on(&[&r])
        .why("chemical energy into the pack over wheel braking energy, from the plant's ledger")
        .check(check_text, check);
        if t_axis.len() < r.table.len() {
            t_axis = col(&r, Column::TS);
        }
        // One figure per pedal, each on its own axis (the full pedal's 13 kN would flatten the
        // light pedal's few hundred newtons): forces while moving, a gap at standstill, where the
        // hold sets them.
        let t = col(&r, Column::TS);
        out.figures.push(Figure {
            name: fig.into(),
            svg: chart(
                &format!("Paper Fig. {}: braking forces, {label} pedal from 20 m/s (SOC 0.9)", &fig[3..5]),
                "time (s)",
                "force at the wheels (N, magnitude)",
                &t,
                &[
                    Series { label: "regen", y: col_moving(&r, Column::RegenForceN), color: "#2ca02c" },
                    Series {
                        label: "front friction",
                        y: col_moving(&r, Column::FrictionForceFrontN),
                        color: "#d62728",
                    },
                    Series { label: "rear friction", y: col_moving(&r, Column::FrictionForceRearN), color: "#ff7f0e" },
                ],
            ),
        });
        series_speed.push(Series { label, y: col(&r, Column::SpeedKph), color });
        series_soc.push(Series { label, y: col(&r, Column::Soc), color });
        runs.push(r);
    }
    let trend = shares[2] - shares[0];
    out.row("fig12_14.trend", "regenerated share at full pedal minus at the light pedal")
        .paper("(report, Outcomes) \"extremely aggressive decelerations shift more of the braking demand to friction brakes\"")
        .ours(trend, "-")
        .agreement(Agreement::trend(trend < 0.0))
        .on(&runs.iter().collect::<Vec<_>>())
        .why(format!("shares {:.3} (light), {:.3} (50 %), {:.3} (full); the paper's Figs. 13–14 state no trend", shares[0], shares[1], shares[2]))
        .check("negative", Check::Sign { positive: false });
    // The runs differ in length: pad the shorter ones (a gap, not a line at zero).
    for s in series_speed.iter_mut().chain(series_soc.iter_mut()) {
        s.y.resize(t_axis.len(), f64::NAN);
    }
    out.figures.push(Figure {
        name: "fig12_14_soc".into(),
        svg: chart(
            "Paper Figs. 12–14: SOC during the three brakings (from 0.9)",
            "time (s)",
            "SOC (0–1)",
            &t_axis,
            &series_soc,
        ),
    });
    out.figures.push(Figure {
        name: "fig12_14_pedal_speed".into(),
        svg: chart(
            "Paper Figs. 12–14: speed, light / 50 % / full pedal from 20 m/s",
            "time (s)",
            "speed (km/h)",
            &t_axis,
            &series_speed,
        ),
    });
    Ok(())
}

/// The paper's PID claim: "PID control can quickly adjust the desired PWM in order to maintain
/// braking torque constantly" (Sec. III-C3; Sec. V-E: "to ensure the constant torque"). Measured on
/// a braking at z = 0.1 from 60 km/h, SOC 0.6, over the longest stretch in which the regen ratio
/// (and so the torque asked for) is constant while the EMF falls: the torque must follow its
/// command while the duty moves as the boost equation says it must.
pub(super) fn pid_claim(out: &mut Out) -> Result<(), BenchError> {
    let p = PlantParams::paper_vehicle();
    let profile = Profile::Braking { initial_speed_mps: 60.0 / 3.6, deceleration_mps2: 0.1 * 9.81, cruise_s: 1.0 };
    let scn = scenario("60 km/h, z 0.1, SOC 0.6, paper strategy", p.clone(), profile, None, Strategy::Paper);
    let r = simulate(&scn, Strategy::Paper, |x| x.plant.battery.initial_soc = 0.6)?;
    let (ratio, cmd) = (col(&r, Column::FuzzyRatio), col(&r, Column::RegenCurrentCmdA));
    // The longest run of rows with the ratio within 0.5 % of the run's first and a command of at
    // least 20 A.
    let (mut best, mut start) = ((0, 0), None::<usize>);
    for i in 0..=ratio.len() {
        let keep =
            i < ratio.len() && cmd[i] >= 20.0 && start.is_none_or(|s| (ratio[i] - ratio[s]).abs() <= 0.005 * ratio[s]);
        match (keep, start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                if i - s > best.1 - best.0 {
                    best = (s, i);
                }
                start = (i < ratio.len() && cmd[i] >= 20.0).then_some(i);
            }
            _ => {}
        }
    }
    let (a, b) = best;
    let ke = p.motor.ke_vs_per_rad;
    let within: Vec<bool> = (a..b)
        .map(|i| {
            let want = ke * col_i(&r, Column::RegenCurrentCmdA, i);
            (-col_i(&r, Column::MotorTorqueNm, i) - want).abs() <= 0.02 * want
        })
        .collect();
    let held = within.iter().filter(|&&w| w).count() as f64 / within.len().max(1) as f64;
    let kph = |i: usize| col_i(&r, Column::SpeedKph, i);
    let emf = |i: usize| ke * p.motor.gear_ratio * kph(i) / 3.6 / p.vehicle.wheel_radius_m;
    let duty = |i: usize| col_i(&r, Column::BoostDuty, i);
    let last = b.saturating_sub(1);
    out.row("pid.torque_held", format!("share of the constant-ratio stretch ({:.0} → {:.0} km/h) in which the regen torque is within 2 % of its command, z 0.1 from 60 km/h, SOC 0.6", kph(a), kph(last)))
        .paper("\"PID control can ... maintain braking torque constantly\" (Sec. III-C3)")
        .ours(held, "-")
        .agreement(Agreement::trend(held >= 0.95))
        .on(&[&r])
        .why(format!(
            "{} rows of 10 ms with the ratio at {:.3}: the command moves {:.0}–{:.0} A with the driver's pedal while the EMF falls {:.1} → {:.1} V",
            within.len(),
            ratio[a],
            (a..b).map(|i| cmd[i]).fold(f64::INFINITY, f64::min),
            (a..b).map(|i| cmd[i]).fold(0.0, f64::max),
            emf(a),
            emf(last)
        ))
        .check("1, the claim's \"constantly\", to within 0.05", Check::Near { target: 1.0, tol: 0.05 });
    // The averaged boost at steady state (paper eq. 1 with the pack): E − R'·i = D'·V_dc, with the
    // measured bus voltage and winding current.
    let r_loop = 2.0 * p.motor.phase_resistance_ohm + p.motor.converter_resistance_ohm;
    let duty_needed = |i: usize| {
        let ia = -col_i(&r, Column::ArmatureCurrentA, i);
        1.0 - (emf(i) - r_loop * ia) / col_i(&r, Column::PackVoltageV, i)
    };
    let swing = duty(last) - duty(a);
    let needed = duty_needed(last) - duty_needed(a);
    out.row("pid.duty_swing", "duty the current loop moves through over that stretch to hold the torque")
        .paper("\"the PID controller adjusts the ratio of PWM\" (Sec. V-E)")
        .ours(swing, "-")
        .agreement(Agreement::trend(swing > 0.0 && held >= 0.95))
        .on(&[&r])
        .why(format!("D from {:.3} to {:.3}: as the EMF falls the loop raises the duty to keep the current, which is what holds the torque", duty(a), duty(last)))
        .check(
            format!("within 0.02 of the change of the steady-state duty 1 − (E − R'·i)/V_dc, from the measured speed, current and bus voltage ({needed:.3})"),
            Check::Near { target: needed, tol: 0.02 },
        );
    Ok(())
}
