//! `riskrl generate`: every generated cell passes riskrl's own validation, assesses to
//! a well-formed report at a frame count that has converged, and comes with a planted
//! reference riskrl accepts (also by the refined check); the output is reproducible
//! from the seed and movable, the second robot has the published kinematics, and bad
//! output folders are refused.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use riskrl::cell::Cell;
use riskrl::generate::{GenerateRequest, Mix, generate};
use riskrl::measures::{apply_measures, load_measures};
use riskrl::refine::{Refinement, Refiner, refined_cell};
use riskrl::report::Report;
use riskrl::risk::{Conditions, RiskModel, assess};
use riskrl::scene::Scene;

fn generate_into(name: &str, seed: u64, count: usize) -> (PathBuf, Vec<PathBuf>) {
    generate_mix(name, seed, count, Mix::Default)
}

fn generate_mix(name: &str, seed: u64, count: usize, mix: Mix) -> (PathBuf, Vec<PathBuf>) {
    let out = common::scratch_dir(name).join("out");
    let cells = generate(&GenerateRequest { seed, count, out_dir: out.clone(), mix }).expect("generate");
    (out, cells)
}

/// Every file under `dir` with its bytes, by path relative to `dir`.
fn tree(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut files = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                files.insert(p.strip_prefix(dir).unwrap().to_path_buf(), std::fs::read(&p).unwrap());
            }
        }
    }
    files
}

/// What a generated cell holds, for checking that the set is varied.
#[derive(Default)]
struct Seen {
    robots: BTreeMap<String, usize>,
    features: BTreeMap<String, usize>,
}

