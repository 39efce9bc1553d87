//! The decision process: masks, transitions, rewards and the vectorised form.

mod common;

use std::sync::Arc;

use riskrl::cell::Cell;
use riskrl::env::{ACTION_TOKEN, Action, ActionType, Env, EnvConfig, EnvSpec, Step, VecEnv, fresh_figures, reward};
use riskrl::measures::{Measure, validate_measure};
use riskrl::rng::SplitMix64;

fn spec(name: &str, config: EnvConfig) -> Arc<EnvSpec> {
    let cell = Cell::load(&common::examples().join(name).join("cell.yaml")).unwrap();
    Arc::new(EnvSpec::new(&cell, config).unwrap_or_else(|e| panic!("{e}")))
}

fn small() -> EnvConfig {
    EnvConfig { frames: 8, rows: 16, cols: 16, surface_points: 200 }
}

fn random_action(env: &Env, rng: &mut SplitMix64) -> Action {
    let mask = env.mask();
    let valid: Vec<usize> = (0..5).filter(|&k| mask[k]).collect();
    assert!(!valid.is_empty(), "some action is always valid");
    let k = valid[(rng.next_u64() % valid.len() as u64) as usize];
    let p = [0; 3].map(|_: i32| (rng.next_f64() * 2.0 - 1.0) as f32);
    Action { kind: ActionType::ALL[k], p }
}

#[test]
fn random_episodes_keep_state_equal_to_a_fresh_assessment() {
    let spec = spec("workspace-sharing", small());
    let mut env = Env::new(spec.clone());
    let mut rng = SplitMix64::new(7);
    let mut completions = 0;
    for _ in 0..120 {
        let before = env.figures().clone();
        let a = random_action(&env, &mut rng);
        let count = env.measures().len();
        let step = env.step(a);
        if env.measures().len() > count || step.rejected {
            completions += 1;
        }
        // The state after every step equals a from-scratch assessment of the accepted measures.
        assert_eq!(env.figures(), &fresh_figures(&env));
        // The step's reward is `reward` of the figures before and after it, plus bonus
        // and penalty (the formula itself is pinned by hand in
        // `the_reward_of_a_whole_grid_zone_is_the_documented_formula`).
        let mut expected = reward(&spec, &before, env.figures());
        if step.rejected {
            assert_eq!(env.figures(), &before, "a rejected measure changes nothing");
            expected = -spec.cell.file.reward.invalid_penalty;
        }
        if step.success {
            expected += spec.cell.file.reward.success_bonus;
        }
        assert!((step.reward - expected).abs() < 1e-12, "{} vs {expected}", step.reward);
        // Every accepted measure is a valid construction.
        for m in env.measures() {
            assert!(validate_measure(m, &spec.cell).is_ok(), "{m:?}");
        }
        let zones = env.measures().iter().filter(|m| matches!(m, Measure::TcpZone(_))).count();
        assert!(zones <= spec.cell.file.measures.tcp_zone.max_zones);
        if step.terminated || step.truncated {
            env.reset();
            assert!(env.measures().is_empty());
        }
    }
    assert!(completions > 5, "the random walk completed {completions} measures");
}

