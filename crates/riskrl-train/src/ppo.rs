//! Proximal policy optimisation (Schulman et al. 2017) as CleanRL's `ppo.py` does it,
//! checked against "The 37 implementation details of PPO" (Huang et al., ICLR blog
//! track 2022), for a hybrid action: a masked categorical action type and Gaussian
//! parameters, of which only those the chosen type uses enter the log-probability
//! (H-PPO, Fan et al. 2019).

use std::collections::VecDeque;
use std::mem::MaybeUninit;
use std::time::{Duration, Instant};

use tch::{Device, Kind, Tensor, nn};

use super::adam::Adam;

use super::rollout::{Batch, Rollout, gae};
use super::{Encoding, EnvShape, Outcome, VecEnvironment};
use riskrl_core::rng::SplitMix64;

/// What a network gives for a batch of observations.
pub struct Heads {
    /// `[B, K]` unmasked type logits.
    pub logits: Tensor,
    /// `[B, K, P]` parameter means per type.
    pub param_mean: Tensor,
    /// `[K, P]` state-independent log standard deviations.
    pub param_log_std: Tensor,
    /// `[B]` state values.
    pub value: Tensor,
}

/// A network PPO can train: a batch of observations in, heads out.
pub trait ActorCritic {
    fn forward(&self, obs: &ObsBatch) -> Heads;
}

/// A batch of observation rows as a network reads them: the rows' parts encoded as
/// levels (decoded, `[B, level values]`) and their float parts (`[B, float values]`),
/// each a contiguous block with the parts in their order. Kept apart, the grids
/// reach the convolution as they are, with no copy of the minibatch's rows.
pub struct ObsBatch {
    pub levels: Tensor,
    pub floats: Tensor,
}

impl ObsBatch {
    /// `rows` (whole observation rows of `shape`, one after another) split by encoding.
    pub fn from_rows(shape: &EnvShape, rows: &[f32], device: Device) -> ObsBatch {
        let n = rows.len() / shape.obs_len().max(1);
        let (nl, nf) = shape.encoded_lens();
        let split = |levels: bool, width: usize| {
            filled([n, width], |out| {
                let mut out = out.iter_mut();
                for row in rows.chunks_exact(shape.obs_len()) {
                    for (part, values) in shape.parts_of(row) {
                        if matches!(part.encoding, Encoding::Levels { .. }) == levels {
                            // The part first: zip stops on it without taking from `out`.
                            for (&v, o) in values.iter().zip(out.by_ref()) {
                                o.write(v);
                            }
                        }
                    }
                }
            })
            .to_device(device)
        };
        ObsBatch { levels: split(true, nl), floats: split(false, nf) }
    }
}

/// A new contiguous `[rows, width]` f32 tensor on the CPU, its storage written in place
/// by `fill`, which must write every value.
fn filled(size: [usize; 2], fill: impl FnOnce(&mut [MaybeUninit<f32>])) -> Tensor {
    let t = Tensor::empty([size[0] as i64, size[1] as i64], (Kind::Float, Device::Cpu));
    let n = size[0] * size[1];
    if n == 0 {
        fill(&mut []);
        return t;
    }
    // SAFETY: `t` was just created, contiguous, of n f32 values on the CPU, and nothing
    // else refers to its storage; the slice (of possibly uninitialised values, hence
    // MaybeUninit) lives only while `fill` runs.
    let data = unsafe { std::slice::from_raw_parts_mut(t.data_ptr() as *mut MaybeUninit<f32>, n) };
    fill(data);
    t
}

/// Masked logits get this instead of −∞: its probability is exactly 0 in f32, and
/// 0 · log p stays 0 in the entropy where −∞ would give NaN.
const MASKED_LOGIT: f64 = -1e9;

