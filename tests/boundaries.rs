//! Boundary semantics of the assessment: entry segments and the grid's edge, motion
//! between frames, biomechanical limits as thresholds.

mod common;

use riskrl::cell::Cell;
use riskrl::measures::{DetectionBarrier, Measure, PhysicalBarrier, apply_measures};
use riskrl::risk::RiskModel;
use riskrl::scene::Scene;

/// The UR5e test cell with people entering only along the grid's top edge (y = 1.5).
fn cell_entered_from_the_top(dir: &str) -> Cell {
    let yaml = common::ur5e_cell_yaml().replace("access: border", "access: [[[-1.5, 1.5], [1.5, 1.5]]]");
    Cell::load(&common::write_cell(dir, &yaml)).unwrap()
}

/// With entry segments, a barrier from grid wall to grid wall between the entry and
/// the robot leaves nothing accessible behind it: nobody walks round its ends outside
/// the grid.
fn nothing_behind(measure: Measure, dir: &str) {
    let cell = cell_entered_from_the_top(dir);
    let scene = Scene::build(&cell).unwrap();
    let model = RiskModel::new(&cell, &scene).unwrap();
    let before = riskrl::risk::assess(&scene, &model, &riskrl::risk::Conditions::baseline(&cell, &scene));
    let station = model.areas.iter().position(|a| a.name == "station").unwrap();
    assert!(before.hazards.iter().any(|h| h.area == station), "the station has hazards without measures");
    let applied = apply_measures(&cell, &scene, &model, std::slice::from_ref(&measure));
    assert!(applied.barrier_hits.is_empty());
    assert!(applied.curtains.iter().all(|c| c.effective_in_window()), "the curtain is effective");
    let grid = &cell.grid;
    for (t, haa) in applied.assessment.haa.iter().enumerate() {
        for (ix, iy) in haa.iter_set() {
            assert!(grid.center(ix, iy)[1] > 1.0, "frame {t}: cell ({ix}, {iy}) behind the barrier is accessible");
        }
    }
    assert!(
        applied.assessment.hazards.iter().all(|h| h.area != station),
        "a hazard is left behind the barrier, in the station"
    );
    assert!(applied.assessment.mhaa_blocked.iter().any(|&(m, _)| model.mandatory[m].0 == "loading"));
}

#[test]
fn a_wall_to_wall_fence_separates_what_lies_behind_it() {
    nothing_behind(Measure::PhysicalBarrier(PhysicalBarrier { points: vec![[-1.5, 1.1], [1.5, 1.1]] }), "wall_fence");
}

#[test]
fn a_wall_to_wall_curtain_beyond_its_distance_separates_what_lies_behind_it() {
    nothing_behind(
        Measure::DetectionBarrier(DetectionBarrier { points: vec![[-1.5, 1.15], [1.5, 1.15]], active_s: [0.0, 3.0] }),
        "wall_curtain",
    );
}

#[test]
fn an_entry_segment_nobody_can_stand_on_is_an_input_error() {
    // Along the conveyor's edge (x -1.2..-0.4 at y -1.2): within the clearance of it.
    let yaml = common::ur5e_cell_yaml()
        .replace("access: border", "access: [[[-1.5, 1.5], [1.5, 1.5]], [[-1.1, -1.05], [-0.5, -1.05]]]");
    let cell = Cell::load(&common::write_cell("entry_on_component", &yaml)).unwrap();
    let scene = Scene::build(&cell).unwrap();
    let err = RiskModel::new(&cell, &scene).expect_err("refused");
    assert_eq!(err.key, "humans.access[1]", "{err}");
    assert!(err.message.contains("nobody can stand"), "{err}");
}

#[test]
fn an_area_nobody_can_reach_is_a_warning() {
    // Entry only at the top; a closed box round the station keeps everyone out of it.
    let yaml = common::ur5e_cell_yaml().replace("access: border", "access: [[[-1.5, 1.5], [1.5, 1.5]]]").replace(
        "components:\n",
        "components:\n  - { name: pen, polygon: [[-0.1, 0.1], [1.3, 0.1], [1.3, 1.15], [-0.1, 1.15]], height: 1.0 }\n",
    );
    let yaml = yaml.replace(
        "mandatory_access:\n  - { name: loading, polygon: [[1.0, -0.3], [1.3, -0.3], [1.3, 0.3], [1.0, 0.3]] }\n",
        "",
    );
    let cell = Cell::load(&common::write_cell("area_unreachable", &yaml)).unwrap();
    let scene = Scene::build(&cell).unwrap();
    let model = RiskModel::new(&cell, &scene).unwrap();
    assert!(model.warnings.iter().any(|w| w.contains("`station` is never accessible")), "{:?}", model.warnings);
    assert!(!model.warnings.iter().any(|w| w.contains("`aisle`")));
}

