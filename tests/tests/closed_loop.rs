//! The reference controller on the plant, without CAN.

use controller::Strategy;
use plant::PlantParams;
use plant::cycles::Cycle;
use plant::driver::Profile;
use plant::plant::RoadSegment;
use plant::tyre::Surface;
use tests::{run, run_with};

fn ece(strategy: Strategy, soc: f64) -> tests::Run {
    let mut p = PlantParams::paper_vehicle();
    p.battery.initial_soc = soc;
    run(p, Profile::Cycle(Cycle::ece15()), strategy)
}

#[test]
fn every_strategy_drives_ece15_and_the_paper_recovers_more_than_friction_only() {
    let mut recovered = Vec::new();
    for s in Strategy::ALL {
        let r = ece(s, 0.7);
        let l = r.plant.ledger();
        let st = r.plant.state();
        assert!((st.position_m - 1018.33).abs() / 1018.33 < 0.01, "{s:?}: {} m", st.position_m);
        assert!(l.residual_j().abs() / l.scale_j() < 1e-4, "{s:?}: residual {}", l.residual_j());
        assert_eq!(r.max_lock_s, 0.0, "{s:?} locked a wheel on dry ECE-15");
        recovered.push((s, l.regen_j, l.recovery_ratio(), r.plant.battery().soc));
    }
    for r in &recovered {
        println!("{:<17} regen {:>8.0} J  recovery {:.3}  SOC end {:.4}", r.0.name(), r.1, r.2, r.3);
    }
    let get = |s: Strategy| recovered.iter().find(|r| r.0 == s).map(|r| (r.1, r.2, r.3)).expect("ran");
    let (fo, _, soc_fo) = get(Strategy::FrictionOnly);
    let (paper, ratio, soc_paper) = get(Strategy::Paper);
    assert!(fo < 1.0, "friction-only regenerates nothing: {fo} J");
    assert!(paper > 10_000.0 && ratio > 0.1, "paper strategy: {paper} J, ratio {ratio}");
    assert!(soc_paper > soc_fo);
    let (lim, _, _) = get(Strategy::LimitsOnly);
    assert!(lim >= paper * 0.9, "limits-only takes all that the limits allow: {lim} vs {paper}");
}

#[test]
fn high_soc_leaves_little_room_to_regenerate_and_the_bms_limit_holds() {
    // 90 km/h braking at 0.3 g: tens of kW of braking power, against a BMS that allows about
    // 16 A at SOC 0.95 (cell-voltage headroom) and far more at 0.6.
    let braking = |soc: f64| {
        let mut p = PlantParams::paper_vehicle();
        p.battery.initial_soc = soc;
        run(
            p,
            Profile::Braking { initial_speed_mps: 25.0, deceleration_mps2: 0.3 * 9.81, cruise_s: 0.5 },
            Strategy::Paper,
        )
    };
    let low = braking(0.6);
    let high = braking(0.95);
    println!("regen at SOC 0.6: {:.0} J, at 0.95: {:.0} J", low.plant.ledger().regen_j, high.plant.ledger().regen_j);
    assert!(high.plant.ledger().regen_j < 0.5 * low.plant.ledger().regen_j);
    for r in [&low, &high] {
        assert!(
            r.plant.violations().charge_limit_s < 0.05,
            "BMS limit exceeded for {} s",
            r.plant.violations().charge_limit_s
        );
        assert!(r.plant.state().stopped);
    }
}

#[test]
fn dry_to_ice_mid_braking_cuts_regen_and_keeps_wheel_lock_short() {
    let mut p = PlantParams::paper_vehicle();
    p.battery.initial_soc = 0.6;
    // 60 km/h, braking at 0.3 g from 1 s; the road turns to ice 25 m in, mid-braking. On ice
    // (μ 0.1) 0.3 g cannot be had: the controller must keep the wheels turning, not stop short.
    let profile = Profile::Braking { initial_speed_mps: 60.0 / 3.6, deceleration_mps2: 0.3 * 9.81, cruise_s: 1.0 };
    let ice = |plant: &mut plant::Plant| {
        plant.set_road(vec![RoadSegment { from_m: 25.0, surface: Some(Surface::Ice), grade_pct: None }]);
    };
    let dry = run(p.clone(), profile.clone(), Strategy::Paper);
    assert_eq!(dry.max_lock_s, 0.0);
    let r = run_with(p.clone(), profile.clone(), Strategy::Paper, ice);
    println!("dry→ice: longest front lock {:.3} s, max front slip {:.3}", r.max_lock_s, r.max_front_slip);
    assert!(r.plant.state().speed_mps < 60.0 / 3.6 - 3.0, "still braking on ice");
    assert!(r.max_lock_s < 0.3, "front wheel locked for {} s", r.max_lock_s);
    // Without slip protection the same braking locks the front: the check can fail.
    let mut no_abs = controller::Params::default();
    no_abs.slip.slip_on = 2.0;
    no_abs.slip.excess_decel_mps2 = 1e9;
    let r2 = tests::run_with_params(p, profile, Strategy::Paper, no_abs, ice);
    println!("dry→ice without slip control: longest front lock {:.3} s", r2.max_lock_s);
    assert!(r2.max_lock_s > 1.0, "without slip control the front stays locked");
}
