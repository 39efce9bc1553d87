//! The proposal flow, shared by the search proposer and the trained policy: each
//! proposer ranks the candidates it found at the policy resolution; these are turned
//! into the measures file's form (world coordinates rounded to 1 mm, windows to 1 ms),
//! verified at the cell's own resolution through the same `apply_measures` as
//! `verify`, and reported before and after like `verify` reports them.
//!
//! The measures verified are exactly the measures written with `--out`, so the file
//! passes `riskrl verify` whenever the proposal is reported accepted.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde::Serialize;

use crate::cell::Cell;
use crate::env::{EnvConfig, EnvSpec};
use crate::error::{Error, InputError};
use crate::measures::{Applied, DetectionBarrier, Measure, MeasureEntry, PhysicalBarrier, TcpZone};
use crate::measures::{ZONE_MAX_HEIGHT_M, apply_measures, validate_measure};
use crate::onnx::contract::cell_digest;
use crate::onnx::rollouts::{RolloutStats, rollouts};
use crate::onnx::runtime::Policy;
use crate::report::{HazardEntry, Report, Summary};
use crate::risk::{Assessment, Check, Conditions, RiskModel, assess};
use crate::scene::Scene;
use crate::search::cem::{self, Candidate, CemConfig, SearchStats};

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
}

/// The cell at its own resolution, assessed without measures.
pub struct AssessedCell {
    pub cell: Cell,
    pub scene: Scene,
    pub model: RiskModel,
    pub before: Assessment,
}

impl AssessedCell {
    pub fn load(path: &Path) -> Result<AssessedCell, Error> {
        let cell = Cell::load(path)?;
        let scene = Scene::build(&cell)?;
        let model = RiskModel::new(&cell, &scene)?;
        let before = assess(&scene, &model, &Conditions::baseline(&cell, &scene));
        Ok(AssessedCell { cell, scene, model, before })
    }

    /// The measures' report at the cell's own resolution, as `verify` prints it.
    pub fn verify(&self, measures: &[Measure]) -> (Applied, Report) {
        let applied = apply_measures(&self.cell, &self.scene, &self.model, measures);
        let report = Report::with_measures(&self.cell, &self.scene, &self.model, measures, &applied, &self.before);
        (applied, report)
    }

    /// Would `verify` accept these measures (already in file form)?
    fn accepts(&self, measures: &[Measure]) -> bool {
        measures.iter().all(|m| validate_measure(m, &self.cell).is_ok()) && self.verify(measures).1.summary.accepted
    }
}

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

    /// The search's figures, for the search proposer.
    pub fn search(&self) -> Option<&SearchInfo> {
        match self {
            ProposerInfo::Search(s) => Some(s),
            ProposerInfo::Policy { .. } => None,
        }
    }
}

/// A proposal verified at the cell's own resolution.
pub struct Proposal {
    pub assessed: AssessedCell,
    /// The measures in file form, as verified.
    pub measures: Vec<Measure>,
    pub applied: Applied,
    pub report: Report,
    pub proposer: ProposerInfo,
    /// Whole wall time: loading, search and verification, s.
    pub wall_s: f64,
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
    pub fn accepted(&self) -> bool {
        self.report.summary.accepted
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
                crate::text::count(verified, "candidate", "candidates"),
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
                    crate::text::count(s.stats.iterations, "iteration", "iterations"),
                    crate::text::count(s.stats.restarts, "restart", "restarts"),
                    match s.stats.stopped {
                        cem::StopReason::Budget => "budget spent",
                        cem::StopReason::Converged => "converged",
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
                    model.trained_on.iter().map(|n| crate::text::quote(n)).collect::<Vec<_>>().join(", ")
                };
                let mut lines = vec![format!(
                    "Proposer: policy {} (trained on {}, {}, seed {}), {} rollouts (seed {}), inference {:.1} ms ({:.2} ms per step over {}).",
                    model.path,
                    trained_on,
                    crate::text::count(model.training_steps as usize, "step", "steps"),
                    model.training_seed,
                    r.stats.rollouts,
                    r.seed,
                    r.stats.inference_ms,
                    r.stats.ms_per_step,
                    crate::text::count(r.stats.steps, "step", "steps"),
                )];
                lines.push(resolution("Rolled out", &model.policy_resolution));
                lines.push(match r.first_accepted_s {
                    Some(_) => format!(
                        "Accepted at the cell's own resolution ({} verified, return {:.3}).",
                        crate::text::count(r.verified, "candidate", "candidates"),
                        r.reward
                    ),
                    None => none_accepted(r.verified, r.reward),
                });
                lines
            }
        }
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
            }),
        })
        .collect()
}