#[test]
fn masks_follow_the_construction_rules() {
    let spec = spec("workspace-sharing", small());
    let mut env = Env::new(spec.clone());
    assert_eq!(env.mask(), [true, true, true, false, true], "nothing open: no P+");
    env.step(Action { kind: ActionType::Fence, p: [0.9, 0.9, 0.0] });
    assert_eq!(env.mask(), [false, false, false, true, false], "a fence with one point is incomplete");
    env.step(Action { kind: ActionType::Point, p: [0.95, 0.9, 0.0] });
    assert_eq!(env.mask(), [true, true, true, true, true], "complete, not full");
    for _ in 2..spec.cell.file.measures.physical_barrier.max_points {
        env.step(Action { kind: ActionType::Point, p: [0.95, 0.5, 0.0] });
    }
    assert!(!env.mask()[3], "a full fence takes no more points");
    // A zone: first corner, second corner, then optionally its window; then full.
    env.step(Action { kind: ActionType::Zone, p: [-0.2, -0.2, -0.5] });
    assert_eq!(env.mask(), [false, false, false, true, false]);
    env.step(Action { kind: ActionType::Point, p: [0.2, 0.2, 0.5] });
    assert!(env.mask()[0] && env.mask()[3]);
    env.step(Action { kind: ActionType::Point, p: [-1.0, 1.0, 0.0] });
    assert!(!env.mask()[3]);
    // At max_zones no further zone may be started.
    env.step(Action { kind: ActionType::Zone, p: [0.5, 0.5, 0.0] });
    env.step(Action { kind: ActionType::Point, p: [0.6, 0.6, 0.5] });
    assert!(!env.mask()[2], "max_zones reached");
    // A masked-out action is taken as END.
    let s = env.step(Action { kind: ActionType::Zone, p: [0.0; 3] });
    assert!(s.terminated);
}

#[test]
fn observation_shapes_and_contents() {
    let spec = spec("workspace-sharing", small());
    let env = Env::new(spec.clone());
    let [g, t, a, m] = spec.observation_sizes();
    let (mut grids, mut tcp, mut actions, mut mask) = (vec![9.0; g], vec![9.0; t], vec![9.0; a], vec![9.0; m]);
    env.observe(&mut grids, &mut tcp, &mut actions, &mut mask);
    assert_eq!(g, 8 * 8 * 16 * 16);
    assert!(grids.iter().all(|v| (0.0..=1.0).contains(v)));
    assert!(tcp.iter().all(|v| (-1.0..=1.0).contains(v)));
    assert!(actions.iter().all(|v| *v == 0.0));
    assert_eq!(mask, vec![1.0, 1.0, 1.0, 0.0, 1.0]);
    assert_eq!(a, spec.cell.file.measures.max_actions * ACTION_TOKEN);
    // WC (channel 0) equals the policy scene's component cells in every frame.
    let cells = 16 * 16;
    let wc: usize = grids[0..cells].iter().filter(|v| **v == 1.0).count();
    assert_eq!(wc, spec.scene.wc.count());
}

/// A zone's corners in the TCP row are scaled as the TCP's own position: x and y over
/// the grid, z over 0 to 2.5 m, all to [−1, 1] (observation version 2); version 1, which
/// the shipped policy reads, kept z / 2.5 m for the zones.
#[test]
fn zone_heights_are_scaled_as_the_tcp_height() {
    use riskrl::env::Observation;
    let zone_row = |observation: Observation| {
        let cell = Cell::load(&common::examples().join("workspace-sharing/cell.yaml")).unwrap();
        let mut spec = EnvSpec::new(&cell, small()).unwrap();
        spec.observation = observation;
        let spec = Arc::new(spec);
        let mut env = Env::new(spec.clone());
        // The whole grid from the floor (z = 0 m) to 2.5 m, all cycle.
        env.step(Action { kind: ActionType::Zone, p: [-1.0, -1.0, -1.0] });
        env.step(Action { kind: ActionType::Point, p: [1.0, 1.0, 1.0] });
        env.step(Action { kind: ActionType::Fence, p: [0.9, 0.9, 0.0] });
        assert_eq!(env.measures().len(), 1, "the zone is accepted");
        let [g, t, a, m] = spec.observation_sizes();
        let (mut grids, mut tcp, mut actions, mut mask) = (vec![0.0; g], vec![0.0; t], vec![0.0; a], vec![0.0; m]);
        env.observe(&mut grids, &mut tcp, &mut actions, &mut mask);
        tcp[..spec.tcp_width()].to_vec()
    };
    let v2 = zone_row(Observation::V2);
    assert_eq!(&v2[3..9], [-1.0, -1.0, -1.0, 1.0, 1.0, 1.0], "{v2:?}");
    assert!((-1.0..=1.0).contains(&v2[2]), "the TCP's z: {v2:?}");
    let v1 = zone_row(Observation::V1);
    assert_eq!(&v1[3..9], [-1.0, -1.0, 0.0, 1.0, 1.0, 1.0], "{v1:?}");
    assert_eq!(v1[..3], v2[..3], "the TCP's own row is the same in both");
}

