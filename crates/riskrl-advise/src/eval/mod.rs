//! `riskrl eval DIR`: a proposal for every cell of a folder, each verified at the
//! cell's own resolution, and the figures over the set — evidence over many
//! workstations rather than one.
//!
//! Each cell's result goes through the same JSON form whether the run is whole or
//! split into shards ([`shard`]): the summary is made from the rows as the files hold
//! them, so `eval merge` of any number of shards gives the very summary of one run;
//! the merge refuses a row that no run could have written ([`CellResult::contradiction`]).
//! Wall times are kept out of the summary (they are in `timings`), so that a run whose
//! proposals do not depend on the clock gives the same summary on every machine.

pub mod reference;
pub mod shard;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use comfy_table::{Table, presets::UTF8_FULL_CONDENSED};
use serde::{Deserialize, Serialize};

use crate::propose::{Proposal, ProposeOptions, Proposer, propose};
use reference::ReferenceResult;
use riskrl_core::cost::COST_EPSILON;
use riskrl_core::error::{Error, InputError};
use riskrl_core::text::{count, fixed, shown_path, signed};
use shard::{CellRecord, EvalRun, FolderDigest, InputDigest, Shard};

/// More cells than this in one folder is a mistake (each costs up to the budget).
pub const MAX_EVAL_CELLS: usize = 10_000;

/// One cell's result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CellResult {
    /// The cell's `name`.
    pub cell: String,
    pub file: String,
    /// At the cell's own resolution and by the refined check.
    pub accepted: bool,
    /// Ids of the checks that fail with the proposed measures.
    pub failing_checks: Vec<String>,
    /// Residual highest risk level with the measures, the highest level the cell
    /// accepts (its `risk.acceptable`, 0 to 5), and how many hazards are above it.
    pub max_risk: u8,
    pub acceptable_level: u8,
    pub unacceptable: usize,
    /// Episode return of the proposal at the policy resolution.
    pub reward: f64,
    /// Share of the floor not covered by components that the measures close (0.1 = a
    /// tenth), as the cost counts it.
    pub floor_lost: f64,
    pub cycle_time_increase: f64,
    /// How many measures the proposal has.
    pub measures: usize,
    /// m³·s.
    pub tcp_volume_time: f64,
    /// The proposal's cost (`riskrl_core::cost`, the cell's weights).
    pub cost: f64,
    /// One TCP zone over the whole grid, the baseline every row is judged against.
    pub whole_grid_zone: BaselineResult,
    /// The proposal's cycle-time increase over the whole-grid zone's, when both are
    /// accepted (and the zone slows the cycle at all).
    pub ratio_to_whole_grid: Option<f64>,
    /// The proposal's cost over the whole-grid zone's, when both are accepted.
    pub cost_ratio_to_whole_grid: Option<f64>,
    /// The proposal costs what the whole-grid zone costs: nothing was gained over it.
    pub at_whole_grid_cost: bool,
    /// The engineer's file beside the cell (`measures.yaml` beside a `cell.yaml`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub engineer: Option<BaselineResult>,
    /// The planted reference beside the cell (`reference.measures.yaml` beside a
    /// `cell.yaml`); `null` when there is none.
    pub reference: Option<ReferenceResult>,
    /// The proposal's cost over the reference's, when both are accepted.
    pub cost_ratio_to_reference: Option<f64>,
    /// Whole proposal: loading, search and verification, s.
    pub wall_s: f64,
    /// Seconds from the start until the first accepted proposal (search: of search).
    pub first_accepted_s: Option<f64>,
    /// Complete action sequences tried: the search's assessments, the policy's rollouts.
    pub assessments: u64,
    /// The ablation: the proposer's answer before polish at the cell's own resolution,
    /// and what polish reached from each start (the refined check holding). Absent
    /// from shards written before riskrl reported it.
    #[serde(default)]
    pub ablation: Option<Ablation>,
}

/// What the proposer contributes beside polish, for one cell.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Ablation {
    /// The proposer's own answer, unpolished: accepted, and its cost when accepted.
    pub raw_accepted: bool,
    pub raw_cost: Option<f64>,
    /// Polish from the proposer's answer, and from the whole-grid zone alone, at the
    /// same moves (absent where that start is not accepted or nothing it reached holds).
    pub from_proposer: Option<f64>,
    pub from_whole_grid: Option<f64>,
    /// The start the proposal came from: `proposer`, `whole_grid_zone`, or the
    /// alternative that came out cheapest.
    pub start: Option<String>,
}

impl Ablation {
    fn of(p: &Proposal) -> Ablation {
        let run = |start: &str| p.polish.iter().find(|r| r.start == start).and_then(|r| r.result_cost);
        Ablation {
            raw_accepted: p.raw.accepted,
            raw_cost: p.raw.cost.map(|c| c.total),
            from_proposer: run("proposer"),
            from_whole_grid: run("whole_grid_zone"),
            start: p.accepted().then(|| p.alternatives.first().map(|a| a.start.to_string())).flatten(),
        }
    }

    /// Which start polish did better from: the proposer's (`Less`), the whole-grid
    /// zone's (`Greater`), level, or neither reached anything (`None`).
    fn winner(&self) -> Option<std::cmp::Ordering> {
        use std::cmp::Ordering::*;
        match (self.from_proposer, self.from_whole_grid) {
            (Some(p), Some(w)) if (p - w).abs() <= COST_EPSILON => Some(Equal),
            (Some(p), Some(w)) => Some(if p < w { Less } else { Greater }),
            (Some(_), None) => Some(Less),
            (None, Some(_)) => Some(Greater),
            (None, None) => None,
        }
    }
}

/// A baseline's figures in an `eval` row.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BaselineResult {
    pub accepted: bool,
    pub cycle_time_increase: f64,
    pub floor_lost: f64,
    pub measures: usize,
    pub cost: f64,
}

