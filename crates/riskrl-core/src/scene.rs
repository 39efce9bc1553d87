//! The scene per frame (docs/risk-model.md §9): poses, surface points and their velocities, the
//! TCP, the stopping model and the robot's floor footprints (RO, SRO) next to the
//! components' (WC).

use std::collections::HashSet;

use nalgebra::{Isometry3, Point3, Vector3};
use rayon::prelude::*;

use crate::cell::{Cell, Grid};
use crate::error::InputError;
use crate::frame_bounds::{FrameBounds, frame_bounds};
use crate::grids::{BitGrid, component_footprint};
use crate::kinematics::{JointMap, Tcp, link_poses, pose_from_spec};
use crate::mesh::TriMesh;
use crate::motion_bounds::{Chains, MAX_CHAIN, PathMotion, stretch_cuts};
use crate::rng::SplitMix64;
use crate::robot::{JointKind, Robot};
use crate::slowed_program::SlowedProgram;
use crate::tcp_track::{MAX_TRACK_STRETCHES, TRACK_STEP_M, TRACK_STEP_S, TcpTrack, TrackPiece};
use crate::trajectory::JointPath;

/// Robot points slower than this cannot strike or clamp (docs/risk-model.md §4), m/s.
pub const MIN_HAZARD_SPEED_MPS: f64 = 0.01;

/// No robot point travels this far while stopping unless the stopping data are
/// wrong (a hundred metres is beyond any robot's reach), m.
pub const MAX_STOP_TRAVEL_M: f64 = 100.0;

/// How far the robot's fastest point moves, about, in one stretch of the cuts that
/// every frame interval's bounds are built from ([`crate::frame_bounds`]), m: shorter
/// stretches give tighter bounds at more work.
pub const POINT_STRETCH_M: f64 = 0.01;

/// Longest stretch of those cuts, s ([`stretch_cuts`] says why time matters too).
pub const POINT_STRETCH_S: f64 = 0.01;

/// Most stretches of those cuts: past this they get longer, not the work larger.
pub const MAX_POINT_STRETCHES: usize = 4096;

/// Most samples of the motion between two frames (the sweep for fence hits): beyond
/// this a trajectory moves absurdly fast between frames, and the samples get coarser
/// rather than the work unbounded.
const MAX_INTERVAL_SAMPLES: usize = 2048;

/// Points sampled on the robot surface, each on one link, in that link's frame.
#[derive(Debug, Clone, Default)]
pub struct LinkPoints {
    pub link: Vec<u32>,
    pub local: Vec<Point3<f64>>,
}

impl LinkPoints {
    pub fn len(&self) -> usize {
        self.local.len()
    }
    pub fn is_empty(&self) -> bool {
        self.local.is_empty()
    }
}

/// How one joint brakes in a category 1 stop.
#[derive(Debug, Clone, Copy)]
enum Braking {
    /// From the manufacturer's chart: `time·s` and `angle·s²` with s = |q̇| / at_speed.
    Charted { time_s: f64, angle: f64, at_speed: f64 },
    /// Not charted: the slowest charted time scaled by s = |q̇| / reference speed
    /// (URDF velocity limit), decelerating linearly.
    Uncharted { reference_speed: f64 },
    /// Not a moving joint (fixed, or a mimic that follows its leader).
    None,
}

/// The stopping model of docs/risk-model.md §9.
#[derive(Debug, Clone)]
pub struct StoppingModel {
    pub reaction_time_s: f64,
    braking: Vec<Braking>,
    slowest_charted_time_s: f64,
}

impl StoppingModel {
    fn for_cell(robot: &Robot, cell: &Cell) -> StoppingModel {
        let spec = &cell.file.robot.stopping;
        let slowest = spec.joints.values().map(|j| j.time_s).fold(0.0, f64::max);
        let fastest_chart = spec.joints.values().map(|j| j.at_speed_rad_s).fold(0.0, f64::max);
        let braking = robot
            .joints
            .iter()
            .map(|j| match (j.kind, j.mimic, spec.joints.get(&j.name)) {
                (JointKind::Fixed, _, _) | (_, Some(_), _) => Braking::None,
                (_, None, Some(c)) => {
                    Braking::Charted { time_s: c.time_s, angle: c.angle_rad, at_speed: c.at_speed_rad_s }
                }
                // Without a URDF velocity limit the fastest charted speed is the
                // reference: the joint is then taken to brake like the slowest chart.
                (_, None, None) => Braking::Uncharted { reference_speed: j.velocity_limit.unwrap_or(fastest_chart) },
            })
            .collect();
        StoppingModel { reaction_time_s: spec.reaction_time_s, braking, slowest_charted_time_s: slowest }
    }

    /// Stopped joint values for a stop triggered at `q` moving at `qdot · speed_ratio`
    /// (mimic joints are left for the caller to follow); returns the stop time T_s, s.
    pub fn stop(&self, robot: &Robot, q: &[f64], qdot: &[f64], speed_ratio: f64, stopped: &mut [f64]) -> f64 {
        let mut braking_max_s: f64 = 0.0;
        for (j, b) in self.braking.iter().enumerate() {
            let v = qdot[j] * speed_ratio;
            let (brake_s, travel) = match *b {
                Braking::Charted { time_s, angle, at_speed } => {
                    let s = v.abs() / at_speed;
                    (time_s * s, v.abs() * self.reaction_time_s + angle * s * s)
                }
                Braking::Uncharted { reference_speed } => {
                    let s = v.abs() / reference_speed;
                    let t = self.slowest_charted_time_s * s;
                    (t, v.abs() * (self.reaction_time_s + t / 2.0))
                }
                Braking::None => (0.0, 0.0),
            };
            braking_max_s = braking_max_s.max(brake_s);
            stopped[j] = q[j] + v.signum() * travel;
        }
        crate::kinematics::apply_mimic(robot, stopped);
        self.reaction_time_s + braking_max_s
    }
}

