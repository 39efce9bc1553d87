//! The families of generated workstations, each built so that a different kind
//! of measure is the planted answer (docs/generate.md, "Families"):
//!
//! - [`Family::Aisle`]: a third-party aisle passes the robot cell within reach of the
//!   gripper's picks, which the robot never crosses: a light curtain across the floor
//!   between them;
//! - [`Family::HandOver`]: the robot comes within the operator's reach only while it
//!   sets the part down in front of them: a TCP zone round that hand-over, active only
//!   then;
//! - [`Family::Enclosure`]: the robot works inside guard walls with a loading door,
//!   and parks while the operator loads: a light curtain across the door, active
//!   while the robot moves;
//! - [`Family::SharedTable`]: operator and robot share one table, as in the examples:
//!   a TCP zone just over the spot where the gripper sets the part down (contact
//!   limiting), whenever the TCP is in it;
//! - [`Family::HighShelf`] (the hard mix): the robot takes parts off a shelf at head
//!   height beside a walkway and sets them down in front of the operator: a fence round
//!   the shelf's walkway side, where no speed makes a head contact acceptable, and TCP
//!   zones over the pick and the hand-over. No zone alone, however large, is accepted.

use std::f64::consts::PI;

use nalgebra::{Isometry3, Translation3, UnitQuaternion};

use super::arms::ArmModel;
use super::clearance::{ArmGeometry, Obstacles, Sweep};
use super::dice::Dice;
use super::layout::{Area, GRID_CELL_M, Part, Rect, Shape, Side, snap_down, snap_up};
use super::motion::{Kin, Pace, Row, Step, Target, program_rows};
use riskrl_core::robot::Robot;

/// The kinds of generated workstation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Family {
    Aisle,
    HandOver,
    Enclosure,
    SharedTable,
    HighShelf,
}

/// Which families a run of `riskrl generate` draws from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mix {
    /// The four families of [`Family::DEFAULT_MIX`], with even odds.
    Default,
    /// Cells that need separation and zones together ([`Family::HARD_MIX`]): the
    /// whole-grid zone, or any set of zones, is never accepted there.
    Hard,
}

impl Mix {
    /// The mix's name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Mix::Default => "default",
            Mix::Hard => "hard",
        }
    }
}

impl Family {
    /// The families of the default mix; their order is part of every seed's cells.
    pub const DEFAULT_MIX: [Family; 4] = [Family::Aisle, Family::HandOver, Family::Enclosure, Family::SharedTable];
    /// The families of the hard mix.
    pub const HARD_MIX: [Family; 1] = [Family::HighShelf];

    /// The family's name in the files.
    pub fn name(self) -> &'static str {
        match self {
            Family::Aisle => "aisle",
            Family::HandOver => "hand-over",
            Family::Enclosure => "enclosure",
            Family::SharedTable => "shared-table",
            Family::HighShelf => "high-shelf",
        }
    }

    /// What the family is, for the cell file's comment.
    pub(super) fn describe(self) -> &'static str {
        match self {
            Family::Aisle => "a third-party aisle passes within reach of the gripper's picks, which never cross it",
            Family::HandOver => {
                "the robot comes within the operator's reach only to set the part down in front of them"
            }
            Family::Enclosure => {
                "the robot works inside guard walls with a loading door and parks while the operator loads"
            }
            Family::SharedTable => {
                "operator and robot share one table; the gripper sets the part down in front of the operator"
            }
            Family::HighShelf => {
                "the robot takes parts off a shelf at head height beside a walkway and sets them down in front of \
                 the operator"
            }
        }
    }

    /// The mix the family belongs to.
    pub fn mix(self) -> Mix {
        if Family::HARD_MIX.contains(&self) { Mix::Hard } else { Mix::Default }
    }

    /// Even odds within the mix: in the default mix half the cells plant separation,
    /// half a speed zone.
    pub(super) fn draw(dice: &mut Dice, mix: Mix) -> Family {
        match mix {
            Mix::Default => dice.pick(&Family::DEFAULT_MIX),
            Mix::Hard => dice.pick(&Family::HARD_MIX),
        }
    }
}

/// The measures a family plants, from what it built.
#[derive(Debug, Clone)]
pub(super) enum Planted {
    /// A light curtain across the grid along the line at `line_m` on `side`'s axis,
    /// between the robot and the aisle beyond it on that side.
    AisleCurtain { side: Side, line_m: f64 },
    /// A TCP zone round the motion while it is dangerous to the operator at the
    /// station, active only then; `place_row` is the row where it sets the part down.
    HandOverZone { place_row: usize },
    /// A light curtain along `door` (a floor segment), active from the start of the
    /// cycle until the robot has parked at row `park_row`.
    DoorCurtain { door: [[f64; 2]; 2], park_row: usize },
    /// TCP zones round the TCP's path between the rows of `place` (the gripper's
    /// descent to the shared table, the release and the retract) and, when the tray
    /// is within the operator's reach too, of `pick`, each active whenever the TCP is
    /// in it.
    TableZones { place: (usize, usize), pick: Option<(usize, usize)> },
    /// A fence along `fence` (round the shelf's walkway side), then, as the hazards
    /// left ask for them, a TCP zone round the TCP's path by the walkway (whenever the
    /// TCP is in it) and one round the hand-over at `place_row`.
    ShelfFence { fence: Vec<[f64; 2]>, place_row: usize },
}

