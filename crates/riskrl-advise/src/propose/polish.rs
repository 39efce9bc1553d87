//! Polish: local moves on an accepted set of measures, each kept only when the set
//! stays accepted (the judge's refined check included) and the user's cost drops.
//! Every proposer's answer goes through it, so that no proposal is left at a cost a
//! few small changes would lower.
//!
//! The moves, tried from large to small steps (a share of the zone's own size, of the
//! grid's extent or of the cycle): leave a measure out; move each face of a TCP zone
//! in or out; shorten or lengthen an activation window at either end (a zone active
//! all cycle gets a window); move each point of a fence or light curtain, or the whole
//! barrier, along x and y; split a zone in space or in time, leaving a gap between the
//! halves. The first move that lowers the cost is kept and the moves are made again
//! from the new set; when no move at a step lowers it, the step halves. Deterministic:
//! the same set and judge give the same result, the deadline aside.

use std::time::Instant;

use serde::Serialize;

use super::candidate::cheaper_first;
use riskrl_core::cost::Cost;
use riskrl_core::geometry::{FloorPoint, FloorRect};
use riskrl_core::measures::{DetectionBarrier, Measure, PhysicalBarrier, TcpZone, ZONE_MAX_HEIGHT_M};

/// Decides whether a set of measures is accepted and what it costs.
pub trait Judge {
    /// The set as it would be written (rounded, clamped); polish judges and keeps
    /// this form, so that what it returns is what gets verified.
    fn normalize(&self, measures: Vec<Measure>) -> Vec<Measure>;
    /// The cost of `measures` when they are accepted, else `None`.
    fn judge(&mut self, measures: &[Measure]) -> Option<Cost>;
}

/// Where moves may take a measure: the grid, the zone height, the cycle.
#[derive(Debug, Clone, Copy)]
pub struct Bounds {
    pub floor: FloorRect,
    pub cycle_s: [f64; 2],
    /// Most TCP zones the safety controller takes.
    pub max_zones: usize,
    /// Smallest length step, m: the safety controller's position tolerance, as no
    /// finer move changes what it can tell apart (at least [`MIN_LENGTH_STEP_M`]).
    pub length_step_m: f64,
}

/// Steps of the moves, as shares of what each move scales with; each tried until no
/// move at it lowers the cost.
const SCALES: [f64; 7] = [0.4, 0.2, 0.1, 0.05, 0.025, 0.0125, 0.006];
/// Smallest length step, m, and time step, s: below what rounding to the file's
/// 1 mm and 1 ms keeps apart.
const MIN_LENGTH_STEP_M: f64 = 0.005;
const MIN_TIME_STEP_S: f64 = 0.005;

/// What polish did.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct PolishStats {
    /// Sets judged.
    pub evaluations: usize,
    /// Moves kept.
    pub kept: usize,
    pub wall_s: f64,
    pub start_cost: f64,
    pub end_cost: f64,
    /// Polish stopped at the deadline or the evaluation limit, not at the smallest step.
    pub cut_short: bool,
}

/// The polished set, and every set it passed through (start first, each cheaper
/// than the one before it), for a caller whose finer check rejects the last.
pub struct Polished {
    pub measures: Vec<Measure>,
    pub cost: Cost,
    pub history: Vec<(Vec<Measure>, Cost)>,
    pub stats: PolishStats,
}

/// Polishes `start` (accepted by `judge` at `cost`) until no move lowers the cost, the
/// `deadline` passes or `max_evaluations` sets have been judged.
pub fn polish(
    start: Vec<Measure>,
    cost: Cost,
    judge: &mut dyn Judge,
    bounds: &Bounds,
    deadline: Instant,
    max_evaluations: usize,
) -> Polished {
    let began = Instant::now();
    let mut stats = PolishStats { start_cost: cost.total, end_cost: cost.total, ..Default::default() };
    let mut current = (start, cost);
    let mut history = vec![current.clone()];
    'scales: for scale in SCALES {
        loop {
            let mut improved = false;
            for trial in moves(&current.0, scale, bounds) {
                if Instant::now() >= deadline || stats.evaluations >= max_evaluations {
                    stats.cut_short = true;
                    break 'scales;
                }
                let trial = judge.normalize(trial);
                if trial == current.0 {
                    continue;
                }
                stats.evaluations += 1;
                if let Some(c) = judge.judge(&trial)
                    && cheaper_first(&c, &current.1).is_lt()
                {
                    current = (trial, c);
                    history.push(current.clone());
                    stats.kept += 1;
                    improved = true;
                    break;
                }
            }
            if !improved {
                break;
            }
        }
    }
    stats.end_cost = current.1.total;
    stats.wall_s = began.elapsed().as_secs_f64();
    Polished { measures: current.0, cost: current.1, history, stats }
}