impl BaselineResult {
    fn of(b: &crate::propose::Baseline) -> BaselineResult {
        BaselineResult::from_cost(b.accepted, &b.cost)
    }

    pub(crate) fn from_cost(accepted: bool, c: &riskrl_core::cost::Cost) -> BaselineResult {
        BaselineResult {
            accepted,
            cycle_time_increase: c.cycle_time_increase,
            floor_lost: c.floor_lost,
            measures: c.measures,
            cost: c.total,
        }
    }
}

/// `cost` over `of`'s cost when both are accepted and `of` costs anything.
fn cost_ratio(accepted: bool, cost: f64, of: &BaselineResult) -> Option<f64> {
    (accepted && of.accepted && of.cost > COST_EPSILON).then(|| cost / of.cost)
}

impl CellResult {
    fn of(path: &Path, p: &Proposal, reference: Option<ReferenceResult>) -> CellResult {
        let after = &p.report.summary;
        let cost = p.report.cost.expect("a proposal is costed");
        let baseline = |name: &str| p.baselines.iter().find(|b| b.name == name).map(BaselineResult::of);
        let whole = baseline("whole_grid_zone").expect("every proposal is costed beside the whole-grid zone");
        let accepted = p.accepted();
        let both = accepted && whole.accepted;
        CellResult {
            cell: p.report.cell.clone(),
            file: shown_path(path),
            accepted,
            failing_checks: p.report.checks.iter().filter(|c| !c.passed).map(|c| c.id.to_string()).collect(),
            max_risk: after.max_risk,
            acceptable_level: after.acceptable_level,
            unacceptable: after.unacceptable,
            reward: p.proposer.reward(),
            floor_lost: cost.floor_lost,
            cycle_time_increase: after.cycle_time_increase,
            measures: p.measures.len(),
            tcp_volume_time: after.tcp_volume_time,
            cost: cost.total,
            ratio_to_whole_grid: (both && whole.cycle_time_increase > 0.0)
                .then(|| after.cycle_time_increase / whole.cycle_time_increase),
            cost_ratio_to_whole_grid: cost_ratio(accepted, cost.total, &whole),
            at_whole_grid_cost: both && (cost.total - whole.cost).abs() <= COST_EPSILON,
            whole_grid_zone: whole,
            engineer: baseline("engineer"),
            cost_ratio_to_reference: reference.as_ref().and_then(|r| cost_ratio(accepted, cost.total, &r.figures)),
            reference,
            wall_s: p.wall_s,
            first_accepted_s: p.proposer.first_accepted_s(),
            assessments: p.proposer.sequences(),
            ablation: Some(Ablation::of(p)),
        }
    }
}

/// The highest risk level of the IEC 62061 scale riskrl uses (levels 0 to 5).
const HIGHEST_RISK_LEVEL: u8 = 5;

/// How far a figure of a row may lie.
#[derive(Debug, Clone, Copy)]
enum Range {
    /// Any finite number (the reward, an episode return, may be negative).
    Finite,
    /// Finite and not below 0 (costs, their parts, ratios of them, seconds); a value
    /// within [`COST_EPSILON`] under 0 is float noise, not a contradiction.
    NonNegative,
    /// A share of the floor: finite, 0 to 1 (within [`COST_EPSILON`]).
    Share,
}

impl Range {
    /// Why `v` is out of this range, or `None`.
    fn refuses(self, v: f64) -> Option<String> {
        let shown = riskrl_core::text::number(v);
        if !v.is_finite() {
            Some(format!("is {shown}, not a finite number"))
        } else if !matches!(self, Range::Finite) && v < -COST_EPSILON {
            Some(format!("is {shown}, below 0"))
        } else if matches!(self, Range::Share) && v > 1.0 + COST_EPSILON {
            Some(format!("is {shown}, a share above 1 (the whole floor)"))
        } else {
            None
        }
    }
}

impl CellResult {
    /// Every figure of the row with its key and range: the proposal's, each baseline's
    /// and the ablation's.
    fn figures(&self) -> Vec<(String, f64, Range)> {
        use Range::*;
        let mut out = vec![
            ("reward".to_string(), self.reward, Finite),
            ("floor_lost".into(), self.floor_lost, Share),
            ("cycle_time_increase".into(), self.cycle_time_increase, NonNegative),
            ("tcp_volume_time".into(), self.tcp_volume_time, NonNegative),
            ("cost".into(), self.cost, NonNegative),
            ("wall_s".into(), self.wall_s, NonNegative),
        ];
        let mut baseline = |key: &str, b: &BaselineResult| {
            out.push((format!("{key}.cycle_time_increase"), b.cycle_time_increase, NonNegative));
            out.push((format!("{key}.floor_lost"), b.floor_lost, Share));
            out.push((format!("{key}.cost"), b.cost, NonNegative));
        };
        baseline("whole_grid_zone", &self.whole_grid_zone);
        if let Some(e) = &self.engineer {
            baseline("engineer", e);
        }
        if let Some(r) = &self.reference {
            baseline("reference", &r.figures);
        }
        let optional = [
            ("ratio_to_whole_grid", self.ratio_to_whole_grid),
            ("cost_ratio_to_whole_grid", self.cost_ratio_to_whole_grid),
            ("cost_ratio_to_reference", self.cost_ratio_to_reference),
            ("first_accepted_s", self.first_accepted_s),
        ];
        let ablation = self.ablation.as_ref().map_or([None; 3], |a| [a.raw_cost, a.from_proposer, a.from_whole_grid]);
        let ablation =
            ["ablation.raw_cost", "ablation.from_proposer", "ablation.from_whole_grid"].into_iter().zip(ablation);
        for (key, v) in optional.into_iter().chain(ablation) {
            if let Some(v) = v {
                out.push((key.to_string(), v, NonNegative));
            }
        }
        out
    }

