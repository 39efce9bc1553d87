//! Forward kinematics: link poses in the world from joint values.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use crate::cell::{Cell, PoseSpec};
use crate::robot::Robot;

/// World pose of a URDF pose written as xyz + rpy.
pub fn pose_from_spec(p: &PoseSpec) -> Isometry3<f64> {
    let [x, y, z] = p.xyz_m;
    let [r, pi, yaw] = p.rpy_rad;
    Isometry3::from_parts(Translation3::new(x, y, z), UnitQuaternion::from_euler_angles(r, pi, yaw))
}

/// How the values of a trajectory row become values of every URDF joint: trajectory
/// columns, `robot.hold` for the other movable joints (default 0), mimic joints
/// following their leaders.
#[derive(Debug, Clone)]
pub struct JointMap {
    /// URDF joint index of each trajectory column.
    pub columns: Vec<usize>,
    /// Value of every joint before the trajectory columns are written (hold values).
    pub held: Vec<f64>,
}

impl JointMap {
    /// The map for a cell whose joint names have been checked against the robot.
    pub fn for_cell(robot: &Robot, cell: &Cell) -> JointMap {
        let columns = cell.waypoints.joints.iter().filter_map(|n| robot.joint_index(n)).collect();
        let mut held = vec![0.0; robot.joints.len()];
        for (name, v) in &cell.file.robot.hold {
            if let Some(j) = robot.joint_index(name) {
                held[j] = *v;
            }
        }
        JointMap { columns, held }
    }

    /// Writes the value of every URDF joint for trajectory row `q` into `out`.
    pub fn fill(&self, robot: &Robot, q: &[f64], out: &mut [f64]) {
        out.copy_from_slice(&self.held);
        for (c, &j) in self.columns.iter().enumerate() {
            out[j] = q[c];
        }
        apply_mimic(robot, out);
    }
}

/// Sets each mimic joint from its leader (following chains of mimics).
pub fn apply_mimic(robot: &Robot, values: &mut [f64]) {
    for (j, joint) in robot.joints.iter().enumerate() {
        if joint.mimic.is_some() {
            values[j] = mimic_value(robot, j, values);
        }
    }
}

fn mimic_value(robot: &Robot, j: usize, values: &[f64]) -> f64 {
    match robot.joints[j].mimic {
        Some(m) => m.multiplier * mimic_value(robot, m.leader, values) + m.offset,
        None => values[j],
    }
}

/// World pose of every link for the joint values `q` (one per URDF joint), with the
/// robot's root at `base`. Allocation-free: `out` has one slot per link.
pub fn link_poses(robot: &Robot, base: &Isometry3<f64>, q: &[f64], out: &mut [Isometry3<f64>]) {
    out[robot.root] = *base;
    for &j in &robot.order {
        let joint = &robot.joints[j];
        out[joint.child] = out[joint.parent] * joint.transform(q[j]);
    }
}

/// The tool centre point: an offset in one link's frame.
#[derive(Debug, Clone, Copy)]
pub struct Tcp {
    pub link: usize,
    pub offset_m: Vector3<f64>,
}

impl Tcp {
    pub fn position(&self, poses: &[Isometry3<f64>]) -> Point3<f64> {
        poses[self.link] * Point3::from(self.offset_m)
    }
}
