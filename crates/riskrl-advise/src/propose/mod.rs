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

mod baselines;
pub mod candidate;
pub mod cem;
mod file_form;
mod judges;
mod options;
pub mod policy;
pub mod polish;
mod polish_session;
mod proposal;
mod proposers;

pub use baselines::*;
pub use file_form::*;
pub use options::*;
use polish_session::*;
pub use proposal::*;
pub use proposers::*;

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
    let mut finisher = PolishSession {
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
    let (starts, raw) = finisher.starts(deterministic.as_ref(), &ranked, &whole, options.also_from.as_deref());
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