/// Everything a generated cell must be, checked through riskrl's public API: it
/// loads and assesses to a well-formed report with some risk unacceptable, its motion
/// keeps the URDF joint speeds, its dwells hold the TCP over a work surface, its
/// verdict is the same at twice and four times its frames, and its planted reference
/// loads, is accepted at the cell's own sampling and by the refined check, at the cost
/// its sidecar gives. Returns the cell's features and robot.
fn check_cell(path: &Path) -> Result<(Vec<String>, String), String> {
    let shown = path.display();
    let cell = Cell::load(path).map_err(|e| format!("{shown}: {e}"))?;
    let scene = Scene::build(&cell).map_err(|e| format!("{shown}: {e}"))?;
    let model = RiskModel::new(&cell, &scene).map_err(|e| format!("{shown}: {e}"))?;
    // The proposers' default view of the cell (their coarser grid) takes it too.
    riskrl::env::EnvSpec::new(&cell, riskrl::env::EnvConfig::default())
        .map_err(|e| format!("{shown}: at the proposers' grid: {e}"))?;
    let baseline = Conditions::baseline(&cell, &scene);
    let a = assess(&scene, &model, &baseline);
    let report = Report::new(&cell, &scene, &model, &baseline, &a);
    let json = serde_json::to_value(&report).map_err(|e| format!("{shown}: {e}"))?;
    well_formed(&json).map_err(|e| format!("{shown}: report {e}"))?;
    if report.summary.accepted {
        return Err(format!("{shown}: accepted without measures: nothing to propose"));
    }
    for (c, peak) in scene.peak_joint_speeds().iter().enumerate() {
        let j = scene.joint_map.columns[c];
        let limit = scene.robot.joints[j].velocity_limit.unwrap();
        if *peak > limit {
            return Err(format!("{shown}: joint {} at {peak} rad/s over {limit}", scene.robot.joints[j].name));
        }
    }
    dwells_over_work_surfaces(&cell, &scene).map_err(|e| format!("{shown}: {e}"))?;
    // The frames have converged: the same verdict at twice and four times as many.
    let verdict = |r: &riskrl::refine::RefinedCell| {
        let r = &r.loaded;
        let rep = Report::new(&r.cell, &r.scene, &r.model, &Conditions::baseline(&r.cell, &r.scene), &r.before);
        (rep.summary.accepted, rep.summary.max_risk, unacceptable_ids(&rep))
    };
    let twice = refined_cell(&cell, &scene.robot, Refinement::Frames).map_err(|e| format!("{shown}: {e}"))?;
    let four =
        refined_cell(&twice.loaded.cell, &scene.robot, Refinement::Frames).map_err(|e| format!("{shown}: {e}"))?;
    let own = (report.summary.accepted, report.summary.max_risk, unacceptable_ids(&report));
    if verdict(&twice) != own || verdict(&four) != own {
        return Err(format!("{shown}: the verdict changes at twice or four times the frames"));
    }
    // The planted reference: accepted at the cell's own sampling and refined.
    let folder = path.parent().unwrap();
    let measures = load_measures(&folder.join("reference.measures.yaml"), &cell)
        .map_err(|e| format!("{shown}: reference: {e}"))?;
    let applied = apply_measures(&cell, &scene, &model, &measures);
    let with = Report::with_measures(&cell, &scene, &model, &measures, &applied, &a);
    if !with.summary.accepted {
        return Err(format!("{shown}: the reference is not accepted"));
    }
    let refined = Refiner::new(&cell, &scene.robot).map_err(|e| format!("{shown}: {e}"))?.check(&measures, &with);
    if !refined.holds {
        return Err(format!("{shown}: the reference fails the refined check: {}", refined.lines().join(" ")));
    }
    let sidecar: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(folder.join("reference.json")).unwrap())
            .map_err(|e| format!("{shown}: reference.json: {e}"))?;
    // Zone volume × time is never negative; with no zones it is +0.0, not -0.0.
    if sidecar["cost"]["zone_volume_time_m3s"].as_f64().is_none_or(|v| v.is_sign_negative()) {
        return Err(format!("{shown}: reference.json's zone volume is {}", sidecar["cost"]["zone_volume_time_m3s"]));
    }
    let cost = with.cost.unwrap();
    let total = sidecar["cost"]["total"].as_f64().ok_or(format!("{shown}: reference.json has no cost"))?;
    if (total - cost.total).abs() > 1e-9 || sidecar["frames"].as_u64() != Some(scene.frames() as u64) {
        return Err(format!("{shown}: reference.json says cost {total}, verify {}", cost.total));
    }
    let separation = measures.iter().any(|m| !matches!(m, riskrl::measures::Measure::TcpZone(_)));
    if sidecar["separation"].as_bool() != Some(separation) {
        return Err(format!("{shown}: reference.json's separation is wrong"));
    }
    let mut features = vec![format!("family {}", sidecar["family"].as_str().unwrap_or("?"))];
    let f = &cell.file;
    let has = |prefix: &str| f.components.iter().any(|c| c.name.starts_with(prefix));
    for (name, present) in [
        ("pedestal", has("robot_pedestal")),
        ("conveyor", has("conveyor")),
        ("guard walls", has("guard_wall")),
        ("entry segments", f.humans.access != riskrl::cell::Access::Border),
        ("cubic", f.trajectory.interpolation == riskrl::cell::Interpolation::Cubic),
        ("linear", f.trajectory.interpolation == riskrl::cell::Interpolation::Linear),
    ] {
        if present {
            features.push(name.to_string());
        }
    }
    Ok((features, scene.robot.name.clone()))
}

fn unacceptable_ids(r: &Report) -> Vec<String> {
    let mut ids: Vec<String> =
        r.hazards.iter().filter(|h| h.risk > r.summary.acceptable_level).map(|h| h.id.clone()).collect();
    ids.sort();
    ids.dedup();
    ids
}