/// The workspace-sharing example with `risk.biomechanical_limits` set to `rule`,
/// written next to the example's own files so that its paths resolve.
fn workspace_sharing_with_rule(rule: &str) -> (Cell, Scene, RiskModel) {
    let dir = common::examples().join("workspace-sharing");
    let text = std::fs::read_to_string(dir.join("cell.yaml")).unwrap();
    let text = text.replace("  acceptable: 2", &format!("  acceptable: 2\n  biomechanical_limits: {rule}"));
    let cell = Cell::from_yaml(&text, &dir.join("cell.yaml")).unwrap();
    let scene = Scene::build(&cell).unwrap();
    let model = RiskModel::new(&cell, &scene).unwrap();
    (cell, scene, model)
}

#[test]
fn a_contact_over_its_permissible_speed_is_unacceptable_under_enforce() {
    let (cell, scene, matrix) = workspace_sharing_with_rule("matrix");
    let base = riskrl::risk::Conditions::baseline(&cell, &scene);
    let by_matrix = riskrl::risk::assess(&scene, &matrix, &base);
    // The matrix alone accepts some contacts above their limit (ρ ≤ 2 is Se 2) ...
    assert!(
        by_matrix.hazards.iter().any(|h| h.worst.over_limit && h.worst.level <= matrix.acceptable),
        "the example has no contact the matrix accepts over its limit: the test would prove nothing"
    );
    // ... which the default rule refuses, leaving every other level as it was.
    let (cell, scene, enforce) = workspace_sharing_with_rule("enforce");
    let by_limits = riskrl::risk::assess(&scene, &enforce, &riskrl::risk::Conditions::baseline(&cell, &scene));
    assert_eq!(by_matrix.hazards.len(), by_limits.hazards.len());
    for h in &by_limits.hazards {
        if h.worst.over_limit {
            assert!(h.worst.level > enforce.acceptable, "{h:?}");
        }
    }
    let (a, b) = (&by_matrix.r_grid, &by_limits.r_grid);
    assert!(a.iter().zip(b).all(|(m, e)| e >= m), "enforcing limits never lowers a level");
    assert!(a.iter().zip(b).any(|(m, e)| e > m));
    // The default is `enforce`.
    let (_, _, default) = workspace_sharing_with_rule("enforce");
    let plain = {
        let cell = Cell::load(&common::examples().join("workspace-sharing/cell.yaml")).unwrap();
        let scene = Scene::build(&cell).unwrap();
        RiskModel::new(&cell, &scene).unwrap()
    };
    assert_eq!(plain.limits_rule, default.limits_rule);
}

/// The UR5e test cell with `frames` frames.
fn ur5e_cell_with_frames(dir: &str, frames: usize) -> (Cell, Scene) {
    let yaml = common::ur5e_cell_yaml().replace("frames: 20", &format!("frames: {frames}"));
    let cell = Cell::load(&common::write_cell(dir, &yaml)).unwrap();
    let scene = Scene::build(&cell).unwrap();
    (cell, scene)
}

#[test]
fn a_fence_where_the_arm_passes_between_two_frames_is_hit() {
    // Four frames: the arm swings 0.6 rad between frames 0 and 1. Where it passes, from
    // a finely sampled copy of the same motion.
    let (coarse_cell, coarse) = ur5e_cell_with_frames("gap_coarse", 4);
    let (_, fine) = ur5e_cell_with_frames("gap_fine", 400);
    let model = RiskModel::new(&coarse_cell, &coarse).unwrap();
    let grid = coarse_cell.grid;
    let thickness = coarse_cell.file.measures.physical_barrier.thickness_m;
    let mut at_frames = riskrl::grids::BitGrid::for_grid(&grid);
    coarse.ro.iter().for_each(|g| at_frames.union_with(g));
    // Fine frames 1..99 lie between coarse frames 0 and 1 (0 s and 0.75 s).
    let passed = (1..100).find_map(|t| {
        fine.ro[t].iter_set().find_map(|(ix, iy)| {
            let c = grid.center(ix, iy);
            let fence = vec![[c[0] - 0.02, c[1]], [c[0] + 0.02, c[1]]];
            let cells = riskrl::measures::barrier_cells(&grid, &fence, thickness);
            (!cells.intersects(&at_frames)).then_some(fence)
        })
    });
    let fence = passed.expect("the swing passes over floor that no frame's footprint covers");
    let applied = apply_measures(
        &coarse_cell,
        &coarse,
        &model,
        &[Measure::PhysicalBarrier(PhysicalBarrier { points: fence.clone() })],
    );
    assert!(!applied.barrier_hits.is_empty(), "a fence at {fence:?}, where the arm passes between frames, is not hit");
    assert_eq!(applied.barrier_hits[0].frame, 0, "hit on the way from frame 0 to frame 1");
}

