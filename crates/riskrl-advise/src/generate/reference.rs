//! The planted reference of a generated cell: the measures its family was built to
//! need, constructed from what the generator knows (where it put the aisle, the
//! station, the door, the hand-over), not found by a search; and where a light
//! curtain must stand to be effective (docs/generate.md, "The planted reference").

use nalgebra::Isometry3;

use super::families::{HAND_OVER_AREA, Planted, WALKWAY_AREA};
use super::layout::{Axis, Side};
use riskrl_core::body::BodyRegion;
use riskrl_core::cell::Cell;
use riskrl_core::kinematics::link_poses;
use riskrl_core::limits::iso13855_min_distance;
use riskrl_core::loaded::LoadedCell;
use riskrl_core::measures::{DetectionBarrier, Measure, PhysicalBarrier, TcpZone, ZONE_MAX_HEIGHT_M};
use riskrl_core::report::Report;
use riskrl_core::scene::Scene;

/// The reference measures and why each is there.
pub(super) struct Reference {
    pub measures: Vec<Measure>,
    pub why: Vec<String>,
    /// A fence or a light curtain is among them.
    pub separation: bool,
}

/// How far a zone's box reaches beyond the TCP's path, m.
const ZONE_MARGIN_M: f64 = 0.02;

/// How far out on `side` (from the robot's axis, m) a straight light curtain across
/// the grid must stand to be effective at every frame of `frames`, by the rule of
/// docs/risk-model.md §10.3: at least the ISO 13855 distance S for the cell's curtain
/// data and the longest stop time of the frame and its neighbours, from their
/// stopping footprints (cell centres less half a cell diagonal).
pub(super) fn curtain_out_m(cell: &Cell, scene: &Scene, side: Side, frames: &[usize]) -> f64 {
    let db = &cell.file.measures.detection_barrier;
    let half_diagonal = scene.grid.cell_m * std::f64::consts::SQRT_2 / 2.0;
    let extent: Vec<f64> = scene
        .sro()
        .iter()
        .map(|sro| sro.iter_set().map(|(ix, iy)| side.out(scene.grid.center(ix, iy))).fold(f64::NEG_INFINITY, f64::max))
        .collect();
    frames
        .iter()
        .map(|&t| {
            let judged = || std::iter::once(t).chain(scene.neighbour_frames(t));
            let stop_s = judged().map(|u| scene.stop_time_s[u]).fold(0.0, f64::max);
            let s =
                iso13855_min_distance(db.response_time_s + db.switching_time_s + stop_s, db.resolution_m, db.iso13855)
                    .map(|d| d.min_distance_m)
                    .unwrap_or(f64::INFINITY);
            judged().map(|u| extent[u]).fold(f64::NEG_INFINITY, f64::max) + half_diagonal + s
        })
        .fold(f64::NEG_INFINITY, f64::max)
}

