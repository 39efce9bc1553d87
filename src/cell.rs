//! The cell file (schema version 1, README "The cell file"): serde types, loading and validation.
//!
//! Loading goes in three steps so that every refusal names the key that is wrong:
//! the YAML is parsed into a generic tree (syntax errors, with line and column), the
//! tree is scanned for NaN and infinities, and only then is it deserialized into the
//! typed [`CellFile`] through `serde_path_to_error`, which records the key path of a
//! type error or an unknown key. [`Cell::load`] then applies the semantic rules of §2
//! that need more than one value at a time (polygons, grid bounds, budgets, ...).
//! Rules that need the URDF (joint names, limits, link names) are checked when the
//! robot is loaded (`robot.rs`, `scene.rs`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::body::{BodyModel, BodyRegion, RegionOverride};
use crate::error::{InputError, did_you_mean};
use crate::geometry::{FloorPoint, FloorRect, bounding_rect, polygon_defect};
use crate::limits::Iso13855Edition;
use crate::text::{number, quote};

/// Longest reach a body-region override may give, m (a standing adult reaches about
/// 0.85 m with the hand).
pub const MAX_REACH_M: f64 = 3.0;

/// Largest payload or moving mass a cell may give, kg. The heaviest collaborative robots
/// weigh about a tonne with everything (FANUC CR-35iA: 990 kg arm, 35 kg payload); a
/// larger figure is a typing error (grams for kilograms) and would make every contact
/// look equally fatal.
pub const MAX_ROBOT_MASS_KG: f64 = 1000.0;

/// Highest point of a workstation a cell may give, m: the robot's base, the top of a
/// component. The tallest production halls are some tens of metres high; a bigger
/// number is a unit mistake (millimetres) or a typo such as 1e308.
pub const MAX_HEIGHT_M: f64 = 100.0;

/// Largest clearance a person may need to pass, m. ISO 13854:2017 (Table 1) gives
/// 500 mm as the gap the whole body needs, a clearance of 0.25 m; a radius over 1 m
/// would ask for a gap of 2 m, four times that: a unit mistake.
pub const MAX_CLEARANCE_M: f64 = 1.0;

/// The range of `robot.contact_area`, m². ISO/TS 15066's pressure limits were
/// measured with a 1.4 × 1.4 cm probe (Annex A); an area under 1 mm² is a needle's
/// point and over 1 m² more than any body region, so either is a unit mistake.
pub const CONTACT_AREA_RANGE_M2: [f64; 2] = [1e-6, 1.0];

/// Most actions of one episode of the decision process (`measures.max_actions`):
/// every measure takes two actions or more, and no cell needs a hundred measures.
/// Each action adds a token to the policy's observation and a step to the search.
pub const MAX_ACTIONS: usize = 256;

/// Most TCP zones (`measures.tcp_zone.max_zones`, `safety_controller.max_zones`) a
/// proposer may build, and most points of one barrier (`measures.*.max_points`).
pub use crate::controller::MAX_ZONES;
pub const MAX_BARRIER_POINTS: usize = 64;

/// The only schema version this build reads.
pub const SCHEMA_VERSION: u32 = 1;

/// Grid of the floor (`grid` of the cell file).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridSpec {
    /// Floor x, y of the lower-left corner, m.
    #[serde(rename = "origin")]
    pub origin_m: FloorPoint,
    /// Extent in x and y, m.
    #[serde(rename = "size")]
    pub size_m: [f64; 2],
    /// Edge of one square cell, m.
    #[serde(rename = "cell")]
    pub cell_m: f64,
}

/// A pose given as translation (m) and roll-pitch-yaw (rad), URDF convention.
#[derive(Debug, Clone, Copy, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct PoseSpec {
    #[serde(default, rename = "xyz")]
    pub xyz_m: [f64; 3],
    #[serde(default, rename = "rpy")]
    pub rpy_rad: [f64; 3],
}

/// The tool centre point: an offset in a link's frame.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TcpSpec {
    pub link: String,
    #[serde(default, rename = "xyz")]
    pub xyz_m: [f64; 3],
}

/// Which URDF geometry is the robot's surface.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum GeometryKind {
    #[default]
    Collision,
    Visual,
}

impl GeometryKind {
    pub fn name(self) -> &'static str {
        match self {
            GeometryKind::Collision => "collision",
            GeometryKind::Visual => "visual",
        }
    }
    pub fn other(self) -> GeometryKind {
        match self {
            GeometryKind::Collision => GeometryKind::Visual,
            GeometryKind::Visual => GeometryKind::Collision,
        }
    }
}

/// `moving_mass`: a number of kilograms, or `auto`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MovingMass {
    /// Sum of the URDF masses of the links moved by the first movable joint on the chain from the root to the TCP link.
    Auto,
    Kg(f64),
}

impl<'de> Deserialize<'de> for MovingMass {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Repr {
            Kg(f64),
            Word(String),
        }
        match Repr::deserialize(d) {
            Ok(Repr::Kg(kg)) => Ok(MovingMass::Kg(kg)),
            Ok(Repr::Word(w)) if w == "auto" => Ok(MovingMass::Auto),
            _ => Err(serde::de::Error::custom("expected a mass in kg or `auto`")),
        }
    }
}

/// Braking data of one joint from the manufacturer's stopping charts (category 1
/// stop, ISO 10218-1 Annex B style), at `at_speed`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointStopSpec {
    /// Braking time at `at_speed`, s.
    #[serde(rename = "time")]
    pub time_s: f64,
    /// Braking angle at `at_speed`, rad (m for a prismatic joint).
    #[serde(rename = "angle")]
    pub angle_rad: f64,
    /// Joint speed the chart was measured at, rad/s.
    #[serde(rename = "at_speed")]
    pub at_speed_rad_s: f64,
}

/// The robot's stopping behaviour.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StoppingSpec {
    /// Where the charts come from (manual, page, stop category, conditions), in the
    /// user's words: the record quotes it, since the result is only as good as the data.
    #[serde(default)]
    pub source: Option<String>,
    /// Detection and controller time before braking starts, s.
    #[serde(rename = "reaction_time")]
    pub reaction_time_s: f64,
    /// Where `reaction_time` comes from (measured, datasheet, assumed), in the user's words.
    #[serde(default)]
    pub reaction_time_source: Option<String>,
    /// Charted joints by URDF joint name.
    pub joints: BTreeMap<String, JointStopSpec>,
}

/// `robot` block.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    pub urdf: PathBuf,
    #[serde(default)]
    pub base: PoseSpec,
    pub tcp: TcpSpec,
    #[serde(default)]
    pub geometry: GeometryKind,
    /// Values (rad or m) of movable joints that are not in the trajectory.
    #[serde(default)]
    pub hold: BTreeMap<String, f64>,
    #[serde(default)]
    pub allow_out_of_limits: bool,
    #[serde(default = "default_surface_points")]
    pub surface_points: usize,
    /// Seed of the surface sampling; the same seed gives the same points.
    #[serde(default)]
    pub seed: u64,
    /// Effective payload incl. tool and part (m_L), kg.
    #[serde(rename = "payload")]
    pub payload_kg: f64,
    pub moving_mass: MovingMass,
    /// Smallest robot contact area for the pressure limit, m².
    #[serde(default = "default_contact_area", rename = "contact_area")]
    pub contact_area_m2: f64,
    pub stopping: StoppingSpec,
}

fn default_surface_points() -> usize {
    1500
}
fn default_contact_area() -> f64 {
    1.0e-4
}

/// Joint-space interpolation between waypoints.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum Interpolation {
    #[default]
    Linear,
    /// C² cubic spline: natural at the ends of an open path, periodic for a cycle.
    Cubic,
}

/// `trajectory` block as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrajectorySpec {
    /// Joint names in column order. Optional with `csv`, whose header names them.
    #[serde(default)]
    pub joints: Vec<String>,
    /// Rows `[time, q1..qn]`.
    #[serde(default)]
    pub waypoints: Vec<Vec<f64>>,
    /// Alternative to `waypoints`: a CSV file with a header `time,<joint>,...`.
    #[serde(default)]
    pub csv: Option<PathBuf>,
    #[serde(default)]
    pub interpolation: Interpolation,
    #[serde(default = "default_frames")]
    pub frames: usize,
}

fn default_frames() -> usize {
    40
}

/// A cuboid component, m.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxSpec {
    #[serde(rename = "min")]
    pub min_m: [f64; 3],
    #[serde(rename = "max")]
    pub max_m: [f64; 3],
}

/// A vertical cylinder standing on the floor, m.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CylinderSpec {
    #[serde(rename = "center")]
    pub center_m: FloorPoint,
    #[serde(rename = "radius")]
    pub radius_m: f64,
    #[serde(rename = "height")]
    pub height_m: f64,
}

/// A component as written: exactly one of `box`, `cylinder`, `polygon` (+ `height`).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ComponentSpec {
    pub name: String,
    #[serde(default, rename = "box")]
    pub cuboid: Option<BoxSpec>,
    #[serde(default)]
    pub cylinder: Option<CylinderSpec>,
    #[serde(default)]
    pub polygon: Option<Vec<FloorPoint>>,
    #[serde(default, rename = "height")]
    pub height_m: Option<f64>,
}

