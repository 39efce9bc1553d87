//! Environment steps per second with random valid actions (completion steps included).
//!
//! `cargo run --release --example env_throughput -- CELL --threads T --seconds S [--envs E]`
//! prints `steps_per_s=<x>` on its last line. `--steps N` instead of `--seconds` runs a
//! fixed number of steps (the same actions every run), for comparing two builds.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use riskrl::cell::Cell;
use riskrl::env::{Action, ActionType, EnvConfig, EnvSpec, Step, VecEnv};
use riskrl::rng::SplitMix64;

fn main() {
    let mut args = std::env::args().skip(1);
    let mut cell: Option<PathBuf> = None;
    let (mut threads, mut seconds, mut envs, mut max_steps) = (1usize, 5.0f64, 0usize, u64::MAX);
    while let Some(a) = args.next() {
        let mut value = |name: &str| args.next().unwrap_or_else(|| panic!("{name} needs a value"));
        match a.as_str() {
            "--threads" => threads = value("--threads").parse().expect("--threads N"),
            "--seconds" => seconds = value("--seconds").parse().expect("--seconds S"),
            "--envs" => envs = value("--envs").parse().expect("--envs E"),
            "--steps" => {
                max_steps = value("--steps").parse().expect("--steps N");
                seconds = f64::INFINITY;
            }
            other => cell = Some(PathBuf::from(other)),
        }
    }
    let cell = cell.unwrap_or_else(|| PathBuf::from("examples/workspace-sharing/cell.yaml"));
    let cell = Cell::load(&cell).unwrap_or_else(|e| panic!("{e}"));
    let spec = Arc::new(EnvSpec::new(&cell, EnvConfig::default()).unwrap_or_else(|e| panic!("{e}")));
    let envs = if envs == 0 { 32 * threads } else { envs };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("thread pool");
    pool.install(|| {
        let mut vec = VecEnv::new(spec, envs);
        let mut rng = SplitMix64::new(1);
        let mut actions = vec![Action { kind: ActionType::End, p: [0.0; 3] }; envs];
        let mut out =
            vec![Step { reward: 0.0, terminated: false, truncated: false, success: false, rejected: false }; envs];
        let (mut steps, mut episodes, mut successes) = (0u64, 0u64, 0u64);
        let start = Instant::now();
        while steps < max_steps && start.elapsed().as_secs_f64() < seconds {
            for (a, env) in actions.iter_mut().zip(&vec.envs) {
                let mask = env.mask();
                let valid: Vec<usize> = (0..5).filter(|&k| mask[k]).collect();
                let k = valid[(rng.next_u64() % valid.len() as u64) as usize];
                let p = [0; 3].map(|_: i32| (rng.next_f64() * 2.0 - 1.0) as f32);
                *a = Action { kind: ActionType::ALL[k], p };
            }
            vec.step(&actions, &mut out);
            steps += envs as u64;
            for o in &out {
                if o.terminated || o.truncated {
                    episodes += 1;
                    successes += o.success as u64;
                }
            }
        }
        let elapsed = start.elapsed().as_secs_f64();
        let r = vec.rejections();
        println!(
            "cell={} threads={threads} envs={envs} steps={steps} episodes={episodes} successes={successes}",
            cell.file.name
        );
        println!(
            "rejected: invalid_geometry={} barrier_hit={} curtain_ineffective={} mhaa_blocked={}",
            r.invalid_geometry, r.barrier_hit, r.curtain_ineffective, r.mhaa_blocked
        );
        println!("steps_per_s={:.0}", steps as f64 / elapsed);
    });
}