/// Margin a grown zone gets on every side per unit of growth, m, and its window at
/// each end, as a share of the cycle: about the controller's position tolerance
/// (40 mm generic) and a frame interval of a cell's own sampling.
pub const GROW_M: f64 = 0.05;
pub const GROW_CYCLE_SHARE: f64 = 0.02;

/// `measures` with every TCP zone grown by `growth` units: each face out by
/// `growth` × [`GROW_M`] (within the grid and the zone height), its window wider by
/// `growth` × [`GROW_CYCLE_SHARE`] of the cycle at each end (within the cycle).
/// Barriers are kept. A proposer's answer that the cell's own resolution refuses
/// because it is a little too tight (what a policy that imitates polished answers
/// proposes: the answers lie on the edge of what holds) is grown until it holds,
/// and polish takes it from there.
pub fn grown(measures: &[Measure], growth: f64, bounds: &Bounds) -> Vec<Measure> {
    let d = growth * GROW_M;
    let dt = growth * GROW_CYCLE_SHARE * (bounds.cycle_s[1] - bounds.cycle_s[0]);
    let f = &bounds.floor;
    measures
        .iter()
        .map(|m| match m {
            Measure::TcpZone(z) => Measure::TcpZone(TcpZone {
                min_m: [(z.min_m[0] - d).max(f.min[0]), (z.min_m[1] - d).max(f.min[1]), (z.min_m[2] - d).max(0.0)],
                max_m: [
                    (z.max_m[0] + d).min(f.max[0]),
                    (z.max_m[1] + d).min(f.max[1]),
                    (z.max_m[2] + d).min(ZONE_MAX_HEIGHT_M),
                ],
                active_s: z.active_s.map(|[a, b]| [(a - dt).max(bounds.cycle_s[0]), (b + dt).min(bounds.cycle_s[1])]),
                speed_limit_mps: z.speed_limit_mps,
            }),
            other => other.clone(),
        })
        .collect()
}

/// `measures` with every fence and light curtain grown by `growth` units: each of its
/// points `growth` × [`GROW_M`] farther from the mean of its points (within the grid),
/// so that a curtain is longer and a fence round something stands farther off it;
/// zones are kept. A fence that the cell's own resolution refuses because it stands a
/// little too close to what it keeps people from (a polished answer's fence lies on the
/// edge of a head's reach) is grown the same way as a zone.
pub fn barriers_grown(measures: &[Measure], growth: f64, bounds: &Bounds) -> Vec<Measure> {
    let d = growth * GROW_M;
    let f = &bounds.floor;
    let away = |points: &[FloorPoint]| -> Vec<FloorPoint> {
        let n = points.len() as f64;
        let c = [points.iter().map(|p| p[0]).sum::<f64>() / n, points.iter().map(|p| p[1]).sum::<f64>() / n];
        points
            .iter()
            .map(|p| {
                let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
                let r = dx.hypot(dy);
                if r == 0.0 {
                    return *p;
                }
                [(p[0] + d * dx / r).clamp(f.min[0], f.max[0]), (p[1] + d * dy / r).clamp(f.min[1], f.max[1])]
            })
            .collect()
    };
    measures
        .iter()
        .map(|m| match m {
            Measure::PhysicalBarrier(b) => Measure::PhysicalBarrier(PhysicalBarrier { points: away(&b.points) }),
            Measure::DetectionBarrier(b) => {
                Measure::DetectionBarrier(DetectionBarrier { points: away(&b.points), active_s: b.active_s })
            }
            other => other.clone(),
        })
        .collect()
}

