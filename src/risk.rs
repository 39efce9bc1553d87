//! The risk model (docs/risk-model.md): for every frame, robot surface point, body region and
//! human area — can the point touch that region of a person in that area, how likely
//! is it (PO), is the contact transient or clamping, how fast is it against the
//! permissible speed, and what risk level follows from the four factors. Hazards are
//! the maximal runs of frames with the same (area, region, link, contact type).
//!
//! One code path serves `assess`, `verify`, the environment and `propose`: what
//! measures change enters through [`Conditions`].

use rayon::prelude::*;
use serde::Serialize;

use crate::access::{AccessScratch, Entry, accessible_area};
use crate::body::{BodyModel, BodyRegion};
use crate::cell::{BiomechanicalLimits, Cell, Exposure, MatrixSpec};
use crate::contact::{FixedSurfaces, SurfaceHit};
use crate::error::InputError;
use crate::grids::{BitGrid, rasterize_polygon_centers};
use crate::limits::{ContactType, PermissibleSpeed, effective_robot_mass_kg, permissible_speed};
use crate::scene::{MIN_HAZARD_SPEED_MPS, Scene};
use crate::slowed_program::SlowedProgram;

/// The default risk matrix, rows Se 4, 3, 2, 1 and columns Cl 3–4, 5–7, 8–10, 11–13,
/// 14–15: the IEC 62061 / ISO/TR 14121-2 hybrid method with "no measure" → 1,
/// "other measures" → 2, SIL 1 → 3, SIL 2 → 4, SIL 3 → 5, and row Se 1 capped at 2
/// (contact within biomechanical limits is the contact-limiting principle itself).
pub const DEFAULT_MATRIX: [[u8; 5]; 4] = [[4, 4, 4, 5, 5], [1, 2, 3, 4, 5], [1, 1, 2, 3, 4], [1, 1, 1, 2, 2]];

/// Below this speed an aware person is taken to avoid the robot (Av = 1), m/s.
pub const AVOIDABLE_SPEED_MPS: f64 = 0.25;

/// Exposure factor Fr (IEC 62061 Annex A): hourly and daily 5, weekly 4, yearly 3, rare 2.
pub fn exposure_factor(e: Exposure) -> u8 {
    match e {
        Exposure::Hourly | Exposure::Daily => 5,
        Exposure::Weekly => 4,
        Exposure::Yearly => 3,
        Exposure::Rare => 2,
    }
}

/// Severity Se from the speed ratio ρ = v / v_perm (`None`: no speed is permissible).
pub fn severity(rho: Option<f64>) -> u8 {
    match rho {
        None => 4,
        Some(r) if r <= 1.0 => 1,
        Some(r) if r <= 2.0 => 2,
        Some(r) if r <= 4.0 => 3,
        Some(_) => 4,
    }
}

/// Probability Pr from the contact probability PO (`0` = no contact possible).
pub fn probability_factor(po: f64) -> u8 {
    match po {
        p if p <= 0.0 => 0,
        p if p <= 0.05 => 1,
        p if p <= 0.2 => 2,
        p if p <= 0.5 => 3,
        p if p <= 0.8 => 4,
        _ => 5,
    }
}

/// Avoidance Av: an aware person and a slow robot → 1, one of the two → 3, neither
/// → 5; clamping adds 2 (capped at 5): a clamped person cannot step back.
pub fn avoidance_factor(aware: bool, contact_speed_mps: f64, contact: ContactType) -> u8 {
    let slow = contact_speed_mps <= AVOIDABLE_SPEED_MPS;
    let base = match (aware, slow) {
        (true, true) => 1,
        (false, false) => 5,
        _ => 3,
    };
    if contact == ContactType::QuasiStatic { (base + 2).min(5) } else { base }
}

/// Risk level 1..5 from the matrix for severity and class Cl = Fr + Pr + Av.
pub fn risk_level(matrix: &[[u8; 5]; 4], se: u8, class: u8) -> u8 {
    let row = (4 - se.clamp(1, 4)) as usize;
    let col = match class {
        0..=4 => 0,
        5..=7 => 1,
        8..=10 => 2,
        11..=13 => 3,
        _ => 4,
    };
    matrix[row][col]
}

/// A human area as the risk model sees it.
#[derive(Debug, Clone)]
pub struct AreaModel {
    pub name: String,
    pub human: String,
    pub aware: bool,
    pub stature_m: f64,
    pub exposure: Exposure,
    pub cells: BitGrid,
    /// Is the area occupied at each frame (its `during` window)?
    pub active: Vec<bool>,
}

/// Disc shapes for the distinct reaches of the body model, in cells.
#[derive(Debug, Clone)]
struct ReachDisc {
    /// Half-width of the disc's row at each dy in -radius..=radius.
    half_widths: Vec<usize>,
    radius: usize,
    /// Cells in the disc (its area on the grid).
    cells: usize,
}

impl ReachDisc {
    /// The cells within `reach_m` of a point somewhere in the centre cell: a cell counts
    /// when its nearest point is within reach of the centre cell's nearest point, so
    /// that the disc holds every cell a person could reach from wherever the robot point
    /// lies in its cell (conservative at any cell size).
    fn new(reach_m: f64, cell_m: f64) -> ReachDisc {
        let r = reach_m / cell_m;
        // Cells whose gap to the centre cell is (g_x, g_y) whole cells, g = |d| − 1.
        let gap = |d: i64| (d.unsigned_abs() as f64 - 1.0).max(0.0);
        let radius = (r + 1e-9).floor() as usize + 1;
        let half_widths: Vec<usize> = (-(radius as i64)..=radius as i64)
            .map(|dy| {
                let rest = r * r - gap(dy) * gap(dy);
                if rest < -1e-9 { 0 } else { (rest.max(0.0).sqrt() + 1e-9).floor() as usize + 1 }
            })
            .collect();
        let cells = half_widths.iter().map(|w| 2 * w + 1).sum();
        ReachDisc { half_widths, radius, cells }
    }
}

/// Everything of a cell the risk model needs besides the scene: areas, body model,
/// permissible speeds, the matrix. Built once per cell.
#[derive(Debug, Clone)]
pub struct RiskModel {
    pub body: BodyModel,
    pub permissible: [PermissibleSpeed; 12],
    pub effective_mass_kg: f64,
    pub matrix: [[u8; 5]; 4],
    pub acceptable: u8,
    /// How a contact above its permissible speed is rated (`risk.biomechanical_limits`).
    pub limits_rule: BiomechanicalLimits,
    pub areas: Vec<AreaModel>,
    pub mandatory: Vec<(String, BitGrid)>,
    pub entry: Entry,
    pub clearance_m: f64,
    /// What the report should tell about the cell's areas (e.g. one nobody can reach).
    pub warnings: Vec<String>,
    discs: Vec<ReachDisc>,
    /// The disc of the longest reach, which holds all the others.
    widest_disc: usize,
    /// What each (area, region) pair needs at every contact, by `area * 12 + region
    /// index`: looked up once rather than worked out for every point and frame.
    pairs: Vec<PairModel>,
    /// Padding of the disc-count grids, cells: the largest reach.
    pad: usize,
    /// Nearest component to each moving point's box over the frame's interval,
    /// `[t * points + n]`, looked for as far as the largest gap plus the travel at full
    /// speed: components never move, so every evaluation (measures only slow the robot
    /// and add surfaces after the components) can start from these.
    component_hits: Vec<Option<SurfaceHit>>,
    /// The components as fixed surfaces, built once: they come first among the
    /// conditions' surfaces.
    components: FixedSurfaces,
    component_count: usize,
    /// The largest ISO 13854 gap of the body model, m: how far surfaces are looked for.
    max_gap_m: f64,
    /// The static part of every (frame, point): where it is on the padded and the real
    /// grid, and which (area, region) pairs have it in their height band. Measures only
    /// slow the robot and change the floor, so each evaluation starts from this table.
    points: PointTable,
}

/// One (area, body region) pair of the model.
#[derive(Debug, Clone)]
struct PairModel {
    area: usize,
    region: BodyRegion,
    /// The reach disc of the region, and its number of cells.
    disc: usize,
    disc_cells: f64,
    /// The region's ISO 13854 crushing gap, m.
    gap_m: f64,
    /// Thighs and lower legs can be pressed against the floor.
    floor_clamps: bool,
    /// No contact is permitted (skull, face).
    head: bool,
    /// The area's exposure factor.
    exposure: u8,
    aware: bool,
}

/// Per (frame, point), `[t * points + n]`: see [`RiskModel`].
#[derive(Debug, Clone, Default)]
struct PointTable {
    /// Start of each entry's pairs in `pairs` (one more than entries).
    pair_start: Vec<u32>,
    /// `area * 12 + region index`.
    pairs: Vec<u16>,
    /// The padded cells under the point's box over the interval: columns and rows from
    /// and to (both included). PO is the largest of theirs: wherever the point is in
    /// the interval, it is over one of them.
    padded_box: Vec<[u16; 4]>,
    /// Grid cell index of the box's centre (`u32::MAX` outside the grid): where the
    /// risk grid shows the point's contacts.
    grid_cell: Vec<u32>,
    /// The padded cells any entry with pairs looks up, sorted: disc counts are only
    /// ever read there, so only there are they computed.
    query_cells: Vec<u32>,
}

