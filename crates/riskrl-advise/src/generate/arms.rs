//! The project's two robot models, with what a generated cell using them needs:
//! the joints a program drives, where they may be drawn, the payload, the stopping
//! chart and the joint accelerations a program may ask (docs/generate.md).

use std::f64::consts::PI;

/// A stopping-chart row: braking time and angle of one joint.
pub(super) struct ChartRow {
    pub joint: &'static str,
    pub time_s: f64,
    pub angle_rad: f64,
}

/// One of the project's robot models.
pub(super) struct ArmModel {
    pub name: &'static str,
    pub urdf: &'static str,
    pub tcp_link: &'static str,
    /// TCP offset along the TCP link's z, m (the gripper's fingertips).
    pub tcp_offset_m: f64,
    pub joints: &'static [&'static str],
    /// Range drawn per joint, rad: within the URDF limits, and one turn for the
    /// ±360° joints of arm6, since a pick-and-place program does not wind a joint up.
    pub draw_rad: &'static [(f64, f64)],
    /// Largest acceleration a generated program asks of each joint, rad/s². URDF has
    /// no acceleration limit; where each figure comes from is said at the constant.
    pub acceleration_rad_s2: &'static [f64],
    /// The manufacturer's rated payload, kg: the cell's payload (gripper and part) is
    /// drawn up to it.
    pub max_payload_kg: f64,
    pub chart: [ChartRow; 3],
    /// Joint speed at which the chart applies, rad/s.
    pub chart_speed_rad_s: f64,
    /// Source of the chart, as the cell file's comment says it.
    pub chart_note: &'static str,
}

/// Universal Robots UR5/CB3 user manual, stopping distance and time, stop category 0,
/// 100 % extension, speed and payload (page 65): the published chart closest to both
/// arms. Both cells label it as a stand-in (README "Examples").
const UR5_CB3_CHART_NOTE: &str = "UR5/CB3 user manual, stop category 0, 100 % extension, speed and payload (p. 65)";

pub(super) const ARM6: ArmModel = ArmModel {
    name: "arm6",
    urdf: include_str!("../../../../examples/robots/arm6/arm6.urdf"),
    tcp_link: "tool0",
    tcp_offset_m: 0.12,
    joints: &[
        "shoulder_pan_joint",
        "shoulder_lift_joint",
        "elbow_joint",
        "wrist_1_joint",
        "wrist_2_joint",
        "wrist_3_joint",
    ],
    draw_rad: &[(-PI, PI), (-PI, 0.0), (-3.0, 3.0), (-PI, PI), (-PI, PI), (-PI, PI)],
    // Universal Robots publish no joint acceleration limit for the UR5e (their ROS
    // description, config/ur5e/joint_limits.yaml: "acceleration limits are not publicly
    // available"). 1.4 rad/s² is the default joint acceleration of URScript's `movej`
    // (The URScript Programming Language, module motion): what a UR program asks of
    // the leading joint unless told otherwise, so well within what the arm can do.
    acceleration_rad_s2: &[1.4; 6],
    // UR5e data sheet: 5 kg payload.
    max_payload_kg: 5.0,
    chart: [
        ChartRow { joint: "shoulder_pan_joint", time_s: 0.244, angle_rad: 0.31 },
        ChartRow { joint: "shoulder_lift_joint", time_s: 0.530, angle_rad: 0.70 },
        ChartRow { joint: "elbow_joint", time_s: 0.164, angle_rad: 0.22 },
    ],
    // 183 °/s, the chart's joint speed.
    chart_speed_rad_s: 3.194,
    chart_note: UR5_CB3_CHART_NOTE,
};

pub(super) const ARM7: ArmModel = ArmModel {
    name: "arm7",
    urdf: include_str!("../../../../examples/robots/arm7/arm7.urdf"),
    tcp_link: "flange",
    tcp_offset_m: 0.1034,
    joints: &["joint1", "joint2", "joint3", "joint4", "joint5", "joint6", "joint7"],
    // Franka's limits less 0.05 rad, so that rounding never leaves them.
    draw_rad: &[
        (-2.85, 2.85),
        (-1.71, 1.71),
        (-2.85, 2.85),
        (-3.02, -0.12),
        (-2.85, 2.85),
        (0.03, 3.70),
        (-2.85, 2.85),
    ],
    // Franka Emika's joint acceleration limits of the Panda ("Robot and interface
    // specifications", https://frankaemika.github.io/docs/control_parameters.html).
    acceleration_rad_s2: &[15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0],
    // Franka Emika Panda data sheet: 3 kg payload.
    max_payload_kg: 3.0,
    chart: [
        ChartRow { joint: "joint1", time_s: 0.244, angle_rad: 0.31 },
        ChartRow { joint: "joint2", time_s: 0.530, angle_rad: 0.70 },
        ChartRow { joint: "joint4", time_s: 0.164, angle_rad: 0.22 },
    ],
    // Franka publishes no stopping chart: the UR5 chart is taken at arm7's top joint
    // speed (2.175 rad/s), which claims the UR5's stop from a lower speed and so can
    // only lengthen the stop at any speed.
    chart_speed_rad_s: 2.175,
    chart_note: "no Panda chart is published; stand-in: the UR5/CB3 user manual, stop category 0, 100 % extension, speed and payload (p. 65), at arm7's top joint speed",
};

pub(super) const ARMS: [&ArmModel; 2] = [&ARM6, &ARM7];
