//! The cross-entropy method over action sequences of the decision process
//! (`crate::env`), without any model: a proposer for any cell, and the baseline a
//! trained policy is judged against.
//!
//! The distribution is open loop: for each step k of an episode a categorical over
//! the five action types and, per type, a Gaussian over the three parameters (a fence
//! start and a zone corner at the same step mean different things). A sample is one
//! episode: at step k the type is drawn from step k's categorical restricted to the
//! environment's mask at that moment, the parameters from that type's Gaussian
//! (clipped to [-1, 1], as the environment does). The elites — the best fraction of a
//! population in the proposers' order (`candidate`: successes by the user's cost,
//! failures by shortfall and return) — refit the distribution, smoothed with the old
//! one. When the run's best stops improving, the search restarts from the broad
//! initial distribution with fresh samples, after a success too: the budget is spent
//! looking for cheaper proposals, and the archive keeps the best found.
//!
//! Reproducible per seed: sample i of iteration n draws from its own generator seeded
//! by (seed, n, i) and runs in its own environment, so the thread count and the order
//! rayon runs the samples in change nothing. Only the stopping time depends on the
//! clock (`budget`); with `max_iterations` the whole search is deterministic.

use std::sync::Arc;
use std::time::{Duration, Instant};

use indicatif::ProgressBar;
use rayon::prelude::*;

use super::candidate::Candidate;
use crate::env::{Action, ActionType, EnvConfig, EnvSpec, Episode, VecEnv};
use riskrl_core::measures::Measure;
use riskrl_core::rng::SplitMix64;

/// Settings of one search.
#[derive(Debug, Clone)]
pub struct CemConfig {
    /// Wall-clock budget of the search loop; checked before each iteration.
    pub budget: Duration,
    pub seed: u64,
    /// Episodes per iteration.
    pub population: usize,
    /// Share of the population that refits the distribution.
    pub elite_fraction: f64,
    /// Weight of the elites' fit against the old distribution (1 = no memory).
    pub smoothing: f64,
    /// Iterations without a better run best before a restart.
    pub patience: usize,
    /// Stop after this many iterations even with budget left (tests, benchmarks).
    pub max_iterations: Option<usize>,
    /// The policy resolution the episodes run at.
    pub env: EnvConfig,
    /// Action sequences to start from (a trained policy's rollouts): replayed at the
    /// search's resolution before the first iteration, the best of them join the
    /// archive, verified like the search's own finds. Empty: a cold start.
    pub warm_start: Vec<Vec<Action>>,
}

impl Default for CemConfig {
    fn default() -> Self {
        CemConfig {
            budget: Duration::from_secs(20),
            seed: 0,
            population: 64,
            elite_fraction: 0.125,
            smoothing: 0.7,
            patience: 6,
            max_iterations: None,
            env: EnvConfig::default(),
            warm_start: Vec::new(),
        }
    }
}

/// Standard deviation of the parameters at a (re)start: about that of a uniform draw
/// on [-1, 1], so the first population covers the whole cell.
const INITIAL_STD: f64 = 0.6;
/// Floor of the parameters' standard deviation: the elites keep exploring around the
/// mean instead of collapsing onto one point.
const MIN_STD: f64 = 0.03;
/// Floor of a type's probability at a step, so that no type becomes impossible.
const MIN_TYPE_PROBABILITY: f64 = 0.01;
/// Candidates kept for verification at the cell's own resolution.
const ARCHIVE: usize = 8;

/// Why the search stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// The budget would have run out during the next iteration.
    Budget,
    /// `max_iterations` reached.
    Iterations,
}

/// What the search did.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SearchStats {
    pub iterations: usize,
    pub restarts: usize,
    /// Complete action sequences applied.
    pub assessments: u64,
    /// Seconds of the search loop (verification during the search included).
    pub wall_s: f64,
    pub assessments_per_s: f64,
    /// Seconds from the start until the first success at the policy resolution.
    pub first_success_s: Option<f64>,
    /// Seconds from the start until the first proposal the verifier accepted at the
    /// cell's own resolution.
    pub first_accepted_s: Option<f64>,
    pub stopped: StopReason,
    /// Action sequences the search started from (0: a cold start).
    pub warm_start: usize,
}