impl PointTable {
    fn new(scene: &Scene, areas: &[AreaModel], body: &BodyModel, pad: usize) -> PointTable {
        let grid = &scene.grid;
        let (px_n, py_n) = (grid.nx + 2 * pad, grid.ny + 2 * pad);
        let mut t = PointTable::default();
        let b = &scene.bounds;
        let n = b.lo.len();
        t.pair_start.reserve(n + 1);
        t.padded_box.reserve(n);
        t.grid_cell.reserve(n);
        t.pair_start.push(0);
        // The height band of each (area, region) pair, the same for every point.
        let bands: Vec<(u16, f64, f64)> = areas
            .iter()
            .enumerate()
            .flat_map(|(f, area)| {
                BodyRegion::ALL.into_iter().map(move |region| {
                    let (lo, hi) = body.get(region).band_at_stature(area.stature_m);
                    ((f * 12 + region.index()) as u16, lo, hi)
                })
            })
            .collect();
        let padded = |v: f64, origin: f64, count: usize| {
            (((v - origin) / grid.cell_m).floor() + pad as f64).clamp(-1.0, count as f64) as i64
        };
        let mut query: Vec<u32> = Vec::new();
        for i in 0..n {
            let (lo, hi) = (b.lo[i], b.hi[i]);
            let (x0, x1) = (padded(lo.x, grid.origin_m[0], px_n), padded(hi.x, grid.origin_m[0], px_n));
            let (y0, y1) = (padded(lo.y, grid.origin_m[1], py_n), padded(hi.y, grid.origin_m[1], py_n));
            // The part of the box over the padded grid (a point beyond it is out of
            // everyone's reach).
            let (cx0, cx1) = (x0.max(0), x1.min(px_n as i64 - 1));
            let (cy0, cy1) = (y0.max(0), y1.min(py_n as i64 - 1));
            let on_padded = cx0 <= cx1 && cy0 <= cy1;
            // Slower than the threshold at full speed, slower still under any limit.
            if on_padded && b.speed_mps[i] >= MIN_HAZARD_SPEED_MPS {
                let before = t.pairs.len();
                for &(code, band_lo, band_hi) in &bands {
                    if hi.z >= band_lo && lo.z <= band_hi {
                        t.pairs.push(code);
                    }
                }
                if t.pairs.len() > before {
                    for y in cy0..=cy1 {
                        for x in cx0..=cx1 {
                            query.push((y as usize * px_n + x as usize) as u32);
                        }
                    }
                }
            }
            t.pair_start.push(t.pairs.len() as u32);
            t.padded_box.push(if on_padded { [cx0 as u16, cy0 as u16, cx1 as u16, cy1 as u16] } else { [0; 4] });
            let centre = [(lo.x + hi.x) / 2.0, (lo.y + hi.y) / 2.0];
            t.grid_cell.push(grid.cell_of(centre).map(|(ix, iy)| (iy * grid.nx + ix) as u32).unwrap_or(u32::MAX));
        }
        query.sort_unstable();
        query.dedup();
        t.query_cells = query;
        t
    }
}

impl RiskModel {
    pub fn new(cell: &Cell, scene: &Scene) -> Result<RiskModel, InputError> {
        let f = &cell.file;
        let body = f.risk.body_model(&cell.path)?;
        let moving = scene.robot.moving_mass_kg(f.robot.moving_mass, scene.tcp.link);
        if moving > crate::cell::MAX_ROBOT_MASS_KG {
            return Err(InputError::new(
                &cell.path,
                "robot.moving_mass",
                format!(
                    "the URDF masses of the moving links add up to {} kg, which is no collaborative robot's (at most {} kg): check the URDF's `<mass>` units, or set `robot.moving_mass`",
                    crate::text::number(moving),
                    crate::cell::MAX_ROBOT_MASS_KG
                ),
            ));
        }
        let effective_mass_kg = effective_robot_mass_kg(moving, f.robot.payload_kg)
            .map_err(|e| InputError::new(&cell.path, "robot.moving_mass", e.to_string()))?;
        let mut permissible = Vec::with_capacity(12);
        for r in BodyRegion::ALL {
            let p = permissible_speed(body.get(r), effective_mass_kg, f.robot.contact_area_m2)
                .map_err(|e| InputError::new(&cell.path, "robot", e.to_string()))?;
            permissible.push(p);
        }
        let permissible: [PermissibleSpeed; 12] =
            permissible.try_into().map_err(|_| InputError::new(&cell.path, "risk", "body model incomplete"))?;
        let matrix = match &f.risk.matrix {
            MatrixSpec::Default => DEFAULT_MATRIX,
            MatrixSpec::Table(t) => *t,
        };
        let grid = &cell.grid;
        let areas: Vec<AreaModel> = f
            .areas
            .iter()
            .map(|a| {
                let mut cells = BitGrid::for_grid(grid);
                rasterize_polygon_centers(grid, &a.polygon, &mut cells);
                let human = &f.humans.types[&a.human];
                // Occupied over a frame's interval if the window shares any time with it.
                let active = scene
                    .interval_s
                    .iter()
                    .map(|&[from, to]| a.during_s.is_none_or(|[t0, t1]| to >= t0 - 1e-9 && from <= t1 + 1e-9))
                    .collect();
                AreaModel {
                    name: a.name.clone(),
                    human: a.human.clone(),
                    aware: human.aware,
                    stature_m: human.stature_m,
                    exposure: a.exposure,
                    cells,
                    active,
                }
            })
            .collect();
        let mandatory: Vec<(String, BitGrid)> = f
            .mandatory_access
            .iter()
            .map(|m| {
                let mut cells = BitGrid::for_grid(grid);
                rasterize_polygon_centers(grid, &m.polygon, &mut cells);
                (m.name.clone(), cells)
            })
            .collect();
        // A polygon that holds no cell centre would silently count for nothing.
        let empty = |key: String| {
            InputError::new(
                &cell.path,
                key,
                format!("the polygon holds no centre of a {} m grid cell: make it larger", grid.cell_m),
            )
        };
        if let Some(i) = areas.iter().position(|a| a.cells.count() == 0) {
            return Err(empty(format!("areas[{i}].polygon")));
        }
        if let Some(i) = mandatory.iter().position(|(_, c)| c.count() == 0) {
            return Err(empty(format!("mandatory_access[{i}].polygon")));
        }
        let entry = Entry::new(grid, &f.humans.access);
        if let Some(&k) = entry.segments_without_standing_room(grid, &scene.wc, f.humans.clearance_m).first() {
            return Err(InputError::new(
                &cell.path,
                format!("humans.access[{k}]"),
                format!(
                    "nobody can stand on this entry segment: all of it lies within the clearance of {} m of a component, so it lets nobody in; move it onto free floor",
                    f.humans.clearance_m
                ),
            ));
        }
        let warnings = never_accessible_warnings(grid, &scene.wc, f.humans.clearance_m, &entry, &areas);
        let mut reaches: Vec<f64> = Vec::new();
        let mut region_disc = [0usize; 12];
        for r in BodyRegion::ALL {
            let reach = body.get(r).reach_m();
            let k = match reaches.iter().position(|x| (x - reach).abs() < 1e-12) {
                Some(k) => k,
                None => {
                    reaches.push(reach);
                    reaches.len() - 1
                }
            };
            region_disc[r.index()] = k;
        }
        let discs: Vec<ReachDisc> = reaches.iter().map(|&r| ReachDisc::new(r, grid.cell_m)).collect();
        let pad = discs.iter().map(|d| d.radius).max().unwrap_or(0);
        let pairs = areas
            .iter()
            .enumerate()
            .flat_map(|(f, area)| {
                let (body, discs) = (&body, &discs);
                BodyRegion::ALL.into_iter().map(move |region| {
                    let disc = region_disc[region.index()];
                    PairModel {
                        area: f,
                        region,
                        disc,
                        disc_cells: discs[disc].cells as f64,
                        gap_m: body.get(region).crushing_gap_m(),
                        floor_clamps: matches!(region, BodyRegion::Thigh | BodyRegion::LowerLeg),
                        head: !region.contact_permitted(),
                        exposure: exposure_factor(area.exposure),
                        aware: area.aware,
                    }
                })
            })
            .collect();
        let points = PointTable::new(scene, &areas, &body, pad);
        let components = FixedSurfaces::from_components(&cell.components);
        let max_gap = BodyRegion::ALL.iter().map(|r| body.get(*r).crushing_gap_m()).fold(0.0, f64::max);
        let np = scene.points.len();
        let b = &scene.bounds;
        let component_hits = (0..scene.frames() * np)
            .into_par_iter()
            .map(|i| {
                let t = i / np;
                // Only points with (area, region) pairs are ever assessed.
                if points.pair_start[i + 1] == points.pair_start[i] {
                    return None;
                }
                let travel = stopping_travel_m(scene, b.speed_mps[i], scene.stop_time_s[t]);
                components.nearest_to_box(0, &b.lo[i], &b.hi[i], max_gap + travel)
            })
            .collect();
        Ok(RiskModel {
            body,
            permissible,
            effective_mass_kg,
            matrix,
            acceptable: f.risk.acceptable,
            limits_rule: f.risk.biomechanical_limits,
            areas,
            mandatory,
            entry,
            clearance_m: f.humans.clearance_m,
            warnings,
            // Discs of longer reach hold those of shorter (row by row): the one with
            // the most cells holds every other.
            widest_disc: (0..discs.len()).max_by_key(|&d| discs[d].cells).unwrap_or(0),
            discs,
            pairs,
            pad,
            component_hits,
            components,
            component_count: cell.components.len(),
            max_gap_m: max_gap,
            points,
        })
    }
}

