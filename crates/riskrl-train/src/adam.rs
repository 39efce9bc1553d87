//! Adam (Kingma and Ba, ICLR 2015) with global gradient-norm clipping, written over
//! the network's tensors so that its moments can be saved in a checkpoint: tch's
//! `nn::Optimizer` keeps them inside libtorch where they cannot be read, and a resumed
//! run would restart them at zero. The update is PyTorch's: step size lr / (1 − β₁ᵗ),
//! denominator √v / √(1 − β₂ᵗ) + ε.

use tch::{Kind, Tensor, nn};

/// Names of the state tensors in a checkpoint file: `adam.step`, and `adam.m.<var>`,
/// `adam.v.<var>` per variable.
const STEP: &str = "adam.step";

pub struct Adam {
    lr: f64,
    beta1: f64,
    beta2: f64,
    eps: f64,
    step: i64,
    /// The trainable variables by name, in name order (a fixed order for the sums).
    vars: Vec<(String, Tensor)>,
    m: Vec<Tensor>,
    v: Vec<Tensor>,
}

impl Adam {
    /// β₁ 0.9, β₂ 0.999, the given ε, over every trainable variable of `vs`.
    pub fn new(vs: &nn::VarStore, lr: f64, eps: f64) -> Adam {
        let mut vars: Vec<(String, Tensor)> = vs.variables().into_iter().filter(|(_, t)| t.requires_grad()).collect();
        vars.sort_by(|a, b| a.0.cmp(&b.0));
        let zeros = |vars: &[(String, Tensor)]| vars.iter().map(|(_, t)| t.zeros_like()).collect();
        Adam { lr, beta1: 0.9, beta2: 0.999, eps, step: 0, m: zeros(&vars), v: zeros(&vars), vars }
    }

    pub fn set_lr(&mut self, lr: f64) {
        self.lr = lr;
    }

    /// Gradients of `loss`, scaled so that their global L2 norm is at most `max_norm`
    /// (as `torch.nn.utils.clip_grad_norm_`: factor max / (norm + 1e-6) when below 1),
    /// then one Adam step.
    pub fn backward_step_clip_norm(&mut self, loss: &Tensor, max_norm: f64) {
        for (_, t) in &mut self.vars {
            t.zero_grad();
        }
        loss.backward();
        tch::no_grad(|| {
            let mut grads: Vec<Option<Tensor>> =
                self.vars.iter().map(|(_, t)| Some(t.grad()).filter(Tensor::defined)).collect();
            // The global norm is the norm of the per-variable norms: one operation per
            // variable rather than a square and a sum.
            let norms: Vec<Tensor> = grads.iter().flatten().map(Tensor::norm).collect();
            if norms.is_empty() {
                return;
            }
            let norm = f64::try_from(Tensor::stack(&norms, 0).norm()).expect("gradient norm");
            let scale = (max_norm / (norm + 1e-6)).min(1.0);
            self.step += 1;
            let bias1 = 1.0 - self.beta1.powi(self.step as i32);
            let bias2 = 1.0 - self.beta2.powi(self.step as i32);
            // In place where libtorch allows it, as PyTorch's own Adam: a step runs these
            // few operations on each of some forty small tensors, and each operation's
            // dispatch costs more than its arithmetic.
            for (i, grad) in grads.iter_mut().enumerate() {
                let Some(g) = grad else { continue };
                if scale < 1.0 {
                    let _ = g.g_mul_scalar_(scale);
                }
                // Both moments are running means: m ← m + (1 − β₁)(g − m), likewise v of g².
                let _ = self.m[i].lerp_(g, 1.0 - self.beta1);
                let _ = self.v[i].lerp_(&g.square(), 1.0 - self.beta2);
                let mut denom = self.v[i].sqrt();
                let _ = denom.g_div_scalar_(bias2.sqrt()).g_add_scalar_(self.eps);
                let _ = self.vars[i].1.addcdiv_(&(&self.m[i] * (-self.lr / bias1)), &denom);
            }
        });
    }

    /// The moments and the step count, named for a checkpoint file.
    pub fn state(&self) -> Vec<(String, Tensor)> {
        let mut out = vec![(STEP.to_string(), Tensor::from_slice(&[self.step]))];
        for (i, (name, _)) in self.vars.iter().enumerate() {
            out.push((format!("adam.m.{name}"), self.m[i].shallow_clone()));
            out.push((format!("adam.v.{name}"), self.v[i].shallow_clone()));
        }
        out
    }

