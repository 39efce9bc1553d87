//! Hostile cell, measures and trajectory files: each is refused with exit code 2, one
//! short line on stderr naming the file and the key, nothing on stdout, and quickly
//! (a case still running after 10 s is killed and fails: it would hang a user's shell).

mod common;

use std::path::{Path, PathBuf};
use std::time::Duration;

/// Longest message a refusal may print: one line a person reads at a glance.
const MAX_MESSAGE_CHARS: usize = 300;

/// A case still running after this long hangs: it is killed and fails.
const HANG_LIMIT: Duration = Duration::from_secs(10);

/// Rust type names and serde jargon a safety engineer should never have to read.
const JARGON: &[&str] = &["expected struct", "usize", "f64", "u32", "u64", "u8", "invalid type", "sequence"];

/// A valid cell of the workspace-sharing example, its URDF path made absolute.
fn sharing_cell() -> String {
    let text = std::fs::read_to_string(common::examples().join("workspace-sharing/cell.yaml")).unwrap();
    let urdf = common::examples().join("robots/arm6/arm6.urdf");
    text.replace("../robots/arm6/arm6.urdf", &urdf.to_string_lossy())
}

/// A valid cell of the direct-collaboration example reading `trajectory.csv` beside it,
/// whose header alone names the joints.
fn csv_cell() -> String {
    let text = std::fs::read_to_string(common::examples().join("direct-collaboration/cell.yaml")).unwrap();
    let urdf = common::examples().join("robots/arm6/arm6.urdf");
    let joints = "  joints: [shoulder_pan_joint, shoulder_lift_joint, elbow_joint, wrist_1_joint, wrist_2_joint, wrist_3_joint]\n";
    assert!(text.contains(joints));
    text.replace("../robots/arm6/arm6.urdf", &urdf.to_string_lossy()).replacen(joints, "", 1)
}

fn csv_text() -> String {
    std::fs::read_to_string(common::examples().join("direct-collaboration/trajectory.csv")).unwrap()
}

/// `from` replaced once by `to` in `text`; the case fails if `from` is not there.
fn edit(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "the base file has no `{from}`");
    text.replacen(from, to, 1)
}

/// `text` without the lines that start with one of `prefixes`.
fn without_lines(text: &str, prefixes: &[&str]) -> String {
    text.lines().filter(|l| !prefixes.iter().any(|p| l.starts_with(p))).map(|l| format!("{l}\n")).collect()
}

fn measures(body: &str) -> String {
    format!("riskrl: 1\nmeasures:\n{body}")
}

/// A header row of the example's joints and `rows` rows of a slow back-and-forth motion.
fn long_csv(rows: usize) -> String {
    let mut s = String::with_capacity(rows * 48);
    s.push_str("time,shoulder_pan_joint,shoulder_lift_joint,elbow_joint,wrist_1_joint,wrist_2_joint,wrist_3_joint\n");
    for i in 0..rows {
        s.push_str(&format!("{}.0,0.4653,-1.4607,1.8130,-1.9231,-1.5708,0.0\n", i));
    }
    s
}

/// What a case runs: the files it writes into a fresh folder, then `riskrl <args>`
/// where `{dir}` stands for that folder.
struct Case {
    what: &'static str,
    files: Vec<(&'static str, Vec<u8>)>,
    args: &'static [&'static str],
    /// The file the message must name.
    names: &'static str,
    /// Text the message must contain (the key path, and what is wrong).
    expect: &'static [&'static str],
}