/// The search's result: the best candidates (best first, distinct measures) and what
/// the verifier said about those it was shown.
#[derive(Debug, Clone)]
pub struct SearchOutcome {
    pub archive: Vec<(Candidate, Option<bool>)>,
    pub stats: SearchStats,
}

/// Per-step distribution over action types and their parameters.
#[derive(Debug, Clone)]
struct Distribution {
    /// [step][type] probabilities.
    types: Vec<[f64; 5]>,
    /// [step][type][parameter] means and standard deviations.
    mean: Vec<[[f64; 3]; 5]>,
    std: Vec<[[f64; 3]; 5]>,
}

impl Distribution {
    fn initial(steps: usize) -> Distribution {
        Distribution {
            types: vec![[0.2; 5]; steps],
            mean: vec![[[0.0; 3]; 5]; steps],
            std: vec![[[INITIAL_STD; 3]; 5]; steps],
        }
    }

    /// One episode from this distribution, run in `env` from its reset state.
    fn sample(&self, env: &mut crate::env::Env, rng: &mut SplitMix64) -> Candidate {
        let steps = self.types.len();
        let episode = Episode::run(env, |env, k| {
            if k >= steps {
                return Action { kind: ActionType::End, p: [0.0; 3] };
            }
            let kind = rng.categorical(&self.types[k], &env.mask()).map_or(ActionType::End, |t| ActionType::ALL[t]);
            let t = kind as usize;
            let p = [0, 1, 2].map(|j| (self.mean[k][t][j] + self.std[k][t][j] * rng.normal()).clamp(-1.0, 1.0) as f32);
            Action { kind, p }
        });
        Candidate::of_episode(episode, env)
    }

    /// Refits to the elites, smoothed: each step's categorical to the types the elites
    /// took there, each (step, type) Gaussian to the parameters of the elites that took
    /// that type there. Steps and types no elite reached keep their old values.
    fn refit(&mut self, elites: &[&Candidate], smoothing: f64) {
        for k in 0..self.types.len() {
            let at_k: Vec<&Action> = elites.iter().filter_map(|c| c.actions.get(k)).collect();
            if at_k.is_empty() {
                continue;
            }
            let mut freq = [0.0; 5];
            for a in &at_k {
                freq[a.kind as usize] += 1.0 / at_k.len() as f64;
            }
            for t in 0..5 {
                self.types[k][t] =
                    (smoothing * freq[t] + (1.0 - smoothing) * self.types[k][t]).max(MIN_TYPE_PROBABILITY);
            }
            let total: f64 = self.types[k].iter().sum();
            self.types[k].iter_mut().for_each(|p| *p /= total);
            for t in 0..5 {
                let ps: Vec<[f32; 3]> = at_k.iter().filter(|a| a.kind as usize == t).map(|a| a.p).collect();
                if ps.is_empty() {
                    continue;
                }
                for j in 0..3 {
                    let n = ps.len() as f64;
                    let m = ps.iter().map(|p| p[j] as f64).sum::<f64>() / n;
                    let var = ps.iter().map(|p| (p[j] as f64 - m).powi(2)).sum::<f64>() / n;
                    self.mean[k][t][j] = smoothing * m + (1.0 - smoothing) * self.mean[k][t][j];
                    self.std[k][t][j] = (smoothing * var.sqrt() + (1.0 - smoothing) * self.std[k][t][j]).max(MIN_STD);
                }
            }
        }
    }
}

/// The generator of sample `i` of iteration `n`: independent streams per sample, so
/// that the result does not depend on which thread ran which sample.
fn sample_rng(seed: u64, n: usize, i: usize) -> SplitMix64 {
    let mut mix = SplitMix64::new(seed ^ 0x5EED_CE11);
    let a = mix.next_u64();
    SplitMix64::new(a ^ ((n as u64) << 32) ^ i as u64)
}

