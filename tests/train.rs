//! Training with libtorch: run with `cargo test --release --features train --test train`.
#![cfg(feature = "train")]

mod common;

use std::path::PathBuf;
use std::time::Instant;

use riskrl::env::EnvConfig;
use riskrl::learn::policy::{FrameEncoder, ObsDims, PolicyConfig, RiskPolicy};
use riskrl::learn::ppo::ActorCritic;
use riskrl::learn::train::{TrainOptions, Trainer};
use tch::{Device, Kind, Tensor, nn, nn::OptimizerConfig};

fn tiny_options(out: PathBuf, steps: u64, resume: bool) -> TrainOptions {
    TrainOptions {
        cells: vec![common::examples().join("tiny-aisle/cell.yaml")],
        steps,
        envs: 2,
        seed: 3,
        cuda: false,
        out,
        resume,
        env: EnvConfig { frames: 2, rows: 8, cols: 8, surface_points: 50 },
        eval_every: 1,
        progress: false,
    }
}

fn metrics(out: &std::path::Path) -> Vec<serde_json::Value> {
    let text = std::fs::read_to_string(out.join("metrics.jsonl")).unwrap();
    text.lines().map(|l| serde_json::from_str(l).unwrap()).collect()
}

/// A few updates on the tiny cell: finite losses, the checkpoint gives the same
/// outputs after reload, and a resumed run continues the step count.
#[test]
fn training_smoke_checkpoint_round_trip_and_resume() {
    let out = std::env::temp_dir().join(format!("riskrl-train-smoke-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    // 2 environments × 32 steps = 64 samples per update: two updates.
    let mut first = Trainer::new(tiny_options(out.clone(), 128, false)).unwrap();
    first.run().unwrap();
    assert_eq!(first.ppo.global_step, 128);
    let lines = metrics(&out);
    assert_eq!(lines.len(), 2);
    for l in &lines {
        for key in ["policy_loss", "value_loss", "entropy", "approx_kl", "clipfrac"] {
            assert!(l[key].as_f64().is_some_and(f64::is_finite), "{key} in {l}");
        }
    }
    let resumed = Trainer::new(tiny_options(out.clone(), 256, true)).unwrap();
    let obs_len = RiskPolicy::obs_len_of(&resumed.ppo.net) as i64;
    let obs = Tensor::rand([3, obs_len], (Kind::Float, Device::Cpu)).round();
    let (a, b) = tch::no_grad(|| (first.ppo.net.forward(&obs), resumed.ppo.net.forward(&obs)));
    assert_eq!(f64::try_from((&a.logits - &b.logits).abs().max()).unwrap(), 0.0);
    assert_eq!(f64::try_from((&a.value - &b.value).abs().max()).unwrap(), 0.0);
    assert_eq!(f64::try_from((&a.param_mean - &b.param_mean).abs().max()).unwrap(), 0.0);
    // Adam's moments and step count come back too: two updates of 4 epochs × 4 minibatches.
    let (saved, restored) = (first.ppo.opt.state(), resumed.ppo.opt.state());
    assert_eq!(saved.len(), restored.len());
    for ((name, a), (_, b)) in saved.iter().zip(&restored) {
        assert_eq!(f64::try_from((a - b).abs().max().to_kind(Kind::Double)).unwrap(), 0.0, "{name}");
    }
    assert_eq!(i64::try_from(&restored[0].1.view([-1]).get(0)).unwrap(), 32);
    let mut resumed = resumed;
    assert_eq!(resumed.ppo.global_step, 128, "the step count goes on from the checkpoint");
    resumed.run().unwrap();
    assert_eq!(resumed.ppo.global_step, 256);
    let steps: Vec<u64> = metrics(&out).iter().map(|l| l["steps"].as_u64().unwrap()).collect();
    assert_eq!(steps, [64, 128, 192, 256]);
    for l in &metrics(&out) {
        for key in ["env_s", "forward_s", "update_s"] {
            assert!(l[key].as_f64().is_some_and(|t| t.is_finite() && t >= 0.0), "{key} in {l}");
        }
    }
    // The learning curve covers all four updates, the resumed ones included.
    let svg = std::fs::read_to_string(out.join("learning-curve.svg")).unwrap();
    let mean = svg.split("id=\"return-mean\" d=\"").nth(1).unwrap().split('"').next().unwrap();
    assert_eq!(mean.matches(['M', 'L']).count(), 4, "{mean}");
    // `riskrl export` writes the same policy file as the one train wrote with the checkpoint.
    let exported = out.join("exported.onnx");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_riskrl"))
        .args(["export", out.to_str().unwrap(), "--out", exported.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(0), "{}", String::from_utf8_lossy(&run.stderr));
    assert_eq!(std::fs::read(&exported).unwrap(), std::fs::read(out.join("policy.onnx")).unwrap());
    let _ = std::fs::remove_dir_all(&out);
}

/// A cell that does not load is exit 2 before any training, one line on stderr.
#[test]
fn a_cell_that_does_not_load_is_refused_before_training() {
    let dir = std::env::temp_dir().join(format!("riskrl-train-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cell = dir.join("cell.yaml");
    std::fs::write(&cell, "riskrl: 1\nname: [unclosed\n").unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_riskrl"))
        .args(["train", cell.to_str().unwrap(), "--out", dir.join("out").to_str().unwrap()])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(out.stdout.is_empty());
    assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
    assert!(stderr.contains("cell.yaml"), "{stderr}");
    assert!(!dir.join("out").exists(), "nothing written before the cell loads");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The shipped examples at the default policy resolution: 16 frames of 8 channels on
/// 32 × 32, TCP rows for 2 zones, 16 actions.
fn example_dims() -> ObsDims {
    ObsDims {
        frames: 16,
        channels: 8,
        rows: 32,
        cols: 32,
        tcp_width: 15,
        max_actions: 16,
        action_token: 8,
        types: 5,
        params: 3,
    }
}

/// Forward and backward samples per second at batch 128 on 2 threads, per frame
/// encoder. `cargo test --release --features train --test train -- --ignored --nocapture`
#[test]
#[ignore = "a measurement, for docs/training.md"]
fn policy_samples_per_second() {
    tch::set_num_threads(2);
    let dims = example_dims();
    for encoder in [FrameEncoder::Strided, FrameEncoder::Patches { patch: 4 }, FrameEncoder::Patches { patch: 8 }] {
        tch::manual_seed(0);
        let vs = nn::VarStore::new(Device::Cpu);
        let net = RiskPolicy::new(&vs.root(), dims, PolicyConfig { encoder, ..Default::default() });
        let mut opt = nn::Adam::default().eps(1e-5).build(&vs, 1e-4).unwrap();
        let obs = Tensor::rand([128, dims.obs_len() as i64], (Kind::Float, Device::Cpu)).round();
        let step = |opt: &mut nn::Optimizer| {
            let h = net.forward(&obs);
            let loss = h.logits.square().mean(Kind::Float)
                + h.value.square().mean(Kind::Float)
                + h.param_mean.mean(Kind::Float);
            opt.backward_step_clip_norm(&loss, 0.5);
        };
        step(&mut opt);
        let start = Instant::now();
        let reps = 5;
        for _ in 0..reps {
            step(&mut opt);
        }
        let train_sps = (reps * 128) as f64 / start.elapsed().as_secs_f64();
        let start = Instant::now();
        tch::no_grad(|| {
            for _ in 0..reps {
                let _ = net.forward(&obs);
            }
        });
        let forward_sps = (reps * 128) as f64 / start.elapsed().as_secs_f64();
        println!("encoder={encoder:?} train_samples_per_s={train_sps:.0} forward_samples_per_s={forward_sps:.0}");
    }
}

/// `riskrl export` of a hand-edited or mistaken checkpoint: exit 2 in one line naming
/// the file and the key, never a panic inside the network.
#[test]
fn a_broken_checkpoint_is_refused_by_export() {
    let out = std::env::temp_dir().join(format!("riskrl-export-bad-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    Trainer::new(tiny_options(out.clone(), 64, false)).unwrap().run().unwrap();
    let json = out.join("checkpoint.json");
    let original = std::fs::read_to_string(&json).unwrap();
    let onnx = out.join("x.onnx");
    let export = |target: &std::path::Path| {
        std::process::Command::new(env!("CARGO_BIN_EXE_riskrl"))
            .args(["export", target.to_str().unwrap(), "--out", onnx.to_str().unwrap()])
            .output()
            .unwrap()
    };
    let edits: [(&str, &str, &str, &str); 3] = [
        ("no heads", "\"heads\": 4", "\"heads\": 0", "policy.heads"),
        ("heads that do not divide d_model", "\"heads\": 4", "\"heads\": 3", "policy.heads"),
        ("a patch larger than the grid", "\"patch\": 8", "\"patch\": 9", "policy.encoder"),
    ];
    for (what, from, to, key) in edits {
        assert!(original.contains(from), "{what}: {from} not in {original}");
        std::fs::write(&json, original.replace(from, to)).unwrap();
        let run = export(&out);
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(2), "{what}: {stderr}");
        assert_eq!(stderr.trim_end().lines().count(), 1, "{what}: {stderr}");
        assert!(stderr.contains("checkpoint.json") && stderr.contains(key), "{what}: {stderr}");
    }
    std::fs::write(&json, &original).unwrap();
    let run = export(&out.join("metrics.jsonl"));
    assert_eq!(run.status.code(), Some(2), "{}", String::from_utf8_lossy(&run.stderr));
    assert!(!onnx.exists(), "nothing written for a refused checkpoint");
    let _ = std::fs::remove_dir_all(&out);
}
