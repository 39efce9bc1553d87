//! Training with libtorch: run with `cargo test --release --features train --test train`.
#![cfg(feature = "train")]

mod common;

use std::path::PathBuf;
use std::time::Instant;

use riskrl::env::EnvConfig;
use riskrl::learn::policy::{FrameEncoder, ObsDims, PolicyConfig, RiskPolicy};
use riskrl::learn::ppo::{ActorCritic, ObsBatch};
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
        epochs: 4,
        minibatches: 4,
        policy: PolicyConfig::default(),
        progress: false,
        imitate: None,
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
    let obs = random_batch(resumed.ppo.net.dims(), 3);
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
    // The rate falls linearly to 0 at --steps (docs/training.md, "Learning rate"):
    // 2.5e-4 at step 0, 2.5e-4 · 64/128 at 64. Resumed with 256 steps it goes on
    // from the last update's rate r, never back up: r · (256 − s)/(256 − 64) at s = 128, 192.
    let rates: Vec<f64> = metrics(&out).iter().map(|l| l["learning_rate"].as_f64().unwrap()).collect();
    let r = 2.5e-4 * 64.0 / 128.0;
    let expected = [2.5e-4, r, r * 128.0 / 192.0, r * 64.0 / 192.0];
    for (got, want) in rates.iter().zip(expected) {
        assert!((got - want).abs() < 1e-15, "{rates:?} vs {expected:?}");
    }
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
/// `rows` observations of 0s and 1s in the layout `dims`.
fn random_batch(dims: &ObsDims, rows: usize) -> ObsBatch {
    let values =
        Vec::<f32>::try_from(Tensor::rand([(rows * dims.obs_len()) as i64], (Kind::Float, Device::Cpu)).round())
            .unwrap();
    ObsBatch::from_rows(&dims.env_shape(), &values, Device::Cpu)
}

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
        let obs = random_batch(&dims, 128);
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
    type Edit<'a> = (&'a str, &'a [(&'a str, &'a str)], &'a str);
    let edits: [Edit; 11] = [
        ("no heads", &[("\"heads\": 4", "\"heads\": 0")], "policy.heads"),
        ("heads that do not divide d_model", &[("\"heads\": 4", "\"heads\": 3")], "policy.heads"),
        ("a patch larger than the grid", &[("\"patch\": 8", "\"patch\": 9")], "policy.encoder"),
        ("d_model of 1e9", &[("\"d_model\": 64", "\"d_model\": 1000000000")], "policy.d_model"),
        ("ffn of 1e9", &[("\"ffn\": 128", "\"ffn\": 1000000000")], "policy.ffn"),
        ("a million layers", &[("\"layers\": 2", "\"layers\": 1000000")], "policy.layers"),
        ("10 million actions", &[("\"max_actions\": 4", "\"max_actions\": 10000000")], "dims.max_actions"),
        ("rollouts of 1e9 steps", &[("\"num_steps\": 32", "\"num_steps\": 1000000000")], "ppo.num_steps"),
        (
            "a learning rate of 1e308",
            &[("\"learning_rate\": 0.00025", "\"learning_rate\": 1e308")],
            "ppo.learning_rate",
        ),
        (
            "a network too large for a policy file",
            &[
                ("\"d_model\": 64", "\"d_model\": 1024"),
                ("\"ffn\": 128", "\"ffn\": 8192"),
                ("\"layers\": 2", "\"layers\": 8"),
            ],
            "`policy`",
        ),
        ("an observation version no riskrl writes", &[("\"observation\": 2", "\"observation\": 7")], "observation"),
    ];
    for (what, changes, key) in edits {
        let mut text = original.clone();
        for (from, to) in changes {
            assert!(text.contains(from), "{what}: {from} not in {original}");
            text = text.replacen(from, to, 1);
        }
        std::fs::write(&json, text).unwrap();
        let started = Instant::now();
        let run = export(&out);
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(2), "{what}: {stderr}");
        assert_eq!(stderr.trim_end().lines().count(), 1, "{what}: {stderr}");
        assert!(stderr.contains("checkpoint.json") && stderr.contains(key), "{what}: {stderr}");
        assert!(started.elapsed().as_secs() < 10, "{what}: refused before building anything");
    }
    std::fs::write(&json, &original).unwrap();
    let run = export(&out.join("metrics.jsonl"));
    assert_eq!(run.status.code(), Some(2), "{}", String::from_utf8_lossy(&run.stderr));
    // A missing or truncated policy.safetensors is bad input naming it, not a runtime failure.
    let weights = out.join("policy.safetensors");
    let bytes = std::fs::read(&weights).unwrap();
    for (what, content) in [("missing", None), ("truncated", Some(&bytes[..bytes.len() / 2])), ("empty", Some(&[][..]))]
    {
        match content {
            None => std::fs::remove_file(&weights).unwrap(),
            Some(b) => std::fs::write(&weights, b).unwrap(),
        }
        let run = export(&out);
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(2), "{what} weights: {stderr}");
        assert_eq!(stderr.trim_end().lines().count(), 1, "{what} weights: {stderr}");
        assert!(stderr.contains("policy.safetensors"), "{what} weights: {stderr}");
    }
    assert!(!onnx.exists(), "nothing written for a refused checkpoint");
    std::fs::write(&weights, &bytes).unwrap();
    // A checkpoint of riskrl 0.1 (no observation version: version 1) is exported as
    // such, so that `propose` feeds it the observations it was trained on, and is not
    // resumed: this riskrl trains version 2.
    let v1: String = original.lines().filter(|l| !l.contains("\"observation\"")).collect::<Vec<_>>().join("\n");
    std::fs::write(&json, v1).unwrap();
    let run = export(&out);
    assert_eq!(run.status.code(), Some(0), "{}", String::from_utf8_lossy(&run.stderr));
    let model =
        <riskrl::onnx::proto::ModelProto as prost::Message>::decode(std::fs::read(&onnx).unwrap().as_slice()).unwrap();
    let version = model.metadata_props.iter().find(|e| e.key == "riskrl.observation").unwrap();
    assert_eq!(version.value, "1");
    let e = Trainer::new(tiny_options(out.clone(), 128, true)).err().expect("a version 1 checkpoint is not resumed");
    assert!(e.to_string().contains("observation") && e.to_string().contains("version 1"), "{e}");
    let _ = std::fs::remove_dir_all(&out);
}

