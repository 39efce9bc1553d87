//! `eval` against the baselines and on many machines: every row carries the planted
//! reference beside its cell (accepted or not, costed), and `eval DIR --shard I/N
//! --out OUT` then `eval merge OUT` gives the summary of one unsharded run, byte for
//! byte, for N = 1 and N = 3. The proposals must not depend on the clock for that: the
//! shipped policy's seeded rollouts, polish cut at a few moves and a budget that never
//! runs out first. The merge refuses what is not one whole run in one line.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::Duration;

use serde_json::json;

/// A run over the test folder's three cells, with room for a shared 2-core machine.
const RUN_LIMIT: Duration = Duration::from_secs(300);
/// A refusal takes milliseconds; more is a hang.
const HANG_LIMIT: Duration = Duration::from_secs(10);

fn s(p: &Path) -> String {
    p.to_string_lossy().into_owned()
}

fn shipped_model() -> String {
    s(&Path::new(env!("CARGO_MANIFEST_DIR")).join("models/policy.onnx"))
}

/// Options whose proposals are the same on every machine and at every load.
fn deterministic() -> Vec<String> {
    ["--model", &shipped_model(), "--samples", "2", "--polish-moves", "10", "--budget", "600"]
        .map(String::from)
        .to_vec()
}

/// The whole-grid zone of the UR5e test cell (grid from -1.5 to 1.5 m, zones up to
/// 2.5 m), written as an engineer would.
const WHOLE_GRID_REFERENCE: &str =
    "riskrl: 1\nmeasures:\n  - tcp_zone: { min: [-1.5, -1.5, 0.0], max: [1.5, 1.5, 2.5] }\n";
/// A 0.2 m cube on the floor under the robot's table, which the TCP never enters: it
/// changes nothing, so the reference is not accepted.
const USELESS_REFERENCE: &str =
    "riskrl: 1\nmeasures:\n  - tcp_zone: { min: [-0.1, -0.1, 0.0], max: [0.1, 0.1, 0.2] }\n";

/// Three small cells: `a/cell.yaml` with the whole-grid zone as its reference,
/// `b/cell.yaml` with a reference that is not accepted, `c.yaml` without one; and a
/// `reference.measures.yaml` directly in the folder, which is no cell.
/// The cells, written once per test binary: the tests run in parallel, and a folder
/// written again by one would vanish under another's shards.
fn folder() -> PathBuf {
    static FOLDER: OnceLock<PathBuf> = OnceLock::new();
    FOLDER.get_or_init(write_folder).clone()
}

fn write_folder() -> PathBuf {
    let dir = common::scratch_dir("eval-shards").join("cells");
    let cell = |name: &str| common::ur5e_cell_yaml().replace("name: ur5e-test", &format!("name: {name}"));
    for (sub, name, reference) in [("a", "ur5e-a", WHOLE_GRID_REFERENCE), ("b", "ur5e-b", USELESS_REFERENCE)] {
        std::fs::create_dir_all(dir.join(sub)).unwrap();
        std::fs::write(dir.join(sub).join("cell.yaml"), cell(name).replace("payload: 2.0", "payload: 1.5")).unwrap();
        std::fs::write(dir.join(sub).join("reference.measures.yaml"), reference).unwrap();
    }
    std::fs::write(dir.join("c.yaml"), cell("ur5e-c")).unwrap();
    std::fs::write(dir.join("reference.measures.yaml"), WHOLE_GRID_REFERENCE).unwrap();
    dir
}

fn riskrl(args: &[String]) -> (Option<i32>, String, String) {
    let (code, stdout, stderr, _) = common::run_bounded(args, RUN_LIMIT);
    (code, String::from_utf8_lossy(&stdout).into_owned(), stderr)
}

fn args(parts: &[&str], extra: &[String]) -> Vec<String> {
    parts.iter().map(|p| p.to_string()).chain(extra.iter().cloned()).collect()
}

/// The `"summary": { ... }` block of an `eval --format json` output, as printed.
fn summary_text(json: &str) -> String {
    let start = json.find("\n  \"summary\": {").expect("a summary");
    let end = start + json[start..].find("\n  },").expect("the summary's end");
    json[start..end].to_string()
}