/// The deterministic action of a batch: the most probable valid type and its
/// parameter means (`[B]` and `[B, P]`), as the trained policy proposes.
pub fn deterministic_action(heads: &Heads, type_mask: &Tensor) -> (Tensor, Tensor) {
    let kinds = heads.logits.masked_fill(&type_mask.logical_not(), MASKED_LOGIT).argmax(-1, false);
    let (b, p) = (kinds.size()[0], heads.param_mean.size()[2]);
    let index = kinds.view([b, 1, 1]).expand([b, 1, p], false);
    let params = heads.param_mean.gather(1, &index, false).squeeze_dim(1);
    (kinds, params)
}

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PpoConfig {
    pub total_steps: u64,
    pub learning_rate: f64,
    /// Anneal the learning rate linearly to 0 at `total_steps` (see [`RateAnchor`]).
    pub anneal_lr: bool,
    /// Steps per environment per rollout.
    pub num_steps: usize,
    pub num_minibatches: usize,
    pub update_epochs: usize,
    pub gamma: f32,
    pub gae_lambda: f32,
    pub clip_coef: f64,
    /// Clip the value loss around the rollout's values, as CleanRL does by default.
    pub clip_vloss: bool,
    /// Entropy bonus on the type head only: the Gaussian keeps its own log-std.
    pub ent_coef: f64,
    pub vf_coef: f64,
    /// Global gradient-norm clip over all parameters.
    pub max_grad_norm: f64,
    /// Episodes kept for the running mean return and success rate.
    pub stats_window: usize,
}

impl Default for PpoConfig {
    /// CleanRL `ppo.py` defaults (Huang et al. 2022).
    fn default() -> Self {
        PpoConfig {
            total_steps: 500_000,
            learning_rate: 2.5e-4,
            anneal_lr: true,
            num_steps: 128,
            num_minibatches: 4,
            update_epochs: 4,
            gamma: 0.99,
            gae_lambda: 0.95,
            clip_coef: 0.2,
            clip_vloss: true,
            ent_coef: 0.01,
            vf_coef: 0.5,
            max_grad_norm: 0.5,
            stats_window: 100,
        }
    }
}

/// Diagnostics of one update (37 details, item 12).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct UpdateStats {
    pub policy_loss: f64,
    pub value_loss: f64,
    pub entropy: f64,
    pub approx_kl: f64,
    pub clip_fraction: f64,
    pub explained_variance: f64,
    pub learning_rate: f64,
    /// max |ratio − 1| on the first minibatch of the first epoch: 0 unless the
    /// log-probabilities at update time differ from those at rollout time.
    pub first_ratio_deviation: f64,
    /// Where the iteration's wall time went: stepping and observing the environments,
    /// the network's forward passes during the rollout, and the update.
    pub env_s: f64,
    pub forward_s: f64,
    pub update_s: f64,
}

/// Where the annealed learning rate stands: the environment step at which the last
/// update started and the rate it ran at (before any update: step 0 and the configured
/// rate). The update starting at step s runs at `rate · (T − s) / (T − step)`, T the
/// total steps: CleanRL's linear schedule when nothing changes, and when a resumed run
/// is given a larger T the rate goes on falling from where it was, never back up.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RateAnchor {
    pub step: u64,
    pub rate: f64,
}

/// One finished episode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FinishedEpisode {
    pub ret: f32,
    pub success: bool,
}

pub struct Ppo<N: ActorCritic> {
    pub config: PpoConfig,
    pub net: N,
    pub vs: nn::VarStore,
    pub opt: Adam,
    shape: EnvShape,
    rollout: Rollout,
    /// Minibatch shuffles.
    rng: SplitMix64,
    pub global_step: u64,
    pub iteration: u64,
    /// The learning-rate schedule's anchor (saved with checkpoints).
    pub rate_anchor: RateAnchor,
    running_return: Vec<f32>,
    pub recent: VecDeque<FinishedEpisode>,
    pub episodes: u64,
}

/// Samples, log-probabilities and values of a batch, as tensors.
struct Evaluation {
    log_prob: Tensor,
    entropy: Tensor,
}

