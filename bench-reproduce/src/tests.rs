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

/// A row on a run that failed a verdict says so in its agreement column, naming the run and the
/// verdict; a row on runs that passed says nothing more.
#[test]
fn a_row_on_a_run_that_broke_a_limit_says_so_in_its_agreement_column() {
    let sim = |name: &str, broken: &[&str]| Sim {
        name: name.into(),
        metrics: Metrics::default(),
        table: SignalTable::default(),
        broken: broken.iter().map(|b| b.to_string()).collect(),
    };
    let clean = sim("clean run", &[]);
    let over = sim("over run", &["hardware limit: overvoltage_s ≤ 0.02 s: overvoltage_s = 0.7445 (max 0.02)"]);
    let mut out = Out { rows: Vec::new(), figures: Vec::new() };
    out.row("a", "on a clean run")
        .ours(1.0, "-")
        .agreement(Agreement::StatedTrend)
        .on(&[&clean])
        .check("positive", Check::Sign { positive: true });
    out.row("b", "on both")
        .ours(1.0, "-")
        .agreement(Agreement::SelfCheck)
        .on(&[&clean, &over, &over])
        .check("positive", Check::Sign { positive: true });
    assert!(out.rows[0].broken_limits.is_empty());
    assert_eq!(
        out.rows[1].broken_limits,
        ["over run: hardware limit: overvoltage_s ≤ 0.02 s: overvoltage_s = 0.7445 (max 0.02)"]
    );
    let md = markdown(&out.rows, true);
    let line = |id: &str| md.lines().find(|l| l.starts_with(&format!("| {id} |"))).unwrap_or_default().to_string();
    assert!(line("a").contains("| agrees with a stated trend |"), "{}", line("a"));
    assert!(
        line("b").contains("| self-consistency check (no paper value) — **built on a run that broke a hardware limit** (over run: hardware limit: overvoltage_s"),
        "{}",
        line("b")
    );
}

/// A reproduction run is judged by the verdicts `hilbench run` gives the same scenario: braking
/// from 120 km/h, above the motor's base speed, the diodes rectify whatever the controller asks
/// and the pack takes more than its charge limit (report.outcome1.speed leaves such points out).
/// Two seconds are enough to break the limit; the same run from 60 km/h breaks none.
#[test]
fn a_reproduction_run_carries_the_verdicts_it_failed() {
    let p = PlantParams::paper_vehicle();
    let run_from = |kph: f64| {
        let profile = Profile::Braking { initial_speed_mps: kph / 3.6, deceleration_mps2: 0.2 * 9.81, cruise_s: 0.5 };
        let scn = scenario(&format!("{kph} km/h"), p.clone(), profile, Some(2.0), Strategy::Paper);
        simulate(&scn, Strategy::Paper, |x| x.plant.battery.initial_soc = 0.6).expect("runs")
    };
    let fast = run_from(120.0);
    assert!(!fast.passed(), "braking from 120 km/h must break a limit");
    assert!(fast.broken.iter().any(|b| b.contains("charge_limit_exceeded_s")), "{:?}", fast.broken);
    let slow = run_from(60.0);
    assert!(slow.passed(), "{:?}", slow.broken);
}
