//! The robot's safety controller (docs/risk-model.md §10.4): what a TCP speed zone can
//! really be on it. A zone counts only where the controller can carry it out: its
//! position tolerance narrows what the zone holds, its speed tolerance raises the speed
//! the risk is assessed at, its shapes, zone count and signal switching bound what a
//! measures file may ask for, and its joint acceleration sets how long the program takes
//! to slow down before a zone and speed up after it.
//!
//! The cell file's `safety_controller:` section names a preset and may override any of
//! its figures; [`ControllerProfile`] is the result, carried by the loaded cell.

use serde::{Deserialize, Serialize};

use crate::geometry::FloorRect;
use crate::zone::{TcpZone, ZONE_MAX_HEIGHT_M};

/// Most zones a controller profile (and `measures.tcp_zone.max_zones`) may take: each
/// zone widens every frame's TCP row of the decision process's observation.
pub const MAX_ZONES: usize = 16;

/// The published profiles a cell may start from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Preset {
    /// A conservative controller of unknown make: the tightest published figures.
    #[default]
    Generic,
    /// Universal Robots e-Series (UR3e, UR5e, UR10e, UR16e, UR20, UR30).
    UrESeries,
    /// KUKA SafeOperation on a KR C4 controller.
    KukaSafeoperation,
}

impl Preset {
    pub fn name(self) -> &'static str {
        match self {
            Preset::Generic => "generic",
            Preset::UrESeries => "ur_e_series",
            Preset::KukaSafeoperation => "kuka_safeoperation",
        }
    }
}

/// A zone shape the controller monitors. riskrl writes every zone as an axis-aligned
/// box; a half-space is a box that reaches the cell's bounds on all sides but one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ZoneShape {
    Box,
    HalfSpace,
}

/// What a zone switched by a safety signal (a zone with an `active` window) covers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SwitchedZones {
    /// The controller takes no switched zones: every zone is triggered by position.
    None,
    /// A safe input enables one box (KUKA's monitoring spaces, FANUC DCS, Doosan).
    Box,
    /// A safe input switches the reduced limits for the whole robot (UR's Reduced mode).
    WholeCell,
}

/// A point whose speed the controller limits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MonitoredPoint {
    /// The tool centre point (`robot.tcp`).
    Tcp,
    /// The origin of the TCP's link.
    Flange,
    /// The origin of `safety_controller.elbow_link`.
    Elbow,
}

impl MonitoredPoint {
    pub fn name(self) -> &'static str {
        match self {
            MonitoredPoint::Tcp => "TCP",
            MonitoredPoint::Flange => "flange",
            MonitoredPoint::Elbow => "elbow",
        }
    }
}

/// The `safety_controller:` section as written: a preset and any figure overridden.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SafetyControllerSpec {
    pub preset: Preset,
    /// m
    #[serde(rename = "position_tolerance")]
    pub position_tolerance_m: Option<f64>,
    /// m/s
    #[serde(rename = "speed_tolerance")]
    pub speed_tolerance_mps: Option<f64>,
    /// m
    #[serde(rename = "min_zone_edge")]
    pub min_zone_edge_m: Option<f64>,
    pub zone_shapes: Option<Vec<ZoneShape>>,
    pub max_zones: Option<usize>,
    pub switched_zones: Option<SwitchedZones>,
    /// s
    #[serde(rename = "switch_transition_time")]
    pub switch_transition_s: Option<f64>,
    pub monitored_points: Option<Vec<MonitoredPoint>>,
    pub elbow_link: Option<String>,
    /// rad/s²
    #[serde(rename = "joint_acceleration")]
    pub joint_acceleration_rad_s2: Option<f64>,
}

