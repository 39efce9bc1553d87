//! The risk environment ([`riskrl_advise::env`]) seen through the learner's [`VecEnvironment`]
//! trait: one flat observation row per environment (grids, TCP rows, action tokens),
//! the valid action types and, per type, the parameters that type uses now.
//!
//! **Truncation.** The environment ends an episode after `max_actions` actions. The
//! action tokens in the observation show how many were taken, so the limit is part
//! of the state: that end is reported as a termination (value 0), not as a time-limit
//! truncation to bootstrap (Pardo et al., "Time limits in reinforcement learning",
//! ICML 2018, §3: a limit the agent observes is a terminal state).

use std::sync::Arc;

use super::{Encoding, EnvShape, ObsPart, Outcome, VecEnvironment};
use riskrl_advise::env::{ACTION_TYPES, Action, ActionType, Env, EnvSpec, Step, VecEnv};
use riskrl_core::rng::SplitMix64;

/// Every grid channel is 0/1 or a risk level k/5: one byte per value in the rollout.
const GRID_LEVELS: u8 = 5;
/// Parameters per action.
const PARAMS: usize = 3;

/// Environments over a training set of one or more cells with the same observation
/// sizes. Environment i starts on cell i mod (number of cells); every later episode
/// runs on a cell drawn uniformly from the set, so that each environment sees every
/// cell and a rollout mixes them whatever their count beside the environments'.
pub struct RiskVecEnv {
    pub inner: VecEnv,
    specs: Vec<Arc<EnvSpec>>,
    /// Draws the cell of each new episode (seeded: the same run, the same draws).
    draws: SplitMix64,
    sizes: [usize; 4],
    steps: Vec<Step>,
    actions: Vec<Action>,
}

impl RiskVecEnv {
    /// # Errors
    /// When the cells' observations differ in size (frames, grid, TCP zones or
    /// `max_actions`): one policy cannot read both. The message names the two cells.
    pub fn new(specs: &[Arc<EnvSpec>], num_envs: usize, seed: u64) -> Result<RiskVecEnv, String> {
        let first = specs.first().ok_or("no cell to train on")?;
        let sizes = first.observation_sizes();
        if let Some(other) = specs.iter().find(|s| s.observation_sizes() != sizes) {
            return Err(format!(
                "cells {} and {} give observations of different sizes (frames, grid, measures.max_actions or \
                 measures.tcp_zone.max_zones differ); train them apart",
                riskrl_core::text::quote(&first.cell.file.name),
                riskrl_core::text::quote(&other.cell.file.name)
            ));
        }
        let envs = (0..num_envs).map(|i| Env::new(specs[i % specs.len()].clone())).collect();
        Ok(RiskVecEnv {
            inner: VecEnv { envs },
            specs: specs.to_vec(),
            draws: SplitMix64::new(seed ^ 0xCE11_D2A7),
            sizes,
            steps: vec![
                Step { reward: 0.0, terminated: false, truncated: false, success: false, rejected: false };
                num_envs
            ],
            actions: vec![Action { kind: ActionType::End, p: [0.0; PARAMS] }; num_envs],
        })
    }

    /// The cell each environment's current episode runs on (indices into the set).
    #[cfg(test)]
    fn cells_now(&self) -> Vec<usize> {
        self.inner.envs.iter().map(|e| self.specs.iter().position(|s| Arc::ptr_eq(s, e.spec())).unwrap_or(0)).collect()
    }

    /// The observation layout of these cells.
    pub fn shape_of(sizes: [usize; 4]) -> EnvShape {
        EnvShape {
            observation: vec![
                ObsPart { name: "grids", len: sizes[0], encoding: Encoding::Levels { steps: GRID_LEVELS } },
                ObsPart { name: "tcp", len: sizes[1], encoding: Encoding::Float },
                ObsPart { name: "actions", len: sizes[2], encoding: Encoding::Float },
            ],
            action_types: ACTION_TYPES.len(),
            params: PARAMS,
        }
    }
}

/// Writes one environment's observation row, type mask and parameter use. The mask
/// goes to the learner as the type mask, not into the row.
pub fn observe_one(env: &Env, sizes: [usize; 4], obs: &mut [f32], type_mask: &mut [bool], param_use: &mut [bool]) {
    let (grids, rest) = obs.split_at_mut(sizes[0]);
    let (tcp, actions) = rest.split_at_mut(sizes[1]);
    let mut mask = [0f32; ACTION_TYPES.len()];
    env.observe(grids, tcp, actions, &mut mask);
    for (k, kind) in ActionType::ALL.into_iter().enumerate() {
        type_mask[k] = mask[k] > 0.0;
        param_use[k * PARAMS..(k + 1) * PARAMS].copy_from_slice(&env.params_used(kind));
    }
}

