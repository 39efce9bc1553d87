//! Fixed-length rollout storage and generalised advantage estimation.
//!
//! Observations are stored compactly: parts encoded as levels (grid channels) take a
//! byte per value and are expanded to f32 only for the minibatch being trained on.

use super::{Encoding, EnvShape};

/// One step of every environment, in the order the learner saw it.
pub struct Rollout {
    shape: EnvShape,
    num_envs: usize,
    capacity: usize,
    /// Samples pushed so far (steps × envs).
    len: usize,
    floats: Vec<f32>,
    levels: Vec<u8>,
    type_masks: Vec<bool>,
    param_use: Vec<bool>,
    pub kinds: Vec<usize>,
    /// Raw (unclipped) parameter samples, as drawn.
    pub params: Vec<f32>,
    pub log_probs: Vec<f32>,
    pub values: Vec<f32>,
    /// Rewards, with γ·V(final observation) added on truncated steps.
    pub rewards: Vec<f32>,
    /// The episode ended at this step (terminated or truncated).
    pub ends: Vec<bool>,
}

/// The decoded samples of a minibatch, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Batch {
    pub obs: Vec<f32>,
    pub type_masks: Vec<bool>,
    pub param_use: Vec<bool>,
    pub kinds: Vec<usize>,
    pub params: Vec<f32>,
    pub log_probs: Vec<f32>,
    pub values: Vec<f32>,
}

impl Rollout {
    pub fn new(shape: EnvShape, num_envs: usize, steps: usize) -> Rollout {
        let capacity = num_envs * steps;
        let (floats, levels) = shape.observation.iter().fold((0, 0), |(f, l), p| match p.encoding {
            Encoding::Float => (f + p.len, l),
            Encoding::Levels { .. } => (f, l + p.len),
        });
        let (k, p) = (shape.action_types, shape.params);
        Rollout {
            floats: Vec::with_capacity(capacity * floats),
            levels: Vec::with_capacity(capacity * levels),
            type_masks: Vec::with_capacity(capacity * k),
            param_use: Vec::with_capacity(capacity * k * p),
            kinds: Vec::with_capacity(capacity),
            params: Vec::with_capacity(capacity * p),
            log_probs: Vec::with_capacity(capacity),
            values: Vec::with_capacity(capacity),
            rewards: Vec::with_capacity(capacity),
            ends: Vec::with_capacity(capacity),
            shape,
            num_envs,
            capacity,
            len: 0,
        }
    }

    pub fn clear(&mut self) {
        self.len = 0;
        self.floats.clear();
        self.levels.clear();
        self.type_masks.clear();
        self.param_use.clear();
        self.kinds.clear();
        self.params.clear();
        self.log_probs.clear();
        self.values.clear();
        self.rewards.clear();
        self.ends.clear();
    }

    pub fn len(&self) -> usize {
        self.len
    }
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    pub fn is_full(&self) -> bool {
        self.len == self.capacity
    }

    /// Stores one observation row with its masks (before the action is known).
    ///
    /// # Panics
    /// If a levels part holds a value that is not k / steps: the environment broke its
    /// declared encoding and the stored observation would differ from the one acted on.
    pub fn push_observation(&mut self, obs: &[f32], type_mask: &[bool], param_use: &[bool]) {
        assert!(self.len < self.capacity, "rollout full");
        let mut at = 0;
        for part in &self.shape.observation {
            let values = &obs[at..at + part.len];
            match part.encoding {
                Encoding::Levels { steps } => encode_levels(values, steps, part.name, &mut self.levels),
                Encoding::Float => self.floats.extend_from_slice(values),
            }
            at += part.len;
        }
        self.type_masks.extend_from_slice(type_mask);
        self.param_use.extend_from_slice(param_use);
        self.len += 1;
    }

    /// Stores what was done at the last observation pushed.
    pub fn push_action(&mut self, kind: usize, params: &[f32], log_prob: f32, value: f32) {
        self.kinds.push(kind);
        self.params.extend_from_slice(params);
        self.log_probs.push(log_prob);
        self.values.push(value);
    }

    pub fn push_outcome(&mut self, reward: f32, ended: bool) {
        self.rewards.push(reward);
        self.ends.push(ended);
    }