fn cell_case(what: &'static str, cell: String, expect: &'static [&'static str]) -> Case {
    Case {
        what,
        files: vec![("cell.yaml", cell.into_bytes())],
        args: &["inspect", "{dir}/cell.yaml"],
        names: "cell.yaml",
        expect,
    }
}

fn measures_case(what: &'static str, m: String, expect: &'static [&'static str]) -> Case {
    Case {
        what,
        files: vec![("cell.yaml", sharing_cell().into_bytes()), ("measures.yaml", m.into_bytes())],
        args: &["verify", "{dir}/cell.yaml", "--measures", "{dir}/measures.yaml"],
        names: "measures.yaml",
        expect,
    }
}

fn csv_case(what: &'static str, csv: Vec<u8>, names: &'static str, expect: &'static [&'static str]) -> Case {
    Case {
        what,
        files: vec![("cell.yaml", csv_cell().into_bytes()), ("trajectory.csv", csv)],
        args: &["inspect", "{dir}/cell.yaml"],
        names,
        expect,
    }
}

fn cases() -> Vec<Case> {
    let cell = sharing_cell();
    let zone = "  - tcp_zone: { min: [-1.0, 0.0, 0.8], max: [0.7, 1.0, 2.0], active: ";
    let curtain = "  - detection_barrier: { points: [[-1.5, 0.7], [1.5, 0.7]], active: ";
    let header_10mb = format!("time,{}\n0.0,1\n1.0,2\n", "j".repeat(10 * 1024 * 1024));
    let bad_field = format!("{}\n0.0,{},1,1,1,1,1\n", csv_text().lines().next().unwrap(), "x".repeat(5000));
    let reward = "reward: { alpha_po: 5.0, cost: 0.1, success_bonus: 1.0, invalid_penalty: 0.1 }";
    vec![
        // The cost's weights and the reward's coefficients: bounded, finite, not all zero.
        cell_case(
            "a cost weight of 1e308",
            format!("{cell}cost: {{ floor: 1e308 }}\n"),
            &["cost.floor", "lies in", "1e308"],
        ),
        cell_case("a negative cost weight", format!("{cell}cost: {{ measure: -1 }}\n"), &["cost.measure", "lies in"]),
        cell_case(
            "every cost weight zero",
            format!("{cell}cost: {{ cycle_time: 0, floor: 0, measure: 0, zone_volume_time: 0 }}\n"),
            &["cost.cycle_time", "above 0"],
        ),
        cell_case("an unknown cost weight", format!("{cell}cost: {{ speed: 1 }}\n"), &["cost", "speed"]),
        cell_case(
            "a reward weight of 1e308",
            edit(&cell, reward, "reward: { alpha_po: 1e308 }"),
            &["reward.alpha_po", "lies in", "1e308"],
        ),
        cell_case(
            "a negative success bonus",
            edit(&cell, reward, "reward: { success_bonus: -1 }"),
            &["reward.success_bonus", "lies in"],
        ),
        // The first reward form's keys still load (tests/cell_validation.rs), but only
        // as numbers.
        cell_case(
            "an old reward key that is no number",
            edit(&cell, reward, "reward: { beta: high }"),
            &["reward.beta"],
        ),
        // Item 1: measure windows must lie within the cycle [0, 7.2] s.
        measures_case(
            "zone window starting before the cycle",
            measures(&format!("{zone}[-1, 2] }}\n")),
            &["measures[0].tcp_zone.active", "within the cycle"],
        ),
        measures_case(
            "zone window ending 100 s after the cycle",
            measures(&format!("{zone}[0, 107.2] }}\n")),
            &["measures[0].tcp_zone.active", "107.2", "within the cycle"],
        ),
        measures_case(
            "zone window to 1e308",
            measures(&format!("{zone}[0, 1e308] }}\n")),
            &["measures[0].tcp_zone.active", "1e308"],
        ),
        measures_case(
            "curtain window starting before the cycle",
            measures(&format!("{curtain}[-1, 2] }}\n")),
            &["measures[0].detection_barrier.active", "within the cycle"],
        ),
        cell_case(
            "area window past the end of the cycle",
            edit(&cell, "exposure: weekly }", "exposure: weekly, during: [1.0, 8.0] }"),
            &["areas[1].during", "within the cycle"],
        ),
        // Item 2: nothing to assess.
        cell_case(
            "no areas",
            edit(&without_lines(&cell, &["  - { name: station,", "  - { name: aisle,"]), "\nareas:\n", "\nareas: []\n"),
            &["`areas`", "at least one area"],
        ),
        // Item 3: values no robot or person has.
        cell_case(
            "stopping angle 0 with a braking time",
            edit(&cell, "{ time: 0.244, angle: 0.31,", "{ time: 0.244, angle: 0,"),
            &["robot.stopping.joints.shoulder_pan_joint.angle", "0"],
        ),
        cell_case(
            "stopping time 0 with a braking angle",
            edit(&cell, "{ time: 0.244, angle: 0.31,", "{ time: 0, angle: 0.31,"),
            &["robot.stopping.joints.shoulder_pan_joint.time"],
        ),
        cell_case("payload of 5 t", edit(&cell, "payload: 2.0 ", "payload: 5000 "), &["robot.payload", "1000 kg"]),
        cell_case("payload of 1e308 kg", edit(&cell, "payload: 2.0 ", "payload: 1e308 "), &["robot.payload", "1e308"]),
        cell_case(
            "moving mass of 2 t",
            edit(&cell, "moving_mass: auto ", "moving_mass: 2000 "),
            &["robot.moving_mass", "1000 kg"],
        ),
        cell_case(
            "YAML tag on a value",
            edit(&cell, "name: workspace-sharing", "name: !foo workspace-sharing"),
            &["`name`", "tag"],
        ),
        cell_case(
            "YAML tag deep in a list",
            edit(&cell, "origin: [-1.6, -1.6]", "origin: [-1.6, !metres -1.6]"),
            &["grid.origin[1]", "tag"],
        ),
        cell_case(
            "duplicate top-level key",
            edit(&cell, "name: workspace-sharing\n", "name: workspace-sharing\nname: again\n"),
            &["`name`", "twice"],
        ),
        cell_case(
            "duplicate human type",
            edit(&cell, "    third_party:", "    operator:    { stature: 1.6, aware: true }\n    third_party:"),
            &["operator", "twice"],
        ),
        cell_case(
            "duplicate area names",
            edit(&cell, "{ name: aisle,", "{ name: station,"),
            &["areas[1].name", "station", "twice"],
        ),
        cell_case(
            "duplicate component names",
            edit(&cell, "{ name: work_table,", "{ name: robot_table,"),
            &["components[2].name", "robot_table", "twice"],
        ),
        cell_case(
            "duplicate mandatory access names",
            edit(
                &cell,
                "  - { name: unloading,",
                "  - { name: unloading, polygon: [[1.15, -0.5], [1.45, -0.5], [1.45, -0.4]] }\n  - { name: unloading,",
            ),
            &["mandatory_access[1].name", "unloading", "twice"],
        ),
        cell_case(
            "component only partly on the grid",
            edit(&cell, "max: [1.05, 0.4, 0.75]", "max: [1.7, 0.4, 0.75]"),
            &["components[2]", "outside the grid"],
        ),
        // Item 4: waypoint budget.
        cell_case(
            "inline waypoints over the budget",
            edit(&cell, "trajectory:\n", "budget: { max_waypoints: 4 }\ntrajectory:\n"),
            &["trajectory.waypoints", "budget.max_waypoints"],
        ),
        csv_case(
            "150 000 CSV rows (under the byte cap)",
            long_csv(150_000).into_bytes(),
            "cell.yaml",
            &["trajectory.csv", "budget.max_waypoints"],
        ),
        csv_case(
            "1 000 000 CSV rows (40 MB)",
            long_csv(1_000_000).into_bytes(),
            "trajectory.csv",
            &["trajectory.csv", "over the limit"],
        ),
        // Item 5: never more than one line of the user's input.
        csv_case("10 MB CSV header", header_10mb.into_bytes(), "trajectory.csv", &["line 1"]),
        csv_case("5000-character CSV field", bad_field.into_bytes(), "trajectory.csv", &["line 2", "column 2", "…"]),
        Case {
            what: "a CSV given as the cell file",
            files: vec![("trajectory.csv", long_csv(200).into_bytes())],
            args: &["inspect", "{dir}/trajectory.csv"],
            names: "trajectory.csv",
            expect: &["not a cell file"],
        },
        // Item 6: serde's words turned into the user's.
        Case {
            what: "a measures file given as the cell file",
            files: vec![("measures.yaml", measures(&format!("{zone}[0, 2] }}\n")).into_bytes())],
            args: &["inspect", "{dir}/measures.yaml"],
            names: "measures.yaml",
            expect: &["looks like a measures file, not a cell file"],
        },
        Case {
            what: "a cell file given as the measures file",
            files: vec![("cell.yaml", cell.clone().into_bytes())],
            args: &["verify", "{dir}/cell.yaml", "--measures", "{dir}/cell.yaml"],
            names: "cell.yaml",
            expect: &["looks like a cell file, not a measures file"],
        },
        cell_case("an empty cell file", String::new(), &["the file is empty"]),
        cell_case("a cell file of comments only", "# nothing yet\n\n".into(), &["the file is empty"]),
        measures_case("an empty measures file", String::new(), &["the file is empty"]),
        cell_case(
            "a fraction where a count belongs",
            edit(&cell, "surface_points: 1500", "surface_points: 15.5"),
            &["robot.surface_points", "a whole number", "15.5"],
        ),
        cell_case(
            "text where a number belongs",
            edit(&cell, "payload: 2.0 ", "payload: heavy "),
            &["robot.payload", "a number", "heavy"],
        ),
        cell_case(
            "a list where the device settings belong",
            edit(
                &without_lines(
                    &cell,
                    &["  max_actions:", "  physical_barrier: {", "  detection_barrier: {", "  tcp_zone: {"],
                ),
                "\nmeasures:\n",
                "\nmeasures: [1, 2]\n",
            ),
            &["`measures`", "a map"],
        ),
        // Issue 11 item 7: a robot that never stands over the grid.
        cell_case(
            "robot base 1e300 m away",
            edit(&cell, "xyz: [0.0, 0.0, 0.8]", "xyz: [1e300, 0.0, 0.8]"),
            &["robot.base", "never stands over the grid", "1e300"],
        ),
        cell_case(
            "robot base in millimetres",
            edit(&cell, "xyz: [0.0, 0.0, 0.8]", "xyz: [0.0, 1200.0, 800.0]"),
            &["robot.base", "800 m", "metres"],
        ),
        // Issue 18 item 2: numbers no workstation has, and names that name nothing.
        cell_case(
            "robot base below the floor",
            edit(&cell, "xyz: [0.0, 0.0, 0.8]", "xyz: [0.0, 0.0, -0.5]"),
            &["robot.base.xyz[2]", "below the floor"],
        ),
        cell_case(
            "robot base 1e308 m up",
            edit(&cell, "xyz: [0.0, 0.0, 0.8]", "xyz: [0.0, 0.0, 1e308]"),
            &["robot.base.xyz[2]", "1e308", "100 m"],
        ),
        cell_case(
            "TCP offset of 1e308 m",
            edit(&cell, "xyz: [0.0, 0.0, 0.12]", "xyz: [0.0, 0.0, 1e308]"),
            &["robot.tcp.xyz", "1e308", "10 m"],
        ),
        cell_case(
            "box component 1e308 m high",
            edit(&cell, "max: [0.3, 0.3, 0.8]", "max: [0.3, 0.3, 1e308]"),
            &["components[0].box.max[2]", "1e308", "100 m"],
        ),
        cell_case(
            "polygon component 1e308 m high",
            edit(&cell, "height: 0.9 }", "height: 1e308 }"),
            &["components[1].height", "1e308", "100 m"],
        ),
        cell_case(
            "cylinder component 1e308 m high",
            edit(
                &cell,
                "max: [1.05, 0.4, 0.75] } }",
                "max: [1.05, 0.4, 0.75] } }\n  - { name: pillar, cylinder: { center: [-1.3, -1.3], radius: 0.1, height: 1e308 } }",
            ),
            &["components[3].cylinder.height", "1e308"],
        ),
        cell_case(
            "clearance of 1e308 m",
            edit(&cell, "clearance: 0.25 ", "clearance: 1e308 "),
            &["humans.clearance", "1e308", "1 m"],
        ),
        cell_case(
            "clearance in millimetres",
            edit(&cell, "clearance: 0.25 ", "clearance: 250 "),
            &["humans.clearance", "250", "ISO 13854"],
        ),
        cell_case(
            "contact area of 1e-300 m²",
            edit(&cell, "contact_area: 1.0e-4 ", "contact_area: 1e-300 "),
            &["robot.contact_area", "1e-300", "1 mm²"],
        ),
        cell_case(
            "contact area of 10 m²",
            edit(&cell, "contact_area: 1.0e-4 ", "contact_area: 10 "),
            &["robot.contact_area", "1 m²"],
        ),
        cell_case(
            "an empty cell name",
            edit(&cell, "name: workspace-sharing", "name: \"  \""),
            &["`name`", "needs a name"],
        ),
        cell_case("an empty area name", edit(&cell, "{ name: aisle,", "{ name: \"\","), &["areas[1].name", "empty"]),
        cell_case(
            "an empty component name",
            edit(&cell, "{ name: work_table,", "{ name: \" \","),
            &["components[2].name", "empty"],
        ),
        cell_case(
            "an empty access name",
            edit(&cell, "{ name: unloading,", "{ name: \"\","),
            &["mandatory_access[0].name", "empty"],
        ),
        cell_case(
            "an empty type of person",
            edit(&cell, "    third_party:", "    \"\":          { stature: 1.6, aware: true }\n    third_party:"),
            &["humans.types", "empty name"],
        ),
        cell_case(
            "a billion actions per episode",
            edit(&cell, "max_actions: 16 ", "max_actions: 1000000000 "),
            &["measures.max_actions", "256"],
        ),
        cell_case(
            "a million TCP zones",
            edit(&cell, "max_zones: 2,", "max_zones: 1000000,"),
            &["measures.tcp_zone.max_zones", "16"],
        ),
        cell_case(
            "a fence of a million points",
            edit(&cell, "max_points: 6,", "max_points: 1000000,"),
            &["measures.physical_barrier.max_points", "64"],
        ),
        // Item 7: a path the user typed is a usage error.
        Case {
            what: "--svg into a missing folder",
            files: vec![("cell.yaml", cell.clone().into_bytes())],
            args: &["assess", "{dir}/cell.yaml", "--svg", "{dir}/no/such/folder/view.svg"],
            names: "--svg",
            expect: &["no/such/folder", "does not exist"],
        },
    ]
}

/// Runs `riskrl` with `args`, killing it after [`HANG_LIMIT`].
fn run_bounded(args: &[String]) -> (Option<i32>, Vec<u8>, String, Duration) {
    common::run_bounded(args, HANG_LIMIT)
}

fn write_case(dir: &Path, c: &Case) -> Vec<String> {
    for (name, bytes) in &c.files {
        std::fs::write(dir.join(name), bytes).unwrap();
    }
    c.args.iter().map(|a| a.replace("{dir}", &dir.to_string_lossy())).collect()
}

#[test]
fn hostile_inputs_exit_2_with_one_short_line() {
    let mut slowest: Option<(Duration, &str)> = None;
    let cases = cases();
    let mut failures = Vec::new();
    for (i, c) in cases.iter().enumerate() {
        let dir: PathBuf = common::scratch_dir(&format!("hostile_{i}"));
        let args = write_case(&dir, c);
        let (code, stdout, stderr, took) = run_bounded(&args);
        if slowest.is_none_or(|(t, _)| took > t) {
            slowest = Some((took, c.what));
        }
        let line = stderr.trim_end();
        let shown: String = line.chars().take(400).collect();
        let mut wrong = Vec::new();
        if code.is_none() {
            wrong.push(format!("still running after {HANG_LIMIT:?}"));
        } else if code != Some(2) {
            wrong.push(format!("exit {code:?}"));
        }
        if !stdout.is_empty() {
            wrong.push(format!("{} bytes on stdout", stdout.len()));
        }
        if line.lines().count() != 1 {
            wrong.push(format!("{} lines on stderr", line.lines().count()));
        }
        if line.chars().count() > MAX_MESSAGE_CHARS {
            wrong.push(format!("{} characters on stderr", line.chars().count()));
        }
        if !line.contains(c.names) {
            wrong.push(format!("does not name `{}`", c.names));
        }
        for e in c.expect {
            if !line.contains(e) {
                wrong.push(format!("lacks `{e}`"));
            }
        }
        for j in JARGON {
            if line.contains(j) {
                wrong.push(format!("says `{j}`"));
            }
        }
        if !wrong.is_empty() {
            failures.push(format!("case `{}`: {}: {shown}", c.what, wrong.join(", ")));
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
    if let Some((t, what)) = slowest {
        eprintln!("slowest hostile case: `{what}` in {:.3} s", t.as_secs_f64());
    }
    assert!(failures.is_empty(), "{} of {} cases failed:\n{}", failures.len(), cases.len(), failures.join("\n"));
}

/// Line endings of other systems and a byte-order mark are read like plain `\n` files.
#[test]
fn csv_line_endings_and_bom_are_read() {
    let csv = csv_text();
    let variants = [
        ("CR only", csv.replace('\n', "\r")),
        ("CR LF", csv.replace('\n', "\r\n")),
        ("byte-order mark", format!("\u{feff}{csv}")),
    ];
    for (i, (what, text)) in variants.iter().enumerate() {
        let dir = common::scratch_dir(&format!("csv_endings_{i}"));
        std::fs::write(dir.join("cell.yaml"), csv_cell()).unwrap();
        std::fs::write(dir.join("trajectory.csv"), text).unwrap();
        let (code, stdout, stderr, _) =
            run_bounded(&["inspect".into(), "--json".into(), dir.join("cell.yaml").to_string_lossy().into()]);
        assert_eq!(code, Some(0), "{what}: {stderr}");
        let json: serde_json::Value = serde_json::from_slice(&stdout).unwrap();
        assert_eq!(json["frames"].as_array().unwrap().len(), 40, "{what}");
    }
}

/// Significant digits of a number's text (sign, leading and trailing zeros and the
/// exponent do not count).
fn significant_digits(text: &str) -> usize {
    let mantissa = text.split(['e', 'E']).next().unwrap_or("");
    let digits: String = mantissa.chars().filter(char::is_ascii_digit).collect();
    digits.trim_start_matches('0').trim_end_matches('0').len()
}

/// Runs a shipped example, which must exit with `code`, and returns stdout.
fn example_output(args: &[&str], code: i32) -> String {
    let args: Vec<String> = args.iter().map(|a| a.replace("{ex}", &common::examples().to_string_lossy())).collect();
    let (got, stdout, stderr, _) = run_bounded(&args);
    assert_eq!(got, Some(code), "{args:?}: {stderr}");
    String::from_utf8(stdout).unwrap()
}

/// Reports say "1 zone", not "1 zones"; show no negative zero and no float noise; print
/// paths without `folder/../` detours.
#[test]
fn reports_read_cleanly() {
    let dc = "{ex}/direct-collaboration";
    let texts = [
        // The example's measures are accepted; without measures its risks are not.
        example_output(&["verify", &format!("{dc}/cell.yaml"), "--measures", &format!("{dc}/measures.yaml")], 0),
        example_output(
            &["verify", &format!("{dc}/cell.yaml"), "--measures", &format!("{dc}/measures.yaml"), "--format", "md"],
            0,
        ),
        example_output(&["inspect", "{ex}/workspace-sharing/cell.yaml"], 0),
        example_output(&["assess", "{ex}/workspace-sharing/cell.yaml", "--format", "md"], 1),
    ];
    for text in &texts {
        for bad in ["all 1 ", " 1 zones", " 1 frames", " 1 hazards", " 1 cells", "-0.000", "-0.00 ", "/../"] {
            assert!(!text.contains(bad), "`{bad}` in:\n{text}");
        }
    }
    for args in [
        vec![
            "verify",
            "{ex}/direct-collaboration/cell.yaml",
            "--measures",
            "{ex}/direct-collaboration/measures.yaml",
            "--format",
            "json",
        ],
        vec!["inspect", "--json", "{ex}/workspace-sharing/cell.yaml"],
    ] {
        let json: serde_json::Value = serde_json::from_str(&example_output(&args, 0)).unwrap();
        let mut numbers = Vec::new();
        collect_numbers(&json, &mut numbers);
        assert!(!numbers.is_empty());
        for n in numbers {
            let x = n.as_f64().unwrap();
            assert!(!(x == 0.0 && x.is_sign_negative()), "negative zero in {args:?}");
            // serde_json prints the shortest text that reads back as the number.
            let text = n.to_string();
            assert!(significant_digits(&text) <= 9, "float noise `{text}` in {args:?}");
        }
    }
}

fn collect_numbers(v: &serde_json::Value, out: &mut Vec<serde_json::Number>) {
    match v {
        serde_json::Value::Number(n) => out.push(n.clone()),
        serde_json::Value::Array(items) => items.iter().for_each(|x| collect_numbers(x, out)),
        serde_json::Value::Object(map) => map.values().for_each(|x| collect_numbers(x, out)),
        _ => {}
    }
}

/// A curtain across the robot's own footprint is said to cross it, not to stand a
/// negative distance away.
#[test]
fn a_curtain_through_the_robot_is_said_to_cross_it() {
    let dir = common::scratch_dir("curtain_through_robot");
    let cell = common::examples().join("direct-collaboration/cell.yaml");
    let m = measures("  - detection_barrier: { points: [[-0.6, 0.0], [0.3, 0.0]], active: [0.0, 6.0] }\n");
    std::fs::write(dir.join("measures.yaml"), m).unwrap();
    let args = [
        "verify".to_string(),
        cell.to_string_lossy().into(),
        "--measures".into(),
        dir.join("measures.yaml").to_string_lossy().into(),
    ];
    let (code, stdout, stderr, _) = run_bounded(&args);
    let stdout = String::from_utf8(stdout).unwrap();
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stdout.contains("crosses the stopping robot's footprint"), "{stdout}");
    assert!(!stdout.contains("-0.010 m"), "{stdout}");
}

#[test]
fn help_names_every_exit_code() {
    for args in [vec!["--help"], vec!["assess", "--help"], vec!["limits", "--help"]] {
        let args: Vec<String> = args.iter().map(|a| a.to_string()).collect();
        let (code, stdout, _, _) = run_bounded(&args);
        let text = String::from_utf8(stdout).unwrap();
        assert_eq!(code, Some(0));
        for line in ["0  accepted", "1  residual unacceptable risk", "2  invalid input or usage", "3  runtime failure"]
        {
            assert!(text.contains(line), "{args:?} lacks `{line}`:\n{text}");
        }
    }
}

#[test]
fn each_command_is_described_by_its_own_help() {
    let (code, stdout, _, _) = run_bounded(&["--help".to_string()]);
    assert_eq!(code, Some(0));
    let text = String::from_utf8(stdout).unwrap();
    let line = |name: &str| text.lines().find(|l| l.trim_start().starts_with(name)).unwrap_or_default().to_string();
    assert!(line("train ").contains("PPO") && !line("train ").contains("procedurally"), "{text}");
    assert!(line("generate ").contains("procedurally generated"), "{text}");
}
