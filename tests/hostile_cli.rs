//! Hostile command lines: output paths the run could not write at its end, options
//! given twice or with negative numbers. Each is refused with exit code 2 and one line
//! naming the option, before any work (quickly, nothing on stdout, no file left).

mod common;

use std::path::Path;
use std::time::Duration;

/// A refusal takes milliseconds (loading a small cell about a second); more is a hang
/// or work done before the check.
const HANG_LIMIT: Duration = Duration::from_secs(10);

fn s(p: &Path) -> String {
    p.to_string_lossy().into_owned()
}

#[test]
fn output_paths_and_malformed_options_are_refused_before_the_work() {
    let cell = common::write_cell("hostile-cli", &common::ur5e_cell_yaml());
    let dir = cell.parent().unwrap().to_path_buf();
    let measures = dir.join("measures.yaml");
    std::fs::write(&measures, "riskrl: 1\nmeasures: []\n").unwrap();
    let (cell_s, dir_s, measures_s) = (s(&cell), s(&dir), s(&measures));
    let args = |words: &[&str]| -> Vec<String> { words.iter().map(|w| w.to_string()).collect() };
    let cases: Vec<(&str, Vec<String>, Vec<&str>)> = vec![
        ("propose --out a folder", args(&["propose", &cell_s, "--out", &dir_s]), vec!["--out", "is a folder"]),
        ("propose --svg a folder", args(&["propose", &cell_s, "--svg", &dir_s]), vec!["--svg", "is a folder"]),
        (
            "verify --svg a folder",
            args(&["verify", &cell_s, "--measures", &measures_s, "--svg", &dir_s]),
            vec!["--svg", "is a folder"],
        ),
        (
            "assess --svg a full device",
            args(&["assess", &cell_s, "--svg", "/dev/full"]),
            vec!["--svg", "not a regular file"],
        ),
        (
            "propose --out where nobody writes",
            args(&["propose", &cell_s, "--out", "/proc/proposed.yaml"]),
            vec!["--out"],
        ),
        (
            "a cost weight given twice",
            args(&["verify", &cell_s, "--measures", &measures_s, "--cost", "floor=1,floor=2"]),
            vec!["--cost", "given twice"],
        ),
        ("a negative seed", args(&["propose", &cell_s, "--seed", "-1"]), vec!["--seed", "-1"]),
        ("a negative count", args(&["generate", "--seed", "1", "--count", "-3", "--out", &dir_s]), vec!["--count"]),
    ];
    for (what, args, expect) in &cases {
        let (code, stdout, stderr, _) = common::run_bounded(args, HANG_LIMIT);
        common::assert_refused(what, code, &String::from_utf8_lossy(&stdout), &stderr, expect);
        let mut left: Vec<String> =
            std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        left.sort();
        assert_eq!(left, ["cell.yaml", "measures.yaml"], "{what}: a refused run left files");
    }
}

/// `riskrl` alone shows the commands (on stderr, exit 2), as `riskrl --help` does on
/// stdout.
#[test]
fn no_command_shows_the_help() {
    let (code, stdout, stderr, _) = common::run_bounded::<&str>(&[], HANG_LIMIT);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stdout.is_empty());
    assert!(stderr.contains("Commands:") && stderr.contains("propose"), "{stderr}");
}