    /// Where the row contradicts itself — the key, and why — or `None`. Each rule holds
    /// of every row `eval` makes, whatever the cell; a row that breaks one was edited
    /// or damaged, and `eval merge` refuses it:
    ///
    /// - every figure is finite; costs, their parts, the ratios, the ablation's costs
    ///   and the seconds are not below 0; the floor shares lie in 0 to 1 ([`Range`]);
    /// - `max_risk` and `acceptable_level` are levels of the scale, 0 to 5;
    /// - an accepted row has no failing check, no risk above its acceptable level and
    ///   no unacceptable hazard;
    /// - `unacceptable` is above 0 exactly when `max_risk` is above `acceptable_level`,
    ///   and exactly when `risks_acceptable` is among the failing checks;
    /// - a ratio to the whole-grid zone, or `at_whole_grid_cost`, only where the
    ///   proposal and the zone are both accepted; a ratio to the reference only where
    ///   the proposal and the reference are both accepted;
    /// - a reference is accepted exactly when it gives no `not_accepted_because`;
    /// - the ablation gives `raw_cost` exactly when `raw_accepted`, and a `start` only
    ///   for an accepted proposal.
    pub fn contradiction(&self) -> Option<(String, String)> {
        let said = |key: &str, why: String| Some((key.to_string(), why));
        for (key, v, range) in self.figures() {
            if let Some(why) = range.refuses(v) {
                return Some((key, why));
            }
        }
        let (risk, level) = (self.max_risk, self.acceptable_level);
        for (key, v) in [("max_risk", risk), ("acceptable_level", level)] {
            if v > HIGHEST_RISK_LEVEL {
                return said(key, format!("is {v}; risk levels run from 0 to {HIGHEST_RISK_LEVEL}"));
            }
        }
        let risks_failing = self.failing_checks.iter().any(|c| c == "risks_acceptable");
        if self.accepted {
            if let Some(check) = self.failing_checks.first() {
                return said(
                    "failing_checks",
                    format!("holds `{}`, yet `accepted` is true", riskrl_core::text::quote(check)),
                );
            }
            if risk > level {
                return said(
                    "max_risk",
                    format!("is {risk}, above `acceptable_level` {level}, yet `accepted` is true"),
                );
            }
            if self.unacceptable > 0 {
                return said("unacceptable", format!("is {}, yet `accepted` is true", self.unacceptable));
            }
        }
        if (self.unacceptable > 0) != (risk > level) {
            return said(
                "unacceptable",
                format!("is {} with `max_risk` {risk} and `acceptable_level` {level}", self.unacceptable),
            );
        }
        if (self.unacceptable > 0) != risks_failing {
            return said(
                "failing_checks",
                format!(
                    "{} `risks_acceptable` with {} unacceptable hazards",
                    if risks_failing { "holds" } else { "lacks" },
                    self.unacceptable
                ),
            );
        }
        let both = |other: bool| self.accepted && other;
        let whole = self.whole_grid_zone.accepted;
        let reference = self.reference.as_ref().is_some_and(|r| r.figures.accepted);
        let unpaired = [
            ("ratio_to_whole_grid", self.ratio_to_whole_grid.is_some() && !both(whole)),
            ("cost_ratio_to_whole_grid", self.cost_ratio_to_whole_grid.is_some() && !both(whole)),
            ("at_whole_grid_cost", self.at_whole_grid_cost && !both(whole)),
            ("cost_ratio_to_reference", self.cost_ratio_to_reference.is_some() && !both(reference)),
        ];
        if let Some((key, _)) = unpaired.iter().find(|(_, bad)| *bad) {
            let of = if key.ends_with("reference") { "reference" } else { "whole-grid zone" };
            return said(key, format!("is given, yet the proposal and the {of} are not both accepted"));
        }
        if let Some(r) = &self.reference
            && r.figures.accepted == r.not_accepted_because.is_some()
        {
            let why = if r.figures.accepted { "says why it is not accepted" } else { "says not why it is not" };
            return said("reference.accepted", format!("is {}, yet the reference {why}", r.figures.accepted));
        }
        if let Some(a) = &self.ablation {
            if a.raw_cost.is_some() != a.raw_accepted {
                return said(
                    "ablation.raw_cost",
                    format!(
                        "is {}, yet `raw_accepted` is {}",
                        if a.raw_cost.is_some() { "given" } else { "null" },
                        a.raw_accepted
                    ),
                );
            }
            if a.start.is_some() && !self.accepted {
                return said("ablation.start", "names the start of a proposal that is not accepted".into());
            }
        }
        None
    }
}

