//! The motion of a generated program (docs/generate.md, "Motion"): waypoints drawn
//! over the work surfaces by the project's forward kinematics, each move between two
//! of them a straight joint-space line timed with a trapezoidal speed profile within
//! the joint speed and acceleration limits and a TCP speed cap, and written as rows
//! that follow that profile, so that the interpolated path between the rows moves as
//! a real controller would.

use std::f64::consts::PI;

use nalgebra::{Isometry3, Point3, Vector3};

use super::arms::ArmModel;
use super::clearance::{ArmGeometry, ArmPose, Obstacles};
use super::dice::Dice;
use super::layout::Rect;
use riskrl_core::kinematics::{JointMap, Tcp, link_poses};
use riskrl_core::robot::Robot;

/// Joint samples per waypoint before a layout is given up.
const SAMPLES_PER_WAYPOINT: usize = 20_000;

/// Sub-intervals of each speed-up and slow-down of a move: a parabola sampled at
/// equal steps has the second divided difference of its own acceleration, so linear
/// interpolation between the rows changes speed no faster than the profile does.
const PHASE_ROWS: usize = 3;

/// Shortest time between two rows of a move, s: the file writes times in ms.
const MIN_ROW_STEP_S: f64 = 0.02;

/// The gripper points down within 45°: the TCP link's z axis has a vertical share of
/// at least cos 45° ≈ 0.7 downwards.
fn pointing_down(z_axis_z: f64) -> bool {
    z_axis_z <= -0.7
}

/// Where [`Kin::draw_over`] puts the TCP.
#[derive(Clone, Copy)]
pub(super) struct Target<'a> {
    /// Over this floor rectangle (part of a work surface's top) ...
    pub spot: Rect,
    /// ... whose top is this high, m ...
    pub top_m: f64,
    /// ... this high above it, m.
    pub height_m: (f64, f64),
    /// The approach above a grasp: the grasp is straight below it.
    pub near: Option<&'a [f64]>,
    /// The waypoint before, towards which the first joint turns the short way.
    pub toward: Option<&'a [f64]>,
}

/// The arm on its base, for drawing and timing its program.
pub(super) struct Kin<'a> {
    pub robot: &'a Robot,
    pub base: Isometry3<f64>,
    pub map: JointMap,
    pub tcp: Tcp,
    /// URDF velocity limit of each trajectory joint, rad/s.
    pub speed_limits: Vec<f64>,
    pub geometry: &'a ArmGeometry,
}