/// `riskrl train` sizes out of range, a run over the memory budget and two cells that
/// would share a measures file: exit 2 in one line naming the option or the file,
/// before anything is allocated or written.
#[test]
fn train_sizes_and_clashing_cells_are_refused_before_anything_is_allocated() {
    let dir = common::scratch_dir("train-hostile");
    let tiny = common::examples().join("tiny-aisle/cell.yaml");
    let text = std::fs::read_to_string(&tiny)
        .unwrap()
        .replace("../robots/", &format!("{}/", common::examples().join("robots").display()));
    let (spaced, underscored) = (dir.join("spaced.yaml"), dir.join("underscored.yaml"));
    std::fs::write(&spaced, text.replace("name: tiny-aisle", "name: tiny aisle")).unwrap();
    std::fs::write(&underscored, text.replace("name: tiny-aisle", "name: tiny_aisle")).unwrap();
    let (tiny, spaced, underscored) = (tiny.to_string_lossy(), spaced.to_string_lossy(), underscored.to_string_lossy());
    let out = dir.join("out");
    let out_arg = out.to_string_lossy();
    let cases: Vec<(&str, Vec<&str>, &[&str])> = vec![
        ("--envs 10000", vec![&tiny, "--envs", "10000"], &["--envs", "10000 environments", "GiB", "budget"]),
        (
            "the largest grid and frames with 64 environments",
            vec![&tiny, "--envs", "64", "--frames", "64", "--grid", "128"],
            &["--envs", "GiB", "budget"],
        ),
        ("no environments", vec![&tiny, "--envs", "0"], &["--envs", "1 to 10000"]),
        ("no steps", vec![&tiny, "--steps", "0"], &["--steps"]),
        ("no evaluations", vec![&tiny, "--eval-every", "0"], &["--eval-every"]),
        ("one frame", vec![&tiny, "--frames", "1"], &["--frames", "2 to 64"]),
        ("a grid of 4 cells", vec![&tiny, "--grid", "4"], &["--grid", "8 to 128"]),
        ("a resume without a checkpoint", vec![&tiny, "--resume"], &["--resume", "no training checkpoint"]),
        ("no epochs", vec![&tiny, "--epochs", "0"], &["--epochs", "1 to 100"]),
        ("more minibatches than samples", vec![&tiny, "--envs", "2", "--minibatches", "65"], &["--minibatches", "64"]),
        ("a deep network", vec![&tiny, "--layers", "1000000"], &["--layers", "0 to 32"]),
        (
            "cells whose names read alike as file names",
            vec![&spaced, &underscored, "--steps", "64"],
            &["underscored.yaml", "`name`", "best-tiny_aisle.measures.yaml", "spaced.yaml"],
        ),
    ];
    for (what, args, expect) in cases {
        let args: Vec<&str> = ["train"].into_iter().chain(args).chain(["--out", &out_arg]).collect();
        let (code, stdout, stderr, took) = common::run_bounded(&args, std::time::Duration::from_secs(30));
        common::assert_refused(what, code, &String::from_utf8_lossy(&stdout), &stderr, expect);
        assert!(!out.exists(), "{what}: nothing written, {took:?}");
    }
}

/// Updates the learning test may take. With seeds 0 to 7 the run below was first
/// accepted after 8 to 15 updates on the development machine (docs/training.md); the
/// bound leaves room for another machine's float rounding to take a different path.
const LEARNING_UPDATES: usize = 24;