/// A static workstation component (WC), validated.
#[derive(Debug, Clone)]
pub struct Component {
    pub name: String,
    pub shape: ComponentShape,
}

/// The solid of a component. All stand on the floor or float as boxes.
#[derive(Debug, Clone)]
pub enum ComponentShape {
    Cuboid(BoxSpec),
    Cylinder(CylinderSpec),
    /// A vertical prism from the floor to `height_m` over a simple polygon.
    Prism {
        polygon: Vec<FloorPoint>,
        height_m: f64,
    },
}

impl Component {
    /// Floor rectangle the component covers.
    pub fn floor_rect(&self) -> FloorRect {
        match &self.shape {
            ComponentShape::Cuboid(b) => FloorRect { min: [b.min_m[0], b.min_m[1]], max: [b.max_m[0], b.max_m[1]] },
            ComponentShape::Cylinder(c) => FloorRect {
                min: [c.center_m[0] - c.radius_m, c.center_m[1] - c.radius_m],
                max: [c.center_m[0] + c.radius_m, c.center_m[1] + c.radius_m],
            },
            ComponentShape::Prism { polygon, .. } => bounding_rect(polygon),
        }
    }
}

/// Where people enter the floor.
#[derive(Debug, Clone, PartialEq)]
pub enum Access {
    /// From anywhere outside the grid.
    Border,
    /// From these floor segments only.
    Segments(Vec<[FloorPoint; 2]>),
}

impl<'de> Deserialize<'de> for Access {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Repr {
            Word(String),
            Segments(Vec<[FloorPoint; 2]>),
        }
        match Repr::deserialize(d) {
            Ok(Repr::Word(w)) if w == "border" => Ok(Access::Border),
            Ok(Repr::Segments(s)) if !s.is_empty() => Ok(Access::Segments(s)),
            _ => Err(serde::de::Error::custom(
                "expected `border` or a non-empty list of entry segments [[x1, y1], [x2, y2]]",
            )),
        }
    }
}

fn default_access() -> Access {
    Access::Border
}

/// A type of person expected in the cell.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HumanType {
    #[serde(rename = "stature")]
    pub stature_m: f64,
    /// Knows the robot and its motion (trained operator) — affects avoidance.
    pub aware: bool,
}

/// `humans` block.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HumansSpec {
    /// Radius of free floor a person needs to pass, m.
    #[serde(rename = "clearance")]
    pub clearance_m: f64,
    #[serde(default = "default_access")]
    pub access: Access,
    pub types: BTreeMap<String, HumanType>,
}

/// How often a person is in an area (IEC 62061 Fr).
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Exposure {
    Hourly,
    Daily,
    Weekly,
    Yearly,
    Rare,
}

impl Exposure {
    /// The word of the cell file, as the reports print it.
    pub fn name(self) -> &'static str {
        match self {
            Exposure::Hourly => "hourly",
            Exposure::Daily => "daily",
            Exposure::Weekly => "weekly",
            Exposure::Yearly => "yearly",
            Exposure::Rare => "rare",
        }
    }
}

/// A reasonably foreseeable human area (RFHA).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AreaSpec {
    pub name: String,
    pub human: String,
    pub polygon: Vec<FloorPoint>,
    pub exposure: Exposure,
    /// Time window [t0, t1] of the cycle when the area is occupied, s; all cycle if absent.
    #[serde(default, rename = "during")]
    pub during_s: Option<[f64; 2]>,
}

/// A floor area that must stay reachable at every frame (MHAA).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MandatoryAccessSpec {
    pub name: String,
    pub polygon: Vec<FloorPoint>,
}

/// `risk.matrix`: `default` or an explicit table (rows Se 4..1, columns Cl bands).
#[derive(Debug, Clone, PartialEq)]
pub enum MatrixSpec {
    Default,
    Table([[u8; 5]; 4]),
}

impl<'de> Deserialize<'de> for MatrixSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Repr {
            Word(String),
            Table([[u8; 5]; 4]),
        }
        match Repr::deserialize(d) {
            Ok(Repr::Word(w)) if w == "default" => Ok(MatrixSpec::Default),
            Ok(Repr::Table(t)) => Ok(MatrixSpec::Table(t)),
            _ => Err(serde::de::Error::custom(
                "expected `default` or 4 rows (Se 4, 3, 2, 1) of 5 risk levels (Cl 3-4, 5-7, 8-10, 11-13, 14-15)",
            )),
        }
    }
}

/// `risk` block.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RiskSpec {
    /// Highest acceptable risk level, 0..5.
    #[serde(default = "default_acceptable")]
    pub acceptable: u8,
    #[serde(default = "default_matrix")]
    pub matrix: MatrixSpec,
    /// Whether the body model's permissible speeds are limits (`enforce`) or one
    /// factor among four (`matrix`).
    #[serde(default)]
    pub biomechanical_limits: BiomechanicalLimits,
    #[serde(default = "default_body_model")]
    pub body_model: String,
    /// Per-region changes to the body model, keyed by region id (`hand`, ...).
    #[serde(default)]
    pub body_overrides: BTreeMap<String, RegionOverride>,
}

/// `risk.biomechanical_limits`: how a contact above its permissible speed is rated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BiomechanicalLimits {
    /// The contact-limiting principle of ISO 10218-2:2025: a reasonably foreseeable
    /// contact faster than its permissible speed is unacceptable, whatever the matrix
    /// says (it is raised to the first unacceptable level).
    #[default]
    Enforce,
    /// The risk matrix alone decides (for procedures that use the matrix only).
    Matrix,
}

impl BiomechanicalLimits {
    pub fn name(self) -> &'static str {
        match self {
            BiomechanicalLimits::Enforce => "enforce",
            BiomechanicalLimits::Matrix => "matrix",
        }
    }
}

fn default_acceptable() -> u8 {
    2
}
fn default_matrix() -> MatrixSpec {
    MatrixSpec::Default
}
fn default_body_model() -> String {
    "iso-ts-15066".into()
}

impl RiskSpec {
    /// The body model with the cell's per-region overrides applied.
    pub fn body_model(&self, path: &Path) -> Result<BodyModel, InputError> {
        if self.body_model != "iso-ts-15066" {
            return Err(InputError::new(
                path,
                "risk.body_model",
                format!("unknown body model `{}`; the one available is `iso-ts-15066`", self.body_model),
            ));
        }
        let mut model = BodyModel::iso_ts_15066();
        for (id, change) in &self.body_overrides {
            let key = format!("risk.body_overrides.{id}");
            let Some(region) = BodyRegion::from_id(id) else {
                let hint = did_you_mean(id, BodyRegion::ALL.iter().map(|r| r.id()))
                    .map(|h| format!(" (did you mean `{h}`?)"))
                    .unwrap_or_default();
                return Err(InputError::new(path, key, format!("unknown body region `{id}`{hint}")));
            };
            if change.reach_m.is_some_and(|r| r > MAX_REACH_M) {
                return Err(InputError::new(
                    path,
                    format!("{key}.reach_m"),
                    format!("a reach over {MAX_REACH_M} m is not a person's"),
                ));
            }
            model = model
                .with_override(region, change)
                .map_err(|e| InputError::new(path, format!("{key}.{}", e.field), e.to_string()))?;
        }
        Ok(model)
    }
}

impl Default for RiskSpec {
    fn default() -> Self {
        RiskSpec {
            acceptable: default_acceptable(),
            matrix: default_matrix(),
            biomechanical_limits: BiomechanicalLimits::default(),
            body_model: default_body_model(),
            body_overrides: BTreeMap::new(),
        }
    }
}

/// Physical barrier (fence) devices the proposer may place.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhysicalBarrierSpec {
    #[serde(default = "d_pb_height", rename = "height")]
    pub height_m: f64,
    #[serde(default = "d_pb_points")]
    pub max_points: usize,
    #[serde(default = "d_pb_thickness", rename = "thickness")]
    pub thickness_m: f64,
}
fn d_pb_height() -> f64 {
    1.4
}
fn d_pb_points() -> usize {
    6
}
fn d_pb_thickness() -> f64 {
    0.05
}
impl Default for PhysicalBarrierSpec {
    fn default() -> Self {
        PhysicalBarrierSpec { height_m: d_pb_height(), max_points: d_pb_points(), thickness_m: d_pb_thickness() }
    }
}

/// Detection barrier (light curtain) devices.
#[derive(Debug, Clone, Deserialize)]
#[serde(from = "DetectionBarrierRepr")]
pub struct DetectionBarrierSpec {
    pub response_time_s: f64,
    /// Detection capability d, m.
    pub resolution_m: f64,
    /// Time to switch monitoring cases when a window opens, s.
    pub switching_time_s: f64,
    pub max_points: usize,
    /// Edition of ISO 13855 for the minimum distance (`2010` or `"2010"`).
    pub iso13855: Iso13855Edition,
    /// The device figures the cell file leaves out, for which riskrl's generic
    /// defaults stand in: every report that judges a curtain says so.
    pub defaulted: DefaultedDeviceData,
}

