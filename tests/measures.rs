//! Prevention measures: the shipped measures files reach acceptance, and the laws of
//! fences, light curtains and speed zones hold.

mod common;

use std::process::Command;

use proptest::prelude::*;
use riskrl::cell::Cell;
use riskrl::measures::{DetectionBarrier, Measure, PhysicalBarrier, TcpZone, apply_measures};
use riskrl::risk::{Conditions, RiskModel, assess};
use riskrl::scene::Scene;

fn example(name: &str) -> (Cell, Scene, RiskModel) {
    let cell = Cell::load(&common::examples().join(name).join("cell.yaml")).unwrap();
    let scene = Scene::build(&cell).unwrap();
    let model = RiskModel::new(&cell, &scene).unwrap();
    (cell, scene, model)
}

#[test]
fn shipped_measures_are_verified() {
    for name in ["workspace-sharing", "direct-collaboration"] {
        let dir = common::examples().join(name);
        let out = Command::new(env!("CARGO_BIN_EXE_riskrl"))
            .args(["verify", "--format", "json", "--measures"])
            .arg(dir.join("measures.yaml"))
            .arg(dir.join("cell.yaml"))
            .output()
            .unwrap();
        let v: serde_json::Value = serde_json::from_slice(&out.stdout)
            .unwrap_or_else(|e| panic!("{name}: {e}: {}", String::from_utf8_lossy(&out.stderr)));
        assert_eq!(out.status.code(), Some(0), "{name}: {}", serde_json::to_string_pretty(&v["checks"]).unwrap());
        assert_eq!(v["summary"]["accepted"], true);
        assert_eq!(v["before"]["accepted"], false, "{name}: the example must need measures");
        for c in v["checks"].as_array().unwrap() {
            assert_eq!(c["passed"], true, "{name}: {c}");
        }
        assert_eq!(v["checks"].as_array().unwrap().len(), 6);
        let zone = v["measures"].as_array().unwrap().iter().find_map(|m| m.get("zone")).expect("a zone");
        assert!(zone["speed_limit_mps"].as_f64().unwrap() > 0.0);
        assert!(zone["setting"]["speed_limit_mps"] == zone["speed_limit_mps"]);
    }
}

fn fence_clamps(applied: &riskrl::measures::Applied) -> bool {
    let surfaces = &applied.conditions.surfaces.surfaces;
    applied.assessment.hazards.iter().any(|h| {
        h.contact == riskrl::limits::ContactType::QuasiStatic
            && matches!(h.worst.cause, riskrl::risk::ContactCause::Surface { surface, .. } if surfaces[surface].name.starts_with("fence"))
    })
}

#[test]
fn a_fence_close_to_the_robot_path_creates_clamping_hazards() {
    let (cell, scene, model) = example("workspace-sharing");
    // Just beyond the arm's swing on the aisle side: people in the aisle reach over it,
    // and the arm moving towards it can pin them against it.
    let close = Measure::PhysicalBarrier(PhysicalBarrier { points: vec![[-0.6, 0.88], [0.6, 0.88]] });
    let applied = apply_measures(&cell, &scene, &model, &[close]);
    assert!(applied.barrier_hits.is_empty(), "the fence stands clear of the robot");
    assert!(fence_clamps(&applied), "no clamping against the fence");
    // The same fence at the grid's edge, beyond the largest gap (the chest's) plus the
    // stopping travel from anywhere the arm is, clamps nobody.
    let far = Measure::PhysicalBarrier(PhysicalBarrier { points: vec![[-0.6, 1.58], [0.6, 1.58]] });
    assert!(!fence_clamps(&apply_measures(&cell, &scene, &model, &[far])));
}