/// PPO from scratch on tiny-aisle (an aisle within the arm's reach, which needs a
/// measure) reaches a deterministic episode that `verify` accepts at the cell's own
/// resolution within [`LEARNING_UPDATES`] updates of 8 environments × 32 steps; the
/// measures file it writes passes `riskrl verify` from a fresh process. The policy
/// sees 8 frames on 16 × 16 cells (0.15 × 0.19 m): success there is not always
/// acceptance at the cell's own resolution, so the first successes are not accepted.
/// Not 8 × 8 cells: a fence along the grid's edge there fills a 0.375 m row of the
/// 0.75 m aisle, and the gap left is closed as too narrow for a person, which it is
/// not at 0.1 m cells; on 5 of 8 seeds PPO settled on that fence and never reached an
/// accepted answer.
#[test]
fn ppo_learns_an_accepted_proposal_for_the_tiny_cell() {
    // libtorch's threads contend with every other process on a shared 2-core machine:
    // one thread ran this 5 times faster there (27 s against 142 s, the same updates).
    tch::set_num_threads(1);
    let cell = common::examples().join("tiny-aisle/cell.yaml");
    let assessed = riskrl::loaded::AssessedCell::load(&cell).unwrap();
    assert!(!assessed.verify(&[]).1.summary.accepted, "the cell needs a measure");
    let out = common::scratch_dir("train-learns");
    let options = TrainOptions {
        cells: vec![cell.clone()],
        steps: (LEARNING_UPDATES * 8 * 32) as u64,
        envs: 8,
        seed: 0,
        cuda: false,
        out: out.clone(),
        resume: false,
        env: EnvConfig { frames: 8, rows: 16, cols: 16, surface_points: 200 },
        eval_every: 1,
        epochs: 4,
        minibatches: 4,
        policy: PolicyConfig::default(),
        progress: false,
        imitate: None,
    };
    let started = Instant::now();
    let mut trainer = Trainer::new(options).unwrap();
    let untrained = trainer.evaluate().unwrap();
    assert_ne!(untrained[0].accepted, Some(true), "the untrained policy's episode is not the answer already");
    let mut updates = 0;
    while trainer.best_measures_path(0).is_none() {
        updates += 1;
        assert!(updates <= LEARNING_UPDATES, "no accepted episode after {LEARNING_UPDATES} updates");
        let evaluations = trainer.update().unwrap().expect("evaluated every update");
        eprintln!("update {updates}: {:?} after {:.1?}", evaluations[0], started.elapsed());
    }
    let file = trainer.best_measures_path(0).unwrap().to_string_lossy().into_owned();
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_riskrl"))
        .args(["verify", &cell.to_string_lossy(), "--measures", &file])
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(0), "{}", String::from_utf8_lossy(&run.stdout));
    eprintln!("accepted after {updates} updates ({} steps), {:.1?}", trainer.ppo.global_step, started.elapsed());
}

/// `--imitate`: the expert (`propose` with the shipped policy) answers for the cell,
/// its answer is written as a measures file that `verify` accepts, the network is
/// cloned on the replayed actions (the negative log-likelihood falls pass by pass),
/// and a second run with the same cell, expert and moves reads the answer back
/// instead of proposing again.
#[test]
fn imitation_clones_the_experts_verified_answer_and_reuses_it() {
    tch::set_num_threads(1);
    let cell = common::examples().join("workspace-sharing/cell.yaml");
    let out = common::scratch_dir("train-imitate");
    let options = || TrainOptions {
        cells: vec![cell.clone()],
        steps: 0,
        imitate: Some(riskrl::learn::imitate::ImitationOptions {
            expert: std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/policy.onnx"),
            polish_moves: 40,
            budget: std::time::Duration::from_secs(30),
            epochs: 6,
        }),
        ..tiny_options(out.clone(), 0, false)
    };
    let mut trainer = Trainer::new(options()).unwrap();
    trainer.run().unwrap();
    assert_eq!(trainer.ppo.global_step, 0, "cloning takes no environment steps");
    let answer = out.join("demonstrations/workspace-sharing.measures.yaml");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_riskrl"))
        .args(["verify", &cell.to_string_lossy(), "--measures", &answer.to_string_lossy()])
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(0), "{}", String::from_utf8_lossy(&run.stdout));
    let nll: Vec<f64> = metrics(&out).iter().filter_map(|l| l.get("nll").and_then(|v| v.as_f64())).collect();
    assert_eq!(nll.len(), 6, "a line per pass");
    assert!(nll.iter().all(|v| v.is_finite()) && nll[5] < nll[0], "{nll:?}");
    let checkpoint: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("checkpoint.json")).unwrap()).unwrap();
    let record = &checkpoint["imitation"];
    assert_eq!(record["accepted"], 1, "{record}");
    assert!(record["samples"].as_u64().unwrap() >= 3, "a zone is three actions and END: {record}");
    assert!(record["expert_s"].as_f64().unwrap() > 0.0);
    // Again, fresh network, same folder: the answer is read back.
    let mut again = Trainer::new(options()).unwrap();
    again.run().unwrap();
    let checkpoint: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("checkpoint.json")).unwrap()).unwrap();
    assert_eq!(checkpoint["imitation"]["expert_s"].as_f64(), Some(0.0), "{}", checkpoint["imitation"]);
}