/// Which of a light curtain's device figures are riskrl's generic defaults, not
/// given in the cell file.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DefaultedDeviceData {
    pub response_time: bool,
    pub resolution: bool,
    pub switching_time: bool,
}

impl DefaultedDeviceData {
    pub fn any(&self) -> bool {
        self.response_time || self.resolution || self.switching_time
    }
}

/// `measures.detection_barrier` as written: which figures are given is remembered.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct DetectionBarrierRepr {
    #[serde(default, rename = "response_time", deserialize_with = "given")]
    response_time_s: Option<f64>,
    #[serde(default, rename = "resolution", deserialize_with = "given")]
    resolution_m: Option<f64>,
    #[serde(default, rename = "switching_time", deserialize_with = "given")]
    switching_time_s: Option<f64>,
    #[serde(default = "d_db_points")]
    max_points: usize,
    #[serde(default = "d_db_edition", deserialize_with = "edition_from_yaml")]
    iso13855: Iso13855Edition,
}

/// A figure that is given: a number (not `null`), remembered as given.
fn given<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
    f64::deserialize(d).map(Some)
}

impl From<DetectionBarrierRepr> for DetectionBarrierSpec {
    fn from(r: DetectionBarrierRepr) -> DetectionBarrierSpec {
        let d = DetectionBarrierSpec::default();
        DetectionBarrierSpec {
            response_time_s: r.response_time_s.unwrap_or(d.response_time_s),
            resolution_m: r.resolution_m.unwrap_or(d.resolution_m),
            switching_time_s: r.switching_time_s.unwrap_or(d.switching_time_s),
            max_points: r.max_points,
            iso13855: r.iso13855,
            defaulted: DefaultedDeviceData {
                response_time: r.response_time_s.is_none(),
                resolution: r.resolution_m.is_none(),
                switching_time: r.switching_time_s.is_none(),
            },
        }
    }
}

fn d_db_response() -> f64 {
    0.03
}
fn d_db_resolution() -> f64 {
    0.03
}
fn d_db_points() -> usize {
    4
}
fn d_db_edition() -> Iso13855Edition {
    Iso13855Edition::E2010
}
/// YAML reads an unquoted 2010 as a number: take the year either way.
fn edition_from_yaml<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Iso13855Edition, D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Repr {
        Year(u32),
        Text(String),
    }
    let text = match Repr::deserialize(d) {
        Ok(Repr::Year(y)) => y.to_string(),
        Ok(Repr::Text(t)) => t,
        Err(_) => return Err(serde::de::Error::custom("expected the edition year 2010 or 2024")),
    };
    text.parse().map_err(serde::de::Error::custom)
}
impl Default for DetectionBarrierSpec {
    fn default() -> Self {
        DetectionBarrierSpec {
            response_time_s: d_db_response(),
            resolution_m: d_db_resolution(),
            switching_time_s: 0.0,
            max_points: d_db_points(),
            iso13855: d_db_edition(),
            defaulted: DefaultedDeviceData { response_time: true, resolution: true, switching_time: true },
        }
    }
}

/// TCP speed-monitoring zones.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TcpZoneSpec {
    #[serde(default = "d_tz_zones")]
    pub max_zones: usize,
    #[serde(default = "d_tz_ratio")]
    pub min_speed_ratio: f64,
}
fn d_tz_zones() -> usize {
    2
}
/// A zone's limit is searched down to this share of the fastest programmed speed in it:
/// with a controller's speed tolerance of 50 mm/s on top of the limit, the clamping
/// limits of the hand (about 0.15 m/s) need limits near 0.1 m/s, under a tenth of a
/// typical programmed 1.2 m/s.
fn d_tz_ratio() -> f64 {
    0.05
}
impl Default for TcpZoneSpec {
    fn default() -> Self {
        TcpZoneSpec { max_zones: d_tz_zones(), min_speed_ratio: d_tz_ratio() }
    }
}

/// `measures` block: what the proposer may use.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeasureDevices {
    #[serde(default = "d_max_actions")]
    pub max_actions: usize,
    #[serde(default)]
    pub physical_barrier: PhysicalBarrierSpec,
    #[serde(default)]
    pub detection_barrier: DetectionBarrierSpec,
    #[serde(default)]
    pub tcp_zone: TcpZoneSpec,
}
fn d_max_actions() -> usize {
    16
}
impl Default for MeasureDevices {
    fn default() -> Self {
        MeasureDevices {
            max_actions: d_max_actions(),
            physical_barrier: PhysicalBarrierSpec::default(),
            detection_barrier: DetectionBarrierSpec::default(),
            tcp_zone: TcpZoneSpec::default(),
        }
    }
}

/// Reward coefficients of the decision process (README "The decision process";
/// docs/training.md, "The reward").
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RewardSpec {
    /// Weight of the probability of contact removed, relative to the baseline's.
    #[serde(default = "d_alpha_po")]
    pub alpha_po: f64,
    /// Weight of the user's cost added (`cost:` of the cell, `crate::cost`).
    #[serde(default = "d_reward_cost")]
    pub cost: f64,
    #[serde(default = "d_success_bonus")]
    pub success_bonus: f64,
    #[serde(default = "d_invalid_penalty")]
    pub invalid_penalty: f64,
    /// The reward's keys before its cost-priced form (schema 1 as first documented):
    /// read so that such files still load, not used; the cell warns about each.
    #[serde(default)]
    pub beta: Option<f64>,
    #[serde(default)]
    pub alpha_haa: Option<f64>,
    #[serde(default)]
    pub alpha_ct: Option<f64>,
    #[serde(default)]
    pub alpha_v: Option<f64>,
}

impl RewardSpec {
    /// A warning for each key of the earlier reward the file still sets, naming what
    /// replaced it.
    pub fn retired_keys(&self) -> Vec<String> {
        [
            ("beta", self.beta, "the cost's weight `reward.cost` with the cell's `cost:` weights"),
            ("alpha_haa", self.alpha_haa, "the floor lost, priced by `cost.floor`"),
            ("alpha_ct", self.alpha_ct, "the cycle-time increase, priced by `cost.cycle_time`"),
            ("alpha_v", self.alpha_v, "the zones' volume × time, priced by `cost.zone_volume_time`"),
        ]
        .into_iter()
        .filter(|(_, value, _)| value.is_some())
        .map(|(key, _, by)| {
            format!(
                "`reward.{key}` is no longer read (the reward now prices the cost: {by}); remove it from the cell file"
            )
        })
        .collect()
    }
}
fn d_alpha_po() -> f64 {
    5.0
}
fn d_reward_cost() -> f64 {
    0.1
}
fn d_success_bonus() -> f64 {
    1.0
}
fn d_invalid_penalty() -> f64 {
    0.1
}
impl Default for RewardSpec {
    fn default() -> Self {
        RewardSpec {
            alpha_po: d_alpha_po(),
            cost: d_reward_cost(),
            success_bonus: d_success_bonus(),
            invalid_penalty: d_invalid_penalty(),
            beta: None,
            alpha_haa: None,
            alpha_ct: None,
            alpha_v: None,
        }
    }
}

/// The largest reward coefficient accepted: returns of that order already swamp
/// the learner's value head; more is a typo.
pub const MAX_REWARD_COEFFICIENT: f64 = 1e3;

/// Resource budget: a cell file from someone else must not exhaust the machine.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BudgetSpec {
    #[serde(default = "d_cells")]
    pub max_grid_cells: usize,
    #[serde(default = "d_frames")]
    pub max_frames: usize,
    #[serde(default = "d_points")]
    pub max_surface_points: usize,
    #[serde(default = "d_mesh_bytes")]
    pub max_mesh_bytes: u64,
    /// Frames × grid cells: the per-frame grids the scene keeps.
    #[serde(default = "d_frame_cells")]
    pub max_frame_cells: usize,
    /// Frames × surface points: the per-frame point positions and speeds.
    #[serde(default = "d_frame_points")]
    pub max_frame_points: usize,
    /// Corners of one polygon (areas, components, access zones).
    #[serde(default = "d_polygon_points")]
    pub max_polygon_points: usize,
    /// Links of the URDF, and joints: checked before anything is built per link.
    #[serde(default = "d_links")]
    pub max_links: usize,
    /// Rows of the trajectory (inline waypoints or CSV rows).
    #[serde(default = "d_waypoints")]
    pub max_waypoints: usize,
}
fn d_cells() -> usize {
    4_000_000
}
fn d_frames() -> usize {
    2000
}
fn d_points() -> usize {
    100_000
}
fn d_mesh_bytes() -> u64 {
    200_000_000
}
fn d_frame_cells() -> usize {
    50_000_000
}
fn d_frame_points() -> usize {
    20_000_000
}
fn d_polygon_points() -> usize {
    1000
}
fn d_links() -> usize {
    1000
}
/// A robot program sampled every 4 ms (a 250 Hz controller) for 400 s.
fn d_waypoints() -> usize {
    100_000
}
impl Default for BudgetSpec {
    fn default() -> Self {
        BudgetSpec {
            max_grid_cells: d_cells(),
            max_frames: d_frames(),
            max_surface_points: d_points(),
            max_mesh_bytes: d_mesh_bytes(),
            max_frame_cells: d_frame_cells(),
            max_frame_points: d_frame_points(),
            max_polygon_points: d_polygon_points(),
            max_links: d_links(),
            max_waypoints: d_waypoints(),
        }
    }
}