/// Dense points on the robot surface, at most half a grid cell apart, used to
/// rasterize footprints: a closed surface projects onto its whole floor shadow, so
/// marking the cells of dense surface points covers the footprint.
#[derive(Debug, Clone, Default)]
pub struct FootprintCloud {
    pub points: LinkPoints,
    /// Indices of the points that are vertices of the convex hull of their link's
    /// points: a convex function of a point's position (such as the travel bound of
    /// [`Scene::max_point_travel_bound`]) is largest over a link's points at one of
    /// them.
    pub extremes: Vec<usize>,
}

/// Everything per frame that the risk model needs.
pub struct Scene {
    pub robot: Robot,
    pub grid: Grid,
    pub base: Isometry3<f64>,
    pub tcp: Tcp,
    pub joint_map: JointMap,
    pub stopping: StoppingModel,
    pub path: JointPath,
    pub times_s: Vec<f64>,
    /// Time between frames, s.
    pub frame_dt_s: f64,
    /// The frames are a closed cycle (differences wrap round).
    pub cycle: bool,
    /// Values of every URDF joint per frame, `[t * joints + j]`.
    pub q: Vec<f64>,
    /// Joint velocities per frame (the larger one-sided difference), `[t * joints + j]`.
    pub qdot: Vec<f64>,
    /// World pose of every link per frame, `[t * links + l]`.
    pub link_pose: Vec<Isometry3<f64>>,
    pub points: LinkPoints,
    /// Each frame's interval of programmed time, s: from the frame to the next one (an
    /// open path's last frame is its end instant). Every figure below that belongs to a
    /// frame holds over its whole interval.
    pub interval_s: Vec<[f64; 2]>,
    /// The surface points over each frame's interval: boxes, highest speeds, and the
    /// joints' highest speeds ([`FrameBounds`]).
    pub bounds: FrameBounds,
    /// TCP position and velocity at each frame's instant (the larger one-sided
    /// difference), for the drawings, `inspect` and the decision process's observation.
    pub tcp_pos: Vec<Point3<f64>>,
    pub tcp_vel: Vec<Vector3<f64>>,
    /// The TCP's track, which zones and the slowed program are judged on.
    pub track: TcpTrack,
    /// The track pieces sharing time with each frame's interval.
    pub frame_track: Vec<std::ops::Range<usize>>,
    /// The lowest speed of the fastest point whose speed the safety controller limits
    /// (the TCP, and the flange and elbow where its profile says so) over each frame's
    /// interval, m/s: what a held frame's speed ratio is worked out from.
    pub monitored_low_mps: Vec<f64>,
    /// Stop time T_s per frame at full speed (the joints' highest speeds over the
    /// interval), s.
    pub stop_time_s: Vec<f64>,
    pub footprint: FootprintCloud,
    /// Workstation components (WC).
    pub wc: BitGrid,
    /// Robot occupancy per frame (RO).
    pub ro: Vec<BitGrid>,
    /// Stopping robot occupancy per frame (SRO): swept from the pose to the stopped
    /// pose. Computed when first asked for ([`Scene::sro`]): only light curtains, the
    /// decision process's observation and the drawings need it, and the sweeps are
    /// most of a scene's work.
    sro: std::sync::OnceLock<Vec<BitGrid>>,
    /// Height of the lowest robot part over each cell during the motion from frame `t`
    /// to the next frame (both included; the last frame of an open path alone),
    /// `[t * cells + cell]`, m (infinite where the robot never passes over it). Fences
    /// are hit only below their top, and also where the arm passes between two frames.
    /// Computed when a fence is first checked ([`Scene::robot_below`]): sampling the
    /// motion between frames is most of a scene's work, and only fences need it.
    swept_lowest_m: std::sync::OnceLock<Vec<f32>>,
    pub warnings: Vec<String>,
}

impl Scene {
    pub fn frames(&self) -> usize {
        self.times_s.len()
    }
    pub fn joint_count(&self) -> usize {
        self.robot.joints.len()
    }
    pub fn q_at(&self, t: usize) -> &[f64] {
        let n = self.joint_count();
        &self.q[t * n..(t + 1) * n]
    }
    pub fn qdot_at(&self, t: usize) -> &[f64] {
        let n = self.joint_count();
        &self.qdot[t * n..(t + 1) * n]
    }
    pub fn poses_at(&self, t: usize) -> &[Isometry3<f64>] {
        let n = self.robot.links.len();
        &self.link_pose[t * n..(t + 1) * n]
    }

    /// Loads the robot of a cell and builds the scene of its trajectory.
    pub fn build(cell: &Cell) -> Result<Scene, InputError> {
        let robot = Robot::load(cell)?;
        Scene::from_robot(cell, robot)
    }

