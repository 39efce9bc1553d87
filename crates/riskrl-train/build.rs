//! Links riskrl-train's own binaries (its tests) against libtorch: see torch_link.rs.
include!("torch_link.rs");

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=torch_link.rs");
    link_libtorch();
}
