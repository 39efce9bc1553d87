//! Fixed-length rollout storage and generalised advantage estimation.
//!
//! Observations are stored compactly: parts encoded as levels (grid channels) take a
//! byte per value and are expanded to f32 only for the minibatch being trained on.

use std::mem::MaybeUninit;

use rayon::prelude::*;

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

/// The samples of a minibatch but their observations ([`Rollout::observations_into`]),
/// row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Batch {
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
        let (levels, floats) = shape.encoded_lens();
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

    /// Stores observation rows (one or more, one after another) with their masks,
    /// before their actions are known. The rows' levels are encoded in parallel.
    ///
    /// # Panics
    /// If the rows do not fit the rollout, or a levels part holds a value that is not
    /// k / steps: the environment broke its declared encoding and the stored
    /// observation would differ from the one acted on.
    pub fn push_observations(&mut self, rows: &[f32], type_masks: &[bool], param_use: &[bool]) {
        let obs_len = self.shape.obs_len();
        let n = rows.len() / obs_len.max(1);
        assert!(n * obs_len == rows.len() && self.len + n <= self.capacity, "rollout full or rows cut");
        let (nl, _) = self.shape.encoded_lens();
        let shape = &self.shape;
        let start = self.levels.len();
        self.levels.resize(start + n * nl, 0);
        if nl > 0 {
            self.levels[start..].par_chunks_mut(nl).zip(rows.par_chunks(obs_len)).for_each(|(out, row)| {
                let mut out = out;
                for (part, values) in shape.parts_of(row) {
                    if let Encoding::Levels { steps } = part.encoding {
                        let (here, rest) = out.split_at_mut(part.len);
                        encode_levels(values, steps, part.name, here);
                        out = rest;
                    }
                }
            });
        }
        for row in rows.chunks_exact(obs_len.max(1)) {
            for (part, values) in shape.parts_of(row) {
                if part.encoding == Encoding::Float {
                    self.floats.extend_from_slice(values);
                }
            }
        }
        self.type_masks.extend_from_slice(type_masks);
        self.param_use.extend_from_slice(param_use);
        self.len += n;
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

    /// Writes the observations at `indices`, row after row, into `levels` (each row's
    /// level parts, decoded, in their order) and `floats` (its float parts): every
    /// value of both, which hold `indices.len()` times [`EnvShape::encoded_lens`].
    /// They may be uninitialised (a tensor's new storage, written without a second
    /// copy); the rows are decoded in parallel.
    ///
    /// # Panics
    /// If the lengths are not those, or an index is past the samples pushed.
    pub fn observations_into(
        &self,
        indices: &[usize],
        levels: &mut [MaybeUninit<f32>],
        floats: &mut [MaybeUninit<f32>],
    ) {
        let (nl, nf) = self.shape.encoded_lens();
        assert!(levels.len() == indices.len() * nl && floats.len() == indices.len() * nf, "observation buffers");
        assert!(indices.iter().all(|&i| i < self.len), "sample index");
        if nl > 0 {
            levels.par_chunks_mut(nl).zip(indices.par_iter()).for_each(|(out, &i)| {
                let mut stored = &self.levels[i * nl..(i + 1) * nl];
                let mut out = out;
                for part in &self.shape.observation {
                    if let Encoding::Levels { steps } = part.encoding {
                        let (here, rest) = out.split_at_mut(part.len);
                        for (o, &b) in here.iter_mut().zip(&stored[..part.len]) {
                            o.write(decode_level(b, steps));
                        }
                        (out, stored) = (rest, &stored[part.len..]);
                    }
                }
            });
        }
        if nf > 0 {
            for (out, &i) in floats.chunks_exact_mut(nf).zip(indices) {
                for (o, &v) in out.iter_mut().zip(&self.floats[i * nf..(i + 1) * nf]) {
                    o.write(v);
                }
            }
        }
    }

    /// The observation rows at `indices` as they were pushed, for tests of the storage.
    #[cfg(test)]
    pub(crate) fn observations(&self, indices: &[usize]) -> Vec<f32> {
        let (nl, nf) = self.shape.encoded_lens();
        let mut levels = vec![MaybeUninit::uninit(); indices.len() * nl];
        let mut floats = vec![MaybeUninit::uninit(); indices.len() * nf];
        self.observations_into(indices, &mut levels, &mut floats);
        // SAFETY: `observations_into` wrote every value of both.
        let (levels, floats): (Vec<f32>, Vec<f32>) = unsafe {
            (levels.iter().map(|v| v.assume_init()).collect(), floats.iter().map(|v| v.assume_init()).collect())
        };
        let mut rows = Vec::with_capacity(indices.len() * self.shape.obs_len());
        for r in 0..indices.len() {
            let (mut l, mut f) = (&levels[r * nl..(r + 1) * nl], &floats[r * nf..(r + 1) * nf]);
            for part in &self.shape.observation {
                let from = match part.encoding {
                    Encoding::Levels { .. } => &mut l,
                    Encoding::Float => &mut f,
                };
                rows.extend_from_slice(&from[..part.len]);
                *from = &from[part.len..];
            }
        }
        rows
    }

    /// The samples at `indices`, without their observations.
    pub fn batch(&self, indices: &[usize]) -> Batch {
        let (k, p) = (self.shape.action_types, self.shape.params);
        let rows = |v: &[bool], w: usize| indices.iter().flat_map(|&i| v[i * w..(i + 1) * w].iter().copied()).collect();
        Batch {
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

/// Writes the levels of `values` into `out`, a byte each: the nearest level, which must
/// decode back to the value exactly. Two passes without a branch per value (the
/// rounding, then the check), so that both run vectorised: a rollout encodes millions
/// of grid values per update.
///
/// # Panics
/// If a value is not k / steps for a byte k (negative, NaN, past 255 / steps or off
/// the levels), naming the observation part.
fn encode_levels(values: &[f32], steps: u8, part: &str, out: &mut [u8]) {
    // Adding 2²³ rounds v·steps to the nearest integer and leaves it in the low bits of
    // the sum's mantissa, for any v·steps in [0, 2²³): the low byte is the level. It runs
    // vectorised where a saturating `as u8` runs value by value. A value outside that range, negative or NaN gives some other byte,
    // and none survives the exact check: a byte decodes to its own level only.
    const ROUNDING: f32 = 8_388_608.0;
    for (o, &v) in out.iter_mut().zip(values) {
        *o = (v * steps as f32 + ROUNDING).to_bits() as u8;
    }
    let exact = out.iter().zip(values).fold(true, |ok, (&b, &v)| ok & (decode_level(b, steps) == v));
    if !exact && let Some(v) = values.iter().zip(out.iter()).find(|&(&v, &b)| decode_level(b, steps) != v) {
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
            r.push_observations(o, &[true, false], &[false, true]);
            r.push_action(1, &[7.5], -0.5, 0.25);
        }
        let batch = r.batch(&[1, 0]);
        let obs = r.observations(&[1, 0]);
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&obs[..8]), bits(&b));
        assert_eq!(bits(&obs[8..]), bits(&a));
        assert_eq!(batch.type_masks, [true, false, true, false]);
        assert_eq!(batch.params, [7.5, 7.5]);
    }

    /// Levels of two step sizes between float parts, several rows pushed at once and
    /// read back in another order.
    #[test]
    fn interleaved_parts_round_trip_exactly() {
        let mut r = Rollout::new(super::super::interleaved_shape(), 3, 1);
        let rows = [
            [0.1, -7.0, 0.2, 51.0, 0.0, 1e-30, 0.5, 127.5],
            [f32::MAX, 3.0, 0.0, 1.0, 0.4, 0.7, 127.5, 0.0],
            [-0.0, 2.0, 0.4, 0.6, 51.0, 3.0, 0.0, 1.5],
        ];
        r.push_observations(rows.as_flattened(), &[true; 3], &[]);
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let back = r.observations(&[2, 0, 1]);
        assert_eq!(bits(&back), bits(&[rows[2], rows[0], rows[1]].concat()));
    }

    #[test]
    fn every_level_round_trips() {
        // The environment writes levels as `l as f32 / 5.0`; every byte's level comes back.
        let values: Vec<f32> = (0..=255u8).map(|l| l as f32 / 5.0).collect();
        let mut bytes = vec![0; 256];
        encode_levels(&values, 5, "R/5", &mut bytes);
        assert_eq!(bytes, (0..=255u8).collect::<Vec<_>>());
        for (&b, v) in bytes.iter().zip(&values) {
            assert_eq!(decode_level(b, 5).to_bits(), v.to_bits());
        }
    }

    #[test]
    fn negative_nan_and_too_large_values_are_refused() {
        // The top level, 255/5, is the last a byte holds.
        let mut bytes = [0];
        encode_levels(&[255.0 / 5.0], 5, "grids", &mut bytes);
        assert_eq!(bytes, [255]);
        // Past the top level and below 0 the rounding's low byte wraps round to a
        // byte of a valid level (51.4 to 1, −51 to 1): the check still refuses them.
        for v in [-0.2f32, f32::NAN, 51.2, 1e9, 0.1, 51.4, -51.0, 8_388_608.0 / 5.0, f32::INFINITY, f32::NEG_INFINITY] {
            // Among good values, so that the check finds it wherever it lies.
            let caught = std::panic::catch_unwind(|| encode_levels(&[0.2, v, 1.0], 5, "grids", &mut [0; 3]));
            assert!(caught.is_err(), "{v} was encoded");
        }
    }

    #[test]
    #[should_panic(expected = "grids")]
    fn a_value_off_the_declared_levels_is_refused() {
        let mut r = Rollout::new(grid_shape(), 1, 1);
        r.push_observations(&[0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], &[true, true], &[true, true]);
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