/// Warnings for areas of expected presence that nobody can reach without measures:
/// they add no hazard, which is right only if nobody is ever there.
fn never_accessible_warnings(
    grid: &crate::cell::Grid,
    components: &BitGrid,
    clearance_m: f64,
    entry: &Entry,
    areas: &[AreaModel],
) -> Vec<String> {
    let mut haa = BitGrid::for_grid(grid);
    accessible_area(grid, components, clearance_m, entry, &mut AccessScratch::default(), &mut haa);
    areas
        .iter()
        .filter(|a| !a.cells.intersects(&haa))
        .map(|a| {
            format!(
                "area `{}` is never accessible (no free floor of {clearance_m} m clearance connects it to `humans.access`), so it adds no hazard; check its polygon and the access",
                a.name
            )
        })
        .collect()
}

/// What prevention measures change, per frame. [`Conditions::baseline`] is the cell
/// without measures.
#[derive(Clone)]
pub struct Conditions {
    /// Cells people cannot stand in, per frame (components, barriers, effective DBs).
    pub blocked: Vec<BitGrid>,
    /// Speed ratio SR_t per frame at which the risk is assessed (1 = programmed
    /// speed): what the zones' limits guarantee, their tolerance included.
    pub speed_ratio: Vec<f64>,
    /// The speed the zones' safety functions hold the monitored points to per frame,
    /// their tolerance included (infinite where no zone holds the frame), m/s: a robot
    /// point is assessed at no more than this times its speed per unit monitored speed
    /// ([`crate::frame_bounds::FrameBounds::per_monitored`]).
    pub monitored_limit_mps: Vec<f64>,
    /// The program as slowed for the zones, ramps included: its cycle time.
    pub program: SlowedProgram,
    /// Stop time T_s per frame at that speed, s.
    pub stop_time_s: Vec<f64>,
    /// Stopping robot occupancy per frame at that speed (SRO) where light curtains
    /// needed it at a lower speed; `None`: the scene's, at full speed ([`Conditions::sro_at`]).
    pub sro: Option<Vec<BitGrid>>,
    /// Surfaces a body part can be clamped against.
    pub surfaces: FixedSurfaces,
    /// Cells reach cannot pass, per frame: effective detection barriers (reaching
    /// through one trips the stop). Empty grids when there are none.
    pub reach_obstacles: Vec<BitGrid>,
    /// Identifies the surfaces beyond the components (0: none), so that remembered
    /// frame results are only reused with the same surfaces.
    pub surfaces_key: u64,
}

impl Conditions {
    /// The stopping footprint of frame `t` under these conditions.
    pub fn sro_at<'a>(&'a self, scene: &'a Scene, t: usize) -> &'a BitGrid {
        match &self.sro {
            Some(sro) => &sro[t],
            None => &scene.sro()[t],
        }
    }

    pub fn baseline(cell: &Cell, scene: &Scene) -> Conditions {
        Conditions::with_surfaces(scene, FixedSurfaces::from_components(&cell.components))
    }

    /// [`Conditions::baseline`] with the model's components, built when the model was.
    pub fn of_model(scene: &Scene, model: &RiskModel) -> Conditions {
        Conditions::with_surfaces(scene, model.components.clone())
    }

    fn with_surfaces(scene: &Scene, surfaces: FixedSurfaces) -> Conditions {
        let n = scene.frames();
        Conditions {
            blocked: vec![scene.wc.clone(); n],
            speed_ratio: vec![1.0; n],
            monitored_limit_mps: vec![f64::INFINITY; n],
            program: scene.programmed(),
            stop_time_s: scene.stop_time_s.clone(),
            sro: None,
            surfaces,
            reach_obstacles: vec![BitGrid::for_grid(&scene.grid); n],
            surfaces_key: 0,
        }
    }
}

/// Why a contact is transient or clamping.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ContactCause {
    /// No fixed surface within the gap plus the stopping travel: free impact.
    Free { gap_m: f64, travel_m: f64 },
    /// A fixed surface (index into the conditions' surfaces) lies within reach.
    Surface { surface: usize, distance_m: f64, gap_m: f64, travel_m: f64 },
    /// The floor lies within reach (legs).
    Floor { distance_m: f64, gap_m: f64, travel_m: f64 },
}

impl ContactCause {
    pub fn contact(&self) -> ContactType {
        match self {
            ContactCause::Free { .. } => ContactType::Transient,
            _ => ContactType::QuasiStatic,
        }
    }

    /// Plain words for the report.
    pub fn describe(&self, surfaces: &FixedSurfaces, region: BodyRegion) -> String {
        match *self {
            ContactCause::Free { gap_m, travel_m } => format!(
                "free impact: no fixed surface within {:.0} mm of where the point is over the frame's interval ({} gap {:.0} mm + stopping travel {:.0} mm)",
                (gap_m + travel_m) * 1e3,
                region.id(),
                gap_m * 1e3,
                travel_m * 1e3
            ),
            ContactCause::Surface { surface, distance_m, gap_m, travel_m } => format!(
                "clamping against `{}`: {:.0} mm from where the point is over the frame's interval, within the {} gap {:.0} mm (ISO 13854) + stopping travel {:.0} mm",
                surfaces.surfaces.get(surface).map(|s| s.name.as_str()).unwrap_or("?"),
                distance_m * 1e3,
                region.id(),
                gap_m * 1e3,
                travel_m * 1e3
            ),
            ContactCause::Floor { distance_m, gap_m, travel_m } => format!(
                "clamping against the floor: {:.0} mm below where the point is over the frame's interval, within the {} gap {:.0} mm (ISO 13854) + stopping travel {:.0} mm",
                distance_m * 1e3,
                region.id(),
                gap_m * 1e3,
                travel_m * 1e3
            ),
        }
    }
}

/// The worst contact of one (area, region, link) at one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    pub level: u8,
    /// v / v_perm; `None` where no speed is permissible (skull, face).
    pub rho: Option<f64>,
    pub speed_mps: f64,
    pub permissible_mps: Option<f64>,
    pub severity: u8,
    pub exposure: u8,
    pub probability: u8,
    pub avoidance: u8,
    pub po: f64,
    pub cause: ContactCause,
    pub point: u32,
    /// Faster than the permissible speed (ρ > 1), or a head contact, for which no speed
    /// is permissible.
    pub over_limit: bool,
}

impl Contact {
    /// Is `self` worse than `other`: higher level, then higher ρ (no permissible speed
    /// counts as the highest).
    fn worse_than(&self, other: &Contact) -> bool {
        let rho = |c: &Contact| c.rho.unwrap_or(f64::INFINITY);
        (self.level, rho(self)) > (other.level, rho(other))
    }
}

/// A hazard in the report: a maximal run of frames with contacts of one (area, body
/// region, link, contact type). Clamping and free impact of the same link on the same
/// region are two hazards (crushing and impact, ISO 12100 Annex B), so that every figure
/// of a hazard comes from one frame: its worst.
#[derive(Debug, Clone)]
pub struct Hazard {
    pub area: usize,
    pub region: BodyRegion,
    pub link: usize,
    /// The contact type of every frame of the run.
    pub contact: ContactType,
    /// First and last frame (the last is before the first when the run wraps round a cycle).
    pub frames: [usize; 2],
    /// The worst contact of the run (its cause says why it is of this contact type).
    pub worst: Contact,
    /// The frame of `worst`.
    pub worst_frame: usize,
}

/// Contact types in the order of the assessment's slots.
const CONTACT_TYPES: [ContactType; 2] = [ContactType::Transient, ContactType::QuasiStatic];

/// Index of a contact type in [`CONTACT_TYPES`].
fn contact_slot(c: ContactType) -> usize {
    match c {
        ContactType::Transient => 0,
        ContactType::QuasiStatic => 1,
    }
}