#[test]
fn vectorised_steps_are_deterministic() {
    let spec = spec("direct-collaboration", small());
    let run = || {
        let mut v = VecEnv::new(spec.clone(), 4);
        let mut rng = SplitMix64::new(3);
        let mut rewards = Vec::new();
        let mut out =
            vec![Step { reward: 0.0, terminated: false, truncated: false, success: false, rejected: false }; 4];
        for _ in 0..30 {
            let actions: Vec<Action> = v.envs.iter().map(|e| random_action(e, &mut rng)).collect();
            v.step(&actions, &mut out);
            rewards.extend(out.iter().map(|o| o.reward));
        }
        (rewards, v.rejections())
    };
    assert_eq!(run(), run());
}

#[test]
fn quick_refusals_agree_with_the_full_application() {
    use riskrl::measures::{DetectionBarrier, PhysicalBarrier, Refusal, apply_measures, quick_refusal};
    let spec = spec("workspace-sharing", small());
    let mut rng = SplitMix64::new(11);
    let g = &spec.cell.grid;
    let mut point = || {
        [
            g.origin_m[0] + rng.next_f64() * g.nx as f64 * g.cell_m,
            g.origin_m[1] + rng.next_f64() * g.ny as f64 * g.cell_m,
        ]
    };
    let (mut refused, mut kept) = (0, 0);
    // One cache for all: the quick check reuses the floors of earlier evaluations.
    let mut cache = riskrl::risk::FloorCache::default();
    for k in 0..60 {
        let m = if k % 2 == 0 {
            Measure::PhysicalBarrier(PhysicalBarrier { points: vec![point(), point()] })
        } else {
            Measure::DetectionBarrier(DetectionBarrier { points: vec![point(), point()], active_s: [0.0, 3.0] })
        };
        let full = apply_measures(&spec.cell, &spec.scene, &spec.model, std::slice::from_ref(&m));
        // A curtain's effect on mandatory access is left to the full application.
        let fails = !full.barrier_hits.is_empty()
            || full.curtains.iter().any(|c| !c.effective_in_window())
            || (matches!(m, Measure::PhysicalBarrier(_)) && !full.assessment.mhaa_blocked.is_empty());
        match quick_refusal(&spec.cell, &spec.scene, &spec.model, &[], &m, &mut cache) {
            Some(Refusal::BarrierHit) => assert!(!full.barrier_hits.is_empty()),
            Some(Refusal::CurtainIneffective) => assert!(full.curtains.iter().any(|c| !c.effective_in_window())),
            Some(Refusal::MhaaBlocked) => assert!(!full.assessment.mhaa_blocked.is_empty()),
            None => {
                // Without zones nothing can slow the robot: the quick check is complete.
                assert!(!fails, "{m:?} fails in full but passed the quick check");
                kept += 1;
                continue;
            }
        }
        refused += 1;
    }
    assert!(refused > 5 && kept > 5, "refused {refused}, kept {kept}");
}

#[test]
fn truncation_applies_the_measure_the_last_action_finished() {
    let cell = Cell::load(&common::examples().join("workspace-sharing/cell.yaml")).unwrap();
    let mut cell = cell.clone();
    cell.file.measures.max_actions = 2;
    let spec = Arc::new(EnvSpec::new(&cell, small()).unwrap());
    let mut env = Env::new(spec);
    env.step(Action { kind: ActionType::Zone, p: [-0.5, -0.5, -0.5] });
    let s = env.step(Action { kind: ActionType::Point, p: [0.5, 0.5, 0.5] });
    assert!(s.truncated || s.terminated);
    assert!(s.rejected || env.measures().len() == 1, "the zone was dropped");
}