/// Figures over the set, from the rows alone and without their wall times: the same
/// rows give the same summary, however many shards computed them. Medians of the
/// proposals' costs are over the accepted cells only: an unaccepted proposal's cost
/// says nothing about what safety costs.
#[derive(Debug, Clone, Serialize)]
pub struct EvalSummary {
    pub cells: usize,
    pub accepted: usize,
    pub acceptance_rate: f64,
    /// Budget per cell (proposer, polish, verification), s.
    pub budget_s: f64,
    /// The policy file (policy proposer only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
    pub seed: u64,
    pub median_cycle_time_increase: Option<f64>,
    pub median_floor_lost: Option<f64>,
    pub median_tcp_volume_time: Option<f64>,
    /// Cells where the whole-grid zone alone is accepted.
    pub whole_grid_accepted: usize,
    /// Median over the whole-grid zone's accepted cells of its cycle-time increase.
    pub whole_grid_median_cycle_time_increase: Option<f64>,
    /// Median of the rows' `ratio_to_whole_grid`.
    pub median_ratio_to_whole_grid: Option<f64>,
    /// Median of the rows' `cost_ratio_to_whole_grid`.
    pub median_cost_ratio_to_whole_grid: Option<f64>,
    /// Accepted cells whose proposal costs less than the whole-grid zone (or where the
    /// zone is not accepted).
    pub cheaper_than_whole_grid: usize,
    /// Accepted cells left at the whole-grid zone's cost.
    pub at_whole_grid_cost: usize,
    /// Cells with an engineer's file, and how many of them the proposal is accepted
    /// and cheaper than it.
    pub with_engineer_file: usize,
    pub cheaper_than_engineer: usize,
    /// Cells with a planted reference, and how many of those references are accepted
    /// (at the cell's own resolution and by the refined check).
    pub with_reference: usize,
    pub reference_accepted: usize,
    /// Median over the accepted references of their cycle-time increase.
    pub reference_median_cycle_time_increase: Option<f64>,
    /// Median of the rows' `cost_ratio_to_reference`.
    pub median_cost_ratio_to_reference: Option<f64>,
    /// Accepted cells whose proposal costs less than an accepted reference, and those
    /// at its cost.
    pub cheaper_than_reference: usize,
    pub at_reference_cost: usize,
    /// In how many cells each check fails.
    pub failing_checks: BTreeMap<String, usize>,
    /// The ablation over the cells that report it: raw answers accepted, the median
    /// of raw cost ÷ proposal cost where both are accepted, and on how many cells
    /// polish from the proposer's answer ended cheaper than from the whole-grid zone,
    /// dearer, or level.
    pub raw_accepted: usize,
    pub median_raw_cost_ratio: Option<f64>,
    pub proposer_start_won: usize,
    pub whole_grid_start_won: usize,
    pub starts_level: usize,
}

/// The run's wall times, apart from the summary: they differ from machine to machine.
#[derive(Debug, Clone, Serialize)]
pub struct EvalTimings {
    pub median_wall_s: Option<f64>,
    pub median_first_accepted_s: Option<f64>,
}

/// The JSON document of `eval` and of `eval merge`.
#[derive(Debug, Clone, Serialize)]
pub struct EvalReport {
    pub summary: EvalSummary,
    pub timings: EvalTimings,
    pub cells: Vec<CellResult>,
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 { v[n / 2] } else { (v[n / 2 - 1] + v[n / 2]) / 2.0 })
}

/// One cell of a folder.
#[derive(Debug, Clone, PartialEq)]
pub struct CellEntry {
    /// Position in the folder's sorted cell list: the order of the report, and what
    /// decides the shard.
    pub index: usize,
    pub path: PathBuf,
    /// Its name in the folder: the cell file (`a.yaml`), or the folder of a `cell.yaml`.
    pub entry: String,
}

/// A file directly in the folder that is a measures file, not a cell: `measures*.yaml`
/// and `*.measures.yaml` (`.yml` alike).
fn is_measures_file(lower_name: &str) -> bool {
    let stem = lower_name.trim_end_matches(".yaml").trim_end_matches(".yml");
    lower_name.starts_with("measures") || stem.ends_with(".measures")
}

/// The cell files of a folder, sorted: every `*.yaml` / `*.yml` directly in it that is
/// not a measures file (`measures*.yaml`, `*.measures.yaml`), and every `cell.yaml`
/// one folder down.
pub fn find_cells(dir: &Path) -> Result<Vec<CellEntry>, InputError> {
    let refuse = |m: String| InputError::new(dir, "", m);
    if !dir.is_dir() {
        return Err(refuse("is not a folder; `riskrl eval` takes a folder of cell files".into()));
    }
    let entries = std::fs::read_dir(dir)
        .map_err(|e| refuse(format!("cannot read: {}", riskrl_core::files::plain_io_error(&e))))?;
    let mut cells = Vec::new();
    for entry in entries.flatten() {
        let path = entry.path();
        let lower = entry.file_name().to_string_lossy().to_lowercase();
        let yaml = lower.ends_with(".yaml") || lower.ends_with(".yml");
        let cell = if path.is_file() && yaml && !is_measures_file(&lower) {
            path.clone()
        } else if path.is_dir() && path.join("cell.yaml").is_file() {
            path.join("cell.yaml")
        } else {
            continue;
        };
        // The name is written into the report and names the shard's result file.
        let Some(name) = entry.file_name().to_str().map(str::to_string) else {
            return Err(InputError::new(&path, "", "a cell's name must be UTF-8 text; rename it"));
        };
        cells.push(CellEntry { index: 0, path: cell, entry: name });
        if cells.len() > MAX_EVAL_CELLS {
            return Err(refuse(format!("holds more than {MAX_EVAL_CELLS} cell files; evaluate it in parts")));
        }
    }
    if cells.is_empty() {
        return Err(refuse("holds no cell files (`*.yaml` in it, or `*/cell.yaml` one folder down)".into()));
    }
    cells.sort_by(|a, b| a.path.cmp(&b.path));
    for (i, c) in cells.iter_mut().enumerate() {
        c.index = i;
    }
    Ok(cells)
}

/// A run over a shard of a folder's cells, checked and ready to propose.
pub struct Plan {
    pub run: EvalRun,
    pub shard: Shard,
    /// The shard's cells, in the folder's order.
    pub cells: Vec<CellEntry>,
    /// The whole folder's cell files as they were read before the first proposal.
    folder: FolderDigest,
    options: ProposeOptions,
}

