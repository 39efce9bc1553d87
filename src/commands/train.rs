//! `train` and `export` (the `train` feature): PPO or imitation over the cells, and a
//! checkpoint written as a policy file.

use std::path::Path;

use riskrl_core::error::{EXIT_OK, Error};
use riskrl_core::text::shown_path;
use riskrl_train::train::{TrainOptions, Trainer};

/// Trains with `options`; the evaluations of the last update are printed at the end.
pub fn run(options: TrainOptions) -> Result<i32, Error> {
    let mut trainer = Trainer::new(options)?;
    let last = trainer.run()?;
    println!("steps={} {}", trainer.ppo.global_step, trainer.summary_line());
    for e in &last {
        println!("deterministic {}: return {:.3}, success {}, {} measures", e.cell, e.ret, e.success, e.measures);
    }
    Ok(EXIT_OK)
}

/// Writes the policy of `checkpoint` to `out` (ONNX).
pub fn export(checkpoint: &Path, out: &Path) -> Result<i32, Error> {
    riskrl_train::train::export_checkpoint(checkpoint, out)?;
    println!("wrote {}", shown_path(out));
    Ok(EXIT_OK)
}