/// The cell file exactly as written (schema version 1).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CellFile {
    pub riskrl: u32,
    pub name: String,
    pub grid: GridSpec,
    pub robot: RobotSpec,
    pub trajectory: TrajectorySpec,
    #[serde(default)]
    pub components: Vec<ComponentSpec>,
    pub humans: HumansSpec,
    #[serde(default)]
    pub areas: Vec<AreaSpec>,
    #[serde(default)]
    pub mandatory_access: Vec<MandatoryAccessSpec>,
    #[serde(default)]
    pub risk: RiskSpec,
    #[serde(default)]
    pub measures: MeasureDevices,
    #[serde(default)]
    pub reward: RewardSpec,
    /// What "cheaper" means for this cell's proposals (`crate::cost`).
    #[serde(default)]
    pub cost: crate::cost::CostWeights,
    #[serde(default)]
    pub budget: BudgetSpec,
    /// The robot's safety controller (`crate::controller`).
    #[serde(default)]
    pub safety_controller: crate::controller::SafetyControllerSpec,
}

/// The floor grid, validated: `nx × ny` square cells of `cell_m`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    pub origin_m: FloorPoint,
    pub cell_m: f64,
    pub nx: usize,
    pub ny: usize,
}

impl Grid {
    pub fn rect(&self) -> FloorRect {
        FloorRect {
            min: self.origin_m,
            max: [self.origin_m[0] + self.nx as f64 * self.cell_m, self.origin_m[1] + self.ny as f64 * self.cell_m],
        }
    }
    pub fn len(&self) -> usize {
        self.nx * self.ny
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Cell (ix, iy) holding a floor point; a point on the far edge belongs to the
    /// last cell; outside the grid is `None`.
    pub fn cell_of(&self, p: FloorPoint) -> Option<(usize, usize)> {
        let fx = (p[0] - self.origin_m[0]) / self.cell_m;
        let fy = (p[1] - self.origin_m[1]) / self.cell_m;
        const EDGE_TOL: f64 = 1e-9;
        if !(fx >= -EDGE_TOL && fy >= -EDGE_TOL && fx <= self.nx as f64 + EDGE_TOL && fy <= self.ny as f64 + EDGE_TOL) {
            return None;
        }
        let ix = (fx.max(0.0) as usize).min(self.nx - 1);
        let iy = (fy.max(0.0) as usize).min(self.ny - 1);
        Some((ix, iy))
    }
    /// Centre of cell (ix, iy), m.
    pub fn center(&self, ix: usize, iy: usize) -> FloorPoint {
        [self.origin_m[0] + (ix as f64 + 0.5) * self.cell_m, self.origin_m[1] + (iy as f64 + 0.5) * self.cell_m]
    }
}

/// A validated waypoint table: `times_s[k]` and `q[k]` in the order of `joints`.
#[derive(Debug, Clone)]
pub struct Waypoints {
    pub joints: Vec<String>,
    pub times_s: Vec<f64>,
    pub q: Vec<Vec<f64>>,
    /// Where the rows came from (the cell file or the CSV), for error messages.
    pub source: PathBuf,
    /// Key path of the rows (`trajectory.waypoints` or `trajectory.csv`).
    pub key: String,
}

impl Waypoints {
    /// A trajectory whose last waypoint equals its first (within 1e-9) is a cycle.
    pub fn is_cycle(&self) -> bool {
        let (first, last) = (&self.q[0], &self.q[self.q.len() - 1]);
        self.q.len() > 1 && first.iter().zip(last).all(|(a, b)| (a - b).abs() <= 1e-9)
    }
}

/// A loaded and validated cell.
#[derive(Debug, Clone)]
pub struct Cell {
    /// The cell file itself.
    pub path: PathBuf,
    /// The file as written; paths in it are already resolved against its folder.
    pub file: CellFile,
    pub grid: Grid,
    pub waypoints: Waypoints,
    pub components: Vec<Component>,
    /// The safety controller's figures: the preset with the cell's overrides.
    pub controller: crate::controller::ControllerProfile,
    /// What the reader of any report on this cell should know about the file itself
    /// (keys an earlier riskrl read that this one ignores).
    pub warnings: Vec<String>,
}

impl Cell {
    /// Reads, parses and validates a cell file.
    pub fn load(path: &Path) -> Result<Cell, InputError> {
        let text = read_small_file(path, "cell file")?;
        Cell::from_yaml(&text, path)
    }

    /// Parses and validates cell-file text; `path` names it in errors and anchors
    /// relative paths.
    pub fn from_yaml(text: &str, path: &Path) -> Result<Cell, InputError> {
        let mut file: CellFile = parse_yaml_strict(text, path, YamlFile::Cell)?;
        let dir = path.parent().unwrap_or(Path::new("."));
        file.robot.urdf = dir.join(&file.robot.urdf);
        if let Some(csv) = &file.trajectory.csv {
            file.trajectory.csv = Some(dir.join(csv));
        }
        let v = Validator { path };
        if file.riskrl != SCHEMA_VERSION {
            return Err(v.err(
                "riskrl",
                format!("schema version {} is not supported; this riskrl reads version {SCHEMA_VERSION}", file.riskrl),
            ));
        }
        let grid = v.grid(&file.grid, &file.budget)?;
        v.robot(&file.robot, &file.budget)?;
        let waypoints = v.trajectory(&file.trajectory, &file.budget)?;
        v.products(&file, &grid)?;
        v.polygon_sizes(&file)?;
        v.names(&file)?;
        let components = v.components(&file.components, &grid)?;
        v.humans(&file.humans, &grid)?;
        v.areas(&file, &grid, &waypoints)?;
        for (i, m) in file.mandatory_access.iter().enumerate() {
            v.polygon_in_grid(&format!("mandatory_access[{i}].polygon"), &m.polygon, &grid)?;
        }
        v.risk(&file.risk)?;
        v.measure_devices(&file.measures)?;
        if let Some((key, why)) = file.cost.invalid() {
            return Err(v.err(format!("cost.{key}"), why));
        }
        v.reward(&file.reward)?;
        let controller = crate::controller::ControllerProfile::resolve(&file.safety_controller)
            .map_err(|(key, msg)| v.err(key, msg))?;
        let warnings = file.reward.retired_keys();
        Ok(Cell { path: path.to_path_buf(), file, grid, waypoints, components, controller, warnings })
    }

    /// Most TCP zones a measures file may hold: the proposers' design space
    /// (`measures.tcp_zone.max_zones`) within what the safety controller takes.
    pub fn max_zones(&self) -> usize {
        self.file.measures.tcp_zone.max_zones.min(self.controller.max_zones)
    }

    /// The space a TCP zone may fill.
    pub fn zone_bounds(&self) -> crate::controller::ZoneBounds {
        crate::controller::ZoneBounds::of_floor(self.grid.rect())
    }

    /// Folder of the cell file.
    pub fn dir(&self) -> &Path {
        self.path.parent().unwrap_or(Path::new("."))
    }
}

/// Time windows may stray this far past the ends of the cycle (s): float noise in
/// times that were meant to be the ends.
const WINDOW_TOLERANCE_S: f64 = 1e-9;

/// Checks a time window `[t0, t1]` (an area's `during`, a measure's `active`): not
/// empty, and within the cycle of `wp`. A window reaching past the cycle would hide
/// that part of it from the reader of the file, so it is refused rather than clipped.
pub fn check_window(w: [f64; 2], wp: &Waypoints) -> Result<(), String> {
    let (c0, c1) = (wp.times_s[0], wp.times_s[wp.times_s.len() - 1]);
    let shown = format!("[{}, {}] s", number(w[0]), number(w[1]));
    if w[0] >= w[1] {
        return Err(format!("the window {shown} is empty"));
    }
    if w[0] < c0 - WINDOW_TOLERANCE_S || w[1] > c1 + WINDOW_TOLERANCE_S {
        return Err(format!("the window {shown} must lie within the cycle [{}, {}] s", number(c0), number(c1)));
    }
    Ok(())
}

/// Reads a cell or measures file, refusing it when it is not a regular file or is
/// larger than [`crate::files::MAX_YAML_BYTES`].
pub fn read_small_file(path: &Path, what: &str) -> Result<String, InputError> {
    crate::files::read_capped_text(path, what, crate::files::MAX_YAML_BYTES).map_err(|m| InputError::new(path, "", m))
}

/// Which of riskrl's YAML files a text is meant to be, so that the one given in the
/// other's place is named as such.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum YamlFile {
    Cell,
    Measures,
}