/// Proposes measures for the cell at `path` with the proposer of `options`.
///
/// # Errors
/// A cell or policy file that cannot be used (exit 2), ONNX Runtime missing (exit 3).
pub fn propose(path: &Path, options: &ProposeOptions) -> Result<Proposal, Error> {
    let start = Instant::now();
    match &options.proposer {
        Proposer::Search(cem) => propose_by_search(path, cem, options.progress, start),
        Proposer::Policy(config) => propose_by_policy(path, config, start),
    }
}

fn propose_by_search(path: &Path, config: &CemConfig, progress: bool, start: Instant) -> Result<Proposal, Error> {
    let assessed = AssessedCell::load(path)?;
    let spec = Arc::new(EnvSpec::new(&assessed.cell, config.env)?);
    let bar = progress_bar(progress, config.budget, &assessed.cell.file.name);
    let mut verified = 0usize;
    let mut verify = |m: &[Measure]| {
        verified += 1;
        assessed.accepts(&file_form(m, &assessed.cell))
    };
    let outcome = cem::search(spec, config, &mut verify, &bar);
    bar.finish_and_clear();
    let v = verify_ranked(&assessed, &outcome.archive, verified);
    let info = SearchInfo {
        method: "cem",
        seed: config.seed,
        budget_s: config.budget.as_secs_f64(),
        population: config.population,
        policy_resolution: config.env.into(),
        stats: outcome.stats,
        reward: v.candidate.map(|c| c.episode_return).unwrap_or(0.0),
        policy_success: v.candidate.is_some_and(|c| c.success),
        verified: v.verified,
    };
    Ok(v.into_proposal(assessed, ProposerInfo::Search(info), start))
}

/// The cell's environment at the policy's resolution; a cell whose observations the
/// network cannot read is refused, naming the policy file.
pub fn policy_env(policy: &Policy, cell: &Cell) -> Result<Arc<EnvSpec>, Error> {
    let spec = Arc::new(EnvSpec::new(cell, policy.metadata.env)?);
    match policy.metadata.misfit(&spec) {
        Some(why) => Err(Error::Input(InputError::new(
            &policy.path,
            "metadata",
            format!("{why}; it cannot read the cell {}", crate::text::shown_path(&cell.path)),
        ))),
        None => Ok(spec),
    }
}

fn propose_by_policy(path: &Path, config: &PolicyConfig, start: Instant) -> Result<Proposal, Error> {
    // The policy file first: a wrong one is named before the cell is assessed.
    let mut policy = Policy::load(&config.model)?;
    let assessed = AssessedCell::load(path)?;
    let spec = policy_env(&policy, &assessed.cell)?;
    let digest = cell_digest(&assessed.cell).map_err(|e| InputError::new(path, "", e))?;
    let m = &policy.metadata;
    let trained = m.trained_on(&assessed.cell.file.name, &digest);
    let trained_on_this_cell = trained == Some(true);
    let model_shown = crate::text::shown_path(&config.model);
    let warning = (!trained_on_this_cell).then(|| {
        let which = match trained {
            Some(_) => {
                "was trained on another version of this cell (the SHA-256 of its cell file, URDF and trajectory differs)"
            }
            None => "was not trained on this cell",
        };
        format!(
            "the policy {model_shown} {which}: its proposal may not be accepted. Train a policy on this cell with \
             `riskrl train {}`, or propose by search with `--search cem`.",
            crate::text::shown_path(path)
        )
    });
    let (candidates, stats) = rollouts(&mut policy, &spec, config.samples, config.seed)?;
    let ranked = rank_rollouts(candidates);
    let v = verify_ranked(&assessed, &ranked, 0);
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
    let accepted = v.report.summary.accepted;
    let rollouts = RolloutInfo {
        samples: config.samples,
        seed: config.seed,
        stats,
        reward: v.candidate.map(|c| c.episode_return).unwrap_or(0.0),
        policy_success: v.candidate.is_some_and(|c| c.success),
        verified: v.verified,
        first_accepted_s: accepted.then(|| start.elapsed().as_secs_f64()),
    };
    let mut proposal =
        v.into_proposal(assessed, ProposerInfo::Policy { model, rollouts, warning: warning.clone() }, start);
    proposal.report.notes.extend(warning);
    Ok(proposal)
}