    /// Builds the scene of `cell` with an already loaded robot.
    pub fn from_robot(cell: &Cell, robot: Robot) -> Result<Scene, InputError> {
        let spec = &cell.file.robot;
        let mut warnings = cell.warnings.clone();
        warnings.extend(robot.warnings.iter().cloned());
        let joint_map = JointMap::for_cell(&robot, cell);
        let path = JointPath::new(&cell.waypoints, cell.file.trajectory.interpolation);
        check_limits(&robot, cell, &joint_map, &path, &mut warnings)?;

        let grid = cell.grid;
        let n_frames = cell.file.trajectory.frames;
        let times_s = path.frame_times(n_frames);
        let cycle = path.cycle;
        let frame_dt_s =
            if cycle { path.duration_s() / n_frames as f64 } else { path.duration_s() / (n_frames - 1) as f64 };
        let nj = robot.joints.len();
        let nl = robot.links.len();

        let mut q = vec![0.0; n_frames * nj];
        let mut row = vec![0.0; path.joint_count()];
        for (t, &time) in times_s.iter().enumerate() {
            path.sample(time, &mut row);
            joint_map.fill(&robot, &row, &mut q[t * nj..(t + 1) * nj]);
        }
        let neighbours = |t: usize| frame_neighbours(t, n_frames, cycle);
        let mut qdot = vec![0.0; n_frames * nj];
        for t in 0..n_frames {
            let (prev, next) = neighbours(t);
            for j in 0..nj {
                let back = prev.map(|p| (q[t * nj + j] - q[p * nj + j]) / frame_dt_s).unwrap_or(0.0);
                let fwd = next.map(|n| (q[n * nj + j] - q[t * nj + j]) / frame_dt_s).unwrap_or(0.0);
                qdot[t * nj + j] = if fwd.abs() > back.abs() { fwd } else { back };
            }
        }

        let base = pose_from_spec(&spec.base);
        let mut link_pose = vec![Isometry3::identity(); n_frames * nl];
        link_pose
            .par_chunks_mut(nl)
            .enumerate()
            .for_each(|(t, out)| link_poses(&robot, &base, &q[t * nj..(t + 1) * nj], out));

        let points = sample_surface(&robot, spec.surface_points, spec.seed);
        if points.is_empty() {
            return Err(InputError::new(
                &cell.path,
                "robot.geometry",
                format!("the robot has no {} geometry to sample surface points on", spec.geometry.name()),
            ));
        }
        let chains = Chains::new(&robot);
        if chains.longest() > MAX_CHAIN {
            return Err(InputError::new(
                &cell.path,
                "robot.urdf",
                format!(
                    "a link lies behind {} moving joints; riskrl takes chains of at most {MAX_CHAIN}",
                    chains.longest()
                ),
            ));
        }
        let interval_s: Vec<[f64; 2]> = (0..n_frames)
            .map(|t| match (t + 1 < n_frames, cycle) {
                (true, _) => [times_s[t], times_s[t + 1]],
                (false, true) => [times_s[t], path.start_s() + path.duration_s()],
                (false, false) => [times_s[t], times_s[t]],
            })
            .collect();
        let tcp_link = robot.link_index(&spec.tcp.link).unwrap_or(robot.root);
        let tcp = Tcp { link: tcp_link, offset_m: Vector3::from(spec.tcp.xyz_m) };
        let monitored = monitored_points(cell, &robot, tcp_link, &mut warnings)?;
        let footprint = footprint_cloud(&robot, grid.cell_m / 2.0, &mut warnings);
        let motion = || PathMotion::new(&robot, &base, &joint_map, &path);
        let probe: Vec<(usize, Point3<f64>)> = footprint
            .extremes
            .iter()
            .map(|&i| (footprint.points.link[i] as usize, footprint.points.local[i]))
            .collect();
        let point_cuts = stretch_cuts(&mut motion(), &probe, POINT_STRETCH_M, POINT_STRETCH_S, MAX_POINT_STRETCHES);
        let tcp_point = (tcp_link, Point3::from(tcp.offset_m));
        let mut track_probe = monitored.clone();
        track_probe.push(tcp_point);
        let bounds =
            frame_bounds(&chains, &motion, &interval_s, &point_cuts, &points.link, &points.local, &track_probe);
        let track_cuts = stretch_cuts(&mut motion(), &track_probe, TRACK_STEP_M, TRACK_STEP_S, MAX_TRACK_STRETCHES);
        let track = TcpTrack::build(&chains, &motion, &track_cuts, tcp_point, &monitored);
        let frame_track: Vec<std::ops::Range<usize>> =
            interval_s.iter().map(|&[from, to]| track.overlapping(from, to)).collect();
        let monitored_low_mps: Vec<f64> = frame_track
            .iter()
            .map(|r| track.pieces[r.clone()].iter().map(|p| p.monitored_min_mps).fold(f64::INFINITY, f64::min))
            .collect();
        let centres: Vec<Point3<f64>> =
            bounds.lo.iter().zip(&bounds.hi).map(|(a, b)| Point3::from((a.coords + b.coords) / 2.0)).collect();
        check_over_grid(cell, &grid, &centres, &mut warnings)?;

        let tcp_pos: Vec<Point3<f64>> = (0..n_frames).map(|t| tcp.position(&link_pose[t * nl..(t + 1) * nl])).collect();
        let (tcp_vel, _) = one_sided_differences(&tcp_pos, 1, n_frames, frame_dt_s, &neighbours);

        let stopping = StoppingModel::for_cell(&robot, cell);
        let wc = component_footprint(&grid, &cell.components);

        let mut scene = Scene {
            robot,
            grid,
            base,
            tcp,
            joint_map,
            stopping,
            path,
            times_s,
            frame_dt_s,
            cycle,
            q,
            qdot,
            link_pose,
            points,
            interval_s,
            bounds,
            tcp_pos,
            tcp_vel,
            track,
            frame_track,
            monitored_low_mps,
            stop_time_s: vec![0.0; n_frames],
            footprint,
            wc,
            ro: Vec::new(),
            sro: std::sync::OnceLock::new(),
            swept_lowest_m: std::sync::OnceLock::new(),
            warnings,
        };
        let ro: Vec<BitGrid> = (0..n_frames)
            .into_par_iter()
            .map(|t| {
                let mut g = BitGrid::for_grid(&scene.grid);
                scene.mark_footprint(scene.poses_at(t), &mut g);
                g
            })
            .collect();
        // Refuse absurd stopping data before any sweep.
        let stops: Vec<(f64, f64)> = (0..n_frames)
            .into_par_iter()
            .map(|t| {
                let q = scene.q_at(t);
                let mut stopped = vec![0.0; nj];
                // The travel of a stop from the frame's pose; the stop time from the
                // joints' highest speeds over its interval.
                scene.stopping.stop(&scene.robot, q, scene.qdot_at(t), 1.0, &mut stopped);
                let travel = scene.max_point_travel_bound(scene.poses_at(t), q, &stopped);
                (scene.stop_time(t, 1.0, f64::INFINITY, &mut SweepScratch::new(&scene)), travel)
            })
            .collect();
        if let Some((t, (_, travel))) = stops.iter().enumerate().find(|(_, s)| s.1 > MAX_STOP_TRAVEL_M) {
            return Err(InputError::new(
                &cell.path,
                "robot.stopping",
                format!(
                    "at t = {:.3} s the robot would travel up to {travel:.3e} m before it stops; the stopping data (or the trajectory's speeds) cannot be right",
                    scene.times_s[t]
                ),
            ));
        }
        scene.ro = ro;
        scene.stop_time_s = stops.into_iter().map(|(stop_time, _)| stop_time).collect();
        Ok(scene)
    }