impl YamlFile {
    fn name(self) -> &'static str {
        match self {
            YamlFile::Cell => "cell file",
            YamlFile::Measures => "measures file",
        }
    }

    /// Why `tree` is clearly the other kind of file (or no riskrl file at all), if it is.
    fn mismatch(self, tree: &serde_norway::Value) -> Option<String> {
        let serde_norway::Value::Mapping(map) = tree else {
            return Some(format!(
                "this is not a {}: it reads as {}, not as `key: value` lines",
                self.name(),
                value_in_words(tree)
            ));
        };
        let has = |k: &str| map.contains_key(k);
        let measures_list = map.get("measures").is_some_and(serde_norway::Value::is_sequence);
        match self {
            YamlFile::Cell if measures_list && !has("robot") && !has("grid") => {
                Some("this looks like a measures file, not a cell file (give it with `--measures`)".into())
            }
            YamlFile::Measures if has("robot") || has("grid") => {
                Some("this looks like a cell file, not a measures file".into())
            }
            _ => None,
        }
    }
}

/// Parses YAML into `T` with key paths in every error: NaN/inf refused, YAML tags and
/// duplicate keys refused, unknown keys refused with a "did you mean" hint, and serde's
/// messages put in words. Shared by the cell and the measures files.
pub fn parse_yaml_strict<T: serde::de::DeserializeOwned>(
    text: &str,
    path: &Path,
    kind: YamlFile,
) -> Result<T, InputError> {
    if let Some(line) = too_deep(text) {
        return Err(InputError::new(
            path,
            "",
            format!("not valid YAML (line {line}): brackets nested deeper than {MAX_FLOW_DEPTH} levels"),
        ));
    }
    let tree: serde_norway::Value = serde_norway::from_str(text).map_err(|e| yaml_syntax_error(&e, path))?;
    if tree.is_null() {
        return Err(InputError::new(path, "", format!("the file is empty; a {} was expected", kind.name())));
    }
    if let Some(why) = kind.mismatch(&tree) {
        return Err(InputError::new(path, "", why));
    }
    if let Some((key, tag)) = find_tag(&tree, String::new()) {
        return Err(InputError::new(
            path,
            key,
            format!("`{}` is a YAML tag; riskrl files take plain values: remove the tag", quote(&tag)),
        ));
    }
    if let Some(key) = find_non_finite(&tree, String::new()) {
        return Err(InputError::new(path, key, "NaN or infinity is not a usable value"));
    }
    serde_path_to_error::deserialize(tree).map_err(|e| {
        let key = e.path().to_string();
        let key = if key == "." { String::new() } else { key };
        InputError::new(path, key, explain_serde_error(&e.inner().to_string()))
    })
}

/// A YAML syntax error in words; a repeated key is named with its key path.
fn yaml_syntax_error(e: &serde_norway::Error, path: &Path) -> InputError {
    let at = e.location().map(|l| format!(" (line {}, column {})", l.line(), l.column()));
    let msg = e.to_string();
    // serde_norway says `parent.path: duplicate entry with key "name" at line L column C`.
    if let Some(i) = msg.find("duplicate entry with key ") {
        let parent = msg[..i].trim_end().trim_end_matches(':');
        let rest = &msg[i + "duplicate entry with key ".len()..];
        let name = rest.strip_prefix('"').and_then(|r| r.split_once('"')).map(|(n, _)| n).unwrap_or(rest);
        let key = if parent.is_empty() { name.to_string() } else { format!("{parent}.{name}") };
        let line = e.location().map(|l| format!(" (line {})", l.line())).unwrap_or_default();
        return InputError::new(path, key, format!("this key appears twice{line}; each key may be given once"));
    }
    InputError::new(path, "", format!("not valid YAML{}: {}", at.unwrap_or_default(), quote(&msg)))
}

/// Key path and tag of the first YAML tag (`!foo value`) in a tree.
fn find_tag(v: &serde_norway::Value, at: String) -> Option<(String, String)> {
    match v {
        serde_norway::Value::Tagged(t) => Some((at, t.tag.to_string())),
        serde_norway::Value::Sequence(items) => {
            items.iter().enumerate().find_map(|(i, x)| find_tag(x, format!("{at}[{i}]")))
        }
        serde_norway::Value::Mapping(m) => m.iter().find_map(|(k, x)| find_tag(x, child_key(&at, k))),
        _ => None,
    }
}

/// `at.k`, with a key that is not text quoted short.
fn child_key(at: &str, k: &serde_norway::Value) -> String {
    let name = k.as_str().map(quote).unwrap_or_else(|| quote(&format!("{k:?}")));
    if at.is_empty() { name } else { format!("{at}.{name}") }
}

/// Deepest nesting of `[` and `{` a cell or measures file may use: real files need
/// three or four, and the YAML parser is slow to refuse thousands.
const MAX_FLOW_DEPTH: usize = 64;

/// The line where flow brackets first nest deeper than [`MAX_FLOW_DEPTH`] (brackets
/// inside quotes and comments do not count).
fn too_deep(text: &str) -> Option<usize> {
    let (mut depth, mut line) = (0usize, 1usize);
    let mut quote: Option<char> = None;
    let mut comment = false;
    for c in text.chars() {
        match (c, quote) {
            ('\n', _) => {
                line += 1;
                comment = false;
            }
            _ if comment => {}
            (q, Some(open)) if q == open => quote = None,
            (_, Some(_)) => {}
            ('"' | '\'', None) => quote = Some(c),
            ('#', None) => comment = true,
            ('[' | '{', None) => {
                depth += 1;
                if depth > MAX_FLOW_DEPTH {
                    return Some(line);
                }
            }
            (']' | '}', None) => depth = depth.saturating_sub(1),
            _ => {}
        }
    }
    None
}

/// Key path of the first NaN or infinite number in a YAML tree.
fn find_non_finite(v: &serde_norway::Value, at: String) -> Option<String> {
    match v {
        serde_norway::Value::Number(n) => n.as_f64().filter(|x| !x.is_finite()).map(|_| at),
        serde_norway::Value::Sequence(items) => {
            items.iter().enumerate().find_map(|(i, x)| find_non_finite(x, format!("{at}[{i}]")))
        }
        serde_norway::Value::Mapping(m) => m.iter().find_map(|(k, x)| find_non_finite(x, child_key(&at, k))),
        serde_norway::Value::Tagged(t) => find_non_finite(&t.value, at),
        _ => None,
    }
}

/// serde's messages in words: "unknown field `x`, expected one of `a`, `b`" (and the
/// same for enum variants) gets a "did you mean" hint, "invalid type: string \"x\",
/// expected f64" becomes "expected a number, got \"x\"", and Rust type names never show.
fn explain_serde_error(msg: &str) -> String {
    if let Some(field) = msg.strip_prefix("missing field `").and_then(|r| r.strip_suffix('`')) {
        return format!("the key `{}` is missing", quote(field));
    }
    for prefix in ["invalid type: ", "invalid value: "] {
        if let Some((got, expected)) = msg.strip_prefix(prefix).and_then(|r| r.rsplit_once(", expected ")) {
            return format!("expected {}, got {}", expected_in_words(expected), got_in_words(got));
        }
    }
    if let Some((n, expected)) = msg.strip_prefix("invalid length ").and_then(|r| r.split_once(", expected ")) {
        let got = if n == "1" { "1 value".to_string() } else { format!("{n} values") };
        return format!("expected {}, got {got}", expected_in_words(expected));
    }
    let (what, rest) = if let Some(r) = msg.strip_prefix("unknown field `") {
        ("key", r)
    } else if let Some(r) = msg.strip_prefix("unknown variant `") {
        ("value", r)
    } else {
        return msg.to_string();
    };
    let Some((word, expected)) = rest.split_once('`') else {
        return msg.to_string();
    };
    let candidates: Vec<&str> = expected.split('`').skip(1).step_by(2).collect();
    let allowed = candidates.iter().map(|c| format!("`{c}`")).collect::<Vec<_>>().join(", ");
    let word = quote(word);
    match did_you_mean(&word, candidates.iter().copied()) {
        Some(best) => format!("unknown {what} `{word}` (did you mean `{best}`?)"),
        None if candidates.is_empty() => format!("unknown {what} `{word}`"),
        None => format!("unknown {what} `{word}`; allowed here: {allowed}"),
    }
}

/// serde's "expected ..." (a Rust type, or a phrase of ours) in a safety engineer's words.
fn expected_in_words(expected: &str) -> String {
    match expected {
        "usize" | "u8" | "u16" | "u32" | "u64" | "u128" => "a whole number of 0 or more".into(),
        "isize" | "i8" | "i16" | "i32" | "i64" | "i128" => "a whole number".into(),
        "f64" | "f32" => "a number".into(),
        "a boolean" => "true or false".into(),
        "a string" | "a borrowed string" => "text".into(),
        "a sequence" => "a list".into(),
        "a map" => "a map of `key: value` settings".into(),
        e if e.starts_with("struct ") => "a map of `key: value` settings".into(),
        e if e.starts_with("an array of length ") || e.starts_with("a tuple of size ") => {
            let n = e.rsplit(' ').next().unwrap_or("");
            format!("a list of {n} values")
        }
        e if e.starts_with("enum ") || e.starts_with("tuple") || e.starts_with("unit") => {
            "another kind of value".into()
        }
        e => e.to_string(),
    }
}