/// Rollout candidates best first for verification: successes at the policy
/// resolution before the rest, each by return; of rollouts that built the same
/// measures only the better is kept (verifying it twice would tell nothing new).
fn rank_rollouts(mut candidates: Vec<Candidate>) -> Vec<(Candidate, Option<bool>)> {
    // A stable sort: on a tie the deterministic rollout (the first) stays ahead.
    candidates.sort_by(|a, b| b.success.cmp(&a.success).then(b.episode_return.total_cmp(&a.episode_return)));
    let mut ranked: Vec<(Candidate, Option<bool>)> = Vec::with_capacity(candidates.len());
    for c in candidates {
        if !ranked.iter().any(|(r, _)| r.measures == c.measures) {
            ranked.push((c, None));
        }
    }
    ranked
}

/// The chosen candidate, verified at the cell's own resolution.
struct Verified<'a> {
    candidate: Option<&'a Candidate>,
    /// In file form, as verified.
    measures: Vec<Measure>,
    applied: Applied,
    report: Report,
    /// Candidates verified, the proposed one included.
    verified: usize,
}

/// Chooses among `ranked` (best first, each with the verifier's verdict if it gave one
/// already): the first success at the policy resolution that the cell's own resolution
/// accepts, else the best, reported with what still fails. `verified` counts the
/// verifications made before.
fn verify_ranked<'a>(
    assessed: &AssessedCell,
    ranked: &'a [(Candidate, Option<bool>)],
    mut verified: usize,
) -> Verified<'a> {
    let mut chosen = None;
    for (candidate, verdict) in ranked {
        if !candidate.success {
            continue;
        }
        let ok = match verdict {
            Some(ok) => *ok,
            None => {
                verified += 1;
                assessed.accepts(&file_form(&candidate.measures, &assessed.cell))
            }
        };
        if ok {
            chosen = Some(candidate);
            break;
        }
    }
    let fallback = ranked.first().map(|(c, _)| c);
    let candidate = chosen.or(fallback);
    // A chosen candidate's measures are all valid (`accepts` checked them). The
    // fallback's may hold one that rounding made invalid: it is left out, so that the
    // report is of exactly the file that `verify` will read.
    let mut measures = candidate.map(|c| file_form(&c.measures, &assessed.cell)).unwrap_or_default();
    measures.retain(|m| validate_measure(m, &assessed.cell).is_ok());
    let left_out = if chosen.is_some() { leave_out_unneeded(assessed, &mut measures) } else { 0 };
    let (applied, mut report) = assessed.verify(&measures);
    if left_out > 0 {
        report.notes.push(format!(
            "The proposer's candidate had {} more: each was left out because the cell is accepted without it \
             (checked one by one at the cell's own resolution). Removing a measure never lengthens the cycle \
             or closes floor.",
            crate::text::count(left_out, "measure", "measures")
        ));
    }
    verified += usize::from(chosen.is_none() && fallback.is_some_and(|c| !c.success));
    Verified { candidate, measures, applied, report, verified }
}