impl Plan {
    /// The run of `options` over shard `shard` of `cells` (the whole folder's, from
    /// [`find_cells`]). Every cell of the shard, its planted reference and the policy
    /// are read first, its cost weights combined and its refined sampling budgeted, so
    /// that a broken file is named before any search time is spent; every cell file of
    /// the folder is read and digested for the run.
    pub fn new(cells: &[CellEntry], options: &ProposeOptions, shard: Shard) -> Result<Plan, Error> {
        shard.fits(cells.len())?;
        let folder = FolderDigest::of(cells)?;
        // A policy that cannot read one of the cells is refused before the first proposal.
        let policy = options.policy().map(|config| crate::onnx::runtime::Policy::load(&config.model)).transpose()?;
        let mine: Vec<CellEntry> = cells.iter().filter(|c| shard.holds(c.index)).cloned().collect();
        for c in &mine {
            let mut cell = riskrl_core::cell::Cell::load(&c.path)?;
            // `--cost` with this cell's own weights, and the refined check's sampling
            // within its budgets: refused now, not when the cell's turn comes.
            if let Some(overrides) = &options.cost {
                cell.override_cost(overrides)?;
            }
            riskrl_core::refine::check_budgets(&cell)?;
            riskrl_core::scene::Scene::build(&cell)?;
            // The proposer's view of the cell, built as `propose` builds it: a cell
            // that the proposer's coarser grid cannot take is named now, not after the
            // shard's earlier cells have had their search time.
            if let Some(policy) = &policy {
                crate::propose::policy_env(policy, &cell)?;
            }
            if let Proposer::Search(config) = &options.proposer {
                crate::env::EnvSpec::new(&cell, config.env)?;
            }
            reference::load(&c.path, &cell)?;
        }
        let run = EvalRun::new(options, policy.as_ref().map(|p| p.sha256.clone()), &folder, shard.count);
        Ok(Plan { run, shard, cells: mine, folder, options: options.clone() })
    }

    /// The proposal for one of the shard's cells, its planted reference checked, in
    /// the form a shard's result file holds it.
    pub fn evaluate(&self, c: &CellEntry) -> Result<CellRecord, Error> {
        // Each proposal (scenes, reports) is dropped after its row: a folder of many
        // cells needs the memory of one.
        let options = ProposeOptions { against: crate::propose::engineer_file_beside(&c.path), ..self.options.clone() };
        let p = propose(&c.path, &options)?;
        let beside = reference::load(&c.path, &p.assessed.cell)?;
        let inputs = self.inputs(c, &p, options.against.as_deref(), beside.as_ref().map(|(file, _)| file.as_path()))?;
        let reference = beside.map(|(file, list)| reference::check(&file, &list, &p));
        let result = CellResult::of(&c.path, &p, reference);
        CellRecord::new(&self.run, self.shard, c, &self.folder, inputs, result).canonical()
    }

    /// The digests of the files the proposal for `c` read — the cell file, which must
    /// be as the run found it, then the URDF, its meshes and the trajectory CSV, the
    /// engineer's file and the planted reference — less the cell file's own.
    ///
    /// # Errors
    /// The cell file changed since the run began, or a file cannot be read again.
    fn inputs(
        &self,
        c: &CellEntry,
        p: &Proposal,
        engineer: Option<&Path>,
        reference: Option<&Path>,
    ) -> Result<Vec<InputDigest>, InputError> {
        let read = riskrl_core::record::Provenance::of_this_run(&p.assessed.cell, &p.assessed.scene.robot, engineer)?;
        let mut files = read.files.into_iter();
        let cell = files.next().filter(|f| f.role == "cell").map(|f| f.sha256).unwrap_or_default();
        if cell != self.folder.cell(c.index) {
            return Err(InputError::new(
                &c.path,
                "",
                "changed while the run went on (its SHA-256 is not the one the run began with); rerun the shards of \
                 the run once the folder stays as it is",
            ));
        }
        let mut inputs: Vec<InputDigest> =
            files.map(|f| InputDigest { role: f.role.into(), file: shown_path(&f.path), sha256: f.sha256 }).collect();
        if let Some(file) = reference {
            let bytes = riskrl_core::files::read_capped(file, "measures file", riskrl_core::files::MAX_YAML_BYTES)
                .map_err(|m| InputError::new(file, "", m))?;
            inputs.push(InputDigest {
                role: "reference".into(),
                file: shown_path(file),
                sha256: crate::onnx::contract::sha256_hex(&bytes),
            });
        }
        Ok(inputs)
    }
}

/// Proposes for every cell of `dir` in this process.
pub fn evaluate(dir: &Path, options: &ProposeOptions) -> Result<EvalReport, Error> {
    let plan = Plan::new(&find_cells(dir)?, options, Shard::WHOLE)?;
    let records = plan.cells.iter().map(|c| plan.evaluate(c)).collect::<Result<Vec<_>, _>>()?;
    let rows = records.into_iter().map(|r| r.result).collect();
    Ok(summarise(&plan.run, rows))
}

