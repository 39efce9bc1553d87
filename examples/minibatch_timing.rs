//! Milliseconds per PPO minibatch at the default network of `riskrl train`: the
//! forward pass, the backward pass and the Adam step, each timed on its own (medians).
//!
//! `cargo run --release --features train --example minibatch_timing -- [ROWS] [REPEATS]`
//! (defaults 128 rows, the default minibatch, and 40 repeats), from the checkout's root.
//! The observation layout is that of `examples/workspace-sharing` at the training
//! defaults. The rows are random: the time of these operations does not depend on the
//! values.

use std::path::Path;
use std::time::{Duration, Instant};

use riskrl::cell::Cell;
use riskrl::env::{EnvConfig, EnvSpec};
use riskrl::learn::adam::Adam;
use riskrl::learn::policy::{FrameEncoder, PolicyConfig, RiskPolicy};
use riskrl::learn::ppo::{ActorCritic, Heads, ObsBatch};
use riskrl::learn::risk_env::RiskVecEnv;
use riskrl::learn::train::obs_dims;
use tch::{Device, Kind, Tensor, nn};

fn median_ms(mut times: Vec<Duration>) -> f64 {
    times.sort();
    times[times.len() / 2].as_secs_f64() * 1e3
}

/// A loss that reaches every head, as PPO's does.
fn loss(h: &Heads) -> Tensor {
    h.value.square().mean(Kind::Float)
        + h.logits.logsumexp([-1i64].as_slice(), false).mean(Kind::Float)
        + h.param_mean.square().mean(Kind::Float)
        + h.param_log_std.mean(Kind::Float)
}

fn main() {
    let mut args = std::env::args().skip(1).map(|a| a.parse::<usize>().expect("ROWS and REPEATS are counts"));
    let rows = args.next().unwrap_or(128);
    let repeats = args.next().unwrap_or(40).max(1);
    riskrl::learn::train::keep_freed_memory();
    // The layout `riskrl train` gives the example at its defaults (8 frames, 32 × 32 cells).
    let cell = Cell::load(Path::new("examples/workspace-sharing/cell.yaml")).unwrap_or_else(|e| panic!("{e}"));
    let env = EnvConfig { frames: 8, ..EnvConfig::default() };
    let spec = EnvSpec::new(&cell, env).unwrap_or_else(|e| panic!("{e}"));
    let dims = obs_dims(&spec, &RiskVecEnv::shape_of(spec.observation_sizes()));
    // `riskrl train`'s default network: `--encoder narrow --layers 1`.
    let config = PolicyConfig { layers: 1, encoder: FrameEncoder::NarrowPatches { patch: 8 }, ..Default::default() };
    let vs = nn::VarStore::new(Device::Cpu);
    let net = RiskPolicy::new(&vs.root(), dims, config);
    let mut adam = Adam::new(&vs, 2.5e-4, 1e-5);
    let values = Vec::<f32>::try_from(
        Tensor::rand([rows as i64, dims.obs_len() as i64], (Kind::Float, Device::Cpu)).flatten(0, -1),
    )
    .expect("random rows");
    let obs = ObsBatch::from_rows(&dims.env_shape(), &values, Device::Cpu);
    let variables = vs.trainable_variables();
    let (mut forward, mut backward, mut step) = (vec![], vec![], vec![]);
    for _ in 0..repeats {
        let t = Instant::now();
        let l = loss(&net.forward(&obs));
        forward.push(t.elapsed());
        let t = Instant::now();
        l.backward();
        backward.push(t.elapsed());
        // The Adam step alone: a loss whose backward pass only fills each gradient.
        let trivial = variables
            .iter()
            .map(|v| v.sum(Kind::Float))
            .fold(Tensor::zeros([], (Kind::Float, Device::Cpu)), |a, b| a + b);
        let t = Instant::now();
        adam.backward_step_clip_norm(&trivial, 0.5);
        step.push(t.elapsed());
    }
    println!(
        "rows={rows} variables={} forward_ms={:.2} backward_ms={:.2} adam_step_ms={:.2}",
        variables.len(),
        median_ms(forward),
        median_ms(backward),
        median_ms(step)
    );
}