/// The safety controller's figures, resolved from the preset and the cell's overrides.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ControllerProfile {
    pub preset: Preset,
    /// How far the TCP may be from where the controller believes it is, m: a zone holds
    /// the TCP only where the path lies this far inside it.
    pub position_tolerance_m: f64,
    /// How far above its limit a monitored point may move before the controller acts,
    /// m/s: the risk in a zone is assessed at limit + tolerance.
    pub speed_tolerance_mps: f64,
    /// Smallest edge of a zone, m.
    pub min_zone_edge_m: f64,
    pub zone_shapes: Vec<ZoneShape>,
    pub max_zones: usize,
    pub switched_zones: SwitchedZones,
    /// From the safety PLC's switch to the limits in force, s: sensor or program signal,
    /// the PLC's logic and output, and the controller's own transition.
    pub switch_transition_s: f64,
    pub monitored_points: Vec<MonitoredPoint>,
    pub elbow_link: Option<String>,
    /// The joint acceleration the program may use to slow down and speed up, rad/s².
    pub joint_acceleration_rad_s2: f64,
    /// Keys of `safety_controller` the cell set itself.
    pub overridden: Vec<&'static str>,
}

/// UR e-Series' published tolerances (user manual, "Safety-related Functions and
/// Interfaces"): safety planes 40 mm, speed 50 mm/s. No other vendor publishes either
/// figure, so the generic profile and KUKA's take these as their floor.
const UR_POSITION_TOLERANCE_M: f64 = 0.040;
const UR_SPEED_TOLERANCE_MPS: f64 = 0.050;
/// UR e-Series: a safety input takes up to 500 ms before the Reduced limits apply; the
/// cell's safety PLC adds its own chain, 56 ms in SICK's Flexi Classic example (input,
/// logic, relay output).
const SWITCH_TRANSITION_S: f64 = 0.5 + 0.056;
/// URScript's default joint acceleration of `movej` (a = 1.4 rad/s²): what a program
/// written without tuning uses to change speed.
const JOINT_ACCELERATION_RAD_S2: f64 = 1.4;
/// riskrl's choice for a generic controller: a zone must fit the TCP path with the
/// position tolerance on both sides (80 mm) and a margin of 20 mm.
const GENERIC_MIN_ZONE_EDGE_M: f64 = 0.100;

impl ControllerProfile {
    pub fn preset(preset: Preset) -> ControllerProfile {
        let base = ControllerProfile {
            preset,
            position_tolerance_m: UR_POSITION_TOLERANCE_M,
            speed_tolerance_mps: UR_SPEED_TOLERANCE_MPS,
            min_zone_edge_m: GENERIC_MIN_ZONE_EDGE_M,
            zone_shapes: vec![ZoneShape::Box, ZoneShape::HalfSpace],
            // The fewest any of the presets below takes (UR's eight planes).
            max_zones: 8,
            switched_zones: SwitchedZones::Box,
            switch_transition_s: SWITCH_TRANSITION_S,
            // Every speed-monitoring controller limits the TCP; limiting more points is
            // a property of the make, not to be assumed.
            monitored_points: vec![MonitoredPoint::Tcp],
            elbow_link: None,
            joint_acceleration_rad_s2: JOINT_ACCELERATION_RAD_S2,
            overridden: Vec::new(),
        };
        match preset {
            Preset::Generic => base,
            // Trigger planes (half-spaces), eight of them; a safety input switches the
            // Reduced limits for the whole robot; the limit acts at the elbow, the
            // flange and the tool.
            Preset::UrESeries => ControllerProfile {
                min_zone_edge_m: 2.0 * UR_POSITION_TOLERANCE_M,
                zone_shapes: vec![ZoneShape::HalfSpace],
                max_zones: 8,
                switched_zones: SwitchedZones::WholeCell,
                monitored_points: vec![MonitoredPoint::Tcp, MonitoredPoint::Flange, MonitoredPoint::Elbow],
                ..base
            },
            // 16 monitoring spaces (cuboids), each enabled by a safe input.
            Preset::KukaSafeoperation => ControllerProfile { zone_shapes: vec![ZoneShape::Box], max_zones: 16, ..base },
        }
    }

