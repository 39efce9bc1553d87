//! Hostile input to `eval`: bad folders, bad shards, bad output folders, numbers no
//! run needs, and broken files beside the cells. Each is refused with exit code 2 and
//! one line naming the option or file, before any proposal (quickly, nothing on
//! stdout, no result file written).

mod common;

use std::path::{Path, PathBuf};
use std::time::Duration;

/// A refusal takes milliseconds (loading a small cell about a second); more is a hang
/// or work done before the check.
const HANG_LIMIT: Duration = Duration::from_secs(10);

fn s(p: &Path) -> String {
    p.to_string_lossy().into_owned()
}

/// A folder of one valid small cell, and a second with `files` beside it (name, text).
fn cells(root: &Path, name: &str, files: &[(&str, &str)]) -> PathBuf {
    let dir = root.join(name);
    std::fs::create_dir_all(dir.join("one")).unwrap();
    std::fs::write(dir.join("one/cell.yaml"), common::ur5e_cell_yaml()).unwrap();
    for (file, text) in files {
        std::fs::write(dir.join("one").join(file), text).unwrap();
    }
    dir
}

#[test]
fn hostile_eval_input_is_refused_in_one_line_before_the_work() {
    let root = common::scratch_dir("hostile-eval");
    let good = cells(&root, "good", &[]);
    let empty = root.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    // Files that are no cells: measures files, other text, a folder without a cell.yaml.
    let no_cells = root.join("no-cells");
    std::fs::create_dir_all(no_cells.join("sub")).unwrap();
    std::fs::write(no_cells.join("measures.yaml"), "riskrl: 1\nmeasures: []\n").unwrap();
    std::fs::write(no_cells.join("reference.measures.yaml"), "riskrl: 1\nmeasures: []\n").unwrap();
    std::fs::write(no_cells.join("notes.txt"), "not a cell").unwrap();
    std::fs::write(no_cells.join("sub/other.yaml"), common::ur5e_cell_yaml()).unwrap();
    let broken_reference = cells(&root, "broken-reference", &[("reference.measures.yaml", "riskrl: 1\nmeasures: [")]);
    let foreign_reference = cells(
        &root,
        "foreign-reference",
        &[("reference.measures.yaml", "riskrl: 1\nmeasures:\n  - tcp_zone: { min: [5, 5, 0], max: [6, 6, 1] }\n")],
    );
    let folder_reference = cells(&root, "folder-reference", &[]);
    // A cell valid at its own grid whose entry the proposers' coarser grid shuts: named
    // before the good cell beside it (sorted first) is proposed for.
    let shut = cells(&root, "shut-at-the-search-grid", &[]);
    std::fs::create_dir_all(shut.join("two")).unwrap();
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/entry-shut-at-the-search-grid.yaml");
    let text = std::fs::read_to_string(&fixture).unwrap();
    let robot = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/robots/arm6/arm6.urdf");
    let text = text.replace("../../examples/robots/arm6/arm6.urdf", &s(&robot));
    std::fs::write(shut.join("two/cell.yaml"), text).unwrap();
    std::fs::create_dir_all(folder_reference.join("one/reference.measures.yaml")).unwrap();
    // A second cell, after the good one, that only a later step would refuse: its
    // refined check is over its frame budget, or its cost weights are all zero once
    // `--cost` is set over them. Both are named before the good cell is proposed for.
    let second = |name: &str, edit: &dyn Fn(String) -> String| {
        let dir = cells(&root, name, &[]);
        std::fs::create_dir_all(dir.join("two")).unwrap();
        std::fs::write(dir.join("two/cell.yaml"), edit(common::ur5e_cell_yaml())).unwrap();
        dir
    };
    let refine_over_budget = second("refine-over-budget", &|t| t + "budget: { max_frames: 20 }\n");
    let zero_cost =
        second("zero-cost", &|t| t + "cost: { cycle_time: 0, floor: 0, measure: 0, zone_volume_time: 1 }\n");
    // Every shard digests every cell file of the folder: one over the size limit is
    // named by shard 0/2 too, though shard 1/2 would evaluate it.
    let huge_other = cells(&root, "huge-cell-of-another-shard", &[]);
    std::fs::write(huge_other.join("zz.yaml"), " ".repeat(5 << 20)).unwrap();
    let cell_file = good.join("one/cell.yaml");
    let out = root.join("out");
    let (good_s, out_s, cell_s) = (s(&good), s(&out), s(&cell_file));
    let under_a_file = s(&cell_file.join("out"));
    let missing_svg = s(&root.join("no/such/folder/a.svg"));
    let cem = ["--search", "cem"];
    let eval = |dir: &str, more: &[&str]| -> Vec<String> {
        ["eval", dir].iter().chain(cem.iter()).chain(more.iter()).map(|a| a.to_string()).collect()
    };
    let shard = |spec: &str| eval(&good_s, &["--shard", spec, "--out", &out_s]);
    let cases: Vec<(&str, Vec<String>, Vec<&str>)> = vec![
        ("a folder that is not there", eval(&s(&root.join("nope")), &[]), vec!["nope", "not a folder"]),
        ("a file for the folder", eval(&cell_s, &[]), vec!["cell.yaml", "not a folder"]),
        ("an empty folder", eval(&s(&empty), &[]), vec!["empty", "no cell files"]),
        ("a folder of no cells", eval(&s(&no_cells), &[]), vec!["no-cells", "no cell files"]),
        ("shard 3 of 3", shard("3/3"), vec!["--shard", "counted from 0 to 2"]),
        ("no shards", shard("0/0"), vec!["--shard", "at least 1"]),
        ("a shard count that is no number", shard("1/x"), vec!["--shard", "`1/x` is not I/N"]),
        ("a shard that is no number", shard("x/3"), vec!["--shard", "is not I/N"]),
        ("a negative shard", shard("-1/3"), vec!["--shard", "is not I/N"]),
        ("one number", shard("1"), vec!["--shard", "is not I/N"]),
        ("three numbers", shard("1/3/5"), vec!["--shard", "is not I/N"]),
        ("a shard count past 2^64", shard("1/99999999999999999999"), vec!["--shard", "is not I/N"]),
        ("more shards than a folder holds cells", shard("0/10001"), vec!["--shard", "at most 10000 shards"]),
        ("more shards than this folder's cells", shard("0/2"), vec!["--shard", "use at most 1 shard"]),
        (
            "a cell file over the limit in another shard",
            eval(&s(&huge_other), &["--shard", "0/2", "--out", &out_s]),
            vec!["zz.yaml", "over the limit"],
        ),
        ("a shard without --out", eval(&good_s, &["--shard", "0/1"]), vec!["--shard", "--out"]),
        ("--out that is a file", eval(&good_s, &["--out", &cell_s]), vec!["--out", "not a folder"]),
        ("--out that is a device", eval(&good_s, &["--out", "/dev/null"]), vec!["--out", "not a folder"]),
        ("--out under a file", eval(&good_s, &["--out", &under_a_file]), vec!["--out", "cannot create"]),
        ("--out where nobody writes", eval(&good_s, &["--out", "/proc/riskrl-eval"]), vec!["--out", "cannot create"]),
        (
            "a report format for a shard",
            shard("0/1").into_iter().chain(["--format".into(), "json".into()]).collect(),
            vec!["--format", "eval merge"],
        ),
        (
            "an SVG for a shard",
            shard("0/1").into_iter().chain(["--svg".into(), "a.svg".into()]).collect(),
            vec!["--svg", "eval merge"],
        ),
        ("an SVG folder that is not there", eval(&good_s, &["--svg", &missing_svg]), vec!["--svg", "does not exist"]),
        ("a budget of 1e308 s", eval(&good_s, &["--budget", "1e308"]), vec!["--budget", "at most 86400"]),
        ("a negative budget", eval(&good_s, &["--budget", "-1"]), vec!["--budget", "more than 0"]),
        ("an infinite budget", eval(&good_s, &["--budget", "inf"]), vec!["--budget", "at most"]),
        ("a NaN budget", eval(&good_s, &["--budget", "NaN"]), vec!["--budget", "NaN"]),
        ("a huge cost weight", eval(&good_s, &["--cost", "floor=1e308"]), vec!["--cost", "lies in"]),
        ("too many polish moves", eval(&good_s, &["--polish-moves", "1000000"]), vec!["--polish-moves", "at most"]),
        ("no alternatives", eval(&good_s, &["--alternatives", "0"]), vec!["--alternatives", "1 to 4"]),
        (
            "one engineer's file for every cell",
            eval(&good_s, &["--against", &cell_s]),
            vec!["--against", "beside each cell.yaml"],
        ),
        ("a reference that is no YAML", eval(&s(&broken_reference), &[]), vec!["reference.measures.yaml"]),
        (
            "a reference off the cell's grid",
            eval(&s(&foreign_reference), &[]),
            vec!["reference.measures.yaml", "measures[0]"],
        ),
        (
            "a folder named like the reference",
            eval(&s(&folder_reference), &[]),
            vec!["reference.measures.yaml", "folder"],
        ),
        (
            "a cell whose entry the search's grid shuts",
            eval(&s(&shut), &[]),
            vec!["two/cell.yaml", "humans.access[0]", "policy's 32 × 32 grid of 0.080 m cells"],
        ),
        (
            "a second cell whose refined check is over its budget",
            eval(&s(&refine_over_budget), &["--shard", "0/1", "--out", &out_s]),
            vec!["two/cell.yaml", "budget.max_frames"],
        ),
        (
            "a second cell whose weights --cost makes all zero",
            eval(&s(&zero_cost), &["--cost", "zone_volume_time=0", "--shard", "0/1", "--out", &out_s]),
            vec!["two/cell.yaml", "cost.", "above 0"],
        ),
        (
            "a model that is not there",
            vec!["eval".into(), good_s.clone(), "--model".into(), s(&root.join("p.onnx"))],
            vec!["p.onnx"],
        ),
    ];
    let mut slowest = (Duration::ZERO, "");
    for (what, args, expect) in &cases {
        let (code, stdout, stderr, took) = common::run_bounded(args, HANG_LIMIT);
        common::assert_refused(what, code, &String::from_utf8_lossy(&stdout), &stderr, expect);
        let written = std::fs::read_dir(&out).map(|d| d.count()).unwrap_or(0);
        assert_eq!(written, 0, "{what}: a refused run wrote into --out");
        if took > slowest.0 {
            slowest = (took, what);
        }
    }
    eprintln!("slowest refusal: {} in {:?}", slowest.1, slowest.0);
}
