//! The loaded cell: a cell file validated, its scene, its risk model and its
//! assessment without measures, built in one place for every command and proposer.
//! And the two ways the frame count is settled (docs/risk-model.md §9): converged
//! without measures, the cell the proposers search ([`AssessedCell`]), or converged
//! with the measures, what `assess` and `verify` report ([`verified`]).

use std::ops::Deref;
use std::path::Path;

use crate::cell::{Cell, CostOverrides};
use crate::convergence::{Assessed, FrameCount, Verdict, converged};
use crate::error::Error;
use crate::measures::{Applied, Measure, apply_measures};
use crate::report::Report;
use crate::risk::{Assessment, Conditions, RiskModel, assess};
use crate::robot::Robot;
use crate::scene::Scene;

/// A cell at one frame count: its file, scene, risk model and assessment without
/// measures.
pub struct LoadedCell {
    pub cell: Cell,
    pub scene: Scene,
    pub model: RiskModel,
    pub before: Assessment,
}

impl LoadedCell {
    /// `cell` with its scene already built.
    ///
    /// # Errors
    /// The risk model refuses the cell (bad input, exit 2).
    pub fn with_scene(cell: Cell, scene: Scene) -> Result<LoadedCell, Error> {
        let model = RiskModel::new(&cell, &scene)?;
        let before = assess(&scene, &model, &Conditions::baseline(&cell, &scene));
        Ok(LoadedCell { cell, scene, model, before })
    }

    /// `cell` at its file's frames, with the already loaded `robot` (its surface is
    /// sampled again by the scene).
    ///
    /// # Errors
    /// The scene or the risk model refuses the cell.
    pub fn build(cell: Cell, robot: Robot) -> Result<LoadedCell, Error> {
        let scene = Scene::from_robot(&cell, robot)?;
        LoadedCell::with_scene(cell, scene)
    }

    /// The report of the cell without measures.
    pub fn baseline_report(&self) -> Report {
        Report::new(&self.cell, &self.scene, &self.model, &Conditions::baseline(&self.cell, &self.scene), &self.before)
    }

    /// The verdict of the cell without measures.
    pub fn verdict(&self) -> Verdict {
        self.baseline_report().verdict()
    }

    /// `measures` applied and assessed at this count, and their report.
    pub fn with_measures(&self, measures: &[Measure]) -> (Applied, Report) {
        let applied = apply_measures(&self.cell, &self.scene, &self.model, measures);
        let report = Report::with_measures(&self.cell, &self.scene, &self.model, measures, &applied, &self.before);
        (applied, report)
    }
}

/// The cell file at `path`, with `cost` over its weights, and its robot.
///
/// # Errors
/// The cell file, the weights it makes with `cost`, or the robot are refused.
pub fn load_cell(path: &Path, cost: Option<&CostOverrides>) -> Result<(Cell, Robot), Error> {
    let mut cell = Cell::load(path)?;
    if let Some(overrides) = cost {
        cell.override_cost(overrides)?;
    }
    let robot = Robot::load(&cell)?;
    Ok((cell, robot))
}

/// The cell at the frame count its verdict without measures converged at: the cell
/// the proposers search and judge.
pub struct AssessedCell {
    pub loaded: LoadedCell,
    /// The frame count the cell is assessed at (its file's frames are a minimum).
    pub frames: FrameCount,
    /// The cell at the frames its file asks for, from which `verify` converges.
    requested: Cell,
}

/// An assessed cell is a loaded cell whose frame count was found by convergence.
impl Deref for AssessedCell {
    type Target = LoadedCell;
    fn deref(&self) -> &LoadedCell {
        &self.loaded
    }
}

impl AssessedCell {
    pub fn load(path: &Path) -> Result<AssessedCell, Error> {
        AssessedCell::load_with_cost(path, None)
    }

    /// The cell with the cost weights `cost` over its own.
    pub fn load_with_cost(path: &Path, cost: Option<&CostOverrides>) -> Result<AssessedCell, Error> {
        let (cell, robot) = load_cell(path, cost)?;
        let (_, loaded, frames) = converged(&cell, &robot, |at, scene| {
            let loaded = LoadedCell::with_scene(at.clone(), scene)?;
            Ok(Assessed { verdict: loaded.verdict(), kept: loaded })
        })?;
        Ok(AssessedCell { loaded, frames, requested: cell })
    }

    /// Whether `riskrl verify` of a file of `measures`, from a fresh process, accepts
    /// it: the frames converged with the measures from the count the file asks for,
    /// as `verify` does. That can be a coarser count than the one this cell was
    /// converged to without measures, at which propose judges, and a coarser count's
    /// bounds are wider: a set on the edge of what holds can pass here and fail there.
    pub fn fresh_verify_accepts(&self, measures: &[Measure]) -> bool {
        verified(&self.requested, &self.scene.robot, Some(measures)).is_ok_and(|v| v.report.summary.accepted)
    }

    /// The measures' report at the cell's own resolution, as `verify` prints it.
    pub fn verify(&self, measures: &[Measure]) -> (Applied, Report) {
        let (applied, mut report) = self.loaded.with_measures(measures);
        report.set_frames(self.frames.clone());
        (applied, report)
    }
}

/// What `assess` and `verify` report: the cell at the frame count its verdict with
/// the measures converged at.
pub struct Verified {
    pub loaded: LoadedCell,
    /// The measures applied, when there are measures.
    pub applied: Option<Applied>,
    /// With its frame count set.
    pub report: Report,
}

/// `cell` (at the frames its file asks for) and `measures` (none: the cell alone),
/// assessed at the frame count their verdict converges at.
///
/// # Errors
/// Bad input at a finer count (exit 2).
pub fn verified(cell: &Cell, robot: &Robot, measures: Option<&[Measure]>) -> Result<Verified, Error> {
    let (_, (loaded, applied, mut report), frames) = converged(cell, robot, |at, scene| {
        let loaded = LoadedCell::with_scene(at.clone(), scene)?;
        let (applied, report) = match measures {
            Some(list) => {
                let (applied, report) = loaded.with_measures(list);
                (Some(applied), report)
            }
            None => (None, loaded.baseline_report()),
        };
        Ok(Assessed { verdict: report.verdict(), kept: (loaded, applied, report) })
    })?;
    report.set_frames(frames);
    Ok(Verified { loaded, applied, report })
}
