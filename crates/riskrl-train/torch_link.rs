// Shared by the build scripts of riskrl-train (its own tests) and of the riskrl command
// (its `train` build): both link binaries that call libtorch.

/// Links against the libtorch of the pip torch that torch-sys found. tch's own link
/// arguments reach only tch's targets, so every binary that calls libtorch needs its
/// own: an rpath to the wheel's lib folder (no LD_LIBRARY_PATH at run time) and
/// `--no-as-needed -ltorch`, without which the linker drops libtorch_cuda.so and CUDA
/// is never available. `DEP_TCH_LIBTORCH_LIB` is torch-sys's (links = "tch"), seen by
/// the build script of a package that depends on torch-sys directly.
fn link_libtorch() {
    if let Some(lib) = std::env::var_os("DEP_TCH_LIBTORCH_LIB") {
        println!("cargo:rustc-link-arg=-Wl,-rpath={}", lib.to_string_lossy());
    }
    println!("cargo:rustc-link-arg=-Wl,--no-as-needed");
    println!("cargo:rustc-link-arg=-ltorch");
}