    /// The samples at `indices`, observations expanded to f32.
    pub fn batch(&self, indices: &[usize]) -> Batch {
        let (k, p) = (self.shape.action_types, self.shape.params);
        let obs_len = self.shape.obs_len();
        let (nf, nl) = (self.floats.len() / self.len.max(1), self.levels.len() / self.len.max(1));
        let mut obs = Vec::with_capacity(indices.len() * obs_len);
        for &i in indices {
            let (mut f, mut l) = (&self.floats[i * nf..(i + 1) * nf], &self.levels[i * nl..(i + 1) * nl]);
            for part in &self.shape.observation {
                match part.encoding {
                    Encoding::Levels { steps } => {
                        obs.extend(l[..part.len].iter().map(|&b| decode_level(b, steps)));
                        l = &l[part.len..];
                    }
                    Encoding::Float => {
                        obs.extend_from_slice(&f[..part.len]);
                        f = &f[part.len..];
                    }
                }
            }
        }
        let rows = |v: &[bool], w: usize| indices.iter().flat_map(|&i| v[i * w..(i + 1) * w].iter().copied()).collect();
        Batch {
            obs,
            type_masks: rows(&self.type_masks, k),
            param_use: rows(&self.param_use, k * p),
            kinds: indices.iter().map(|&i| self.kinds[i]).collect(),
            params: indices.iter().flat_map(|&i| self.params[i * p..(i + 1) * p].iter().copied()).collect(),
            log_probs: indices.iter().map(|&i| self.log_probs[i]).collect(),
            values: indices.iter().map(|&i| self.values[i]).collect(),
        }
    }

    pub fn num_envs(&self) -> usize {
        self.num_envs
    }
}

/// The decoding is this one expression so that an encoded value comes back bit for bit.
fn decode_level(byte: u8, steps: u8) -> f32 {
    byte as f32 / steps as f32
}

/// Appends the levels of `values` to `out`, a byte each: the nearest level, which must
/// decode back to the value exactly. Two passes without a branch per value (the
/// rounding, then the check), so that both run vectorised: a rollout encodes millions
/// of grid values per update, and a per-value check was most of the collection's time.
///
/// # Panics
/// If a value is not k / steps for a byte k (negative, NaN, past 255 / steps or off
/// the levels), naming the observation part.
fn encode_levels(values: &[f32], steps: u8, part: &str, out: &mut Vec<u8>) {
    let start = out.len();
    // `as u8` saturates: a negative value or NaN lands on 0, one past the top level on
    // 255, and neither survives the exact check.
    out.extend(values.iter().map(|&v| (v * steps as f32 + 0.5) as u8));
    let exact = out[start..].iter().zip(values).fold(true, |ok, (&b, &v)| ok & (decode_level(b, steps) == v));
    if !exact && let Some(v) = values.iter().zip(&out[start..]).find(|&(&v, &b)| decode_level(b, steps) != v) {
        panic!("observation part {part} holds {}, not a multiple of 1/{steps} in 0..=255/{steps}", v.0);
    }
}

/// Generalised advantage estimation (Schulman et al. 2016), over `steps × envs`
/// samples stored step-major. `ends[t]` says the episode ended after step t, so
/// nothing after it is bootstrapped; a truncated episode has γ·V(final observation)
/// already in its reward, which makes it continue in value without crossing into the
/// next episode. `last_values` are V of the observations after the last step.
/// Returns (advantages, returns = advantages + values).
pub fn gae(
    rewards: &[f32],
    values: &[f32],
    ends: &[bool],
    last_values: &[f32],
    gamma: f32,
    lambda: f32,
) -> (Vec<f32>, Vec<f32>) {
    let envs = last_values.len();
    let steps = rewards.len() / envs;
    let mut adv = vec![0f32; rewards.len()];
    for e in 0..envs {
        let mut running = 0f32;
        for t in (0..steps).rev() {
            let i = t * envs + e;
            let next_value = if t + 1 == steps { last_values[e] } else { values[i + envs] };
            let continues = if ends[i] { 0.0 } else { 1.0 };
            let delta = rewards[i] + gamma * next_value * continues - values[i];
            running = delta + gamma * lambda * continues * running;
            adv[i] = running;
        }
    }
    let returns = adv.iter().zip(values).map(|(a, v)| a + v).collect();
    (adv, returns)
}

#[cfg(test)]
mod tests {
    use super::super::ObsPart;
    use super::*;

    fn grid_shape() -> EnvShape {
        EnvShape {
            observation: vec![
                ObsPart { name: "grids", len: 6, encoding: Encoding::Levels { steps: 5 } },
                ObsPart { name: "tcp", len: 2, encoding: Encoding::Float },
            ],
            action_types: 2,
            params: 1,
        }
    }

