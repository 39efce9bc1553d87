//! Proposers and the flow they share. A proposer — the trained policy's rollouts
//! ([`policy`]) or the cross-entropy search ([`cem`]) — ranks the candidates it found
//! at the policy resolution ([`candidate`]: successes by the user's cost). Then, for
//! every proposer alike:
//!
//! 1. the best candidates the cell's own resolution accepts, and the whole-grid zone
//!    when it is accepted, are the starting points;
//! 2. [`polish`] lowers each one's cost by local moves, first at the policy resolution
//!    and then at the cell's own, each move kept only when the set stays accepted
//!    there and at twice the frames;
//! 3. the cheapest result must pass the refined check (`riskrl_core::refine`: twice the
//!    frames, half the grid cell, twice the surface points, each alone and all
//!    together) to be reported accepted; when it does not, polish's path is walked
//!    back to the last set that does;
//! 4. the proposal is reported before and after like `verify` reports it, with its
//!    cost beside the whole-grid zone's and the engineer's file's, the reason for each
//!    measure, and up to N alternatives on the cost frontier.
//!
//! The measures are judged in the measures file's form (world coordinates rounded to
//! 1 mm, windows to 1 ms), so the file written with `--out` is exactly what was
//! verified.

pub mod candidate;
pub mod cem;
mod judges;
pub mod policy;
pub mod polish;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde::Serialize;

use crate::env::{Action, EnvConfig, EnvSpec};
use crate::onnx::contract::cell_digest;
use crate::onnx::runtime::Policy;
use crate::onnx::training_set::CellTraits;
use candidate::{Candidate, cheaper_first};
use cem::{CemConfig, SearchStats};
use judges::{CellJudge, PolicyJudge};
use policy::{RolloutStats, rollouts};
use polish::{Bounds, PolishStats, polish};
use riskrl_core::cell::{Cell, CostOverrides, CostWeights};
use riskrl_core::check::Check;
use riskrl_core::cost::Cost;
use riskrl_core::error::{Error, InputError};
use riskrl_core::loaded::AssessedCell;
use riskrl_core::measures::{Applied, DetectionBarrier, Measure, MeasureEntry, PhysicalBarrier, TcpZone};
use riskrl_core::measures::{ZONE_MAX_HEIGHT_M, load_measures};
use riskrl_core::reasons::{MeasureReason, reasons};
use riskrl_core::refine::{RefinedCheck, Refiner};
use riskrl_core::report::{HazardEntry, Report, Summary};

/// Which proposer, and its settings.
#[derive(Debug, Clone)]
pub enum Proposer {
    /// The cross-entropy method over action sequences, without a model.
    Search(CemConfig),
    /// A trained policy file (ONNX).
    Policy(PolicyConfig),
}

/// Settings of the policy proposer.
#[derive(Debug, Clone)]
pub struct PolicyConfig {
    pub model: PathBuf,
    /// Sampled rollouts beside the deterministic one.
    pub samples: usize,
    /// Seed of the sampled rollouts.
    pub seed: u64,
}

/// How to propose.
#[derive(Debug, Clone)]
pub struct ProposeOptions {
    pub proposer: Proposer,
    /// Show a progress bar on stderr (only when stderr is a terminal).
    pub progress: bool,
    /// The whole proposal's time: the proposer, polish and every verification.
    /// Loading the cell comes on top, and so may the last refined check when polish
    /// used its share to the end.
    pub budget: Duration,
    /// Proposals to report on the cost frontier (1: the proposal alone).
    pub alternatives: usize,
    /// The engineer's own measures file, costed beside the proposal.
    pub against: Option<PathBuf>,
    /// Cost weights over the cell file's (`--cost`).
    pub cost: Option<CostOverrides>,
    /// Most sets each polish run judges: with a budget that does not run out first,
    /// the proposal is the same on every machine.
    pub polish_moves: usize,
    /// With a search: the policy whose rollouts the search starts from.
    pub warm_start: Option<PolicyConfig>,
}

impl ProposeOptions {
    /// `proposer` with the defaults of the command line: `budget`, one proposal, the
    /// engineer's file beside the cell, the cell's cost weights.
    pub fn new(proposer: Proposer, budget: Duration) -> ProposeOptions {
        ProposeOptions {
            proposer,
            progress: false,
            budget,
            alternatives: 1,
            against: None,
            cost: None,
            polish_moves: MAX_POLISH_EVALUATIONS,
            warm_start: None,
        }
    }

    /// The policy file the run reads: the proposer's, or the one a search starts from.
    pub fn policy(&self) -> Option<&PolicyConfig> {
        match (&self.proposer, &self.warm_start) {
            (Proposer::Policy(config), _) => Some(config),
            (Proposer::Search(_), warm) => warm.as_ref(),
        }
    }
}

/// Most alternatives `--alternatives` may ask for: each is a polish run of its own.
pub const MAX_ALTERNATIVES: usize = 4;

/// What the search did, for the report.
#[derive(Debug, Clone, Serialize)]
pub struct SearchInfo {
    pub method: &'static str,
    pub seed: u64,
    pub budget_s: f64,
    pub population: usize,
    /// The resolution the search ran at (the proposal is verified at the cell's own).
    pub policy_resolution: PolicyResolution,
    #[serde(flatten)]
    pub stats: SearchStats,
    /// Episode return of the proposed candidate at the policy resolution.
    pub reward: f64,
    /// The proposed candidate succeeded at the policy resolution.
    pub policy_success: bool,
    /// Candidates verified at the cell's own resolution, the proposed one included.
    pub verified: usize,
    /// The policy file whose rollouts the search started from (`--model` with
    /// `--search`), and the seconds those rollouts took before the search began.
    pub warm_start_model: Option<String>,
    pub warm_start_s: f64,
}

#[derive(Debug, Clone, Copy, Serialize)]
pub struct PolicyResolution {
    pub frames: usize,
    pub rows: usize,
    pub cols: usize,
    pub surface_points: usize,
}

impl From<EnvConfig> for PolicyResolution {
    fn from(c: EnvConfig) -> Self {
        PolicyResolution { frames: c.frames, rows: c.rows, cols: c.cols, surface_points: c.surface_points }
    }
}

/// The policy file that proposed, for the report (JSON `model`).
#[derive(Debug, Clone, Serialize)]
pub struct ModelInfo {
    pub path: String,
    /// SHA-256 of the policy file's bytes.
    pub sha256: String,
    /// The riskrl that wrote it.
    pub riskrl_version: String,
    /// Names of the cells it was trained on.
    pub trained_on: Vec<String>,
    pub training_steps: u64,
    pub training_seed: u64,
    /// The resolution the rollouts ran at (the proposal is verified at the cell's own).
    pub policy_resolution: PolicyResolution,
    /// This cell (its name and its file's digest) is one the policy was trained on.
    pub trained_on_this_cell: bool,
}

/// What the rollouts did (JSON `rollouts`).
#[derive(Debug, Clone, Serialize)]
pub struct RolloutInfo {
    /// Sampled rollouts beside the deterministic one.
    pub samples: usize,
    pub seed: u64,
    #[serde(flatten)]
    pub stats: RolloutStats,
    /// Episode return of the proposed candidate at the policy resolution.
    pub reward: f64,
    /// The proposed candidate succeeded at the policy resolution.
    pub policy_success: bool,
    /// Candidates verified at the cell's own resolution, the proposed one included.
    pub verified: usize,
    /// Seconds from the start until the proposal was accepted, if it was.
    pub first_accepted_s: Option<f64>,
}

