//! The hard validation checks in their quick form: every Pass/Fail entry
//! must pass. Paper trends (Agrees/Departs) are reported by `surfvib
//! validate`, not asserted. Run in release:
//! `cargo test --release -p surfvib-plant --test integration -- validation::`.

use surfvib_plant::validation::{contact, hard, Entry, Quality, Verdict};

fn assert_hard_pass(entries: &[Entry]) {
    let hard: Vec<&Entry> = entries.iter().filter(|e| e.verdict.is_hard()).collect();
    assert!(!hard.is_empty(), "the case has no hard check");
    let failed: Vec<String> = hard
        .iter()
        .filter(|e| e.verdict != Verdict::Pass)
        .map(|e| {
            format!(
                "[{}] {}: expected {}, obtained {} ({})",
                e.section, e.name, e.expected, e.obtained, e.note
            )
        })
        .collect();
    assert!(failed.is_empty(), "failed:\n{}", failed.join("\n"));
}

#[test]
fn paper_totals() {
    assert_hard_pass(&hard::paper_totals(Quality::Quick));
}

#[test]
fn wave_travel_time() {
    assert_hard_pass(&hard::wave_travel(Quality::Quick));
}

#[test]
fn natural_frequencies() {
    assert_hard_pass(&hard::natural_frequencies(Quality::Quick));
}

#[test]
fn energy_balance() {
    assert_hard_pass(&hard::energy_balance(Quality::Quick));
}

#[test]
fn convergence_without_vibration() {
    assert_hard_pass(&hard::convergence(0.0, Quality::Quick));
}

#[test]
fn convergence_with_vibration() {
    assert_hard_pass(&hard::convergence(20.0, Quality::Quick));
}

#[test]
fn every_case_is_listed_once() {
    let cases = surfvib_plant::validation::all_cases();
    let mut names: Vec<&str> = cases.iter().map(|c| c.name).collect();
    names.sort_unstable();
    let n = names.len();
    names.dedup();
    assert_eq!(names.len(), n, "duplicate case names");
}

#[test]
fn kinematic_closed_form() {
    assert_hard_pass(&contact::kinematic(Quality::Quick));
}

#[test]
fn no_drift() {
    assert_hard_pass(&contact::no_drift(Quality::Quick));
}

#[test]
fn energy_audit() {
    assert_hard_pass(&contact::energy_audit(Quality::Quick));
}

#[test]
fn wave_reach_coulomb() {
    assert_hard_pass(&contact::wave_reach(
        surfvib_shared::config::FrictionModel::Coulomb,
        Quality::Quick,
    ));
}

#[test]
fn wave_reach_default_law() {
    assert_hard_pass(&contact::wave_reach(
        surfvib_shared::config::FrictionModel::Elastoplastic,
        Quality::Quick,
    ));
}