/// At every dwell (two equal rows: the gripper closing or opening, the robot parked)
/// the TCP is over the top of a work table, conveyor or the shared table, at most
/// 0.35 m above it.
fn dwells_over_work_surfaces(cell: &Cell, scene: &Scene) -> Result<(), String> {
    let mut all = vec![0.0; scene.robot.joints.len()];
    let mut poses = vec![nalgebra::Isometry3::identity(); scene.robot.links.len()];
    let q = &cell.waypoints.q;
    let dwells: Vec<usize> = (0..q.len() - 1).filter(|&r| q[r] == q[r + 1]).collect();
    if dwells.len() < 2 {
        return Err(format!("{} dwells, not the pick's and the place's", dwells.len()));
    }
    for row in dwells {
        scene.joint_map.fill(&scene.robot, &q[row], &mut all);
        riskrl::kinematics::link_poses(&scene.robot, &scene.base, &all, &mut poses);
        let p = scene.tcp.position(&poses);
        let over = cell.components.iter().any(|c| {
            let r = c.floor_rect();
            let top = match &c.shape {
                riskrl::cell::ComponentShape::Cuboid(b) => b.max_m[2],
                riskrl::cell::ComponentShape::Prism { height_m, .. } => *height_m,
                riskrl::cell::ComponentShape::Cylinder(c) => c.height_m,
            };
            ["work_table", "conveyor", "shared_table", "shelf"].iter().any(|n| c.name.starts_with(n))
                && (r.min[0]..=r.max[0]).contains(&p.x)
                && (r.min[1]..=r.max[1]).contains(&p.y)
                && (top..=top + 0.35).contains(&p.z)
        });
        if !over {
            return Err(format!("the dwell at row {row} holds the TCP at {p:?}, over no work surface"));
        }
    }
    Ok(())
}

/// The report's keys (README "The JSON report") are there and its numbers finite.
fn well_formed(json: &serde_json::Value) -> Result<(), String> {
    let number = |v: &serde_json::Value, key: &str| match v.get(key) {
        Some(serde_json::Value::Number(n)) if n.as_f64().is_some_and(f64::is_finite) => Ok(()),
        other => Err(format!("`{key}` is {other:?}, not a finite number")),
    };
    let summary = json.get("summary").ok_or("has no summary")?;
    for key in [
        "max_risk",
        "acceptable_level",
        "hazards",
        "unacceptable",
        "haa_fraction",
        "cycle_time",
        "cycle_time_increase",
        "tcp_volume_time",
    ] {
        number(summary, key)?;
    }
    if !summary.get("accepted").is_some_and(serde_json::Value::is_boolean) {
        return Err("summary.accepted is not true or false".into());
    }
    let hazards = json.get("hazards").and_then(|h| h.as_array()).ok_or("has no hazard list")?;
    for h in hazards {
        for key in ["speed_mps", "severity", "exposure", "probability", "avoidance", "risk", "po"] {
            number(h, key)?;
        }
        for key in ["area", "human", "region", "link", "contact", "contact_reason"] {
            if !h.get(key).is_some_and(serde_json::Value::is_string) {
                return Err(format!("hazard `{key}` is not text"));
            }
        }
        if !h.get("permissible_mps").is_some_and(|v| v.is_null() || v.as_f64().is_some_and(f64::is_finite)) {
            return Err("hazard permissible_mps is neither null nor a finite number".into());
        }
    }
    let checks = json.get("checks").and_then(|c| c.as_array()).ok_or("has no checks")?;
    let known = [
        "risks_acceptable",
        "mhaa_reachable",
        "detection_barriers_effective",
        "barriers_clear_of_robot",
        "speed_ratios_at_least_min",
    ];
    for c in checks {
        if !c.get("id").and_then(|i| i.as_str()).is_some_and(|i| known.contains(&i))
            || !c.get("passed").is_some_and(serde_json::Value::is_boolean)
        {
            return Err(format!("check {c} is not one of the README's"));
        }
    }
    if !checks.iter().any(|c| c.get("id").and_then(|i| i.as_str()) == Some("risks_acceptable")) {
        return Err("has no risks_acceptable check".into());
    }
    Ok(())
}

/// Cells of this seed and count take about a minute to generate and check on a
/// two-core machine; together they hold every family, both robots, both
/// interpolations.
const SEED: u64 = 2024;
const COUNT: usize = 16;