    /// Restores [`Adam::state`].
    ///
    /// # Errors
    /// When a tensor is missing or of another shape: the state is of another network.
    pub fn load_state(&mut self, state: &[(String, Tensor)]) -> Result<(), String> {
        let find = |key: &str| state.iter().find(|(n, _)| n == key).map(|(_, t)| t);
        let step = find(STEP).ok_or("the optimiser state has no step count")?;
        let step = i64::try_from(step.view([-1]).get(0)).map_err(|e| e.to_string())?;
        for (i, (name, var)) in self.vars.iter().enumerate() {
            for (moments, kind) in [(&mut self.m, "m"), (&mut self.v, "v")] {
                let key = format!("adam.{kind}.{name}");
                let saved = find(&key).ok_or_else(|| format!("the optimiser state has no {key}"))?;
                if saved.size() != var.size() {
                    return Err(format!("the optimiser state's {key} has another shape than the network's {name}"));
                }
                moments[i] = saved.to_device(var.device()).to_kind(Kind::Float);
            }
        }
        self.step = step;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::nn::{Module, OptimizerConfig};

    /// The same steps as libtorch's own Adam (tch `nn::Adam`, whose moments cannot be
    /// read), with the same gradient-norm clipping: a small clip norm that acts on
    /// every step, and a large one that never does.
    #[test]
    fn steps_equal_libtorch_adam_with_norm_clipping() {
        tch::manual_seed(5);
        let x = Tensor::randn([16, 4], (Kind::Float, tch::Device::Cpu));
        let y = Tensor::randn([16, 2], (Kind::Float, tch::Device::Cpu));
        let build = || {
            let vs = nn::VarStore::new(tch::Device::Cpu);
            let net = nn::linear(vs.root() / "l", 4, 2, Default::default());
            (vs, net)
        };
        for max_norm in [0.1, 100.0] {
            let (vs_a, net_a) = build();
            let (mut vs_b, net_b) = build();
            // The same start (tests in other threads draw from the same global generator).
            vs_b.copy(&vs_a).unwrap();
            let start = vs_a.variables()["l.weight"].copy();
            let mut ours = Adam::new(&vs_a, 0.01, 1e-5);
            let mut theirs = nn::Adam::default().eps(1e-5).build(&vs_b, 0.01).unwrap();
            for _ in 0..20 {
                ours.backward_step_clip_norm(&(net_a.forward(&x) - &y).square().mean(Kind::Float), max_norm);
                theirs.backward_step_clip_norm(&(net_b.forward(&x) - &y).square().mean(Kind::Float), max_norm);
            }
            let moved = f64::try_from((&vs_a.variables()["l.weight"] - &start).abs().max()).unwrap();
            assert!(moved > 0.05, "clip {max_norm}: the steps moved the weights by {moved} only");
            for (name, a) in vs_a.variables() {
                let b = &vs_b.variables()[&name];
                let diff = f64::try_from((&a - b).abs().max()).unwrap();
                assert!(diff < 1e-6, "clip {max_norm}, {name}: {diff}");
            }
        }
    }

    #[test]
    fn the_state_round_trips_and_a_foreign_state_is_refused() {
        tch::manual_seed(8);
        let vs = nn::VarStore::new(tch::Device::Cpu);
        let net = nn::linear(vs.root() / "l", 3, 2, Default::default());
        let mut adam = Adam::new(&vs, 0.01, 1e-5);
        let x = Tensor::randn([5, 3], (Kind::Float, tch::Device::Cpu));
        for _ in 0..3 {
            adam.backward_step_clip_norm(&net.forward(&x).square().mean(Kind::Float), 0.5);
        }
        let mut fresh = Adam::new(&vs, 0.01, 1e-5);
        fresh.load_state(&adam.state()).unwrap();
        assert_eq!(fresh.step, 3);
        for (a, b) in fresh.m.iter().chain(&fresh.v).zip(adam.m.iter().chain(&adam.v)) {
            assert_eq!(f64::try_from((a - b).abs().max()).unwrap(), 0.0);
        }
        let other = nn::VarStore::new(tch::Device::Cpu);
        let _ = nn::linear(other.root() / "l", 4, 2, Default::default());
        let e = Adam::new(&other, 0.01, 1e-5).load_state(&adam.state()).unwrap_err();
        assert!(e.contains("another shape"), "{e}");
    }
}