impl<'a> Kin<'a> {
    pub(super) fn new(arm: &ArmModel, robot: &'a Robot, geometry: &'a ArmGeometry, base: Isometry3<f64>) -> Kin<'a> {
        let columns: Vec<usize> = arm.joints.iter().filter_map(|n| robot.joint_index(n)).collect();
        let speed_limits = columns.iter().map(|&j| robot.joints[j].velocity_limit.unwrap_or(1.0)).collect();
        let map = JointMap { columns, held: vec![0.0; robot.joints.len()] };
        let link = robot.link_index(arm.tcp_link).unwrap_or(robot.root);
        let tcp = Tcp { link, offset_m: Vector3::new(0.0, 0.0, arm.tcp_offset_m) };
        Kin { robot, base, map, tcp, speed_limits, geometry }
    }

    pub(super) fn arm_pose(&self) -> ArmPose<'_> {
        ArmPose { robot: self.robot, base: self.base, map: &self.map, geometry: self.geometry }
    }

    fn poses(&self, q: &[f64]) -> Vec<Isometry3<f64>> {
        let mut all = vec![0.0; self.robot.joints.len()];
        self.map.fill(self.robot, q, &mut all);
        let mut poses = vec![Isometry3::identity(); self.robot.links.len()];
        link_poses(self.robot, &self.base, &all, &mut poses);
        poses
    }

    pub(super) fn tcp_at(&self, q: &[f64]) -> Point3<f64> {
        self.tcp.position(&self.poses(q))
    }

    /// Joint values (rounded to the 4 decimals the file shows) with the TCP over
    /// `target.spot`, `height_m` above the top, the gripper pointing down (within
    /// 45°), and the arm's geometry clear of every obstacle; below `target.near`
    /// straight down ([`Kin::descend`]).
    pub(super) fn draw_over(
        &self,
        dice: &mut Dice,
        arm: &ArmModel,
        target: &Target,
        obstacles: &Obstacles,
    ) -> Result<Vec<f64>, String> {
        let Target { spot, top_m, height_m, near, toward } = *target;
        if let Some(approach) = near {
            return self.descend(dice, arm, approach, top_m, height_m, obstacles);
        }
        for _ in 0..SAMPLES_PER_WAYPOINT {
            let mut q: Vec<f64> = arm.draw_rad.iter().map(|&(lo, hi)| dice.range(lo, hi)).collect();
            // The first joint of both arms turns everything about the base's
            // vertical axis: turning it by the azimuth error puts the TCP over a
            // drawn point of the spot, so only reach and height are left to chance.
            let (tx, ty) = (dice.range(spot.x0, spot.x1), dice.range(spot.y0, spot.y1));
            let p = self.tcp_at(&q);
            let b = self.base.translation.vector;
            let error = (ty - b.y).atan2(tx - b.x) - (p.y - b.y).atan2(p.x - b.x);
            let (lo, hi) = arm.draw_rad[0];
            let turned = q[0] + error;
            // Of the turns that reach the point, the one nearest the first joint's
            // value at `toward`: the program does not swing the long way round.
            let from = toward.map_or(turned, |t| t[0]);
            q[0] = [turned, turned - 2.0 * PI, turned + 2.0 * PI]
                .into_iter()
                .filter(|v| (lo..=hi).contains(v))
                .min_by(|a, b| (a - from).abs().total_cmp(&(b - from).abs()))
                .unwrap_or(q[0]);
            for v in q.iter_mut() {
                *v = (*v * 1e4).round() / 1e4;
            }
            let poses = self.poses(&q);
            let p = self.tcp.position(&poses);
            let z_tool = poses[self.tcp.link].rotation * Vector3::z();
            let above = p.z - top_m;
            if !spot.contains(p.x, p.y) || above < height_m.0 || above > height_m.1 || !pointing_down(z_tool.z) {
                continue;
            }
            if self.arm_pose().pose_clear(&q, obstacles).is_ok() {
                return Ok(q);
            }
        }
        Err("no reachable waypoint over the work surface".into())
    }

    /// The grasp below the approach `approach`: the TCP straight down to a drawn
    /// height over the top (`height_m`), by damped least squares on the position
    /// Jacobian (from finite differences of the forward kinematics), so that the
    /// gripper descends as a pick does; `Err` when it cannot get there with the gripper
    /// still pointing down and clear of every obstacle.
    fn descend(
        &self,
        dice: &mut Dice,
        arm: &ArmModel,
        approach: &[f64],
        top_m: f64,
        height_m: (f64, f64),
        obstacles: &Obstacles,
    ) -> Result<Vec<f64>, String> {
        const ITERATIONS: usize = 40;
        const TOLERANCE_M: f64 = 1e-4;
        const DAMPING: f64 = 1e-3;
        let start = self.tcp_at(approach);
        let goal = Point3::new(start.x, start.y, top_m + dice.range(height_m.0, height_m.1));
        if goal.z > start.z - 0.05 {
            return Err("the approach is too low above the grasp".into());
        }
        let mut q = approach.to_vec();
        for _ in 0..ITERATIONS {
            let p = self.tcp_at(&q);
            let error = goal - p;
            if error.norm() < TOLERANCE_M {
                break;
            }
            let n = q.len();
            let mut jacobian = nalgebra::DMatrix::<f64>::zeros(3, n);
            for j in 0..n {
                let mut moved = q.clone();
                moved[j] += 1e-6;
                let d = (self.tcp_at(&moved) - p) / 1e-6;
                jacobian.set_column(j, &nalgebra::DVector::from_column_slice(d.as_slice()));
            }
            let jjt = &jacobian * jacobian.transpose() + nalgebra::DMatrix::<f64>::identity(3, 3) * DAMPING;
            let Some(inverse) = jjt.try_inverse() else { break };
            let step = jacobian.transpose() * inverse * nalgebra::DVector::from_column_slice(error.as_slice());
            for (j, v) in q.iter_mut().enumerate() {
                let (lo, hi) = arm.draw_rad[j];
                *v = (*v + step[j]).clamp(lo, hi);
            }
        }
        for v in q.iter_mut() {
            *v = (*v * 1e4).round() / 1e4;
        }
        let poses = self.poses(&q);
        let p = self.tcp.position(&poses);
        let z_tool = poses[self.tcp.link].rotation * Vector3::z();
        let above = p.z - top_m;
        // Rounding to 1e-4 rad moves the TCP by well under a millimetre.
        if (p - goal).norm() > 2e-3 || above < height_m.0 - 2e-3 || !pointing_down(z_tool.z) {
            return Err("no grasp straight below the approach".into());
        }
        self.arm_pose().pose_clear(&q, obstacles)?;
        Ok(q)
    }
}

/// How fast a program runs: shares of the joints' speed and acceleration limits and
/// a cap on the speed of every point of the arm, the TCP's and the elbow's alike, as
/// a cobot's safety configuration limits both (docs/generate.md).
#[derive(Debug, Clone, Copy)]
pub(super) struct Pace {
    pub joint_share: f64,
    pub accel_share: f64,
    pub point_cap_mps: f64,
}