#[test]
fn generated_cells_converge_and_their_planted_references_hold() {
    let start = Instant::now();
    let (_, cells) = generate_into("gen_checked", SEED, COUNT);
    let generated_in = start.elapsed();
    assert_eq!(cells.len(), COUNT);
    let results: Vec<_> = cells.iter().map(|p| check_cell(p)).collect();
    let failures: Vec<&String> = results.iter().filter_map(|r| r.as_ref().err()).collect();
    assert!(
        failures.is_empty(),
        "{} of {COUNT} cells fail:\n{}",
        failures.len(),
        failures.iter().take(10).map(|s| s.as_str()).collect::<Vec<_>>().join("\n")
    );
    let mut seen = Seen::default();
    for (features, robot) in results.into_iter().flatten() {
        *seen.robots.entry(robot).or_default() += 1;
        for f in features {
            *seen.features.entry(f).or_default() += 1;
        }
    }
    eprintln!(
        "generated in {generated_in:?}, checked in {:?}; robots {:?}, features {:?}",
        start.elapsed(),
        seen.robots,
        seen.features
    );
    assert_eq!(seen.robots.len(), 2, "{:?}", seen.robots);
    for f in [
        "family aisle",
        "family hand-over",
        "family enclosure",
        "family shared-table",
        "cubic",
        "linear",
        "guard walls",
    ] {
        assert!(seen.features.get(f).copied().unwrap_or(0) >= 1, "no cell with {f}: {:?}", seen.features);
    }
}
/// The hard mix: every cell is what `check_cell` asks of any generated cell, and one
/// that no speed zone can make acceptable — a passer-by's head within reach of the
/// gripper in the walkway without measures (no speed makes a head contact
/// acceptable), the whole-grid zone (the zone that slows everything, always) not
/// accepted — while its reference, a fence with zones, is.
#[test]
fn hard_cells_need_separation_that_no_zone_replaces() {
    let (_, cells) = generate_mix("gen_hard", 4242, 3, Mix::Hard);
    for path in &cells {
        let shown = path.display();
        let (features, _) = check_cell(path).unwrap_or_else(|e| panic!("{e}"));
        assert!(features.contains(&"family high-shelf".to_string()), "{shown}: {features:?}");
        let cell = Cell::load(path).unwrap();
        let scene = Scene::build(&cell).unwrap();
        let model = RiskModel::new(&cell, &scene).unwrap();
        let baseline = Conditions::baseline(&cell, &scene);
        let a = assess(&scene, &model, &baseline);
        let before = Report::new(&cell, &scene, &model, &baseline, &a);
        let head_in_walkway = before.hazards.iter().any(|h| {
            h.area == "walkway"
                && matches!(h.region, riskrl::body::BodyRegion::Skull | riskrl::body::BodyRegion::Face)
                && h.risk > before.summary.acceptable_level
        });
        assert!(head_in_walkway, "{shown}: no unacceptable head contact in the walkway");
        // The whole-grid zone, written out by hand: the grid's floor up to the zones'
        // 2.5 m ceiling, all cycle.
        let g = cell.grid.rect();
        let whole = vec![riskrl::measures::Measure::TcpZone(riskrl::measures::TcpZone {
            min_m: [g.min[0], g.min[1], 0.0],
            max_m: [g.max[0], g.max[1], 2.5],
            active_s: None,
            speed_limit_mps: None,
        })];
        let applied = apply_measures(&cell, &scene, &model, &whole);
        let with = Report::with_measures(&cell, &scene, &model, &whole, &applied, &a);
        assert!(!with.summary.accepted, "{shown}: the whole-grid zone is accepted");
        let reference = load_measures(&path.parent().unwrap().join("reference.measures.yaml"), &cell).unwrap();
        assert!(
            reference.iter().any(|m| matches!(m, riskrl::measures::Measure::PhysicalBarrier(_))),
            "{shown}: the reference has no fence"
        );
    }
}