#[test]
fn point_parameters_follow_the_open_measure() {
    let spec = spec("workspace-sharing", small());
    let mut env = Env::new(spec);
    let (xy, xyz, none) = ([true, true, false], [true; 3], [false; 3]);
    assert_eq!(env.params_used(ActionType::Fence), xy);
    assert_eq!(env.params_used(ActionType::Curtain), xy);
    assert_eq!(env.params_used(ActionType::Zone), xyz);
    assert_eq!(env.params_used(ActionType::End), none);
    assert_eq!(env.params_used(ActionType::Point), none, "nothing open");
    env.step(Action { kind: ActionType::Fence, p: [0.0; 3] });
    assert_eq!(env.params_used(ActionType::Point), xy, "a fence point");
    env.reset();
    env.step(Action { kind: ActionType::Zone, p: [0.0; 3] });
    assert_eq!(env.params_used(ActionType::Point), xyz, "a zone's second corner");
    env.step(Action { kind: ActionType::Point, p: [0.5; 3] });
    assert_eq!(env.params_used(ActionType::Point), xy, "a zone's window");
}

/// A set written as actions and replayed rebuilds the set: the fence's and the
/// curtain's points and the curtain's window to float rounding of the [-1, 1]
/// parameters, the zone as the safety controller takes it, in the canonical order
/// (fences, curtains, zones by window start) whatever the order given; END last.
/// The coordinates are worked out by hand on the policy grid of workspace-sharing
/// (16 × 16 cells over its 3.2 × 3.2 m grid from the origin (-1.6, -1.6)); the fence
/// and the curtain cut off corners away from the arm and the unloading area.
#[test]
fn a_set_written_as_actions_is_rebuilt_by_replaying_them() {
    use riskrl::measures::{DetectionBarrier, PhysicalBarrier, TcpZone};
    let spec = spec("workspace-sharing", small());
    let (t0, span) = (spec.scene.path.start_s(), spec.scene.path.duration_s());
    let zone = TcpZone {
        min_m: [-0.8, -0.4, 0.0],
        max_m: [0.4, 0.8, 1.25],
        active_s: Some([t0 + 0.25 * span, t0 + 0.75 * span]),
        speed_limit_mps: None,
    };
    let fence = PhysicalBarrier { points: vec![[-1.6, -1.2], [-1.2, -1.6]] };
    let curtain = DetectionBarrier { points: vec![[1.6, -1.2], [1.2, -1.6]], active_s: [t0, t0 + 0.5 * span] };
    let set = vec![
        Measure::TcpZone(zone),
        Measure::DetectionBarrier(curtain.clone()),
        Measure::PhysicalBarrier(fence.clone()),
    ];
    let actions = spec.actions_for(&set);
    let kinds: Vec<ActionType> = actions.iter().map(|a| a.kind).collect();
    use ActionType::*;
    assert_eq!(kinds, [Fence, Point, Curtain, Point, Point, Zone, Point, Point, End]);
    // x = -1.6 + (p + 1) / 2 × 3.2: -1.2 m is p = -0.75, 0.4 m is 0.25; the zone's z
    // 1.25 m of 2.5 m is 0.
    assert!((actions[0].p[0] + 1.0).abs() < 1e-6 && (actions[0].p[1] + 0.75).abs() < 1e-6);
    assert!((actions[6].p[0] - 0.25).abs() < 1e-6 && (actions[6].p[2]).abs() < 1e-6);
    // The curtain's window: the first half of the cycle, p from -1 to 0.
    assert!((actions[2].p[0] + 1.0).abs() < 1e-6 && actions[2].p[1].abs() < 1e-6);
    let mut env = Env::new(spec.clone());
    for a in &actions {
        env.step(*a);
    }
    let built = env.measures();
    assert_eq!(built.len(), 3, "{built:?}; rejections {:?}", env.rejections);
    let close = |a: &[[f64; 2]], b: &[[f64; 2]]| {
        a.iter().zip(b).all(|(p, q)| (p[0] - q[0]).abs() < 1e-5 && (p[1] - q[1]).abs() < 1e-5)
    };
    match (&built[0], &built[1], &built[2]) {
        (Measure::PhysicalBarrier(f), Measure::DetectionBarrier(c), Measure::TcpZone(z)) => {
            assert!(close(&f.points, &fence.points), "{f:?}");
            assert!(close(&c.points, &curtain.points), "{c:?}");
            assert!(
                (c.active_s[0] - curtain.active_s[0]).abs() < 1e-4
                    && (c.active_s[1] - curtain.active_s[1]).abs() < 1e-4
            );
            let fitted = riskrl::controller::fit_zone(&zone, &spec.cell.controller, &spec.cell.zone_bounds());
            assert!((0..3).all(|k| (z.min_m[k] - fitted.min_m[k]).abs() < 1e-5 && (z.max_m[k] - fitted.max_m[k]).abs() < 1e-5), "{z:?} against {fitted:?}");
        }
        other => panic!("not in the canonical order: {other:?}"),
    }
}