/// What the proposer did.
#[derive(Debug, Clone)]
pub enum ProposerInfo {
    Search(SearchInfo),
    Policy {
        model: ModelInfo,
        rollouts: RolloutInfo,
        /// Said when the cell is not one the policy was trained on (also among the
        /// report's notes).
        warning: Option<String>,
    },
}

impl ProposerInfo {
    /// Episode return of the proposed candidate at the policy resolution.
    pub fn reward(&self) -> f64 {
        match self {
            ProposerInfo::Search(s) => s.reward,
            ProposerInfo::Policy { rollouts, .. } => rollouts.reward,
        }
    }

    /// Seconds from the start until the first accepted proposal.
    pub fn first_accepted_s(&self) -> Option<f64> {
        match self {
            ProposerInfo::Search(s) => s.stats.first_accepted_s,
            ProposerInfo::Policy { rollouts, .. } => rollouts.first_accepted_s,
        }
    }

    /// Complete action sequences tried: assessments of the search, rollouts of the policy.
    pub fn sequences(&self) -> u64 {
        match self {
            ProposerInfo::Search(s) => s.stats.assessments,
            ProposerInfo::Policy { rollouts, .. } => rollouts.stats.rollouts as u64,
        }
    }

    /// Records the verifications the shared flow made after the proposer, and when the
    /// first accepted proposal was at hand.
    fn set_outcome(&mut self, verified: usize, first_accepted_s: Option<f64>) {
        match self {
            ProposerInfo::Search(s) => s.verified += verified,
            ProposerInfo::Policy { rollouts, .. } => {
                rollouts.verified += verified;
                rollouts.first_accepted_s = first_accepted_s;
            }
        }
    }

    /// The search's figures, for the search proposer.
    pub fn search(&self) -> Option<&SearchInfo> {
        match self {
            ProposerInfo::Search(s) => Some(s),
            ProposerInfo::Policy { .. } => None,
        }
    }
}

/// A set of measures costed beside the proposal: what the user would do without riskrl.
#[derive(Debug, Clone, Serialize)]
pub struct Baseline {
    /// `whole_grid_zone` or `engineer`.
    pub name: &'static str,
    /// The measures file, for the engineer's.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
    /// `verify` accepts it at the cell's own resolution.
    pub accepted: bool,
    pub cost: Cost,
}

/// One polish run (JSON `polish`).
#[derive(Debug, Clone, Serialize)]
pub struct PolishRun {
    /// Where it started: `proposer`, `whole_grid_zone`, or an alternative's label.
    pub start: &'static str,
    /// At the policy resolution (absent when the start was not accepted there).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub policy_resolution: Option<PolishStats>,
    pub cell_resolution: PolishStats,
    /// What the run ended on after the refined check (the user's weights), when
    /// anything it passed through holds.
    pub result_cost: Option<f64>,
    /// Sets polish kept that the next check refused (the cell's own resolution after
    /// the policy's, the refined check after polish), walked back over.
    pub walked_back: usize,
    /// The result passes the refined check.
    pub refined_holds: bool,
}

/// An accepted proposal on the cost frontier (`--alternatives`).
#[derive(Debug, Clone, Serialize)]
pub struct Alternative {
    /// What it favours: `least cost` (the user's weights), `most floor`, `least cycle
    /// time`, `fewest measures`.
    pub favours: &'static str,
    /// The start its polish came from: `proposer`, `whole_grid_zone`, or (for the
    /// alternatives after the proposal) what it favours, polished from the proposal.
    pub start: &'static str,
    pub measures: Vec<Measure>,
    pub cost: Cost,
    /// Its refined check (it holds: nothing else is an alternative).
    #[serde(skip)]
    pub refined: RefinedCheck,
}

/// The proposer's own answer before polish (JSON `raw`): the best of its candidates
/// that the cell's own resolution accepts, else the best it had, not accepted. It
/// shows what the proposer contributes beside polish (the ablation of `eval`).
#[derive(Debug, Clone, Serialize)]
pub struct RawProposal {
    pub accepted: bool,
    /// Its cost when accepted.
    pub cost: Option<Cost>,
    pub measures: usize,
    /// How far the policy's deterministic answer was grown before the cell's own
    /// resolution accepted it (`polish::grown`: units of 50 mm a side and 2 % of the
    /// cycle at each end of a window; 0 when it was accepted as it came).
    pub growth: f64,
}

/// A proposal verified at the cell's own resolution and at finer sampling.
pub struct Proposal {
    pub assessed: AssessedCell,
    /// The measures in file form, as verified.
    pub measures: Vec<Measure>,
    pub applied: Applied,
    pub report: Report,
    pub proposer: ProposerInfo,
    /// The proposer's answer before polish.
    pub raw: RawProposal,
    /// The refined check of the proposal (absent when nothing was accepted to check).
    pub refined: Option<RefinedCheck>,
    /// The cell at finer sampling, kept for checking other sets of measures the same
    /// way (`eval`'s planted reference) without building it again.
    pub refiner: Refiner,
    /// The whole-grid zone and, when given, the engineer's file.
    pub baselines: Vec<Baseline>,
    pub polish: Vec<PolishRun>,
    /// Why each measure is there.
    pub reasons: Vec<MeasureReason>,
    /// The proposal first, then the other accepted sets on the cost frontier.
    pub alternatives: Vec<Alternative>,
    pub timings: Timings,
    /// Whole wall time: loading, proposer, polish and verification, s.
    pub wall_s: f64,
}

/// Where a proposal's time went, s (JSON `timings`).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Timings {
    /// Reading the cell and the policy, and assessing the cell without measures.
    pub load_s: f64,
    /// Building the cell at finer sampling for the refined checks.
    pub refined_cells_s: f64,
    /// The policy's rollouts or the search.
    pub proposer_s: f64,
    /// The starts, polish and its refined checks.
    pub polish_s: f64,
    /// The final report, the reasons and the baselines.
    pub report_s: f64,
}

/// The JSON document of `propose`: `search` for the search proposer; `model`,
/// `rollouts` and `inference_ms` for the policy.
#[derive(Serialize)]
pub struct ProposalJson<'a> {
    pub cell: &'a str,
    pub accepted: bool,
    pub before: &'a Summary,
    pub after: &'a Summary,
    /// Residual hazards with the measures.
    pub hazards: &'a [HazardEntry],
    pub measures: &'a [MeasureEntry],
    pub checks: &'a [Check],
    /// What the proposal costs (`riskrl_core::cost`).
    pub cost: Option<&'a Cost>,
    /// The same cost of the whole-grid zone and of the engineer's file.
    pub baselines: &'a [Baseline],
    /// The refined check (twice the frames, half the grid cell, twice the surface points).
    pub refined: Option<&'a RefinedCheck>,
    /// Why each measure is there.
    pub reasons: &'a [MeasureReason],
    pub polish: &'a [PolishRun],
    /// The proposer's answer before polish.
    pub raw: &'a RawProposal,
    /// The proposal first, then the other accepted sets on the cost frontier.
    pub alternatives: &'a [Alternative],
    pub timings: &'a Timings,
    /// Sentences the reader needs (as in `assess`), the proposer's warnings included.
    pub notes: &'a [String],
    #[serde(skip_serializing_if = "Option::is_none")]
    pub search: Option<&'a SearchInfo>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model: Option<&'a ModelInfo>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rollouts: Option<&'a RolloutInfo>,
    /// Time spent in the policy, ms.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub inference_ms: Option<f64>,
    pub wall_s: f64,
}