/// serde's description of the value found (`string "x"`, `floating point `1.5``,
/// `sequence`) as the user wrote it, quoted short.
fn got_in_words(got: &str) -> String {
    for prefix in ["floating point `", "integer `", "boolean `"] {
        if let Some(v) = got.strip_prefix(prefix).and_then(|r| r.strip_suffix('`')) {
            return quote(v);
        }
    }
    if let Some(text) = got.strip_prefix("string ") {
        return format!("\"{}\"", quote(text.trim_matches('"')));
    }
    match got {
        "sequence" => "a list".into(),
        "map" => "a map".into(),
        "unit value" | "null" => "nothing".into(),
        g => quote(g),
    }
}

/// A YAML value's kind in words, for a file that is not a map of keys.
fn value_in_words(v: &serde_norway::Value) -> &'static str {
    match v {
        serde_norway::Value::String(_) => "plain text (a CSV file?)",
        serde_norway::Value::Sequence(_) => "a list",
        serde_norway::Value::Number(_) => "a number",
        serde_norway::Value::Bool(_) => "true or false",
        _ => "a single value",
    }
}

/// The semantic rules of the cell file, each naming its key.
struct Validator<'a> {
    path: &'a Path,
}

impl Validator<'_> {
    fn err(&self, key: impl Into<String>, msg: impl Into<String>) -> InputError {
        InputError::new(self.path, key, msg)
    }

    fn positive(&self, key: &str, value: f64) -> Result<(), InputError> {
        if value > 0.0 { Ok(()) } else { Err(self.err(key, format!("must be greater than 0, got {}", number(value)))) }
    }

    fn non_negative(&self, key: &str, value: f64) -> Result<(), InputError> {
        if value >= 0.0 { Ok(()) } else { Err(self.err(key, format!("must not be negative, got {}", number(value)))) }
    }

    /// A mass no collaborative robot moves or carries is a typing error.
    fn robot_mass(&self, key: &str, kg: f64) -> Result<(), InputError> {
        if kg > MAX_ROBOT_MASS_KG {
            return Err(self
                .err(key, format!("{} kg is no collaborative robot's (at most {MAX_ROBOT_MASS_KG} kg)", number(kg))));
        }
        Ok(())
    }

    fn grid(&self, g: &GridSpec, budget: &BudgetSpec) -> Result<Grid, InputError> {
        self.positive("grid.cell", g.cell_m)?;
        self.positive("grid.size[0]", g.size_m[0])?;
        self.positive("grid.size[1]", g.size_m[1])?;
        let mut n = [0usize; 2];
        for k in 0..2 {
            let cells = g.size_m[k] / g.cell_m;
            let rounded = cells.round();
            if (cells - rounded).abs() > 1e-6 * rounded.max(1.0) || rounded < 1.0 {
                return Err(self.err(
                    format!("grid.size[{k}]"),
                    format!("{} m is not a whole number of {} m cells", number(g.size_m[k]), number(g.cell_m)),
                ));
            }
            n[k] = rounded as usize;
        }
        let total = n[0].saturating_mul(n[1]);
        if total > budget.max_grid_cells {
            return Err(self.err(
                "grid",
                format!(
                    "{} × {} = {total} cells is over the budget of {} (raise `budget.max_grid_cells` if you mean it)",
                    n[0], n[1], budget.max_grid_cells
                ),
            ));
        }
        Ok(Grid { origin_m: g.origin_m, cell_m: g.cell_m, nx: n[0], ny: n[1] })
    }

    /// The per-frame data the scene keeps grow with frames × cells and frames × points.
    fn products(&self, file: &CellFile, grid: &Grid) -> Result<(), InputError> {
        let b = &file.budget;
        let frames = file.trajectory.frames;
        let cells = frames.saturating_mul(grid.len());
        if cells > b.max_frame_cells {
            return Err(self.err("trajectory.frames", format!("{frames} frames × {} grid cells = {cells} is over the budget of {} (raise `budget.max_frame_cells` if you mean it)", grid.len(), b.max_frame_cells)));
        }
        let points = frames.saturating_mul(file.robot.surface_points);
        if points > b.max_frame_points {
            return Err(self.err("trajectory.frames", format!("{frames} frames × {} surface points = {points} is over the budget of {} (raise `budget.max_frame_points` if you mean it)", file.robot.surface_points, b.max_frame_points)));
        }
        Ok(())
    }

    fn polygon_sizes(&self, file: &CellFile) -> Result<(), InputError> {
        let max = file.budget.max_polygon_points;
        let polygons = file
            .areas
            .iter()
            .enumerate()
            .map(|(i, a)| (format!("areas[{i}].polygon"), a.polygon.len()))
            .chain(
                file.mandatory_access
                    .iter()
                    .enumerate()
                    .map(|(i, m)| (format!("mandatory_access[{i}].polygon"), m.polygon.len())),
            )
            .chain(
                file.components
                    .iter()
                    .enumerate()
                    .filter_map(|(i, c)| c.polygon.as_ref().map(|p| (format!("components[{i}].polygon"), p.len()))),
            );
        for (key, n) in polygons {
            if n > max {
                return Err(self.err(
                    key,
                    format!(
                        "{n} corners is over the budget of {max} (raise `budget.max_polygon_points` if you mean it)"
                    ),
                ));
            }
        }
        Ok(())
    }

    fn robot(&self, r: &RobotSpec, budget: &BudgetSpec) -> Result<(), InputError> {
        if r.surface_points == 0 {
            return Err(self.err("robot.surface_points", "at least one surface point is needed"));
        }
        if r.surface_points > budget.max_surface_points {
            return Err(self.err(
                "robot.surface_points",
                format!(
                    "{} is over the budget of {} (raise `budget.max_surface_points` if you mean it)",
                    r.surface_points, budget.max_surface_points
                ),
            ));
        }
        self.non_negative("robot.payload", r.payload_kg)?;
        self.robot_mass("robot.payload", r.payload_kg)?;
        if let MovingMass::Kg(kg) = r.moving_mass {
            self.positive("robot.moving_mass", kg)?;
            self.robot_mass("robot.moving_mass", kg)?;
        }
        let [lo, hi] = CONTACT_AREA_RANGE_M2;
        if !(lo..=hi).contains(&r.contact_area_m2) {
            return Err(self.err(
                "robot.contact_area",
                format!(
                    "a contact area lies in [{}, {hi}] m² (1 mm² to 1 m²), got {} m²",
                    number(lo),
                    number(r.contact_area_m2)
                ),
            ));
        }
        self.robot_pose(r)?;
        self.non_negative("robot.stopping.reaction_time", r.stopping.reaction_time_s)?;
        if r.stopping.joints.is_empty() {
            return Err(self.err("robot.stopping.joints", "chart at least one joint (the manufacturer's stopping data); uncharted joints brake in the slowest charted time"));
        }
        for (name, j) in &r.stopping.joints {
            let key = format!("robot.stopping.joints.{name}");
            self.positive(&format!("{key}.time"), j.time_s)?;
            self.non_negative(&format!("{key}.angle"), j.angle_rad)?;
            // A joint that brakes for a while turns on while it brakes: an angle of 0
            // is a chart misread, and it would shorten the stopping footprint.
            if j.angle_rad == 0.0 {
                return Err(self.err(
                    format!("{key}.angle"),
                    format!(
                        "a braking angle of 0 with a braking time of {} s is no joint's: give the charted angle",
                        number(j.time_s)
                    ),
                ));
            }
            self.positive(&format!("{key}.at_speed"), j.at_speed_rad_s)?;
        }
        let ext = r.urdf.extension().and_then(|e| e.to_str()).unwrap_or("");
        if ext == "xacro" {
            return Err(self.err("robot.urdf", format!("{} is a xacro file, not a URDF: expand it first (for example `xacro {} > robot.urdf`) and point `robot.urdf` at the result", r.urdf.display(), r.urdf.display())));
        }
        Ok(())
    }

    /// The base stands on the floor or above it, no higher than a hall; the TCP lies
    /// no further from its link than one link can span.
    fn robot_pose(&self, r: &RobotSpec) -> Result<(), InputError> {
        let z = r.base.xyz_m[2];
        if z < 0.0 {
            return Err(self.err(
                "robot.base.xyz[2]",
                format!("the base is {} m below the floor (z = 0); give its height above the floor", number(-z)),
            ));
        }
        self.height("robot.base.xyz[2]", z)?;
        let [x, y, z] = r.tcp.xyz_m;
        let offset_m = x.hypot(y).hypot(z);
        let max = crate::robot::MAX_LINK_EXTENT_M;
        if offset_m > max {
            return Err(self.err(
                "robot.tcp.xyz",
                format!(
                    "the TCP is {} m from its link, over the {max} m one link can span (lengths are in metres)",
                    number(offset_m)
                ),
            ));
        }
        Ok(())
    }

    /// A height in metres no higher than [`MAX_HEIGHT_M`].
    fn height(&self, key: &str, value_m: f64) -> Result<(), InputError> {
        if value_m > MAX_HEIGHT_M {
            return Err(self.err(
                key,
                format!(
                    "{} m is higher than any workstation (at most {MAX_HEIGHT_M} m; lengths are in metres)",
                    number(value_m)
                ),
            ));
        }
        Ok(())
    }

    fn trajectory(&self, t: &TrajectorySpec, budget: &BudgetSpec) -> Result<Waypoints, InputError> {
        if t.frames < 2 {
            return Err(self.err("trajectory.frames", format!("at least 2 frames are needed, got {}", t.frames)));
        }
        if t.frames > budget.max_frames {
            return Err(self.err(
                "trajectory.frames",
                format!(
                    "{} frames is over the budget of {} (raise `budget.max_frames` if you mean it)",
                    t.frames, budget.max_frames
                ),
            ));
        }
        let wp = match (&t.csv, t.waypoints.is_empty()) {
            (Some(_), false) => return Err(self.err("trajectory", "give either `waypoints` or `csv`, not both")),
            (None, true) => {
                return Err(self.err("trajectory.waypoints", "no waypoints (give `waypoints` rows or a `csv` file)"));
            }
            (None, false) => {
                if t.joints.is_empty() {
                    return Err(self.err("trajectory.joints", "name the joints of the waypoint columns"));
                }
                if t.waypoints.len() > budget.max_waypoints {
                    return Err(self.err(
                        "trajectory.waypoints",
                        over_waypoint_budget(&t.waypoints.len().to_string(), budget.max_waypoints),
                    ));
                }
                Waypoints {
                    joints: t.joints.clone(),
                    times_s: vec![],
                    q: vec![],
                    source: self.path.to_path_buf(),
                    key: "trajectory.waypoints".into(),
                }
                .with_rows(&t.waypoints, |i| format!("trajectory.waypoints[{i}]"))?
            }
            (Some(csv), true) => read_trajectory_csv(csv, &t.joints, self.path, budget.max_waypoints)?,
        };
        let mut seen = std::collections::BTreeSet::new();
        for (i, j) in wp.joints.iter().enumerate() {
            if !seen.insert(j) {
                return Err(self.err(format!("trajectory.joints[{i}]"), format!("joint `{j}` is listed twice")));
            }
        }
        Ok(wp)
    }

    fn components(&self, specs: &[ComponentSpec], grid: &Grid) -> Result<Vec<Component>, InputError> {
        let mut out = Vec::with_capacity(specs.len());
        for (i, c) in specs.iter().enumerate() {
            let key = format!("components[{i}]");
            let shape = match (&c.cuboid, &c.cylinder, &c.polygon) {
                (Some(b), None, None) => {
                    for k in 0..3 {
                        if b.min_m[k] >= b.max_m[k] {
                            return Err(self.err(
                                format!("{key}.box"),
                                format!(
                                    "min must be below max in every axis (axis {k}: {} ≥ {})",
                                    number(b.min_m[k]),
                                    number(b.max_m[k])
                                ),
                            ));
                        }
                    }
                    self.non_negative(&format!("{key}.box.min[2]"), b.min_m[2])?;
                    self.height(&format!("{key}.box.max[2]"), b.max_m[2])?;
                    ComponentShape::Cuboid(*b)
                }
                (None, Some(cy), None) => {
                    self.positive(&format!("{key}.cylinder.radius"), cy.radius_m)?;
                    self.positive(&format!("{key}.cylinder.height"), cy.height_m)?;
                    self.height(&format!("{key}.cylinder.height"), cy.height_m)?;
                    ComponentShape::Cylinder(*cy)
                }
                (None, None, Some(poly)) => {
                    if let Some(defect) = polygon_defect(poly) {
                        return Err(self.err(format!("{key}.polygon"), defect));
                    }
                    let Some(h) = c.height_m else {
                        return Err(self.err(format!("{key}.height"), "a polygon component needs a height"));
                    };
                    self.positive(&format!("{key}.height"), h)?;
                    self.height(&format!("{key}.height"), h)?;
                    ComponentShape::Prism { polygon: poly.clone(), height_m: h }
                }
                _ => {
                    return Err(self.err(
                        &key,
                        format!("component `{}` needs exactly one shape: `box`, `cylinder` or `polygon`", c.name),
                    ));
                }
            };
            if c.height_m.is_some() && !matches!(shape, ComponentShape::Prism { .. }) {
                return Err(self.err(
                    format!("{key}.height"),
                    "`height` belongs to a polygon component (boxes and cylinders carry their own)",
                ));
            }
            let comp = Component { name: c.name.clone(), shape };
            if !grid.rect().contains_rect(&comp.floor_rect()) {
                return Err(self.err(&key, format!("component `{}` reaches outside the grid", c.name)));
            }
            out.push(comp);
        }
        Ok(out)
    }

    fn humans(&self, h: &HumansSpec, grid: &Grid) -> Result<(), InputError> {
        self.positive("humans.clearance", h.clearance_m)?;
        if h.clearance_m > MAX_CLEARANCE_M {
            return Err(self.err(
                "humans.clearance",
                format!(
                    "a clearance of {} m is no person's: it is the radius of free floor one needs to pass, at most \
                     {MAX_CLEARANCE_M} m (0.25 m for the 500 mm gap of ISO 13854)",
                    number(h.clearance_m)
                ),
            ));
        }
        if h.types.is_empty() {
            return Err(self.err("humans.types", "define at least one type of person"));
        }
        for (name, t) in &h.types {
            let key = format!("humans.types.{name}.stature");
            if !(0.5..=2.5).contains(&t.stature_m) {
                return Err(
                    self.err(key, format!("a stature of {} m is not a person's (0.5 to 2.5 m)", number(t.stature_m)))
                );
            }
        }
        if let Access::Segments(segs) = &h.access {
            for (i, s) in segs.iter().enumerate() {
                if s[0] == s[1] {
                    return Err(self.err(format!("humans.access[{i}]"), "an entry segment needs two different points"));
                }
                if !grid.rect().contains_rect(&bounding_rect(s)) {
                    return Err(self.err(format!("humans.access[{i}]"), "the entry segment lies outside the grid"));
                }
            }
        }
        Ok(())
    }

    fn areas(&self, file: &CellFile, grid: &Grid, wp: &Waypoints) -> Result<(), InputError> {
        if file.areas.is_empty() {
            return Err(self.err(
                "areas",
                "at least one area where people are expected is needed: without one nothing is assessed",
            ));
        }
        for (i, a) in file.areas.iter().enumerate() {
            let key = format!("areas[{i}]");
            if !file.humans.types.contains_key(&a.human) {
                let hint = did_you_mean(&a.human, file.humans.types.keys().map(String::as_str))
                    .map(|h| format!(" (did you mean `{h}`?)"))
                    .unwrap_or_else(|| {
                        format!("; defined types: {}", file.humans.types.keys().cloned().collect::<Vec<_>>().join(", "))
                    });
                return Err(self.err(format!("{key}.human"), format!("unknown human type `{}`{hint}", quote(&a.human))));
            }
            self.polygon_in_grid(&format!("{key}.polygon"), &a.polygon, grid)?;
            if let Some(w) = a.during_s {
                check_window(w, wp).map_err(|m| self.err(format!("{key}.during"), m))?;
            }
        }
        Ok(())
    }

    /// The cell, its areas, components, access zones and types of person are named in
    /// reports and file names: an empty name would name nothing, and two entries of a
    /// list with one name could not be told apart.
    fn names(&self, file: &CellFile) -> Result<(), InputError> {
        let blank = |name: &str| name.trim().is_empty();
        if blank(&file.name) {
            return Err(self.err("name", "the cell needs a name (reports and training files are named after it)"));
        }
        if file.humans.types.keys().any(|n| blank(n)) {
            return Err(self.err("humans.types", "a type of person has an empty name; areas refer to types by name"));
        }
        let lists: [(&str, Vec<&str>); 3] = [
            ("areas", file.areas.iter().map(|a| a.name.as_str()).collect()),
            ("components", file.components.iter().map(|c| c.name.as_str()).collect()),
            ("mandatory_access", file.mandatory_access.iter().map(|m| m.name.as_str()).collect()),
        ];
        for (list, names) in lists {
            let mut seen = std::collections::BTreeSet::new();
            for (i, name) in names.iter().enumerate() {
                if blank(name) {
                    return Err(self.err(format!("{list}[{i}].name"), "the name is empty; reports name each entry"));
                }
                if !seen.insert(*name) {
                    return Err(self.err(
                        format!("{list}[{i}].name"),
                        format!("the name `{}` is used twice in `{list}`; give each its own", quote(name)),
                    ));
                }
            }
        }
        Ok(())
    }

    fn polygon_in_grid(&self, key: &str, poly: &[FloorPoint], grid: &Grid) -> Result<(), InputError> {
        if let Some(defect) = polygon_defect(poly) {
            return Err(self.err(key, defect));
        }
        if !grid.rect().contains_rect(&bounding_rect(poly)) {
            return Err(self.err(key, "the polygon reaches outside the grid"));
        }
        Ok(())
    }

    fn risk(&self, r: &RiskSpec) -> Result<(), InputError> {
        if r.acceptable > 5 {
            return Err(self.err("risk.acceptable", format!("risk levels run from 0 to 5, got {}", r.acceptable)));
        }
        if let MatrixSpec::Table(t) = &r.matrix {
            for (i, row) in t.iter().enumerate() {
                if let Some(bad) = row.iter().find(|l| **l > 5 || **l == 0) {
                    return Err(self.err(
                        format!("risk.matrix[{i}]"),
                        format!("matrix entries are risk levels 1 to 5, got {bad}"),
                    ));
                }
            }
        }
        r.body_model(self.path).map(|_| ())
    }

    fn reward(&self, r: &RewardSpec) -> Result<(), InputError> {
        let named = [
            ("alpha_po", r.alpha_po),
            ("cost", r.cost),
            ("success_bonus", r.success_bonus),
            ("invalid_penalty", r.invalid_penalty),
        ];
        for (key, value) in named {
            if !(0.0..=MAX_REWARD_COEFFICIENT).contains(&value) {
                return Err(self.err(
                    format!("reward.{key}"),
                    format!("a reward coefficient lies in [0, {MAX_REWARD_COEFFICIENT}], got {}", number(value)),
                ));
            }
        }
        Ok(())
    }

    fn measure_devices(&self, m: &MeasureDevices) -> Result<(), InputError> {
        if !(1..=MAX_ACTIONS).contains(&m.max_actions) {
            return Err(self.err(
                "measures.max_actions",
                format!("actions per episode are 1 to {MAX_ACTIONS}, got {}", m.max_actions),
            ));
        }
        if m.tcp_zone.max_zones > MAX_ZONES {
            return Err(self.err(
                "measures.tcp_zone.max_zones",
                format!("at most {MAX_ZONES} zones, got {}", m.tcp_zone.max_zones),
            ));
        }
        for (key, points) in [
            ("measures.physical_barrier.max_points", m.physical_barrier.max_points),
            ("measures.detection_barrier.max_points", m.detection_barrier.max_points),
        ] {
            if points > MAX_BARRIER_POINTS {
                return Err(self.err(key, format!("at most {MAX_BARRIER_POINTS} points per barrier, got {points}")));
            }
        }
        self.positive("measures.physical_barrier.height", m.physical_barrier.height_m)?;
        self.positive("measures.physical_barrier.thickness", m.physical_barrier.thickness_m)?;
        if m.physical_barrier.max_points < 2 {
            return Err(self.err("measures.physical_barrier.max_points", "a barrier needs at least 2 points"));
        }
        let db = &m.detection_barrier;
        self.non_negative("measures.detection_barrier.response_time", db.response_time_s)?;
        self.non_negative("measures.detection_barrier.switching_time", db.switching_time_s)?;
        self.positive("measures.detection_barrier.resolution", db.resolution_m)?;
        if db.max_points < 2 {
            return Err(self.err("measures.detection_barrier.max_points", "a barrier needs at least 2 points"));
        }
        // The curtain's minimum distance must be computable, or no curtain could ever count.
        if let Err(e) = crate::limits::iso13855_min_distance(db.response_time_s, db.resolution_m, db.iso13855) {
            let key = if matches!(e, crate::limits::LimitsError::EditionNotImplemented { .. }) {
                "iso13855"
            } else {
                "resolution"
            };
            return Err(self.err(format!("measures.detection_barrier.{key}"), e.to_string()));
        }
        let ratio = m.tcp_zone.min_speed_ratio;
        if !(ratio > 0.0 && ratio <= 1.0) {
            return Err(
                self.err("measures.tcp_zone.min_speed_ratio", format!("a speed ratio lies in (0, 1], got {ratio}"))
            );
        }
        Ok(())
    }
}

