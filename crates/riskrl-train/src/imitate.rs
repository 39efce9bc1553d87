//! Imitating an expert: the first half of expert iteration (Anthony, Tian, Barber,
//! "Thinking fast and slow with deep learning and tree search", NeurIPS 2017). The
//! expert is `propose` itself: a policy's proposal and the whole-grid zone, each
//! polished at the cell's own resolution and verified at finer sampling, the cheaper
//! kept — or, beside a generated cell, the planted reference where that is cheaper
//! and holds. The answer for a training cell is written as actions
//! ([`EnvSpec::actions_for`]), replayed at the policy resolution to get the states the
//! network would see, and the network is trained to make those actions likely
//! (behaviour cloning: the type's cross-entropy and the Gaussian log-density of the
//! parameters the type uses). A policy so trained proposes near what polish would
//! reach, rather than a start that polish has to carry (docs/training.md, "Imitating
//! the expert").
//!
//! The expert's answers are kept as measures files in `demonstrations/` of the
//! training folder, with an index of what produced each; a later run with the same
//! cell, expert and moves reads them back instead of proposing again.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use tch::{Tensor, nn};

use super::ppo::{ActorCritic, Ppo};
use super::risk_env::{RiskVecEnv, observe_one};
use super::rollout::{Rollout, gae};
use super::{file_error as runtime, safe_file_stem};
use riskrl_advise::env::{ACTION_TYPES, Env, EnvSpec};
use riskrl_advise::onnx::contract::sha256_hex;
use riskrl_advise::propose::{PolicyRollouts, ProposeOptions, Proposer, measures_file_text, propose};
use riskrl_core::error::{Error, InputError};
use riskrl_core::loaded::AssessedCell;
use riskrl_core::measures::{Measure, load_measures};
use riskrl_core::refine::Refiner;

/// The folder of the expert's measures files, and its index, in the training folder.
pub const DEMONSTRATIONS: &str = "demonstrations";
const INDEX: &str = "demonstrations.json";
/// Largest index read back: a line per cell.
const INDEX_MAX_BYTES: u64 = 64 << 20;
/// Largest expert policy file read for its digest (what `propose` reads at most).
const EXPERT_MAX_BYTES: u64 = riskrl_advise::onnx::runtime::MAX_MODEL_BYTES;
/// Samples per cloning step, and Adam's rate while cloning: at 3e-4 the held-out loss
/// on 402 cells was still 1.60 after 60 passes; at 1e-3 it reached 0.34 by pass 70
/// (docs/training.md, "Imitating the expert").
const MINIBATCH: usize = 64;
const LEARNING_RATE: f64 = 1e-3;
/// Every k-th demonstration is held out of cloning, to show whether the network
/// learns the expert's answers or only repeats those it saw.
const HOLD_OUT_EVERY: usize = 10;
/// The discount of the returns the value head is fitted to (PPO's γ).
const GAMMA: f32 = 0.99;

/// What `riskrl train --imitate` asks of the expert and of cloning.
#[derive(Debug, Clone)]
pub struct ImitationOptions {
    /// The policy whose proposals the expert polishes beside the whole-grid zone.
    pub expert: PathBuf,
    /// Most sets each of the expert's polish runs judges.
    pub polish_moves: usize,
    /// The expert's time per cell.
    pub budget: Duration,
    /// Passes over the demonstrations.
    pub epochs: usize,
}

/// One expert answer, as the index records it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Demonstration {
    pub cell: String,
    /// The cell's digest (cell file, URDF, trajectory).
    pub sha256: String,
    /// The expert policy file's SHA-256, and the polish moves it was run with.
    pub expert_sha256: String,
    pub polish_moves: usize,
    /// Polish started from the planted reference too (answers written before it did
    /// are proposed again).
    #[serde(default)]
    pub polished_reference: bool,
    /// `verify` accepts the measures at the cell's own resolution and at finer sampling.
    pub accepted: bool,
    pub cost: f64,
    /// The measures file, in the demonstrations folder.
    pub file: String,
}