#[test]
fn a_tiny_zone_round_one_frames_tcp_slows_nothing() {
    let cell = Cell::load(&common::examples().join("workspace-sharing/cell.yaml")).unwrap();
    let scene = Scene::build(&cell).unwrap();
    let model = RiskModel::new(&cell, &scene).unwrap();
    let t = (0..scene.frames()).max_by(|&a, &b| scene.tcp_vel[a].norm().total_cmp(&scene.tcp_vel[b].norm())).unwrap();
    let p = scene.tcp_pos[t];
    let zone = riskrl::measures::TcpZone {
        min_m: [p.x - 0.001, p.y - 0.001, p.z - 0.001],
        max_m: [p.x + 0.001, p.y + 0.001, p.z + 0.001],
        active_s: None,
        speed_limit_mps: None,
    };
    assert!(zone.contains(&p));
    let applied = apply_measures(&cell, &scene, &model, &[Measure::TcpZone(zone)]);
    assert!(
        applied.zones[0].frames.is_empty(),
        "a 2 mm box holds frame {t} of a TCP moving at {:.2} m/s",
        scene.tcp_vel[t].norm()
    );
    assert!(applied.assessment.speed_ratio.iter().all(|&r| r == 1.0));
    // A zone round the whole motion holds every frame.
    let all = riskrl::measures::TcpZone {
        min_m: [-1.6, -1.6, 0.0],
        max_m: [1.6, 1.6, 2.5],
        active_s: None,
        speed_limit_mps: None,
    };
    let applied = apply_measures(&cell, &scene, &model, &[Measure::TcpZone(all)]);
    assert_eq!(applied.zones[0].frames.len(), scene.frames());
}

#[test]
fn a_curtain_is_judged_against_the_neighbouring_frames_stopping_footprints() {
    // Along the aisle's edge of the direct-collaboration cell, without the speed zone
    // the shipped measures add: far enough from each frame's own stopping footprint,
    // but the robot moves between frames, and at some frame a neighbour's is too close.
    let cell = Cell::load(&common::examples().join("direct-collaboration/cell.yaml")).unwrap();
    let scene = Scene::build(&cell).unwrap();
    let model = RiskModel::new(&cell, &scene).unwrap();
    let points = vec![[-1.6, -1.0], [1.6, -1.0]];
    let db = &cell.file.measures.detection_barrier;
    let own_ok = |t: usize| {
        let stop = db.response_time_s + db.switching_time_s + scene.stop_time_s[t];
        let s = riskrl::limits::iso13855_min_distance(stop, db.resolution_m, db.iso13855).unwrap().min_distance_m;
        riskrl::measures::distance_to_cells(&scene.grid, &points, &scene.sro()[t]) >= s
    };
    assert!((0..scene.frames()).all(own_ok), "frame by frame, the curtain is far enough");
    let curtain = Measure::DetectionBarrier(DetectionBarrier { points: points.clone(), active_s: [0.0, 6.0] });
    let applied = apply_measures(&cell, &scene, &model, &[curtain]);
    assert!(!applied.curtains[0].effective_in_window(), "the motion between frames is ignored");
}

/// Runs the binary and returns (exit code, stdout, stderr).
fn riskrl(args: &[&std::ffi::OsStr]) -> (Option<i32>, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_riskrl")).args(args).output().unwrap();
    (out.status.code(), String::from_utf8_lossy(&out.stdout).into(), String::from_utf8_lossy(&out.stderr).into())
}