/// One step of a program.
pub(super) enum Step {
    /// A move to these joint values, ending at rest.
    Move { to: Vec<f64>, note: &'static str },
    /// Standing still this long.
    Dwell { s: f64, note: &'static str },
}

/// A row of the trajectory: time, joint values, and what it is (the key rows).
#[derive(Debug, Clone)]
pub(super) struct Row {
    pub t_s: f64,
    pub q: Vec<f64>,
    pub note: Option<&'static str>,
}

/// The rows of a program that starts at `start` and runs `steps`; each move follows
/// a trapezoidal profile along its joint-space line, sampled at its phase boundaries
/// and [`PHASE_ROWS`] times in each speed change.
pub(super) fn program_rows(
    kin: &Kin,
    arm: &ArmModel,
    start: (&[f64], &'static str),
    steps: &[Step],
    pace: Pace,
) -> Vec<Row> {
    let mut rows = vec![Row { t_s: 0.0, q: start.0.to_vec(), note: Some(start.1) }];
    for step in steps {
        let (t, from) = {
            let last = &rows[rows.len() - 1];
            (last.t_s, last.q.clone())
        };
        match step {
            Step::Dwell { s, note } => rows.push(Row { t_s: t + s, q: from, note: Some(note) }),
            Step::Move { to, note } => {
                let profile = Profile::new(kin, arm, &from, to, pace);
                // The move's first row is the row before it.
                let times = &profile.row_times()[1..];
                let last = times.len().saturating_sub(1);
                for (i, &tau) in times.iter().enumerate() {
                    let s = profile.progress(tau);
                    let q: Vec<f64> = from
                        .iter()
                        .zip(to)
                        .map(|(a, b)| if i == last { *b } else { ((a + s * (b - a)) * 1e4).round() / 1e4 })
                        .collect();
                    rows.push(Row { t_s: t + tau, q, note: if i == last { Some(note) } else { None } });
                }
            }
        }
    }
    rows
}

/// A rest-to-rest trapezoidal profile of the progress s ∈ [0, 1] along a line.
struct Profile {
    /// Acceleration of s, 1/s².
    accel: f64,
    /// Top speed of s, 1/s.
    top: f64,
    /// Time to reach the top speed, and at it, s.
    ramp_s: f64,
    cruise_s: f64,
}

impl Profile {
    fn new(kin: &Kin, arm: &ArmModel, a: &[f64], b: &[f64], pace: Pace) -> Profile {
        let mut top = f64::INFINITY;
        let mut accel = f64::INFINITY;
        for (j, (x, y)) in a.iter().zip(b).enumerate() {
            let d = (y - x).abs();
            if d > 0.0 {
                top = top.min(pace.joint_share * kin.speed_limits[j] / d);
                accel = accel.min(pace.accel_share * arm.acceleration_rad_s2[j] / d);
            }
        }
        let rate = kin.arm_pose().point_rate_m(a, b);
        if rate > 0.0 {
            top = top.min(pace.point_cap_mps / rate);
        }
        if !top.is_finite() || !accel.is_finite() {
            return Profile { accel: 1.0, top: 1.0, ramp_s: 0.0, cruise_s: 0.0 };
        }
        // Too short a line to reach the top speed: a triangle.
        let top = top.min(accel.sqrt());
        let ramp_s = top / accel;
        let cruise_s = (1.0 - top * ramp_s) / top;
        Profile { accel, top, ramp_s, cruise_s: cruise_s.max(0.0) }
    }

    fn duration_s(&self) -> f64 {
        2.0 * self.ramp_s + self.cruise_s
    }

    /// Progress at time `tau` into the move.
    fn progress(&self, tau: f64) -> f64 {
        let (r, c) = (self.ramp_s, self.cruise_s);
        let ramp = |t: f64| self.accel * t * t / 2.0;
        if tau <= r {
            ramp(tau)
        } else if tau <= r + c {
            ramp(r) + self.top * (tau - r)
        } else {
            1.0 - ramp((2.0 * r + c - tau).max(0.0))
        }
    }

    /// Times of the rows of the move from its start (0) to its end.
    fn row_times(&self) -> Vec<f64> {
        let pieces = ((self.ramp_s / MIN_ROW_STEP_S).floor() as usize).clamp(1, PHASE_ROWS);
        let mut times: Vec<f64> = (0..=pieces).map(|k| self.ramp_s * k as f64 / pieces as f64).collect();
        let end = self.duration_s();
        if self.cruise_s >= MIN_ROW_STEP_S {
            times.extend((0..=pieces).map(|k| end - self.ramp_s * (pieces - k) as f64 / pieces as f64));
        } else {
            times.extend(
                (1..=pieces).map(|k| self.ramp_s + (end - 2.0 * self.ramp_s) + self.ramp_s * k as f64 / pieces as f64),
            );
        }
        times.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
        times
    }
}