impl Proposal {
    /// Accepted at the cell's own resolution and by the refined check.
    pub fn accepted(&self) -> bool {
        self.report.summary.accepted && self.refined.as_ref().is_some_and(|r| r.holds)
    }

    /// The cost of the baseline named `name`, when it is accepted.
    pub fn accepted_baseline(&self, name: &str) -> Option<&Cost> {
        self.baselines.iter().find(|b| b.name == name && b.accepted).map(|b| &b.cost)
    }

    /// The summary without measures.
    pub fn before(&self) -> &Summary {
        self.report.before.as_ref().expect("a report with measures has a before summary")
    }

    pub fn json(&self) -> ProposalJson<'_> {
        let (model, rollouts) = match &self.proposer {
            ProposerInfo::Search(_) => (None, None),
            ProposerInfo::Policy { model, rollouts, .. } => (Some(model), Some(rollouts)),
        };
        ProposalJson {
            cell: &self.report.cell,
            accepted: self.accepted(),
            before: self.before(),
            after: &self.report.summary,
            hazards: &self.report.hazards,
            measures: &self.report.measures,
            checks: &self.report.checks,
            cost: self.report.cost.as_ref(),
            baselines: &self.baselines,
            refined: self.refined.as_ref(),
            reasons: &self.reasons,
            polish: &self.polish,
            raw: &self.raw,
            alternatives: &self.alternatives,
            timings: &self.timings,
            notes: &self.report.notes,
            search: self.proposer.search(),
            model,
            rollouts,
            inference_ms: rollouts.map(|r| r.stats.inference_ms),
            wall_s: self.wall_s,
        }
    }

    /// Who proposed, for the measures file's header.
    pub fn proposer_name(&self) -> String {
        match &self.proposer {
            ProposerInfo::Search(_) => "search".into(),
            ProposerInfo::Policy { model, .. } => format!("policy {}", model.path),
        }
    }

    /// The proposal's cost beside the alternatives and the baselines, a row each.
    pub fn cost_rows(&self) -> (Vec<&'static str>, Vec<Vec<String>>) {
        let header = vec!["measures set", "accepted", "cycle time", "floor lost", "measures", "zones m³·s", "cost"];
        let row = |name: String, accepted: &str, c: &Cost| {
            vec![
                name,
                accepted.to_string(),
                format!("{} %", riskrl_core::text::signed(c.cycle_time_increase * 100.0, 1)),
                format!("{} %", riskrl_core::text::fixed(c.floor_lost * 100.0, 1)),
                c.measures.to_string(),
                riskrl_core::text::fixed(c.zone_volume_time_m3s, 2),
                riskrl_core::text::fixed(c.total, 3),
            ]
        };
        let mut rows = Vec::new();
        if let Some(c) = &self.report.cost {
            rows.push(row("proposal".into(), if self.accepted() { "yes" } else { "NO" }, c));
        }
        for a in self.alternatives.iter().skip(1) {
            rows.push(row(format!("alternative: {}", a.favours), "yes", &a.cost));
        }
        for b in &self.baselines {
            let name = match (b.name, &b.file) {
                ("engineer", Some(f)) => format!("engineer's file {f}"),
                _ => "one zone over the whole grid".to_string(),
            };
            rows.push(row(name, if b.accepted { "yes" } else { "NO" }, &b.cost));
        }
        (header, rows)
    }

    /// The cost rows as a table for the terminal.
    pub fn cost_table(&self) -> String {
        let (header, rows) = self.cost_rows();
        let mut t = comfy_table::Table::new();
        t.load_style(comfy_table::presets::UTF8_FULL_CONDENSED).set_header(header);
        for r in rows {
            t.add_row(r);
        }
        format!("{t}\n")
    }

    /// The cost rows as a Markdown table.
    pub fn cost_markdown(&self) -> String {
        let (header, rows) = self.cost_rows();
        let mut md = format!("| {} |\n|{}|\n", header.join(" | "), vec!["---"; header.len()].join("|"));
        for r in rows {
            md.push_str(&format!("| {} |\n", r.join(" | ")));
        }
        md
    }

    /// Each alternative after the proposal with its measures, as measures-file lines.
    pub fn alternative_lines(&self) -> Vec<String> {
        let mut lines = Vec::new();
        for a in self.alternatives.iter().skip(1) {
            lines.push(format!("Alternative, {}: {}", a.favours, a.cost.describe()));
            lines.extend(a.measures.iter().map(|m| format!("  - {}", measure_line(m))));
        }
        lines
    }

    /// What polish and the refined check did, a line each.
    pub fn polish_lines(&self) -> Vec<String> {
        let mut lines: Vec<String> = self
            .polish
            .iter()
            .map(|p| {
                let coarse = p.policy_resolution.map_or(String::new(), |s| {
                    format!(
                        "at the policy resolution {} of {} moves kept ({:.1} s), ",
                        s.kept, s.evaluations, s.wall_s
                    )
                });
                let from = if FAVOURS.contains(&p.start) {
                    format!("for the alternative favouring {} (from the proposal)", p.start)
                } else {
                    format!("from the {}", start_name(p.start))
                };
                format!(
                    "Polish {from}: {}at the cell's own {} of {} moves kept ({:.1} s{}); {} walked back; refined check {}.",
                    coarse,
                    p.cell_resolution.kept,
                    p.cell_resolution.evaluations,
                    p.cell_resolution.wall_s,
                    if p.cell_resolution.cut_short { ", cut short by the budget or --polish-moves" } else { "" },
                    riskrl_core::text::count(p.walked_back, "set", "sets"),
                    if p.refined_holds { "holds" } else { "FAILS even at the start" },
                )
            })
            .collect();
        let raw = match &self.raw.cost {
            Some(c) if self.raw.accepted && self.raw.growth > 0.0 => format!(
                "accepted at the cell's own resolution once its zones were grown by {} mm a side (their windows by \
                 {} % of the cycle at each end), at a cost of {}",
                riskrl_core::text::number(self.raw.growth * polish::GROW_M * 1e3),
                riskrl_core::text::number(self.raw.growth * polish::GROW_CYCLE_SHARE * 1e2),
                riskrl_core::text::fixed(c.total, 3)
            ),
            Some(c) if self.raw.accepted => {
                format!("accepted at the cell's own resolution at a cost of {}", riskrl_core::text::fixed(c.total, 3))
            }
            _ => "not accepted at the cell's own resolution".to_string(),
        };
        lines.push(format!(
            "The proposer's own answer before polish ({}): {raw}.",
            riskrl_core::text::count(self.raw.measures, "measure", "measures")
        ));
        if let Some(a) = self.alternatives.first() {
            lines.push(format!("The proposal is polished from the {}.", start_name(a.start)));
        }
        if let Some(r) = &self.refined {
            lines.extend(r.lines());
        }
        lines
    }

    /// What the proposer did and what came of it, in a few lines for the table and
    /// Markdown views.
    pub fn proposer_lines(&self) -> Vec<String> {
        let g = &self.assessed.scene.grid;
        let resolution = |verb: &str, r: &PolicyResolution| {
            format!(
                "{verb} at {} × {} cells, {} frames, {} surface points; verified at the cell's own {} × {} cells, {} frames.",
                r.cols,
                r.rows,
                r.frames,
                r.surface_points,
                g.nx,
                g.ny,
                self.assessed.scene.frames()
            )
        };
        let none_accepted = |verified: usize, reward: f64| {
            format!(
                "NO proposal was accepted at the cell's own resolution ({} verified): the best by reward \
                 (return {reward:.3}) is shown with what still fails.",
                riskrl_core::text::count(verified, "candidate", "candidates"),
            )
        };
        match &self.proposer {
            ProposerInfo::Search(s) => {
                let mut lines = vec![format!(
                    "Search: cross-entropy method, seed {}, {} complete action sequences in {:.1} s ({:.0}/s), {}, {}, stopped: {}.",
                    s.seed,
                    s.stats.assessments,
                    s.stats.wall_s,
                    s.stats.assessments_per_s,
                    riskrl_core::text::count(s.stats.iterations, "iteration", "iterations"),
                    riskrl_core::text::count(s.stats.restarts, "restart", "restarts"),
                    match s.stats.stopped {
                        cem::StopReason::Budget => "budget spent",
                        cem::StopReason::Iterations => "iteration limit",
                    }
                )];
                lines.push(resolution("Searched", &s.policy_resolution));
                lines.push(match s.stats.first_accepted_s {
                    Some(t) => format!("First accepted proposal after {t:.2} s of search."),
                    None => none_accepted(s.verified, s.reward),
                });
                lines
            }
            ProposerInfo::Policy { model, rollouts: r, .. } => {
                let trained_on = if model.trained_on.is_empty() {
                    "no recorded cell".to_string()
                } else {
                    model.trained_on.iter().map(|n| riskrl_core::text::quote(n)).collect::<Vec<_>>().join(", ")
                };
                let mut lines = vec![format!(
                    "Proposer: policy {} (trained on {}, {}, seed {}), {} rollouts (seed {}), inference {:.1} ms ({:.2} ms per step over {}).",
                    model.path,
                    trained_on,
                    riskrl_core::text::count(model.training_steps as usize, "step", "steps"),
                    model.training_seed,
                    r.stats.rollouts,
                    r.seed,
                    r.stats.inference_ms,
                    r.stats.ms_per_step,
                    riskrl_core::text::count(r.stats.steps, "step", "steps"),
                )];
                lines.push(resolution("Rolled out", &model.policy_resolution));
                lines.push(match r.first_accepted_s {
                    Some(_) => format!(
                        "Accepted at the cell's own resolution ({} verified, return {:.3}).",
                        riskrl_core::text::count(r.verified, "candidate", "candidates"),
                        r.reward
                    ),
                    None => none_accepted(r.verified, r.reward),
                });
                lines
            }
        }
    }
}