/// Every move of `measures` at `scale`, in the order they are tried: leaving out
/// first (the largest saving), then per measure the shrinking moves before the rest.
pub fn moves(measures: &[Measure], scale: f64, bounds: &Bounds) -> Vec<Vec<Measure>> {
    let mut out = Vec::new();
    for i in 0..measures.len() {
        let mut without = measures.to_vec();
        without.remove(i);
        out.push(without);
    }
    let zones = measures.iter().filter(|m| matches!(m, Measure::TcpZone(_))).count();
    for (i, m) in measures.iter().enumerate() {
        let replace = |with: Vec<Measure>| {
            let mut set = measures[..i].to_vec();
            set.extend(with);
            set.extend_from_slice(&measures[i + 1..]);
            set
        };
        match m {
            Measure::TcpZone(z) => {
                for moved in zone_moves(z, scale, bounds) {
                    out.push(replace(vec![Measure::TcpZone(moved)]));
                }
                if zones < bounds.max_zones {
                    for (a, b) in zone_splits(z, scale, bounds) {
                        out.push(replace(vec![Measure::TcpZone(a), Measure::TcpZone(b)]));
                    }
                }
            }
            Measure::PhysicalBarrier(b) => {
                for points in polyline_moves(&b.points, scale, bounds) {
                    out.push(replace(vec![Measure::PhysicalBarrier(PhysicalBarrier { points })]));
                }
            }
            Measure::DetectionBarrier(b) => {
                for active_s in window_moves(b.active_s, scale, bounds) {
                    out.push(replace(vec![Measure::DetectionBarrier(DetectionBarrier {
                        points: b.points.clone(),
                        active_s,
                    })]));
                }
                for points in polyline_moves(&b.points, scale, bounds) {
                    out.push(replace(vec![Measure::DetectionBarrier(DetectionBarrier {
                        points,
                        active_s: b.active_s,
                    })]));
                }
            }
        }
    }
    out
}

/// A move's length: `share` of what it scales with, at least `min_m` and
/// [`MIN_LENGTH_STEP_M`].
fn length_step(share: f64, min_m: f64) -> f64 {
    share.max(min_m).max(MIN_LENGTH_STEP_M)
}

fn cycle_length(bounds: &Bounds) -> f64 {
    bounds.cycle_s[1] - bounds.cycle_s[0]
}

/// Each face moved in (first) and out by `scale` of the zone's extent on its axis;
/// then the window's ends in and out (a zone active all cycle gets a window).
fn zone_moves(z: &TcpZone, scale: f64, bounds: &Bounds) -> Vec<TcpZone> {
    let lo = [bounds.floor.min[0], bounds.floor.min[1], 0.0];
    let hi = [bounds.floor.max[0], bounds.floor.max[1], ZONE_MAX_HEIGHT_M];
    let mut out = Vec::new();
    for outward in [false, true] {
        for axis in 0..3 {
            let step = length_step(scale * (z.max_m[axis] - z.min_m[axis]), bounds.length_step_m);
            let mut a = *z;
            a.min_m[axis] = if outward { (z.min_m[axis] - step).max(lo[axis]) } else { z.min_m[axis] + step };
            let mut b = *z;
            b.max_m[axis] = if outward { (z.max_m[axis] + step).min(hi[axis]) } else { z.max_m[axis] - step };
            for moved in [a, b] {
                if moved.min_m[axis] < moved.max_m[axis] && moved != *z {
                    out.push(moved);
                }
            }
        }
    }
    let window = z.active_s.unwrap_or(bounds.cycle_s);
    for active_s in window_moves(window, scale, bounds) {
        out.push(TcpZone { active_s: Some(active_s), ..*z });
    }
    out
}

/// The window's ends moved in (first) and out by `scale` of the cycle, within it.
fn window_moves(w: [f64; 2], scale: f64, bounds: &Bounds) -> Vec<[f64; 2]> {
    let step = (scale * cycle_length(bounds)).max(MIN_TIME_STEP_S);
    let [c0, c1] = bounds.cycle_s;
    [[w[0] + step, w[1]], [w[0], w[1] - step], [(w[0] - step).max(c0), w[1]], [w[0], (w[1] + step).min(c1)]]
        .into_iter()
        .filter(|m| m[0] < m[1] && *m != w)
        .collect()
}