/// A drawn cell before it is written out.
pub(super) struct Draft {
    pub family: Family,
    pub arm: &'static ArmModel,
    pub mount: &'static str,
    pub base_z_m: f64,
    pub yaw_rad: f64,
    pub payload_kg: f64,
    pub reaction_time_s: f64,
    pub chart_scale: f64,
    pub surface_points: usize,
    pub cubic: bool,
    pub rows: Vec<Row>,
    /// Frames per cycle; set once the motion is timed.
    pub frames: usize,
    /// `parts[0]` is the robot's mount.
    pub parts: Vec<Part>,
    pub grid: Rect,
    pub clearance_m: f64,
    /// `None` for `border`.
    pub access: Option<Vec<[[f64; 2]; 2]>>,
    pub statures_m: [f64; 2],
    pub areas: Vec<Area>,
    /// The mandatory access area where the operator loads, if there is an operator.
    pub loading: Option<Rect>,
    pub planted: Planted,
    /// What a family still has to place once the robot's stopping is known.
    pub pending: Pending,
}

/// What is placed from a first build of the scene: where a light curtain is far
/// enough from the stopping robot (ISO 13855) decides where the aisle or the door is.
#[derive(Debug, Clone)]
pub(super) enum Pending {
    Nothing,
    /// The aisle beyond the curtain on `side`: its width, and the grid's margin.
    Aisle {
        side: Side,
        width_m: f64,
        exposure: &'static str,
        margin_m: f64,
    },
    /// The guard walls round `inside` and the door on `side`.
    Enclosure(EnclosurePlan),
    /// The walkway beyond the high shelf on `side`: its width, and the grid's margin.
    Walkway {
        side: Side,
        width_m: f64,
        exposure: &'static str,
        margin_m: f64,
    },
}

/// An enclosure still to be closed: everything inside it and how it is drawn.
#[derive(Debug, Clone)]
pub(super) struct EnclosurePlan {
    pub side: Side,
    /// The floor inside the walls, but for the door side (placed later).
    pub inside: Rect,
    pub door_width_m: f64,
    /// Where the door lies across its wall, from -1 to 1.
    pub door_at: f64,
    pub station_depth_m: f64,
    pub loading_depth_m: f64,
    pub margin_m: f64,
    pub park_row: usize,
}

/// The operator's station where parts are handed over.
pub(super) const HAND_OVER_AREA: &str = "station";

/// Thickness and height of a guard wall, m: a mesh panel on posts.
pub(super) const WALL_THICKNESS_M: f64 = 0.06;
const WALL_HEIGHT_M: f64 = 2.0;

/// How far a robot point may come to an area where nobody is to be reached, m: the
/// hand's reach (0.85 m, docs/risk-model.md §2) and the reach disc's rounding to
/// grid cells (docs/risk-model.md §4).
pub(super) const OUT_OF_REACH_M: f64 = 1.0;

/// Draws a layout and a program of `family` for `arm`; `Err` says why the draw failed.
pub(super) fn draw(
    dice: &mut Dice,
    family: Family,
    arm: &'static ArmModel,
    robot: &Robot,
    geometry: &ArmGeometry,
) -> Result<Draft, String> {
    let sides = dice.shuffled_sides();
    let mount = Mount::draw(dice, family, sides[0]);
    let yaw_rad = dice.stepped(-PI, PI, 0.0001);
    let base = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, mount.base_z_m),
        UnitQuaternion::from_euler_angles(0.0, 0.0, yaw_rad),
    );
    let kin = Kin::new(arm, robot, geometry, base);
    let clearance_m = dice.stepped(0.2, 0.3, 0.05);
    let mut d = Draft {
        family,
        arm,
        mount: mount.describe,
        base_z_m: mount.base_z_m,
        yaw_rad,
        payload_kg: dice.stepped(0.5, arm.max_payload_kg, 0.1),
        reaction_time_s: dice.stepped(0.05, 0.1, 0.005),
        chart_scale: dice.stepped(1.0, 1.3, 0.01),
        surface_points: 100 * (2 + dice.below(2)),
        cubic: dice.chance(0.3),
        rows: Vec::new(),
        frames: 0,
        parts: vec![mount.part.clone()],
        grid: mount.part.rect,
        clearance_m,
        access: None,
        statures_m: [dice.stepped(1.6, 1.9, 0.01), dice.stepped(1.6, 1.9, 0.01)],
        areas: Vec::new(),
        loading: None,
        planted: Planted::AisleCurtain { side: sides[0], line_m: 0.0 },
        pending: Pending::Nothing,
    };
    match family {
        Family::Aisle => aisle(dice, &mut d, &kin, &mount, sides)?,
        Family::HandOver => hand_over(dice, &mut d, &kin, &mount, sides)?,
        Family::Enclosure => enclosure(dice, &mut d, &kin, &mount, sides)?,
        Family::SharedTable => shared_table(dice, &mut d, &kin, sides)?,
        Family::HighShelf => high_shelf(dice, &mut d, &kin, &mount, sides)?,
    }
    Ok(d)
}