/// A polish start as a reader names it: the proposer's answer or the whole-grid zone.
fn start_name(start: &str) -> String {
    match start {
        "proposer" => "proposer's answer".into(),
        favours if FAVOURS.contains(&favours) => format!("best set, polished again favouring {favours}"),
        other => other.replace('_', " "),
    }
}

/// Coordinates of written measures are rounded to 1 mm (steps per metre): far below
/// what anyone builds to, and it keeps the file readable.
const FILE_LENGTH_STEPS_PER_M: f64 = 1e3;
/// Times of written windows are rounded to 1 ms (steps per second).
const FILE_TIME_STEPS_PER_S: f64 = 1e3;

/// `x` rounded to a whole number of 1/`steps`: dividing the whole number (rather than
/// multiplying by the step) gives the double nearest to the decimal, which prints
/// as that short decimal and reads back as the same value.
fn round_to(x: f64, steps: f64) -> f64 {
    // Adding 0.0 turns a negative zero into zero.
    (x * steps).round() / steps + 0.0
}

/// The measures as they will be written: rounded, and clamped into the cell's grid,
/// cycle and zone height (the policy grid may reach past a cell that is not square).
/// The result is what gets verified, so clamping can never pass a measure unchecked.
pub fn file_form(measures: &[Measure], cell: &Cell) -> Vec<Measure> {
    let r = cell.grid.rect();
    let (t0, t1) = (cell.waypoints.times_s[0], cell.waypoints.times_s[cell.waypoints.times_s.len() - 1]);
    let floor = |p: &[f64; 2]| {
        [
            round_to(p[0], FILE_LENGTH_STEPS_PER_M).clamp(r.min[0], r.max[0]),
            round_to(p[1], FILE_LENGTH_STEPS_PER_M).clamp(r.min[1], r.max[1]),
        ]
    };
    let window = |w: [f64; 2]| {
        [round_to(w[0], FILE_TIME_STEPS_PER_S).clamp(t0, t1), round_to(w[1], FILE_TIME_STEPS_PER_S).clamp(t0, t1)]
    };
    let space = |p: [f64; 3]| {
        let [x, y] = floor(&[p[0], p[1]]);
        [x, y, round_to(p[2], FILE_LENGTH_STEPS_PER_M).clamp(0.0, ZONE_MAX_HEIGHT_M)]
    };
    measures
        .iter()
        .map(|m| match m {
            Measure::PhysicalBarrier(b) => {
                Measure::PhysicalBarrier(PhysicalBarrier { points: b.points.iter().map(floor).collect() })
            }
            Measure::DetectionBarrier(b) => Measure::DetectionBarrier(DetectionBarrier {
                points: b.points.iter().map(floor).collect(),
                active_s: window(b.active_s),
            }),
            Measure::TcpZone(z) => Measure::TcpZone(TcpZone {
                min_m: space(z.min_m),
                max_m: space(z.max_m),
                active_s: z.active_s.map(window),
                speed_limit_mps: None,
            }),
        })
        .collect()
}

/// Share of the budget the search gets; polish and the verifications get the rest.
const SEARCH_SHARE: f64 = 0.5;
/// Successes at the policy resolution tried as starting points, best first.
const STARTS_TRIED: usize = 8;
/// Growths tried on the policy's deterministic answer when the cell's own resolution
/// refuses it (`polish::grown`), smallest first.
const GROWTH: [f64; 4] = [1.0, 2.0, 4.0, 8.0];
/// Sets polish judges at most per run, unless told otherwise: a bound beside the clock.
pub const MAX_POLISH_EVALUATIONS: usize = 5_000;