/// Slots of one frame's worst contacts: one per (area, region, link, contact type).
fn slot_count(model: &RiskModel, scene: &Scene) -> usize {
    model.areas.len() * 12 * scene.robot.links.len() * CONTACT_TYPES.len()
}

/// The outcome of one assessment.
#[derive(Clone)]
pub struct Assessment {
    /// HAA per frame.
    pub haa: Vec<BitGrid>,
    /// Hazards ranked by risk level, then severity, then ρ.
    pub hazards: Vec<Hazard>,
    /// Worst level per frame and cell, `[t * cells + iy * nx + ix]`.
    pub r_grid: Vec<u8>,
    /// Σ over regions, frames and points of PO (max over areas), moving points only.
    pub po_sum: f64,
    /// Σ of R over areas, regions, frames and points.
    pub r_sum: u64,
    /// Number of (area, region, frame, point) entries with R > 0.
    pub r_entries: u64,
    pub max_risk: u8,
    /// Highest level of any contact per frame.
    pub frame_max_level: Vec<u8>,
    /// MHAA cells not accessible: (mandatory index, frame) pairs.
    pub mhaa_blocked: Vec<(usize, usize)>,
    /// The speed ratio each frame was assessed at.
    pub speed_ratio: Vec<f64>,
    /// The slowed program the assessment belongs to.
    pub program: SlowedProgram,
}

/// Per-frame partial results, merged after the parallel loop.
#[derive(Clone)]
struct FrameResult {
    /// The worst contact of each slot that has one, by slot (ascending): a frame
    /// touches few of the slots, and a dense table of them all is most of an
    /// evaluation's memory traffic.
    worst: Vec<(u32, Contact)>,
    r_grid: Vec<u8>,
    po_sum: f64,
    r_sum: u64,
    r_entries: u64,
}

/// For every cell of the grid padded by the largest reach, how many cells of a mask
/// (HAA ∩ area) lie within each reach disc: discs as sums of row spans over row prefix
/// sums (integral images), so no point ever loops over its disc.
///
/// Effective detection barriers stop reach: the floor is split into the regions they
/// separate, and a point only counts mask cells of its own region. Where a barrier
/// leaves a way round, the regions stay one and reach round its end is counted by
/// straight-line distance (an over-estimate of PO: conservative).
struct DiscCounts {
    /// Region of each grid cell (`u16::MAX` on a barrier cell); empty without barriers.
    region_of: Vec<u16>,
    /// Counts of region k, disc d, padded cell i at `(k * discs + d) * padded_cells + i`
    /// (one flat table: a point's lookup is one load); the last region counts the
    /// whole mask (points on a barrier cell or outside the grid).
    counts: Vec<u32>,
    discs: usize,
    padded_cells: usize,
    /// Index of the last region, the whole mask.
    whole: usize,
}

impl DiscCounts {
    fn new(
        grid: &crate::cell::Grid,
        model: &RiskModel,
        haa: &BitGrid,
        area: &BitGrid,
        obstacles: &BitGrid,
    ) -> DiscCounts {
        let (nx, ny) = (grid.nx, grid.ny);
        let region_of = if obstacles.count() == 0 { Vec::new() } else { label_regions(obstacles) };
        let regions = region_of.iter().filter(|&&r| r != u16::MAX).map(|&r| r as usize + 1).max().unwrap_or(0);
        let padded_cells = (nx + 2 * model.pad) * (ny + 2 * model.pad);
        let mut counts = vec![0u32; (regions + 1) * model.discs.len() * padded_cells];
        for (k, block) in counts.chunks_mut(model.discs.len() * padded_cells).enumerate() {
            // k == regions: the whole mask.
            let in_mask = |ix: usize, iy: usize| {
                haa.get(ix, iy) && area.get(ix, iy) && (k == regions || region_of[iy * nx + ix] as usize == k)
            };
            disc_counts(model, nx, ny, &in_mask, block);
        }
        DiscCounts { region_of, counts, discs: model.discs.len(), padded_cells, whole: regions }
    }

    /// The counts for `haa`, from these counts for `old_haa` (same area, no reach
    /// obstacles on either side): each cell that entered or left the mask adds or
    /// removes its disc. Cheaper than recounting when a measure changes few cells.
    fn updated(
        &self,
        grid: &crate::cell::Grid,
        model: &RiskModel,
        area: &BitGrid,
        old_haa: &BitGrid,
        haa: &BitGrid,
    ) -> DiscCounts {
        let whole = self.whole * self.discs * self.padded_cells;
        let mut per_disc = self.counts[whole..].to_vec();
        let (nx, pad) = (grid.nx, model.pad);
        let px_n = nx + 2 * pad;
        let query = &model.points.query_cells;
        for iy in 0..grid.ny {
            for ix in 0..nx {
                let (was, is) = (old_haa.get(ix, iy) && area.get(ix, iy), haa.get(ix, iy) && area.get(ix, iy));
                if was == is {
                    continue;
                }
                // The query cells whose discs hold this cell: those within the disc
                // around it (discs are symmetric), found row by row in the sorted list.
                for (d, disc) in model.discs.iter().enumerate() {
                    let r = disc.radius;
                    let counts = &mut per_disc[d * self.padded_cells..(d + 1) * self.padded_cells];
                    for (k, &w) in disc.half_widths.iter().enumerate() {
                        // Padded coordinates keep every index of the disc in range.
                        let y = iy + pad + k - r;
                        let (lo, hi) = ((y * px_n + ix + pad - w) as u32, (y * px_n + ix + pad + w) as u32);
                        let start = query.partition_point(|&q| q < lo);
                        for &q in query[start..].iter().take_while(|&&q| q <= hi) {
                            let c = &mut counts[q as usize];
                            if is { *c += 1 } else { *c -= 1 }
                        }
                    }
                }
            }
        }
        DiscCounts {
            region_of: Vec::new(),
            counts: per_disc,
            discs: self.discs,
            padded_cells: self.padded_cells,
            whole: 0,
        }
    }

    /// Mask cells within disc `d` of padded cell `padded_index`, seen from grid cell
    /// `cell` (`None` outside the grid).
    fn count(&self, d: usize, padded_index: usize, cell: Option<usize>) -> u32 {
        let whole = self.whole;
        let k = match (self.region_of.is_empty(), cell) {
            (true, _) | (false, None) => whole,
            (false, Some(c)) => match self.region_of[c] {
                u16::MAX => whole,
                r => r as usize,
            },
        };
        self.counts[(k * self.discs + d) * self.padded_cells + padded_index]
    }
}

/// Disc counts of the cells where `in_mask` holds, for every reach disc of the model,
/// into `out` (disc after disc, each over the padded grid).
fn disc_counts(model: &RiskModel, nx: usize, ny: usize, in_mask: &dyn Fn(usize, usize) -> bool, out: &mut [u32]) {
    let pad = model.pad;
    let (px_n, py_n) = (nx + 2 * pad, ny + 2 * pad);
    // prefix[y * (px_n + 1) + x] = number of mask cells in padded row y before column x.
    let mut prefix = vec![0u32; py_n * (px_n + 1)];
    for y in 0..py_n {
        for x in 0..px_n {
            let inside = y >= pad && y < ny + pad && x >= pad && x < nx + pad && in_mask(x - pad, y - pad);
            prefix[y * (px_n + 1) + x + 1] = prefix[y * (px_n + 1) + x] + inside as u32;
        }
    }
    // Counts only where robot points look them up; elsewhere they stay 0, unread.
    for (disc, counts) in model.discs.iter().zip(out.chunks_mut(px_n * py_n)) {
        let r = disc.radius as i64;
        for &q in &model.points.query_cells {
            let (x, y) = ((q as usize % px_n) as i64, (q as usize / px_n) as i64);
            let mut sum = 0;
            for (k, &w) in disc.half_widths.iter().enumerate() {
                let yy = y + k as i64 - r;
                if yy < 0 || yy >= py_n as i64 {
                    continue;
                }
                let row = &prefix[yy as usize * (px_n + 1)..(yy as usize + 1) * (px_n + 1)];
                let x0 = (x - w as i64).max(0) as usize;
                let x1 = ((x + w as i64 + 1) as usize).min(px_n);
                sum += row[x1] - row[x0];
            }
            counts[q as usize] = sum;
        }
    }
}

/// 8-connected regions of the cells that are not obstacles; obstacle cells get
/// `u16::MAX`. Barriers are 4-connected supercover lines, so nothing leaks diagonally.
fn label_regions(obstacles: &BitGrid) -> Vec<u16> {
    let (nx, ny) = (obstacles.nx, obstacles.ny);
    let mut label = vec![u16::MAX; nx * ny];
    let mut next: u16 = 0;
    let mut stack = Vec::new();
    for start in 0..nx * ny {
        if obstacles.get_index(start) || label[start] != u16::MAX {
            continue;
        }
        label[start] = next;
        stack.push(start);
        while let Some(i) = stack.pop() {
            let (x, y) = ((i % nx) as i64, (i / nx) as i64);
            for (dx, dy) in [(-1, -1), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1)] {
                let (qx, qy) = (x + dx, y + dy);
                if qx < 0 || qy < 0 || qx >= nx as i64 || qy >= ny as i64 {
                    continue;
                }
                let q = qy as usize * nx + qx as usize;
                if !obstacles.get_index(q) && label[q] == u16::MAX {
                    label[q] = next;
                    stack.push(q);
                }
            }
        }
        next = next.saturating_add(1).min(u16::MAX - 1);
    }
    label
}