/// The robot's mount: a table of its own or a pedestal, its top the base height.
struct Mount {
    part: Part,
    base_z_m: f64,
    /// Half its edge (a pedestal's radius), m.
    half_m: f64,
    describe: &'static str,
}

impl Mount {
    /// A table of its own or a pedestal at the origin; for the shared-table family,
    /// the shared table reaching out on `side`, the robot near its back edge.
    fn draw(dice: &mut Dice, family: Family, side: Side) -> Mount {
        if family == Family::SharedTable {
            let base_z_m = dice.stepped(0.72, 0.9, 0.01);
            let back = dice.stepped(0.15, 0.25, 0.01);
            let length = dice.stepped(1.1, 1.5, 0.05);
            let width = dice.stepped(0.8, 1.2, 0.05);
            let rect =
                Rect::along(side.axis, -side.sign * back, side.sign * (length - back), -width / 2.0, width / 2.0);
            let part = Part {
                name: "shared_table".into(),
                what: "the shared table, the robot on one end",
                rect,
                top_m: base_z_m,
                shape: Shape::Box,
            };
            return Mount { part, base_z_m, half_m: back, describe: "the shared table" };
        }
        let on_table = dice.chance(0.5);
        let (half_m, base_z_m) = if on_table {
            (dice.stepped(0.25, 0.4, 0.05), dice.stepped(0.7, 0.95, 0.01))
        } else {
            (dice.stepped(0.12, 0.2, 0.01), dice.stepped(0.5, 1.0, 0.01))
        };
        let rect = Rect { x0: -half_m, y0: -half_m, x1: half_m, y1: half_m };
        let part = Part {
            name: if on_table { "robot_table".into() } else { "robot_pedestal".into() },
            what: if on_table { "the robot's own table" } else { "the robot's pedestal" },
            rect,
            top_m: base_z_m,
            shape: if on_table { Shape::Box } else { Shape::Cylinder },
        };
        Mount { part, base_z_m, half_m, describe: if on_table { "its own table" } else { "a pedestal" } }
    }
}

/// A work table or conveyor (with odds `conveyor_odds`) on `side` of the mount, its
/// near face 5 cm to `gap_max_m` beyond the mount's edge at `mount_half_m`.
fn work_surface(
    dice: &mut Dice,
    side: Side,
    mount_half_m: f64,
    gap_max_m: f64,
    index: usize,
    conveyor_odds: f64,
) -> Part {
    let near_m = mount_half_m + dice.stepped(0.05, gap_max_m, 0.05);
    let conveyor = dice.chance(conveyor_odds);
    let (depth, width, top) = if conveyor {
        (dice.stepped(0.3, 0.5, 0.05), dice.stepped(1.2, 2.4, 0.1), dice.stepped(0.75, 1.0, 0.01))
    } else {
        (dice.stepped(0.5, 0.8, 0.05), dice.stepped(0.6, 1.2, 0.05), dice.stepped(0.7, 0.95, 0.01))
    };
    let lateral = dice.stepped(-0.3, 0.3, 0.05);
    let rect = Rect::along(
        side.axis,
        side.sign * near_m,
        side.sign * (near_m + depth),
        lateral - width / 2.0,
        lateral + width / 2.0,
    );
    Part {
        name: if conveyor { format!("conveyor_{index}") } else { format!("work_table_{index}") },
        what: if conveyor { "conveyor (work surface)" } else { "work table (work surface)" },
        rect,
        top_m: top,
        shape: if conveyor { Shape::Polygon } else { Shape::Box },
    }
}

/// A surface's top less a 5 cm edge: where the TCP may be over it.
fn top_of(p: &Part) -> Rect {
    p.rect.grown(-0.05)
}

/// TCP height over the work surface above a pick or place, m.
const APPROACH_HEIGHT_M: (f64, f64) = (0.12, 0.35);
/// TCP height over the work surface at a pick or place: fingertips round the part,
/// the gripper's geometry clear of the top (docs/generate.md, "Motion").
const GRASP_HEIGHT_M: (f64, f64) = (0.04, 0.1);

/// The pick-and-place program between `pick` and `place` spots (over surfaces of
/// the given tops), with dwells; `park_s` adds a wait at the end, back above the pick.
struct Program<'a> {
    pick: (Rect, f64),
    place: (Rect, f64),
    pick_wait_s: f64,
    place_wait_s: f64,
    park_s: Option<f64>,
    pace: Pace,
    obstacles: &'a Obstacles,
}

/// Notes of the program's key rows, as the cell file shows them.
pub(super) const ABOVE_PICK: &str = "above the pick";
pub(super) const PICK: &str = "pick";
pub(super) const LIFT: &str = "lift";
pub(super) const ABOVE_PLACE: &str = "above the place";
pub(super) const PLACE: &str = "place";
pub(super) const RETRACT: &str = "retract";
pub(super) const BACK: &str = "back above the pick";
pub(super) const PARK: &str = "parked above the pick while the operator loads (= first row: a cycle)";

