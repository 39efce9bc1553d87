//! `riskrl generate`: procedurally generated workstation cells for testing and for
//! judging proposers over many workstations (issue 10, item 1; issue 17).
//!
//! Each cell is drawn from its own random stream (the seed and the cell's number), so
//! cell k of a seed is the same whatever `--count` is, and the same seed writes the
//! same bytes on every machine. A cell belongs to one of the four families of the
//! default mix or to the hard mix's ([`Family`], [`Mix`]), each built so that a
//! different measure is the answer, and comes with that answer, its planted
//! reference. A drawn cell is kept only when
//!
//! - its motion is one a real cell could run: within the URDF joint speeds and the
//!   stated joint accelerations, the arm's geometry clear of every component and the
//!   floor along the whole interpolated path (`clearance`);
//! - riskrl accepts it: [`Cell::from_yaml`], [`Scene::build`] and [`RiskModel::new`]
//!   without an error or a warning, every area and every mandatory access area
//!   reachable, and some risk unacceptable without measures;
//! - its frame count has converged: the rule of docs/risk-model.md §14, and the same
//!   verdict, highest risk and unacceptable hazards at twice and four times the frames;
//! - its planted reference is accepted at the cell's own sampling and by the refined
//!   check (`riskrl verify --refine`).
//!
//! Otherwise the cell is drawn again from the continuing stream. Where the figures
//! come from: docs/generate.md.

mod arms;
mod clearance;
mod converge;
mod dice;
mod families;
mod layout;
mod motion;
mod out_dir;
mod reference;
mod yaml;

use std::path::{Path, PathBuf};

use indicatif::{ProgressBar, ProgressStyle};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use rayon::prelude::*;

use arms::{ARMS, ArmModel};
use clearance::{ArmGeometry, ArmPose, Obstacles, Sweep};
use converge::{MAX_FRAMES, load_text, rule_frames, same_verdicts};
use dice::Dice;
use families::{Draft, Pending};
pub use families::{Family, Mix};
use layout::Side;
use riskrl_core::access::{AccessScratch, accessible_area};
use riskrl_core::cell::{BudgetSpec, Cell, GeometryKind, Waypoints};
use riskrl_core::error::Error;
use riskrl_core::files::plain_io_error;
use riskrl_core::grids::BitGrid;
use riskrl_core::kinematics::JointMap;
use riskrl_core::loaded::LoadedCell;
use riskrl_core::measures::apply_measures;
use riskrl_core::refine::{Refinement, Refiner, refined_cell};
use riskrl_core::report::Report;
use riskrl_core::robot::Robot;
use riskrl_core::text::shown_path;
use riskrl_core::trajectory::JointPath;

/// Most cells one run writes: some 10 000 cells take hours and a few hundred MB; a
/// larger count is more likely a typing error than a plan.
pub const MAX_COUNT: usize = 10_000;

/// The file that marks a folder as written by `riskrl generate`, so that a later run
/// may replace it (and nothing else).
pub const MARKER_FILE: &str = "riskrl-generate.txt";

/// The files of one generated cell's folder.
pub const CELL_FILES: [&str; 3] = ["cell.yaml", "reference.measures.yaml", "reference.json"];

/// Draws per cell before giving up: a layout fails now and then (a pick the arm
/// cannot reach, a reference that does not hold), rarely many times in a row.
const ATTEMPTS_PER_CELL: usize = 200;

/// Times a program is slowed down to bring it within the joint limits: once is
/// enough but for the rounding of the file's times.
const RETIMINGS: usize = 3;

/// What `riskrl generate` was asked for.
#[derive(Debug, Clone)]
pub struct GenerateRequest {
    pub seed: u64,
    pub count: usize,
    pub out_dir: PathBuf,
    pub mix: Mix,
}

