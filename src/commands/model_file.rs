//! Where the shipped policy is found when `--model` is not given.

use std::path::{Path, PathBuf};

use riskrl_core::error::Error;

/// Where the shipped policy lies in a checkout.
pub const DEFAULT_MODEL: &str = "models/policy.onnx";

/// A folder whose Cargo.toml is riskrl's.
fn is_riskrl_checkout(dir: &Path) -> bool {
    riskrl_core::files::read_capped_text(&dir.join("Cargo.toml"), "Cargo.toml", 1 << 20)
        .is_ok_and(|t| t.lines().any(|l| l.trim() == "name = \"riskrl\""))
}

/// The shipped policy: `models/policy.onnx` beside the executable or in the riskrl
/// checkout it sits in (`cargo run` puts riskrl in `target/release` of the checkout),
/// then in the current folder, then in the checkout riskrl was built from.
///
/// # Errors
/// None of them holds one (a usage error naming `--model`).
pub fn default_model() -> Result<PathBuf, Error> {
    let exe = std::env::current_exe().ok();
    // The executable's folder, and the riskrl checkout it sits in: not any folder
    // above it, where an unrelated models/ could be.
    let beside_exe = exe
        .iter()
        .flat_map(|e| e.ancestors().skip(1))
        .enumerate()
        .filter(|(i, d)| *i == 0 || is_riskrl_checkout(d))
        .map(|(_, d)| d.join(DEFAULT_MODEL));
    let here = std::iter::once(PathBuf::from(DEFAULT_MODEL));
    let built_from = std::iter::once(Path::new(env!("CARGO_MANIFEST_DIR")).join(DEFAULT_MODEL));
    beside_exe.chain(here).chain(built_from).find(|p| p.is_file()).ok_or_else(|| {
        Error::usage(
            "--model",
            format!(
                "no --model given and no {DEFAULT_MODEL} beside riskrl, in the current folder or in the checkout it \
                 was built from; give --model FILE, train one with `riskrl train`, or use `--search cem`"
            ),
        )
    })
}