/// What cloning did: the checkpoint's `imitation` and a line of the metrics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ImitationRecord {
    pub expert: String,
    pub expert_sha256: String,
    pub polish_moves: usize,
    pub cells: usize,
    /// Cells with an answer to clone (the expert's accepted one or a reference), and
    /// how many of those are the planted reference.
    pub accepted: usize,
    #[serde(default)]
    pub from_reference: usize,
    /// Of those, the answers whose actions also succeed at the policy resolution.
    pub replay_success: usize,
    /// Steps cloned, and those held out.
    pub samples: usize,
    pub held_out_samples: usize,
    pub epochs: usize,
    /// The pass whose network was kept (the least held-out loss), and its mean
    /// negative log-likelihood per step of the cloned and of the held-out steps.
    pub kept_epoch: usize,
    pub nll: f64,
    pub held_out_nll: Option<f64>,
    /// Wall time of the expert (0 when every answer was read back) and of cloning, s.
    pub expert_s: f64,
    pub cloning_s: f64,
}

/// A set of measures to clone for one cell (`None`: there is none).
pub type Answer = Option<Vec<Measure>>;

/// What [`demonstrations`] found.
pub struct Answers {
    /// One per training cell.
    pub answers: Vec<Answer>,
    /// How many of them are the planted reference.
    pub from_reference: usize,
    /// The expert's wall time, s (0 when every answer was read back).
    pub expert_s: f64,
    /// The expert policy file's SHA-256.
    pub expert_sha256: String,
}

/// A training cell as the expert and the cloning need it.
pub struct ImitatedCell<'a> {
    pub path: &'a Path,
    pub name: &'a str,
    pub sha256: &'a str,
    /// The cell at its own resolution, assessed without measures.
    pub assessed: &'a AssessedCell,
    pub spec: &'a Arc<EnvSpec>,
}

/// The answer cloned for every cell (`None` where there is none): the expert's,
/// read back from `out`'s demonstrations where the index has this cell, expert and
/// moves, else proposed (in parallel) and written there — or the planted reference
/// beside a generated cell (`reference.measures.yaml`) where that is cheaper and
/// holds as `verify --refine` says. Polish never adds a measure, so an expert that
/// polishes a policy's zones never proposes the light curtain an enclosure's door
/// needs; the generator knows it. Returns the answers, how many are references, and
/// the expert's wall time.
///
/// # Errors
/// An expert file that cannot be read, a cell the expert refuses, a folder that
/// cannot be written.
pub fn demonstrations(
    cells: &[ImitatedCell],
    options: &ImitationOptions,
    out: &Path,
    progress: bool,
) -> Result<Answers, Error> {
    let expert_sha256 = sha256_hex(
        &riskrl_core::files::read_capped(&options.expert, "policy file", EXPERT_MAX_BYTES)
            .map_err(|m| Error::Input(InputError::new(&options.expert, "", m)))?,
    );
    let folder = out.join(DEMONSTRATIONS);
    std::fs::create_dir_all(&folder).map_err(|e| runtime("create", &folder, e))?;
    let index_path = folder.join(INDEX);
    let mut index: Vec<Demonstration> = if index_path.is_file() {
        let text = riskrl_core::files::read_capped_text(&index_path, "demonstrations index", INDEX_MAX_BYTES)
            .map_err(|m| runtime("read", &index_path, m))?;
        serde_json::from_str(&text).map_err(|e| runtime("read", &index_path, e))?
    } else {
        Vec::new()
    };
    let known = |index: &[Demonstration], c: &ImitatedCell| {
        index
            .iter()
            .find(|d| {
                d.cell == c.name
                    && d.sha256 == c.sha256
                    && d.expert_sha256 == expert_sha256
                    && d.polish_moves == options.polish_moves
                    && d.polished_reference
            })
            .cloned()
    };
    let todo: Vec<usize> = (0..cells.len()).filter(|&i| known(&index, &cells[i]).is_none()).collect();
    let bar = bar(progress, todo.len());
    let started = Instant::now();
    let fresh: Vec<Result<Demonstration, Error>> = todo
        .par_iter()
        .map(|&i| {
            let d = expert_answer(&cells[i], options, &expert_sha256, &folder);
            bar.inc(1);
            d
        })
        .collect();
    bar.finish_and_clear();
    let expert_s = if todo.is_empty() { 0.0 } else { started.elapsed().as_secs_f64() };
    for d in fresh {
        let d = d?;
        index.retain(|o| o.cell != d.cell);
        index.push(d);
    }
    let text = serde_json::to_string_pretty(&index).map_err(|e| runtime("write", &index_path, e))?;
    std::fs::write(&index_path, text + "\n").map_err(|e| runtime("write", &index_path, e))?;
    let mut expert = Vec::with_capacity(cells.len());
    for c in cells {
        let d = known(&index, c).expect("every cell has its answer in the index now");
        let answer = if d.accepted { Some(load_measures(&folder.join(&d.file), &c.assessed.cell)?) } else { None };
        expert.push((answer, d.cost));
    }
    let answers: Vec<Result<(Answer, bool), Error>> = cells
        .par_iter()
        .zip(expert)
        .map(|(c, (answer, cost))| {
            let reference = cheaper_reference(c, answer.is_some().then_some(cost))?;
            Ok(match reference {
                Some(r) => (Some(r), true),
                None => (answer, false),
            })
        })
        .collect();
    let mut out = Vec::with_capacity(cells.len());
    let mut references = 0;
    for a in answers {
        let (answer, from_reference) = a?;
        references += usize::from(from_reference);
        out.push(answer);
    }
    Ok(Answers { answers: out, from_reference: references, expert_s, expert_sha256 })
}