/// Proposes measures for the cell at `path` with the proposer of `options`.
///
/// # Errors
/// A cell, policy or measures file that cannot be used, a refined sampling over the
/// cell's budget (exit 2), ONNX Runtime missing (exit 3).
pub fn propose(path: &Path, options: &ProposeOptions) -> Result<Proposal, Error> {
    let start = Instant::now();
    let deadline = start + options.budget;
    // The policy file first: a wrong one is named before the cell is assessed.
    let policy = options.policy().map(|config| Policy::load(&config.model)).transpose()?;
    let assessed = AssessedCell::load_with_cost(path, options.cost.as_ref())?;
    // A file the user names must be right; one found beside the cell is costed when
    // it can be read, and said otherwise.
    let mut notes = Vec::new();
    let engineer = match &options.against {
        Some(file) => Some((file.clone(), load_measures(file, &assessed.cell)?)),
        None => match engineer_file_beside(path) {
            Some(file) => match load_measures(&file, &assessed.cell) {
                Ok(list) => Some((file, list)),
                Err(e) => {
                    notes.push(format!("The measures file beside the cell was not costed: {e}"));
                    None
                }
            },
            None => None,
        },
    };
    let loaded_s = start.elapsed().as_secs_f64();
    let refiner = Refiner::new(&assessed.cell, &assessed.scene.robot)?;
    let refined_cells_s = start.elapsed().as_secs_f64();
    let mut judge = CellJudge::new(&assessed, refiner.frames(), assessed.cell.file.cost);
    let Proposed { spec, ranked, deterministic, info: mut proposer } = match (policy, &options.proposer) {
        (Some(policy), Proposer::Policy(config)) => roll_out(&assessed, policy, config, path)?,
        (policy, Proposer::Search(config)) => {
            let mut config = config.clone();
            config.budget = options.budget.mul_f64(SEARCH_SHARE);
            let mut warm = match (policy, &options.warm_start) {
                (Some(policy), Some(warm)) => Some(warm_start(&assessed, policy, warm)?),
                _ => None,
            };
            if let Some(w) = &mut warm {
                config.warm_start = std::mem::take(&mut w.sequences);
                config.budget = config.budget.saturating_sub(Duration::from_secs_f64(w.wall_s));
            }
            let mut proposed = search(&assessed, &mut judge, &config, options.progress)?;
            if let (ProposerInfo::Search(info), Some(w)) = (&mut proposed.info, warm) {
                info.warm_start_model = Some(w.model);
                info.warm_start_s = w.wall_s;
            }
            proposed
        }
        (None, Proposer::Policy(_)) => unreachable!("the policy was loaded above"),
    };
    let mut finisher = Finisher {
        assessed: &assessed,
        refiner: &refiner,
        judge,
        policy_judge: PolicyJudge::new(
            &assessed.cell,
            spec.clone(),
            EnvSpec::with_robot(
                &assessed.cell,
                EnvConfig { frames: spec.config.frames * 2, ..spec.config },
                assessed.scene.robot.clone(),
            )?,
            assessed.cell.file.cost,
        ),
        bounds: Bounds {
            floor: assessed.cell.grid.rect(),
            cycle_s: [assessed.scene.path.start_s(), assessed.scene.path.start_s() + assessed.scene.path.duration_s()],
            max_zones: assessed.cell.max_zones(),
            length_step_m: assessed.cell.controller.position_tolerance_m,
        },
        deadline,
        polish_moves: options.polish_moves,
        verified: 0,
        runs: Vec::new(),
    };
    let proposed_s = start.elapsed().as_secs_f64();
    let whole = finisher.whole_grid_zone();
    let (starts, raw) = finisher.starts(deterministic.as_ref(), &ranked, &whole);
    let wanted = options.alternatives.clamp(1, MAX_ALTERNATIVES);
    // Only what a fresh `verify` of the written file accepts (its zones' limits included).
    let results: Vec<Alternative> = finisher
        .polish_all(&starts, wanted)
        .into_iter()
        .filter(|a| {
            assessed
                .fresh_verify_accepts(&riskrl_core::measures::with_limits(&a.measures, &assessed.verify(&a.measures).0))
        })
        .collect();
    let results = frontier(results, wanted);
    let polished_s = start.elapsed().as_secs_f64();
    let verified = finisher.verified;
    let runs = std::mem::take(&mut finisher.runs);
    let chosen = results.first().map(|a| a.measures.clone());
    let accepted_somewhere = chosen.is_some();
    proposer.set_outcome(verified, accepted_somewhere.then(|| start.elapsed().as_secs_f64()));
    // Nothing accepted: the best-ranked candidate is reported with what still fails,
    // without a measure that rounding made invalid, so that the report is of exactly
    // the file `verify` will read.
    let measures = chosen.unwrap_or_else(|| {
        let mut m = ranked.first().map(|(c, _)| file_form(&c.measures, &assessed.cell)).unwrap_or_default();
        m.retain(|m| riskrl_core::measures::validate_measure(m, &assessed.cell).is_ok());
        m
    });
    let (applied, mut report) = assessed.verify(&measures);
    // The files say the limits they were judged with.
    let measures = riskrl_core::measures::with_limits(&measures, &applied);
    let mut results = results;
    for (k, a) in results.iter_mut().enumerate() {
        a.measures = if k == 0 {
            measures.clone()
        } else {
            riskrl_core::measures::with_limits(&a.measures, &assessed.verify(&a.measures).0)
        };
    }
    let refined = results.first().map(|a| a.refined.clone());
    let reasons = reasons(&assessed.cell, &assessed.scene, &assessed.model, &assessed.before, &measures, &report);
    let mut baselines = vec![whole.baseline];
    if let Some((file, list)) = &engineer {
        let (_, r) = assessed.verify(list);
        let cost = r.cost.unwrap_or_else(|| Cost::new(&assessed.cell.file.cost, 0.0, 0.0, 0, 0.0));
        baselines.push(Baseline {
            name: "engineer",
            file: Some(riskrl_core::text::shown_path(file)),
            accepted: r.summary.accepted,
            cost,
        });
    }
    if let ProposerInfo::Policy { warning: Some(w), .. } = &proposer {
        report.notes.push(w.clone());
    }
    report.notes.extend(notes);
    Ok(Proposal {
        assessed,
        measures,
        applied,
        report,
        proposer,
        raw,
        refined,
        refiner,
        baselines,
        polish: runs,
        reasons,
        alternatives: results,
        timings: Timings {
            load_s: loaded_s,
            refined_cells_s: refined_cells_s - loaded_s,
            proposer_s: proposed_s - refined_cells_s,
            polish_s: polished_s - proposed_s,
            report_s: start.elapsed().as_secs_f64() - polished_s,
        },
        wall_s: start.elapsed().as_secs_f64(),
    })
}

/// What a proposer hands the shared flow: its environment at the policy resolution,
/// its candidates best first (each with the verdict at the cell's own resolution when
/// the proposer asked for one), and what it did.
struct Proposed {
    spec: Arc<EnvSpec>,
    ranked: Vec<(Candidate, Option<bool>)>,
    /// The policy's deterministic rollout (argmax type, mean parameters): what it
    /// learnt to propose, whether or not the policy resolution calls it a success.
    deterministic: Option<Candidate>,
    info: ProposerInfo,
}

/// The search's ranked candidates: CEM at the policy resolution, each new success
/// cheaper than the cheapest accepted verified by `judge` as it goes.
fn search(
    assessed: &AssessedCell,
    judge: &mut CellJudge,
    config: &CemConfig,
    progress: bool,
) -> Result<Proposed, Error> {
    let spec = Arc::new(EnvSpec::new(&assessed.cell, config.env)?);
    let bar = progress_bar(progress, config.budget, &assessed.cell.file.name);
    let mut verified = 0usize;
    let mut verify = |m: &[Measure]| {
        verified += 1;
        judge.accepted_report(&file_form(m, &assessed.cell)).is_some()
    };
    let outcome = cem::search(spec.clone(), config, &mut verify, &bar);
    bar.finish_and_clear();
    let best = outcome.archive.first().map(|(c, _)| c);
    let info = SearchInfo {
        method: "cem",
        seed: config.seed,
        budget_s: config.budget.as_secs_f64(),
        population: config.population,
        policy_resolution: config.env.into(),
        stats: outcome.stats,
        reward: best.map(|c| c.episode_return).unwrap_or(0.0),
        policy_success: best.is_some_and(|c| c.success),
        verified,
        warm_start_model: None,
        warm_start_s: 0.0,
    };
    Ok(Proposed { spec, ranked: outcome.archive, deterministic: None, info: ProposerInfo::Search(info) })
}