    /// The profile of a cell's `safety_controller:` section; the error is (key, message).
    pub fn resolve(spec: &SafetyControllerSpec) -> Result<ControllerProfile, (String, String)> {
        let mut p = ControllerProfile::preset(spec.preset);
        let mut set = |key: &'static str, present: bool| {
            if present {
                p.overridden.push(key);
            }
        };
        set("position_tolerance", spec.position_tolerance_m.is_some());
        set("speed_tolerance", spec.speed_tolerance_mps.is_some());
        set("min_zone_edge", spec.min_zone_edge_m.is_some());
        set("zone_shapes", spec.zone_shapes.is_some());
        set("max_zones", spec.max_zones.is_some());
        set("switched_zones", spec.switched_zones.is_some());
        set("switch_transition_time", spec.switch_transition_s.is_some());
        set("monitored_points", spec.monitored_points.is_some());
        set("joint_acceleration", spec.joint_acceleration_rad_s2.is_some());
        fn err<T>(key: &str, msg: String) -> Result<T, (String, String)> {
            Err((format!("safety_controller.{key}"), msg))
        }
        let length = |key: &str, v: Option<f64>, lo: f64, hi: f64| -> Result<Option<f64>, (String, String)> {
            match v {
                Some(x) if !(lo..=hi).contains(&x) => err(key, format!("lies in [{lo}, {hi}], got {x}")),
                _ => Ok(v),
            }
        };
        if let Some(v) = length("position_tolerance", spec.position_tolerance_m, 0.0, 0.5)? {
            p.position_tolerance_m = v;
        }
        if let Some(v) = length("speed_tolerance", spec.speed_tolerance_mps, 0.0, 1.0)? {
            p.speed_tolerance_mps = v;
        }
        if let Some(v) = length("min_zone_edge", spec.min_zone_edge_m, 0.0, 2.5)? {
            p.min_zone_edge_m = v;
        }
        if let Some(v) = length("switch_transition_time", spec.switch_transition_s, 0.0, 10.0)? {
            p.switch_transition_s = v;
        }
        if let Some(v) = length("joint_acceleration", spec.joint_acceleration_rad_s2, 1e-3, 1e3)? {
            p.joint_acceleration_rad_s2 = v;
        }
        if let Some(shapes) = &spec.zone_shapes {
            if shapes.is_empty() {
                return err("zone_shapes", "name at least one of `box`, `half_space`".into());
            }
            p.zone_shapes = shapes.clone();
        }
        if let Some(n) = spec.max_zones {
            if n > MAX_ZONES {
                return err("max_zones", format!("at most {} zones, got {n}", MAX_ZONES));
            }
            p.max_zones = n;
        }
        if let Some(s) = spec.switched_zones {
            p.switched_zones = s;
        }
        if let Some(points) = &spec.monitored_points {
            if !points.contains(&MonitoredPoint::Tcp) {
                return err("monitored_points", "a speed-monitoring controller limits the TCP: list `tcp`".into());
            }
            p.monitored_points = points.clone();
        }
        p.elbow_link = spec.elbow_link.clone();
        Ok(p)
    }

    /// Does the controller monitor zones of this shape?
    pub fn allows(&self, shape: ZoneShape) -> bool {
        self.zone_shapes.contains(&shape)
    }

    /// One line for reports: the profile and where its figures come from.
    pub fn describe(&self) -> String {
        let shapes: Vec<&str> = self
            .zone_shapes
            .iter()
            .map(|s| match s {
                ZoneShape::Box => "boxes",
                ZoneShape::HalfSpace => "half-spaces",
            })
            .collect();
        let switched = match self.switched_zones {
            SwitchedZones::None => "no zones switched by a safety signal".to_string(),
            SwitchedZones::Box => {
                format!(
                    "zones switched by a safety signal, {} s to take effect",
                    crate::text::fixed(self.switch_transition_s, 3)
                )
            }
            SwitchedZones::WholeCell => format!(
                "a safety signal switches the reduced limits for the whole robot, {} s to take effect",
                crate::text::fixed(self.switch_transition_s, 3)
            ),
        };
        let points: Vec<&str> = self.monitored_points.iter().map(|p| p.name()).collect();
        let overridden = if self.overridden.is_empty() {
            String::new()
        } else {
            format!("; set in the cell: {}", self.overridden.join(", "))
        };
        format!(
            "safety controller `{}`: position tolerance {} mm, speed tolerance {} mm/s, zones of {} (at most {}, edges of at least {} mm), {switched}; speed limited at the {}; slowing at {} rad/s²{overridden}",
            self.preset.name(),
            crate::text::fixed(self.position_tolerance_m * 1000.0, 0),
            crate::text::fixed(self.speed_tolerance_mps * 1000.0, 0),
            shapes.join(" or "),
            self.max_zones,
            crate::text::fixed(self.min_zone_edge_m * 1000.0, 0),
            points.join(", "),
            crate::text::fixed(self.joint_acceleration_rad_s2, 2),
        )
    }
}