/// The accessible area and disc counts for one set of blocked cells and reach
/// obstacles: what an evaluation needs of the floor, independent of the robot's speed.
pub struct FloorState {
    /// Tells floor states apart for the frame memo (unique within its cache).
    id: u64,
    blocked: BitGrid,
    obstacles: BitGrid,
    haa: BitGrid,
    /// One per area.
    counts: Vec<DiscCounts>,
}

/// Floor states kept between evaluations: the TCP-zone search and the environment
/// re-assess the same floor at many speeds.
#[derive(Default, Clone)]
pub struct FloorCache {
    entries: Vec<std::sync::Arc<FloorState>>,
    next_id: u64,
    /// Full frame results by (frame, speed ratio, floor state, surfaces): a measure
    /// that slows some frames or changes nothing of the floor leaves the others as
    /// they were.
    frames: std::collections::HashMap<(usize, (u64, u64), u64, u64), std::sync::Arc<FrameResult>>,
    /// What [`frames_at_or_below`] found of a frame, by (frame, floor state, surfaces,
    /// level): a zone's search tries one frame at many speeds.
    bounds: std::collections::HashMap<(usize, u64, u64, u8), SpeedBounds>,
    /// The accessible-area buffers, reused by every floor state computed.
    access: AccessScratch,
    /// Evaluate frames one after another on the calling thread: for callers that
    /// already run many evaluations in parallel (the vectorised environment), where
    /// splitting each one again only costs.
    pub sequential: bool,
}

impl FloorState {
    /// The accessible area (HAA) of this floor.
    pub fn haa(&self) -> &BitGrid {
        &self.haa
    }
}

impl FloorCache {
    /// Smallest number of items per parallel task: all of them when sequential.
    fn min_len(&self) -> usize {
        if self.sequential { usize::MAX } else { 1 }
    }
}

/// Frame results a cache keeps before it starts afresh.
const FRAME_MEMO_ENTRIES: usize = 256;

/// Speed bounds a cache keeps before it starts afresh.
const BOUNDS_MEMO_ENTRIES: usize = 4096;

/// The speed ratio and stop time of a frame, the two things of a speed limit a frame's
/// risk depends on.
#[derive(Debug, Clone, Copy, PartialEq)]
struct FrameSpeed {
    ratio: f64,
    stop_time_s: f64,
    monitored_limit_mps: f64,
}

impl FrameSpeed {
    fn at(cond: &Conditions, t: usize) -> FrameSpeed {
        FrameSpeed {
            ratio: cond.speed_ratio[t],
            stop_time_s: cond.stop_time_s[t],
            monitored_limit_mps: cond.monitored_limit_mps[t],
        }
    }

    /// Neither faster nor stopping later than `other`.
    fn within(&self, other: &FrameSpeed) -> bool {
        self.ratio <= other.ratio
            && self.stop_time_s <= other.stop_time_s
            && self.monitored_limit_mps <= other.monitored_limit_mps
    }
}

/// What is known of one frame on one floor: the fastest speed found acceptable and
/// the slowest found not. Risk never falls as a point moves faster or stops later
/// (the speed, the travel to a stop, the contact and its severity all grow with
/// them), so anything within an acceptable speed is acceptable and anything beyond
/// an unacceptable one is not: the same monotony the zone search relies on.
#[derive(Debug, Clone, Copy, Default)]
struct SpeedBounds {
    acceptable: Option<FrameSpeed>,
    unacceptable: Option<FrameSpeed>,
}

impl SpeedBounds {
    fn decides(&self, speed: &FrameSpeed) -> Option<bool> {
        if self.acceptable.is_some_and(|a| speed.within(&a)) {
            Some(true)
        } else if self.unacceptable.is_some_and(|u| u.within(speed)) {
            Some(false)
        } else {
            None
        }
    }

    fn learn(&mut self, speed: FrameSpeed, acceptable: bool) {
        if acceptable {
            if self.acceptable.is_none_or(|a| speed.ratio > a.ratio) {
                self.acceptable = Some(speed);
            }
        } else if self.unacceptable.is_none_or(|u| speed.ratio < u.ratio) {
            self.unacceptable = Some(speed);
        }
    }
}

/// Floor states a cache keeps; the oldest is dropped first.
const FLOOR_CACHE_ENTRIES: usize = 16;

/// Up to this many changed accessible cells, disc counts are updated from a cached
/// floor rather than recounted (each changed cell costs about one disc area per reach).
const INCREMENTAL_CELLS: usize = 96;

impl FloorCache {
    /// The floor state of `blocked` cells without reach obstacles (walls and fences
    /// only): its accessible area, from the cache when an evaluation had it.
    pub fn without_obstacles(
        &mut self,
        grid: &crate::cell::Grid,
        model: &RiskModel,
        blocked: &BitGrid,
    ) -> std::sync::Arc<FloorState> {
        self.get(grid, model, blocked, &BitGrid::for_grid(grid))
    }

    fn get(
        &mut self,
        grid: &crate::cell::Grid,
        model: &RiskModel,
        blocked: &BitGrid,
        obstacles: &BitGrid,
    ) -> std::sync::Arc<FloorState> {
        if let Some(e) = self.entries.iter().find(|e| &e.blocked == blocked && &e.obstacles == obstacles) {
            return e.clone();
        }
        let mut haa = BitGrid::for_grid(grid);
        accessible_area(grid, blocked, model.clearance_m, &model.entry, &mut self.access, &mut haa);
        // Without reach obstacles, start from the cached floor closest to this one.
        let base = (obstacles.count() == 0)
            .then(|| {
                self.entries
                    .iter()
                    .filter(|e| e.obstacles.count() == 0)
                    .min_by_key(|e| e.haa.difference_count(&haa))
                    .filter(|e| e.haa.difference_count(&haa) <= INCREMENTAL_CELLS)
            })
            .flatten()
            .cloned();
        let counts = match base {
            Some(b) => {
                model.areas.iter().zip(&b.counts).map(|(a, c)| c.updated(grid, model, &a.cells, &b.haa, &haa)).collect()
            }
            None => model
                .areas
                .par_iter()
                .with_min_len(self.min_len())
                .map(|a| DiscCounts::new(grid, model, &haa, &a.cells, obstacles))
                .collect(),
        };
        self.next_id += 1;
        let state = std::sync::Arc::new(FloorState {
            id: self.next_id,
            blocked: blocked.clone(),
            obstacles: obstacles.clone(),
            haa,
            counts,
        });
        if self.entries.len() >= FLOOR_CACHE_ENTRIES {
            self.entries.remove(0);
        }
        self.entries.push(state.clone());
        state
    }
}

/// The floor state of each frame an evaluation looks at.
struct Prepared {
    /// `None` for frames not looked at.
    floor: Vec<Option<std::sync::Arc<FloorState>>>,
}

impl Prepared {
    fn new(scene: &Scene, model: &RiskModel, cond: &Conditions, frames: &[usize], cache: &mut FloorCache) -> Prepared {
        let mut floor = vec![None; scene.frames()];
        for &t in frames {
            floor[t] = Some(cache.get(&scene.grid, model, &cond.blocked[t], &cond.reach_obstacles[t]));
        }
        Prepared { floor }
    }

    fn state(&self, t: usize) -> &FloorState {
        self.floor[t].as_deref().unwrap_or_else(|| unreachable!("frame {t} was not prepared"))
    }
}

/// Is every contact at `frames` at or below `level`? (The TCP-zone search needs no
/// more; each frame stops at its first contact above.)
pub fn frames_at_or_below(
    scene: &Scene,
    model: &RiskModel,
    cond: &Conditions,
    frames: &[usize],
    level: u8,
    cache: &mut FloorCache,
) -> bool {
    let prepared = Prepared::new(scene, model, cond, frames, cache);
    let key = |t: usize| (t, prepared.state(t).id, cond.surfaces_key, level);
    // The frames the bounds leave open, those known to fail at some speed first, the
    // slowest such first: a search's failing tries then end at their first frame.
    let mut open = Vec::with_capacity(frames.len());
    for &t in frames {
        let bounds = cache.bounds.get(&key(t)).copied().unwrap_or_default();
        match bounds.decides(&FrameSpeed::at(cond, t)) {
            Some(true) => {}
            Some(false) => return false,
            None => open.push((bounds.unacceptable.map_or(f64::INFINITY, |u| u.ratio), t)),
        }
    }
    open.sort_by(|a, b| a.0.total_cmp(&b.0));
    let slots = slot_count(model, scene);
    let failed = std::sync::atomic::AtomicBool::new(false);
    let found: Vec<Option<bool>> = open
        .par_iter()
        .with_min_len(cache.min_len())
        .map(|&(_, t)| {
            if failed.load(std::sync::atomic::Ordering::Relaxed) {
                return None;
            }
            let ok = assess_frame(scene, model, cond, prepared.state(t), t, slots, FrameMode::Above(level)).r_sum == 0;
            if !ok {
                failed.store(true, std::sync::atomic::Ordering::Relaxed);
            }
            Some(ok)
        })
        .collect();
    if cache.bounds.len() + open.len() > BOUNDS_MEMO_ENTRIES {
        cache.bounds.clear();
    }
    for (&(_, t), ok) in open.iter().zip(&found) {
        if let Some(ok) = *ok {
            cache.bounds.entry(key(t)).or_default().learn(FrameSpeed::at(cond, t), ok);
        }
    }
    !failed.into_inner()
}