/// The rows without their wall times, which differ from run to run.
fn rows_without_timings(json: &str) -> Vec<serde_json::Value> {
    let v: serde_json::Value = serde_json::from_str(json).expect("eval JSON");
    let mut rows = v["cells"].as_array().expect("rows").clone();
    for r in &mut rows {
        let r = r.as_object_mut().unwrap();
        r.remove("wall_s");
        r.remove("first_accepted_s");
    }
    rows
}

/// What the three shards of one run left, run at once into one folder while merges
/// were tried: each of those merges either named a missing cell or (at the end)
/// reported, never met half a file.
struct ThreeShards {
    out: PathBuf,
    merges_tried: usize,
}

fn three_shards() -> &'static ThreeShards {
    static SHARDS: OnceLock<ThreeShards> = OnceLock::new();
    SHARDS.get_or_init(|| {
        let dir = folder();
        let out = dir.parent().unwrap().join("out-3");
        let mut children: Vec<_> = (0..3)
            .map(|i| {
                let a = args(&["eval", &s(&dir), "--shard", &format!("{i}/3"), "--out", &s(&out)], &deterministic());
                Command::new(env!("CARGO_BIN_EXE_riskrl"))
                    .args(&a)
                    .stdout(Stdio::null())
                    .stderr(Stdio::piped())
                    .spawn()
                    .unwrap()
            })
            .collect();
        let started = std::time::Instant::now();
        let mut merges_tried = 0;
        while children.iter_mut().any(|c| c.try_wait().unwrap().is_none()) {
            assert!(started.elapsed() < RUN_LIMIT, "the shards did not finish");
            if out.is_dir() {
                let (code, _, stderr, _) = common::run_bounded(&["eval", "merge", &s(&out)], HANG_LIMIT);
                merges_tried += 1;
                let waiting = code == Some(2) && (stderr.contains("no result for") || stderr.contains("holds no"));
                assert!(waiting || matches!(code, Some(0 | 1)), "a merge met a partial file: {code:?} {stderr}");
            }
            std::thread::sleep(Duration::from_millis(200));
        }
        for c in children {
            let o = c.wait_with_output().unwrap();
            assert_eq!(o.status.code(), Some(0), "a shard exits 0 once its results are written: {o:?}");
        }
        ThreeShards { out, merges_tried }
    })
}

#[test]
fn merged_shards_give_the_unsharded_summary_for_one_and_three_shards() {
    let dir = folder();
    let (whole_code, whole, stderr) = riskrl(&args(&["eval", &s(&dir), "--format", "json"], &deterministic()));
    assert!(matches!(whole_code, Some(0 | 1)), "{stderr}");

    let out1 = dir.parent().unwrap().join("out-1");
    let (code, stdout, stderr) =
        riskrl(&args(&["eval", &s(&dir), "--shard", "0/1", "--out", &s(&out1)], &deterministic()));
    assert_eq!(code, Some(0), "{stderr}");
    assert!(stdout.contains("3 results written"), "{stdout}");
    let (code1, merged1, stderr) = riskrl(&args(&["eval", "merge", &s(&out1), "--format", "json"], &[]));
    assert_eq!(code1, whole_code, "{stderr}");

    let shards = three_shards();
    let (code3, merged3, stderr) = riskrl(&args(&["eval", "merge", &s(&shards.out), "--format", "json"], &[]));
    assert_eq!(code3, whole_code, "{stderr}");
    eprintln!("merges tried while the shards ran: {}", shards.merges_tried);

    assert_eq!(summary_text(&merged1), summary_text(&whole), "N = 1");
    assert_eq!(summary_text(&merged3), summary_text(&whole), "N = 3");
    assert_eq!(rows_without_timings(&merged3), rows_without_timings(&whole));
    let mut names: Vec<String> = std::fs::read_dir(&shards.out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["a.json", "b.json", "c.yaml.json"], "one file per cell and no temporary file left");

    // The table view of the merge is the unsharded table but for the wall times.
    let (_, table, _) = riskrl(&args(&["eval", "merge", &s(&shards.out)], &[]));
    assert!(table.contains("Planted references (reference.measures.yaml beside the cell) on 2 cells, 1 accepted"));
    assert!(table.contains("NOT ACCEPTED: no valid reference"), "{table}");
}

