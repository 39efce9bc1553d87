//! Separate actor and critic MLPs (64-64 tanh) for small vector observations such as
//! CartPole: the architecture of CleanRL's `ppo.py`, which the 37-details review found
//! to beat a shared trunk on simple tasks.

use tch::{Tensor, nn, nn::Module};

use super::ppo::{ActorCritic, Heads, ObsBatch};

/// Orthogonal weights with `gain`, zero bias (PPO implementation detail 2).
pub fn orthogonal(vs: &nn::Path, name: &str, inputs: usize, outputs: usize, gain: f64) -> nn::Linear {
    let config =
        nn::LinearConfig { ws_init: nn::Init::Orthogonal { gain }, bs_init: Some(nn::Init::Const(0.0)), bias: true };
    nn::linear(vs / name, inputs as i64, outputs as i64, config)
}

pub struct MlpActorCritic {
    actor: nn::Sequential,
    critic: nn::Sequential,
    types: i64,
    params: i64,
    /// State-independent log-std per type and parameter, initialised to 0.
    log_std: Tensor,
}

impl MlpActorCritic {
    pub fn new(vs: &nn::Path, obs_len: usize, types: usize, params: usize, hidden: usize) -> MlpActorCritic {
        let sqrt2 = std::f64::consts::SQRT_2;
        let trunk = |p: &nn::Path| {
            nn::seq()
                .add(orthogonal(p, "l1", obs_len, hidden, sqrt2))
                .add_fn(|x| x.tanh())
                .add(orthogonal(p, "l2", hidden, hidden, sqrt2))
                .add_fn(|x| x.tanh())
        };
        let a = vs / "actor";
        let c = vs / "critic";
        // Policy head gain 0.01: near-uniform types and means near 0 at the start.
        let actor = trunk(&a).add(orthogonal(&a, "head", hidden, types * (1 + params), 0.01));
        let critic = trunk(&c).add(orthogonal(&c, "head", hidden, 1, 1.0));
        let log_std = vs.zeros("log_std", &[types as i64, params as i64]);
        MlpActorCritic { actor, critic, types: types as i64, params: params as i64, log_std }
    }
}

impl ActorCritic for MlpActorCritic {
    /// Reads the levels then the floats of each row (CartPole's rows are all floats).
    fn forward(&self, obs: &ObsBatch) -> Heads {
        let obs = Tensor::cat(&[&obs.levels, &obs.floats], 1);
        let out = self.actor.forward(&obs);
        let b = out.size()[0];
        let logits = out.narrow(1, 0, self.types);
        let param_mean = out.narrow(1, self.types, self.types * self.params).view([b, self.types, self.params]);
        Heads {
            logits,
            param_mean,
            param_log_std: self.log_std.shallow_clone(),
            value: self.critic.forward(&obs).squeeze_dim(1),
        }
    }
}