/// The report of `rows` (every cell of the run, in the folder's order).
pub fn summarise(run: &EvalRun, cells: Vec<CellResult>) -> EvalReport {
    let accepted: Vec<&CellResult> = cells.iter().filter(|c| c.accepted).collect();
    let of_accepted = |f: fn(&CellResult) -> f64| median(accepted.iter().map(|c| f(c)).collect());
    let mut failing_checks = BTreeMap::new();
    for c in &cells {
        for id in &c.failing_checks {
            *failing_checks.entry(id.clone()).or_insert(0) += 1;
        }
    }
    let valid_reference = |c: &CellResult| c.reference.as_ref().map(|r| r.figures).filter(|f| f.accepted);
    let ablations: Vec<(&CellResult, &Ablation)> =
        cells.iter().filter_map(|c| c.ablation.as_ref().map(|a| (c, a))).collect();
    let won = |o: std::cmp::Ordering| ablations.iter().filter(|(_, a)| a.winner() == Some(o)).count();
    let summary = EvalSummary {
        raw_accepted: ablations.iter().filter(|(_, a)| a.raw_accepted).count(),
        median_raw_cost_ratio: median(
            ablations
                .iter()
                .filter(|(c, _)| c.accepted && c.cost > COST_EPSILON)
                .filter_map(|(c, a)| a.raw_cost.map(|r| r / c.cost))
                .collect(),
        ),
        proposer_start_won: won(std::cmp::Ordering::Less),
        whole_grid_start_won: won(std::cmp::Ordering::Greater),
        starts_level: won(std::cmp::Ordering::Equal),
        cells: cells.len(),
        accepted: accepted.len(),
        acceptance_rate: accepted.len() as f64 / cells.len().max(1) as f64,
        budget_s: run.budget_s,
        model: run.model.clone(),
        seed: run.seed,
        median_cycle_time_increase: of_accepted(|c| c.cycle_time_increase),
        median_floor_lost: of_accepted(|c| c.floor_lost),
        median_tcp_volume_time: of_accepted(|c| c.tcp_volume_time),
        whole_grid_accepted: cells.iter().filter(|c| c.whole_grid_zone.accepted).count(),
        whole_grid_median_cycle_time_increase: median(
            cells
                .iter()
                .filter(|c| c.whole_grid_zone.accepted)
                .map(|c| c.whole_grid_zone.cycle_time_increase)
                .collect(),
        ),
        median_ratio_to_whole_grid: median(cells.iter().filter_map(|c| c.ratio_to_whole_grid).collect()),
        median_cost_ratio_to_whole_grid: median(cells.iter().filter_map(|c| c.cost_ratio_to_whole_grid).collect()),
        cheaper_than_whole_grid: accepted
            .iter()
            .filter(|c| !c.whole_grid_zone.accepted || c.cost < c.whole_grid_zone.cost - COST_EPSILON)
            .count(),
        at_whole_grid_cost: cells.iter().filter(|c| c.at_whole_grid_cost).count(),
        with_engineer_file: cells.iter().filter(|c| c.engineer.is_some()).count(),
        cheaper_than_engineer: accepted
            .iter()
            .filter(|c| c.engineer.is_some_and(|e| !e.accepted || c.cost < e.cost - COST_EPSILON))
            .count(),
        with_reference: cells.iter().filter(|c| c.reference.is_some()).count(),
        reference_accepted: cells.iter().filter(|c| valid_reference(c).is_some()).count(),
        reference_median_cycle_time_increase: median(
            cells.iter().filter_map(valid_reference).map(|f| f.cycle_time_increase).collect(),
        ),
        median_cost_ratio_to_reference: median(cells.iter().filter_map(|c| c.cost_ratio_to_reference).collect()),
        cheaper_than_reference: accepted
            .iter()
            .filter(|c| valid_reference(c).is_some_and(|r| c.cost < r.cost - COST_EPSILON))
            .count(),
        at_reference_cost: accepted
            .iter()
            .filter(|c| valid_reference(c).is_some_and(|r| (c.cost - r.cost).abs() <= COST_EPSILON))
            .count(),
        failing_checks,
    };
    let timings = EvalTimings {
        median_wall_s: median(cells.iter().map(|c| c.wall_s).collect()),
        median_first_accepted_s: median(cells.iter().filter_map(|c| c.first_accepted_s).collect()),
    };
    EvalReport { summary, timings, cells }
}

fn opt(v: Option<f64>, f: impl Fn(f64) -> String) -> String {
    v.map(f).unwrap_or_else(|| "–".into())
}

fn percent_signed(v: f64) -> String {
    format!("{} %", signed(v * 100.0, 1))
}

/// A baseline's cell of the table: its cycle time and cost, or why it is none.
fn baseline_cell(b: &BaselineResult) -> String {
    if b.accepted {
        format!("{}, {}", percent_signed(b.cycle_time_increase), fixed(b.cost, 3))
    } else {
        "not accepted".into()
    }
}

/// Rows of the per-cell table, shared by the table and Markdown views.
fn rows(r: &EvalReport) -> (Vec<&'static str>, Vec<Vec<String>>) {
    let header = vec![
        "cell",
        "verdict",
        "failing checks",
        "residual risk",
        "reward",
        "floor lost",
        "cycle time",
        "measures",
        "zone volume × time (m³·s)",
        "cost",
        "whole-grid zone: cycle time, cost",
        "÷ whole-grid's: cycle time, cost",
        "reference: cycle time, cost",
        "cost ÷ reference's",
        "raw answer: cost",
        "polished from answer, from whole-grid zone",
        "first accepted (s)",
        "wall time (s)",
    ];
    let rows = r
        .cells
        .iter()
        .map(|c| {
            vec![
                c.cell.clone(),
                if c.accepted { "accepted".into() } else { "NOT ACCEPTED".into() },
                if c.failing_checks.is_empty() { "–".into() } else { c.failing_checks.join(", ") },
                format!("{} ({} unacceptable)", c.max_risk, c.unacceptable),
                fixed(c.reward, 3),
                format!("{} %", fixed(c.floor_lost * 100.0, 1)),
                percent_signed(c.cycle_time_increase),
                c.measures.to_string(),
                fixed(c.tcp_volume_time, 3),
                fixed(c.cost, 3),
                baseline_cell(&c.whole_grid_zone),
                format!(
                    "{}, {}",
                    opt(c.ratio_to_whole_grid, |r| fixed(r, 2)),
                    opt(c.cost_ratio_to_whole_grid, |r| fixed(r, 2))
                ),
                match &c.reference {
                    None => "none".into(),
                    Some(reference) if reference.figures.accepted => baseline_cell(&reference.figures),
                    Some(_) => "NOT ACCEPTED: no valid reference".into(),
                },
                opt(c.cost_ratio_to_reference, |r| fixed(r, 2)),
                match &c.ablation {
                    Some(a) if a.raw_accepted => opt(a.raw_cost, |v| fixed(v, 3)),
                    Some(_) => "not accepted".into(),
                    None => "–".into(),
                },
                c.ablation.as_ref().map_or("–".into(), |a| {
                    let cost = |v: Option<f64>| opt(v, |v| fixed(v, 3));
                    format!("{}, {}", cost(a.from_proposer), cost(a.from_whole_grid))
                }),
                opt(c.first_accepted_s, |t| fixed(t, 2)),
                fixed(c.wall_s, 2),
            ]
        })
        .collect();
    (header, rows)
}

