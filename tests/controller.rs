//! TCP zones as the safety controller carries them out: the position tolerance, the
//! switch's transition time, the speed limit and its tolerance, the profile in the cell.

mod common;

use riskrl::cell::Cell;
use riskrl::controller::{ControllerProfile, Preset, ZoneShape};
use riskrl::measures::{Measure, TcpZone, apply_measures, zone_holds, zone_slows};
use riskrl::risk::RiskModel;
use riskrl::scene::Scene;

fn example(name: &str) -> (Cell, Scene, RiskModel) {
    let cell = Cell::load(&common::examples().join(name).join("cell.yaml")).unwrap();
    let scene = Scene::build(&cell).unwrap();
    let model = RiskModel::new(&cell, &scene).unwrap();
    (cell, scene, model)
}

/// The bounding box of the balls that hold the TCP over frame `t`'s interval.
fn path_box(scene: &Scene, t: usize) -> ([f64; 3], [f64; 3]) {
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for p in scene.track_over(t) {
        for k in 0..3 {
            lo[k] = lo[k].min(p.tcp_centre[k] - p.tcp_radius_m);
            hi[k] = hi[k].max(p.tcp_centre[k] + p.tcp_radius_m);
        }
    }
    (lo, hi)
}

#[test]
fn a_zone_narrower_than_twice_the_tolerance_never_holds_a_frame() {
    let (cell, scene, _) = example("workspace-sharing");
    let profile = &cell.controller;
    let bounds = cell.zone_bounds();
    let tol = profile.position_tolerance_m;
    for t in 0..scene.frames() {
        let (lo, hi) = path_box(&scene, t);
        // Wide in y and z round the path; in x just under twice the tolerance.
        let mid = (lo[0] + hi[0]) / 2.0;
        let narrow = TcpZone {
            min_m: [mid - tol + 0.0005, lo[1] - 0.2, (lo[2] - 0.2).max(0.0)],
            max_m: [mid + tol - 0.0005, hi[1] + 0.2, hi[2] + 0.2],
            active_s: None,
            speed_limit_mps: None,
        };
        assert!(!zone_holds(&scene, profile, &bounds, &narrow, t), "frame {t}: a zone 2·tol wide held the TCP");
        // The same zone grown to the path plus the tolerance (and a millimetre) holds.
        let wide = TcpZone {
            min_m: [lo[0] - tol - 0.001, narrow.min_m[1], narrow.min_m[2]],
            max_m: [hi[0] + tol + 0.001, narrow.max_m[1], narrow.max_m[2]],
            active_s: None,
            speed_limit_mps: None,
        };
        assert!(zone_holds(&scene, profile, &bounds, &wide, t), "frame {t}: the path plus the tolerance did not hold");
        // The path just inside the zone as written, but within the tolerance: not held,
        // yet the program must slow there (the controller may see the TCP inside).
        let tight = TcpZone {
            min_m: [lo[0] - 0.001, narrow.min_m[1], narrow.min_m[2]],
            max_m: [hi[0] + 0.001, narrow.max_m[1], narrow.max_m[2]],
            active_s: None,
            speed_limit_mps: None,
        };
        assert!(!zone_holds(&scene, profile, &bounds, &tight, t));
        assert!(scene.track_over(t).iter().any(|p| zone_slows(&scene, profile, &bounds, &tight, p)));
    }
}

#[test]
fn a_switched_zone_does_not_hold_the_frames_within_its_transition_time() {
    let (cell, scene, _) = example("workspace-sharing");
    let profile = &cell.controller;
    let bounds = cell.zone_bounds();
    let tr = profile.switch_transition_s;
    assert!(tr > 0.5, "the generic profile takes UR's 500 ms and the PLC's chain");
    // The whole cell (the TCP is always inside), switched on at 1.0 s and off at 5.0 s.
    let (a, b) = (1.0, 5.0);
    let zone = TcpZone { min_m: bounds.min_m, max_m: bounds.max_m, active_s: Some([a, b]), speed_limit_mps: None };
    let mut held = 0;
    for t in 0..scene.frames() {
        let [from, to] = scene.interval_s[t];
        let holds = zone_holds(&scene, profile, &bounds, &zone, t);
        if from < a + tr - 1e-9 || to > b + 1e-9 {
            assert!(
                !holds,
                "frame {t} ({from:.3}–{to:.3} s) is held before the limits are in force or after the switch-off"
            );
        } else {
            assert!(holds, "frame {t} ({from:.3}–{to:.3} s) lies within [{}, {b}] s", a + tr);
            held += 1;
        }
    }
    assert!(held > 0);
    // The program keeps within the limit from the switch-on to the switch-off plus
    // the transition, on the track's pieces.
    for p in &scene.track.pieces {
        let slows = zone_slows(&scene, profile, &bounds, &zone, p);
        assert_eq!(slows, p.to_s >= a - 1e-9 && p.from_s <= b + tr + 1e-9, "piece {:.4}–{:.4} s", p.from_s, p.to_s);
    }
}