/// Keeps the best distinct candidates, best first.
fn archive_insert(archive: &mut Vec<(Candidate, Option<bool>)>, c: &Candidate) {
    match archive.iter_mut().find(|(a, _)| a.measures == c.measures) {
        // The same measures again (a rejected extra measure costs a penalty but builds
        // nothing): keep the better episode; the verdict stays, it is the measures'.
        Some(entry) => {
            if c.better_than(&entry.0) {
                entry.0 = c.clone();
            }
        }
        None => archive.push((c.clone(), None)),
    }
    archive.sort_by(|(a, _), (b, _)| a.compare(b));
    // Drop the worst beyond the archive's size, but never one the verifier accepted:
    // better candidates at the policy resolution may all fail at the cell's own.
    while archive.len() > ARCHIVE {
        match archive.iter().rposition(|(_, v)| *v != Some(true)) {
            Some(i) => archive.remove(i),
            None => break,
        };
    }
}

/// Verifies, at most `VERIFY_PER_ITERATION` at a time, the unverified successes of the
/// archive that are cheaper than its cheapest accepted candidate (a dearer one could
/// never be the proposal).
fn verify_cheaper(archive: &mut [(Candidate, Option<bool>)], verify: &mut dyn FnMut(&[Measure]) -> bool) {
    let mut verified = 0;
    // The archive is sorted cheapest success first, so every success before the first
    // accepted one is cheaper than it.
    for (c, verdict) in archive.iter_mut() {
        if *verdict == Some(true) || !c.success || verified == VERIFY_PER_ITERATION {
            break;
        }
        if verdict.is_none() {
            *verdict = Some(verify(&c.measures));
            verified += 1;
        }
    }
}

/// Verifications at the cell's own resolution per iteration: each costs about as much
/// as a population's episodes at the policy resolution.
const VERIFY_PER_ITERATION: usize = 2;

/// Does `new` improve on the run's best `old`: a success where there was none, a
/// smaller shortfall, a lower cost among successes, a higher return otherwise, each by
/// more than noise?
fn improves(new: &Candidate, old: &Candidate) -> bool {
    match (new.success, old.success) {
        (true, false) => true,
        (false, true) => false,
        (true, true) => new.cost.total < old.cost.total - 1e-9,
        (false, false) => {
            new.shortfall < old.shortfall
                || (new.shortfall == old.shortfall && new.episode_return > old.episode_return + 1e-9)
        }
    }
}