impl Waypoints {
    /// Fills the table from rows `[time, q1..qn]`, checking widths and times.
    fn with_rows(mut self, rows: &[Vec<f64>], key_of: impl Fn(usize) -> String) -> Result<Waypoints, InputError> {
        if rows.len() < 2 {
            return Err(InputError::new(
                &self.source,
                &self.key,
                format!("at least 2 waypoints are needed, got {}", rows.len()),
            ));
        }
        let width = self.joints.len() + 1;
        for (i, row) in rows.iter().enumerate() {
            if row.len() != width {
                return Err(InputError::new(
                    &self.source,
                    key_of(i),
                    format!("has {} values, expected {width} (time and {} joints)", row.len(), self.joints.len()),
                ));
            }
            if let Some(j) = row.iter().position(|x| !x.is_finite()) {
                return Err(InputError::new(&self.source, key_of(i), format!("value {} is NaN or infinite", j + 1)));
            }
            if i > 0 && row[0] <= rows[i - 1][0] {
                return Err(InputError::new(
                    &self.source,
                    key_of(i),
                    format!("time {} s does not increase after {} s", number(row[0]), number(rows[i - 1][0])),
                ));
            }
            self.times_s.push(row[0]);
            self.q.push(row[1..].to_vec());
        }
        Ok(self)
    }
}