    /// The stopping footprint of every frame at full speed (SRO), computed on first use.
    pub fn sro(&self) -> &[BitGrid] {
        self.sro.get_or_init(|| {
            (0..self.frames())
                .into_par_iter()
                .map(|t| {
                    let mut scratch = SweepScratch::new(self);
                    let mut g = BitGrid::for_grid(&self.grid);
                    self.stopping_footprint(t, 1.0, &mut scratch, &mut g);
                    g
                })
                .collect()
        })
    }

    /// Marks the floor cells under the robot at the given link poses.
    pub fn mark_footprint(&self, poses: &[Isometry3<f64>], out: &mut BitGrid) {
        let cloud = &self.footprint.points;
        for (l, p) in cloud.link.iter().zip(&cloud.local) {
            let w = poses[*l as usize] * p;
            if let Some((ix, iy)) = self.grid.cell_of([w.x, w.y]) {
                out.set(ix, iy);
            }
        }
    }

    /// Height of the lowest robot part over each floor cell at the given link poses, m
    /// (infinite where the robot is not above the cell).
    fn lowest_parts(&self, poses: &[Isometry3<f64>]) -> Vec<f32> {
        let mut low = vec![f32::INFINITY; self.grid.len()];
        self.lower_parts(poses, &mut low);
        low
    }

    /// Lowers `low` (per floor cell, m) to the robot's parts at the given link poses.
    fn lower_parts(&self, poses: &[Isometry3<f64>], low: &mut [f32]) {
        let cloud = &self.footprint.points;
        for (l, p) in cloud.link.iter().zip(&cloud.local) {
            let w = poses[*l as usize] * p;
            if let Some((ix, iy)) = self.grid.cell_of([w.x, w.y]) {
                let c = &mut low[iy * self.grid.nx + ix];
                *c = c.min(w.z as f32);
            }
        }
    }

    /// The frame after `t`: the next one, round to the first in a cycle, none after
    /// the last frame of an open path.
    pub fn next_frame(&self, t: usize) -> Option<usize> {
        frame_neighbours(t, self.frames(), self.cycle).1
    }

    /// The frames either side of `t` that the robot moves from and to.
    pub fn neighbour_frames(&self, t: usize) -> impl Iterator<Item = usize> {
        let (prev, next) = frame_neighbours(t, self.frames(), self.cycle);
        prev.into_iter().chain(next).filter(move |&u| u != t)
    }

    /// Calls `visit` with the link poses at samples of the programmed motion from
    /// `from_s` to `to_s` (both included; times beyond the path's ends wrap round a
    /// cycle and are clipped to an open path). Samples lie so that no robot point moves
    /// more than about one grid cell between them.
    fn along_path(&self, from_s: f64, to_s: f64, scratch: &mut SweepScratch, visit: &mut dyn FnMut(&[Isometry3<f64>])) {
        let (start, span) = (self.path.start_s(), self.path.duration_s());
        let at = |time: f64| {
            if self.cycle { start + (time - start).rem_euclid(span) } else { time.clamp(start, start + span) }
        };
        let mut row = vec![0.0; self.path.joint_count()];
        let mut pose_at = |time: f64, q: &mut Vec<f64>, poses: &mut Vec<Isometry3<f64>>| {
            self.path.sample(at(time), &mut row);
            self.joint_map.fill(&self.robot, &row, q);
            link_poses(&self.robot, &self.base, q, poses);
        };
        // How far things move, from a coarse pass: a spline bends between waypoints,
        // so the straight joint-space bound is taken over eight pieces.
        const PIECES: usize = 8;
        let mut travel: f64 = 0.0;
        let mut prev_q = Vec::new();
        for k in 0..=PIECES {
            let time = from_s + (to_s - from_s) * k as f64 / PIECES as f64;
            pose_at(time, &mut scratch.q, &mut scratch.poses);
            if !prev_q.is_empty() {
                let piece = self.max_point_travel_bound(&scratch.poses, &scratch.q, &prev_q);
                travel = travel.max(piece * PIECES as f64);
            }
            prev_q.clone_from(&scratch.q);
        }
        let step_m = self.grid.cell_m;
        // Twice as many samples as the travel asks for: the bound is taken piecewise.
        let samples = ((2.0 * travel / step_m).ceil() as usize).clamp(PIECES, MAX_INTERVAL_SAMPLES);
        for s in 0..=samples {
            let time = from_s + (to_s - from_s) * s as f64 / samples as f64;
            pose_at(time, &mut scratch.q, &mut scratch.poses);
            visit(&scratch.poses);
        }
    }