/// The planted reference beside `c`, when there is one, it costs less than `cost`
/// (the expert's accepted answer; `None`: none) and it holds at the cell's own
/// resolution and at finer sampling.
fn cheaper_reference(c: &ImitatedCell, cost: Option<f64>) -> Result<Option<Vec<Measure>>, Error> {
    let Some((_, list)) = riskrl_advise::eval::reference::load(c.path, &c.assessed.cell)? else { return Ok(None) };
    let (_, report) = c.assessed.verify(&list);
    let cheaper = report.cost.is_some_and(|r| cost.is_none_or(|e| r.total < e - riskrl_core::cost::COST_EPSILON));
    if !(report.summary.accepted && cheaper) {
        return Ok(None);
    }
    let refiner = Refiner::new(&c.assessed.cell, &c.assessed.scene.robot)?;
    Ok(refiner.check(&list, &report).holds.then_some(list))
}

/// `propose` on one cell with the expert, its result written as a measures file.
fn expert_answer(
    c: &ImitatedCell,
    options: &ImitationOptions,
    expert_sha256: &str,
    folder: &Path,
) -> Result<Demonstration, Error> {
    let config = PolicyRollouts { model: options.expert.clone(), samples: 0, seed: 0 };
    let mut propose_options = ProposeOptions::new(Proposer::Policy(config), options.budget);
    propose_options.polish_moves = options.polish_moves;
    propose_options.also_from =
        riskrl_advise::eval::reference::load(c.path, &c.assessed.cell)?.map(|(_, measures)| measures);
    let p = propose(c.path, &propose_options)?;
    let accepted = p.accepted();
    let file = format!("{}.measures.yaml", safe_file_stem(c.name));
    let path = folder.join(&file);
    let text = measures_file_text(&p.measures, &c.assessed.cell, accepted, "the expert of `riskrl train --imitate`");
    std::fs::write(&path, text).map_err(|e| runtime("write", &path, e))?;
    Ok(Demonstration {
        cell: c.name.to_string(),
        sha256: c.sha256.to_string(),
        expert_sha256: expert_sha256.to_string(),
        polish_moves: options.polish_moves,
        polished_reference: true,
        accepted,
        cost: p.report.cost.map_or(f64::NAN, |c| c.total),
        file,
    })
}