impl<N: ActorCritic> Ppo<N> {
    /// `vs` must hold `net`'s variables; `seed` drives the minibatch shuffles (seed
    /// tch separately with `tch::manual_seed` for initialisation and sampling).
    pub fn new(config: PpoConfig, vs: nn::VarStore, net: N, shape: EnvShape, num_envs: usize, seed: u64) -> Self {
        // Adam with eps 1e-5 (not the usual 1e-8), as PPO's reference code uses.
        let opt = Adam::new(&vs, config.learning_rate, 1e-5);
        Ppo {
            rollout: Rollout::new(shape.clone(), num_envs, config.num_steps),
            rate_anchor: RateAnchor { step: 0, rate: config.learning_rate },
            config,
            net,
            vs,
            opt,
            shape,
            rng: SplitMix64::new(seed),
            global_step: 0,
            iteration: 0,
            running_return: vec![0.0; num_envs],
            recent: VecDeque::new(),
            episodes: 0,
        }
    }

    pub fn device(&self) -> Device {
        self.vs.device()
    }

    /// The learning rate of the update that starts now (see [`RateAnchor`]).
    pub fn learning_rate(&self) -> f64 {
        if !self.config.anneal_lr {
            return self.config.learning_rate;
        }
        let RateAnchor { step, rate } = self.rate_anchor;
        let total = self.config.total_steps;
        if total <= step {
            return 0.0;
        }
        rate * total.saturating_sub(self.global_step) as f64 / (total - step) as f64
    }

    pub fn mean_return(&self) -> Option<f64> {
        (!self.recent.is_empty())
            .then(|| self.recent.iter().map(|e| e.ret as f64).sum::<f64>() / self.recent.len() as f64)
    }

    pub fn success_rate(&self) -> Option<f64> {
        (!self.recent.is_empty())
            .then(|| self.recent.iter().filter(|e| e.success).count() as f64 / self.recent.len() as f64)
    }

    fn rows(&self, obs: &[f32]) -> ObsBatch {
        ObsBatch::from_rows(&self.shape, obs, self.device())
    }

    fn masks(&self, type_mask: &[bool], param_use: &[bool], rows: usize) -> (Tensor, Tensor) {
        let (k, p) = (self.shape.action_types as i64, self.shape.params as i64);
        let d = self.device();
        let t = Tensor::from_slice(type_mask).view([rows as i64, k]).to_device(d);
        let u = Tensor::from_slice(param_use).view([rows as i64, k, p]).to_kind(Kind::Float).to_device(d);
        (t, u)
    }

    /// Log-probability of (type, raw parameters) and the type head's entropy. The
    /// mask is the one stored with the sample: recomputing it at update time from a
    /// different state would change the distribution and the ratio.
    fn evaluate(
        &self,
        heads: &Heads,
        type_mask: &Tensor,
        param_use: &Tensor,
        kinds: &Tensor,
        params: &Tensor,
    ) -> Evaluation {
        let logits = heads.logits.masked_fill(&type_mask.logical_not(), MASKED_LOGIT);
        let log_p = logits.log_softmax(-1, Kind::Float);
        let entropy = -(log_p.exp() * &log_p).sum_dim_intlist(-1, false, Kind::Float);
        let mut log_prob = log_p.gather(1, &kinds.unsqueeze(1), false).squeeze_dim(1);
        if self.shape.params > 0 {
            let (mean, log_std, used) = self.chosen(heads, param_use, kinds);
            let z = (params - mean) / log_std.exp();
            let normal = z.square() * -0.5 - log_std - 0.5 * (2.0 * std::f64::consts::PI).ln();
            log_prob += (normal * used).sum_dim_intlist(-1, false, Kind::Float);
        }
        Evaluation { log_prob, entropy }
    }