#[test]
fn the_same_seed_writes_the_same_bytes_and_other_seeds_differ() {
    let (a, _) = generate_into("gen_seed_a", 77, 4);
    let (b, _) = generate_into("gen_seed_b", 77, 4);
    let (c, _) = generate_into("gen_seed_c", 78, 4);
    let (fewer, _) = generate_into("gen_seed_fewer", 77, 2);
    let (ta, tb, tc, tf) = (tree(&a), tree(&b), tree(&c), tree(&fewer));
    assert_eq!(ta, tb, "seed 77 wrote different files twice");
    assert_eq!(ta.len(), 4 * 3 + 2 + 1, "4 cells of 3 files, 2 robots, the marker: {:?}", ta.keys());
    let yaml = |t: &BTreeMap<PathBuf, Vec<u8>>, seed: u64, k: usize| {
        t[&Path::new(&format!("cell-{seed}-{k}")).join("cell.yaml")].clone()
    };
    for k in 0..4 {
        assert_ne!(yaml(&ta, 77, k), yaml(&tc, 78, k), "seeds 77 and 78 gave the same cell {k}");
    }
    // Cell k of a seed does not depend on how many cells were asked for.
    assert_eq!(yaml(&ta, 77, 1), yaml(&tf, 77, 1));
    let reference = |t: &BTreeMap<PathBuf, Vec<u8>>, k: usize| {
        t[&Path::new(&format!("cell-77-{k}")).join("reference.measures.yaml")].clone()
    };
    assert_eq!(reference(&ta, 1), reference(&tf, 1));
    // Cells of one seed differ from each other.
    assert_ne!(yaml(&ta, 77, 0), yaml(&ta, 77, 1));
}

#[test]
fn the_output_folder_can_be_moved_and_generated_again() {
    let (out, _) = generate_into("gen_move", 3, 3);
    let moved = out.with_file_name("moved");
    std::fs::rename(&out, &moved).unwrap();
    let cell = Cell::load(&moved.join("cell-3-2/cell.yaml")).expect("the moved cell loads");
    Scene::build(&cell).expect("and its robot with it");
    // A second run into the folder replaces the earlier output.
    generate(&GenerateRequest { seed: 3, count: 1, out_dir: moved.clone(), mix: Mix::Default }).expect("regenerate");
    let files = tree(&moved);
    assert!(files.keys().all(|p| !p.starts_with("cell-3-1") && !p.starts_with("cell-3-2")), "{:?}", files.keys());
    assert!(files.contains_key(Path::new("cell-3-0/cell.yaml")));
}

#[test]
fn arm7_has_the_published_panda_kinematics_and_masses() {
    let urdf = common::examples().join("robots/arm7/arm7.urdf");
    let robot = riskrl::robot::Robot::from_urdf_file(
        &urdf,
        riskrl::cell::GeometryKind::Collision,
        &riskrl::cell::BudgetSpec::default(),
        &urdf,
    )
    .expect("arm7 loads");
    assert_eq!(robot.movable_joint_names(), ["joint1", "joint2", "joint3", "joint4", "joint5", "joint6", "joint7"]);
    let flange = robot.link_index("flange").unwrap();
    let mut poses = vec![nalgebra::Isometry3::identity(); robot.links.len()];
    let fk = |q: &[f64], poses: &mut Vec<nalgebra::Isometry3<f64>>| {
        riskrl::kinematics::link_poses(&robot, &nalgebra::Isometry3::identity(), q, poses);
        poses[flange]
    };
    // Franka's control-parameters page: at q = 0 the flange is 0.088 m out and
    // 0.333 + 0.316 + 0.384 - 0.107 = 0.926 m up, pointing down.
    let at_zero = fk(&vec![0.0; robot.joints.len()], &mut poses);
    let p = at_zero.translation.vector;
    assert!((p - nalgebra::Vector3::new(0.088, 0.0, 0.926)).norm() < 1e-9, "flange at {p:?}");
    assert!(((at_zero.rotation * nalgebra::Vector3::z()).z + 1.0).abs() < 1e-9);
    // Gaz et al. 2019: links 1..7 weigh 16.06 kg, all moved by joint 1.
    assert!((robot.moved_mass_kg(flange) - 16.062132).abs() < 1e-9, "{}", robot.moved_mass_kg(flange));
    let lower: Vec<f64> = robot.joints.iter().filter_map(|j| j.limits.map(|l| l.0)).collect();
    assert_eq!(lower, [-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973]);
}