    #[test]
    fn observations_round_trip_exactly() {
        let mut r = Rollout::new(grid_shape(), 1, 2);
        let a = [0.0, 1.0, 0.2, 0.4, 0.6, 0.8, -0.123_456_7, 3.5];
        let b = [1.0, 1.0, 0.0, 0.0, 1.0 / 5.0, 4.0 / 5.0, 0.1, -1e-30];
        for o in [&a, &b] {
            r.push_observation(o, &[true, false], &[false, true]);
            r.push_action(1, &[7.5], -0.5, 0.25);
        }
        let batch = r.batch(&[1, 0]);
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&batch.obs[..8]), bits(&b));
        assert_eq!(bits(&batch.obs[8..]), bits(&a));
        assert_eq!(batch.type_masks, [true, false, true, false]);
        assert_eq!(batch.params, [7.5, 7.5]);
    }

    #[test]
    fn every_level_round_trips() {
        // The environment writes levels as `l as f32 / 5.0`; every byte's level comes back.
        let values: Vec<f32> = (0..=255u8).map(|l| l as f32 / 5.0).collect();
        let mut bytes = Vec::new();
        encode_levels(&values, 5, "R/5", &mut bytes);
        assert_eq!(bytes, (0..=255u8).collect::<Vec<_>>());
        for (&b, v) in bytes.iter().zip(&values) {
            assert_eq!(decode_level(b, 5).to_bits(), v.to_bits());
        }
    }

    #[test]
    fn negative_nan_and_too_large_values_are_refused() {
        // The top level, 255/5, is the last a byte holds.
        let mut bytes = Vec::new();
        encode_levels(&[255.0 / 5.0], 5, "grids", &mut bytes);
        assert_eq!(bytes, [255]);
        for v in [-0.2f32, f32::NAN, 51.2, 1e9, 0.1] {
            // Among good values, so that the check finds it wherever it lies.
            let caught = std::panic::catch_unwind(|| encode_levels(&[0.2, v, 1.0], 5, "grids", &mut Vec::new()));
            assert!(caught.is_err(), "{v} was encoded");
        }
    }

    #[test]
    #[should_panic(expected = "grids")]
    fn a_value_off_the_declared_levels_is_refused() {
        let mut r = Rollout::new(grid_shape(), 1, 1);
        r.push_observation(&[0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], &[true, true], &[true, true]);
    }

    #[test]
    fn gae_stops_at_termination_and_bootstraps_truncation_through_the_reward() {
        let (g, l) = (0.9f32, 0.5f32);
        // One env, three steps: ends after step 0 (terminated), step 2 runs on.
        let rewards = [1.0, 2.0, 3.0];
        let values = [0.5, 0.25, 0.125];
        let ends = [true, false, false];
        let (adv, ret) = gae(&rewards, &values, &ends, &[4.0], g, l);
        let d2 = 3.0 + g * 4.0 - 0.125;
        let d1 = 2.0 + g * 0.125 - 0.25;
        let a1 = d1 + g * l * d2;
        assert!((adv[2] - d2).abs() < 1e-6);
        assert!((adv[1] - a1).abs() < 1e-6);
        assert!((adv[0] - (1.0 - 0.5)).abs() < 1e-6, "nothing crosses a termination");
        assert!((ret[0] - 1.0).abs() < 1e-6);
        // A truncation at step 0 whose final observation is worth 10: the reward
        // carries γ·10, the next episode still does not leak in.
        let truncated_rewards = [1.0 + g * 10.0, 2.0, 3.0];
        let (adv_t, _) = gae(&truncated_rewards, &values, &ends, &[4.0], g, l);
        assert!((adv_t[0] - (1.0 + g * 10.0 - 0.5)).abs() < 1e-5);
        assert_eq!(adv_t[1], adv[1]);
    }

    #[test]
    fn gae_keeps_environments_apart() {
        // Two envs interleaved step-major; env 1 always ends, env 0 never does.
        let rewards = [1.0, 5.0, 1.0, 5.0];
        let values = [0.0; 4];
        let ends = [false, true, false, true];
        let (adv, _) = gae(&rewards, &values, &ends, &[0.0, 100.0], 1.0, 1.0);
        assert_eq!(adv, vec![2.0, 5.0, 1.0, 5.0]);
    }
}