/// Drops, one by one from the last, every measure of an accepted set without which the
/// cell is still accepted: the reward does not price a measure that changes nothing
/// (a fence along the grid's edge, a second fence behind a first), and a proposal
/// should not ask anyone to build one. Returns how many were dropped.
fn leave_out_unneeded(assessed: &AssessedCell, measures: &mut Vec<Measure>) -> usize {
    let mut dropped = 0;
    for i in (0..measures.len()).rev() {
        let mut without = measures.clone();
        without.remove(i);
        if assessed.accepts(&without) {
            *measures = without;
            dropped += 1;
        }
    }
    dropped
}

impl Verified<'_> {
    fn into_proposal(self, assessed: AssessedCell, proposer: ProposerInfo, start: Instant) -> Proposal {
        let Verified { measures, applied, report, .. } = self;
        Proposal { assessed, measures, applied, report, proposer, wall_s: start.elapsed().as_secs_f64() }
    }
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
    bar.set_prefix(crate::text::quote(name));
    bar
}

/// The measures file text `riskrl verify` reads, flow style as an engineer writes it.
pub fn measures_file_text(measures: &[Measure], cell: &Cell, accepted: bool, proposer: &str) -> String {
    let pt = |p: &[f64]| format!("[{}]", p.iter().map(|v| format!("{v}")).collect::<Vec<_>>().join(", "));
    let pts = |ps: &[[f64; 2]]| format!("[{}]", ps.iter().map(|p| pt(p)).collect::<Vec<_>>().join(", "));
    let mut s = format!(
        "# Prevention measures proposed by riskrl {} ({proposer}) for the cell `{}`.\n# {}\n# Check with: riskrl verify {} --measures <this file>\nriskrl: 1\nmeasures:",
        env!("CARGO_PKG_VERSION"),
        crate::text::quote(&cell.file.name),
        if accepted {
            "Accepted at the cell's own resolution when written."
        } else {
            "NOT accepted: verify lists what still fails."
        },
        crate::text::shown_path(&cell.path)
    );
    if measures.is_empty() {
        s.push_str(" []\n");
        return s;
    }
    s.push('\n');
    for m in measures {
        let line = match m {
            Measure::PhysicalBarrier(b) => format!("physical_barrier: {{ points: {} }}", pts(&b.points)),
            Measure::DetectionBarrier(b) => {
                format!("detection_barrier: {{ points: {}, active: {} }}", pts(&b.points), pt(&b.active_s))
            }
            Measure::TcpZone(z) => format!(
                "tcp_zone: {{ min: {}, max: {}{} }}",
                pt(&z.min_m),
                pt(&z.max_m),
                z.active_s.map(|w| format!(", active: {}", pt(&w))).unwrap_or_default()
            ),
        };
        s.push_str(&format!("  - {line}\n"));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn candidate(fence_x: f64, episode_return: f64, success: bool) -> Candidate {
        let fence = PhysicalBarrier { points: vec![[fence_x, 0.0], [fence_x, 1.0]] };
        Candidate {
            actions: Vec::new(),
            measures: vec![Measure::PhysicalBarrier(fence)],
            episode_return,
            success,
            shortfall: usize::from(!success),
        }
    }

    #[test]
    fn rollouts_rank_successes_first_by_return_and_count_the_same_measures_once() {
        let ranked = rank_rollouts(vec![
            candidate(0.0, 2.0, false),
            candidate(1.0, 0.5, true),
            candidate(2.0, 0.9, true),
            candidate(1.0, 0.4, true),
            candidate(3.0, 0.9, true),
        ]);
        let order: Vec<(f64, f64)> = ranked
            .iter()
            .map(|(c, verdict)| {
                assert!(verdict.is_none(), "nothing is verified yet");
                let Measure::PhysicalBarrier(b) = &c.measures[0] else { unreachable!() };
                (b.points[0][0], c.episode_return)
            })
            .collect();
        // On a tie of return the earlier rollout stays ahead; the second fence at 1.0
        // (the poorer episode) is dropped.
        assert_eq!(order, [(2.0, 0.9), (3.0, 0.9), (1.0, 0.5), (0.0, 2.0)]);
    }
}
