//! The search proposer (`propose --search cem`) and `eval`: proposals that a fresh
//! `verify` accepts, determinism per seed, well-formed reports, and refusals of bad
//! usage.

mod common;

use std::path::{Path, PathBuf};
use std::time::Duration;

use riskrl::cell::Cell;
use riskrl::env::EnvConfig;
use riskrl::measures::load_measures;
use riskrl::propose::cem::CemConfig;
use riskrl::propose::{ProposeOptions, Proposer, file_form, measures_file_text, propose};

/// Catches hangs only: a refusal takes milliseconds.
const HANG_LIMIT: Duration = Duration::from_secs(10);
/// Search budget of the end-to-end runs on the examples, s.
const EXAMPLE_BUDGET_S: &str = "15";
/// Budget plus loading and verification, with room for a shared machine.
const EXAMPLE_LIMIT: Duration = Duration::from_secs(60);

/// Runs `riskrl` with `args`, killing it after `limit`: (exit code, stdout, stderr,
/// time taken), stdout as text.
fn run_bounded(args: &[&str], limit: Duration) -> (Option<i32>, String, String, Duration) {
    let (code, stdout, stderr, took) = common::run_bounded(args, limit);
    (code, String::from_utf8_lossy(&stdout).into_owned(), stderr, took)
}

fn example(name: &str) -> PathBuf {
    common::examples().join(name).join("cell.yaml")
}

fn s(p: &Path) -> String {
    p.to_string_lossy().into_owned()
}

/// CEM on an example within a small budget: accepted, the JSON well formed, and the
/// measures file it writes passes `riskrl verify` in a fresh process.
fn proposal_passes_fresh_verify(name: &str) {
    let dir = common::scratch_dir(&format!("search-{name}"));
    let cell = s(&example(name));
    let out = s(&dir.join("measures.yaml"));
    let svg = s(&dir.join("before-after.svg"));
    let args = ["propose", &cell, "--search", "cem", "--budget", EXAMPLE_BUDGET_S, "--seed", "1"];
    let (code, stdout, stderr, took) =
        run_bounded(&[&args[..], &["--out", &out, "--svg", &svg, "--format", "json"]].concat(), EXAMPLE_LIMIT);
    assert_eq!(code, Some(0), "{name}: not accepted after {took:?}\n{stderr}\n{stdout}");
    let json: serde_json::Value = serde_json::from_str(&stdout).expect("propose JSON");
    for key in ["before", "after", "measures", "checks", "hazards", "search"] {
        assert!(json.get(key).is_some(), "{name}: no `{key}` in {stdout}");
    }
    assert_eq!(json["accepted"], true);
    assert_eq!(json["after"]["accepted"], true);
    assert_eq!(json["before"]["accepted"], false, "{name}: the example needs measures");
    let search = &json["search"];
    assert_eq!(search["method"], "cem");
    assert!(search["assessments"].as_u64().unwrap() > 0);
    // The search's own first accepted candidate, if it found one within the budget (the
    // proposal may come from polishing the whole-grid zone instead).
    match search["first_accepted_s"].as_f64() {
        Some(first) => {
            eprintln!("{name}: the search's first accepted candidate after {first:.2} s, whole run {took:.1?}")
        }
        None => eprintln!("{name}: accepted from polish alone, whole run {took:.1?}"),
    }
    let picture = std::fs::read_to_string(&svg).unwrap();
    assert!(picture.contains("without measures") && picture.contains("with the proposed measures"));
    let (code, stdout, stderr, _) = run_bounded(&["verify", &cell, "--measures", &out], HANG_LIMIT);
    assert_eq!(code, Some(0), "{name}: fresh verify refused the written measures\n{stderr}\n{stdout}");
}

#[test]
fn cem_proposal_for_workspace_sharing_passes_fresh_verify() {
    proposal_passes_fresh_verify("workspace-sharing");
}

#[test]
fn cem_proposal_for_direct_collaboration_passes_fresh_verify() {
    proposal_passes_fresh_verify("direct-collaboration");
}

fn small_search(seed: u64) -> ProposeOptions {
    let cem = CemConfig {
        budget: Duration::from_secs(600),
        seed,
        population: 16,
        max_iterations: Some(3),
        env: EnvConfig { frames: 8, rows: 16, cols: 16, surface_points: 100 },
        ..Default::default()
    };
    let mut options = ProposeOptions::new(Proposer::Search(cem), Duration::from_secs(600));
    options.polish_moves = 10;
    options
}

