//! The two judges polish works with: a quick one at the policy resolution, where a
//! move costs a fraction of an assessment, and the cell's own, whose verdict is the
//! one `verify` gives. Each accepts a set only when it also holds at twice its frames:
//! a move that fits between frames is no move a robot would honour.

use std::sync::Arc;

use super::polish::Judge;
use crate::env::EnvSpec;
use riskrl_core::cell::Cell;
use riskrl_core::cell::CostWeights;
use riskrl_core::cost::Cost;
use riskrl_core::loaded::AssessedCell;
use riskrl_core::measures::{EvaluationCache, Measure, apply_measures_cached, valid_set};
use riskrl_core::refine::RefinedCell;
use riskrl_core::report::Report;

/// The measures in file form: rounded to the file's 1 mm and 1 ms, clamped to the cell.
fn normalized(measures: Vec<Measure>, cell: &Cell) -> Vec<Measure> {
    super::file_form(&measures, cell)
}

/// At the policy resolution and at twice its frames.
pub struct PolicyJudge<'a> {
    /// The cell at its own resolution: the file form and validity are its.
    pub cell: &'a Cell,
    pub spec: Arc<EnvSpec>,
    /// The same policy resolution with twice the frames.
    pub finer: EnvSpec,
    pub weights: CostWeights,
    /// As [`CellJudge`]'s, per resolution.
    caches: [EvaluationCache; 2],
    hints: [Vec<f64>; 2],
}

impl<'a> PolicyJudge<'a> {
    pub fn new(cell: &'a Cell, spec: Arc<EnvSpec>, finer: EnvSpec, weights: CostWeights) -> PolicyJudge<'a> {
        PolicyJudge { cell, spec, finer, weights, caches: Default::default(), hints: Default::default() }
    }
}

impl Judge for PolicyJudge<'_> {
    fn normalize(&self, measures: Vec<Measure>) -> Vec<Measure> {
        normalized(measures, self.cell)
    }

    fn judge(&mut self, measures: &[Measure]) -> Option<Cost> {
        if !valid_set(measures, self.cell) {
            return None;
        }
        let (cost, ok, applied) = self.spec.judge(measures, &mut self.caches[0], &self.hints[0]);
        self.hints[0] = applied.zones.iter().map(|z| z.share()).collect();
        if !ok {
            return None;
        }
        let (_, ok, applied) = self.finer.judge(measures, &mut self.caches[1], &self.hints[1]);
        self.hints[1] = applied.zones.iter().map(|z| z.share()).collect();
        if !ok {
            return None;
        }
        Some(cost.reweighted(&self.weights))
    }
}

/// At the cell's own resolution (as `verify`) and at twice its frames.
pub struct CellJudge<'a> {
    pub assessed: &'a AssessedCell,
    pub finer: &'a RefinedCell,
    pub weights: CostWeights,
    /// Floor states and stopping footprints of earlier sets, per sampling: a move
    /// changes one measure, so most are the same (the result is the uncached one).
    caches: [EvaluationCache; 2],
    /// The zones' speed ratios of the last set judged, per sampling: where each
    /// zone's search starts.
    hints: [Vec<f64>; 2],
}

impl<'a> CellJudge<'a> {
    pub fn new(assessed: &'a AssessedCell, finer: &'a RefinedCell, weights: CostWeights) -> CellJudge<'a> {
        CellJudge { assessed, finer, weights, caches: Default::default(), hints: Default::default() }
    }

    /// The report at the cell's own resolution when both samplings accept `measures`.
    pub fn accepted_report(&mut self, measures: &[Measure]) -> Option<Report> {
        let a = self.assessed;
        if !valid_set(measures, &a.cell) {
            return None;
        }
        let applied = apply_measures_cached(&a.cell, &a.scene, &a.model, measures, &mut self.caches[0], &self.hints[0]);
        self.hints[0] = applied.zones.iter().map(|z| z.share()).collect();
        let report = Report::with_measures(&a.cell, &a.scene, &a.model, measures, &applied, &a.before);
        if !report.summary.accepted {
            return None;
        }
        let f = &self.finer.loaded;
        let applied = apply_measures_cached(&f.cell, &f.scene, &f.model, measures, &mut self.caches[1], &self.hints[1]);
        self.hints[1] = applied.zones.iter().map(|z| z.share()).collect();
        let fine = Report::with_measures(&f.cell, &f.scene, &f.model, measures, &applied, &f.before);
        fine.summary.accepted.then_some(report)
    }
}

impl Judge for CellJudge<'_> {
    fn normalize(&self, measures: Vec<Measure>) -> Vec<Measure> {
        normalized(measures, &self.assessed.cell)
    }

    fn judge(&mut self, measures: &[Measure]) -> Option<Cost> {
        let report = self.accepted_report(measures)?;
        report.cost.map(|c| c.reweighted(&self.weights))
    }
}