/// Runs the search on `spec`. `verify` judges a candidate's measures at the cell's
/// own resolution (true: accepted); it is called on new successes cheaper than the
/// cheapest accepted so far, all through the budget: the search looks for cheaper
/// proposals after the first one. `progress` shows the best
/// return and assessments/s (a hidden bar shows nothing).
pub fn search(
    spec: Arc<EnvSpec>,
    config: &CemConfig,
    verify: &mut dyn FnMut(&[Measure]) -> bool,
    progress: &ProgressBar,
) -> SearchOutcome {
    let start = Instant::now();
    let steps = spec.cell.file.measures.max_actions;
    let population = config.population.max(2);
    let elites = ((population as f64 * config.elite_fraction).ceil() as usize).clamp(2, population);
    let mut envs = VecEnv::new(spec.clone(), population);
    let mut dist = Distribution::initial(steps);
    let mut archive: Vec<(Candidate, Option<bool>)> = Vec::new();
    let (mut iterations, mut restarts, mut assessments) = (0usize, 0usize, 0u64);
    if !config.warm_start.is_empty() {
        let warm = replay(&mut envs, &config.warm_start);
        assessments += warm.len() as u64;
        let mut order: Vec<usize> = (0..warm.len()).collect();
        order.sort_by(|&a, &b| warm[a].compare(&warm[b]).then(a.cmp(&b)));
        // Into the archive only: the distribution stays the broad one. Fitted to the
        // replays (smoothed 0.7), the search settled near the policy's answers and
        // ended dearer than a cold start on 4 of 10 generated cells, cheaper on 1
        // (docs/proposing.md); this way the search draws what a cold one draws and the
        // policy's answers compete with its finds.
        for &i in order.iter().take(elites) {
            archive_insert(&mut archive, &warm[i]);
        }
    }
    let (mut first_success_s, mut first_accepted_s) = (None, None);
    // Best return of the current run (since the last restart), and iterations since it improved.
    let mut run_best = None;
    let mut stale = 0usize;
    let mut last_iteration = Duration::ZERO;
    let stopped = loop {
        if config.max_iterations.is_some_and(|m| iterations >= m) {
            break StopReason::Iterations;
        }
        if start.elapsed() + last_iteration > config.budget {
            break StopReason::Budget;
        }
        let t0 = Instant::now();
        let n = iterations;
        let samples: Vec<Candidate> = envs
            .envs
            .par_iter_mut()
            .enumerate()
            .map(|(i, env)| dist.sample(env, &mut sample_rng(config.seed, n, i)))
            .collect();
        iterations += 1;
        assessments += samples.len() as u64;
        let mut order: Vec<usize> = (0..samples.len()).collect();
        // Best first; ties by index, so the order is the same on every run.
        order.sort_by(|&a, &b| samples[a].compare(&samples[b]).then(a.cmp(&b)));
        for &i in order.iter().take(elites) {
            archive_insert(&mut archive, &samples[i]);
        }
        if first_success_s.is_none() && samples.iter().any(|c| c.success) {
            first_success_s = Some(start.elapsed().as_secs_f64());
        }
        verify_cheaper(&mut archive, verify);
        if first_accepted_s.is_none() && archive.iter().any(|(_, v)| *v == Some(true)) {
            first_accepted_s = Some(start.elapsed().as_secs_f64());
        }
        let best = &samples[order[0]];
        if run_best.as_ref().is_none_or(|b| improves(best, b)) {
            run_best = Some(best.clone());
            stale = 0;
        } else {
            stale += 1;
        }
        let elite_refs: Vec<&Candidate> = order.iter().take(elites).map(|&i| &samples[i]).collect();
        dist.refit(&elite_refs, config.smoothing);
        last_iteration = t0.elapsed();
        let elapsed = start.elapsed().as_secs_f64();
        progress.set_position((elapsed * 1000.0) as u64);
        let cheapest = archive.iter().find(|(_, v)| *v == Some(true)).map(|(c, _)| c.cost.total);
        progress.set_message(format!(
            "{} · {:.0} assessments/s",
            match cheapest {
                Some(c) => format!("cheapest accepted cost {c:.3}"),
                None => format!("best reward {:.3}", archive.first().map(|(c, _)| c.episode_return).unwrap_or(0.0)),
            },
            assessments as f64 / elapsed.max(1e-9)
        ));
        // A run that stopped improving starts afresh, before and after a success: a
        // cheaper answer may lie elsewhere, and the archive keeps what was found.
        if stale >= config.patience {
            dist = Distribution::initial(steps);
            restarts += 1;
            run_best = None;
            stale = 0;
        }
    };
    let wall_s = start.elapsed().as_secs_f64();
    SearchOutcome {
        archive,
        stats: SearchStats {
            iterations,
            restarts,
            assessments,
            wall_s,
            assessments_per_s: assessments as f64 / wall_s.max(1e-9),
            first_success_s,
            first_accepted_s,
            stopped,
            warm_start: config.warm_start.len(),
        },
    }
}

/// Each action sequence run from a reset environment (actions past a sequence's end
/// are END), in parallel over `envs`: the same episodes whatever the thread count.
fn replay(envs: &mut VecEnv, sequences: &[Vec<Action>]) -> Vec<Candidate> {
    let mut out = Vec::with_capacity(sequences.len());
    for chunk in sequences.chunks(envs.envs.len().max(1)) {
        let done: Vec<Candidate> = envs
            .envs
            .par_iter_mut()
            .zip(chunk.par_iter())
            .map(|(env, actions)| {
                let episode = Episode::run(env, |_, k| {
                    actions.get(k).copied().unwrap_or(Action { kind: ActionType::End, p: [0.0; 3] })
                });
                Candidate::of_episode(episode, env)
            })
            .collect();
        out.extend(done);
    }
    out
}