#[test]
fn rows_carry_the_planted_reference_checked_and_costed() {
    let (code, json, stderr) = riskrl(&args(&["eval", "merge", &s(&three_shards().out), "--format", "json"], &[]));
    assert!(matches!(code, Some(0 | 1)), "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let rows = v["cells"].as_array().unwrap();
    let names: Vec<&str> = rows.iter().map(|r| r["cell"].as_str().unwrap()).collect();
    assert_eq!(names, ["ur5e-a", "ur5e-b", "ur5e-c"], "the folder's order; the flat reference file is no cell");

    // a: the reference is the whole-grid zone, so `eval`'s check of the file must give
    // what `propose` computed for its own whole-grid baseline.
    let (a, whole) = (&rows[0]["reference"], &rows[0]["whole_grid_zone"]);
    assert!(a["file"].as_str().unwrap().ends_with("a/reference.measures.yaml"), "{a}");
    for key in ["accepted", "cycle_time_increase", "floor_lost", "measures", "cost"] {
        assert_eq!(a[key], whole[key], "{key}: {a} vs {whole}");
    }
    assert_eq!(a["accepted"], true, "the whole-grid zone holds on the UR5e cell: {a}");
    assert!(a.get("not_accepted_because").is_none(), "{a}");
    if rows[0]["accepted"] == true {
        let ratio = rows[0]["cost"].as_f64().unwrap() / a["cost"].as_f64().unwrap();
        let got = rows[0]["cost_ratio_to_reference"].as_f64().unwrap();
        assert!((got - ratio).abs() < 1e-8, "{got} vs {ratio}");
        assert_eq!(rows[0]["cost_ratio_to_reference"], rows[0]["cost_ratio_to_whole_grid"]);
    }

    // b: the cube changes nothing. Its cost by hand: no cycle time, no floor, one
    // measure (weight 0.01) and 0.2³ m³ active the 3 s cycle (weight 1e-4):
    // 0.01 + 1e-4 × 0.008 × 3 = 0.0100024.
    let b = &rows[1]["reference"];
    assert_eq!(b["accepted"], false, "{b}");
    assert!(b["not_accepted_because"].as_str().unwrap().contains("risks_acceptable"), "{b}");
    assert_eq!(b["cycle_time_increase"], 0.0);
    assert_eq!(b["measures"], 1);
    assert!((b["cost"].as_f64().unwrap() - 0.0100024).abs() < 1e-9, "{b}");
    assert!(rows[1]["cost_ratio_to_reference"].is_null(), "no ratio to a reference that is not accepted");

    // c: none, said as null.
    assert!(rows[2]["reference"].is_null(), "{}", rows[2]);
    assert!(rows[2]["cost_ratio_to_reference"].is_null());

    let summary = &v["summary"];
    assert_eq!(summary["with_reference"], 2);
    assert_eq!(summary["reference_accepted"], 1);
    assert_eq!(summary["reference_median_cycle_time_increase"], a["cycle_time_increase"]);
    let a_cheaper = rows[0]["accepted"] == true && rows[0]["cost"].as_f64() < a["cost"].as_f64();
    assert_eq!(summary["cheaper_than_reference"], u64::from(a_cheaper));
    assert_eq!(summary["median_cost_ratio_to_reference"], rows[0]["cost_ratio_to_reference"]);
    assert!(v["timings"]["median_wall_s"].is_number(), "wall times are apart from the summary");
    assert!(summary.get("median_wall_s").is_none());
}

/// A result file of the three-shard run, as JSON to edit.
fn record(name: &str) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(three_shards().out.join(name)).unwrap()).unwrap()
}

fn write_json(path: &Path, v: &serde_json::Value) {
    std::fs::write(path, serde_json::to_string_pretty(v).unwrap()).unwrap();
}

/// A folder holding copies of the three-shard run's files `names`.
fn copies(dir: &Path, sub: &str, names: &[&str]) -> PathBuf {
    let d = dir.join(sub);
    std::fs::create_dir_all(&d).unwrap();
    for n in names {
        std::fs::copy(three_shards().out.join(n), d.join(n)).unwrap();
    }
    d
}