impl Program<'_> {
    fn rows(&self, dice: &mut Dice, kin: &Kin, arm: &ArmModel) -> Result<Vec<Row>, String> {
        let above = |spot: (Rect, f64), toward| Target {
            spot: spot.0,
            top_m: spot.1,
            height_m: APPROACH_HEIGHT_M,
            near: None,
            toward,
        };
        let grasp = |spot: (Rect, f64), near| Target {
            spot: spot.0,
            top_m: spot.1,
            height_m: GRASP_HEIGHT_M,
            near: Some(near),
            toward: None,
        };
        let q_above_pick = kin.draw_over(dice, arm, &above(self.pick, None), self.obstacles)?;
        let q_pick = kin.draw_over(dice, arm, &grasp(self.pick, &q_above_pick), self.obstacles)?;
        let q_above_place = kin.draw_over(dice, arm, &above(self.place, Some(&q_above_pick)), self.obstacles)?;
        let q_place = kin.draw_over(dice, arm, &grasp(self.place, &q_above_place), self.obstacles)?;
        let mv = |q: &Vec<f64>, note| Step::Move { to: q.clone(), note };
        let mut steps = vec![
            mv(&q_pick, PICK),
            Step::Dwell { s: self.pick_wait_s, note: "gripper closed" },
            mv(&q_above_pick, LIFT),
            mv(&q_above_place, ABOVE_PLACE),
            mv(&q_place, PLACE),
            Step::Dwell { s: self.place_wait_s, note: "gripper open" },
            mv(&q_above_place, RETRACT),
        ];
        match self.park_s {
            Some(s) => {
                steps.push(mv(&q_above_pick, BACK));
                steps.push(Step::Dwell { s, note: PARK });
            }
            None => steps.push(mv(&q_above_pick, "back above the pick (= first row: a cycle)")),
        }
        Ok(program_rows(kin, arm, (&q_above_pick, ABOVE_PICK), &steps, self.pace))
    }
}

/// Cobot speeds near people: a share of the joints' limits and a TCP cap of 0.4 to
/// 1.0 m/s (docs/generate.md).
fn collaborative_pace(dice: &mut Dice) -> Pace {
    Pace { joint_share: dice.range(0.2, 0.5), accel_share: dice.range(0.5, 1.0), point_cap_mps: dice.range(0.4, 1.0) }
}

/// The index of the row with `note`.
pub(super) fn row_of(rows: &[Row], note: &str) -> usize {
    rows.iter().position(|r| r.note == Some(note)).unwrap_or(0)
}

/// Every pair of parts apart (a layout whose surfaces overlap is drawn again).
fn apart(parts: &[Part]) -> Result<(), String> {
    for a in 0..parts.len() {
        for b in a + 1..parts.len() {
            if parts[a].rect.overlaps(&parts[b].rect) {
                return Err(format!("{} overlaps {}", parts[a].name, parts[b].name));
            }
        }
    }
    Ok(())
}

/// The operator's station beyond `face` of `surface` on `side`, with the mandatory
/// loading area in it, a clearance and a grid cell off the surface, so that it is
/// reachable without measures.
fn station_across(dice: &mut Dice, d: &mut Draft, surface: Rect, side: Side, exposure: &'static str) -> Rect {
    let edge = surface.face(side);
    let (c0, c1) = surface.across(side);
    let depth = dice.stepped(0.5, 0.8, 0.05);
    let station = Rect::along(side.axis, edge, edge + side.sign * depth, c0, c1);
    let from = edge + side.sign * (d.clearance_m + GRID_CELL_M);
    let loading_depth = dice.stepped(0.2, 0.3, 0.05);
    let mid = (c0 + c1) / 2.0;
    d.loading = Some(Rect::along(side.axis, from, from + side.sign * loading_depth, mid - 0.2, mid + 0.2));
    d.areas.push(Area { name: HAND_OVER_AREA, human: "operator", exposure, rect: station });
    station
}

/// Everything in the layout and the arm's footprint, with a margin, on whole cells.
pub(super) fn grid_round(things: Rect, margin_m: f64) -> Rect {
    Rect {
        x0: snap_down(things.x0 - margin_m),
        y0: snap_down(things.y0 - margin_m),
        x1: snap_up(things.x1 + margin_m),
        y1: snap_up(things.y1 + margin_m),
    }
}

/// The extent of the parts and areas.
fn extent(d: &Draft) -> Rect {
    let parts = d.parts.iter().map(|p| p.rect);
    let areas = d.areas.iter().map(|a| a.rect);
    parts.chain(areas).chain(d.loading).fold(d.parts[0].rect, |acc, r| acc.union(&r))
}

/// One to three doors on the edges of the grid (one per edge), or `border`.
fn draw_access(dice: &mut Dice, grid: &Rect) -> Option<Vec<[[f64; 2]; 2]>> {
    if dice.chance(0.5) {
        return None;
    }
    let edges = dice.shuffled_sides();
    let n = 1 + dice.below(3);
    Some(
        edges[..n]
            .iter()
            .map(|&side| {
                let len = dice.stepped(0.8, 1.5, 0.05);
                let edge = grid.face(side);
                let (lo, hi) = grid.across(side);
                let from = dice.stepped(lo, (hi - len).max(lo), 0.05);
                let to = (from + len).min(hi);
                match side.axis {
                    super::layout::Axis::X => [[edge, from], [edge, to]],
                    super::layout::Axis::Y => [[from, edge], [to, edge]],
                }
            })
            .collect(),
    )
}