#[test]
fn a_fence_across_the_robot_path_is_hit() {
    let (cell, scene, model) = example("workspace-sharing");
    // Through the place spot, where the gripper descends to 0.78 m (below the 1.4 m top).
    let across = Measure::PhysicalBarrier(PhysicalBarrier { points: vec![[0.65, -0.1], [0.65, 0.3]] });
    let hit = apply_measures(&cell, &scene, &model, &[across]);
    assert!(!hit.barrier_hits.is_empty(), "a fence across the arm's path is hit");
    assert!(hit.checks(0.1).iter().any(|c| c.id == "barriers_clear_of_robot" && !c.passed));
}

#[test]
fn fencing_off_the_mandatory_area_fails_the_check() {
    let (cell, scene, model) = example("workspace-sharing");
    // Around the unloading area inside the station (x 1.15..1.45, y -0.35..0.35).
    let ring = Measure::PhysicalBarrier(PhysicalBarrier {
        points: vec![[1.1, -0.4], [1.5, -0.4], [1.5, 0.4], [1.1, 0.4], [1.1, -0.4]],
    });
    let applied = apply_measures(&cell, &scene, &model, &[ring]);
    assert!(!applied.assessment.mhaa_blocked.is_empty());
}

#[test]
fn a_curtain_closer_than_s_is_ineffective_and_a_far_one_is_effective() {
    let (cell, scene, model) = example("direct-collaboration");
    let near =
        Measure::DetectionBarrier(DetectionBarrier { points: vec![[1.02, -0.6], [1.02, 0.6]], active_s: [0.0, 6.0] });
    let a = apply_measures(&cell, &scene, &model, &[near]);
    let c = &a.curtains[0];
    assert!(!c.frames.is_empty());
    for f in &c.frames {
        assert_eq!(f.effective, f.actual_m >= f.required_m);
        assert!(f.required_m >= 0.1, "ISO 13855 floor");
    }
    assert!(c.frames.iter().any(|f| !f.effective), "a curtain at the table edge is too close to the stopping robot");
    assert!(a.checks(0.1).iter().any(|ch| ch.id == "detection_barriers_effective" && !ch.passed));
    // Across the whole cell just inside the aisle, 1.1 m from the table: far enough from
    // the stopping robot at every frame and its neighbours (without a speed zone, the
    // aisle's edge at 1.0 m is not), so it stops reach from the aisle behind it.
    let far =
        Measure::DetectionBarrier(DetectionBarrier { points: vec![[-1.6, -1.1], [1.6, -1.1]], active_s: [0.0, 6.0] });
    let b = apply_measures(&cell, &scene, &model, &[far]);
    assert!(b.curtains[0].effective_in_window());
    let aisle = |a: &riskrl::measures::Applied| {
        a.assessment.hazards.iter().filter(|h| model.areas[h.area].name == "aisle").count()
    };
    assert_eq!(aisle(&b), 0, "reach stops at an effective curtain");
    // Inside the aisle, people between it and the robot are still within reach.
    let inside =
        Measure::DetectionBarrier(DetectionBarrier { points: vec![[-1.6, -1.3], [1.6, -1.3]], active_s: [0.0, 6.0] });
    let c = apply_measures(&cell, &scene, &model, &[inside]);
    assert!(c.curtains[0].effective_in_window() && aisle(&c) > 0);
}