/// The cell's environment at the policy's resolution; a cell whose observations the
/// network cannot read is refused, naming the policy file.
pub fn policy_env(policy: &Policy, cell: &Cell) -> Result<Arc<EnvSpec>, Error> {
    let mut spec = EnvSpec::new(cell, policy.metadata.env)?;
    // The observations the network was trained on, of whichever version.
    spec.observation = policy.metadata.observation;
    let spec = Arc::new(spec);
    match policy.metadata.misfit(&spec) {
        Some(why) => Err(Error::Input(InputError::new(
            &policy.path,
            "metadata",
            format!("{why}; it cannot read the cell {}", riskrl_core::text::shown_path(&cell.path)),
        ))),
        None => Ok(spec),
    }
}

/// A policy's rollouts as the search's starting point.
struct WarmStart {
    model: String,
    sequences: Vec<Vec<Action>>,
    wall_s: f64,
}

fn warm_start(assessed: &AssessedCell, mut policy: Policy, config: &PolicyConfig) -> Result<WarmStart, Error> {
    let started = Instant::now();
    let spec = policy_env(&policy, &assessed.cell)?;
    let (candidates, _) = rollouts(&mut policy, &spec, config.samples, config.seed)?;
    Ok(WarmStart {
        model: riskrl_core::text::shown_path(&config.model),
        sequences: candidates.into_iter().map(|c| c.actions).collect(),
        wall_s: started.elapsed().as_secs_f64(),
    })
}

/// The policy's rollouts, ranked (the deterministic one ahead on a tie).
fn roll_out(
    assessed: &AssessedCell,
    mut policy: Policy,
    config: &PolicyConfig,
    path: &Path,
) -> Result<Proposed, Error> {
    let spec = policy_env(&policy, &assessed.cell)?;
    let digest = cell_digest(&assessed.cell).map_err(|e| InputError::new(path, "", e))?;
    let m = &policy.metadata;
    let trained = m.trained_on(&assessed.cell.file.name, &digest);
    let trained_on_this_cell = trained == Some(true);
    let model_shown = riskrl_core::text::shown_path(&config.model);
    let warning = (!trained_on_this_cell).then(|| {
        let which = match trained {
            Some(_) => {
                "was trained on another version of this cell (the SHA-256 of its cell file, URDF and trajectory differs)"
            }
            None => "was not trained on this cell",
        };
        // How far the cell lies from what the policy saw, where its file says.
        let traits = CellTraits::of(&assessed.cell, &assessed.scene.robot.name);
        let distance = m.training.set.as_ref().map_or(String::new(), |set| format!("; {}", set.describe(&traits)));
        format!(
            "the policy {model_shown} {which}{distance}: its proposal may not be accepted. Polish and verification \
             still run on this cell; to do better, train on it with `riskrl train {}`, or propose by search with \
             `--search cem`.",
            riskrl_core::text::shown_path(path)
        )
    });
    let (candidates, stats) = rollouts(&mut policy, &spec, config.samples, config.seed)?;
    // Rollout 0 is the deterministic one.
    let deterministic = candidates.first().cloned();
    let ranked: Vec<(Candidate, Option<bool>)> = candidate::rank(candidates).into_iter().map(|c| (c, None)).collect();
    let best = ranked.first().map(|(c, _)| c);
    let m = &policy.metadata;
    let model = ModelInfo {
        path: model_shown,
        sha256: policy.sha256.clone(),
        riskrl_version: m.riskrl_version.clone(),
        trained_on: m.training.cells.iter().map(|c| c.name.clone()).collect(),
        training_steps: m.training.steps,
        training_seed: m.training.seed,
        policy_resolution: m.env.into(),
        trained_on_this_cell,
    };
    let rollouts = RolloutInfo {
        samples: config.samples,
        seed: config.seed,
        stats,
        reward: best.map(|c| c.episode_return).unwrap_or(0.0),
        policy_success: best.is_some_and(|c| c.success),
        verified: 0,
        first_accepted_s: None,
    };
    Ok(Proposed { spec, ranked, deterministic, info: ProposerInfo::Policy { model, rollouts, warning } })
}

/// The engineer's file when `--against` names none: `measures.yaml` beside a cell
/// file named `cell.yaml` (a folder per workstation; in a folder of many cell files
/// one measures file could not be each one's).
pub fn engineer_file_beside(cell: &Path) -> Option<PathBuf> {
    beside_cell_yaml(cell, ENGINEER_FILE).filter(|f| f.is_file())
}

/// The path of the file `name` beside the cell file `cell` when that is a `cell.yaml`
/// (a folder per workstation), whether or not the file is there.
pub fn beside_cell_yaml(cell: &Path, name: &str) -> Option<PathBuf> {
    (cell.file_name()? == "cell.yaml").then(|| cell.parent().unwrap_or(Path::new(".")).join(name))
}

/// The name of the engineer's measures file beside a cell.
pub const ENGINEER_FILE: &str = "measures.yaml";

/// The whole-grid zone: one TCP zone over the grid up to the zone height, active all
/// cycle — the one-line answer every proposal is compared with.
pub fn whole_grid_zone(cell: &Cell) -> Vec<Measure> {
    let r = cell.grid.rect();
    file_form(
        &[Measure::TcpZone(TcpZone {
            min_m: [r.min[0], r.min[1], 0.0],
            max_m: [r.max[0], r.max[1], ZONE_MAX_HEIGHT_M],
            active_s: None,
            speed_limit_mps: None,
        })],
        cell,
    )
}

/// The whole-grid zone, costed, and whether it can start polish.
struct WholeGrid {
    measures: Vec<Measure>,
    /// Accepted at the cell's own resolution and at twice its frames.
    start: Option<Cost>,
    baseline: Baseline,
}

/// A starting point of polish: accepted at the cell's own resolution and at twice
/// its frames.
#[derive(Clone)]
struct Start {
    origin: &'static str,
    measures: Vec<Measure>,
    cost: Cost,
}

/// What the polish runs share: the cell, its judges and the clock.
struct Finisher<'a> {
    assessed: &'a AssessedCell,
    refiner: &'a Refiner,
    judge: CellJudge<'a>,
    policy_judge: PolicyJudge<'a>,
    bounds: Bounds,
    deadline: Instant,
    /// Most sets a polish run judges at each resolution.
    polish_moves: usize,
    /// Sets judged at the cell's own resolution outside polish (starts, walk-backs).
    verified: usize,
    runs: Vec<PolishRun>,
}

/// The alternatives' weights: each favours one part of the cost tenfold.
fn favouring(weights: &CostWeights, favours: &str) -> CostWeights {
    let mut w = *weights;
    match favours {
        "most floor" => w.floor *= 10.0,
        "least cycle time" => w.cycle_time *= 10.0,
        "fewest measures" => w.measure = (w.measure * 10.0).max(0.1),
        _ => {}
    }
    w
}

/// What each alternative favours, after the proposal (the user's weights).
const FAVOURS: [&str; MAX_ALTERNATIVES] = ["least cost", "most floor", "least cycle time", "fewest measures"];