/// The space a zone may fill: the grid in x and y, the floor to [`ZONE_MAX_HEIGHT_M`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ZoneBounds {
    pub min_m: [f64; 3],
    pub max_m: [f64; 3],
}

impl ZoneBounds {
    pub fn of_floor(floor: FloorRect) -> ZoneBounds {
        ZoneBounds { min_m: [floor.min[0], floor.min[1], 0.0], max_m: [floor.max[0], floor.max[1], ZONE_MAX_HEIGHT_M] }
    }
}

/// Faces within this distance of the bounds lie on them (a file's millimetre rounding).
const ON_BOUND_M: f64 = 1e-6;

/// The faces of `zone` that lie inside the bounds (not on them), as (axis, upper side).
pub fn inner_faces(zone: &TcpZone, bounds: &ZoneBounds) -> Vec<(usize, bool)> {
    let mut out = Vec::new();
    for k in 0..3 {
        if zone.min_m[k] > bounds.min_m[k] + ON_BOUND_M {
            out.push((k, false));
        }
        if zone.max_m[k] < bounds.max_m[k] - ON_BOUND_M {
            out.push((k, true));
        }
    }
    out
}

/// The shape the controller would monitor `zone` as: a half-space when it reaches the
/// bounds on all sides but at most one.
pub fn shape_of(zone: &TcpZone, bounds: &ZoneBounds) -> ZoneShape {
    if inner_faces(zone, bounds).len() <= 1 { ZoneShape::HalfSpace } else { ZoneShape::Box }
}

/// How the controller monitors `zone`: as a box where it takes boxes and the zone has
/// more than one face inside the cell (or it takes no half-spaces), else as the
/// half-space of its one plane (no plane: the whole cell).
pub fn monitored_shape(zone: &TcpZone, profile: &ControllerProfile, bounds: &ZoneBounds) -> ZoneShape {
    let boxed = shape_of(zone, bounds) == ZoneShape::Box || !profile.allows(ZoneShape::HalfSpace);
    if profile.allows(ZoneShape::Box) && boxed { ZoneShape::Box } else { ZoneShape::HalfSpace }
}

/// Why the controller cannot carry out `zone`, if it cannot: an edge below the smallest,
/// a shape it does not monitor, a window where it switches no zones, or a switched zone
/// short of the whole cell where a signal switches the whole robot.
pub fn nonconformity(zone: &TcpZone, profile: &ControllerProfile, bounds: &ZoneBounds) -> Option<String> {
    const AXES: [&str; 3] = ["x", "y", "z"];
    for k in 0..3 {
        let edge = zone.max_m[k] - zone.min_m[k];
        if edge < profile.min_zone_edge_m - ON_BOUND_M {
            return Some(format!(
                "its {} edge is {} mm, below the {} mm the safety controller `{}` can monitor (`safety_controller.min_zone_edge`)",
                AXES[k],
                crate::text::fixed(edge * 1000.0, 0),
                crate::text::fixed(profile.min_zone_edge_m * 1000.0, 0),
                profile.preset.name()
            ));
        }
    }
    let shape = shape_of(zone, bounds);
    if shape == ZoneShape::Box && !profile.allows(ZoneShape::Box) {
        return Some(format!(
            "it is a box ({} faces inside the cell), but the safety controller `{}` monitors only half-spaces (one plane; `safety_controller.zone_shapes`)",
            inner_faces(zone, bounds).len(),
            profile.preset.name()
        ));
    }
    if let Some([a, b]) = zone.active_s {
        match profile.switched_zones {
            SwitchedZones::None => {
                return Some(format!(
                    "it has an `active` window [{}, {}] s, but the safety controller `{}` switches no zone by a safety signal (`safety_controller.switched_zones`)",
                    crate::text::number(a),
                    crate::text::number(b),
                    profile.preset.name()
                ));
            }
            SwitchedZones::WholeCell if !inner_faces(zone, bounds).is_empty() => {
                return Some(format!(
                    "it has an `active` window, and a safety signal on the safety controller `{}` switches the reduced limits for the whole robot: a switched zone must span the whole cell",
                    profile.preset.name()
                ));
            }
            _ => {}
        }
    }
    None
}