/// Runs the risk model of docs/risk-model.md on a scene under given conditions.
pub fn assess(scene: &Scene, model: &RiskModel, cond: &Conditions) -> Assessment {
    assess_cached(scene, model, cond, &mut FloorCache::default())
}

/// [`assess`], reusing floor states of earlier evaluations.
pub fn assess_cached(scene: &Scene, model: &RiskModel, cond: &Conditions, cache: &mut FloorCache) -> Assessment {
    let grid = &scene.grid;
    let n_frames = scene.frames();
    let all: Vec<usize> = (0..n_frames).collect();
    let prepared = Prepared::new(scene, model, cond, &all, cache);
    let haa: Vec<BitGrid> = (0..n_frames).map(|t| prepared.state(t).haa.clone()).collect();
    let mut mhaa_blocked = Vec::new();
    for (m, (_, cells)) in model.mandatory.iter().enumerate() {
        for (t, h) in haa.iter().enumerate() {
            if cells.iter_set().any(|(x, y)| !h.get(x, y)) {
                mhaa_blocked.push((m, t));
            }
        }
    }

    let n_links = scene.robot.links.len();
    let slots = slot_count(model, scene);
    let key = |t: usize| {
        let speed = (cond.speed_ratio[t].to_bits(), cond.monitored_limit_mps[t].to_bits());
        (t, speed, prepared.state(t).id, cond.surfaces_key)
    };
    let known: Vec<Option<std::sync::Arc<FrameResult>>> =
        (0..n_frames).map(|t| cache.frames.get(&key(t)).cloned()).collect();
    let results: Vec<std::sync::Arc<FrameResult>> = known
        .into_par_iter()
        .with_min_len(cache.min_len())
        .enumerate()
        .map(|(t, k)| {
            k.unwrap_or_else(|| {
                std::sync::Arc::new(assess_frame(scene, model, cond, prepared.state(t), t, slots, FrameMode::Full))
            })
        })
        .collect();
    if cache.frames.len() + n_frames > FRAME_MEMO_ENTRIES {
        cache.frames.clear();
    }
    for (t, r) in results.iter().enumerate() {
        cache.frames.insert(key(t), r.clone());
    }

    let cells = grid.len();
    let mut r_grid = vec![0u8; n_frames * cells];
    let mut frame_max_level = vec![0u8; n_frames];
    let (mut po_sum, mut r_sum, mut r_entries) = (0.0, 0, 0);
    for (t, fr) in results.iter().enumerate() {
        r_grid[t * cells..(t + 1) * cells].copy_from_slice(&fr.r_grid);
        frame_max_level[t] = fr.worst.iter().map(|(_, c)| c.level).max().unwrap_or(0);
        po_sum += fr.po_sum;
        r_sum += fr.r_sum;
        r_entries += fr.r_entries;
    }
    let mut hazards = Vec::new();
    let types = CONTACT_TYPES.len();
    let mut used: Vec<u32> = results.iter().flat_map(|r| r.worst.iter().map(|(s, _)| *s)).collect();
    used.sort_unstable();
    used.dedup();
    for s in used {
        let at = |t: usize| {
            let w = &results[t].worst;
            w.binary_search_by_key(&s, |(k, _)| *k).ok().map(|i| &w[i].1)
        };
        let s = s as usize;
        let (area, rest) = (s / (12 * n_links * types), s % (12 * n_links * types));
        let (region, rest) = (BodyRegion::ALL[rest / (n_links * types)], rest % (n_links * types));
        let (link, contact) = (rest / types, CONTACT_TYPES[rest % types]);
        for [first, last] in frame_runs(n_frames, &|t| at(t).is_some(), scene.cycle) {
            let worst_at = run_frames(first, last, n_frames)
                .filter_map(|t| at(t).map(|c| (t, c)))
                .reduce(|a, b| if b.1.worse_than(a.1) { b } else { a });
            let Some((worst_frame, worst)) = worst_at else { continue };
            hazards.push(Hazard { area, region, link, contact, frames: [first, last], worst: *worst, worst_frame });
        }
    }
    hazards.sort_by(|a, b| {
        let key = |h: &Hazard| (h.worst.level, h.worst.severity, h.worst.rho.unwrap_or(f64::INFINITY));
        key(b).partial_cmp(&key(a)).unwrap_or(std::cmp::Ordering::Equal)
    });
    let max_risk = hazards.iter().map(|h| h.worst.level).max().unwrap_or(0);
    Assessment {
        haa,
        hazards,
        r_grid,
        po_sum,
        r_sum,
        r_entries,
        max_risk,
        frame_max_level,
        mhaa_blocked,
        speed_ratio: cond.speed_ratio.clone(),
        program: cond.program.clone(),
    }
}

/// Frame indices of a run from `first` to `last`, wrapping round.
fn run_frames(first: usize, last: usize, n: usize) -> impl Iterator<Item = usize> {
    let len = if last >= first { last - first + 1 } else { n - first + last + 1 };
    (0..len).map(move |k| (first + k) % n)
}

/// Maximal runs of the `n` frames where `on` holds; in a cycle a run may wrap round
/// the end.
fn frame_runs(n: usize, on: &dyn Fn(usize) -> bool, cycle: bool) -> Vec<[usize; 2]> {
    if (0..n).all(on) {
        return vec![[0, n - 1]];
    }
    let mut runs = Vec::new();
    let mut t = 0;
    while t < n {
        if on(t) {
            let start = t;
            while t + 1 < n && on(t + 1) {
                t += 1;
            }
            runs.push([start, t]);
        }
        t += 1;
    }
    if cycle && runs.len() > 1 && on(0) && on(n - 1) {
        let first = runs.remove(0);
        if let Some(last) = runs.last_mut() {
            last[1] = first[1];
        }
    }
    runs
}

/// How much of a frame to work out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum FrameMode {
    /// Every contact, for the assessment.
    Full,
    /// Only whether some contact is above this level: stops at the first one
    /// (`FrameResult::worst` then holds nothing, `r_sum` > 0 tells the answer).
    Above(u8),
}