    /// Does the robot pass at or below `height_m` over any of `cells` during the motion
    /// from frame `t` to the next?
    pub fn robot_below(&self, t: usize, height_m: f64, cells: &BitGrid) -> bool {
        let low = &self.swept_lowest()[t * self.grid.len()..(t + 1) * self.grid.len()];
        cells.iter_set().any(|(ix, iy)| low[iy * self.grid.nx + ix] as f64 <= height_m)
    }

    /// [`Scene::swept_lowest_m`], computed on first use.
    fn swept_lowest(&self) -> &[f32] {
        self.swept_lowest_m.get_or_init(|| {
            let n_frames = self.frames();
            let lowest: Vec<Vec<f32>> =
                (0..n_frames).into_par_iter().map(|t| self.lowest_parts(self.poses_at(t))).collect();
            // Between frames: the lowest part over the motion to the next frame.
            let swept: Vec<Vec<f32>> = (0..n_frames)
                .into_par_iter()
                .map(|t| {
                    let mut low = lowest[t].clone();
                    if let Some(next) = self.next_frame(t) {
                        for (l, n) in low.iter_mut().zip(&lowest[next]) {
                            *l = l.min(*n);
                        }
                        let mut scratch = SweepScratch::new(self);
                        let end_s = self.times_s[t] + self.frame_dt_s;
                        self.along_path(self.times_s[t], end_s, &mut scratch, &mut |poses| {
                            self.lower_parts(poses, &mut low)
                        });
                    }
                    low
                })
                .collect();
            swept.into_iter().flatten().collect()
        })
    }

    /// The program slowed to at most `caps[p]` of its speed over each piece `p` of the
    /// TCP's track, changing speed at `joint_acceleration_rad_s2` at most
    /// ([`SlowedProgram`]).
    pub fn slowed_program(&self, caps: &[f64], joint_acceleration_rad_s2: f64) -> SlowedProgram {
        let t = &self.track;
        SlowedProgram::new(caps, &t.fastest_joint_rad_s, &t.lengths_s, self.cycle, joint_acceleration_rad_s2)
    }

    /// The program as written.
    pub fn programmed(&self) -> SlowedProgram {
        SlowedProgram::programmed(&self.track.lengths_s, self.cycle)
    }

    /// The track pieces of frame `t`'s interval.
    pub fn track_over(&self, t: usize) -> &[TrackPiece] {
        &self.track.pieces[self.frame_track[t].clone()]
    }

    /// The stopping footprint of frame `t` with the robot at `speed_ratio` of its
    /// programmed speed: all links swept along the joint-space line from the pose to
    /// the stopped pose, sampled so that no point moves more than one cell between
    /// samples. Adds to `out`; returns the stop time T_s (s) and the bound of any
    /// point's travel (m). Absurd travels (over [`MAX_STOP_TRAVEL_M`]) are swept
    /// coarsely; [`Scene::build`] refuses them as bad stopping data.
    pub fn stopping_footprint(
        &self,
        t: usize,
        speed_ratio: f64,
        scratch: &mut SweepScratch,
        out: &mut BitGrid,
    ) -> (f64, f64) {
        let q = self.q_at(t);
        let stop_time = self.stopping.stop(&self.robot, q, self.qdot_at(t), speed_ratio, &mut scratch.stopped);
        let poses = self.poses_at(t);
        let travel_m = self.max_point_travel_bound(poses, q, &scratch.stopped);
        let samples = (travel_m.min(MAX_STOP_TRAVEL_M) / self.grid.cell_m).ceil().max(1.0) as usize;
        for s in 0..=samples {
            let f = s as f64 / samples as f64;
            for (j, v) in scratch.q.iter_mut().enumerate() {
                *v = q[j] + f * (scratch.stopped[j] - q[j]);
            }
            link_poses(&self.robot, &self.base, &scratch.q, &mut scratch.poses);
            self.mark_footprint(&scratch.poses, out);
        }
        (stop_time, travel_m)
    }