/// The zone cut in two across its longest floor axis and across its window, with a
/// gap of `scale` of that extent between the halves: where the robot passes the
/// middle without a hazard, the gap is speed it keeps.
fn zone_splits(z: &TcpZone, scale: f64, bounds: &Bounds) -> Vec<(TcpZone, TcpZone)> {
    let mut out = Vec::new();
    let axis = if z.max_m[0] - z.min_m[0] >= z.max_m[1] - z.min_m[1] { 0 } else { 1 };
    let (a0, a1) = (z.min_m[axis], z.max_m[axis]);
    let (mid, gap) = ((a0 + a1) / 2.0, length_step(scale * (a1 - a0), bounds.length_step_m) / 2.0);
    if mid - gap > a0 && mid + gap < a1 {
        let (mut left, mut right) = (*z, *z);
        left.max_m[axis] = mid - gap;
        right.min_m[axis] = mid + gap;
        out.push((left, right));
    }
    let [w0, w1] = z.active_s.unwrap_or(bounds.cycle_s);
    let (mid, gap) = ((w0 + w1) / 2.0, (scale * (w1 - w0)).max(MIN_TIME_STEP_S) / 2.0);
    if mid - gap > w0 && mid + gap < w1 {
        out.push((
            TcpZone { active_s: Some([w0, mid - gap]), ..*z },
            TcpZone { active_s: Some([mid + gap, w1]), ..*z },
        ));
    }
    out
}