/// The nearest zone to `zone` that the controller can carry out, for proposers: a
/// window dropped where no zone is switched (or the zone spread over the whole cell
/// where a signal switches the whole robot), a box turned into the half-space of its
/// face that leaves the least volume, and edges grown to the smallest one about their
/// middle, kept inside the bounds. Already conforming zones are returned as they are.
pub fn fit_zone(zone: &TcpZone, profile: &ControllerProfile, bounds: &ZoneBounds) -> TcpZone {
    let mut z = *zone;
    if z.active_s.is_some() {
        match profile.switched_zones {
            SwitchedZones::None => z.active_s = None,
            SwitchedZones::WholeCell => {
                z.min_m = bounds.min_m;
                z.max_m = bounds.max_m;
            }
            SwitchedZones::Box => {}
        }
    }
    if !profile.allows(ZoneShape::Box) && shape_of(&z, bounds) == ZoneShape::Box {
        let half_space = |(axis, upper): (usize, bool)| {
            let mut h =
                TcpZone { min_m: bounds.min_m, max_m: bounds.max_m, active_s: z.active_s, speed_limit_mps: None };
            if upper {
                h.max_m[axis] = z.max_m[axis];
            } else {
                h.min_m[axis] = z.min_m[axis];
            }
            h
        };
        if let Some(best) =
            inner_faces(&z, bounds).into_iter().map(half_space).min_by(|a, b| a.volume_m3().total_cmp(&b.volume_m3()))
        {
            z = best;
        }
    }
    // Grown in whole millimetres, as measures files are written, so that rounding
    // cannot take an edge below the smallest again.
    let mm = |v: f64| (v * 1000.0).round() / 1000.0;
    for k in 0..3 {
        let span = bounds.max_m[k] - bounds.min_m[k];
        let edge = ((profile.min_zone_edge_m * 1000.0).ceil() / 1000.0).min(span);
        if z.max_m[k] - z.min_m[k] < edge - ON_BOUND_M {
            let mid = (z.min_m[k] + z.max_m[k]) / 2.0;
            let lo = mm(mid - edge / 2.0).clamp(bounds.min_m[k], bounds.max_m[k] - edge);
            z.min_m[k] = lo;
            z.max_m[k] = (lo + edge).min(bounds.max_m[k]);
        }
    }
    z
}

/// One plane of a half-space zone: the limits hold on the `inside` side of
/// `axis` = `at_m`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Plane {
    pub axis: &'static str,
    #[serde(rename = "at")]
    pub at_m: f64,
    /// `above` (the zone is where the coordinate is larger) or `below`.
    pub inside: &'static str,
}

/// When a zone's limits are in force.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Trigger {
    /// Whenever the controller sees the TCP inside the zone.
    Position,
    /// Switched by a safety signal from the cell's safety PLC, on the programmed
    /// timeline: on at `on_s`, off at `off_s`; the limits are certain to be in force
    /// from `on_s` + the transition time, and may stay until `off_s` + it.
    Signal { on_s: f64, off_s: f64, in_force_from_s: f64 },
}

/// What to configure on the safety controller for one zone.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ZoneSetting {
    /// How the controller monitors it.
    pub shape: ZoneShape,
    /// The box to configure (for a half-space, the part of the cell it covers), m.
    #[serde(rename = "min")]
    pub min_m: [f64; 3],
    #[serde(rename = "max")]
    pub max_m: [f64; 3],
    /// The plane of a half-space; none for a box or the whole cell.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plane: Option<Plane>,
    /// The speed limit at every monitored point, m/s.
    pub speed_limit_mps: f64,
    pub monitored_points: Vec<MonitoredPoint>,
    pub trigger: Trigger,
    /// The position tolerance the zone was judged with: the TCP path is this far
    /// inside the configured faces wherever the limit is credited, m.
    pub position_tolerance_m: f64,
}