/// Writes `count` cells into `out_dir` (see the command's help) and returns the paths
/// of their cell files, in order. A progress bar shows on a terminal.
pub fn generate(req: &GenerateRequest) -> Result<Vec<PathBuf>, Error> {
    if req.count == 0 || req.count > MAX_COUNT {
        return Err(Error::usage("--count", format!("give a count from 1 to {MAX_COUNT}, not {}", req.count)));
    }
    out_dir::prepare_out_dir(&req.out_dir)?;
    let marker = req.out_dir.join(MARKER_FILE);
    let note = format!(
        "Written by `riskrl generate --seed {} --count {}{}`.\nA later `riskrl generate` into this folder replaces everything in it.\n",
        req.seed,
        req.count,
        mix_flag(req.mix)
    );
    std::fs::write(&marker, note).map_err(|e| io_error(&marker, e))?;
    let generator = Generator::install(&req.out_dir)?;
    let bar = if req.count >= 20 { ProgressBar::new(req.count as u64) } else { ProgressBar::hidden() };
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} cells, {elapsed} (eta {eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let paths = (0..req.count)
        .into_par_iter()
        .map(|k| {
            let cell = generator.cell(req.seed, k, req.mix)?;
            let path = cell.write()?;
            bar.inc(1);
            Ok(path)
        })
        .collect::<Result<Vec<PathBuf>, Error>>();
    bar.finish_and_clear();
    paths
}

/// The `--mix` flag as the command line was given it: nothing for the default.
pub(crate) fn mix_flag(mix: Mix) -> String {
    match mix {
        Mix::Default => String::new(),
        _ => format!(" --mix {}", mix.name()),
    }
}

fn io_error(path: &Path, e: std::io::Error) -> Error {
    Error::Runtime(format!("cannot write {}: {}", shown_path(path), plain_io_error(&e)))
}

/// The robots of an output folder, ready to draw cells for it.
pub struct Generator {
    out_dir: PathBuf,
    /// Per arm of [`ARMS`]: the robot as its cells load it, and its geometry.
    arms: Vec<(Robot, ArmGeometry)>,
}

/// One generated cell: the texts of its files and what it is.
pub struct GeneratedCell {
    /// Its folder in the output folder.
    pub folder: PathBuf,
    pub cell_yaml: String,
    pub reference_yaml: String,
    pub reference_json: String,
    pub family: Family,
    pub frames: usize,
    /// Draws it took, this one included.
    pub draws: usize,
}

impl GeneratedCell {
    /// Writes the cell's files into its folder; returns the cell file's path.
    pub fn write(&self) -> Result<PathBuf, Error> {
        std::fs::create_dir_all(&self.folder).map_err(|e| io_error(&self.folder, e))?;
        let texts = [&self.cell_yaml, &self.reference_yaml, &self.reference_json];
        for (name, text) in CELL_FILES.iter().zip(texts) {
            let path = self.folder.join(name);
            std::fs::write(&path, text).map_err(|e| io_error(&path, e))?;
        }
        Ok(self.folder.join(CELL_FILES[0]))
    }
}

impl Generator {
    /// Writes the built-in robots into `out_dir/robots/` and loads them from there, as
    /// the cells will.
    pub fn install(out_dir: &Path) -> Result<Generator, Error> {
        let mut arms = Vec::new();
        for arm in ARMS {
            let dir = out_dir.join("robots").join(arm.name);
            std::fs::create_dir_all(&dir).map_err(|e| io_error(&dir, e))?;
            let urdf = dir.join(format!("{}.urdf", arm.name));
            std::fs::write(&urdf, arm.urdf).map_err(|e| io_error(&urdf, e))?;
            let robot = Robot::from_urdf_file(&urdf, GeometryKind::Collision, &BudgetSpec::default(), &urdf)
                .map_err(|e| Error::Runtime(format!("the built-in robot {} does not load: {e}", arm.name)))?;
            let geometry = ArmGeometry::new(&robot);
            arms.push((robot, geometry));
        }
        Ok(Generator { out_dir: out_dir.to_path_buf(), arms })
    }

    /// Cell `k` of `seed` in `mix`, drawn until riskrl accepts it and its reference.
    pub fn cell(&self, seed: u64, k: usize, mix: Mix) -> Result<GeneratedCell, Error> {
        let folder = self.out_dir.join(format!("cell-{seed}-{k}"));
        let path = folder.join(CELL_FILES[0]);
        let mut dice = Dice::for_cell(seed, k);
        // The family is drawn once: a family whose draws fail more often is not
        // crowded out by the others.
        let family = Family::draw(&mut dice, mix);
        let mut last_reason = String::new();
        for draw in 1..=ATTEMPTS_PER_CELL {
            let arm_index = dice.below(ARMS.len());
            let (robot, geometry) = &self.arms[arm_index];
            let at = Draw { seed, k, path: &path, arm: ARMS[arm_index], robot, geometry };
            match at.cell(&mut dice, family) {
                Ok(mut cell) => {
                    cell.folder = folder;
                    cell.draws = draw;
                    return Ok(cell);
                }
                Err(why) => last_reason = why,
            }
        }
        Err(Error::Runtime(format!(
            "cell {k} of seed {seed}: no valid cell in {ATTEMPTS_PER_CELL} draws (last: {last_reason}); try another seed"
        )))
    }
}

/// One draw of a cell.
struct Draw<'a> {
    seed: u64,
    k: usize,
    path: &'a Path,
    arm: &'static ArmModel,
    robot: &'a Robot,
    geometry: &'a ArmGeometry,
}