fn assess_frame(
    scene: &Scene,
    model: &RiskModel,
    cond: &Conditions,
    floor_state: &FloorState,
    t: usize,
    slots: usize,
    mode: FrameMode,
) -> FrameResult {
    let grid = &scene.grid;
    let n_links = scene.robot.links.len();
    let table = &model.points;
    let full = mode == FrameMode::Full;
    // Index into `worst` per slot (u32::MAX: none yet).
    let mut slot_of: Vec<u32> = if full { vec![u32::MAX; slots] } else { Vec::new() };
    let mut worst: Vec<(u32, Contact)> = Vec::new();
    let mut r_grid = if full { vec![0u8; grid.len()] } else { Vec::new() };
    let (mut po_sum, mut r_sum, mut r_entries) = (0.0, 0u64, 0u64);
    let np = scene.points.len();
    let sr = cond.speed_ratio[t];
    let limit_mps = cond.monitored_limit_mps[t];
    let max_gap = model.max_gap_m;
    let padded_nx = grid.nx + 2 * model.pad;
    for n in 0..np {
        let i = t * np + n;
        let pairs = &table.pairs[table.pair_start[i] as usize..table.pair_start[i + 1] as usize];
        if pairs.is_empty() {
            continue;
        }
        // The slowed program's speed, and no more than the controller lets the
        // monitored points go (a zone's limit) allows this point.
        let mut speed = scene.bounds.speed_mps[i] * sr;
        if limit_mps.is_finite() {
            speed = speed.min(limit_mps * scene.bounds.per_monitored[i]);
        }
        if speed < MIN_HAZARD_SPEED_MPS {
            continue;
        }
        let (lo, hi) = (&scene.bounds.lo[i], &scene.bounds.hi[i]);
        let [x0, y0, x1, y1] = table.padded_box[i].map(|v| v as usize);
        let in_grid = (table.grid_cell[i] != u32::MAX).then_some(table.grid_cell[i] as usize);
        let link = scene.points.link[n] as usize;
        let travel = stopping_travel_m(scene, speed, cond.stop_time_s[t]);
        let mut ahead: Option<(Option<SurfaceHit>, f64)> = None;
        let mut po_max = [0.0f64; 12];
        // A point's pairs come area by area: an area that is inactive, or of which no
        // accessible cell lies within the widest disc (every other disc lies inside
        // it), is passed over whole.
        let (mut area_seen, mut area_open) = (usize::MAX, false);
        // PO over the interval: the most of each disc that any cell under the box sees,
        // for the area at hand, in one pass over the cells.
        let mut most = [0u32; MAX_DISCS];
        for &code in pairs {
            let pair = &model.pairs[code as usize];
            let (f, region) = (pair.area, pair.region);
            if f != area_seen {
                area_seen = f;
                area_open = model.areas[f].active[t];
                if area_open {
                    let counts = &floor_state.counts[f];
                    most[..model.discs.len()].fill(0);
                    for y in y0..=y1 {
                        for x in x0..=x1 {
                            let cell = grid_cell_of(grid, model.pad, x, y);
                            for (d, m) in most[..model.discs.len()].iter_mut().enumerate() {
                                *m = (*m).max(counts.count(d, y * padded_nx + x, cell));
                            }
                        }
                    }
                    area_open = most[model.widest_disc] > 0;
                }
            }
            if !area_open {
                continue;
            }
            {
                let count = most[pair.disc];
                if count == 0 {
                    continue;
                }
                let po = count as f64 / pair.disc_cells;
                let (hit, floor) = *ahead.get_or_insert_with(|| {
                    // Components from the model's table, the surfaces measures add here.
                    let known = model.component_hits[i];
                    let extra = if cond.surfaces.surfaces.len() > model.component_count {
                        cond.surfaces.nearest_to_box(model.component_count, lo, hi, max_gap + travel)
                    } else {
                        None
                    };
                    (nearer(known, extra), lo.z.max(0.0))
                });
                let gap = pair.gap_m;
                let cause = match hit {
                    Some(h) if h.distance_m <= gap + travel => ContactCause::Surface {
                        surface: h.surface,
                        distance_m: h.distance_m,
                        gap_m: gap,
                        travel_m: travel,
                    },
                    _ if pair.floor_clamps && floor <= gap + travel => {
                        ContactCause::Floor { distance_m: floor, gap_m: gap, travel_m: travel }
                    }
                    _ => ContactCause::Free { gap_m: gap, travel_m: travel },
                };
                let contact = cause.contact();
                let head = pair.head;
                let speeds = &model.permissible[region.index()];
                let permissible = if head { None } else { speeds.for_contact(contact) };
                let rho = if head { None } else { speeds.speed_ratio(contact, speed) };
                let se = severity(rho);
                let fr = pair.exposure;
                let pr = probability_factor(po);
                let av = avoidance_factor(pair.aware, speed, contact);
                let over_limit = rho.is_none_or(|r| r > 1.0);
                let level = rated_level(model, risk_level(&model.matrix, se, fr + pr + av), over_limit);
                let c = Contact {
                    level,
                    rho,
                    speed_mps: speed,
                    permissible_mps: permissible,
                    severity: se,
                    exposure: fr,
                    probability: pr,
                    avoidance: av,
                    po,
                    cause,
                    point: n as u32,
                    over_limit,
                };
                if let FrameMode::Above(limit) = mode {
                    if level > limit {
                        return FrameResult { worst, r_grid, po_sum, r_sum: 1, r_entries: 1 };
                    }
                    continue;
                }
                let slot = ((f * 12 + region.index()) * n_links + link) * CONTACT_TYPES.len() + contact_slot(contact);
                match slot_of[slot] {
                    u32::MAX => {
                        slot_of[slot] = worst.len() as u32;
                        worst.push((slot as u32, c));
                    }
                    k if c.worse_than(&worst[k as usize].1) => worst[k as usize].1 = c,
                    _ => {}
                }
                if let Some(i) = in_grid {
                    r_grid[i] = r_grid[i].max(level);
                }
                po_max[region.index()] = po_max[region.index()].max(po);
                r_sum += level as u64;
                r_entries += 1;
            }
        }
        po_sum += po_max.iter().sum::<f64>();
    }
    worst.sort_unstable_by_key(|(slot, _)| *slot);
    FrameResult { worst, r_grid, po_sum, r_sum, r_entries }
}

/// The level of a contact whose matrix level is `matrix_level`: under
/// `biomechanical_limits: enforce` a contact over its biomechanical limit is raised to
/// the first unacceptable level (ISO 10218-2:2025 contact limiting: the body-model
/// values are limits, not one factor among four); under `matrix` the matrix decides.
fn rated_level(model: &RiskModel, matrix_level: u8, over_limit: bool) -> u8 {
    match model.limits_rule {
        BiomechanicalLimits::Enforce if over_limit => matrix_level.max((model.acceptable + 1).min(5)),
        _ => matrix_level,
    }
}

/// Travel of a point moving at `speed_mps` until the robot has stopped: reaction at
/// full speed, then linear braking over the rest of the stop time `stop_time_s`, m.
fn stopping_travel_m(scene: &Scene, speed_mps: f64, stop_time_s: f64) -> f64 {
    let reaction = scene.stopping.reaction_time_s;
    speed_mps * (reaction + (stop_time_s - reaction).max(0.0) / 2.0)
}

fn nearer(a: Option<SurfaceHit>, b: Option<SurfaceHit>) -> Option<SurfaceHit> {
    match (a, b) {
        (Some(x), Some(y)) => Some(if y.distance_m < x.distance_m { y } else { x }),
        (x, y) => x.or(y),
    }
}

/// Most distinct reaches of a body model: one per body region.
const MAX_DISCS: usize = 12;

/// The grid cell of padded cell (x, y), `None` in the padding.
fn grid_cell_of(grid: &crate::cell::Grid, pad: usize, x: usize, y: usize) -> Option<usize> {
    let (gx, gy) = (x.checked_sub(pad)?, y.checked_sub(pad)?);
    (gx < grid.nx && gy < grid.ny).then_some(gy * grid.nx + gx)
}

/// One pass/fail check of the report (the check ids are listed in the README).
#[derive(Debug, Clone, Serialize)]
pub struct Check {
    pub id: &'static str,
    pub passed: bool,
    /// False when there is nothing to check (no fence for `barriers_clear_of_robot`):
    /// the check then passes, and reports say "not applicable" rather than "pass".
    pub applicable: bool,
    pub detail: String,
}

impl Check {
    /// A check with something to check.
    pub fn new(id: &'static str, passed: bool, detail: String) -> Check {
        Check { id, passed, applicable: true, detail }
    }

    /// A check with nothing to check: `why` says what is missing.
    pub fn not_applicable(id: &'static str, why: &str) -> Check {
        Check { id, passed: true, applicable: false, detail: why.to_string() }
    }

