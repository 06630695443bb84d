//! The reproduction's checks: each must hold, and each must be able to fail.

use super::*;

#[test]
fn a_check_that_survives_a_twenty_percent_error_cannot_fail() {
    // "Within 0..1" on a share of 0.3 holds at 0.24 and at 0.36: it cannot fail.
    assert!(!Check::Within { lo: 0.0, hi: 1.0 }.sensitive(0.3, 0.0));
    // "Below 30 km/h" on 7 km/h likewise.
    assert!(!Check::at_most(30.0).sensitive(7.0, 0.0));
    // A second method within 2 % can.
    assert!(Check::near_rel(10.0, 0.02).sensitive(10.1, 0.0));
    // A trend's sign can: the other sign fails it.
    assert!(Check::Sign { positive: true }.sensitive(0.01, 0.0));
    assert!(Check::Sign { positive: false }.sensitive(-3.0, 0.0));
    // A count moves by whole units: 1 of 4 against a second count of 1.
    assert!(!Check::Near { target: 1.0, tol: 0.5 }.sensitive(1.0, 0.0));
    assert!(Check::Near { target: 1.0, tol: 0.5 }.sensitive(1.0, 1.0));
}

#[test]
fn a_check_never_holds_for_a_value_or_bound_that_is_not_finite() {
    for c in [Check::Near { target: 1.0, tol: 0.1 }, Check::at_least(0.0), Check::Sign { positive: true }] {
        assert!(c.holds(1.0));
        assert!(!c.holds(f64::NAN));
        assert!(!c.holds(f64::INFINITY));
    }
    assert!(!Check::Near { target: f64::NAN, tol: 1.0 }.holds(1.0));
    assert!(!Check::Within { lo: f64::NAN, hi: 2.0 }.holds(1.0));
}

/// The sections that need no simulation, run whole: every row holds, every check can fail, and
/// a 20 % error in any row's value would fail it.
#[test]
fn every_closed_form_row_holds_and_fails_when_its_value_is_perturbed() {
    let mut out = Out { rows: Vec::new(), figures: Vec::new() };
    let p = PlantParams::paper_vehicle();
    converter::converter(&mut out);
    converter::switching(&mut out);
    vehicle::force_equations(&mut out, &p);
    vehicle::distribution(&mut out, &p);
    fuzzy::fuzzy(&mut out);
    converter::bench_motor(&mut out);
    converter::waveforms(&mut out);
    assert!(out.rows.len() >= 20, "{} rows", out.rows.len());
    for r in &out.rows {
        assert!(r.holds, "{}: {} does not hold ({})", r.id, r.ours, r.check);
        assert!(r.sensitive, "{}: {} cannot fail", r.id, r.check);
    }
    let ids: Vec<&str> = out.rows.iter().map(|r| r.id.as_str()).collect();
    for id in ["fig5.mean_current", "fig5.ripple", "fig22.v_at_50pct_30kph.ke_rated", "report.fig3.hall_sequence"] {
        assert!(ids.contains(&id), "{id} missing");
    }
    for name in ["fig5_switching", "fig10d_output_sets", "report_fig3_hall_sequence", "fig9_i_curve"] {
        assert!(out.figures.iter().any(|f| f.name == name), "figure {name} missing");
    }
}

#[test]
fn table_one_is_printed_with_every_rule_and_its_source() {
    let md = fuzzy::table1_markdown();
    assert_eq!(md.matches("| printed |").count(), 9, "{md}");
    assert_eq!(md.matches("| reconstructed |").count(), 9, "{md}");
    // Rule 13, (H, M, L) → MF10, the centroid row's rule.
    assert!(md.contains("| 13 | H | M | L | MF10 | reconstructed |"), "{md}");
}