/// The expert's answers replayed at the policy resolution: every step's observation,
/// masks and the expert's action, as PPO stores a rollout. Returns the cloned steps,
/// the held-out steps (every [`HOLD_OUT_EVERY`]-th answer), their discounted returns,
/// and how many answers succeed at the policy resolution.
pub fn replay(cells: &[ImitatedCell], answers: &[Answer]) -> Replayed {
    let sizes = cells[0].spec.observation_sizes();
    let shape = RiskVecEnv::shape_of(sizes);
    let sequences: Vec<(usize, Vec<riskrl_advise::env::Action>)> =
        answers.iter().enumerate().filter_map(|(i, a)| a.as_ref().map(|m| (i, cells[i].spec.actions_for(m)))).collect();
    let held = |k: usize| k % HOLD_OUT_EVERY == HOLD_OUT_EVERY - 1;
    let capacity = |out: bool| {
        sequences.iter().enumerate().filter(|(k, _)| held(*k) == out).map(|(_, (_, a))| a.len()).sum::<usize>()
    };
    let mut train = (Rollout::new(shape.clone(), 1, capacity(false)), Vec::new());
    let mut held_out = (Rollout::new(shape.clone(), 1, capacity(true)), Vec::new());
    let (k, p) = (ACTION_TYPES.len(), shape.params);
    let mut obs = vec![0f32; shape.obs_len()];
    let (mut type_mask, mut param_use) = (vec![false; k], vec![false; k * p]);
    let mut success = 0;
    for (n, (i, actions)) in sequences.iter().enumerate() {
        let (rollout, rewards) = if held(n) { &mut held_out } else { &mut train };
        let mut env = Env::new(cells[*i].spec.clone());
        let mut steps = Vec::new();
        for action in actions {
            observe_one(&env, sizes, &mut obs, &mut type_mask, &mut param_use);
            rollout.push_observations(&obs, &type_mask, &param_use);
            rollout.push_action(action.kind as usize, &action.p, 0.0, 0.0);
            let step = env.step(*action);
            let end = step.terminated || step.truncated;
            rollout.push_outcome(step.reward as f32, end);
            steps.push((step.reward as f32, end));
            if end {
                success += usize::from(step.success);
                break;
            }
        }
        rewards.extend(steps);
    }
    let returns = |r: &[(f32, bool)]| {
        let rewards: Vec<f32> = r.iter().map(|s| s.0).collect();
        let ends: Vec<bool> = r.iter().map(|s| s.1).collect();
        gae(&rewards, &vec![0.0; rewards.len()], &ends, &[0.0], GAMMA, 1.0).1
    };
    Replayed {
        train_returns: returns(&train.1),
        held_out_returns: returns(&held_out.1),
        train: train.0,
        held_out: held_out.0,
        answers: sequences.len(),
        success,
    }
}

/// The demonstrations as the cloning reads them.
pub struct Replayed {
    pub train: Rollout,
    pub train_returns: Vec<f32>,
    pub held_out: Rollout,
    pub held_out_returns: Vec<f32>,
    /// Accepted answers replayed, and those that succeed at the policy resolution.
    pub answers: usize,
    pub success: usize,
}

/// `epochs` passes of behaviour cloning over the replayed answers; each pass's mean
/// negative log-likelihood of the cloned and of the held-out steps goes to `log`.
/// The network kept is that of the pass with the lowest held-out loss (early
/// stopping): on 347 answers the held-out loss fell to its least near the 80th pass
/// and rose after it while the cloned steps' went on falling. Returns the kept pass
/// and its two losses.
pub fn clone_expert<N: ActorCritic>(
    ppo: &mut Ppo<N>,
    replayed: &Replayed,
    epochs: usize,
    progress: bool,
    log: &mut dyn FnMut(usize, f64, Option<f64>) -> Result<(), Error>,
) -> Result<(usize, f64, Option<f64>), Error> {
    let bar = bar(progress, epochs);
    // The best pass so far: its number, its two losses and its weights.
    type Kept = (usize, f64, Option<f64>, Vec<(String, Tensor)>);
    let mut best: Option<Kept> = None;
    for epoch in 1..=epochs {
        let nll = ppo.clone_pass(&replayed.train, &replayed.train_returns, MINIBATCH, LEARNING_RATE);
        let held = (!replayed.held_out.is_empty()).then(|| ppo.clone_loss(&replayed.held_out, MINIBATCH));
        log(epoch, nll, held)?;
        // Without held-out steps the last pass is kept.
        let better = match (&best, held) {
            (Some((_, _, Some(b), _)), Some(h)) => h < *b,
            _ => true,
        };
        if better {
            best = Some((epoch, nll, held, snapshot(&ppo.vs)));
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    let Some((epoch, nll, held, weights)) = best else { return Ok((0, f64::NAN, None)) };
    restore(&mut ppo.vs, &weights);
    Ok((epoch, nll, held))
}

/// A copy of every variable's values.
fn snapshot(vs: &nn::VarStore) -> Vec<(String, Tensor)> {
    vs.variables().into_iter().map(|(name, t)| (name, t.detach().copy())).collect()
}

/// Puts the values of a [`snapshot`] back.
fn restore(vs: &mut nn::VarStore, weights: &[(String, Tensor)]) {
    let _guard = tch::no_grad_guard();
    let mut vars = vs.variables();
    for (name, saved) in weights {
        if let Some(v) = vars.get_mut(name) {
            v.copy_(saved);
        }
    }
}

fn bar(progress: bool, len: usize) -> ProgressBar {
    if !progress {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(Some(len as u64), ProgressDrawTarget::stderr());
    if let Ok(style) = ProgressStyle::with_template("imitate [{bar:30}] {pos}/{len} {elapsed}") {
        bar.set_style(style.progress_chars("=> "));
    }
    bar
}