impl Finisher<'_> {
    fn whole_grid_zone(&mut self) -> WholeGrid {
        let measures = whole_grid_zone(&self.assessed.cell);
        self.verified += 1;
        let (_, report) = self.assessed.verify(&measures);
        let cost = report.cost.unwrap_or_else(|| Cost::new(&self.assessed.cell.file.cost, 0.0, 0.0, 0, 0.0));
        let start = if report.summary.accepted { polish::Judge::judge(&mut self.judge, &measures) } else { None };
        WholeGrid {
            measures,
            start,
            baseline: Baseline { name: "whole_grid_zone", file: None, accepted: report.summary.accepted, cost },
        }
    }

    /// The proposer's raw answer, and the whole-grid zone when accepted, cheapest
    /// first. The raw answer is the cheaper of the policy's `deterministic` rollout and
    /// the best of `ranked`, each as the cell's own resolution accepts it. Candidates
    /// that failed at the policy resolution are tried too, the deterministic one
    /// first: the cell's own frames bound each interval more tightly than the
    /// policy's few, so a set near the least that holds (what an imitating policy
    /// proposes) often fails there and is accepted here.
    fn starts(
        &mut self,
        deterministic: Option<&Candidate>,
        ranked: &[(Candidate, Option<bool>)],
        whole: &WholeGrid,
    ) -> (Vec<Start>, RawProposal) {
        let mut out = Vec::new();
        let best = deterministic.or(ranked.first().map(|(c, _)| c)).map_or(0, |c| c.measures.len());
        let mut raw = RawProposal { accepted: false, cost: None, measures: best, growth: 0.0 };
        let mut tried: Vec<Vec<Measure>> = Vec::new();
        let mut found: Option<(Vec<Measure>, Cost)> = None;
        let mut raw_growth = 0.0;
        let first = deterministic.map(|c| (c, None));
        for (k, (c, verdict)) in
            first.into_iter().chain(ranked.iter().take(STARTS_TRIED).map(|(c, v)| (c, *v))).enumerate()
        {
            if verdict == Some(false) || Instant::now() >= self.deadline {
                continue;
            }
            let measures = file_form(&c.measures, &self.assessed.cell);
            if tried.contains(&measures) {
                continue;
            }
            self.verified += 1;
            let mut cost = polish::Judge::judge(&mut self.judge, &measures);
            tried.push(measures.clone());
            let mut measures = measures;
            // The deterministic answer, refused, is grown until it holds.
            if k == 0 && deterministic.is_some() && cost.is_none() {
                for growth in GROWTH {
                    if Instant::now() >= self.deadline {
                        break;
                    }
                    // In file form, as every set judged: what is accepted is what is written.
                    let bigger = polish::Judge::normalize(&self.judge, polish::grown(&measures, growth, &self.bounds));
                    self.verified += 1;
                    if let Some(c) = polish::Judge::judge(&mut self.judge, &bigger) {
                        (measures, cost) = (bigger, Some(c));
                        raw_growth = growth;
                        break;
                    }
                }
            }
            if let Some(cost) = cost {
                if found.as_ref().is_none_or(|(_, f)| cheaper_first(&cost, f).is_lt()) {
                    found = Some((measures, cost));
                }
                // The deterministic answer and the best of the rest: no more.
                if k > 0 || deterministic.is_none() {
                    break;
                }
            }
        }
        if let Some((measures, cost)) = found {
            raw = RawProposal { accepted: true, cost: Some(cost), measures: measures.len(), growth: raw_growth };
            out.push(Start { origin: "proposer", measures, cost });
        }
        if let Some(cost) = whole.start
            && !out.iter().any(|s| s.measures == whole.measures)
        {
            out.push(Start { origin: "whole_grid_zone", measures: whole.measures.clone(), cost });
        }
        out.sort_by(|a, b| cheaper_first(&a.cost, &b.cost));
        (out, raw)
    }

    /// Polishes every start, then the best for each alternative's weights; returns
    /// the accepted results that pass the refined check, cheapest (by the user's
    /// weights) first, for the caller's frontier of at most `wanted`.
    fn polish_all(&mut self, starts: &[Start], wanted: usize) -> Vec<Alternative> {
        let weights = self.assessed.cell.file.cost;
        let mut results: Vec<Alternative> = Vec::new();
        let runs = starts.len() + wanted - 1;
        for (k, start) in starts.iter().enumerate() {
            let share = self.share(runs - k);
            if let Some((measures, cost, refined)) = self.polish_one(start, &weights, start.origin, share) {
                results.push(Alternative { favours: FAVOURS[0], start: start.origin, measures, cost, refined });
            }
        }
        results.sort_by(|a, b| cheaper_first(&a.cost, &b.cost));
        if let Some(best) = results.first().cloned() {
            for (k, favours) in FAVOURS.iter().enumerate().take(wanted).skip(1) {
                let share = self.share(wanted - k);
                let from = Start { origin: favours, measures: best.measures.clone(), cost: best.cost };
                let w = favouring(&weights, favours);
                if let Some((measures, cost, refined)) = self.polish_one(&from, &w, favours, share) {
                    results.push(Alternative {
                        favours,
                        start: favours,
                        measures,
                        cost: cost.reweighted(&weights),
                        refined,
                    });
                }
            }
        }
        results.sort_by(|a, b| cheaper_first(&a.cost, &b.cost));
        results
    }

    /// An equal share of the time left among `runs` runs.
    fn share(&self, runs: usize) -> Duration {
        self.deadline.saturating_duration_since(Instant::now()) / runs.max(1) as u32
    }

    /// One start polished under `weights` within `share`: at the policy resolution,
    /// then at the cell's own, then walked back to the last set the refined check
    /// accepts. `None` when not even the start passes the refined check.
    fn polish_one(
        &mut self,
        start: &Start,
        weights: &CostWeights,
        label: &'static str,
        share: Duration,
    ) -> Option<(Vec<Measure>, Cost, RefinedCheck)> {
        let began = Instant::now();
        let end = (began + share).min(self.deadline);
        let mut walked_back = 0;
        // At the policy resolution, when the start is accepted there.
        self.policy_judge.weights = *weights;
        let coarse_cost = polish::Judge::judge(&mut self.policy_judge, &start.measures);
        let mut chain = vec![(start.measures.clone(), start.cost.reweighted(weights))];
        let mut policy_stats = None;
        if let Some(cost) = coarse_cost {
            let p = polish(
                start.measures.clone(),
                cost,
                &mut self.policy_judge,
                &self.bounds,
                began + share / 2,
                self.polish_moves,
            );
            policy_stats = Some(p.stats);
            // The last of its sets that the cell's own resolution accepts.
            self.judge.weights = *weights;
            let judge = &mut self.judge;
            let mut verified = 0;
            let found = last_accepted(p.history.len(), &mut |i| {
                verified += 1;
                polish::Judge::judge(judge, &p.history[i].0).is_some()
            });
            self.verified += verified;
            if found > 0 {
                walked_back += p.history.len() - 1 - found;
                let measures = p.history[found].0.clone();
                self.verified += 1;
                if let Some(cost) = polish::Judge::judge(&mut self.judge, &measures) {
                    chain.push((measures, cost));
                }
            } else {
                walked_back += p.history.len() - 1;
            }
        }
        self.judge.weights = *weights;
        let (from, cost) = chain.last().cloned().expect("the start is in the chain");
        let p = polish(from, cost, &mut self.judge, &self.bounds, end, self.polish_moves);
        chain.extend(p.history.into_iter().skip(1));
        self.judge.weights = self.assessed.cell.file.cost;
        // The refined check, from the cheapest back.
        let refiner = self.refiner;
        let assessed = self.assessed;
        let mut checks: Vec<(usize, RefinedCheck)> = Vec::new();
        let found = last_refined(chain.len(), &mut |i| {
            let (_, report) = assessed.verify(&chain[i].0);
            let check = refiner.check(&chain[i].0, &report);
            let holds = check.holds;
            checks.push((i, check));
            holds
        });
        let result_cost = found.map(|i| chain[i].1.reweighted(&self.assessed.cell.file.cost).total);
        self.runs.push(PolishRun {
            start: label,
            policy_resolution: policy_stats,
            cell_resolution: p.stats,
            result_cost,
            walked_back: walked_back + found.map_or(chain.len(), |i| chain.len() - 1 - i),
            refined_holds: found.is_some(),
        });
        let i = found?;
        let check = checks.into_iter().find(|(j, _)| *j == i).map(|(_, c)| c)?;
        Some((chain[i].0.clone(), chain[i].1.reweighted(&self.assessed.cell.file.cost), check))
    }
}

