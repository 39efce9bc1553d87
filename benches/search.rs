//! CEM on each shipped example: assessments/s (one assessment = one complete action
//! sequence applied) and the search time to the first accepted proposal, over seeds.
//!
//! `cargo bench --bench search -- [--seeds N] [--budget S]` prints one line per run
//! and the medians per example. Not criterion: one run lasts seconds and its time to
//! the first accepted proposal depends on the seed, so the medians are over seeds.

use std::time::Duration;

use riskrl::propose::{ProposeOptions, Proposer, propose};
use riskrl::search::cem::CemConfig;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() { f64::NAN } else { v[v.len() / 2] }
}

fn main() {
    let mut args = std::env::args().skip(1);
    let (mut seeds, mut budget) = (5u64, 20.0f64);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--seeds" => seeds = args.next().and_then(|v| v.parse().ok()).expect("--seeds N"),
            "--budget" => budget = args.next().and_then(|v| v.parse().ok()).expect("--budget S"),
            _ => {} // cargo bench passes --bench
        }
    }
    for name in ["workspace-sharing", "direct-collaboration"] {
        let cell = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples").join(name).join("cell.yaml");
        let (mut rates, mut firsts, mut accepted) = (Vec::new(), Vec::new(), 0);
        for seed in 0..seeds {
            let cem = CemConfig { budget: Duration::from_secs_f64(budget), seed, ..Default::default() };
            let p = propose(&cell, &ProposeOptions { proposer: Proposer::Search(cem), progress: false })
                .unwrap_or_else(|e| panic!("{e}"));
            let s = &p.proposer.search().expect("a search proposal").stats;
            println!(
                "{name} seed={seed} accepted={} assessments_per_s={:.0} first_accepted_s={}",
                p.accepted(),
                s.assessments_per_s,
                s.first_accepted_s.map(|t| format!("{t:.3}")).unwrap_or_else(|| "none".into())
            );
            rates.push(s.assessments_per_s);
            firsts.push(s.first_accepted_s.unwrap_or(f64::INFINITY));
            accepted += p.accepted() as usize;
        }
        println!(
            "{name}: median assessments_per_s={:.0} median first_accepted_s={:.3} accepted={accepted}/{seeds}",
            median(rates),
            median(firsts)
        );
    }
}