/// The environment's step as the learner's outcome: the `max_actions` limit is a
/// termination (see the module comment).
pub fn outcome(step: &Step) -> Outcome {
    Outcome {
        reward: step.reward as f32,
        terminated: step.terminated || step.truncated,
        truncated: false,
        success: step.success,
    }
}

impl VecEnvironment for RiskVecEnv {
    fn shape(&self) -> EnvShape {
        RiskVecEnv::shape_of(self.sizes)
    }

    fn num_envs(&self) -> usize {
        self.inner.envs.len()
    }

    fn observe(&self, obs: &mut [f32], type_mask: &mut [bool], param_use: &mut [bool]) {
        let l = self.sizes[0] + self.sizes[1] + self.sizes[2];
        let k = ACTION_TYPES.len();
        for (i, env) in self.inner.envs.iter().enumerate() {
            observe_one(
                env,
                self.sizes,
                &mut obs[i * l..(i + 1) * l],
                &mut type_mask[i * k..(i + 1) * k],
                &mut param_use[i * k * PARAMS..(i + 1) * k * PARAMS],
            );
        }
    }

    fn step(&mut self, kinds: &[usize], params: &[f32], out: &mut [Outcome], _final_obs: &mut [f32]) {
        for (i, a) in self.actions.iter_mut().enumerate() {
            *a = Action::decode(kinds[i], &params[i * PARAMS..(i + 1) * PARAMS]);
        }
        self.inner.step(&self.actions, &mut self.steps);
        for ((o, s), env) in out.iter_mut().zip(&self.steps).zip(&mut self.inner.envs) {
            *o = outcome(s);
            // The step has already reset a finished episode on its own cell.
            if o.terminated && self.specs.len() > 1 {
                let next = (self.draws.next_u64() % self.specs.len() as u64) as usize;
                env.reset_to(&self.specs[next]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rollout::Rollout;
    use riskrl_advise::env::ACTION_TOKEN;
    use riskrl_advise::env::EnvConfig;
    use riskrl_core::cell::Cell;

    fn spec() -> Arc<EnvSpec> {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/workspace-sharing/cell.yaml");
        let cell = Cell::load(&path).unwrap();
        Arc::new(EnvSpec::new(&cell, EnvConfig { frames: 4, rows: 8, cols: 8, surface_points: 100 }).unwrap())
    }

    #[test]
    fn observations_masks_and_parameter_use_round_trip_through_the_rollout() {
        let spec = spec();
        let mut env = RiskVecEnv::new(std::slice::from_ref(&spec), 2, 0).unwrap();
        let shape = env.shape();
        let (l, k, p) = (shape.obs_len(), shape.action_types, shape.params);
        let mut obs = vec![0f32; 2 * l];
        let (mut tm, mut pu) = (vec![false; 2 * k], vec![false; 2 * k * p]);
        let mut out = vec![Outcome::default(); 2];
        // Env 0 opens a zone (P+ then uses xyz), env 1 a fence (P+ uses xy).
        env.step(&[2, 0], &[0.1, 0.2, 0.3, -0.5, 0.5, 9.0], &mut out, &mut []);
        env.observe(&mut obs, &mut tm, &mut pu);
        let point = 3 * p;
        assert_eq!(&pu[point..point + 3], [true; 3]);
        assert_eq!(&pu[k * p + point..k * p + point + 3], [true, true, false]);
        assert!(tm[3] && !tm[4], "zone open: P+ valid, END not");
        // The action token carries the clipped parameter.
        let token = &obs[l + spec.observation_sizes()[0] + spec.observation_sizes()[1]..][..ACTION_TOKEN];
        assert_eq!(token, [1.0, 0.0, 0.0, 0.0, 0.0, -0.5, 0.5, 1.0]);
        let mut rollout = Rollout::new(shape, 2, 1);
        rollout.push_observations(&obs, &tm, &pu);
        for _ in 0..2 {
            rollout.push_action(3, &[0.0; 3], 0.0, 0.0);
        }
        let batch = rollout.batch(&[0, 1]);
        assert_eq!(
            rollout.observations(&[0, 1]).iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            obs.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
        assert_eq!(batch.type_masks, tm);
        assert_eq!(batch.param_use, pu);
    }

    #[test]
    fn the_action_limit_is_a_termination() {
        let s = Step { reward: -0.5, terminated: false, truncated: true, success: false, rejected: true };
        let o = outcome(&s);
        assert!(o.terminated && !o.truncated && !o.success);
        assert_eq!(o.reward, -0.5);
    }

    /// Each environment starts on cell i mod N, then draws a cell per episode: over
    /// many END-at-once episodes every environment runs every cell, the draws are the
    /// same for the same seed, and another seed draws otherwise.
    #[test]
    fn every_environment_draws_every_cell_of_the_training_set() {
        let a = spec();
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/direct-collaboration/cell.yaml");
        let b = Arc::new(EnvSpec::new(&Cell::load(&path).unwrap(), a.config).unwrap());
        let specs = [a.clone(), b.clone(), a.clone()];
        let history = |seed: u64| {
            let mut env = RiskVecEnv::new(&specs, 2, seed).unwrap();
            let mut out = vec![Outcome::default(); 2];
            let mut seen = vec![env.cells_now()];
            for _ in 0..40 {
                env.step(&[4, 4], &[0.0; 6], &mut out, &mut []);
                assert!(out.iter().all(|o| o.terminated), "END ends the episode");
                seen.push(env.cells_now());
            }
            seen
        };
        let seen = history(7);
        assert_eq!(seen[0], [0, 1], "the first episodes run cell i mod N");
        for e in 0..2 {
            let cells: std::collections::BTreeSet<usize> = seen.iter().map(|now| now[e]).collect();
            // Indices 0 and 2 are the same spec: `cells_now` names the first of them.
            assert_eq!(cells.into_iter().collect::<Vec<_>>(), [0, 1], "environment {e}");
        }
        assert_eq!(history(7), seen);
        assert_ne!(history(8), seen);
    }

    #[test]
    fn cells_with_different_observations_are_refused() {
        let a = spec();
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/workspace-sharing/cell.yaml");
        let mut cell = Cell::load(&path).unwrap();
        cell.file.measures.max_actions = 8;
        let b = Arc::new(EnvSpec::new(&cell, a.config).unwrap());
        let e = RiskVecEnv::new(&[a, b], 2, 0).err().unwrap();
        assert!(e.contains("different sizes"), "{e}");
    }
}

#[cfg(test)]
mod ppo_tests {
    use super::*;
    use crate::policy::{ObsDims, PolicyConfig, RiskPolicy};
    use crate::ppo::{Ppo, PpoConfig};
    use riskrl_advise::env::{ACTION_TOKEN, EnvConfig};
    use riskrl_core::cell::Cell;

    /// PPO's ratio on the hybrid action: a masked type and Gaussian parameters, of
    /// which only those the sampled type uses (its `param_use` row) enter the
    /// log-probability. At the first minibatch of the first epoch nothing has been
    /// updated yet, so the ratio is 1 up to float rounding (the rollout evaluates 4
    /// rows at a time, the update 32, and libtorch's kernels sum in a batch-size
    /// dependent order). A mask or parameter-use row not stored with its sample, or a
    /// parameter counted for a type that does not use it, shows as 1e-3 or more.
    #[test]
    fn ratio_is_one_on_the_first_minibatch_of_the_hybrid_risk_environment() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/tiny-aisle/cell.yaml");
        let cell = Cell::load(&path).unwrap();
        let spec =
            Arc::new(EnvSpec::new(&cell, EnvConfig { frames: 2, rows: 8, cols: 8, surface_points: 50 }).unwrap());
        let mut env = RiskVecEnv::new(std::slice::from_ref(&spec), 4, 0).unwrap();
        let shape = env.shape();
        assert_eq!((shape.action_types, shape.params), (5, 3));
        let sizes = spec.observation_sizes();
        let dims = ObsDims {
            frames: 2,
            channels: riskrl_advise::env::CHANNELS.len(),
            rows: 8,
            cols: 8,
            tcp_width: spec.tcp_width(),
            max_actions: sizes[2] / ACTION_TOKEN,
            action_token: ACTION_TOKEN,
            types: 5,
            params: PARAMS,
        };
        tch::manual_seed(11);
        let vs = tch::nn::VarStore::new(tch::Device::Cpu);
        let net = RiskPolicy::new(&vs.root(), dims, PolicyConfig { d_model: 32, ffn: 64, ..Default::default() });
        let config = PpoConfig { num_steps: 32, ..PpoConfig::default() };
        let mut ppo = Ppo::new(config, vs, net, shape, 4, 11);
        for _ in 0..3 {
            let s = ppo.iterate(&mut env);
            assert!(
                s.first_ratio_deviation <= 1e-5,
                "log-probs at update differ from rollout: {}",
                s.first_ratio_deviation
            );
            assert!(s.policy_loss.is_finite() && s.value_loss.is_finite());
        }
        // The parameters' part ran: every type but END uses two or three of them, and
        // had END alone been drawn each of the 3 × 32 × 4 steps would end an episode.
        assert!(ppo.episodes < 3 * 32 * 4, "{} episodes", ppo.episodes);
    }
}