#[test]
fn cem_is_deterministic_per_seed() {
    let cell = example("workspace-sharing");
    let a = propose(&cell, &small_search(3)).unwrap();
    let b = propose(&cell, &small_search(3)).unwrap();
    let c = propose(&cell, &small_search(4)).unwrap();
    let (a_s, b_s, c_s) = (a.proposer.search().unwrap(), b.proposer.search().unwrap(), c.proposer.search().unwrap());
    assert_eq!(a_s.stats.iterations, 3);
    assert_eq!(a_s.stats.assessments, 48);
    assert_eq!(a.measures, b.measures);
    assert_eq!(a_s.reward, b_s.reward);
    assert_eq!(a_s.verified, b_s.verified);
    assert_ne!((&a.measures, a_s.reward), (&c.measures, c_s.reward), "another seed, another search");
}

#[test]
fn measures_file_reads_back_as_the_verified_measures() {
    let cell = Cell::load(&example("direct-collaboration")).unwrap();
    let p = propose(&example("direct-collaboration"), &small_search(1)).unwrap();
    // Noisy coordinates, as the policy grid produces them, including one past the grid.
    let noisy = vec![
        riskrl::measures::Measure::PhysicalBarrier(riskrl::measures::PhysicalBarrier {
            points: vec![[0.1 + 0.2, -0.7000000000000001], [1.0130000000000001, 99.0]],
        }),
        riskrl::measures::Measure::DetectionBarrier(riskrl::measures::DetectionBarrier {
            points: vec![[-1.6, -1.0], [1.6, -1.0]],
            active_s: [-1e-6, 6.0000004],
        }),
    ];
    let dir = common::scratch_dir("search-measures-file");
    for list in [file_form(&noisy, &cell), p.measures.clone()] {
        let text = measures_file_text(&list, &cell, false, "search");
        let words = text.lines().filter(|l| l.starts_with("  -")).flat_map(|l| l.split([' ', '[', ']', ',']));
        for number in words.filter(|w| w.parse::<f64>().is_ok()) {
            assert!(number.len() <= 8, "a long number `{number}` in\n{text}");
        }
        let path = dir.join("m.yaml");
        std::fs::write(&path, &text).unwrap();
        assert_eq!(load_measures(&path, &cell).unwrap(), list, "{text}");
    }
}

/// A folder of three cells: copies of both examples and the small UR5e test cell.
fn small_folder() -> PathBuf {
    let dir = common::scratch_dir("search-eval");
    let robots = dir.join("robots/arm6");
    std::fs::create_dir_all(&robots).unwrap();
    std::fs::copy(common::examples().join("robots/arm6/arm6.urdf"), robots.join("arm6.urdf")).unwrap();
    let cells = dir.join("cells");
    for (name, files) in
        [("workspace-sharing", &["cell.yaml"][..]), ("direct-collaboration", &["cell.yaml", "trajectory.csv"])]
    {
        let d = cells.join(name);
        std::fs::create_dir_all(&d).unwrap();
        for f in files {
            let text = std::fs::read_to_string(common::examples().join(name).join(f)).unwrap();
            std::fs::write(d.join(f), text.replace("../robots/", "../../robots/")).unwrap();
        }
    }
    std::fs::write(cells.join("ur5e.yaml"), common::ur5e_cell_yaml()).unwrap();
    cells
}

#[test]
fn eval_on_a_small_folder_gives_well_formed_json_and_a_plot() {
    let cells = small_folder();
    let svg = cells.parent().unwrap().join("acceptance.svg");
    let (code, stdout, stderr, _) = run_bounded(
        &["eval", &s(&cells), "--search", "cem", "--budget", "3", "--format", "json", "--svg", &s(&svg)],
        Duration::from_secs(90),
    );
    let json: serde_json::Value = serde_json::from_str(&stdout).expect("eval JSON");
    let summary = &json["summary"];
    assert_eq!(summary["cells"], 3);
    assert_eq!(summary["budget_s"], 3.0);
    let rows = json["cells"].as_array().unwrap();
    assert_eq!(rows.len(), 3);
    let accepted = rows.iter().filter(|r| r["accepted"] == true).count();
    assert_eq!(summary["accepted"], accepted);
    // The search is clock-bounded, so which cells it solves varies with load; the exit
    // code says what the report says: 0 exactly when every cell is accepted.
    assert_eq!(code, Some(if accepted == 3 { 0 } else { 1 }), "{summary}\n{stderr}");
    for r in rows {
        for key in [
            "cell",
            "file",
            "failing_checks",
            "max_risk",
            "reward",
            "floor_lost",
            "cycle_time_increase",
            "cost",
            "whole_grid_zone",
            "ratio_to_whole_grid",
            "at_whole_grid_cost",
            "tcp_volume_time",
            "wall_s",
            "first_accepted_s",
        ] {
            assert!(r.get(key).is_some(), "no `{key}` in {r}");
        }
        assert_eq!(r["accepted"] == true, r["failing_checks"].as_array().unwrap().is_empty(), "{r}");
        // A proposer that found an accepted candidate leads to an accepted proposal.
        assert!(!r["first_accepted_s"].is_number() || r["accepted"] == true, "{r}");
    }
    let names: Vec<&str> = rows.iter().map(|r| r["cell"].as_str().unwrap()).collect();
    assert_eq!(names, ["direct-collaboration", "ur5e-test", "workspace-sharing"], "sorted by file");
    let picture = std::fs::read_to_string(&svg).unwrap();
    assert!(picture.starts_with("<svg") && picture.contains("id=\"acceptance\""), "{picture}");
}