/// A pillar or a rack on free floor in the layout's corners, out of the arm's reach
/// and a walkway of two clearances from everything, or nothing.
fn clutter(dice: &mut Dice, d: &mut Draft, footprint: Rect) {
    let pillar = dice.chance(0.5);
    if !dice.chance(0.4) {
        return;
    }
    let (w, depth, top) = if pillar {
        let r = dice.stepped(0.15, 0.25, 0.01);
        (2.0 * r, 2.0 * r, 3.0)
    } else {
        (dice.stepped(0.8, 1.6, 0.1), dice.stepped(0.4, 0.6, 0.05), dice.stepped(1.8, 2.2, 0.1))
    };
    let walkway = 2.0 * d.clearance_m + 2.0 * GRID_CELL_M;
    let all = extent(d);
    let keep_clear: Vec<Rect> =
        d.parts.iter().map(|p| p.rect).chain(d.areas.iter().map(|a| a.rect)).chain(d.loading).collect();
    let reach = footprint.grown(OUT_OF_REACH_M);
    for _ in 0..20 {
        let x = dice.stepped(all.x0 - 0.3, all.x1 + 0.3, 0.05);
        let y = dice.stepped(all.y0 - 0.3, all.y1 + 0.3, 0.05);
        let rect = Rect { x0: x - w / 2.0, y0: y - depth / 2.0, x1: x + w / 2.0, y1: y + depth / 2.0 };
        if !reach.overlaps(&rect) && !keep_clear.iter().any(|o| o.grown(walkway).overlaps(&rect)) {
            let n = d.parts.len();
            d.parts.push(Part {
                name: if pillar { format!("pillar_{n}") } else { format!("rack_{n}") },
                what: if pillar { "building pillar" } else { "storage rack" },
                rect,
                top_m: top,
                shape: if pillar { Shape::Cylinder } else { Shape::Box },
            });
            return;
        }
    }
}

/// (a) The aisle: the robot picks from a conveyor along the side where third parties
/// pass and places on a table elsewhere; nobody else works at the cell.
fn aisle(dice: &mut Dice, d: &mut Draft, kin: &Kin, mount: &Mount, sides: [Side; 4]) -> Result<(), String> {
    let side = sides[0];
    let place_side = if dice.chance(0.5) { side.opposite() } else { sides[1] };
    let conveyor = work_surface(dice, side, mount.half_m, 0.2, 1, 1.0);
    let table = work_surface(dice, place_side, mount.half_m, 0.3, 2, 0.3);
    d.parts.extend([conveyor.clone(), table.clone()]);
    apart(&d.parts)?;
    let obstacles = Obstacles::new(&d.parts, 0);
    // Moderate speeds: a fast arm needs its curtain so far out that the aisle would
    // be out of reach and the cell safe as it is.
    let pace = Pace {
        joint_share: dice.range(0.2, 0.4),
        accel_share: dice.range(0.5, 1.0),
        point_cap_mps: dice.range(0.4, 0.9),
    };
    let program = Program {
        pick: (top_of(&conveyor), conveyor.top_m),
        place: (top_of(&table), table.top_m),
        pick_wait_s: dice.stepped(0.2, 0.6, 0.01),
        place_wait_s: dice.stepped(0.2, 0.6, 0.01),
        park_s: None,
        pace,
        obstacles: &obstacles,
    };
    let rows = program.rows(dice, kin, d.arm)?;
    d.rows = rows;
    d.pending = Pending::Aisle {
        side,
        width_m: dice.stepped(0.8, 1.4, 0.05),
        exposure: dice.pick(&["daily", "weekly"]),
        margin_m: dice.stepped(0.3, 0.6, 0.05),
    };
    d.planted = Planted::AisleCurtain { side, line_m: 0.0 };
    Ok(())
}

/// (b) The hand-over: the robot picks on one side and places on the table the
/// operator works at, across from it.
fn hand_over(dice: &mut Dice, d: &mut Draft, kin: &Kin, mount: &Mount, sides: [Side; 4]) -> Result<(), String> {
    let pick_side = sides[0];
    let place_side = if dice.chance(0.7) { pick_side.opposite() } else { sides[1] };
    let pick = work_surface(dice, pick_side, mount.half_m, 0.3, 1, 0.4);
    let place = work_surface(dice, place_side, mount.half_m, 0.3, 2, 0.0);
    d.parts.extend([pick.clone(), place.clone()]);
    apart(&d.parts)?;
    let exposure = dice.pick(&["hourly", "daily"]);
    station_across(dice, d, place.rect, place_side, exposure);
    // The part is set down in the half of the table next to the operator.
    let near = top_of(&place).half_towards(place_side);
    let obstacles = Obstacles::new(&d.parts, 0);
    let program = Program {
        pick: (top_of(&pick), pick.top_m),
        place: (near, place.top_m),
        // The gripper waits at the pick for the next part.
        pick_wait_s: dice.stepped(0.5, 1.5, 0.01),
        place_wait_s: dice.stepped(0.2, 0.6, 0.01),
        park_s: None,
        pace: collaborative_pace(dice),
        obstacles: &obstacles,
    };
    let rows = program.rows(dice, kin, d.arm)?;
    let place_row = row_of(&rows, PLACE);
    d.rows = rows;
    d.planted = Planted::HandOverZone { place_row };
    Ok(())
}