/// The reference of a cell whose family planted `planted`, on the cell as loaded at
/// its own sampling.
///
/// # Errors
/// The cell is not what its family meant it to be (the robot comes near the station
/// outside the hand-over, ...): it is drawn again.
pub(super) fn build(planted: &Planted, own: &LoadedCell) -> Result<Reference, String> {
    let (cell, scene, baseline) = (&own.cell, &own.scene, &own.baseline_report());
    let (t0, t_end) = (scene.path.start_s(), scene.path.start_s() + scene.path.duration_s());
    let times = &cell.waypoints.times_s;
    let g = cell.grid.rect();
    match planted {
        Planted::AisleCurtain { side, line_m } => {
            let points = match side.axis {
                Axis::X => vec![[*line_m, g.min[1]], [*line_m, g.max[1]]],
                Axis::Y => vec![[g.min[0], *line_m], [g.max[0], *line_m]],
            };
            Ok(Reference {
                measures: vec![Measure::DetectionBarrier(DetectionBarrier { points, active_s: [t0, t_end] })],
                why: vec![format!(
                    "A light curtain across the floor from edge to edge of the grid at {} = {} m, active all cycle, \
                     between the robot and the aisle: from the aisle a third party can reach the gripper where it \
                     picks; the curtain stands the ISO 13855 distance from the stopping robot at every frame.",
                    axis_name(side.axis),
                    riskrl_core::text::fixed(*line_m, 3)
                )],
                separation: true,
            })
        }
        Planted::DoorCurtain { door, park_row } => {
            let until = (times[*park_row] + scene.frame_dt_s).min(t_end);
            let window = [t0, ceil_ms(until).min(t_end)];
            Ok(Reference {
                measures: vec![Measure::DetectionBarrier(DetectionBarrier { points: door.to_vec(), active_s: window })],
                why: vec![format!(
                    "A light curtain across the door of the guard walls, active from {} s until the robot has \
                     parked ({} s); it is muted while the robot waits for the operator to load, when nothing moves.",
                    riskrl_core::text::fixed(window[0], 3),
                    riskrl_core::text::fixed(window[1], 3)
                )],
                separation: true,
            })
        }
        Planted::HandOverZone { place_row } => {
            let (zone, why) = hand_over_zone(cell, scene, baseline, times[*place_row])?;
            Ok(Reference { measures: vec![Measure::TcpZone(zone)], why: vec![why], separation: false })
        }
        Planted::ShelfFence { fence, place_row } => shelf_fence(own, baseline, fence, times[*place_row]),
        Planted::TableZones { place, pick } => {
            let zone = |(from, to): (usize, usize)| tcp_box(cell, path_tcp(scene, times[from], times[to]), None);
            let place_zone = zone(*place);
            let mut measures = vec![Measure::TcpZone(place_zone)];
            let mut why = vec![format!(
                "A TCP speed zone just over the spot of the shared table where the gripper sets the part down \
                 (up to {} m), whenever the TCP is in it: it slows the descent, the release and the retract, where \
                 the operator's hand can be clamped against the table (contact limiting).",
                riskrl_core::text::fixed(place_zone.max_m[2], 3)
            )];
            if let Some(pick) = pick {
                let pick_zone = zone(*pick);
                measures.push(Measure::TcpZone(pick_zone));
                why.push(format!(
                    "A TCP speed zone just over the tray (up to {} m), whenever the TCP is in it: the tray too is \
                     within the operator's reach, and the gripper's descent to it can clamp a hand.",
                    riskrl_core::text::fixed(pick_zone.max_m[2], 3)
                ));
            }
            Ok(Reference { measures, why, separation: false })
        }
    }
}

/// The TCP zone round the hand-over at `place_s`, active only then, and why it is
/// there, from the unacceptable hazards of `report` (all at the station).
fn hand_over_zone(cell: &Cell, scene: &Scene, report: &Report, place_s: f64) -> Result<(TcpZone, String), String> {
    let (t0, t_end) = (scene.path.start_s(), scene.path.start_s() + scene.path.duration_s());
    let frames = hand_over_frames(scene, report, place_s)?;
    let (first, last) = (frames[0], frames[frames.len() - 1]);
    // Switched on early enough for its limits to be in force from the first
    // frame's interval on, to the end of the last one's.
    let on = scene.interval_s[first][0] - cell.controller.switch_transition_s;
    let window = [floor_ms(on).max(t0), ceil_ms(scene.interval_s[last][1]).min(t_end)];
    let zone = tcp_box(cell, track_corners(scene, &frames), Some(window));
    let why = format!(
        "A TCP speed zone round the robot's motion while it sets the part down within the operator's \
         reach at the station ({}–{} s), active only then: there the operator's hand can be clamped \
         between the gripper and the table.",
        riskrl_core::text::fixed(window[0], 3),
        riskrl_core::text::fixed(window[1], 3)
    );
    Ok((zone, why))
}

