//! What makes a proposal worth picking: the refined check refuses a verdict that
//! depends on sampling, the reported proposal is the cheapest accepted one, the
//! alternatives lie on the cost frontier, the reward prices the user's cost, and
//! `verify` gives every measure its reason.

mod common;

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use riskrl::cell::CostWeights;
use riskrl::cost::Cost;
use riskrl::env::{EnvConfig, EnvSpec, RewardFigures, reward};
use riskrl::propose::cem::CemConfig;
use riskrl::propose::{ProposeOptions, Proposer, propose};

const LIMIT: Duration = Duration::from_secs(120);

fn example(name: &str) -> PathBuf {
    common::examples().join(name).join("cell.yaml")
}

fn fixture(name: &str) -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures").join(name).to_string_lossy().into_owned()
}

fn run(args: &[&str]) -> (Option<i32>, String, String) {
    let (code, stdout, stderr, _) = common::run_bounded(args, LIMIT);
    (code, String::from_utf8_lossy(&stdout).into_owned(), stderr)
}

/// Two zones that `verify` accepted at the cell's 40 frames and that failed at 80 (found
/// by a local search that had only `verify` as its oracle) before zones were judged as
/// the safety controller carries them out. With the controller's 40 mm position
/// tolerance they hold fewer frames, and the file is refused at every count assessed
/// (the frame intervals bounded, a finer count finds no less), and the report says
/// which frames the tolerance leaves uncredited.
#[test]
fn a_file_accepted_only_by_sampling_is_refused_once_the_tolerance_counts() {
    let cell = example("workspace-sharing").to_string_lossy().into_owned();
    let m = fixture("ws-fails-at-twice-the-frames.measures.yaml");
    let (code, stdout, stderr) = run(&["verify", &cell, "--measures", &m, "--format", "json"]);
    let json: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let trials: Vec<(u64, bool)> = json["frames"]["trials"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| (t["frames"].as_u64().unwrap(), t["accepted"].as_bool().unwrap()))
        .collect();
    assert!(trials.iter().all(|&(_, accepted)| !accepted), "{trials:?} {stderr}");
    assert_eq!(json["summary"]["accepted"], false);
    let uncredited: usize = json["measures"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|m| m["zone"]["uncredited_frames"].as_array().map(Vec::len))
        .sum();
    assert!(uncredited > 0, "the tolerance takes frames from the zones");
    assert_eq!(code, Some(1));
    // The engineer's own file holds at every refinement.
    let own = common::examples().join("workspace-sharing/measures.yaml").to_string_lossy().into_owned();
    let (code, stdout, _) = run(&["verify", &cell, "--measures", &own, "--refine"]);
    assert_eq!(code, Some(0), "{stdout}");
    assert!(stdout.contains("Refined check: the verdict and every check hold"), "{stdout}");
}

/// `verify` gives each measure of the engineer's file its reason: the hazards that
/// are unacceptable without it, and its share of the cycle time and floor. On
/// direct-collaboration the light curtain turns out not to be needed (the cell is
/// accepted without it) while it closes 8.5 % of the free floor.
#[test]
fn verify_gives_each_measure_its_reason() {
    let cell = example("direct-collaboration").to_string_lossy().into_owned();
    let own = common::examples().join("direct-collaboration/measures.yaml").to_string_lossy().into_owned();
    let (code, stdout, stderr) = run(&["verify", &cell, "--measures", &own, "--format", "json"]);
    assert_eq!(code, Some(0), "{stderr}");
    let json: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let reasons = json["reasons"].as_array().unwrap();
    assert_eq!(reasons.len(), 2);
    let (curtain, zone) = (&reasons[0], &reasons[1]);
    assert_eq!(curtain["unneeded"], true, "{curtain}");
    assert!(curtain["addresses"].as_array().unwrap().is_empty(), "{curtain}");
    assert_eq!(zone["unneeded"], false, "{zone}");
    assert!(!zone["addresses"].as_array().unwrap().is_empty(), "{zone}");
    // The curtain slows nothing and closes all the floor lost; the zone carries the
    // whole cycle-time increase.
    let cost = &json["cost"];
    assert_eq!(curtain["cycle_time_share"].as_f64(), Some(0.0));
    assert!((curtain["floor_share"].as_f64().unwrap() - cost["floor_lost"].as_f64().unwrap()).abs() < 1e-6);
    let total = cost["cycle_time_increase"].as_f64().unwrap();
    assert!((zone["cycle_time_share"].as_f64().unwrap() - total).abs() < 1e-6, "{reasons:?}");
    let (_, table, _) = run(&["verify", &cell, "--measures", &own]);
    assert!(table.contains("NOT NEEDED: the cell is accepted without it"), "{table}");
    let (_, md, _) = run(&["verify", &cell, "--measures", &own, "--format", "md"]);
    assert!(md.contains("## Why each measure") && md.contains("| 1 | light curtain |"), "{md}");
}