/// (c) The enclosure: pick and place on two sides inside guard walls; the door on a
/// third side, the operator's station outside it.
fn enclosure(dice: &mut Dice, d: &mut Draft, kin: &Kin, mount: &Mount, sides: [Side; 4]) -> Result<(), String> {
    let pick_side = sides[0];
    let place_side = if dice.chance(0.5) { pick_side.opposite() } else { sides[1] };
    let door_side = sides.into_iter().find(|s| *s != pick_side && *s != place_side).unwrap_or(sides[3]);
    let pick = work_surface(dice, pick_side, mount.half_m, 0.2, 1, 0.4);
    let place = work_surface(dice, place_side, mount.half_m, 0.2, 2, 0.3);
    d.parts.extend([pick.clone(), place.clone()]);
    apart(&d.parts)?;
    let obstacles = Obstacles::new(&d.parts, 0);
    // Inside guarding a robot may run at its industrial speeds, up to the 1.5 m/s
    // TCP cap of docs/generate.md.
    let pace = Pace {
        joint_share: dice.range(0.3, 0.6),
        accel_share: dice.range(0.5, 1.0),
        point_cap_mps: dice.range(0.8, 1.5),
    };
    let program = Program {
        pick: (top_of(&pick), pick.top_m),
        place: (top_of(&place), place.top_m),
        pick_wait_s: dice.stepped(0.2, 0.6, 0.01),
        place_wait_s: dice.stepped(0.2, 0.6, 0.01),
        park_s: Some(dice.stepped(1.0, 2.0, 0.01)),
        pace,
        obstacles: &obstacles,
    };
    let rows = program.rows(dice, kin, d.arm)?;
    let park_row = row_of(&rows, BACK);
    d.rows = rows;
    let inside = d.parts.iter().fold(d.parts[0].rect, |acc, p| acc.union(&p.rect));
    d.pending = Pending::Enclosure(EnclosurePlan {
        side: door_side,
        inside,
        door_width_m: dice.stepped(0.9, 1.2, 0.05),
        door_at: dice.range(-0.6, 0.6),
        station_depth_m: dice.stepped(0.6, 0.9, 0.05),
        loading_depth_m: dice.stepped(0.2, 0.3, 0.05),
        margin_m: dice.stepped(0.3, 0.6, 0.05),
        park_row,
    });
    d.planted = Planted::DoorCurtain { door: [[0.0; 2]; 2], park_row };
    Ok(())
}

/// (d) The shared table: the robot stands on one end of the table, picks from a tray
/// beside it and sets the part down in front of the operator at the other end.
fn shared_table(dice: &mut Dice, d: &mut Draft, kin: &Kin, sides: [Side; 4]) -> Result<(), String> {
    let side = sides[0];
    let table = d.parts[0].rect;
    let exposure = dice.pick(&["hourly", "daily"]);
    let station = station_across(dice, d, table, side, exposure);
    // The tray beside the robot; the place in the operator's half of the table.
    let (c0, c1) = table.across(side);
    let far = side.out([table.face(side); 2]);
    let tray = if dice.chance(0.5) { (0.15, c1 - 0.08) } else { (c0 + 0.08, -0.15) };
    let tray = Rect::along(side.axis, 0.1 * side.sign, 0.4 * side.sign, tray.0, tray.1);
    let place = Rect::along(side.axis, (far - 0.45) * side.sign, (far - 0.12) * side.sign, c0 + 0.1, c1 - 0.1);
    let obstacles = Obstacles::new(&d.parts, 0);
    let program = Program {
        pick: (tray, d.base_z_m),
        place: (place, d.base_z_m),
        pick_wait_s: dice.stepped(0.3, 1.0, 0.01),
        place_wait_s: dice.stepped(0.2, 0.6, 0.01),
        park_s: None,
        pace: collaborative_pace(dice),
        obstacles: &obstacles,
    };
    let rows = program.rows(dice, kin, d.arm)?;
    let place = (row_of(&rows, ABOVE_PLACE), row_of(&rows, RETRACT));
    let pick = (tray.gap_to(&station) <= OUT_OF_REACH_M).then(|| (0, row_of(&rows, LIFT)));
    d.rows = rows;
    d.planted = Planted::TableZones { place, pick };
    Ok(())
}

/// The high shelf's top, m: from about the face of a short person to the skull of a
/// tall one (docs/risk-model.md §2: at statures 1.60–1.90 m the head's bands run
/// from 1.42 to 1.95 m), so that the gripper over it is at head height.
const SHELF_TOP_M: (f64, f64) = (1.25, 1.40);

/// How far the fence round the high shelf stands off its walkway face, m: beyond the
/// head's 0.15 m reach (docs/risk-model.md §2), the reach disc's rounding to a cell
/// and the gripper's overhang past the shelf's edge.
pub(super) const SHELF_FENCE_OFF_M: f64 = 0.35;
/// How far its returns run beside the shelf's ends, m: clear of the arm over the
/// shelf, and too narrow a gap for anyone to step into.
pub(super) const SHELF_FENCE_GAP_M: f64 = 0.25;

/// The walkway beside the high shelf.
pub(super) const WALKWAY_AREA: &str = "walkway";