    /// The stop time T_s of frame `t` at `speed_ratio` of the programmed speed, s.
    /// The stop time T_s of frame `t` at `speed_ratio` of the programmed speed, with
    /// the monitored points held to `monitored_limit_mps` (infinite: not held), s. It
    /// depends on the joints' speeds only: their highest over the interval give the
    /// longest stop that can start in it.
    pub fn stop_time(&self, t: usize, speed_ratio: f64, monitored_limit_mps: f64, scratch: &mut SweepScratch) -> f64 {
        let n = self.joint_count();
        let (peaks, per_monitored) =
            (&self.bounds.peak_qdot[t * n..(t + 1) * n], &self.bounds.peak_qdot_per_monitored[t * n..(t + 1) * n]);
        for j in 0..n {
            let mut v = peaks[j] * speed_ratio;
            if monitored_limit_mps.is_finite() {
                v = v.min(monitored_limit_mps * per_monitored[j]);
            }
            scratch.q[j] = v;
        }
        let speeds = std::mem::take(&mut scratch.q);
        let stop = self.stopping.stop(&self.robot, self.q_at(t), &speeds, 1.0, &mut scratch.stopped);
        scratch.q = speeds;
        stop
    }

    /// An upper bound of how far any surface point moves between joint values `a`
    /// (with link poses `poses`) and `b` along the straight joint-space line: each
    /// revolute joint moves a point by at most |Δq| times its distance from the joint
    /// origin, each prismatic joint by |Δq|.
    fn max_point_travel_bound(&self, poses: &[Isometry3<f64>], a: &[f64], b: &[f64]) -> f64 {
        let robot = &self.robot;
        let cloud = &self.footprint.points;
        // Per joint: how far it moves and where its origin is (once, not per point).
        let moves: Vec<(f64, JointKind, Point3<f64>)> = robot
            .joints
            .iter()
            .enumerate()
            .map(|(j, joint)| {
                let origin = poses[joint.parent] * joint.origin;
                ((b[j] - a[j]).abs(), joint.kind, Point3::from(origin.translation.vector))
            })
            .collect();
        // The joints from each link up to the root that move, in that order.
        let chains: Vec<Vec<usize>> = (0..robot.links.len())
            .map(|l| {
                let mut chain = Vec::new();
                let mut link = l;
                while let Some(j) = robot.links[link].parent_joint {
                    if moves[j].0 > 0.0 {
                        chain.push(j);
                    }
                    link = robot.joints[j].parent;
                }
                chain
            })
            .collect();
        let mut worst: f64 = 0.0;
        // The bound is a sum of distances to fixed points times constants, convex in
        // the point's position: over a link's points it is largest at a hull vertex.
        for &i in &self.footprint.extremes {
            let l = cloud.link[i] as usize;
            let w = poses[l] * cloud.local[i];
            let mut bound = 0.0;
            for &j in &chains[l] {
                let (dq, kind, origin) = moves[j];
                bound += match kind {
                    JointKind::Prismatic => dq,
                    JointKind::Fixed => 0.0,
                    _ => dq * (w - origin).norm(),
                };
            }
            worst = worst.max(bound);
        }
        worst
    }

    /// Peak |q̇| per trajectory column over all frames, rad/s.
    pub fn peak_joint_speeds(&self) -> Vec<f64> {
        self.joint_map
            .columns
            .iter()
            .map(|&j| (0..self.frames()).map(|t| self.qdot_at(t)[j].abs()).fold(0.0, f64::max))
            .collect()
    }
}

/// Buffers for [`Scene::stopping_footprint`], so that a sweep allocates nothing.
pub struct SweepScratch {
    stopped: Vec<f64>,
    q: Vec<f64>,
    poses: Vec<Isometry3<f64>>,
}

impl SweepScratch {
    pub fn new(scene: &Scene) -> SweepScratch {
        SweepScratch {
            stopped: vec![0.0; scene.joint_count()],
            q: vec![0.0; scene.joint_count()],
            poses: vec![Isometry3::identity(); scene.robot.links.len()],
        }
    }
}

/// Velocity per frame and item as the larger of the backward and forward differences
/// (a central difference reads zero at a turning point, where the arm is often
/// closest to people: not conservative), and the smaller one beside it. `pos` is
/// `[t * per_frame + i]`.
fn one_sided_differences(
    pos: &[Point3<f64>],
    per_frame: usize,
    frames: usize,
    dt: f64,
    neighbours: &(dyn Fn(usize) -> (Option<usize>, Option<usize>) + Sync),
) -> (Vec<Vector3<f64>>, Vec<Vector3<f64>>) {
    let mut larger = vec![Vector3::zeros(); frames * per_frame];
    let mut smaller = vec![Vector3::zeros(); frames * per_frame];
    larger.par_chunks_mut(per_frame).zip(smaller.par_chunks_mut(per_frame)).enumerate().for_each(
        |(t, (big, small))| {
            let (prev, next) = neighbours(t);
            for i in 0..per_frame {
                let here = pos[t * per_frame + i];
                let back = prev.map(|p| (here - pos[p * per_frame + i]) / dt).unwrap_or_else(Vector3::zeros);
                let fwd = next.map(|n| (pos[n * per_frame + i] - here) / dt).unwrap_or_else(Vector3::zeros);
                (big[i], small[i]) = if fwd.norm_squared() > back.norm_squared() { (fwd, back) } else { (back, fwd) };
            }
        },
    );
    (larger, smaller)
}