/// The proposal is the cheapest of the alternatives, each on the frontier (none
/// dominated by another), and cheaper than one zone over the whole grid.
#[test]
fn the_proposal_is_the_cheapest_accepted_and_the_alternatives_are_on_the_frontier() {
    let cem = CemConfig {
        seed: 1,
        population: 16,
        max_iterations: Some(4),
        env: EnvConfig { frames: 8, rows: 16, cols: 16, surface_points: 100 },
        ..Default::default()
    };
    let mut options = ProposeOptions::new(Proposer::Search(cem), Duration::from_secs(600));
    options.alternatives = 3;
    options.polish_moves = 40;
    let p = propose(&example("direct-collaboration"), &options).unwrap();
    assert!(p.accepted(), "{:?}", p.report.checks);
    let cost = p.report.cost.unwrap();
    assert!(!p.alternatives.is_empty() && p.alternatives.len() <= 3);
    assert_eq!(p.alternatives[0].measures, p.measures, "the proposal comes first");
    for a in &p.alternatives {
        assert!(cost.total <= a.cost.total + 1e-9, "{} is cheaper than the proposal", a.favours);
        assert!(!p.alternatives.iter().any(|b| b.cost.dominates(&a.cost)), "{} is dominated", a.favours);
    }
    let whole = p.accepted_baseline("whole_grid_zone").expect("the whole-grid zone is accepted here");
    assert!(cost.total < whole.total, "{cost:?} against the whole-grid zone's {whole:?}");
    // The engineer's file beside the cell is costed the same way.
    let engineer = p.baselines.iter().find(|b| b.name == "engineer").expect("measures.yaml beside the cell");
    assert!(engineer.accepted && engineer.cost.measures == 2);
}

/// A set given as `also_from` (what the expert of `train --imitate` gives: a planted
/// reference) is polished as a start of its own and ends no dearer than it: here the
/// engineer's file, with a search too short to find anything as cheap.
#[test]
fn polish_also_starts_from_a_given_set_and_never_ends_dearer() {
    let cem = CemConfig {
        seed: 1,
        population: 4,
        max_iterations: Some(1),
        env: EnvConfig { frames: 8, rows: 16, cols: 16, surface_points: 100 },
        ..Default::default()
    };
    let cell = example("direct-collaboration");
    let loaded = riskrl::cell::Cell::load(&cell).unwrap();
    let engineer = riskrl::measures::load_measures(&cell.with_file_name("measures.yaml"), &loaded).unwrap();
    let mut options = ProposeOptions::new(Proposer::Search(cem), Duration::from_secs(600));
    options.polish_moves = 20;
    options.also_from = Some(engineer);
    let p = propose(&cell, &options).unwrap();
    let run = p.polish.iter().find(|r| r.start == "reference").expect("a polish run from the given set");
    let given = p.baselines.iter().find(|b| b.name == "engineer").expect("the same file, beside the cell");
    assert!(given.accepted);
    let reached = run.result_cost.expect("polish from an accepted set holds");
    assert!(reached <= given.cost.total + 1e-9, "polish ended dearer: {reached} > {}", given.cost.total);
    assert!(p.accepted());
}

/// The reward of a change is the documented formula: the risk terms relative to the
/// cell's baseline, less `reward.cost` × the change of the user's cost. Here the risk
/// figures stay and the cost rises by +100 % cycle time (1.0 with the default
/// weights), so the reward is −0.1 × 1.0 = −0.1 with the default `reward.cost` 0.1.
#[test]
fn the_reward_of_a_doubled_cycle_time_is_what_the_docs_say() {
    let cell = riskrl::cell::Cell::load(&example("workspace-sharing")).unwrap();
    assert_eq!(cell.file.reward.cost, 0.1, "the example keeps the default");
    let spec = Arc::new(EnvSpec::new(&cell, EnvConfig { frames: 8, rows: 16, cols: 16, surface_points: 100 }).unwrap());
    let doubled = Cost::new(&CostWeights::default(), 1.0, 0.0, 0, 0.0);
    assert_eq!(doubled.total, 1.0);
    let old = RewardFigures { cost: 0.0, ..spec.baseline.clone() };
    let new = RewardFigures { cost: doubled.total, ..spec.baseline.clone() };
    assert!((reward(&spec, &old, &new) - -0.1).abs() < 1e-12);
    // Halving the probability-of-contact sum with no cost: +α_PO × 0.5 = +2.5.
    let safer = RewardFigures { po_sum: spec.baseline.po_sum / 2.0, ..spec.baseline.clone() };
    assert!((reward(&spec, &old, &safer) - 2.5).abs() < 1e-9);
}