/// Summary lines, shared by the table and Markdown views.
fn summary_lines(r: &EvalReport) -> Vec<String> {
    let (s, t) = (&r.summary, &r.timings);
    let mut lines = vec![
        format!(
            "{} of {} accepted ({} %) {}, seed {}.",
            s.accepted,
            count(s.cells, "cell", "cells"),
            fixed(s.acceptance_rate * 100.0, 1),
            proposer_words(s),
            s.seed
        ),
        format!(
            "Medians over accepted cells: cycle time {}, floor lost {}, zone volume × time {} m³·s.",
            opt(s.median_cycle_time_increase, percent_signed),
            opt(s.median_floor_lost, |v| format!("{} %", fixed(v * 100.0, 1))),
            opt(s.median_tcp_volume_time, |v| fixed(v, 3))
        ),
        format!(
            "Baseline, one TCP zone over the whole grid: accepted on {} of {}, median cycle time {}. The proposal is \
             cheaper on {} of the accepted cells and left at its cost on {}; median cycle time ÷ the zone's {}, \
             median cost ÷ the zone's {}.",
            s.whole_grid_accepted,
            s.cells,
            opt(s.whole_grid_median_cycle_time_increase, percent_signed),
            s.cheaper_than_whole_grid,
            s.at_whole_grid_cost,
            opt(s.median_ratio_to_whole_grid, |v| fixed(v, 2)),
            opt(s.median_cost_ratio_to_whole_grid, |v| fixed(v, 2))
        ),
    ];
    if s.with_reference > 0 {
        let invalid = s.with_reference - s.reference_accepted;
        lines.push(format!(
            "Planted references ({} beside the cell) on {}, {} accepted{}, median cycle time {}: the proposal is \
             accepted and cheaper on {}, at the reference's cost on {}; median cost ÷ the reference's {}.",
            reference::REFERENCE_FILE,
            count(s.with_reference, "cell", "cells"),
            s.reference_accepted,
            if invalid > 0 {
                format!(" ({invalid} NOT accepted, so no valid reference: see the rows)")
            } else {
                String::new()
            },
            opt(s.reference_median_cycle_time_increase, percent_signed),
            s.cheaper_than_reference,
            s.at_reference_cost,
            opt(s.median_cost_ratio_to_reference, |v| fixed(v, 2))
        ));
    } else {
        lines.push(format!("No planted references ({} beside a cell.yaml).", reference::REFERENCE_FILE));
    }
    if s.with_engineer_file > 0 {
        lines.push(format!(
            "Engineer's files (measures.yaml beside the cell) on {}: the proposal is accepted and cheaper on {}.",
            count(s.with_engineer_file, "cell", "cells"),
            s.cheaper_than_engineer
        ));
    }
    lines.push(format!(
        "Ablation: the proposer's own answer before polish is accepted on {} of {}, at a median cost ÷ the \
         proposal's of {}. Polish from the proposer's answer ends cheaper than polish from the whole-grid zone \
         alone (same moves) on {}, dearer on {}, level on {}.",
        s.raw_accepted,
        s.cells,
        opt(s.median_raw_cost_ratio, |v| fixed(v, 2)),
        count(s.proposer_start_won, "cell", "cells"),
        s.whole_grid_start_won,
        s.starts_level
    ));
    if !s.failing_checks.is_empty() {
        let failing: Vec<String> =
            s.failing_checks.iter().map(|(id, n)| format!("{id} in {}", count(*n, "cell", "cells"))).collect();
        lines.push(format!("Failing checks: {}.", failing.join(", ")));
    }
    lines.push(format!(
        "Timings (not in the summary: they vary with the machine): median wall time {} s per cell; first accepted \
         proposal after {} s.",
        opt(t.median_wall_s, |v| fixed(v, 2)),
        opt(t.median_first_accepted_s, |v| fixed(v, 2))
    ));
    lines
}

/// How the proposals were made, for the summary line.
fn proposer_words(s: &EvalSummary) -> String {
    let budget = riskrl_core::text::number(s.budget_s);
    match &s.model {
        Some(model) => format!("by the policy {model} with a budget of {budget} s per cell"),
        None => format!("by search with a budget of {budget} s per cell"),
    }
}

/// The table view of `eval`.
pub fn render_table(r: &EvalReport) -> String {
    let (header, rows) = rows(r);
    let mut t = Table::new();
    t.load_style(UTF8_FULL_CONDENSED).set_header(header);
    for row in rows {
        t.add_row(row);
    }
    let mut out = format!("{t}\n");
    for line in summary_lines(r) {
        out.push_str(&line);
        out.push('\n');
    }
    out
}