/// The high shelf's reference: the fence along `fence`, then a zone round the TCP's
/// path wherever hazards in the walkway are left (a hand over the fence), then a zone
/// round the hand-over at `place_s` where hazards at the station are left.
///
/// # Errors
/// No head contact in the walkway is unacceptable without measures (the cell would
/// not be one that needs separation), or what is left after the fence is not what the
/// zones are for.
fn shelf_fence(own: &LoadedCell, baseline: &Report, fence: &[[f64; 2]], place_s: f64) -> Result<Reference, String> {
    let (cell, scene) = (&own.cell, &own.scene);
    let acceptable = baseline.summary.acceptable_level;
    let head = |r: &Report| {
        r.hazards.iter().any(|h| {
            h.area == WALKWAY_AREA && matches!(h.region, BodyRegion::Skull | BodyRegion::Face) && h.risk > acceptable
        })
    };
    if !head(baseline) {
        return Err("no unacceptable head contact in the walkway".into());
    }
    let mut measures = vec![Measure::PhysicalBarrier(PhysicalBarrier { points: fence.to_vec() })];
    let mut why = vec![format!(
        "A fence round the shelf's walkway side, {} m off its face and back beside its ends: from the \
         walkway a passer-by's head is within reach of the gripper at the pick, and no speed makes a head \
         contact acceptable; the strip it closes off is reachable from nowhere.",
        riskrl_core::text::fixed(super::families::SHELF_FENCE_OFF_M, 2)
    )];
    let left = |measures: &[Measure], area: &str| {
        let (_, report) = own.with_measures(measures);
        let here = report.hazards.iter().any(|h| h.area == area && h.risk > acceptable);
        (report, here)
    };
    let (with_fence, walkway_left) = left(&measures, WALKWAY_AREA);
    if walkway_left {
        // Over the frames of the walkway's hazards left and one either side.
        let frames = area_frames(scene, &with_fence, WALKWAY_AREA);
        let zone = tcp_box(cell, track_corners(scene, &frames), None);
        why.push(format!(
            "A TCP speed zone round the gripper's path by the shelf (from {} m up), whenever the TCP is in it: \
             a passer-by's hand reaches over the fence to the gripper there.",
            riskrl_core::text::fixed(zone.min_m[2], 3)
        ));
        measures.push(Measure::TcpZone(zone));
    }
    let (report, station_left) = left(&measures, HAND_OVER_AREA);
    if head(&report) {
        return Err("a head contact in the walkway is left with the fence".into());
    }
    if station_left {
        let (zone, text) = hand_over_zone(cell, scene, &report, place_s)?;
        measures.push(Measure::TcpZone(zone));
        why.push(text);
    }
    Ok(Reference { measures, why, separation: true })
}

fn axis_name(axis: Axis) -> &'static str {
    match axis {
        Axis::X => "x",
        Axis::Y => "y",
    }
}

/// The frames of the hand-over: from the first to the last frame of an unacceptable
/// hazard at the station, round the frame at `place_s`, and one frame either side.
///
/// # Errors
/// The cell is no hand-over: a hazard elsewhere than at the station, none at the
/// place, hazards round the cycle's start, or near the operator for half the cycle.
fn hand_over_frames(scene: &Scene, baseline: &Report, place_s: f64) -> Result<Vec<usize>, String> {
    let n = scene.frames();
    let mut hot = vec![false; n];
    let acceptable = baseline.summary.acceptable_level;
    let runs = baseline.hazards.iter().flat_map(|h| h.runs.iter().map(move |r| (h, r)));
    for (h, run) in runs.filter(|(_, r)| r.risk > acceptable) {
        if h.area != HAND_OVER_AREA {
            return Err(format!("an unacceptable hazard in `{}`, not at the hand-over", h.area));
        }
        let [a, b] = run.frames;
        if b < a {
            return Err("an unacceptable hazard round the cycle's start".into());
        }
        hot[a..=b].iter_mut().for_each(|f| *f = true);
    }
    let first = hot.iter().position(|&f| f).ok_or("no unacceptable hazard at the station")?;
    let last = hot.iter().rposition(|&f| f).unwrap_or(first);
    let place = (0..n)
        .min_by(|&a, &b| (scene.times_s[a] - place_s).abs().total_cmp(&(scene.times_s[b] - place_s).abs()))
        .unwrap_or(0);
    if place < first || place > last {
        return Err("the hazards at the station are not where the part is set down".into());
    }
    if first == 0 || last + 1 >= n {
        return Err("an unacceptable hazard at the cycle's start or end".into());
    }
    if 2 * (last - first + 3) > n {
        return Err("the robot is within the operator's reach for half the cycle or more".into());
    }
    Ok((first - 1..=last + 1).collect())
}