#[test]
fn moving_link_masses_no_cobot_has_are_refused() {
    // arm6 with every mass in grams written as kilograms.
    let src = common::examples().join("robots/arm6");
    let dir = common::scratch_dir("heavy_arm");
    let urdf = std::fs::read_to_string(src.join("arm6.urdf")).unwrap();
    let heavy = scale_masses(&urdf, 1000.0);
    std::fs::write(dir.join("arm6.urdf"), heavy).unwrap();
    let cell = std::fs::read_to_string(common::examples().join("workspace-sharing/cell.yaml")).unwrap();
    let cell = cell.replace("../robots/arm6/arm6.urdf", "arm6.urdf");
    std::fs::write(dir.join("cell.yaml"), cell).unwrap();
    let (code, stdout, stderr) = riskrl(&["assess".as_ref(), dir.join("cell.yaml").as_os_str()]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stdout.is_empty());
    assert!(stderr.contains("robot.moving_mass") && stderr.contains("no collaborative robot"), "{stderr}");
}

/// `urdf` with every `<mass value="x"/>` multiplied by `factor`.
fn scale_masses(urdf: &str, factor: f64) -> String {
    let mut out = String::new();
    let mut rest = urdf;
    while let Some(i) = rest.find("<mass value=\"") {
        let start = i + "<mass value=\"".len();
        let end = start + rest[start..].find('"').unwrap();
        let v: f64 = rest[start..end].parse().unwrap();
        out.push_str(&rest[..start]);
        out.push_str(&(v * factor).to_string());
        rest = &rest[end..];
    }
    out.push_str(rest);
    out
}

#[test]
fn reports_say_which_rule_rated_the_contacts_and_mark_contacts_over_their_limit() {
    let cell = common::examples().join("workspace-sharing/cell.yaml");
    let (code, stdout, _) = riskrl(&["assess".as_ref(), "--format".as_ref(), "json".as_ref(), cell.as_os_str()]);
    assert_eq!(code, Some(1));
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let notes = v["notes"].as_array().unwrap();
    assert!(notes.iter().any(|n| n.as_str().unwrap().contains("`risk.biomechanical_limits: enforce`")), "{notes:?}");
    let hazards = v["hazards"].as_array().unwrap();
    let over: Vec<_> = hazards.iter().filter(|h| h["over_limit"] == true).collect();
    assert!(!over.is_empty());
    for h in over {
        assert!(h["risk"].as_u64().unwrap() > 2, "{h}");
    }
    let (_, md, _) = riskrl(&["assess".as_ref(), "--format".as_ref(), "md".as_ref(), cell.as_os_str()]);
    assert!(md.contains("Biomechanical limits are enforced") && md.contains("**over**"));
}

#[test]
fn a_windowed_detection_barrier_says_what_device_it_assumes() {
    let dir = common::scratch_dir("windowed_curtain");
    let m = dir.join("m.yaml");
    let cell = common::examples().join("direct-collaboration/cell.yaml");
    for (window, noted) in [("[0.0, 3.0]", true), ("[0.0, 6.0]", false)] {
        std::fs::write(
            &m,
            format!("riskrl: 1\nmeasures:\n  - detection_barrier: {{ points: [[-1.6, -1.1], [1.6, -1.1]], active: {window} }}\n"),
        )
        .unwrap();
        let args: [&std::ffi::OsStr; 6] = [
            "verify".as_ref(),
            cell.as_os_str(),
            "--measures".as_ref(),
            m.as_os_str(),
            "--format".as_ref(),
            "json".as_ref(),
        ];
        let (_, stdout, stderr) = riskrl(&args);
        let v: serde_json::Value = serde_json::from_str(&stdout).unwrap_or_else(|e| panic!("{e}: {stderr}"));
        let says = v["notes"].as_array().unwrap().iter().any(|n| n.as_str().unwrap().contains("already behind it"));
        assert_eq!(says, noted, "window {window}");
    }
}

#[test]
fn a_robot_whose_motion_leaves_the_grid_is_assessed_with_a_note() {
    // The UR5e moved to 1.4 m from the origin of a grid that ends at 1.5 m: part of its
    // swing lies beyond the grid's edge, where nothing is assessed.
    let yaml = common::ur5e_cell_yaml().replace("xyz: [0, 0, 0.8]", "xyz: [1.4, 0, 0.8]");
    let cell = Cell::load(&common::write_cell("robot_at_edge", &yaml)).unwrap();
    let scene = Scene::build(&cell).unwrap();
    assert!(scene.warnings.iter().any(|w| w.contains("outside the grid")), "{:?}", scene.warnings);
    // Wholly over the grid: no such note.
    let cell = Cell::load(&common::write_cell("robot_inside", &common::ur5e_cell_yaml())).unwrap();
    let scene = Scene::build(&cell).unwrap();
    assert!(!scene.warnings.iter().any(|w| w.contains("outside the grid")), "{:?}", scene.warnings);
}