#[test]
fn the_configured_limit_never_exceeds_the_assessed_speed_less_the_tolerance() {
    for name in ["workspace-sharing", "direct-collaboration"] {
        let (cell, scene, model) = example(name);
        let tol = cell.controller.speed_tolerance_mps;
        let bounds = cell.zone_bounds();
        let zones = [
            TcpZone { min_m: bounds.min_m, max_m: bounds.max_m, active_s: None, speed_limit_mps: None },
            TcpZone { min_m: [0.0, -0.6, 0.5], max_m: [1.0, 0.6, 1.3], active_s: None, speed_limit_mps: None },
        ];
        for zone in zones {
            let applied = apply_measures(&cell, &scene, &model, &[Measure::TcpZone(zone)]);
            let status = &applied.zones[0];
            let limit = status.speed_limit_mps;
            assert!(limit > 0.0);
            // Rounded down to whole mm/s, as a controller takes it.
            assert!(((limit * 1000.0).round() - limit * 1000.0).abs() < 1e-9, "{name}: {limit}");
            for &t in &status.frames {
                // The monitored points are assessed at the limit plus its tolerance...
                assert_eq!(applied.conditions.monitored_limit_mps[t], limit + tol, "{name} frame {t}");
                // ...and the robot as a whole at a ratio that lets them reach it where
                // they are slowest over the interval (or at the programmed speed).
                let slowest = scene.monitored_low_mps[t];
                let assessed = applied.assessment.speed_ratio[t] * slowest;
                assert!(assessed + 1e-12 >= slowest.min(limit + tol), "{name} frame {t}");
            }
            // The program keeps within the limit wherever the zone slows it: on every
            // piece of the TCP's track it may be seen inside, at both ends of the piece.
            let program = &applied.assessment.program;
            let pieces = &scene.track.pieces;
            let mut slowed = 0;
            for (p, piece) in pieces.iter().enumerate() {
                if !zone_slows(&scene, &cell.controller, &bounds, &zone, piece) {
                    continue;
                }
                slowed += 1;
                let next = if scene.cycle { (p + 1) % pieces.len() } else { p + 1 };
                for s in [program.boundary_ratio[p], program.boundary_ratio[next]] {
                    assert!(s * piece.monitored_max_mps <= limit + 1e-9, "{name} piece {p}");
                }
            }
            assert!(slowed > 0, "{name}");
            // The ramps cost time the instant model did not count.
            if program.slowest() < 1.0 {
                assert!(program.cycle_time_s > program.instant_cycle_time_s, "{name}");
            }
        }
    }
}

/// A copy of an example cell with `safety_controller:` set to `section`, in a scratch
/// folder beside the example's own files.
fn with_controller(name: &str, section: &str) -> Result<Cell, riskrl::error::InputError> {
    let dir = common::examples().join(name);
    let text = std::fs::read_to_string(dir.join("cell.yaml")).unwrap();
    Cell::from_yaml(&format!("{text}\nsafety_controller: {section}\n"), &dir.join("cell.yaml"))
}

#[test]
fn the_cell_names_its_safety_controller() {
    let cell = with_controller("workspace-sharing", "{ preset: ur_e_series, elbow_link: forearm_link }").unwrap();
    assert_eq!(cell.controller.preset, Preset::UrESeries);
    assert_eq!(cell.controller.zone_shapes, vec![ZoneShape::HalfSpace]);
    let default = Cell::load(&common::examples().join("workspace-sharing/cell.yaml")).unwrap();
    assert_eq!(default.controller, ControllerProfile::preset(Preset::Generic));
    for (section, key, why) in [
        ("{ preset: abb }", "safety_controller.preset", "unknown value `abb`"),
        ("{ position_tolerance: -0.01 }", "safety_controller.position_tolerance", "lies in"),
        ("{ zone_shapes: [] }", "safety_controller.zone_shapes", "at least one"),
        ("{ max_zones: 99 }", "safety_controller.max_zones", "at most 16"),
        ("{ monitored_points: [elbow] }", "safety_controller.monitored_points", "limits the TCP"),
        ("{ toleranse: 0.04 }", "safety_controller", "toleranse"),
    ] {
        let e = with_controller("workspace-sharing", section).expect_err(section);
        let text = e.to_string();
        assert!(text.contains(key) && text.contains(why), "{section}: {text}");
    }
    // An elbow link the robot lacks is named when the scene is built.
    let cell = with_controller("workspace-sharing", "{ preset: ur_e_series, elbow_link: no_such_link }").unwrap();
    let e = Scene::build(&cell).err().expect("refused");
    assert!(e.to_string().contains("safety_controller.elbow_link"), "{e}");
}

