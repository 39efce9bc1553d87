//! CartPole: the cart-pole balancing task of Barto, Sutton & Anderson (1983), with the
//! constants, Euler integration, termination bounds and 500-step limit of Gymnasium's
//! CartPole-v1, so that PPO here can be compared with other implementations.

use super::{Encoding, EnvShape, ObsPart, Outcome, VecEnvironment};
use riskrl_core::rng::SplitMix64;

const GRAVITY_MPS2: f64 = 9.8;
const CART_MASS_KG: f64 = 1.0;
const POLE_MASS_KG: f64 = 0.1;
/// Half the pole's length.
const POLE_HALF_LENGTH_M: f64 = 0.5;
const FORCE_N: f64 = 10.0;
const TIME_STEP_S: f64 = 0.02;
/// Episode over beyond ±12°.
const ANGLE_LIMIT_RAD: f64 = 12.0 * 2.0 * std::f64::consts::PI / 360.0;
const POSITION_LIMIT_M: f64 = 2.4;
/// CartPole-v1's time limit: an episode that lasts this long is truncated.
pub const MAX_STEPS: u32 = 500;

/// One cart-pole: x, ẋ, θ, θ̇.
#[derive(Debug, Clone, PartialEq)]
pub struct CartPole {
    pub state: [f64; 4],
    pub steps: u32,
}

impl CartPole {
    /// Every state variable uniform in ±0.05, as Gymnasium resets.
    pub fn reset(&mut self, rng: &mut SplitMix64) {
        for s in &mut self.state {
            *s = rng.next_f64() * 0.1 - 0.05;
        }
        self.steps = 0;
    }

    /// Push left (0) or right (1) for one time step; reward 1 for every step taken,
    /// the failing one included.
    pub fn step(&mut self, push_right: bool) -> Outcome {
        let [x, x_dot, theta, theta_dot] = self.state;
        let force = if push_right { FORCE_N } else { -FORCE_N };
        let total_mass = CART_MASS_KG + POLE_MASS_KG;
        let pole_moment = POLE_MASS_KG * POLE_HALF_LENGTH_M;
        let (sin, cos) = theta.sin_cos();
        let temp = (force + pole_moment * theta_dot * theta_dot * sin) / total_mass;
        let theta_acc = (GRAVITY_MPS2 * sin - cos * temp)
            / (POLE_HALF_LENGTH_M * (4.0 / 3.0 - POLE_MASS_KG * cos * cos / total_mass));
        let x_acc = temp - pole_moment * theta_acc * cos / total_mass;
        self.state = [
            x + TIME_STEP_S * x_dot,
            x_dot + TIME_STEP_S * x_acc,
            theta + TIME_STEP_S * theta_dot,
            theta_dot + TIME_STEP_S * theta_acc,
        ];
        self.steps += 1;
        let terminated = self.state[0].abs() > POSITION_LIMIT_M || self.state[2].abs() > ANGLE_LIMIT_RAD;
        let truncated = !terminated && self.steps >= MAX_STEPS;
        Outcome { reward: 1.0, terminated, truncated, success: truncated }
    }

    fn write(&self, row: &mut [f32]) {
        for (o, s) in row.iter_mut().zip(self.state) {
            *o = s as f32;
        }
    }
}

/// Several cart-poles with one seeded generator for their resets.
pub struct CartPoleVec {
    pub envs: Vec<CartPole>,
    rng: SplitMix64,
}

impl CartPoleVec {
    pub fn new(count: usize, seed: u64) -> CartPoleVec {
        let mut rng = SplitMix64::new(seed);
        let envs = (0..count)
            .map(|_| {
                let mut e = CartPole { state: [0.0; 4], steps: 0 };
                e.reset(&mut rng);
                e
            })
            .collect();
        CartPoleVec { envs, rng }
    }
}

impl VecEnvironment for CartPoleVec {
    fn shape(&self) -> EnvShape {
        EnvShape {
            observation: vec![ObsPart { name: "state", len: 4, encoding: Encoding::Float }],
            action_types: 2,
            params: 0,
        }
    }

    fn num_envs(&self) -> usize {
        self.envs.len()
    }

    fn observe(&self, obs: &mut [f32], type_mask: &mut [bool], _param_use: &mut [bool]) {
        for (e, row) in self.envs.iter().zip(obs.chunks_exact_mut(4)) {
            e.write(row);
        }
        type_mask.fill(true);
    }