/// A case still running after this long hangs: it is killed and fails.
const HANG_LIMIT: Duration = Duration::from_secs(10);

/// Runs `riskrl` with `args`, killing it after [`HANG_LIMIT`].
fn run_bounded(args: &[String]) -> (Option<i32>, Vec<u8>, String, Duration) {
    common::run_bounded(args, HANG_LIMIT)
}

struct Case {
    what: &'static str,
    /// Makes the files of the case in its folder.
    setup: fn(&Path),
    /// `{dir}` is the case's folder.
    args: &'static [&'static str],
    /// The option the message must name, and text it must hold.
    names: &'static str,
    expect: &'static [&'static str],
}

fn nothing(_: &Path) {}

fn cases() -> Vec<Case> {
    vec![
        Case {
            what: "no cells",
            setup: nothing,
            args: &["--count", "0", "--out", "{dir}/out"],
            names: "--count",
            expect: &["from 1 to 10000"],
        },
        Case {
            what: "a count of a billion",
            setup: nothing,
            args: &["--count", "1000000000", "--out", "{dir}/out"],
            names: "--count",
            expect: &["not 1000000000"],
        },
        Case {
            what: "the folder above the output is missing",
            setup: nothing,
            args: &["--count", "1", "--out", "{dir}/no/such/out"],
            names: "--out",
            expect: &["no/such", "does not exist"],
        },
        Case {
            what: "the output is a file",
            setup: |d| std::fs::write(d.join("out"), "x").unwrap(),
            args: &["--count", "1", "--out", "{dir}/out"],
            names: "--out",
            expect: &["is not a folder"],
        },
        Case {
            what: "the output folder holds someone's files",
            setup: |d| {
                std::fs::create_dir(d.join("out")).unwrap();
                std::fs::write(d.join("out/thesis.tex"), "x").unwrap();
            },
            args: &["--count", "1", "--out", "{dir}/out"],
            names: "--out",
            expect: &["did not write", "empty or new folder"],
        },
        Case {
            what: "earlier output with a file added to a cell folder",
            setup: |d| {
                std::fs::create_dir_all(d.join("out/cell-1-0")).unwrap();
                std::fs::write(d.join("out/riskrl-generate.txt"), "x").unwrap();
                std::fs::write(d.join("out/cell-1-0/notes.txt"), "mine").unwrap();
            },
            args: &["--count", "1", "--out", "{dir}/out"],
            names: "--out",
            expect: &["`cell-1-0`", "did not write"],
        },
        Case {
            what: "earlier output whose cell folder links elsewhere",
            setup: |d| {
                std::fs::create_dir_all(d.join("out")).unwrap();
                std::fs::create_dir_all(d.join("elsewhere")).unwrap();
                std::fs::write(d.join("elsewhere/cell.yaml"), "someone's cell").unwrap();
                std::fs::write(d.join("out/riskrl-generate.txt"), "x").unwrap();
                std::os::unix::fs::symlink(d.join("elsewhere"), d.join("out/cell-1-0")).unwrap();
            },
            args: &["--count", "1", "--out", "{dir}/out"],
            names: "--out",
            expect: &["`cell-1-0`", "did not write"],
        },
        Case {
            what: "earlier output with an engineer's measures file in a cell folder",
            setup: |d| {
                std::fs::create_dir_all(d.join("out/cell-1-0")).unwrap();
                std::fs::write(d.join("out/riskrl-generate.txt"), "x").unwrap();
                std::fs::write(d.join("out/cell-1-0/cell.yaml"), "x").unwrap();
                std::fs::write(d.join("out/cell-1-0/reference.measures.yaml"), "x").unwrap();
                std::fs::write(d.join("out/cell-1-0/measures.yaml"), "mine").unwrap();
            },
            args: &["--count", "1", "--out", "{dir}/out"],
            names: "--out",
            expect: &["`cell-1-0`", "did not write"],
        },
        Case {
            what: "earlier output with a foreign robot",
            setup: |d| {
                std::fs::create_dir_all(d.join("out/robots/ur5e")).unwrap();
                std::fs::write(d.join("out/riskrl-generate.txt"), "x").unwrap();
            },
            args: &["--count", "1", "--out", "{dir}/out"],
            names: "--out",
            expect: &["`robots`", "did not write"],
        },
    ]
}