#[test]
fn under_ur_e_series_a_box_fails_and_says_why_and_a_plane_is_configured() {
    let cell = with_controller("direct-collaboration", "{ preset: ur_e_series, elbow_link: forearm_link }").unwrap();
    let scene = Scene::build(&cell).unwrap();
    let model = RiskModel::new(&cell, &scene).unwrap();
    let bounds = cell.zone_bounds();
    let boxed = TcpZone { min_m: [0.0, -0.6, 0.5], max_m: [1.0, 0.6, 1.3], active_s: None, speed_limit_mps: None };
    let applied = apply_measures(&cell, &scene, &model, &[Measure::TcpZone(boxed)]);
    let checks = applied.checks(cell.file.measures.tcp_zone.min_speed_ratio);
    let conform = checks.iter().find(|c| c.id == "zones_within_controller").unwrap();
    assert!(!conform.passed && conform.detail.contains("only half-spaces"), "{}", conform.detail);
    // Below a plane at z = 1.3 m: one face inside the cell, configured as that plane.
    let plane = TcpZone {
        min_m: bounds.min_m,
        max_m: [bounds.max_m[0], bounds.max_m[1], 1.3],
        active_s: None,
        speed_limit_mps: None,
    };
    let applied = apply_measures(&cell, &scene, &model, &[Measure::TcpZone(plane)]);
    let status = &applied.zones[0];
    assert!(status.nonconformity.is_none());
    let p = status.setting.plane.expect("a plane");
    assert_eq!((p.axis, p.at_m, p.inside), ("z", 1.3, "below"));
    assert!(status.setting.describe().contains("safety plane z = 1.300 m"));
}

#[test]
fn an_exact_controller_credits_what_a_tolerant_one_does_not() {
    // The same cell with no position tolerance: every frame the tolerant controller
    // holds, the exact one holds too (the tolerance only ever takes frames away).
    let (cell, scene, _) = example("direct-collaboration");
    let exact = with_controller("direct-collaboration", "{ position_tolerance: 0.0 }").unwrap();
    let zone = TcpZone { min_m: [0.0, -0.6, 0.7], max_m: [1.0, 0.6, 0.95], active_s: None, speed_limit_mps: None };
    let bounds = cell.zone_bounds();
    let mut fewer = false;
    for t in 0..scene.frames() {
        let tolerant = zone_holds(&scene, &cell.controller, &bounds, &zone, t);
        let precise = zone_holds(&scene, &exact.controller, &bounds, &zone, t);
        assert!(!tolerant || precise, "frame {t}");
        fewer |= precise && !tolerant;
    }
    assert!(fewer, "the engineer's table zone has frames within 40 mm of its faces");
}

/// The zone search relies on risk being monotone in the limit: the assessed speed of a
/// held frame only grows with it. Then the largest acceptable step of the ladder is
/// unique, and a search started from any hint finds the one a cold search finds; a risk
/// that were not monotone would let the hints end on different steps.
#[test]
fn the_limit_found_does_not_depend_on_where_the_search_starts() {
    use riskrl::measures::{EvaluationCache, apply_measures_cached};
    for name in ["workspace-sharing", "direct-collaboration"] {
        let (cell, scene, model) = example(name);
        let zones = [
            Measure::TcpZone(TcpZone {
                min_m: [0.0, -0.6, 0.5],
                max_m: [1.0, 0.6, 1.3],
                active_s: None,
                speed_limit_mps: None,
            }),
            Measure::TcpZone(TcpZone {
                min_m: [-1.0, -0.4, 0.6],
                max_m: [0.2, 1.0, 1.6],
                active_s: None,
                speed_limit_mps: None,
            }),
        ];
        let cold = apply_measures(&cell, &scene, &model, &zones);
        let limits = |a: &riskrl::measures::Applied| a.zones.iter().map(|z| z.speed_limit_mps).collect::<Vec<_>>();
        for hint in [0.05, 0.2, 0.5, 0.9, 1.0] {
            let warm =
                apply_measures_cached(&cell, &scene, &model, &zones, &mut EvaluationCache::default(), &[hint, hint]);
            assert_eq!(limits(&warm), limits(&cold), "{name}: started from {hint}");
            assert_eq!(warm.assessment.speed_ratio, cold.assessment.speed_ratio, "{name}: started from {hint}");
        }
        // And a lower limit never raises a risk: with a larger speed tolerance the
        // limit found is no higher.
        let loose = with_controller(name, "{ speed_tolerance: 0.1 }").unwrap();
        let loose_scene = Scene::build(&loose).unwrap();
        let loose_model = RiskModel::new(&loose, &loose_scene).unwrap();
        let tolerant = apply_measures(&loose, &loose_scene, &loose_model, &zones);
        for (a, b) in limits(&tolerant).iter().zip(limits(&cold)) {
            assert!(*a <= b + 1e-12, "{name}: a looser controller got a higher limit ({a} > {b})");
        }
    }
}