impl Draw<'_> {
    fn cell(&self, dice: &mut Dice, family: Family) -> Result<GeneratedCell, String> {
        let mut d = families::draw(dice, family, self.arm, self.robot, self.geometry)?;
        let sweep = self.within_limits(&mut d)?;
        let cycle_s = d.rows[d.rows.len() - 1].t_s - d.rows[0].t_s;
        d.frames = rule_frames(cycle_s, sweep.peak_point_speed_mps);
        if d.frames > MAX_FRAMES {
            return Err(format!("the rule asks for {} frames", d.frames));
        }
        match d.pending.clone() {
            Pending::Nothing => families::finish_without_scene(dice, &mut d, &sweep),
            Pending::Aisle { side, .. } => {
                let line = self.curtain_line(&mut d, &sweep, side, None)?;
                families::place_aisle(&mut d, &sweep, line);
            }
            Pending::Enclosure(plan) => {
                let line = self.curtain_line(&mut d, &sweep, plan.side, Some(plan.park_row))?;
                let wall_out = plan.side.out([plan.inside.face(plan.side); 2]) + families::WALL_THICKNESS_M;
                let out = plan.side.out([line; 2]).max(wall_out);
                families::close_enclosure(&mut d, &sweep, families::curtain_line(plan.side, out));
            }
            Pending::Walkway { .. } => families::place_walkway(&mut d, &sweep),
        }
        self.accepted(&mut d)
    }

    /// Brings the program within the joint speed and acceleration limits (slowing it
    /// down as a whole where the rows' interpolation asks more than the profile
    /// planned) and checks its path's clearance; returns the path's sweep.
    fn within_limits(&self, d: &mut Draft) -> Result<Sweep, String> {
        let kin_map = JointMap {
            columns: self.arm.joints.iter().filter_map(|n| self.robot.joint_index(n)).collect(),
            held: vec![0.0; self.robot.joints.len()],
        };
        for r in d.rows.iter_mut() {
            r.t_s = (r.t_s * 1e3).round() / 1e3;
        }
        for _ in 0..RETIMINGS {
            let path = self.path_of(d);
            let rates = path.rates();
            let mut stretch: f64 = 1.0;
            for (c, r) in rates.iter().enumerate() {
                let j = kin_map.columns[c];
                let speed_limit = self.robot.joints[j].velocity_limit.unwrap_or(f64::INFINITY);
                stretch =
                    stretch.max(r.speed / speed_limit).max((r.acceleration / self.arm.acceleration_rad_s2[c]).sqrt());
            }
            if stretch <= 1.0 {
                let obstacles = Obstacles::new(&d.parts, 0);
                let base = base_of(d);
                let arm = ArmPose { robot: self.robot, base, map: &kin_map, geometry: self.geometry };
                return arm.sweep(&path, &obstacles);
            }
            // Slower by the factor and a percent: speeds fall with it, accelerations
            // with its square, and the interpolation of the rows is the same in time.
            for r in d.rows.iter_mut() {
                r.t_s = (r.t_s * stretch * 1.01 * 1e3).ceil() / 1e3;
            }
        }
        Err("the program stays over a joint limit".into())
    }

    /// The joint path the cell file's rows give.
    fn path_of(&self, d: &Draft) -> JointPath {
        let wp = Waypoints {
            joints: self.arm.joints.iter().map(|s| s.to_string()).collect(),
            times_s: d.rows.iter().map(|r| r.t_s).collect(),
            q: d.rows.iter().map(|r| r.q.clone()).collect(),
            source: self.path.to_path_buf(),
            key: "trajectory.waypoints".into(),
        };
        let interpolation =
            if d.cubic { riskrl_core::cell::Interpolation::Cubic } else { riskrl_core::cell::Interpolation::Linear };
        JointPath::new(&wp, interpolation)
    }

    /// Where a light curtain across the grid on `side` must stand to be effective at
    /// every frame up to the robot's parking at `park_row` (every frame without), from
    /// a first build of the scene on a grid with room for it.
    fn curtain_line(&self, d: &mut Draft, sweep: &Sweep, side: Side, park_row: Option<usize>) -> Result<f64, String> {
        // Areas and the final grid do not change the robot's stopping: any area will do.
        let final_grid = d.grid;
        d.grid = families::probe_grid(d, sweep, side, 2.0);
        d.areas.push(layout::Area { name: "probe", human: "operator", exposure: "rare", rect: d.grid });
        let text = d.to_yaml(self.seed, self.k, d.frames, "");
        d.areas.pop();
        d.grid = final_grid;
        let cell = Cell::from_yaml(&text, self.path).map_err(|e| e.to_string())?;
        let scene = riskrl_core::scene::Scene::from_robot(&cell, self.robot.clone()).map_err(|e| e.to_string())?;
        let until = park_row.map(|r| cell.waypoints.times_s[r] + scene.frame_dt_s);
        let frames: Vec<usize> = (0..scene.frames()).filter(|&t| until.is_none_or(|u| scene.times_s[t] <= u)).collect();
        let curtain = reference::curtain_out_m(&cell, &scene, side, &frames);
        // The curtain must also keep the floor beyond it out of the arm's reach where
        // nobody is to be reached (the enclosure's station); the aisle beyond it is
        // meant to be within reach.
        let out = match park_row {
            Some(_) => curtain.max(side.out([sweep.footprint.face(side); 2]) + families::OUT_OF_REACH_M),
            None => curtain,
        };
        if !out.is_finite() || out > side.out([sweep.footprint.face(side); 2]) + 1.9 {
            return Err(format!("a curtain would have to stand {out:.2} m out"));
        }
        // A cell of margin: the refined check samples the stopping robot more finely.
        Ok(families::curtain_line(side, out + layout::GRID_CELL_M))
    }

    /// The cell of draft `d` once riskrl accepts it, its frames have converged and its
    /// planted reference holds.
    fn accepted(&self, d: &mut Draft) -> Result<GeneratedCell, String> {
        let mut frames = d.frames;
        let mut own = load_text(&self.text_at(d, frames), self.path, self.robot)?;
        self.valid(d, &own)?;
        if own.verdict().accepted {
            return Err("every risk is acceptable without measures".into());
        }
        let mut planted = self.reference_at(d, &own)?;
        let mut twice = refined(&own.cell, self.robot, Refinement::Frames)?;
        loop {
            let four = refined(&twice.loaded.cell, self.robot, Refinement::Frames)?;
            if same_verdicts(&[own.verdict(), twice.loaded.verdict(), four.loaded.verdict()]) {
                break;
            }
            frames *= 2;
            if frames > MAX_FRAMES {
                return Err(format!("the verdict has not converged at {} frames", frames / 2));
            }
            own = twice.loaded;
            twice = four;
            planted = self.reference_at(d, &own)?;
        }
        d.frames = frames;
        let (reference, own_report) = planted;
        let refiner = Refiner {
            cells: vec![
                twice,
                refined(&own.cell, self.robot, Refinement::Grid)?,
                refined(&own.cell, self.robot, Refinement::SurfacePoints)?,
                refined(&own.cell, self.robot, Refinement::All)?,
            ],
        };
        let check = refiner.check(&reference.measures, &own_report);
        if !check.holds {
            return Err(format!("the planted reference fails the refined check: {}", check.lines().join(" ")));
        }
        let name = format!("cell-{}-{}", self.seed, self.k);
        let cost = own_report.cost.ok_or("the reference has no cost")?;
        let sidecar = yaml::ReferenceSidecar {
            cell: &name,
            family: d.family.name(),
            measures: reference.measures.len(),
            separation: reference.separation,
            frames,
            cost,
        };
        Ok(GeneratedCell {
            folder: PathBuf::new(),
            cell_yaml: self.text_at(d, frames),
            reference_yaml: yaml::reference_yaml(&name, d.family, &reference.why, &reference.measures, &cost),
            reference_json: serde_json::to_string_pretty(&sidecar).map_err(|e| e.to_string())? + "\n",
            family: d.family,
            frames,
            draws: 0,
        })
    }

    /// The cell file of `d` at `frames`.
    fn text_at(&self, d: &Draft, frames: usize) -> String {
        let note = format!("the same verdict at {} and {} frames", 2 * frames, 4 * frames);
        d.to_yaml(self.seed, self.k, frames, &note)
    }

    /// What riskrl itself checks of a cell, and the arm's clearance from every final
    /// component along the path the cell file gives.
    fn valid(&self, d: &Draft, own: &LoadedCell) -> Result<(), String> {
        let (cell, scene, model) = (&own.cell, &own.scene, &own.model);
        // The built-in robots' own warnings (the gripper's declared 0 kg) are known.
        if let Some(w) = scene.warnings.iter().find(|w| !scene.robot.warnings.contains(w)) {
            return Err(w.clone());
        }
        if let Some(w) = model.warnings.first() {
            return Err(w.clone());
        }
        let mut haa = BitGrid::for_grid(&cell.grid);
        accessible_area(
            &cell.grid,
            &scene.wc,
            model.clearance_m,
            &model.entry,
            &mut AccessScratch::default(),
            &mut haa,
        );
        for (name, cells) in &model.mandatory {
            if cells.iter_set().any(|(x, y)| !haa.get(x, y)) {
                return Err(format!("mandatory access `{name}` is not all reachable"));
            }
        }
        // The proposers see the cell on a coarser grid; one they cannot map it onto (its
        // entry shut there by the coarser outline of a component) is no benchmark.
        crate::env::EnvSpec::with_robot(cell, crate::env::EnvConfig::default(), self.robot.clone())
            .map_err(|e| e.message)?;
        let arm = ArmPose { robot: self.robot, base: scene.base, map: &scene.joint_map, geometry: self.geometry };
        arm.sweep(&scene.path, &Obstacles::new(&d.parts, 0)).map(|_| ())
    }

    /// The planted reference of `d` on the cell `own`, and its report there, when
    /// riskrl accepts it at the cell's own sampling.
    fn reference_at(&self, d: &Draft, own: &LoadedCell) -> Result<(reference::Reference, Report), String> {
        let reference = reference::build(&d.planted, own)?;
        if !riskrl_core::measures::valid_set(&reference.measures, &own.cell) {
            return Err("the planted reference is not a valid measures file".into());
        }
        let applied = apply_measures(&own.cell, &own.scene, &own.model, &reference.measures);
        let report =
            Report::with_measures(&own.cell, &own.scene, &own.model, &reference.measures, &applied, &own.before);
        if !report.summary.accepted {
            let failing: Vec<&str> = report.checks.iter().filter(|c| !c.passed).map(|c| c.id).collect();
            return Err(format!(
                "the planted reference is not accepted ({} unacceptable, failing: {})",
                report.summary.unacceptable,
                failing.join(", ")
            ));
        }
        Ok((reference, report))
    }
}

/// `cell` as `refinement` samples it.
fn refined(cell: &Cell, robot: &Robot, refinement: Refinement) -> Result<riskrl_core::refine::RefinedCell, String> {
    refined_cell(cell, robot, refinement).map_err(|e| e.to_string())
}

/// Where the robot's base stands.
fn base_of(d: &Draft) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(0.0, 0.0, d.base_z_m),
        UnitQuaternion::from_euler_angles(0.0, 0.0, d.yaw_rad),
    )
}