    /// The chosen type's parameter means, log-stds and use flags, `[B, P]` each.
    fn chosen(&self, heads: &Heads, param_use: &Tensor, kinds: &Tensor) -> (Tensor, Tensor, Tensor) {
        let b = kinds.size()[0];
        let p = self.shape.params as i64;
        let index = kinds.view([b, 1, 1]).expand([b, 1, p], false);
        let mean = heads.param_mean.gather(1, &index, false).squeeze_dim(1);
        let used = param_use.gather(1, &index, false).squeeze_dim(1);
        let log_std = heads.param_log_std.index_select(0, kinds);
        (mean, log_std, used)
    }

    /// One rollout of `num_steps` steps of every environment, then the update.
    pub fn iterate(&mut self, env: &mut impl VecEnvironment) -> UpdateStats {
        self.iteration += 1;
        let lr = self.learning_rate();
        self.rate_anchor = RateAnchor { step: self.global_step, rate: lr };
        self.opt.set_lr(lr);
        let started = Instant::now();
        let (last_values, env_time) = self.collect(env);
        let collected = Instant::now();
        let mut stats = self.update(&last_values);
        stats.learning_rate = lr;
        stats.env_s = env_time.as_secs_f64();
        stats.forward_s = (collected - started).saturating_sub(env_time).as_secs_f64();
        stats.update_s = collected.elapsed().as_secs_f64();
        stats
    }

    /// Fills the rollout; returns V of the observations after its last step and the
    /// time spent in the environments.
    fn collect(&mut self, env: &mut impl VecEnvironment) -> (Vec<f32>, Duration) {
        let _guard = tch::no_grad_guard();
        let e = env.num_envs();
        let (l, k, p) = (self.shape.obs_len(), self.shape.action_types, self.shape.params);
        let mut obs = vec![0f32; e * l];
        let mut type_mask = vec![false; e * k];
        let mut param_use = vec![false; e * k * p];
        let mut final_obs = vec![0f32; e * l];
        let mut out = vec![Outcome::default(); e];
        self.rollout.clear();
        let mut env_time = Duration::ZERO;
        for _ in 0..self.config.num_steps {
            let t0 = Instant::now();
            env.observe(&mut obs, &mut type_mask, &mut param_use);
            env_time += t0.elapsed();
            // Stored (in parallel) before the forward pass, not after it: libtorch's worker
            // threads spin for a while after each of its operations and take a core from
            // parallel work that follows them on two cores (docs/training.md).
            self.rollout.push_observations(&obs, &type_mask, &param_use);
            let x = self.rows(&obs);
            let (tm, pu) = self.masks(&type_mask, &param_use, e);
            let heads = self.net.forward(&x);
            let logits = heads.logits.masked_fill(&tm.logical_not(), MASKED_LOGIT);
            let kinds = logits.softmax(-1, Kind::Float).multinomial(1, true).squeeze_dim(1);
            let params = if p > 0 {
                let (mean, log_std, _) = self.chosen(&heads, &pu, &kinds);
                &mean + log_std.exp() * mean.randn_like()
            } else {
                Tensor::zeros([e as i64, 0], (Kind::Float, self.device()))
            };
            let ev = self.evaluate(&heads, &tm, &pu, &kinds, &params);
            let kinds_v: Vec<i64> = Vec::try_from(&kinds.to_device(Device::Cpu)).expect("kinds");
            let kinds_v: Vec<usize> = kinds_v.into_iter().map(|x| x as usize).collect();
            let params_v: Vec<f32> = Vec::try_from(&params.to_device(Device::Cpu).flatten(0, -1)).expect("params");
            let logp_v: Vec<f32> = Vec::try_from(&ev.log_prob.to_device(Device::Cpu)).expect("log_prob");
            let value_v: Vec<f32> = Vec::try_from(&heads.value.to_device(Device::Cpu)).expect("value");
            for i in 0..e {
                self.rollout.push_action(kinds_v[i], &params_v[i * p..(i + 1) * p], logp_v[i], value_v[i]);
            }
            let t0 = Instant::now();
            env.step(&kinds_v, &params_v, &mut out, &mut final_obs);
            env_time += t0.elapsed();
            let bootstrap = self.truncation_values(&out, &final_obs);
            for (i, o) in out.iter().enumerate() {
                self.running_return[i] += o.reward;
                if o.ended() {
                    self.finish_episode(FinishedEpisode { ret: self.running_return[i], success: o.success });
                    self.running_return[i] = 0.0;
                }
                self.rollout.push_outcome(o.reward + self.config.gamma * bootstrap[i], o.ended());
            }
            self.global_step += e as u64;
        }
        let t0 = Instant::now();
        env.observe(&mut obs, &mut type_mask, &mut param_use);
        env_time += t0.elapsed();
        let last = self.net.forward(&self.rows(&obs)).value;
        (Vec::try_from(&last.to_device(Device::Cpu)).expect("values"), env_time)
    }