#[test]
fn merge_refuses_what_is_not_one_whole_run() {
    let out = &three_shards().out;
    let dir = common::scratch_dir("eval-shards-merge");
    let all = ["a.json", "b.json", "c.yaml.json"];

    let missing = copies(&dir, "missing", &all[..2]);
    let duplicate = copies(&dir, "duplicate", &all[..1]);
    let other_seed = copies(&dir, "other-seed", &all[..2]);
    let mut r = record("c.yaml.json");
    r["run"]["seed"] = 7.into();
    write_json(&other_seed.join("c.yaml.json"), &r);
    let other_model = copies(&dir, "other-model", &all[..2]);
    let mut r = record("c.yaml.json");
    r["run"]["model_sha256"] = "00".into();
    write_json(&other_model.join("c.yaml.json"), &r);
    let other_options = copies(&dir, "other-options", &all[..2]);
    let mut r = record("c.yaml.json");
    r["run"]["polish_moves"] = 5000.into();
    write_json(&other_options.join("c.yaml.json"), &r);
    let truncated = copies(&dir, "truncated", &all[..2]);
    let text = std::fs::read_to_string(out.join("c.yaml.json")).unwrap();
    std::fs::write(truncated.join("c.yaml.json"), &text[..text.len() / 2]).unwrap();
    let inconsistent = copies(&dir, "inconsistent", &all[..2]);
    let mut r = record("c.yaml.json");
    r["index"] = 5.into();
    write_json(&inconsistent.join("c.yaml.json"), &r);
    let huge_run = copies(&dir, "huge-run", &all[..2]);
    let mut r = record("c.yaml.json");
    r["run"]["cells"] = 1_000_000_000_000u64.into();
    write_json(&huge_run.join("c.yaml.json"), &r);
    let other_format = copies(&dir, "other-format", &all[..2]);
    let mut r = record("c.yaml.json");
    r["format"] = "riskrl eval result 3".into();
    write_json(&other_format.join("c.yaml.json"), &r);
    let report = copies(&dir, "report", &all);
    std::fs::write(report.join("report.json"), "{ \"summary\": {}, \"cells\": [] }").unwrap();
    let huge = copies(&dir, "huge", &all);
    std::fs::write(huge.join("big.json"), " ".repeat(2 << 20)).unwrap();
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let nowhere = dir.join("no-such-folder");
    let svg_nowhere = dir.join("no/such/folder/a.svg");

    let cases: Vec<(&str, Vec<String>, Vec<&str>)> = vec![
        ("a shard missing", vec![s(&missing)], vec!["missing", "no result for the cell at index 2", "--shard 2/3"]),
        ("a cell twice", vec![s(out), s(&duplicate)], vec!["duplicate/a.json", "`index`", "also in"]),
        ("another seed", vec![s(&other_seed)], vec!["c.yaml.json", "run.seed", "different runs"]),
        ("another model", vec![s(&other_model)], vec!["c.yaml.json", "run.model_sha256", "different runs"]),
        ("other options", vec![s(&other_options)], vec!["c.yaml.json", "run.polish_moves", "different runs"]),
        ("a file cut short", vec![s(&truncated)], vec!["c.yaml.json", "cut short"]),
        ("an index past the cells", vec![s(&inconsistent)], vec!["c.yaml.json", "inconsistent", "index"]),
        ("a run of a trillion cells", vec![s(&huge_run)], vec!["c.yaml.json", "run.cells"]),
        ("another format", vec![s(&other_format)], vec!["c.yaml.json", "`format`", "reads `riskrl eval result 2`"]),
        ("an eval report among the results", vec![s(&report)], vec!["report.json", "not a result file"]),
        ("a huge file", vec![s(&huge)], vec!["big.json", "over the limit"]),
        ("an empty folder", vec![s(&empty)], vec!["empty", "holds no eval results"]),
        ("a folder that is not there", vec![s(&nowhere)], vec!["no-such-folder", "no such file or folder"]),
        (
            "an SVG folder that is not there",
            vec![s(out), "--svg".into(), s(&svg_nowhere)],
            vec!["--svg", "does not exist"],
        ),
    ];
    for (what, inputs, expect) in &cases {
        let a = args(&["eval", "merge"], inputs);
        let (code, stdout, stderr, took) = common::run_bounded(&a, HANG_LIMIT);
        common::assert_refused(what, code, &String::from_utf8_lossy(&stdout), &stderr, expect);
        assert!(took < HANG_LIMIT, "{what}: {took:?}");
    }
    let (code, _, stderr, _) = common::run_bounded(&["eval", "merge"], HANG_LIMIT);
    assert_eq!(code, Some(2), "no folder to merge: {stderr}");
}