/// Bad usage of `propose` and `eval`: exit 2, one line on stderr naming the option or
/// file and what is wrong, nothing on stdout, at once.
#[test]
fn bad_usage_is_refused_in_one_line() {
    let dir = common::scratch_dir("search-usage");
    let cell = s(&example("workspace-sharing"));
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let broken = dir.join("broken");
    std::fs::create_dir_all(&broken).unwrap();
    std::fs::write(broken.join("a.yaml"), common::ur5e_cell_yaml()).unwrap();
    std::fs::write(broken.join("b.yaml"), common::ur5e_cell_yaml().replace("payload: 2.0", "payload: -2.0")).unwrap();
    let nowhere = s(&dir.join("no/such/folder/m.yaml"));
    let missing_model = s(&dir.join("no/such/folder/p.onnx"));
    let (empty, broken) = (s(&empty), s(&broken));
    let cem = ["--search", "cem"];
    let cases: Vec<(&str, Vec<&str>, &[&str])> = vec![
        ("no alternatives", vec!["propose", &cell, "--alternatives", "0"], &["--alternatives", "1 to 4"]),
        ("too many alternatives", vec!["propose", &cell, "--alternatives", "9"], &["--alternatives", "1 to 4"]),
        ("an unknown cost weight", vec!["propose", &cell, "--cost", "speed=1"], &["--cost", "unknown cost weight"]),
        ("a huge cost weight", vec!["propose", &cell, "--cost", "floor=1e308"], &["--cost", "lies in"]),
        ("a cost without a value", vec!["propose", &cell, "--cost", "floor"], &["--cost", "KEY=VALUE"]),
        ("too many polish moves", vec!["propose", &cell, "--polish-moves", "99999"], &["--polish-moves", "at most"]),
        (
            "an engineer's file that is missing",
            vec!["propose", &cell, "--against", &nowhere],
            &["m.yaml", "cannot read"],
        ),
        (
            "a missing model to start the search from",
            [&["propose", &cell, "--model", &missing_model][..], &cem].concat(),
            &["p.onnx"],
        ),
        (
            "too many samples to start the search from",
            [&["propose", &cell, "--model", &missing_model, "--samples", "65"][..], &cem].concat(),
            &["--samples", "at most 64"],
        ),
        (
            "samples for a search",
            [&["propose", &cell, "--samples", "4"][..], &cem].concat(),
            &["--samples", "--budget"],
        ),
        ("zero budget", [&["propose", &cell, "--budget", "0"][..], &cem].concat(), &["--budget", "more than 0"]),
        ("NaN budget", [&["propose", &cell, "--budget", "nan"][..], &cem].concat(), &["--budget", "NaN"]),
        ("huge budget", [&["propose", &cell, "--budget", "1e9"][..], &cem].concat(), &["--budget", "at most"]),
        (
            "out folder missing",
            [&["propose", &cell, "--out", &nowhere][..], &cem].concat(),
            &["--out", "does not exist"],
        ),
        ("out is the cell", [&["propose", &cell, "--out", &cell][..], &cem].concat(), &["--out", "cell file itself"]),
        ("cell missing", [&["propose", "nope.yaml"][..], &cem].concat(), &["nope.yaml", "cannot read"]),
        ("eval of an empty folder", [&["eval", &empty][..], &cem].concat(), &["empty", "no cell files"]),
        ("eval of a file", [&["eval", &cell][..], &cem].concat(), &["cell.yaml", "not a folder"]),
        ("eval with a broken cell", [&["eval", &broken][..], &cem].concat(), &["b.yaml", "robot.payload"]),
    ];
    let mut slowest = (Duration::ZERO, "");
    for (what, args, expect) in &cases {
        let (code, stdout, stderr, took) = run_bounded(args, HANG_LIMIT);
        common::assert_refused(what, code, &stdout, &stderr, expect);
        if took > slowest.0 {
            slowest = (took, what);
        }
    }
    eprintln!("slowest refusal: {} in {:?}", slowest.1, slowest.0);
}