/// tiny-aisle without its last waypoint: an open path (4.68 s), so that the cycle
/// time's end frames weigh ½ (docs/risk-model.md §10.4).
fn open_path_spec(config: EnvConfig) -> Arc<EnvSpec> {
    let text = std::fs::read_to_string(common::examples().join("tiny-aisle/cell.yaml"))
        .unwrap()
        .replace("../robots/", &format!("{}/", common::examples().join("robots").display()));
    let last = text.lines().find(|l| l.trim_start().starts_with("- [7.20,")).expect("the closing waypoint");
    let path = common::write_cell("env-open-path", &text.replace(&format!("{last}\n"), ""));
    let cell = Cell::load(&path).unwrap();
    assert!(!cell.waypoints.is_cycle());
    Arc::new(EnvSpec::new(&cell, config).unwrap())
}

/// The reward of one known change, computed from the formula of docs/training.md
/// ("The reward") and the cost of docs/risk-model.md §10.4 term by term, from the
/// assessment's figures alone: r = −α_PO ΔPO/PO₀ − ΔR/(5 N₀) − κ ΔC (+ the bonus on
/// success), ΔC = Δcycle-time increase + Δfloor lost + 0.01 per measure + 1e-4 m⁻³s⁻¹
/// × volume × time. The change is one TCP zone over the whole grid, 0 to 2.5 m, all
/// cycle. Its cycle-time part is also the cycle-time increase `verify` reports.
#[test]
fn the_reward_of_a_whole_grid_zone_is_the_documented_formula() {
    let spec = open_path_spec(EnvConfig { frames: 8, rows: 16, cols: 16, surface_points: 100 });
    let mut env = Env::new(spec.clone());
    env.step(Action { kind: ActionType::Zone, p: [-1.0, -1.0, -1.0] });
    env.step(Action { kind: ActionType::Point, p: [1.0, 1.0, 1.0] });
    let step = env.step(Action { kind: ActionType::End, p: [0.0; 3] });
    assert!(!step.rejected && env.measures().len() == 1, "{step:?}");
    let (k, w) = (&spec.cell.file.reward, &spec.cell.file.cost);
    let (base, new) = (&spec.baseline, env.figures());
    assert!(base.po_sum > 0.0 && spec.baseline_r_entries > 0, "the cell has risks to remove");
    // Cycle time: the whole-grid zone slows the whole path to at most its limit over
    // the fastest monitored point (docs/risk-model.md §10.4), on every piece of the TCP's
    // track; the slowed program holds s at the pieces' boundaries, and a piece of
    // programmed length L takes 2L / (s₀ + s₁).
    let scene = &spec.scene;
    let n = scene.frames();
    let zone = &env.applied().zones[0];
    assert_eq!(zone.slowed_frames.len(), n, "the whole grid slows every frame");
    let pieces = &scene.track.pieces;
    let s = &env.applied().assessment.program.boundary_ratio;
    assert_eq!(s.len(), pieces.len() + 1, "an open path has a boundary more than pieces");
    for (p, piece) in pieces.iter().enumerate() {
        let cap = (zone.speed_limit_mps / piece.monitored_max_mps).min(1.0);
        assert!(s[p] <= cap + 1e-12 && s[p + 1] <= cap + 1e-12, "piece {p} runs faster than its limit");
    }
    let ct: f64 = pieces.iter().enumerate().map(|(p, piece)| piece.duration_s() * 2.0 / (s[p] + s[p + 1])).sum();
    let ct0: f64 = pieces.iter().map(|piece| piece.duration_s()).sum();
    assert!((ct0 - 4.68).abs() < 1e-9, "the pieces span the path: {ct0}");
    assert!(s.iter().any(|r| *r < 1.0), "the zone slows the robot");
    let cycle_increase = ct / ct0 - 1.0;
    // Floor: the mean over frames of the accessible share of the floor not covered
    // by components; a zone closes none of it.
    let free = (scene.wc.len() - scene.wc.count()) as f64;
    let share = |haa: &[riskrl::grids::BitGrid]| haa.iter().map(|h| h.count() as f64 / free).sum::<f64>() / n as f64;
    let floor_lost = (share(&spec.baseline_applied().assessment.haa) - share(&env.applied().assessment.haa)).max(0.0);
    assert_eq!(floor_lost, 0.0);
    // Volume × time: the grid's extent × 2.5 m × the path's 4.68 s.
    let g = &spec.cell.grid;
    let volume_time = g.nx as f64 * g.cell_m * g.ny as f64 * g.cell_m * 2.5 * 4.68;
    let cost =
        w.cycle_time * cycle_increase + w.floor * floor_lost + w.measure * 1.0 + w.zone_volume_time * volume_time;
    let mut expected = -k.alpha_po * (new.po_sum - base.po_sum) / base.po_sum
        - (new.r_sum as f64 - base.r_sum as f64) / (5.0 * spec.baseline_r_entries as f64)
        - k.cost * cost;
    if step.success {
        expected += k.success_bonus;
    }
    assert!((step.reward - expected).abs() < 1e-9, "reward {} vs {expected} by hand", step.reward);
    // The reward's cycle-time part is the one `verify` reports for these measures.
    let report = riskrl::report::Report::with_measures(
        &spec.cell,
        scene,
        &spec.model,
        env.measures(),
        env.applied(),
        &spec.baseline_applied().assessment,
    );
    assert!((report.summary.cycle_time_increase - cycle_increase).abs() < 1e-12);
    assert!((report.summary.cycle_time - ct).abs() < 1e-12);
}