/// The refusal of `rows` ("123 456", "more than 100 000") waypoints over `max`.
fn over_waypoint_budget(rows: &str, max: usize) -> String {
    format!("{rows} waypoints is over the budget of {max} (raise `budget.max_waypoints` if you mean it)")
}

/// Longest joint name a CSV header may give: URDF joint names are short words, and a
/// longer "name" is a file that is not a trajectory.
const MAX_JOINT_NAME_CHARS: usize = 200;

/// Reads `time,<joint>,...` rows from a CSV file (comma separated, `#` comments; line
/// ends `\n`, `\r\n` or a lone `\r`), stopping at `max_waypoints` rows.
fn read_trajectory_csv(
    csv: &Path,
    joints: &[String],
    cell_path: &Path,
    max_waypoints: usize,
) -> Result<Waypoints, InputError> {
    let text = crate::files::read_capped_text(csv, "trajectory CSV", crate::files::MAX_CSV_BYTES)
        .map_err(|m| InputError::new(cell_path, "trajectory.csv", m))?;
    // Old Mac exports end lines with a lone CR; `lines()` would see a single line.
    let text = if text.contains('\n') { text } else { text.replace('\r', "\n") };
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let Some((header_at, header)) = lines.next() else {
        return Err(InputError::new(csv, "", "the trajectory CSV is empty"));
    };
    let header_key = format!("line {}", header_at + 1);
    let names: Vec<String> = header.split(',').map(|s| s.trim().to_string()).collect();
    if names.first().map(String::as_str) != Some("time") {
        return Err(InputError::new(csv, header_key, "the header must start with `time`, followed by the joint names"));
    }
    if let Some((c, long)) = names.iter().enumerate().find(|(_, n)| n.chars().count() > MAX_JOINT_NAME_CHARS) {
        return Err(InputError::new(
            csv,
            header_key,
            format!("column {} `{}` is too long for a joint name; is this a trajectory CSV?", c + 1, quote(long)),
        ));
    }
    let csv_joints = names[1..].to_vec();
    if !joints.is_empty() && joints != csv_joints.as_slice() {
        return Err(InputError::new(
            cell_path,
            "trajectory.joints",
            format!(
                "the joints ({}) differ from the CSV header ({})",
                quote(&joints.join(", ")),
                quote(&csv_joints.join(", "))
            ),
        ));
    }
    let mut rows = Vec::new();
    let mut line_numbers = Vec::new();
    for (n, line) in lines {
        if rows.len() == max_waypoints {
            let rows = format!("more than {max_waypoints}");
            return Err(InputError::new(cell_path, "trajectory.csv", over_waypoint_budget(&rows, max_waypoints)));
        }
        let mut row = Vec::with_capacity(names.len());
        for (c, field) in line.split(',').enumerate() {
            let x: f64 = field.trim().parse().map_err(|_| {
                InputError::new(
                    csv,
                    format!("line {}", n + 1),
                    format!("column {} `{}` is not a number", c + 1, quote(field.trim())),
                )
            })?;
            row.push(x);
        }
        rows.push(row);
        line_numbers.push(n + 1);
    }
    Waypoints {
        joints: csv_joints,
        times_s: vec![],
        q: vec![],
        source: csv.to_path_buf(),
        key: "trajectory.csv".into(),
    }
    .with_rows(&rows, |i| line_numbers.get(i).map(|n| format!("line {n}")).unwrap_or_default())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_key_hint() {
        let m = explain_serde_error("unknown field `surface_point`, expected one of `urdf`, `surface_points`");
        assert_eq!(m, "unknown key `surface_point` (did you mean `surface_points`?)");
    }

    #[test]
    fn grid_cell_of_far_edge_is_last_cell() {
        let g = Grid { origin_m: [0.0, 0.0], cell_m: 0.5, nx: 4, ny: 2 };
        assert_eq!(g.cell_of([2.0, 1.0]), Some((3, 1)));
        assert_eq!(g.cell_of([0.0, 0.0]), Some((0, 0)));
        assert_eq!(g.cell_of([2.01, 0.0]), None);
        assert_eq!(g.cell_of([0.74, 0.26]), Some((1, 0)));
    }
}