impl ZoneSetting {
    pub fn new(zone: &TcpZone, speed_limit_mps: f64, profile: &ControllerProfile, bounds: &ZoneBounds) -> ZoneSetting {
        const AXES: [&str; 3] = ["x", "y", "z"];
        let inner = inner_faces(zone, bounds);
        let shape = monitored_shape(zone, profile, bounds);
        let plane = match (shape, inner.as_slice()) {
            (ZoneShape::HalfSpace, [(axis, upper)]) => Some(Plane {
                axis: AXES[*axis],
                at_m: if *upper { zone.max_m[*axis] } else { zone.min_m[*axis] },
                inside: if *upper { "below" } else { "above" },
            }),
            _ => None,
        };
        let trigger = match zone.active_s {
            None => Trigger::Position,
            Some([a, b]) => Trigger::Signal { on_s: a, off_s: b, in_force_from_s: a + profile.switch_transition_s },
        };
        ZoneSetting {
            shape,
            min_m: zone.min_m,
            max_m: zone.max_m,
            plane,
            speed_limit_mps,
            monitored_points: profile.monitored_points.clone(),
            trigger,
            position_tolerance_m: profile.position_tolerance_m,
        }
    }

    /// The setting in words, as the reports print it.
    pub fn describe(&self) -> String {
        use crate::text::fixed;
        let mm = |m: f64| fixed(m * 1000.0, 0);
        let place = match (&self.plane, self.shape) {
            (Some(p), _) => format!("safety plane {} = {} m, limits {} it", p.axis, fixed(p.at_m, 3), p.inside),
            (None, ZoneShape::HalfSpace) => "the whole cell".to_string(),
            (None, ZoneShape::Box) => format!("box {}", crate::text::box_extent(&self.min_m, &self.max_m, 3)),
        };
        let points: Vec<&str> = self.monitored_points.iter().map(|p| p.name()).collect();
        let trigger = match self.trigger {
            Trigger::Position => "whenever the TCP is inside".to_string(),
            Trigger::Signal { on_s, off_s, in_force_from_s } => format!(
                "switched by the safety PLC on at {} s and off at {} s of the programmed cycle (in force from {} s)",
                fixed(on_s, 2),
                fixed(off_s, 2),
                fixed(in_force_from_s, 2)
            ),
        };
        format!(
            "configure {place}: speed limit {} mm/s at the {}, {trigger}; credited where the TCP path is at least {} mm inside",
            mm(self.speed_limit_mps),
            points.join(", "),
            mm(self.position_tolerance_m)
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bounds() -> ZoneBounds {
        ZoneBounds { min_m: [-1.0, -1.0, 0.0], max_m: [1.0, 1.0, 2.5] }
    }

    fn zone(min_m: [f64; 3], max_m: [f64; 3]) -> TcpZone {
        TcpZone { min_m, max_m, active_s: None, speed_limit_mps: None }
    }

    #[test]
    fn presets_carry_the_published_figures() {
        let ur = ControllerProfile::preset(Preset::UrESeries);
        assert_eq!(ur.position_tolerance_m, 0.040);
        assert_eq!(ur.speed_tolerance_mps, 0.050);
        assert_eq!(ur.switch_transition_s, 0.556);
        assert_eq!(ur.zone_shapes, vec![ZoneShape::HalfSpace]);
        assert_eq!(ur.switched_zones, SwitchedZones::WholeCell);
        let kuka = ControllerProfile::preset(Preset::KukaSafeoperation);
        assert_eq!(kuka.max_zones, 16);
        assert_eq!(kuka.zone_shapes, vec![ZoneShape::Box]);
        let generic = ControllerProfile::preset(Preset::Generic);
        assert_eq!(generic.min_zone_edge_m, 0.1);
        assert_eq!(generic.monitored_points, vec![MonitoredPoint::Tcp]);
    }

    #[test]
    fn overrides_replace_the_preset_and_are_listed() {
        let spec =
            SafetyControllerSpec { preset: Preset::UrESeries, position_tolerance_m: Some(0.02), ..Default::default() };
        let p = ControllerProfile::resolve(&spec).unwrap();
        assert_eq!(p.position_tolerance_m, 0.02);
        assert_eq!(p.overridden, vec!["position_tolerance"]);
        let bad = SafetyControllerSpec { speed_tolerance_mps: Some(-0.1), ..Default::default() };
        assert_eq!(ControllerProfile::resolve(&bad).unwrap_err().0, "safety_controller.speed_tolerance");
        let no_tcp = SafetyControllerSpec { monitored_points: Some(vec![MonitoredPoint::Elbow]), ..Default::default() };
        assert_eq!(ControllerProfile::resolve(&no_tcp).unwrap_err().0, "safety_controller.monitored_points");
    }

    #[test]
    fn a_half_space_reaches_the_bounds_on_all_sides_but_one() {
        assert_eq!(shape_of(&zone([-1.0, -1.0, 0.0], [0.2, 1.0, 2.5]), &bounds()), ZoneShape::HalfSpace);
        assert_eq!(shape_of(&zone([-1.0, -1.0, 0.0], [0.2, 0.5, 2.5]), &bounds()), ZoneShape::Box);
    }

    #[test]
    fn small_boxes_and_windows_are_named_as_the_controller_refuses_them() {
        let generic = ControllerProfile::preset(Preset::Generic);
        let small = zone([0.0, 0.0, 0.0], [0.05, 0.5, 0.5]);
        assert!(nonconformity(&small, &generic, &bounds()).unwrap().contains("x edge is 50 mm"));
        let ur = ControllerProfile::preset(Preset::UrESeries);
        let boxed = zone([0.0, 0.0, 0.0], [0.5, 0.5, 0.5]);
        assert!(nonconformity(&boxed, &ur, &bounds()).unwrap().contains("only half-spaces"));
        let windowed = TcpZone { active_s: Some([0.0, 1.0]), ..zone([-1.0, -1.0, 0.0], [0.5, 1.0, 2.5]) };
        assert!(nonconformity(&windowed, &ur, &bounds()).unwrap().contains("whole cell"));
        let none = ControllerProfile { switched_zones: SwitchedZones::None, ..generic.clone() };
        let windowed_box = TcpZone { active_s: Some([0.0, 1.0]), ..boxed };
        assert!(nonconformity(&windowed_box, &none, &bounds()).unwrap().contains("no zone by a safety signal"));
        assert_eq!(nonconformity(&windowed_box, &generic, &bounds()), None);
    }

    #[test]
    fn fitting_gives_a_zone_the_controller_takes() {
        let ur = ControllerProfile::preset(Preset::UrESeries);
        let generic = ControllerProfile::preset(Preset::Generic);
        // A box near the +x side: its half-spaces hold 2 · 2 · 2.5 = 10 m³ less what lies
        // beyond each face; the least is x >= 0.6, 0.4 · 2 · 2.5 = 2 m³ (z <= 0.7 holds 2.8).
        let boxed = zone([0.6, -0.2, 0.1], [0.9, 0.3, 0.7]);
        let fitted = fit_zone(&boxed, &ur, &bounds());
        assert_eq!(nonconformity(&fitted, &ur, &bounds()), None);
        assert_eq!(fitted.min_m, [0.6, -1.0, 0.0]);
        assert_eq!(fitted.max_m, [1.0, 1.0, 2.5]);
        // A 15 mm edge grows to 100 mm about its middle; at the bound it shifts inside.
        let thin = zone([0.5, 0.9925, 0.2], [0.7, 1.0, 0.4]);
        let grown = fit_zone(&thin, &generic, &bounds());
        assert!((grown.max_m[1] - grown.min_m[1] - 0.1).abs() < 1e-12);
        assert_eq!(grown.max_m[1], 1.0);
        assert_eq!(nonconformity(&grown, &generic, &bounds()), None);
        // Conforming zones are kept as they are.
        let fine = zone([0.0, 0.0, 0.0], [0.3, 0.3, 0.3]);
        assert_eq!(fit_zone(&fine, &generic, &bounds()), fine);
        let ws = TcpZone { active_s: Some([1.0, 2.0]), ..fine };
        // Where no zone is switched, the window goes: the zone holds whenever the TCP is in it.
        let none = ControllerProfile { switched_zones: SwitchedZones::None, ..generic.clone() };
        assert_eq!(fit_zone(&ws, &none, &bounds()), fine);
        let spread = fit_zone(&ws, &ur, &bounds());
        assert_eq!((spread.min_m, spread.max_m, spread.active_s), (bounds().min_m, bounds().max_m, Some([1.0, 2.0])));
    }
}
