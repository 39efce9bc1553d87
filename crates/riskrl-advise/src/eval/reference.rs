//! The planted reference of a cell: `reference.measures.yaml` beside its `cell.yaml`,
//! the measures a generator built the cell's hazards to be answered by. `eval` checks
//! it as a proposal is checked — `verify` at the cell's own resolution, then the
//! refined check (`verify --refine`) — and costs it with the same weights, so each
//! row says how the proposal compares with a known good answer. A reference that is
//! not accepted bounds nothing: the row says so, and it enters no ratio or count of
//! cheaper proposals.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::BaselineResult;
use crate::propose::{Proposal, beside_cell_yaml};
use riskrl_core::error::InputError;
use riskrl_core::measures::{Measure, load_measures};

/// The reference's file name, beside a `cell.yaml`.
pub const REFERENCE_FILE: &str = "reference.measures.yaml";

/// The planted reference in an `eval` row.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReferenceResult {
    pub file: String,
    /// `accepted`: at the cell's own resolution and by the refined check, as a
    /// proposal must be; the cost as `verify` gives it.
    #[serde(flatten)]
    pub figures: BaselineResult,
    /// Why it is not accepted (absent when it is).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub not_accepted_because: Option<String>,
}

/// The reference beside the cell file `cell`, read and checked against `cell` (its
/// measures must be valid measures of this cell); `None` when there is none.
///
/// # Errors
/// A reference file that cannot be read or is not a valid measures file of the cell.
pub fn load(cell_path: &Path, cell: &riskrl_core::cell::Cell) -> Result<Option<(PathBuf, Vec<Measure>)>, InputError> {
    // Anything by that name is read: a folder there is refused by name, not skipped.
    let Some(file) = beside_cell_yaml(cell_path, REFERENCE_FILE).filter(|f| f.exists()) else {
        return Ok(None);
    };
    let list = load_measures(&file, cell)?;
    Ok(Some((file, list)))
}

/// The reference `list` (read from `file`) on the proposal's cell, checked at the
/// cell's own resolution and, when accepted there, by the proposal's refined check.
pub fn check(file: &Path, list: &[Measure], p: &Proposal) -> ReferenceResult {
    let (_, report) = p.assessed.verify(list);
    let cost = report.cost.expect("a report with measures is costed");
    let not_accepted_because = if report.summary.accepted {
        let refined = p.refiner.check(list, &report);
        let moved: Vec<&str> = refined.verdicts.iter().filter(|v| v.moved).map(|v| v.refinement.describe()).collect();
        (!refined.holds)
            .then(|| format!("the refined check fails: the verdict or a check changes at {}", moved.join(", ")))
    } else {
        let failing: Vec<&str> = report.checks.iter().filter(|c| !c.passed).map(|c| c.id).collect();
        Some(format!("not accepted at the cell's own resolution (failing: {})", failing.join(", ")))
    };
    ReferenceResult {
        file: riskrl_core::text::shown_path(file),
        figures: BaselineResult::from_cost(not_accepted_because.is_none(), &cost),
        not_accepted_because,
    }
}