/// The index of the last of `len` sets in a chain that `ok` accepts, when the first
/// is known to be accepted: the last if it is, else found by bisection (polish
/// tightens the set step by step, so the sets after a refusal are mostly refused too).
fn last_accepted(len: usize, ok: &mut dyn FnMut(usize) -> bool) -> usize {
    let last = len - 1;
    if last == 0 || ok(last) {
        return last;
    }
    let (mut lo, mut hi) = (0, last);
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        if ok(mid) { lo = mid } else { hi = mid }
    }
    lo
}

/// The last of `len` sets in a chain that `ok` accepts, `None` when not even the
/// first is. Each check is a refined check (several assessments at finer sampling),
/// so the search steps back from the end by 1, 2, 4, … sets (a refusal mostly comes
/// from polish's last, tightest moves), then bisects between the first set that holds
/// and the refused one after it: a long chain is not walked back further than its
/// refusals go, at a handful more checks.
fn last_refined(len: usize, ok: &mut dyn FnMut(usize) -> bool) -> Option<usize> {
    let (mut i, mut step) = (len - 1, 1);
    let mut refused = None;
    loop {
        if ok(i) {
            break;
        }
        if i == 0 {
            return None;
        }
        refused = Some(i);
        i = i.saturating_sub(step);
        step *= 2;
    }
    let (mut lo, mut hi) = (i, refused.unwrap_or(i));
    while hi > lo + 1 {
        let mid = (lo + hi) / 2;
        if ok(mid) { lo = mid } else { hi = mid }
    }
    Some(lo)
}

/// The results no other result dominates (no part higher, one lower), one per set of
/// measures, cheapest first, at most `wanted`.
fn frontier(mut results: Vec<Alternative>, wanted: usize) -> Vec<Alternative> {
    results.sort_by(|a, b| cheaper_first(&a.cost, &b.cost));
    let mut out: Vec<Alternative> = Vec::new();
    for r in &results {
        let dominated = results.iter().any(|o| o.cost.dominates(&r.cost));
        if !dominated && !out.iter().any(|o| o.measures == r.measures) {
            out.push(r.clone());
        }
    }
    out.truncate(wanted);
    out
}

/// A bar over the budget with the best reward and assessments/s; drawn only on a
/// terminal, so reports piped to files stay clean.
fn progress_bar(show: bool, budget: Duration, name: &str) -> ProgressBar {
    if !show {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(Some(budget.as_millis() as u64), ProgressDrawTarget::stderr());
    if let Ok(style) = ProgressStyle::with_template("{prefix} [{bar:30}] {elapsed}/{len_s} {msg}") {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_prefix(riskrl_core::text::quote(name));
    bar
}

/// The measures file text `riskrl verify` reads, flow style as an engineer writes it.
pub fn measures_file_text(measures: &[Measure], cell: &Cell, accepted: bool, proposer: &str) -> String {
    let mut s = format!(
        "# Prevention measures proposed by riskrl {} ({proposer}) for the cell `{}`.\n# {}\n# Check with: riskrl verify {} --measures <this file>\nriskrl: 1\nmeasures:",
        env!("CARGO_PKG_VERSION"),
        riskrl_core::text::quote(&cell.file.name),
        if accepted {
            "Accepted at the cell's own resolution when written."
        } else {
            "NOT accepted: verify lists what still fails."
        },
        riskrl_core::text::shown_path(&cell.path)
    );
    if measures.is_empty() {
        s.push_str(" []\n");
        return s;
    }
    s.push('\n');
    for m in measures {
        s.push_str(&format!("  - {}\n", measure_line(m)));
    }
    s
}

/// One measure as a line of the measures file (flow style).
pub fn measure_line(m: &Measure) -> String {
    let pt = |p: &[f64]| format!("[{}]", p.iter().map(|v| format!("{v}")).collect::<Vec<_>>().join(", "));
    let pts = |ps: &[[f64; 2]]| format!("[{}]", ps.iter().map(|p| pt(p)).collect::<Vec<_>>().join(", "));
    match m {
        Measure::PhysicalBarrier(b) => format!("physical_barrier: {{ points: {} }}", pts(&b.points)),
        Measure::DetectionBarrier(b) => {
            format!("detection_barrier: {{ points: {}, active: {} }}", pts(&b.points), pt(&b.active_s))
        }
        Measure::TcpZone(z) => format!(
            "tcp_zone: {{ min: {}, max: {}{}{} }}",
            pt(&z.min_m),
            pt(&z.max_m),
            z.active_s.map(|w| format!(", active: {}", pt(&w))).unwrap_or_default(),
            z.speed_limit_mps.map(|v| format!(", speed_limit: {v}")).unwrap_or_default()
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_last_accepted_set_is_found_by_bisection_and_the_last_refined_by_stepping_back_then_bisection() {
        // Sets 0..=6 accepted, 7..=19 refused.
        let mut asked = Vec::new();
        let found = last_accepted(20, &mut |i| {
            asked.push(i);
            i <= 6
        });
        assert_eq!(found, 6);
        assert!(asked.len() <= 6, "{asked:?}");
        let mut asked = Vec::new();
        let found = last_refined(20, &mut |i| {
            asked.push(i);
            i <= 6
        });
        // 19, 18, 16, 12, 4: the first that holds; then between 4 and 12: 8, 6, 7.
        assert_eq!((found, asked), (Some(6), vec![19, 18, 16, 12, 4, 8, 6, 7]));
        // A long chain whose early sets hold: stepping back alone would land on the start.
        let found = last_refined(69, &mut |i| i <= 3);
        assert_eq!(found, Some(3));
        assert_eq!(last_refined(5, &mut |_| false), None, "not even the start holds");
        assert_eq!(last_refined(1, &mut |_| true), Some(0));
    }

    fn alternative(favours: &'static str, ct: f64, floor: f64, measures: usize) -> Alternative {
        let zone = TcpZone { min_m: [0.0, 0.0, ct], max_m: [1.0, 1.0, 2.0], active_s: None, speed_limit_mps: None };
        Alternative {
            favours,
            start: "proposer",
            measures: vec![Measure::TcpZone(zone)],
            cost: Cost::new(&CostWeights::default(), ct, floor, measures, 0.0),
            refined: RefinedCheck { holds: true, verdicts: Vec::new() },
        }
    }

    #[test]
    fn the_frontier_keeps_the_undominated_cheapest_first() {
        let kept = frontier(
            vec![
                alternative("most floor", 0.9, 0.0, 1),
                alternative("least cost", 0.3, 0.05, 2),
                alternative("fewest measures", 0.6, 0.06, 2),
                alternative("least cycle time", 0.2, 0.3, 3),
            ],
            4,
        );
        let names: Vec<&str> = kept.iter().map(|a| a.favours).collect();
        // (0.6, 0.06, 2) is dominated by (0.3, 0.05, 2); the rest trade one part for another.
        assert_eq!(names, ["least cost", "least cycle time", "most floor"]);
        assert_eq!(frontier(kept, 1).len(), 1);
    }
}