/// The Markdown view of `eval`.
pub fn render_markdown(r: &EvalReport) -> String {
    let (header, rows) = rows(r);
    let by = if r.summary.model.is_some() { "a trained policy" } else { "search" };
    let mut md = format!("# Evaluation: proposals by {by}\n\n");
    for line in summary_lines(r) {
        md.push_str(&format!("{line}\n\n"));
    }
    md.push_str(&format!("| {} |\n|{}\n", header.join(" | "), "---|".repeat(header.len())));
    for row in rows {
        let cells: Vec<String> = row.iter().map(|c| c.replace('|', "/")).collect();
        md.push_str(&format!("| {} |\n", cells.join(" | ")));
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn medians_of_odd_and_even_counts() {
        assert_eq!(median(vec![]), None);
        assert_eq!(median(vec![3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(vec![4.0, 1.0, 3.0, 2.0]), Some(2.5));
    }

    /// An accepted row as `eval` writes one: cheaper than an accepted whole-grid zone
    /// and an accepted reference, every rule of [`CellResult::contradiction`] kept.
    fn accepted_row() -> CellResult {
        let zone =
            BaselineResult { accepted: true, cycle_time_increase: 0.5, floor_lost: 0.0, measures: 1, cost: 0.51 };
        CellResult {
            cell: "c".into(),
            file: "cells/c/cell.yaml".into(),
            accepted: true,
            failing_checks: vec![],
            max_risk: 2,
            acceptable_level: 2,
            unacceptable: 0,
            reward: -1.5,
            floor_lost: 0.1,
            cycle_time_increase: 0.1,
            measures: 2,
            tcp_volume_time: 0.3,
            cost: 0.3,
            whole_grid_zone: zone,
            ratio_to_whole_grid: Some(0.2),
            cost_ratio_to_whole_grid: Some(0.3 / 0.51),
            at_whole_grid_cost: false,
            engineer: None,
            reference: Some(ReferenceResult { file: "r".into(), figures: zone, not_accepted_because: None }),
            cost_ratio_to_reference: Some(0.3 / 0.51),
            wall_s: 1.0,
            first_accepted_s: Some(0.2),
            assessments: 10,
            ablation: Some(Ablation {
                raw_accepted: true,
                raw_cost: Some(0.4),
                from_proposer: Some(0.3),
                from_whole_grid: None,
                start: Some("proposer".into()),
            }),
        }
    }

    #[test]
    fn a_row_contradicts_itself_where_eval_could_not_have_written_it() {
        assert_eq!(accepted_row().contradiction(), None);
        let mut unaccepted = accepted_row();
        unaccepted.accepted = false;
        unaccepted.max_risk = 4;
        unaccepted.unacceptable = 3;
        unaccepted.failing_checks = vec!["risks_acceptable".into()];
        unaccepted.ratio_to_whole_grid = None;
        unaccepted.cost_ratio_to_whole_grid = None;
        unaccepted.cost_ratio_to_reference = None;
        unaccepted.ablation.as_mut().unwrap().start = None;
        assert_eq!(unaccepted.contradiction(), None, "a row not accepted, consistently");
        type Edit = fn(&mut CellResult);
        let edits: Vec<(&str, Edit, &str)> = vec![
            ("max_risk", |r| r.max_risk = 5, "above `acceptable_level` 2, yet `accepted` is true"),
            ("failing_checks", |r| r.failing_checks = vec!["mhaa".into()], "holds `mhaa`, yet"),
            ("unacceptable", |r| r.unacceptable = 1, "is 1, yet `accepted` is true"),
            ("cost", |r| r.cost = -5.0, "is -5, below 0"),
            ("cost", |r| r.cost = f64::NAN, "not a finite number"),
            ("cost", |r| r.cost = f64::INFINITY, "not a finite number"),
            ("reward", |r| r.reward = f64::NEG_INFINITY, "not a finite number"),
            ("floor_lost", |r| r.floor_lost = 1.5, "a share above 1"),
            ("whole_grid_zone.cost", |r| r.whole_grid_zone.cost = -0.1, "below 0"),
            ("reference.floor_lost", |r| r.reference.as_mut().unwrap().figures.floor_lost = -1.0, "below 0"),
            ("ablation.raw_cost", |r| r.ablation.as_mut().unwrap().raw_cost = Some(-0.5), "is -0.5, below 0"),
            ("ablation.raw_cost", |r| r.ablation.as_mut().unwrap().raw_accepted = false, "`raw_accepted` is false"),
            ("ablation.start", |r| r.ablation.as_mut().unwrap().start = Some("x".into()), ""),
            ("acceptable_level", |r| r.acceptable_level = 6, "from 0 to 5"),
            ("ratio_to_whole_grid", |r| r.whole_grid_zone.accepted = false, "not both accepted"),
            ("cost_ratio_to_reference", |r| r.reference.as_mut().unwrap().figures.accepted = false, "reference"),
            ("reference.accepted", |r| r.reference.as_mut().unwrap().not_accepted_because = Some("x".into()), ""),
        ];
        for (key, edit, why) in edits {
            // The edits that hold of an accepted row are made to the accepted one;
            // the `start` edit needs a row that is not accepted.
            let mut r = if key == "ablation.start" { unaccepted.clone() } else { accepted_row() };
            edit(&mut r);
            let (got, message) = r.contradiction().unwrap_or_else(|| panic!("{key}: no contradiction"));
            assert_eq!(got, key, "{message}");
            assert!(message.contains(why), "{key}: {message}");
        }
        // Not accepted: the levels and the failing risk check must agree.
        let mut r = unaccepted.clone();
        r.unacceptable = 0;
        assert_eq!(r.contradiction().map(|c| c.0).as_deref(), Some("unacceptable"));
        let mut r = unaccepted;
        r.failing_checks = vec!["mhaa".into()];
        assert_eq!(r.contradiction().map(|c| c.0).as_deref(), Some("failing_checks"));
    }

    #[test]
    fn measures_files_in_the_folder_are_not_cells() {
        for name in ["measures.yaml", "measures-v2.yml", "reference.measures.yaml", "x.measures.yml"] {
            assert!(is_measures_file(name), "{name}");
        }
        for name in ["cell.yaml", "workspace.yaml", "measured-cell.yaml", "cell.measuresx.yaml"] {
            assert!(!is_measures_file(name), "{name}");
        }
    }
}
