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
//! population by (success, episode return) — refit the distribution, smoothed with the
//! old one. When the best return stops improving before any accepted proposal, the
//! search restarts from the broad initial distribution with fresh samples.
//!
//! Reproducible per seed: sample i of iteration n draws from its own generator seeded
//! by (seed, n, i) and runs in its own environment, so the thread count and the order
//! rayon runs the samples in change nothing. Only the stopping time depends on the
//! clock (`budget`); with `max_iterations` the whole search is deterministic.

use std::sync::Arc;
use std::time::{Duration, Instant};

use indicatif::ProgressBar;
use rayon::prelude::*;

use crate::env::{Action, ActionType, EnvConfig, EnvSpec, VecEnv};
use crate::measures::Measure;
use crate::rng::SplitMix64;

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
    /// Iterations without a better best return before a restart (before any accepted
    /// proposal) or the end of the search (after one).
    pub patience: usize,
    /// Stop after this many iterations even with budget left (tests, benchmarks).
    pub max_iterations: Option<usize>,
    /// The policy resolution the episodes run at.
    pub env: EnvConfig,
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

/// One complete episode: its actions and what they built.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    pub actions: Vec<Action>,
    /// The accepted measures, in world coordinates at the policy resolution.
    pub measures: Vec<Measure>,
    /// Episode return (sum of rewards, success bonus and penalties included).
    pub episode_return: f64,
    /// Every risk acceptable and every check passed at the policy resolution.
    pub success: bool,
    /// How far from success: hazards above the acceptable level plus failed checks,
    /// at the policy resolution.
    pub shortfall: usize,
}

impl Candidate {
    /// Success first, then the smaller shortfall, then the higher return. The reward
    /// alone would lead away from success: fences that cut the probability of contact
    /// earn more than the speed zone that makes every risk acceptable.
    fn rank(&self) -> (bool, std::cmp::Reverse<usize>, f64) {
        (self.success, std::cmp::Reverse(self.shortfall), self.episode_return)
    }

    fn better_than(&self, other: &Candidate) -> bool {
        self.rank() > other.rank()
    }
}

/// Hazards above the acceptable level plus failed checks in the environment's state.
pub(crate) fn shortfall(env: &crate::env::Env, cell: &crate::cell::Cell) -> usize {
    let applied = env.applied();
    let acceptable = cell.file.risk.acceptable;
    let unacceptable = applied.assessment.hazards.iter().filter(|h| h.worst.level > acceptable).count();
    let failed = applied.checks(cell.file.measures.tcp_zone.min_speed_ratio).iter().filter(|c| !c.passed).count();
    unacceptable + failed + usize::from(!applied.assessment.mhaa_blocked.is_empty())
}

/// Why the search stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// The budget would have run out during the next iteration.
    Budget,
    /// An accepted proposal was found and the best return stopped improving.
    Converged,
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
    fn sample(&self, env: &mut crate::env::Env, cell: &crate::cell::Cell, rng: &mut SplitMix64) -> Candidate {
        env.reset();
        let mut actions = Vec::with_capacity(self.types.len());
        let mut episode_return = 0.0;
        let mut success = false;
        for k in 0..self.types.len() {
            let kind = sample_type(&self.types[k], env.mask(), rng);
            let t = kind as usize;
            let p = [0, 1, 2].map(|j| (self.mean[k][t][j] + self.std[k][t][j] * normal(rng)).clamp(-1.0, 1.0) as f32);
            let action = Action { kind, p };
            let step = env.step(action);
            actions.push(action);
            episode_return += step.reward;
            if step.terminated || step.truncated {
                success = step.success;
                break;
            }
        }
        let shortfall = shortfall(env, cell);
        Candidate { actions, measures: env.measures().to_vec(), episode_return, success, shortfall }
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

/// A type drawn from `probs` restricted to the valid types of `mask`.
pub(crate) fn sample_type(probs: &[f64; 5], mask: [bool; 5], rng: &mut SplitMix64) -> ActionType {
    let total: f64 = (0..5).filter(|&t| mask[t]).map(|t| probs[t]).sum();
    let mut u = rng.next_f64() * total;
    let mut last = ActionType::End;
    for t in (0..5).filter(|&t| mask[t]) {
        last = ActionType::ALL[t];
        if u < probs[t] {
            return last;
        }
        u -= probs[t];
    }
    // Rounding left u just above the last valid type's share.
    last
}

/// A standard normal draw (Box–Muller).
pub(crate) fn normal(rng: &mut SplitMix64) -> f64 {
    let u1 = rng.next_f64().max(f64::MIN_POSITIVE);
    let u2 = rng.next_f64();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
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
    archive.sort_by(|(a, _), (b, _)| b.rank().partial_cmp(&a.rank()).unwrap_or(std::cmp::Ordering::Equal));
    // Drop the worst beyond the archive's size, but never one the verifier accepted:
    // better candidates at the policy resolution may all fail at the cell's own.
    while archive.len() > ARCHIVE {
        match archive.iter().rposition(|(_, v)| *v != Some(true)) {
            Some(i) => archive.remove(i),
            None => break,
        };
    }
}

/// Runs the search on `spec`. `verify` judges a candidate's measures at the cell's
/// own resolution (true: accepted); it is called on new successes until one passes,
/// which fixes the time to the first accepted proposal. `progress` shows the best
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
            .map(|(i, env)| dist.sample(env, &spec.cell, &mut sample_rng(config.seed, n, i)))
            .collect();
        iterations += 1;
        assessments += samples.len() as u64;
        let mut order: Vec<usize> = (0..samples.len()).collect();
        // Best first; ties by index, so the order is the same on every run.
        order.sort_by(|&a, &b| {
            let (x, y) = (&samples[a], &samples[b]);
            y.rank().partial_cmp(&x.rank()).unwrap_or(std::cmp::Ordering::Equal).then(a.cmp(&b))
        });
        for &i in order.iter().take(elites) {
            archive_insert(&mut archive, &samples[i]);
        }
        if first_success_s.is_none() && samples.iter().any(|c| c.success) {
            first_success_s = Some(start.elapsed().as_secs_f64());
        }
        if first_accepted_s.is_none() {
            for (c, verdict) in archive.iter_mut().filter(|(c, v)| c.success && v.is_none()) {
                let ok = verify(&c.measures);
                *verdict = Some(ok);
                if ok {
                    first_accepted_s = Some(start.elapsed().as_secs_f64());
                    break;
                }
            }
        }
        let best = &samples[order[0]];
        let score = best.rank();
        if run_best.as_ref().is_none_or(|b: &(bool, std::cmp::Reverse<usize>, f64)| {
            (score.0, score.1) > (b.0, b.1) || ((score.0, score.1) == (b.0, b.1) && score.2 > b.2 + 1e-9)
        }) {
            run_best = Some(score);
            stale = 0;
        } else {
            stale += 1;
        }
        let elite_refs: Vec<&Candidate> = order.iter().take(elites).map(|&i| &samples[i]).collect();
        dist.refit(&elite_refs, config.smoothing);
        last_iteration = t0.elapsed();
        let elapsed = start.elapsed().as_secs_f64();
        progress.set_position((elapsed * 1000.0) as u64);
        progress.set_message(format!(
            "best reward {:.3}{} · {:.0} assessments/s",
            archive.first().map(|(c, _)| c.episode_return).unwrap_or(0.0),
            if first_accepted_s.is_some() { " · accepted" } else { "" },
            assessments as f64 / elapsed.max(1e-9)
        ));
        if stale >= config.patience {
            if first_accepted_s.is_some() {
                break StopReason::Converged;
            }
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
        },
    }
}
