//! Generates cells one at a time and prints what each took (family, draws, frames, seconds):
//! `cargo run --release --example generate_report -- SEED COUNT OUT [default|hard]`.
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let seed: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(4242);
    let count: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(10);
    let out = std::path::PathBuf::from(args.get(3).cloned().unwrap_or_else(|| "/tmp/genrep".into()));
    let mix = match args.get(4).map(String::as_str) {
        Some("hard") => riskrl::generate::Mix::Hard,
        _ => riskrl::generate::Mix::Default,
    };
    std::fs::create_dir_all(&out).unwrap();
    let g = riskrl::generate::Generator::install(&out).unwrap();
    for k in 0..count {
        let start = Instant::now();
        match g.cell(seed, k, mix) {
            Ok(c) => {
                c.write().unwrap();
                println!(
                    "{k} {} draws={} frames={} {:.2}s",
                    c.family.name(),
                    c.draws,
                    c.frames,
                    start.elapsed().as_secs_f64()
                );
            }
            Err(e) => println!("{k} FAILED {e} {:.2}s", start.elapsed().as_secs_f64()),
        }
    }
}