fn levels(a: &riskrl::risk::Assessment) -> Vec<u8> {
    a.frame_max_level.clone()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, .. ProptestConfig::default() })]

    /// A fence never increases the accessible area.
    #[test]
    fn a_fence_never_increases_accessible_area(x0 in -1.5f64..1.5, y0 in -1.5f64..1.5, x1 in -1.5f64..1.5, y1 in -1.5f64..1.5) {
        prop_assume!((x0 - x1).abs() + (y0 - y1).abs() > 0.05);
        let (cell, scene, model) = example("workspace-sharing");
        let base = assess(&scene, &model, &Conditions::baseline(&cell, &scene));
        let fence = Measure::PhysicalBarrier(PhysicalBarrier { points: vec![[x0, y0], [x1, y1]] });
        let a = apply_measures(&cell, &scene, &model, &[fence]);
        for (with, without) in a.assessment.haa.iter().zip(&base.haa) {
            prop_assert!(with.count() <= without.count());
            // Subset, not just smaller.
            prop_assert_eq!(with.iter_set().filter(|&(x, y)| !without.get(x, y)).count(), 0);
        }
    }

    /// A TCP zone never raises any risk level.
    #[test]
    fn a_tcp_zone_never_raises_a_risk_level(x0 in -1.5f64..1.0, y0 in -1.5f64..1.0, w in 0.2f64..1.5, h in 0.2f64..1.5, z0 in 0.0f64..1.2) {
        let (cell, scene, model) = example("workspace-sharing");
        let base = assess(&scene, &model, &Conditions::baseline(&cell, &scene));
        let zone = Measure::TcpZone(TcpZone { min_m: [x0, y0, z0], max_m: [(x0 + w).min(1.6), (y0 + h).min(1.6), 2.0], active_s: None, speed_limit_mps: None });
        let a = apply_measures(&cell, &scene, &model, &[zone]);
        for (t, (with, without)) in levels(&a.assessment).iter().zip(levels(&base)).enumerate() {
            prop_assert!(*with <= without, "frame {}: {} → {}", t, without, with);
        }
        for (with, without) in a.assessment.r_grid.iter().zip(&base.r_grid) {
            prop_assert!(with <= without);
        }
    }
}

#[test]
fn broken_measures_files_exit_2() {
    let cell = common::examples().join("workspace-sharing/cell.yaml");
    let cases: &[(&str, &str)] = &[
        ("riskrl: 1\nmeasures:\n  - fence: { points: [[0, 0], [1, 0]] }\n", "measures[0]"),
        ("riskrl: 1\nmeasures:\n  - physical_barrier: { points: [[0, 0]] }\n", "measures[0].physical_barrier.points"),
        ("riskrl: 1\nmeasures:\n  - physical_barrier: { points: [[0, 0], [9, 0]] }\n", "leaves the grid"),
        (
            "riskrl: 1\nmeasures:\n  - detection_barrier: { points: [[0, 1], [1, 1]], active: [3.0, 2.0] }\n",
            "measures[0].detection_barrier.active",
        ),
        ("riskrl: 1\nmeasures:\n  - detection_barrier: { points: [[0, 1], [1, 1]] }\n", "active"),
        ("riskrl: 1\nmeasures:\n  - tcp_zone: { min: [0, 0, 1], max: [1, 1, 0.5] }\n", "min must be below max"),
        ("riskrl: 1\nmeasures:\n  - tcp_zone: { min: [0, 0, .nan], max: [1, 1, 1] }\n", "NaN"),
        (
            "riskrl: 1\nmeasures:\n  - tcp_zone: { min: [0, 0, 0], max: [1, 1, 1], actve: [0, 1] }\n",
            "did you mean `active`",
        ),
        ("riskrl: 2\nmeasures: []\n", "version"),
        (
            "riskrl: 1\nmeasures:\n  - tcp_zone: { min: [0, 0, 0], max: [1, 1, 1] }\n  - tcp_zone: { min: [0, 0, 0], max: [1, 1, 1] }\n  - tcp_zone: { min: [0, 0, 0], max: [1, 1, 1] }\n",
            "max_zones",
        ),
    ];
    for (i, (text, expect)) in cases.iter().enumerate() {
        let path = common::scratch_dir(&format!("measures_{i}")).join("m.yaml");
        std::fs::write(&path, text).unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_riskrl"))
            .arg("verify")
            .arg(&cell)
            .arg("--measures")
            .arg(&path)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "case {i}: {err}");
        assert!(out.stdout.is_empty());
        assert!(err.contains("m.yaml") && err.contains(expect), "case {i}: expected `{expect}` in {err}");
    }
}
