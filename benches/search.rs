//! The proposers on each shipped example, side by side in one run: the policy with
//! polish and CEM with polish, each proposal's cost (cycle-time increase, floor lost,
//! measures) against the whole-grid zone and the engineer's file, whether it passes
//! the refined check, and the wall time; CEM's assessments/s and time to its first
//! accepted proposal.
//!
//! `cargo bench --bench search -- [--seeds N] [--budget S] [--policy-budget S]`
//! prints one line per run and the medians per example and proposer. Not criterion:
//! one run lasts seconds and its result depends on the seed, so the medians are over
//! seeds.

use std::path::Path;
use std::time::Duration;

use riskrl::propose::cem::CemConfig;
use riskrl::propose::{PolicyRollouts, Proposal, ProposeOptions, Proposer, propose};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() { f64::NAN } else { v[v.len() / 2] }
}

fn line(name: &str, who: &str, seed: u64, p: &Proposal) -> String {
    let c = p.report.cost.expect("a proposal is costed");
    let base = |n: &str| {
        p.baselines
            .iter()
            .find(|b| b.name == n)
            .map(|b| format!("{:+.1}%/{:.1}%", b.cost.cycle_time_increase * 100.0, b.cost.floor_lost * 100.0))
            .unwrap_or_else(|| "-".into())
    };
    format!(
        "{name} {who} seed={seed} accepted={} cycle_time={:+.1}% floor_lost={:.1}% measures={} cost={:.3} \
         whole_grid={} engineer={} wall_s={:.2}",
        p.accepted(),
        c.cycle_time_increase * 100.0,
        c.floor_lost * 100.0,
        c.measures,
        c.total,
        base("whole_grid_zone"),
        base("engineer"),
        p.wall_s
    )
}

fn main() {
    let mut args = std::env::args().skip(1);
    let (mut seeds, mut budget, mut policy_budget) = (3u64, 60.0f64, 5.0f64);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--seeds" => seeds = args.next().and_then(|v| v.parse().ok()).expect("--seeds N"),
            "--budget" => budget = args.next().and_then(|v| v.parse().ok()).expect("--budget S"),
            "--policy-budget" => policy_budget = args.next().and_then(|v| v.parse().ok()).expect("--policy-budget S"),
            _ => {} // cargo bench passes --bench
        }
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let model = root.join("models/policy.onnx");
    for name in ["workspace-sharing", "direct-collaboration"] {
        let cell = root.join("examples").join(name).join("cell.yaml");
        for who in ["policy", "cem"] {
            let (mut costs, mut cycle, mut walls, mut accepted) = (Vec::new(), Vec::new(), Vec::new(), 0);
            let (mut rates, mut firsts) = (Vec::new(), Vec::new());
            for seed in 0..seeds {
                let options = if who == "cem" {
                    let cem = CemConfig { seed, ..Default::default() };
                    ProposeOptions::new(Proposer::Search(cem), Duration::from_secs_f64(budget))
                } else {
                    let config = PolicyRollouts { model: model.clone(), samples: 16, seed };
                    ProposeOptions::new(Proposer::Policy(config), Duration::from_secs_f64(policy_budget))
                };
                let options = ProposeOptions { against: riskrl::propose::engineer_file_beside(&cell), ..options };
                let p = propose(&cell, &options).unwrap_or_else(|e| panic!("{e}"));
                println!("{}", line(name, who, seed, &p));
                let c = p.report.cost.expect("costed");
                costs.push(c.total);
                cycle.push(c.cycle_time_increase * 100.0);
                walls.push(p.wall_s);
                accepted += p.accepted() as usize;
                if let Some(s) = p.proposer.search() {
                    rates.push(s.stats.assessments_per_s);
                    firsts.push(s.stats.first_accepted_s.unwrap_or(f64::INFINITY));
                }
            }
            let search = if who == "cem" {
                format!(" median assessments_per_s={:.0} median first_accepted_s={:.3}", median(rates), median(firsts))
            } else {
                String::new()
            };
            println!(
                "{name} {who}: accepted={accepted}/{seeds} median cycle_time={:+.1}% median cost={:.3} \
                 median wall_s={:.2}{search}",
                median(cycle),
                median(costs),
                median(walls)
            );
        }
    }
}