/// (e) The high shelf (the hard mix): the robot takes parts off a shelf at head height
/// (a buffer shelf, a machine's outfeed) whose far side borders a walkway, and sets them
/// down on the table in front of the operator's station across from it (opposite, 70 %,
/// or beside, 30 %). A passer-by's head is within reach of the gripper at the pick,
/// and no speed makes a head contact acceptable (docs/risk-model.md §6): only keeping
/// people off the shelf's walkway side does.
fn high_shelf(dice: &mut Dice, d: &mut Draft, kin: &Kin, mount: &Mount, sides: [Side; 4]) -> Result<(), String> {
    let shelf_side = sides[0];
    let place_side = if dice.chance(0.7) { shelf_side.opposite() } else { sides[1] };
    let near_m = mount.half_m + dice.stepped(0.05, 0.15, 0.05);
    let depth = dice.stepped(0.3, 0.4, 0.05);
    let width = dice.stepped(0.6, 1.0, 0.05);
    let lateral = dice.stepped(-0.2, 0.2, 0.05);
    let shelf = Part {
        name: "shelf_1".into(),
        what: "shelf at head height (work surface)",
        rect: Rect::along(
            shelf_side.axis,
            shelf_side.sign * near_m,
            shelf_side.sign * (near_m + depth),
            lateral - width / 2.0,
            lateral + width / 2.0,
        ),
        top_m: dice.stepped(SHELF_TOP_M.0, SHELF_TOP_M.1, 0.01),
        shape: Shape::Box,
    };
    let place = work_surface(dice, place_side, mount.half_m, 0.3, 2, 0.0);
    d.parts.extend([shelf.clone(), place.clone()]);
    apart(&d.parts)?;
    let exposure = dice.pick(&["hourly", "daily"]);
    station_across(dice, d, place.rect, place_side, exposure);
    // The pick in the half of the shelf next to the walkway, the place in the half of
    // the table next to the operator.
    let obstacles = Obstacles::new(&d.parts, 0);
    let program = Program {
        pick: (top_of(&shelf).half_towards(shelf_side), shelf.top_m),
        place: (top_of(&place).half_towards(place_side), place.top_m),
        pick_wait_s: dice.stepped(0.2, 0.6, 0.01),
        place_wait_s: dice.stepped(0.2, 0.6, 0.01),
        park_s: None,
        pace: collaborative_pace(dice),
        obstacles: &obstacles,
    };
    let rows = program.rows(dice, kin, d.arm)?;
    let place_row = row_of(&rows, PLACE);
    d.rows = rows;
    d.pending = Pending::Walkway {
        side: shelf_side,
        width_m: dice.stepped(0.8, 1.2, 0.05),
        exposure: dice.pick(&["daily", "weekly"]),
        margin_m: dice.stepped(0.3, 0.6, 0.05),
    };
    d.planted = Planted::ShelfFence { fence: Vec::new(), place_row };
    Ok(())
}

/// Places the walkway along the high shelf's far face and the grid round everything,
/// and plans the fence: round the shelf's walkway side, [`SHELF_FENCE_OFF_M`] off its
/// face, its returns [`SHELF_FENCE_GAP_M`] beside the shelf's ends back to the face
/// towards the robot, so that the strip it closes off is reachable from nowhere.
pub(super) fn place_walkway(d: &mut Draft, sweep: &Sweep) {
    let Pending::Walkway { side, width_m, exposure, margin_m } = d.pending.clone() else { return };
    let Planted::ShelfFence { place_row, .. } = d.planted.clone() else { return };
    let shelf = d.parts[1].rect;
    let near = shelf.face(side);
    let far = near + side.sign * width_m;
    let around = grid_round(extent(d).union(&sweep.footprint), margin_m);
    let beyond = far + side.sign * margin_m;
    let face = if side.sign > 0.0 { beyond.max(around.face(side)) } else { beyond.min(around.face(side)) };
    let grid = grid_round(around.with_face(side, face), 0.0);
    let (c0, c1) = grid.across(side);
    d.areas.push(Area {
        name: WALKWAY_AREA,
        human: "third_party",
        exposure,
        rect: Rect::along(side.axis, near, far, c0, c1),
    });
    d.grid = grid;
    let (s0, s1) = shelf.across(side);
    let (back, out) = (shelf.face(side.opposite()), near + side.sign * SHELF_FENCE_OFF_M);
    let at = |along: f64, across: f64| match side.axis {
        super::layout::Axis::X => [along, across],
        super::layout::Axis::Y => [across, along],
    };
    let (a0, a1) = (s0 - SHELF_FENCE_GAP_M, s1 + SHELF_FENCE_GAP_M);
    let fence = vec![at(back, a0), at(out, a0), at(out, a1), at(back, a1)];
    d.planted = Planted::ShelfFence { fence, place_row };
    d.pending = Pending::Nothing;
}

/// Lays out what is left once the motion is known (the grid, access, clutter) for the
/// families that need no scene for it.
pub(super) fn finish_without_scene(dice: &mut Dice, d: &mut Draft, sweep: &Sweep) {
    clutter(dice, d, sweep.footprint);
    let margin = dice.stepped(0.3, 0.6, 0.05);
    d.grid = grid_round(extent(d).union(&sweep.footprint), margin);
    d.access = draw_access(dice, &d.grid);
}