    /// The result column of the tables: `pass`, `FAIL` or `not applicable`.
    pub fn result(&self) -> &'static str {
        match (self.applicable, self.passed) {
            (false, _) => "not applicable",
            (true, true) => "pass",
            (true, false) => "FAIL",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn factors_and_matrix_follow_design_4_5_and_4_6() {
        assert_eq!(
            [
                severity(Some(0.5)),
                severity(Some(1.0)),
                severity(Some(1.5)),
                severity(Some(4.0)),
                severity(Some(4.1)),
                severity(None)
            ],
            [1, 1, 2, 3, 4, 4]
        );
        assert_eq!(
            [0.0, 0.01, 0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 0.8, 0.9].map(probability_factor),
            [0, 1, 1, 2, 2, 3, 3, 4, 4, 5]
        );
        assert_eq!(avoidance_factor(true, 0.2, ContactType::Transient), 1);
        assert_eq!(avoidance_factor(true, 0.3, ContactType::Transient), 3);
        assert_eq!(avoidance_factor(false, 0.2, ContactType::Transient), 3);
        assert_eq!(avoidance_factor(false, 0.3, ContactType::Transient), 5);
        assert_eq!(avoidance_factor(true, 0.2, ContactType::QuasiStatic), 3);
        assert_eq!(avoidance_factor(false, 0.3, ContactType::QuasiStatic), 5);
        assert_eq!(
            [Exposure::Hourly, Exposure::Daily, Exposure::Weekly, Exposure::Yearly, Exposure::Rare]
                .map(exposure_factor),
            [5, 5, 4, 3, 2]
        );
        let m = &DEFAULT_MATRIX;
        assert_eq!([4, 5, 7, 8, 10, 11, 13, 14, 15].map(|cl| risk_level(m, 4, cl)), [4, 4, 4, 4, 4, 5, 5, 5, 5]);
        assert_eq!([4, 7, 10, 13, 15].map(|cl| risk_level(m, 3, cl)), [1, 2, 3, 4, 5]);
        assert_eq!([4, 7, 10, 13, 15].map(|cl| risk_level(m, 2, cl)), [1, 1, 2, 3, 4]);
        assert_eq!([4, 7, 10, 13, 15].map(|cl| risk_level(m, 1, cl)), [1, 1, 1, 2, 2]);
    }

    #[test]
    fn disc_cell_counts() {
        // Reach 3 cells: the cells within 3 of the centre cell's nearest point are the
        // 3 × 3 block widened by 3 cells with rounded corners.
        assert_eq!(ReachDisc::new(0.15, 0.05).cells, 61);
        // Even a short reach touches the eight neighbours from the cell's corners.
        assert_eq!(ReachDisc::new(0.01, 0.05).cells, 9);
    }

    /// The assessment passes over an area at a point when the widest disc counts no
    /// accessible cell there: that is right only if every shorter reach's disc lies
    /// inside a longer one's, row by row.
    #[test]
    fn discs_of_longer_reach_hold_those_of_shorter() {
        let reaches = [0.0, 0.05, 0.1, 0.24, 0.25, 0.26, 0.5, 0.62, 0.75, 1.0];
        for cell_m in [0.05, 0.1, 0.13] {
            for (i, &short) in reaches.iter().enumerate() {
                for &long in &reaches[i..] {
                    let (a, b) = (ReachDisc::new(short, cell_m), ReachDisc::new(long, cell_m));
                    assert!(a.radius <= b.radius && a.cells <= b.cells, "{short} {long} {cell_m}");
                    for (k, &w) in a.half_widths.iter().enumerate() {
                        let dy = k as i64 - a.radius as i64;
                        let row = (dy + b.radius as i64) as usize;
                        assert!(w <= b.half_widths[row], "{short} {long} {cell_m} dy {dy}");
                    }
                }
            }
        }
    }

    #[test]
    fn reach_disc_holds_every_cell_a_point_in_its_cell_reaches() {
        for cell_m in [0.03, 0.04, 0.05, 0.07, 0.1, 0.125, 0.2] {
            for reach_m in [0.15, 0.3, 0.55, 0.85] {
                let disc = ReachDisc::new(reach_m, cell_m);
                let r = disc.radius as i64;
                let in_disc =
                    |dx: i64, dy: i64| dy.abs() <= r && dx.abs() <= disc.half_widths[(dy + r) as usize] as i64;
                // Brute force: robot points over the centre cell [0, 1)², corners included;
                // a cell counts when its nearest point is within reach of the point.
                let mut reached = std::collections::BTreeSet::new();
                let span = r + 2;
                for i in 0..=10 {
                    for j in 0..=10 {
                        let (px, py) = (i as f64 / 10.0 * cell_m, j as f64 / 10.0 * cell_m);
                        for dy in -span..=span {
                            for dx in -span..=span {
                                let (x0, y0) = (dx as f64 * cell_m, dy as f64 * cell_m);
                                let nx = px.clamp(x0, x0 + cell_m);
                                let ny = py.clamp(y0, y0 + cell_m);
                                if ((nx - px).powi(2) + (ny - py).powi(2)).sqrt() <= reach_m + 1e-9 {
                                    reached.insert((dx, dy));
                                }
                            }
                        }
                    }
                }
                for dy in -span..=span {
                    for dx in -span..=span {
                        assert_eq!(
                            in_disc(dx, dy),
                            reached.contains(&(dx, dy)),
                            "cell {cell_m} m, reach {reach_m} m, offset ({dx}, {dy})"
                        );
                    }
                }
                assert_eq!(disc.cells, reached.len());
            }
        }
    }

    #[test]
    fn runs_wrap_round_a_cycle() {
        let c = Some(Contact {
            level: 1,
            rho: Some(0.5),
            speed_mps: 0.1,
            permissible_mps: Some(0.2),
            severity: 1,
            exposure: 5,
            probability: 1,
            avoidance: 1,
            po: 0.1,
            cause: ContactCause::Free { gap_m: 0.1, travel_m: 0.0 },
            point: 0,
            over_limit: false,
        });
        let frames = [c, c, None, None, c, None, c];
        let on = |t: usize| frames[t].is_some();
        assert_eq!(frame_runs(7, &on, true), vec![[4, 4], [6, 1]]);
        assert_eq!(frame_runs(7, &on, false), vec![[0, 1], [4, 4], [6, 6]]);
        assert_eq!(run_frames(6, 1, 7).collect::<Vec<_>>(), vec![6, 0, 1]);
        assert_eq!(frame_runs(2, &|_| true, true), vec![[0, 1]]);
    }
}

/// The workspace-sharing example, built, for the tests that need a real cell.
#[cfg(test)]
fn workspace_sharing() -> (Cell, Scene, RiskModel) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/workspace-sharing/cell.yaml");
    let cell = Cell::load(&path).expect("example");
    let scene = Scene::build(&cell).expect("scene");
    let model = RiskModel::new(&cell, &scene).expect("model");
    (cell, scene, model)
}

#[cfg(test)]
mod disc_count_tests {
    use super::*;

    #[test]
    fn updated_counts_equal_a_recount() {
        let (_, scene, model) = workspace_sharing();
        let grid = &scene.grid;
        let mut old_haa = BitGrid::for_grid(grid);
        accessible_area(grid, &scene.wc, model.clearance_m, &model.entry, &mut AccessScratch::default(), &mut old_haa);
        let mut blocked = scene.wc.clone();
        for ix in 10..50 {
            blocked.set(ix, 45);
        }
        let mut haa = BitGrid::for_grid(grid);
        accessible_area(grid, &blocked, model.clearance_m, &model.entry, &mut AccessScratch::default(), &mut haa);
        assert!(haa.difference_count(&old_haa) > 0);
        let none = BitGrid::for_grid(grid);
        for area in &model.areas {
            let before = DiscCounts::new(grid, &model, &old_haa, &area.cells, &none);
            let recount = DiscCounts::new(grid, &model, &haa, &area.cells, &none);
            let updated = before.updated(grid, &model, &area.cells, &old_haa, &haa);
            assert!(recount.counts == updated.counts, "area {}", area.name);
        }
    }
}

#[cfg(test)]
mod speed_bounds_tests {
    use super::*;
    use crate::scene::SweepScratch;

    fn speed(ratio: f64, stop_time_s: f64) -> FrameSpeed {
        FrameSpeed { ratio, stop_time_s, monitored_limit_mps: f64::INFINITY }
    }

    #[test]
    fn bounds_decide_only_what_the_speeds_tried_imply() {
        let mut b = SpeedBounds::default();
        assert_eq!(b.decides(&speed(0.5, 0.3)), None);
        b.learn(speed(0.5, 0.3), true);
        b.learn(speed(0.8, 0.4), false);
        // Slower and stopping sooner than an acceptable speed: acceptable.
        assert_eq!(b.decides(&speed(0.4, 0.3)), Some(true));
        // Slower but stopping later: unknown.
        assert_eq!(b.decides(&speed(0.4, 0.35)), None);
        // Faster and stopping later than an unacceptable speed: unacceptable.
        assert_eq!(b.decides(&speed(0.9, 0.45)), Some(false));
        assert_eq!(b.decides(&speed(0.9, 0.35)), None);
        assert_eq!(b.decides(&speed(0.6, 0.35)), None);
        // A faster acceptable speed widens what is known; a slower one does not narrow it.
        b.learn(speed(0.6, 0.35), true);
        b.learn(speed(0.45, 0.3), true);
        assert_eq!(b.decides(&speed(0.55, 0.33)), Some(true));
    }

    /// Frame by frame, at speeds up and down a ladder: a cache that remembers what it
    /// found answers as a fresh evaluation does.
    #[test]
    fn remembered_bounds_answer_as_fresh_evaluations() {
        let (cell, scene, model) = workspace_sharing();
        let mut scratch = SweepScratch::new(&scene);
        let mut warm = FloorCache { sequential: true, ..FloorCache::default() };
        let ratios = [1.0, 0.5, 0.75, 0.25, 0.6, 0.1, 0.9, 0.3, 0.55, 0.05, 1.0, 0.2];
        let mut answers = Vec::new();
        for t in 0..scene.frames() {
            for &r in &ratios {
                let mut cond = Conditions::baseline(&cell, &scene);
                cond.speed_ratio[t] = r;
                cond.stop_time_s[t] = scene.stop_time(t, r, f64::INFINITY, &mut scratch);
                let fresh =
                    frames_at_or_below(&scene, &model, &cond, &[t], model.acceptable, &mut FloorCache::default());
                assert_eq!(
                    frames_at_or_below(&scene, &model, &cond, &[t], model.acceptable, &mut warm),
                    fresh,
                    "{t} {r}"
                );
                answers.push(fresh);
            }
        }
        // Both answers occur, so that the bounds were used both ways.
        assert!(answers.contains(&true) && answers.contains(&false));
        assert!(!warm.bounds.is_empty());
    }
}