/// Resident memory of the process, bytes (Linux `/proc/self/statm`).
fn resident_bytes() -> u64 {
    let statm = std::fs::read_to_string("/proc/self/statm").unwrap();
    let pages: u64 = statm.split_whitespace().nth(1).unwrap().parse().unwrap();
    pages * 4096
}

/// The memory one environment keeps once its caches of frame results, floor states
/// and stopping footprints have filled (1000 random steps), for `train`'s memory
/// budget (ENV_BASE_BYTES and ENV_BYTES_PER_CELL in crates/riskrl-train/src/train.rs). Run one
/// resolution per process: freed memory is reused and would hide the next one's.
/// `RISKRL_GRID=64 cargo test --release --test env -- --ignored --nocapture environment_memory`
#[test]
#[ignore = "a measurement, for the training memory budget"]
fn environment_memory_once_its_caches_are_full() {
    let grid = std::env::var("RISKRL_GRID").map_or(32, |g| g.parse().unwrap());
    let config = EnvConfig { frames: 16, rows: grid, cols: grid, surface_points: 200 };
    let spec = spec("workspace-sharing", config);
    let count = 16;
    let before = resident_bytes();
    let mut v = VecEnv::new(spec.clone(), count);
    let mut rng = SplitMix64::new(5);
    let mut out =
        vec![Step { reward: 0.0, terminated: false, truncated: false, success: false, rejected: false }; count];
    for _ in 0..1000 {
        let actions: Vec<Action> = v.envs.iter().map(|e| random_action(e, &mut rng)).collect();
        v.step(&actions, &mut out);
    }
    let per_env = resident_bytes().saturating_sub(before) as f64 / count as f64;
    println!("{config:?}: {:.1} MB per environment", per_env / 1e6);
}