/// The points besides the TCP whose speed the safety controller limits, as (link,
/// point in the link's frame): the origin of the TCP's link (the flange) and of the
/// elbow link, as the profile lists them.
fn monitored_points(
    cell: &Cell,
    robot: &Robot,
    tcp_link: usize,
    warnings: &mut Vec<String>,
) -> Result<Vec<(usize, Point3<f64>)>, InputError> {
    use crate::controller::MonitoredPoint;
    let profile = &cell.controller;
    let mut points = Vec::new();
    for point in &profile.monitored_points {
        match point {
            MonitoredPoint::Tcp => {}
            MonitoredPoint::Flange => points.push((tcp_link, Point3::origin())),
            MonitoredPoint::Elbow => match &profile.elbow_link {
                Some(name) => points.push((
                    robot.link_index(name).ok_or_else(|| {
                        InputError::new(
                            &cell.path,
                            "safety_controller.elbow_link",
                            format!("the robot has no link `{name}`"),
                        )
                    })?,
                    Point3::origin(),
                )),
                None => warnings.push(format!(
                    "the safety controller `{}` also limits the elbow's speed; name the elbow's link in `safety_controller.elbow_link` so that the slowed program keeps the elbow within the limit too (riskrl now slows for the other points only)",
                    profile.preset.name()
                )),
            },
        }
    }
    Ok(points)
}

/// The frames before and after `t` among `frames`: round the ends in a cycle, none
/// beyond the ends of an open path.
fn frame_neighbours(t: usize, frames: usize, cycle: bool) -> (Option<usize>, Option<usize>) {
    let prev = if t > 0 {
        Some(t - 1)
    } else if cycle {
        Some(frames - 1)
    } else {
        None
    };
    let next = if t + 1 < frames {
        Some(t + 1)
    } else if cycle {
        Some(0)
    } else {
        None
    };
    (prev, next)
}

/// Refuses a robot that never stands over the grid (a base in millimetres, a joint
/// offset of 1e308: nothing would be assessed, and "no possible contact" would be
/// said of it), and warns when part of its motion leaves the grid, where nothing is
/// assessed.
fn check_over_grid(
    cell: &Cell,
    grid: &Grid,
    point_pos: &[Point3<f64>],
    warnings: &mut Vec<String>,
) -> Result<(), InputError> {
    let on_grid = point_pos.iter().filter(|p| grid.cell_of([p.x, p.y]).is_some()).count();
    if on_grid == 0 {
        let b = &cell.file.robot.base.xyz_m;
        return Err(InputError::new(
            &cell.path,
            "robot.base",
            format!(
                "the robot never stands over the grid (base at {}, {}, {} m; grid from {}, {} m, {} × {} m): check the base position and its units (metres)",
                crate::text::number(b[0]),
                crate::text::number(b[1]),
                crate::text::number(b[2]),
                crate::text::number(grid.origin_m[0]),
                crate::text::number(grid.origin_m[1]),
                crate::text::number(grid.nx as f64 * grid.cell_m),
                crate::text::number(grid.ny as f64 * grid.cell_m),
            ),
        ));
    }
    if on_grid < point_pos.len() {
        let share = 100.0 * (point_pos.len() - on_grid) as f64 / point_pos.len() as f64;
        warnings.push(format!(
            "part of the robot's motion lies outside the grid ({share:.1} % of the surface points over all frames): nothing outside the grid is assessed; enlarge `grid` if people can be there"
        ));
    }
    Ok(())
}

/// `count` points area-weighted over all link surfaces, seeded and deterministic.
pub fn sample_surface(robot: &Robot, count: usize, seed: u64) -> LinkPoints {
    let mut cumulative = Vec::new();
    let mut owners = Vec::new();
    let mut total = 0.0;
    for (l, link) in robot.links.iter().enumerate() {
        for tri in 0..link.surface.triangles.len() {
            let a = link.surface.triangle_area(tri);
            if a > 0.0 {
                total += a;
                cumulative.push(total);
                owners.push((l, tri));
            }
        }
    }
    let mut out = LinkPoints::default();
    if owners.is_empty() {
        return out;
    }
    let mut rng = SplitMix64::new(seed);
    for _ in 0..count {
        let u = rng.next_f64() * total;
        let k = cumulative.partition_point(|&c| c <= u).min(owners.len() - 1);
        let (l, tri) = owners[k];
        let [a, b, c] = robot.links[l].surface.corners(tri);
        // Uniform point in a triangle: fold the unit square onto it.
        let (mut r1, mut r2) = (rng.next_f64(), rng.next_f64());
        if r1 + r2 > 1.0 {
            r1 = 1.0 - r1;
            r2 = 1.0 - r2;
        }
        out.link.push(l as u32);
        out.local.push(a + (b - a) * r1 + (c - a) * r2);
    }
    out
}

/// Footprint clouds above this size are thinned (and a warning given): they only
/// serve rasterization and would otherwise grow with the inverse square of the cell.
const MAX_FOOTPRINT_POINTS: usize = 200_000;

/// Dense surface points at most `spacing_m` apart: each triangle subdivided until
/// its edges are shorter than the spacing, then one point kept per spacing/2 voxel.
fn footprint_cloud(robot: &Robot, spacing_m: f64, warnings: &mut Vec<String>) -> FootprintCloud {
    let total_area: f64 = robot.links.iter().map(|l| l.surface.area()).sum();
    let mut spacing = spacing_m;
    // Roughly one point per (spacing/2)² of surface after voxel thinning.
    let estimate = total_area / (spacing * spacing / 4.0);
    if estimate > MAX_FOOTPRINT_POINTS as f64 {
        spacing *= (estimate / MAX_FOOTPRINT_POINTS as f64).sqrt();
        warnings.push(format!(
            "the grid cell is fine for this robot's surface: footprints use points {:.1} mm apart, coarser than half a cell",
            spacing * 1000.0
        ));
    }
    let mut cloud = LinkPoints::default();
    let mut extremes = Vec::new();
    for (l, link) in robot.links.iter().enumerate() {
        let first = cloud.len();
        densify(&link.surface, spacing, l as u32, &mut cloud);
        extremes.extend(hull_vertices(&cloud.local[first..]).into_iter().map(|i| first + i));
    }
    FootprintCloud { points: cloud, extremes }
}

