//! Links the `train` build of the riskrl command against libtorch (see
//! crates/riskrl-train/torch_link.rs). Without the feature nothing is emitted: the
//! advisor stays libtorch-free.
include!("crates/riskrl-train/torch_link.rs");

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=crates/riskrl-train/torch_link.rs");
    if std::env::var_os("CARGO_FEATURE_TRAIN").is_some() {
        link_libtorch();
    }
}