#[test]
fn bad_counts_and_output_folders_exit_2_with_one_line_and_touch_nothing() {
    let mut failures = Vec::new();
    let mut slowest = (Duration::ZERO, "");
    for (i, c) in cases().iter().enumerate() {
        let dir = common::scratch_dir(&format!("gen_hostile_{i}"));
        (c.setup)(&dir);
        let before = tree(&dir);
        let mut args = vec!["generate".to_string(), "--seed".into(), "1".into()];
        args.extend(c.args.iter().map(|a| a.replace("{dir}", &dir.to_string_lossy())));
        let (code, stdout, stderr, took) = run_bounded(&args);
        if took > slowest.0 {
            slowest = (took, c.what);
        }
        let line = stderr.trim_end();
        let mut wrong = Vec::new();
        match code {
            None => wrong.push(format!("still running after {HANG_LIMIT:?}")),
            Some(2) => {}
            Some(other) => wrong.push(format!("exit {other}")),
        }
        if !stdout.is_empty() {
            wrong.push(format!("{} bytes on stdout", stdout.len()));
        }
        if line.lines().count() != 1 {
            wrong.push(format!("{} lines on stderr", line.lines().count()));
        }
        for e in std::iter::once(&c.names).chain(c.expect) {
            if !line.contains(e) {
                wrong.push(format!("lacks `{e}`"));
            }
        }
        if tree(&dir) != before {
            wrong.push("changed the files".into());
        }
        if !wrong.is_empty() {
            failures.push(format!("case `{}`: {}: {line}", c.what, wrong.join(", ")));
        }
    }
    eprintln!("slowest case: `{}` in {:?}", slowest.1, slowest.0);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn the_command_line_writes_the_cells_and_says_so() {
    let dir = common::scratch_dir("gen_cli");
    let out = dir.join("out");
    let args: Vec<String> = ["generate", "--seed", "9", "--count", "2", "--out", &out.to_string_lossy()]
        .iter()
        .map(|s| s.to_string())
        .collect();
    // Drawing, converging and checking a cell takes a second or two; far more on a
    // loaded machine.
    let (code, stdout, stderr, _) = common::run_bounded(&args, Duration::from_secs(300));
    assert_eq!(code, Some(0), "{stderr}");
    assert!(String::from_utf8_lossy(&stdout).starts_with("wrote 2 cells to "), "{}", String::from_utf8_lossy(&stdout));
    let cell = out.join("cell-9-1/cell.yaml");
    let run = |args: &[&str]| Command::new(env!("CARGO_BIN_EXE_riskrl")).args(args).output().unwrap();
    // Without measures some risk is unacceptable (exit 1); with the planted reference
    // every check passes, at finer sampling too (exit 0).
    let assessed = run(&["assess", &cell.to_string_lossy(), "--format", "json"]);
    assert_eq!(assessed.status.code(), Some(1), "{}", String::from_utf8_lossy(&assessed.stderr));
    let json: serde_json::Value = serde_json::from_slice(&assessed.stdout).unwrap();
    assert_eq!(json["summary"]["accepted"], false);
    let reference = out.join("cell-9-1/reference.measures.yaml");
    let verified = run(&["verify", &cell.to_string_lossy(), "--measures", &reference.to_string_lossy(), "--refine"]);
    assert_eq!(verified.status.code(), Some(0), "{}", String::from_utf8_lossy(&verified.stdout));
}