    fn step(&mut self, kinds: &[usize], _params: &[f32], out: &mut [Outcome], final_obs: &mut [f32]) {
        for (i, e) in self.envs.iter_mut().enumerate() {
            out[i] = e.step(kinds[i] == 1);
            if out[i].truncated {
                e.write(&mut final_obs[i * 4..(i + 1) * 4]);
            }
            if out[i].ended() {
                e.reset(&mut self.rng);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn always_pushing_one_way_falls_within_a_few_dozen_steps() {
        let mut rng = SplitMix64::new(3);
        let mut e = CartPole { state: [0.0; 4], steps: 0 };
        e.reset(&mut rng);
        let mut steps = 0;
        while !e.step(true).terminated {
            steps += 1;
            assert!(steps < 100, "a constant push must tip the pole");
        }
        assert!(steps > 5);
    }

    #[test]
    fn first_step_matches_the_classic_equations() {
        // At rest and upright (θ = 0, θ̇ = 0): θ̈ = −(F/M)/(l(4/3 − m/M)) and
        // ẍ = (F − m·l·θ̈)/M with M the total mass; Euler moves the velocities only.
        let mut e = CartPole { state: [0.0; 4], steps: 0 };
        e.step(true);
        let theta_acc = -(FORCE_N / 1.1) / (0.5 * (4.0 / 3.0 - 0.1 / 1.1));
        let x_acc = FORCE_N / 1.1 - 0.05 * theta_acc / 1.1;
        assert_eq!(e.state[0], 0.0);
        assert!((e.state[1] - 0.02 * x_acc).abs() < 1e-12);
        assert!((e.state[3] - 0.02 * theta_acc).abs() < 1e-12);
    }

    #[test]
    fn a_balanced_pole_is_truncated_at_the_time_limit_and_reports_its_final_state() {
        let mut v = CartPoleVec::new(1, 1);
        v.envs[0].state = [0.0; 4];
        v.envs[0].steps = MAX_STEPS - 1;
        let mut out = [Outcome::default()];
        let mut fin = [9.0f32; 4];
        // A push from exact rest moves the cart but keeps it within the bounds.
        v.step(&[1], &[], &mut out, &mut fin);
        assert!(out[0].truncated && !out[0].terminated);
        assert_eq!(fin[0], 0.0);
        assert!(fin[1] > 0.0);
        assert_eq!(v.envs[0].steps, 0, "reset after the end");
    }
}

#[cfg(test)]
mod ppo_tests {
    use super::*;
    use crate::mlp::MlpActorCritic;
    use crate::ppo::{Ppo, PpoConfig};

    fn ppo(seed: u64) -> (Ppo<MlpActorCritic>, CartPoleVec) {
        tch::manual_seed(seed as i64);
        let env = CartPoleVec::new(4, seed);
        let shape = env.shape();
        let vs = tch::nn::VarStore::new(tch::Device::Cpu);
        let net = MlpActorCritic::new(&vs.root(), shape.obs_len(), shape.action_types, shape.params, 64);
        (Ppo::new(PpoConfig::default(), vs, net, shape, 4, seed), env)
    }

    #[test]
    fn ratio_is_exactly_one_on_the_first_minibatch_of_the_first_epoch() {
        // Exactly 1 up to f32 rounding: the rollout evaluates 4 rows at a time, the
        // update 128, and libtorch's matrix kernels sum in a batch-size-dependent
        // order (a few ulps). A stale log-prob, a mask not re-applied or a parameter
        // counted for a type that does not use it shows as 1e-3 or more.
        let (mut ppo, mut env) = ppo(7);
        for _ in 0..3 {
            let s = ppo.iterate(&mut env);
            assert!(
                s.first_ratio_deviation <= 1e-6,
                "log-probs at update differ from rollout: {}",
                s.first_ratio_deviation
            );
            assert!(s.policy_loss.is_finite() && s.value_loss.is_finite());
        }
    }

    #[test]
    fn every_update_of_a_run_learns_when_the_steps_are_no_multiple_of_the_batch() {
        // 4 environments × 128 steps = 512 a batch; 1025 steps take 3 updates. The
        // rate falls linearly to 0 at 1025 steps: 2.5e-4 · (1025 − s) / 1025 at the
        // update starting at step s = 0, 512, 1024.
        let (mut ppo, mut env) = ppo(2);
        ppo.config.total_steps = 1025;
        let mut rates = Vec::new();
        while ppo.global_step < ppo.config.total_steps {
            rates.push(ppo.iterate(&mut env).learning_rate);
        }
        let expected = [0usize, 512, 1024].map(|s| 2.5e-4 * (1025 - s) as f64 / 1025.0);
        assert_eq!(rates.len(), 3);
        for (got, want) in rates.iter().zip(expected) {
            assert!((got - want).abs() < 1e-15, "{rates:?} vs {expected:?}");
        }
    }

    #[test]
    fn learns_to_balance_longer_within_a_few_updates() {
        let (mut ppo, mut env) = ppo(1);
        for _ in 0..60 {
            ppo.iterate(&mut env);
        }
        // Random pushes keep the pole up for about 22 steps.
        assert!(ppo.mean_return().unwrap() > 60.0, "mean return {:?}", ppo.mean_return());
    }
}