    /// V(final observation) for truncated episodes (0 elsewhere): a time limit the
    /// observation does not show is not a terminal state (Pardo et al. 2018), so the
    /// return goes on in value, as Stable-Baselines3 does; CleanRL treats it as one.
    fn truncation_values(&self, out: &[Outcome], final_obs: &[f32]) -> Vec<f32> {
        let l = self.shape.obs_len();
        let truncated: Vec<usize> = (0..out.len()).filter(|&i| out[i].truncated).collect();
        let mut values = vec![0f32; out.len()];
        if truncated.is_empty() {
            return values;
        }
        let rows: Vec<f32> = truncated.iter().flat_map(|&i| final_obs[i * l..(i + 1) * l].iter().copied()).collect();
        let v: Vec<f32> =
            Vec::try_from(&self.net.forward(&self.rows(&rows)).value.to_device(Device::Cpu)).expect("values");
        for (&i, v) in truncated.iter().zip(v) {
            values[i] = v;
        }
        values
    }

    fn finish_episode(&mut self, e: FinishedEpisode) {
        self.episodes += 1;
        self.recent.push_back(e);
        while self.recent.len() > self.config.stats_window {
            self.recent.pop_front();
        }
    }

    fn update(&mut self, last_values: &[f32]) -> UpdateStats {
        let r = &self.rollout;
        let (advantages, returns) =
            gae(&r.rewards, &r.values, &r.ends, last_values, self.config.gamma, self.config.gae_lambda);
        let n = r.len();
        let mb = (n / self.config.num_minibatches).max(1);
        let mut stats = UpdateStats::default();
        let mut count = 0.0;
        let mut order: Vec<usize> = (0..n).collect();
        let clip = self.config.clip_coef;
        for epoch in 0..self.config.update_epochs {
            // A fresh permutation per epoch, split: every sample once per epoch.
            shuffle(&mut order, &mut self.rng);
            for (m, indices) in order.chunks(mb).enumerate() {
                let batch = self.rollout.batch(indices);
                let rows = indices.len();
                let t = self.tensors(&self.rollout, &batch, indices);
                let adv = gather(&advantages, indices, self.device());
                let ret = gather(&returns, indices, self.device());
                let heads = self.net.forward(&t.obs);
                let ev = self.evaluate(&heads, &t.type_mask, &t.param_use, &t.kinds, &t.params);
                let log_ratio = &ev.log_prob - &t.old_log_prob;
                let ratio = log_ratio.exp();
                if epoch == 0 && m == 0 {
                    stats.first_ratio_deviation = f64::try_from((&ratio - 1.0).abs().max()).expect("ratio");
                }
                let adv = if rows > 1 { (&adv - adv.mean(Kind::Float)) / (adv.std(true) + 1e-8) } else { adv };
                let pg = (-&adv * &ratio).max_other(&(-&adv * ratio.clamp(1.0 - clip, 1.0 + clip))).mean(Kind::Float);
                let value = &heads.value;
                let v_loss = if self.config.clip_vloss {
                    let clipped = &t.old_value + (value - &t.old_value).clamp(-clip, clip);
                    (value - &ret).square().max_other(&(clipped - &ret).square()).mean(Kind::Float) * 0.5
                } else {
                    (value - &ret).square().mean(Kind::Float) * 0.5
                };
                let entropy = ev.entropy.mean(Kind::Float);
                let loss = &pg - &entropy * self.config.ent_coef + &v_loss * self.config.vf_coef;
                self.opt.backward_step_clip_norm(&loss, self.config.max_grad_norm);
                let _guard = tch::no_grad_guard();
                let scalar = |x: &Tensor| f64::try_from(x).expect("scalar");
                stats.policy_loss += scalar(&pg);
                stats.value_loss += scalar(&v_loss);
                stats.entropy += scalar(&entropy);
                stats.approx_kl += scalar(&((&ratio - 1.0) - &log_ratio).mean(Kind::Float));
                stats.clip_fraction += scalar(&(&ratio - 1.0).abs().gt(clip).to_kind(Kind::Float).mean(Kind::Float));
                count += 1.0;
            }
        }
        stats.policy_loss /= count;
        stats.value_loss /= count;
        stats.entropy /= count;
        stats.approx_kl /= count;
        stats.clip_fraction /= count;
        stats.explained_variance = explained_variance(&self.rollout.values, &returns);
        stats
    }