/// Each point moved along x and y, then the whole polyline, by `scale` of the grid's
/// extent, within the grid.
fn polyline_moves(points: &[FloorPoint], scale: f64, bounds: &Bounds) -> Vec<Vec<FloorPoint>> {
    let f = &bounds.floor;
    let steps = [length_step(scale * (f.max[0] - f.min[0]), 0.0), length_step(scale * (f.max[1] - f.min[1]), 0.0)];
    let clamp = |p: FloorPoint| [p[0].clamp(f.min[0], f.max[0]), p[1].clamp(f.min[1], f.max[1])];
    let shifts = [[-1.0, 0.0], [1.0, 0.0], [0.0, -1.0], [0.0, 1.0]];
    let mut out = Vec::new();
    for k in 0..points.len() {
        for d in shifts {
            let mut moved = points.to_vec();
            moved[k] = clamp([points[k][0] + d[0] * steps[0], points[k][1] + d[1] * steps[1]]);
            if moved[k] != points[k] {
                out.push(moved);
            }
        }
    }
    for d in shifts {
        let moved: Vec<FloorPoint> =
            points.iter().map(|p| clamp([p[0] + d[0] * steps[0], p[1] + d[1] * steps[1]])).collect();
        if moved != points {
            out.push(moved);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use riskrl_core::cell::CostWeights;

    fn bounds() -> Bounds {
        Bounds {
            floor: FloorRect { min: [0.0, 0.0], max: [2.0, 2.0] },
            cycle_s: [0.0, 10.0],
            max_zones: 2,
            length_step_m: 0.005,
        }
    }

    fn zone(min_m: [f64; 3], max_m: [f64; 3], active_s: Option<[f64; 2]>) -> Measure {
        Measure::TcpZone(TcpZone { min_m, max_m, active_s, speed_limit_mps: None })
    }

    /// Growth by 2 units: 0.1 m out on every face, 0.4 s (2 × 2 % of the 10 s cycle)
    /// at each end of the window, clamped to the 2 × 2 m grid, the floor and the
    /// cycle; a zone active all cycle stays so; a fence is kept as it is.
    #[test]
    fn a_grown_zone_gains_its_margin_within_the_bounds() {
        let fence = Measure::PhysicalBarrier(PhysicalBarrier { points: vec![[0.0, 1.0], [1.0, 1.0]] });
        let set = vec![
            zone([0.05, 0.8, 0.05], [0.5, 1.95, 2.45], Some([0.2, 6.0])),
            zone([1.0, 1.0, 1.0], [1.2, 1.2, 1.2], None),
            fence.clone(),
        ];
        let g = grown(&set, 2.0, &bounds());
        let close = |a: [f64; 3], b: [f64; 3]| (0..3).all(|k| (a[k] - b[k]).abs() < 1e-12);
        match (&g[0], &g[1]) {
            (Measure::TcpZone(a), Measure::TcpZone(b)) => {
                assert!(close(a.min_m, [0.0, 0.7, 0.0]) && close(a.max_m, [0.6, 2.0, 2.5]), "{a:?}");
                let w = a.active_s.unwrap();
                assert!(w[0].abs() < 1e-12 && (w[1] - 6.4).abs() < 1e-12, "{w:?}");
                assert!(close(b.min_m, [0.9, 0.9, 0.9]) && close(b.max_m, [1.3, 1.3, 1.3]) && b.active_s.is_none());
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(g[2], fence);
    }

    /// Barriers grown by 2 units (0.1 m): a curtain from (0.5, 1) to (1.5, 1) is 0.1 m
    /// longer at each end, its window kept; a U-shaped fence's corners (mean (1, 1))
    /// each move 0.1 m along their diagonal, the one at the grid's edge clamped there;
    /// a zone is kept as it is.
    #[test]
    fn a_grown_barrier_stands_farther_off_its_centre_within_the_grid() {
        let curtain =
            Measure::DetectionBarrier(DetectionBarrier { points: vec![[0.5, 1.0], [1.5, 1.0]], active_s: [1.0, 2.0] });
        let fence =
            Measure::PhysicalBarrier(PhysicalBarrier { points: vec![[0.5, 0.5], [0.5, 1.5], [1.5, 1.5], [1.5, 0.5]] });
        let edge = Measure::PhysicalBarrier(PhysicalBarrier { points: vec![[0.0, 1.0], [1.0, 1.0]] });
        let z = zone([1.0, 1.0, 1.0], [1.2, 1.2, 1.2], None);
        let g = barriers_grown(&[curtain, fence, edge, z.clone()], 2.0, &bounds());
        let near = |a: &[[f64; 2]], b: &[[f64; 2]]| {
            a.len() == b.len()
                && a.iter().zip(b).all(|(p, q)| (p[0] - q[0]).abs() < 1e-12 && (p[1] - q[1]).abs() < 1e-12)
        };
        let s = 0.1 / 2f64.sqrt();
        match (&g[0], &g[1], &g[2]) {
            (Measure::DetectionBarrier(c), Measure::PhysicalBarrier(f), Measure::PhysicalBarrier(e)) => {
                assert!(near(&c.points, &[[0.4, 1.0], [1.6, 1.0]]) && c.active_s == [1.0, 2.0], "{c:?}");
                let corners = [[0.5 - s, 0.5 - s], [0.5 - s, 1.5 + s], [1.5 + s, 1.5 + s], [1.5 + s, 0.5 - s]];
                assert!(near(&f.points, &corners), "{f:?}");
                assert!(near(&e.points, &[[0.0, 1.0], [1.1, 1.0]]), "{e:?}");
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(g[3], z);
    }

    /// A judge of a made-up cell: a zone is accepted while it covers the box
    /// [0.8, 1.2]² × [0.5, 1.0] during [4, 6] s; the cost is the zones' volume × time
    /// (m³·s) with 0.01 per measure. The cheapest accepted set is that box alone.
    struct BoxJudge {
        judged: usize,
    }

    impl Judge for BoxJudge {
        fn normalize(&self, measures: Vec<Measure>) -> Vec<Measure> {
            measures
        }
        fn judge(&mut self, measures: &[Measure]) -> Option<Cost> {
            self.judged += 1;
            let covers = measures.iter().any(|m| match m {
                Measure::TcpZone(z) => {
                    let w = z.active_s.unwrap_or([0.0, 10.0]);
                    z.min_m[0] <= 0.8
                        && z.min_m[1] <= 0.8
                        && z.min_m[2] <= 0.5
                        && z.max_m[0] >= 1.2
                        && z.max_m[1] >= 1.2
                        && z.max_m[2] >= 1.0
                        && w[0] <= 4.0
                        && w[1] >= 6.0
                }
                _ => false,
            });
            let volume_time: f64 = measures
                .iter()
                .map(|m| match m {
                    Measure::TcpZone(z) => {
                        let w = z.active_s.unwrap_or([0.0, 10.0]);
                        z.volume_m3() * (w[1] - w[0])
                    }
                    _ => 0.0,
                })
                .sum();
            covers.then(|| Cost::new(&CostWeights::default(), 0.0, 0.0, measures.len(), volume_time * 1e4))
        }
    }

    #[test]
    fn polish_never_returns_a_costlier_set_and_each_kept_set_is_cheaper() {
        let start = vec![
            zone([0.0, 0.0, 0.0], [2.0, 2.0, 2.5], None),
            Measure::PhysicalBarrier(PhysicalBarrier { points: vec![[0.1, 1.9], [1.9, 1.9]] }),
        ];
        let mut judge = BoxJudge { judged: 0 };
        let cost = judge.judge(&start).unwrap();
        let deadline = Instant::now() + std::time::Duration::from_secs(30);
        let p = polish(start, cost, &mut judge, &bounds(), deadline, 20_000);
        assert!(p.cost.total <= cost.total);
        assert!(p.history.windows(2).all(|w| w[1].1.total < w[0].1.total));
        assert_eq!(p.history.last().map(|h| &h.0), Some(&p.measures));
        // The fence does nothing for the judge: it is left out, and the zone closes in
        // on the box (within the smallest steps) and its window on [4, 6] s.
        assert_eq!(p.measures.len(), 1, "{:?}", p.measures);
        let Measure::TcpZone(z) = &p.measures[0] else { panic!("a zone is left") };
        let w = z.active_s.expect("a window");
        assert!(z.min_m[0] > 0.7 && z.max_m[0] < 1.3 && z.min_m[2] > 0.4 && z.max_m[2] < 1.1, "{z:?}");
        assert!(w[0] > 3.8 && w[1] < 6.2, "{w:?}");
        assert_eq!(p.stats.evaluations + 1, judge.judged);
    }

    /// The box judge, except that without the fence the zone must slow more: the
    /// cell stays accepted without the fence, but it costs more.
    struct FencePaysJudge(BoxJudge);

    impl Judge for FencePaysJudge {
        fn normalize(&self, measures: Vec<Measure>) -> Vec<Measure> {
            measures
        }
        fn judge(&mut self, measures: &[Measure]) -> Option<Cost> {
            let c = self.0.judge(measures)?;
            let fence = measures.iter().any(|m| matches!(m, Measure::PhysicalBarrier(_)));
            let w = CostWeights::default();
            Some(if fence { c } else { Cost::new(&w, 0.5, 0.0, c.measures, c.zone_volume_time_m3s) })
        }
    }

    #[test]
    fn a_measure_the_cell_is_accepted_without_stays_when_leaving_it_out_costs_more() {
        let start = vec![
            zone([0.7, 0.7, 0.4], [1.3, 1.3, 1.1], Some([3.9, 6.1])),
            Measure::PhysicalBarrier(PhysicalBarrier { points: vec![[0.1, 1.9], [1.9, 1.9]] }),
        ];
        let mut judge = FencePaysJudge(BoxJudge { judged: 0 });
        assert!(judge.judge(&start[..1]).is_some(), "accepted without the fence");
        let cost = judge.judge(&start).unwrap();
        let p = polish(start, cost, &mut judge, &bounds(), Instant::now() + std::time::Duration::from_secs(30), 5_000);
        assert!(p.measures.iter().any(|m| matches!(m, Measure::PhysicalBarrier(_))), "{:?}", p.measures);
        assert!(p.cost.total <= cost.total);
    }

    #[test]
    fn polish_stops_at_the_evaluation_limit_and_keeps_an_accepted_set() {
        let start = vec![zone([0.0, 0.0, 0.0], [2.0, 2.0, 2.5], None)];
        let mut judge = BoxJudge { judged: 0 };
        let cost = judge.judge(&start).unwrap();
        let p = polish(start, cost, &mut judge, &bounds(), Instant::now() + std::time::Duration::from_secs(30), 5);
        assert!(p.stats.cut_short);
        assert_eq!(p.stats.evaluations, 5);
        assert!(judge.judge(&p.measures).is_some());
    }

    #[test]
    fn moves_stay_in_the_cell_and_splits_respect_the_zone_limit() {
        let b = bounds();
        let set = vec![zone([0.0, 0.0, 0.0], [2.0, 2.0, 2.5], None)];
        for scale in SCALES {
            for m in moves(&set, scale, &b) {
                for z in m.iter().filter_map(|m| if let Measure::TcpZone(z) = m { Some(z) } else { None }) {
                    assert!(z.min_m[0] >= 0.0 && z.max_m[0] <= 2.0 && z.min_m[2] >= 0.0 && z.max_m[2] <= 2.5);
                    assert!((0..3).all(|k| z.min_m[k] < z.max_m[k]));
                    if let Some(w) = z.active_s {
                        assert!(w[0] >= 0.0 && w[1] <= 10.0 && w[0] < w[1]);
                    }
                }
            }
        }
        let two = vec![set[0].clone(), zone([0.5, 0.5, 0.5], [1.0, 1.0, 1.0], None)];
        assert!(moves(&two, 0.1, &b).iter().all(|m| m.len() <= 2), "no split past max_zones");
    }
}
