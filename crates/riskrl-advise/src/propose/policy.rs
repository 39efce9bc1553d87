//! The trained policy as a proposer: the deterministic rollout (the most probable
//! action type, the parameters' means) and K sampled ones (the type drawn from the
//! softmax of the masked logits, each parameter from its Gaussian), all stepped
//! together, one policy evaluation per step over the rollouts still running.
//!
//! Each rollout is recorded as the learner's episodes are (`env::Episode`), from the
//! same observations, masks and raw parameters (the environment clips them to
//! [-1, 1]), so that a policy proposes here what it earned in training.

use std::sync::Arc;
use std::time::Instant;

use serde::Serialize;

use super::candidate::Candidate;
use crate::env::{ACTION_TYPES, Action, Env, EnvSpec, Episode};
use crate::onnx::runtime::Policy;
use riskrl_core::error::{Error, InputError};
use riskrl_core::rng::SplitMix64;

/// Most sampled rollouts: each keeps an environment and an observation row (up to
/// 4 MB of grids at the largest policy resolution accepted).
pub const MAX_SAMPLES: usize = 64;
// The policy file's graph is audited at this many rows at most.
const _: () = assert!(MAX_SAMPLES < crate::onnx::audit::MAX_BATCH);

/// What the rollouts cost.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct RolloutStats {
    /// The deterministic rollout plus the samples.
    pub rollouts: usize,
    /// Policy evaluations (one per step, batched over the running rollouts).
    pub steps: usize,
    /// Time spent in the policy, ms.
    pub inference_ms: f64,
    /// `inference_ms / steps`.
    pub ms_per_step: f64,
}

/// The generator of sampled rollout `i` (from 1): its own stream, so that a sample's
/// draws do not depend on when the others end.
fn rollout_rng(seed: u64, i: usize) -> SplitMix64 {
    let mut mix = SplitMix64::new(seed ^ 0x0011_C1E5);
    SplitMix64::new(mix.next_u64() ^ i as u64)
}

/// Softmax of the logits over the valid types (the others get 0).
fn type_probabilities(logits: &[f32], mask: [bool; 5]) -> [f64; 5] {
    let top = (0..5).filter(|&t| mask[t]).map(|t| logits[t] as f64).fold(f64::NEG_INFINITY, f64::max);
    let mut p = [0.0; 5];
    for t in (0..5).filter(|&t| mask[t]) {
        p[t] = (logits[t] as f64 - top).exp();
    }
    p
}

/// The valid type with the highest logit (the first on a tie). The policy masks its
/// logits itself; choosing among the environment's valid types here keeps a model
/// that does not from taking an action the environment would refuse.
fn most_probable(logits: &[f32], mask: [bool; 5]) -> usize {
    (0..5)
        .filter(|&t| mask[t])
        .fold(None, |best: Option<usize>, t| match best {
            Some(b) if logits[b] >= logits[t] => Some(b),
            _ => Some(t),
        })
        .unwrap_or(ACTION_TYPES.len() - 1)
}

/// Runs `1 + samples` rollouts of `policy` in environments of `spec`. Candidates come
/// back in rollout order (the deterministic one first).
///
/// # Errors
/// When the policy's observation sizes differ from the environment's (the policy
/// file named), or when it fails to run.
pub fn rollouts(
    policy: &mut Policy,
    spec: &Arc<EnvSpec>,
    samples: usize,
    seed: u64,
) -> Result<(Vec<Candidate>, RolloutStats), Error> {
    let sizes = spec.observation_sizes();
    let lengths = policy.row_lengths();
    if sizes != lengths {
        return Err(Error::Input(InputError::new(
            &policy.path,
            "metadata",
            format!("the policy reads observations of {lengths:?} values; this cell gives {sizes:?}"),
        )));
    }
    let (k, p) = (ACTION_TYPES.len(), policy.metadata.params);
    let n = samples + 1;
    let mut envs: Vec<Env> = (0..n).map(|_| Env::new(spec.clone())).collect();
    let mut rngs: Vec<SplitMix64> = (0..n).map(|i| rollout_rng(seed, i)).collect();
    let mut episodes: Vec<Episode> = vec![Episode::default(); n];
    let mut running: Vec<usize> = (0..n).collect();
    let mut buffers: [Vec<f32>; 4] = sizes.map(|len| vec![0f32; n * len]);
    let mut stats = RolloutStats { rollouts: n, steps: 0, inference_ms: 0.0, ms_per_step: 0.0 };
    // The environment ends every episode by `max_actions`; the bound only guards that.
    for _ in 0..=spec.cell.file.measures.max_actions {
        if running.is_empty() {
            break;
        }
        let b = running.len();
        for (row, &i) in running.iter().enumerate() {
            let [g, t, a, m] = &mut buffers;
            envs[i].observe(
                &mut g[row * sizes[0]..(row + 1) * sizes[0]],
                &mut t[row * sizes[1]..(row + 1) * sizes[1]],
                &mut a[row * sizes[2]..(row + 1) * sizes[2]],
                &mut m[row * sizes[3]..(row + 1) * sizes[3]],
            );
        }
        let started = Instant::now();
        let heads = policy.run(
            b,
            &buffers[0][..b * sizes[0]],
            &buffers[1][..b * sizes[1]],
            &buffers[2][..b * sizes[2]],
            &buffers[3][..b * sizes[3]],
        )?;
        stats.inference_ms += started.elapsed().as_secs_f64() * 1e3;
        stats.steps += 1;
        let mut still = Vec::with_capacity(b);
        for (row, &i) in running.iter().enumerate() {
            let env = &mut envs[i];
            let mask = env.mask();
            let logits = &heads.type_logits[row * k..(row + 1) * k];
            let kind = if i == 0 {
                most_probable(logits, mask)
            } else {
                rngs[i].categorical(&type_probabilities(logits, mask), &mask).unwrap_or(ACTION_TYPES.len() - 1)
            };
            let mean = &heads.param_mean[(row * k + kind) * p..(row * k + kind + 1) * p];
            let params: Vec<f32> = if i == 0 {
                mean.to_vec()
            } else {
                let log_std = &heads.param_log_std[kind * p..(kind + 1) * p];
                mean.iter().zip(log_std).map(|(m, s)| m + s.exp() * rngs[i].normal() as f32).collect()
            };
            episodes[i].step(env, Action::decode(kind, &params));
            if !episodes[i].done {
                still.push(i);
            }
        }
        running = still;
    }
    stats.ms_per_step = if stats.steps > 0 { stats.inference_ms / stats.steps as f64 } else { 0.0 };
    let candidates = episodes.into_iter().zip(&envs).map(|(e, env)| Candidate::of_episode(e, env)).collect();
    Ok((candidates, stats))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn masked_types_are_never_chosen() {
        let logits = [5.0, -1e9, 0.0, 9.0, 1.0];
        let mask = [true, false, true, false, true];
        assert_eq!(most_probable(&logits, mask), 0, "P+ has the top logit but is not valid");
        let p = type_probabilities(&logits, mask);
        assert_eq!((p[1], p[3]), (0.0, 0.0));
        assert!(p[0] > p[4] && p[4] > p[2]);
        assert_eq!(most_probable(&logits, [false; 5]), 4, "nothing valid: END");
    }
}