    /// Behaviour cloning on `demos` (an expert's actions, each stored with its
    /// observation, masks and the step's reward): one pass of minibatches of
    /// `minibatch` samples in a fresh order at `learning_rate`, minimising the negative
    /// log-likelihood of the expert's type and of the parameters that type uses (the
    /// log-probability PPO's ratio is made of), plus `vf_coef` times the value head's
    /// squared error against the demonstrations' discounted returns, so that a PPO run
    /// after it starts with a critic. Returns the pass's mean negative log-likelihood.
    /// `returns` holds a return per sample.
    pub fn clone_pass(&mut self, demos: &Rollout, returns: &[f32], minibatch: usize, learning_rate: f64) -> f64 {
        self.opt.set_lr(learning_rate);
        let mut order: Vec<usize> = (0..demos.len()).collect();
        shuffle(&mut order, &mut self.rng);
        let (mut total, mut count) = (0.0, 0usize);
        for indices in order.chunks(minibatch.max(1)) {
            let batch = demos.batch(indices);
            let t = self.tensors(demos, &batch, indices);
            let heads = self.net.forward(&t.obs);
            let ev = self.evaluate(&heads, &t.type_mask, &t.param_use, &t.kinds, &t.params);
            let nll = -ev.log_prob.mean(Kind::Float);
            let ret = gather(returns, indices, self.device());
            let v_loss = (&heads.value - ret).square().mean(Kind::Float) * 0.5;
            let loss = &nll + v_loss * self.config.vf_coef;
            self.opt.backward_step_clip_norm(&loss, self.config.max_grad_norm);
            total += f64::try_from(&nll).expect("scalar") * indices.len() as f64;
            count += indices.len();
        }
        total / count.max(1) as f64
    }

    /// The mean negative log-likelihood of `demos` under the network, without training.
    pub fn clone_loss(&self, demos: &Rollout, minibatch: usize) -> f64 {
        let _guard = tch::no_grad_guard();
        let order: Vec<usize> = (0..demos.len()).collect();
        let mut total = 0.0;
        for indices in order.chunks(minibatch.max(1)) {
            let batch = demos.batch(indices);
            let t = self.tensors(demos, &batch, indices);
            let heads = self.net.forward(&t.obs);
            let ev = self.evaluate(&heads, &t.type_mask, &t.param_use, &t.kinds, &t.params);
            total += f64::try_from(ev.log_prob.sum(Kind::Float)).expect("scalar");
        }
        -total / demos.len().max(1) as f64
    }