/// Indices of the points that are vertices of their convex hull (all of them when
/// the hull is degenerate: too few points, or all in a plane).
fn hull_vertices(points: &[Point3<f64>]) -> Vec<usize> {
    let all = || (0..points.len()).collect();
    let Ok((vertices, _)) = parry3d_f64::transformation::try_convex_hull(points) else { return all() };
    if vertices.len() < 4 {
        return all();
    }
    let key = |p: &Point3<f64>| (p.x.to_bits(), p.y.to_bits(), p.z.to_bits());
    let on_hull: HashSet<(u64, u64, u64)> = vertices.iter().map(key).collect();
    (0..points.len()).filter(|&i| on_hull.contains(&key(&points[i]))).collect()
}

fn densify(mesh: &TriMesh, spacing: f64, link: u32, out: &mut LinkPoints) {
    let voxel = spacing / 2.0;
    let mut seen = HashSet::new();
    let mut keep = |p: Point3<f64>, out: &mut LinkPoints| {
        let key = ((p.x / voxel).floor() as i64, (p.y / voxel).floor() as i64, (p.z / voxel).floor() as i64);
        if seen.insert(key) {
            out.link.push(link);
            out.local.push(p);
        }
    };
    for tri in 0..mesh.triangles.len() {
        let [p0, p1, p2] = mesh.corners(tri);
        // Step along the longest and the shortest edge from their common corner: a long
        // thin sliver then costs its length in points, not its length squared.
        let edges = [(p1 - p0).norm(), (p2 - p1).norm(), (p0 - p2).norm()];
        let longest = (0..3).max_by(|&x, &y| edges[x].total_cmp(&edges[y])).unwrap_or(0);
        let shortest = (0..3).filter(|&k| k != longest).min_by(|&x, &y| edges[x].total_cmp(&edges[y])).unwrap_or(1);
        let corner = |k: usize| [p0, p1, p2][k % 3];
        // Edge k runs from corner k to corner k+1; the shared corner of two edges:
        let shared = if (longest + 1) % 3 == shortest { (longest + 1) % 3 } else { longest };
        let a = corner(shared);
        let far = |edge: usize| if edge == shared { corner(edge + 1) } else { corner(edge) };
        let (b, c) = (far(longest), far(shortest));
        let mu = ((b - a).norm() / spacing).ceil().max(1.0) as usize;
        let mv = ((c - a).norm() / spacing).ceil().max(1.0) as usize;
        for i in 0..=mu {
            let u = i as f64 / mu as f64;
            let j_max = ((1.0 - u) * mv as f64 + 1e-9).floor() as usize;
            for j in 0..=j_max {
                keep(a + (b - a) * u + (c - a) * (j as f64 / mv as f64), out);
            }
        }
    }
}

/// Joint values outside URDF limits are an error unless `allow_out_of_limits`.
fn check_limits(
    robot: &Robot,
    cell: &Cell,
    map: &JointMap,
    path: &JointPath,
    warnings: &mut Vec<String>,
) -> Result<(), InputError> {
    let allow = cell.file.robot.allow_out_of_limits;
    let wp = &cell.waypoints;
    let outside = |j: usize, v: f64| robot.joints[j].limits.is_some_and(|(lo, hi)| v < lo - 1e-9 || v > hi + 1e-9);
    let describe = |j: usize, v: f64| {
        let (lo, hi) = robot.joints[j].limits.unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
        format!("joint `{}` = {v} is outside its URDF limits [{lo}, {hi}]", robot.joints[j].name)
    };
    let mut report = |file: &std::path::Path, key: String, msg: String| -> Result<(), InputError> {
        if allow {
            warnings.push(format!("{key}: {msg} (allowed by `robot.allow_out_of_limits`)"));
            Ok(())
        } else {
            Err(InputError::new(file, key, format!("{msg}; fix the value or set `robot.allow_out_of_limits: true`")))
        }
    };
    for (name, v) in &cell.file.robot.hold {
        if let Some(j) = robot.joint_index(name)
            && outside(j, *v)
        {
            report(&cell.path, format!("robot.hold.{name}"), describe(j, *v))?;
        }
    }
    for (k, row) in wp.q.iter().enumerate() {
        for (c, &j) in map.columns.iter().enumerate() {
            if outside(j, row[c]) {
                let key = if wp.key == "trajectory.csv" {
                    format!("{} (row {})", wp.key, k + 1)
                } else {
                    format!("{}[{k}]", wp.key)
                };
                report(&wp.source, key, describe(j, row[c]))?;
                break;
            }
        }
    }
    // A cubic spline can overshoot between waypoints that are inside the limits.
    let mut row = vec![0.0; path.joint_count()];
    for t in path.frame_times(cell.file.trajectory.frames) {
        path.sample(t, &mut row);
        for (c, &j) in map.columns.iter().enumerate() {
            if outside(j, row[c]) {
                return report(
                    &cell.path,
                    "trajectory.interpolation".into(),
                    format!("between waypoints at t = {t:.3} s, {}", describe(j, row[c])),
                );
            }
        }
    }
    Ok(())
}