/// The grid for a first build of the scene: the layout and the arm's footprint with
/// room for a curtain on `side` up to `reach_m` beyond the footprint.
pub(super) fn probe_grid(d: &Draft, sweep: &Sweep, side: Side, reach_m: f64) -> Rect {
    let around = extent(d).union(&sweep.footprint).grown(1.0);
    let far = sweep.footprint.face(side) + side.sign * reach_m;
    grid_round(
        around.with_face(side, if side.sign > 0.0 { far.max(around.face(side)) } else { far.min(around.face(side)) }),
        0.0,
    )
}

/// A coordinate on `side`'s axis, at least `out_m` out on it, 15 mm into a grid cell
/// (so that a curtain there covers one row of cells at the cell's resolution and at
/// half of it, never a boundary between two).
pub(super) fn curtain_line(side: Side, out_m: f64) -> f64 {
    let w = side.sign * out_m;
    let into = 0.015;
    if side.sign > 0.0 {
        ((w - into) / GRID_CELL_M).ceil() * GRID_CELL_M + into
    } else {
        ((w - into) / GRID_CELL_M).floor() * GRID_CELL_M + into
    }
}

/// Places the aisle beyond the curtain at `line` (from [`curtain_line`]) and the
/// grid round everything.
pub(super) fn place_aisle(d: &mut Draft, sweep: &Sweep, line: f64) {
    let Pending::Aisle { side, width_m, exposure, margin_m } = d.pending.clone() else { return };
    // The aisle starts at the next cell boundary beyond the curtain.
    let near = if side.sign > 0.0 { snap_up(line) } else { snap_down(line) };
    let far = near + side.sign * width_m;
    let around = grid_round(extent(d).union(&sweep.footprint), margin_m);
    let grid = grid_round(around.with_face(side, far + side.sign * margin_m), 0.0);
    let (c0, c1) = grid.across(side);
    d.areas.push(Area {
        name: "aisle",
        human: "third_party",
        exposure,
        rect: Rect::along(side.axis, near, far, c0, c1),
    });
    d.grid = grid;
    d.planted = Planted::AisleCurtain { side, line_m: line };
    d.pending = Pending::Nothing;
}

/// Closes the enclosure: guard walls round everything inside with the door side's
/// wall along `line` (from [`curtain_line`]), the door in it, the operator's station
/// outside the door.
pub(super) fn close_enclosure(d: &mut Draft, sweep: &Sweep, line: f64) {
    let Pending::Enclosure(plan) = d.pending.clone() else { return };
    let side = plan.side;
    let t = WALL_THICKNESS_M;
    // Round the parts and the arm, 10 cm off the arm; the door side's wall on the line.
    let inside = plan.inside.union(&sweep.footprint.grown(0.1));
    let inside =
        Rect { x0: snap_down(inside.x0), y0: snap_down(inside.y0), x1: snap_up(inside.x1), y1: snap_up(inside.y1) };
    let inside = inside.with_face(side, line - side.sign * t / 2.0);
    let outer = inside.grown(t);
    let mut walls = Vec::new();
    for s in super::layout::SIDES {
        let face = inside.face(s);
        let (a0, a1) = outer.across(s);
        let wall = Rect::along(s.axis, face, face + s.sign * t, a0, a1);
        if s == side {
            let (c0, c1) = inside.across(s);
            let mid = (c0 + c1) / 2.0 + plan.door_at * ((c1 - c0) - plan.door_width_m).max(0.0) / 2.0;
            let (d0, d1) = (mid - plan.door_width_m / 2.0, mid + plan.door_width_m / 2.0);
            walls.push(Rect::along(s.axis, face, face + s.sign * t, a0, d0));
            walls.push(Rect::along(s.axis, face, face + s.sign * t, d1, a1));
            let door = match s.axis {
                super::layout::Axis::X => [[line, d0 - 0.03], [line, d1 + 0.03]],
                super::layout::Axis::Y => [[d0 - 0.03, line], [d1 + 0.03, line]],
            };
            d.planted = Planted::DoorCurtain { door, park_row: plan.park_row };
            let out = line + s.sign * t / 2.0;
            let station = Rect::along(s.axis, out, out + s.sign * plan.station_depth_m, d0 - 0.3, d1 + 0.3);
            let from = out + s.sign * (d.clearance_m + GRID_CELL_M);
            d.loading = Some(Rect::along(s.axis, from, from + s.sign * plan.loading_depth_m, mid - 0.2, mid + 0.2));
            d.areas.push(Area { name: "station", human: "operator", exposure: "hourly", rect: station });
        } else {
            walls.push(wall);
        }
    }
    for (i, w) in walls.into_iter().enumerate() {
        d.parts.push(Part {
            name: format!("guard_wall_{}", i + 1),
            what: "guard wall (mesh panels, 2 m)",
            rect: w,
            top_m: WALL_HEIGHT_M,
            shape: Shape::Box,
        });
    }
    d.areas.push(Area { name: "cell_interior", human: "operator", exposure: "daily", rect: inside });
    d.grid = grid_round(extent(d), plan.margin_m);
    d.pending = Pending::Nothing;
}
