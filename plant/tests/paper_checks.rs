//! The paper's and the references' numbers that the plant alone can produce.

use plant::PlantParams;
use plant::cycles::{Cycle, ideal_split_n, required_force_n};

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn ece15_wheel_energy_matches_the_reference_within_half_a_percent() {
    // docs/reference/plant-data.md §3: paper car on the regulation table, flat road, no rotating inertia.
    let v = PlantParams::paper_vehicle().vehicle;
    let e = Cycle::ece15().wheel_energy(&v, 1e-3);
    assert!(rel(e.traction_j, 315.3e3) < 0.005, "traction {} J", e.traction_j);
    assert!(rel(e.braking_j, 162.1e3) < 0.005, "braking {} J", e.braking_j);
    assert!(rel(e.kinetic_drop_j, 191.6e3) < 0.005, "kinetic drops {} J", e.kinetic_drop_j);
    let adv = Cycle::advisor_ece().wheel_energy(&v, 1e-3);
    assert!(rel(adv.traction_j, 310.5e3) < 0.005 && rel(adv.braking_j, 161.1e3) < 0.005, "{adv:?}");
    let eudc = Cycle::eudc().wheel_energy(&v, 1e-3);
    assert!(rel(eudc.traction_j, 2948.5e3) < 0.005 && rel(eudc.braking_j, 567.8e3) < 0.005, "{eudc:?}");
}

#[test]
fn eq_20_21_brake_force_with_the_papers_and_the_consistent_coefficient() {
    let v = PlantParams::paper_vehicle().vehicle;
    // Eq. (20) prints 0.4009 v² and 104 N; eq. (21) evaluates it at 25 m/s, −3 m/s².
    let paper = required_force_n(&v, 0.4009, 25.0, -3.0);
    assert!((paper - -3620.43).abs() < 0.1, "{paper}");
    // ½·1.2·0.30·2.57 = 0.4626 (0.4009 would need ρ = 1.04): −3581.9 N, −1074.6 N·m at 0.3 m.
    let c = 0.5 * v.air_density_kgpm3 * v.drag_coefficient * v.frontal_area_m2;
    assert!((c - 0.4626).abs() < 1e-4);
    let ours = required_force_n(&v, c, 25.0, -3.0);
    assert!((ours - -3581.9).abs() < 0.1, "{ours}");
    assert!((ours * v.wheel_radius_m - -1074.6).abs() < 0.05);
    // Eq. (22) prints 3602.43 × 0.3 = 1080.7: a digit swap of 3620.43, whose torque is 1086.13.
    assert!((paper * v.wheel_radius_m - -1086.13).abs() < 0.01);
}

#[test]
fn i_curve_forces_with_the_appendix_geometry() {
    let v = PlantParams::paper_vehicle().vehicle;
    let (f, r) = ideal_split_n(&v, 0.1);
    assert!((f - 674.9).abs() < 0.1 && (r - 624.9).abs() < 0.1, "{f} {r}");
    let (f, r) = ideal_split_n(&v, 0.3);
    assert!((f - 2174.7).abs() < 0.1 && (r - 1724.8).abs() < 0.1, "{f} {r}");
    // Rear shares 48.1 % and 44.2 %, not the paper's 37.8 % and 33 % (which need a/L ≈ 0.40).
    assert!((r / (f + r) - 0.442).abs() < 1e-3);
}