/// Shard 2/3 — the cell `c.yaml` alone — of a folder with the test folder's cell names
/// but another `c.yaml` (a comment added: the same cell to the assessment, another
/// file), written into `out-other`.
fn shard_of_another_folder() -> PathBuf {
    let dir = folder();
    let other = dir.parent().unwrap().join("other-cells");
    for sub in ["a", "b"] {
        std::fs::create_dir_all(other.join(sub)).unwrap();
        for f in ["cell.yaml", "reference.measures.yaml"] {
            std::fs::copy(dir.join(sub).join(f), other.join(sub).join(f)).unwrap();
        }
    }
    let c = std::fs::read_to_string(dir.join("c.yaml")).unwrap();
    std::fs::write(other.join("c.yaml"), c + "# the same cell, another file\n").unwrap();
    let out = dir.parent().unwrap().join("out-other");
    let (code, _, stderr) = riskrl(&args(&["eval", &s(&other), "--shard", "2/3", "--out", &s(&out)], &deterministic()));
    assert_eq!(code, Some(0), "{stderr}");
    out
}

#[test]
fn merge_refuses_rows_that_contradict_themselves_and_cells_not_of_the_run() {
    let out = &three_shards().out;
    let dir = common::scratch_dir("eval-shards-rows");
    let two = ["a.json", "b.json"];
    // The result file of `c.yaml`, edited by `edit`, beside the other two cells' files.
    let edited = |name: &str, edit: &dyn Fn(&mut serde_json::Value)| -> String {
        let d = copies(&dir, name, &two);
        let mut r = record("c.yaml.json");
        edit(&mut r);
        // JSON holds no infinity nor NaN: a number too large for a double stands in.
        let text = serde_json::to_string_pretty(&r).unwrap().replace("123456.789", "1e999");
        std::fs::write(d.join("c.yaml.json"), text).unwrap();
        s(&d)
    };
    let row = |r: &mut serde_json::Value, pairs: &[(&str, serde_json::Value)]| {
        for (k, v) in pairs {
            r["result"][*k] = v.clone();
        }
    };
    let other_out = shard_of_another_folder();
    let foreign = copies(&dir, "another-folder", &two);
    std::fs::copy(other_out.join("c.yaml.json"), foreign.join("c.yaml.json")).unwrap();
    let foreign = s(&foreign);

    let cases: Vec<(&str, Vec<String>, Vec<&str>)> = vec![
        (
            "accepted with a risk above the acceptable level",
            vec![edited("risk", &|r| {
                row(
                    r,
                    &[
                        ("accepted", json!(true)),
                        ("failing_checks", json!([])),
                        ("max_risk", json!(5)),
                        ("acceptable_level", json!(2)),
                        ("unacceptable", json!(0)),
                    ],
                )
            })],
            vec!["c.yaml.json", "`result.max_risk`", "is 5, above `acceptable_level` 2", "contradicts itself"],
        ),
        (
            "accepted with a failing check",
            vec![edited("failing", &|r| {
                row(
                    r,
                    &[
                        ("accepted", json!(true)),
                        ("failing_checks", json!(["risks_acceptable"])),
                        ("max_risk", json!(2)),
                        ("acceptable_level", json!(2)),
                        ("unacceptable", json!(0)),
                    ],
                )
            })],
            vec!["c.yaml.json", "`result.failing_checks`", "holds `risks_acceptable`, yet `accepted` is true"],
        ),
        (
            "a cost of -5",
            vec![edited("negative", &|r| row(r, &[("cost", json!(-5))]))],
            vec!["c.yaml.json", "`result.cost`", "is -5, below 0"],
        ),
        (
            "an infinite cost",
            vec![edited("infinite", &|r| row(r, &[("cost", json!(123456.789))]))],
            vec!["c.yaml.json", "`result.cost`", "number out of range"],
        ),
        (
            "a NaN cost",
            vec![edited("nan", &|r| row(r, &[("cost", json!("NaN"))]))],
            vec!["c.yaml.json", "`result.cost`", "invalid type: string \"NaN\""],
        ),
        (
            "the review's row: accepted at risk 5 with a failing check and a cost of -5",
            vec![edited("review", &|r| {
                row(
                    r,
                    &[
                        ("accepted", json!(true)),
                        ("max_risk", json!(5)),
                        ("failing_checks", json!(["risks_acceptable"])),
                        ("cost", json!(-5)),
                    ],
                )
            })],
            vec!["c.yaml.json", "`result.cost`", "contradicts itself"],
        ),
        (
            "a negative whole-grid cost",
            vec![edited("whole-grid", &|r| r["result"]["whole_grid_zone"]["cost"] = json!(-1))],
            vec!["c.yaml.json", "`result.whole_grid_zone.cost`", "is -1, below 0"],
        ),
        (
            "a negative raw cost in the ablation",
            vec![edited("raw", &|r| r["result"]["ablation"]["raw_cost"] = json!(-0.5))],
            vec!["c.yaml.json", "`result.ablation.raw_cost`", "is -0.5, below 0"],
        ),
        (
            "a row of another cell",
            vec![edited("other-cell", &|r| row(r, &[("file", json!("cells/b/cell.yaml"))]))],
            vec!["c.yaml.json", "inconsistent", "`result.file`"],
        ),
        (
            "a changed cell file digest",
            vec![edited("cell-digest", &|r| r["cell_sha256"] = json!("0".repeat(64)))],
            vec!["c.yaml.json", "`cell_sha256`", "run.cells_sha256", "cell `c.yaml` at index 2"],
        ),
        (
            "a robot file with another digest than in the other rows",
            vec![edited("urdf-digest", &|r| r["inputs"][0]["sha256"] = json!("1".repeat(64)))],
            vec!["c.yaml.json", "`inputs[0].sha256`", "the URDF", "ur5e.urdf changed between the shards"],
        ),
        (
            "another riskrl build",
            vec![edited("commit", &|r| r["run"]["riskrl_commit"] = json!("0".repeat(40)))],
            vec!["c.yaml.json", "`run.riskrl_commit`", "different runs"],
        ),
        (
            "a file of the earlier format",
            vec![edited("format-1", &|r| r["format"] = json!("riskrl eval result 1"))],
            vec!["c.yaml.json", "`format`", "written by an earlier riskrl", "rerun the shards"],
        ),
        (
            "a shard of another folder with the same cell names",
            vec![foreign],
            vec!["c.yaml.json", "`run.cells_sha256`", "different runs"],
        ),
        ("a shard given twice", vec![s(out), s(out)], vec!["a.json", "`index`", "also in"]),
        (
            "a shard missing",
            vec![s(&copies(&dir, "missing", &two))],
            vec!["missing", "no result for the cell at index 2", "--shard 2/3"],
        ),
    ];
    for (what, inputs, expect) in &cases {
        let a = args(&["eval", "merge"], inputs);
        let (code, stdout, stderr, took) = common::run_bounded(&a, HANG_LIMIT);
        common::assert_refused(what, code, &String::from_utf8_lossy(&stdout), &stderr, expect);
        assert!(took < HANG_LIMIT, "{what}: {took:?}");
    }
    // The unedited files of the run merge, the other folder's shard holds its own row.
    let (code, _, stderr) = riskrl(&args(&["eval", "merge", &s(out)], &[]));
    assert!(matches!(code, Some(0 | 1)), "{stderr}");
    let foreign: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(other_out.join("c.yaml.json")).unwrap()).unwrap();
    let ours = record("c.yaml.json");
    assert_ne!(foreign["cell_sha256"], ours["cell_sha256"], "another file");
    assert_eq!(foreign["inputs"], ours["inputs"], "the same robot");
}