    /// The samples at `indices` of `rollout` (their `b`) as tensors on the device.
    fn tensors(&self, rollout: &Rollout, b: &Batch, indices: &[usize]) -> BatchTensors {
        let d = self.device();
        let rows = indices.len();
        let (type_mask, param_use) = self.masks(&b.type_masks, &b.param_use, rows);
        let kinds: Vec<i64> = b.kinds.iter().map(|&k| k as i64).collect();
        let (nl, nf) = self.shape.encoded_lens();
        // Both parts are written in one call: build the level tensor and write the floats
        // into a second one from inside it.
        let mut floats = None;
        let levels = filled([rows, nl], |levels| {
            floats = Some(filled([rows, nf], |floats| rollout.observations_into(indices, levels, floats)));
        });
        let floats = floats.expect("written with the levels");
        BatchTensors {
            obs: ObsBatch { levels: levels.to_device(d), floats: floats.to_device(d) },
            type_mask,
            param_use,
            kinds: Tensor::from_slice(&kinds).to_device(d),
            params: Tensor::from_slice(&b.params).view([rows as i64, self.shape.params as i64]).to_device(d),
            old_log_prob: Tensor::from_slice(&b.log_probs).to_device(d),
            old_value: Tensor::from_slice(&b.values).to_device(d),
        }
    }
}

struct BatchTensors {
    obs: ObsBatch,
    type_mask: Tensor,
    param_use: Tensor,
    kinds: Tensor,
    params: Tensor,
    old_log_prob: Tensor,
    old_value: Tensor,
}

fn gather(v: &[f32], indices: &[usize], device: Device) -> Tensor {
    let picked: Vec<f32> = indices.iter().map(|&i| v[i]).collect();
    Tensor::from_slice(&picked).to_device(device)
}

/// Fisher–Yates with the seeded generator: the same seed, the same minibatches.
fn shuffle(v: &mut [usize], rng: &mut SplitMix64) {
    for i in (1..v.len()).rev() {
        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
        v.swap(i, j);
    }
}

/// 1 − Var(returns − values) / Var(returns): how much of the return the critic explains.
pub fn explained_variance(values: &[f32], returns: &[f32]) -> f64 {
    let var = |x: &mut dyn Iterator<Item = f64>| {
        let v: Vec<f64> = x.collect();
        let m = v.iter().sum::<f64>() / v.len().max(1) as f64;
        v.iter().map(|a| (a - m).powi(2)).sum::<f64>() / v.len().max(1) as f64
    };
    let var_y = var(&mut returns.iter().map(|&r| r as f64));
    if var_y == 0.0 {
        return f64::NAN;
    }
    1.0 - var(&mut returns.iter().zip(values).map(|(&r, &v)| (r - v) as f64)) / var_y
}

#[cfg(test)]
mod tests {
    use super::super::interleaved_shape;
    use super::*;

    /// Parts of both encodings, interleaved: each tensor holds its parts in order,
    /// row after row, every value in place.
    #[test]
    fn a_batch_splits_rows_by_encoding_in_part_order() {
        let rows: Vec<f32> = (0..16).map(|v| v as f32).collect();
        let batch = ObsBatch::from_rows(&interleaved_shape(), &rows, Device::Cpu);
        let values = |t: &Tensor| (t.size(), Vec::<f32>::try_from(t.flatten(0, -1)).unwrap());
        assert_eq!(values(&batch.levels), (vec![2, 5], vec![2.0, 3.0, 4.0, 6.0, 7.0, 10.0, 11.0, 12.0, 14.0, 15.0]));
        assert_eq!(values(&batch.floats), (vec![2, 3], vec![0.0, 1.0, 5.0, 8.0, 9.0, 13.0]));
    }

    #[test]
    fn shuffled_minibatches_cover_every_sample_once_per_epoch() {
        let mut order: Vec<usize> = (0..512).collect();
        let mut rng = SplitMix64::new(5);
        shuffle(&mut order, &mut rng);
        assert_ne!(order, (0..512).collect::<Vec<_>>());
        let mut seen: Vec<usize> = order.chunks(128).flatten().copied().collect();
        seen.sort();
        assert_eq!(seen, (0..512).collect::<Vec<_>>());
    }
}