/// The corners of every ball the TCP's track keeps it in over the intervals of
/// `frames`: a zone round them holds each of those frames.
fn track_corners<'a>(scene: &'a Scene, frames: &'a [usize]) -> impl Iterator<Item = nalgebra::Point3<f64>> + 'a {
    frames.iter().flat_map(|&t| {
        scene.track_over(t).iter().flat_map(|p| {
            let r = nalgebra::Vector3::repeat(p.tcp_radius_m);
            [p.tcp_centre - r, p.tcp_centre + r]
        })
    })
}

/// The frames of `report`'s unacceptable hazards in `area`, and one either side,
/// round the cycle.
fn area_frames(scene: &Scene, report: &Report, area: &str) -> Vec<usize> {
    let n = scene.frames();
    let mut hot = vec![false; n];
    let acceptable = report.summary.acceptable_level;
    for h in report.hazards.iter().filter(|h| h.area == area) {
        for run in h.runs.iter().filter(|r| r.risk > acceptable) {
            let [a, b] = run.frames;
            let length = if b >= a { b - a } else { b + n - a };
            for k in 0..=length + 2 {
                hot[(a + k + n - 1) % n] = true;
            }
        }
    }
    (0..n).filter(|&t| hot[t]).collect()
}

/// TCP positions along the programmed path from `from_s` to `to_s`, 1 ms apart.
fn path_tcp(scene: &Scene, from_s: f64, to_s: f64) -> Vec<nalgebra::Point3<f64>> {
    let steps = (((to_s - from_s) / 0.001).ceil() as usize).max(1);
    let mut row = vec![0.0; scene.path.joint_count()];
    let mut all = vec![0.0; scene.robot.joints.len()];
    let mut poses = vec![Isometry3::identity(); scene.robot.links.len()];
    (0..=steps)
        .map(|s| {
            scene.path.sample(from_s + (to_s - from_s) * s as f64 / steps as f64, &mut row);
            scene.joint_map.fill(&scene.robot, &row, &mut all);
            link_poses(&scene.robot, &scene.base, &all, &mut poses);
            scene.tcp.position(&poses)
        })
        .collect()
}

/// The box round `points` with [`ZONE_MARGIN_M`] beyond the safety controller's
/// position tolerance, in whole mm outwards, within the grid and 0 to 2.5 m up, as the
/// controller can take it.
fn tcp_box(
    cell: &Cell,
    points: impl IntoIterator<Item = nalgebra::Point3<f64>>,
    active_s: Option<[f64; 2]>,
) -> TcpZone {
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for p in points {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let g = cell.grid.rect();
    let floor = [g.min[0], g.min[1], 0.0];
    let ceiling = [g.max[0], g.max[1], ZONE_MAX_HEIGHT_M];
    let margin = ZONE_MARGIN_M + cell.controller.position_tolerance_m;
    let min_m = std::array::from_fn(|k| floor_mm(lo[k] - margin).max(floor[k]));
    let max_m = std::array::from_fn(|k| ceil_mm(hi[k] + margin).min(ceiling[k]));
    riskrl_core::controller::fit_zone(
        &TcpZone { min_m, max_m, active_s, speed_limit_mps: None },
        &cell.controller,
        &cell.zone_bounds(),
    )
}

fn floor_mm(v: f64) -> f64 {
    (v * 1e3).floor() / 1e3
}
fn ceil_mm(v: f64) -> f64 {
    (v * 1e3).ceil() / 1e3
}
fn floor_ms(v: f64) -> f64 {
    floor_mm(v)
}
fn ceil_ms(v: f64) -> f64 {
    ceil_mm(v)
}
