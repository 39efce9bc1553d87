//! Running a policy file with ONNX Runtime (docs/training.md, "Proposing with a
//! trained policy").
//!
//! The runtime is a shared library loaded when `propose --model` first needs it (ort's
//! `load-dynamic`): the advisor binary links nothing of it, and every other command
//! runs without it. It is looked for, in this order, at
//! 1. `RISKRL_ONNXRUNTIME` (a file path; when set, nothing else is tried),
//! 2. `${XDG_CACHE_HOME:-$HOME/.cache}/riskrl/onnxruntime/libonnxruntime.so.1.31.1`,
//!    where `scripts/setup-ort.sh` puts it,
//! 3. beside the riskrl executable,
//! 4. the folders of `LD_LIBRARY_PATH`, then the usual system library folders.
//!
//! ort's own `init()` panics when the library is missing; `init_from` with a path
//! found here returns an error instead, which becomes exit code 3 with the way to
//! install it.
//!
//! A policy file is refused (exit 2, naming the file) before the runtime is looked
//! for when it is not ONNX, carries no riskrl metadata or its graph is not one
//! riskrl's exporter writes within the budgets of `onnx::audit`, and after the session is
//! built when its declared inputs and outputs do not have the names and sizes its
//! metadata promise.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use ort::environment::Environment;
use ort::session::Session;
use ort::value::{Outlet, TensorRef, ValueType};
use prost::Message;

use super::contract::{
    INPUT_ACTIONS, INPUT_GRIDS, INPUT_MASK, INPUT_TCP, OUTPUT_PARAM_LOG_STD, OUTPUT_PARAM_MEAN, OUTPUT_TYPE_LOGITS,
    OUTPUT_VALUE, PolicyMetadata, check_declared, signature,
};
use super::proto::ModelProto;
use crate::env::{TCP_ROW_BASE, TCP_ROW_PER_ZONE};
use riskrl_core::error::{Error, InputError};

/// The ONNX Runtime release riskrl is built against (ort's API level 31).
pub const ORT_VERSION: &str = "1.31.1";
/// The library's file name as the PyPI wheel ships it.
pub const LIBRARY_FILE: &str = "libonnxruntime.so.1.31.1";
/// Names the library may have in system folders (packages add the short links).
const LIBRARY_NAMES: [&str; 3] = [LIBRARY_FILE, "libonnxruntime.so.1", "libonnxruntime.so"];
/// The variable that names the library explicitly.
pub const LIBRARY_VAR: &str = "RISKRL_ONNXRUNTIME";
/// The folders searched after `LD_LIBRARY_PATH`: Debian/Ubuntu multiarch, then the
/// classic ones.
const SYSTEM_LIBRARY_DIRS: [&str; 5] =
    ["/usr/local/lib", "/usr/lib/x86_64-linux-gnu", "/lib/x86_64-linux-gnu", "/usr/lib", "/lib"];
/// How to get the runtime, said whenever it cannot be loaded.
const INSTALL_HINT: &str = "install it with `scripts/setup-ort.sh` from the riskrl repository (it puts \
     libonnxruntime.so.1.31.1 in ~/.cache/riskrl/onnxruntime), or set RISKRL_ONNXRUNTIME to the library's path";

/// Policy files larger than this are refused unread: the shipped policy is under 5 MB.
pub const MAX_MODEL_BYTES: u64 = 64 << 20;
/// A policy resolution larger than this is refused: one observation row of the grids
/// holds frames × channels × rows × cols values, and `propose` keeps one per rollout.
/// The default resolution (16 × 8 × 32 × 32) is an eighth of it.
pub const MAX_GRID_VALUES: usize = 1 << 20;
/// Fewest frames of a policy resolution (a cycle needs two), and the most surface points.
const MIN_FRAMES: usize = 2;
const MAX_SURFACE_POINTS: usize = 100_000;
/// ONNX Runtime threads inside one operator: the batches of `propose` (17 rows by
/// default) are too small to gain from more; threads only add synchronisation
/// (docs/benchmarks.md has the timings).
const INTRA_OP_THREADS: usize = 1;

/// The process's ONNX Runtime, loaded once; the error text when it could not be.
static RUNTIME: OnceLock<Result<Environment, String>> = OnceLock::new();

/// `${XDG_CACHE_HOME:-$HOME/.cache}/riskrl/onnxruntime`, where the set-up script puts
/// the library.
fn cache_dir() -> Option<PathBuf> {
    let cache = match std::env::var_os("XDG_CACHE_HOME").filter(|v| !v.is_empty()) {
        Some(c) => PathBuf::from(c),
        None => PathBuf::from(std::env::var_os("HOME").filter(|v| !v.is_empty())?).join(".cache"),
    };
    Some(cache.join("riskrl/onnxruntime"))
}

/// Where the runtime may be, in search order (see the module comment).
fn library_candidates() -> Vec<PathBuf> {
    let mut paths: Vec<PathBuf> = cache_dir().into_iter().map(|c| c.join(LIBRARY_FILE)).collect();
    let mut dirs: Vec<PathBuf> = Vec::new();
    if let Some(exe_dir) = std::env::current_exe().ok().and_then(|e| e.parent().map(Path::to_path_buf)) {
        dirs.push(exe_dir);
    }
    if let Some(ld) = std::env::var_os("LD_LIBRARY_PATH") {
        dirs.extend(std::env::split_paths(&ld).filter(|d| d.is_absolute()));
    }
    dirs.extend(SYSTEM_LIBRARY_DIRS.iter().map(PathBuf::from));
    for d in dirs {
        paths.extend(LIBRARY_NAMES.iter().map(|n| d.join(n)));
    }
    paths
}

/// Loads the library at `path` and builds the process's environment.
fn load_from(path: &Path) -> Result<Environment, String> {
    // ort resolves a relative path against the executable's folder first; riskrl means
    // the current folder, as everywhere else.
    let path = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
    let builder = ort::init_from(&path).map_err(|e| riskrl_core::files::clip(&e.to_string()))?;
    builder.with_name("riskrl").with_telemetry(false).build().map_err(|e| riskrl_core::files::clip(&e.to_string()))
}

fn load_runtime() -> Result<Environment, String> {
    if let Some(named) = std::env::var_os(LIBRARY_VAR).filter(|v| !v.is_empty()) {
        let path = PathBuf::from(named);
        let shown = path.display();
        if let Err(e) = riskrl_core::files::regular_file_len(&path, "ONNX Runtime library") {
            return Err(format!("{LIBRARY_VAR}={shown} cannot be used: {e}; {INSTALL_HINT}"));
        }
        return load_from(&path).map_err(|e| {
            format!("{LIBRARY_VAR}={shown} is not a usable ONNX Runtime {ORT_VERSION}: {e}; {INSTALL_HINT}")
        });
    }
    // The first file that exists and loads wins; a file that exists but fails (an older
    // release in a system folder) is reported if nothing after it loads.
    let mut failed = None;
    for path in library_candidates().iter().filter(|p| p.is_file()) {
        match load_from(path) {
            Ok(env) => return Ok(env),
            Err(e) => {
                failed.get_or_insert(format!(" ({} did not load: {e})", path.display()));
            }
        }
    }
    let cache = cache_dir().map(|d| format!("{}, ", d.display())).unwrap_or_default();
    Err(format!(
        "ONNX Runtime {ORT_VERSION} was not found in {cache}beside riskrl or in the system library folders{}; \
         {INSTALL_HINT}",
        failed.unwrap_or_default()
    ))
}

/// The process's ONNX Runtime.
///
/// # Errors
/// `Error::Runtime` (exit 3) with the way to install it when it is missing or unusable.
fn runtime() -> Result<&'static Environment, Error> {
    RUNTIME.get_or_init(load_runtime).as_ref().map_err(|e| Error::Runtime(e.clone()))
}

/// The largest log standard deviation a policy may output.
const MAX_LOG_STD: f32 = 20.0;

/// What one policy evaluation returns for a batch of B rows (K action types, P
/// parameters), row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct PolicyHeads {
    /// `[B, K]`, invalid types at `MASKED_LOGIT`.
    pub type_logits: Vec<f32>,
    /// `[B, K, P]`.
    pub param_mean: Vec<f32>,
    /// `[K, P]`: state independent.
    pub param_log_std: Vec<f32>,
    /// `[B]`.
    pub value: Vec<f32>,
}

/// A policy file loaded into an ONNX Runtime session, its metadata read and its
/// inputs and outputs checked against them.
pub struct Policy {
    pub path: PathBuf,
    /// SHA-256 of the file's bytes, hex.
    pub sha256: String,
    pub metadata: PolicyMetadata,
    session: Session,
}

impl Policy {
    /// Loads the policy file at `path`.
    ///
    /// # Errors
    /// `Error::Input` naming the file (and the metadata key) when it is not a riskrl
    /// policy; `Error::Runtime` when ONNX Runtime is missing.
    pub fn load(path: &Path) -> Result<Policy, Error> {
        let refuse = |key: &str, m: String| Error::Input(InputError::new(path, key, m));
        let bytes = riskrl_core::files::read_capped(path, "policy file", MAX_MODEL_BYTES).map_err(|e| refuse("", e))?;
        let metadata = read_metadata(&bytes).map_err(|(key, m)| refuse(&key, m))?;
        let sha256 = crate::onnx::contract::sha256_hex(&bytes);
        let env = runtime()?;
        let cannot = |e: String| refuse("", format!("ONNX Runtime cannot load it: {}", riskrl_core::files::clip(&e)));
        let session = Session::builder(env)
            .map_err(|e| cannot(e.to_string()))?
            .with_intra_threads(INTRA_OP_THREADS)
            .map_err(|e| cannot(e.to_string()))?
            .commit_from_memory(&bytes)
            .map_err(|e| cannot(e.to_string()))?;
        let policy = Policy { path: path.to_path_buf(), sha256, metadata, session };
        policy.check_signature().map_err(|m| refuse("", m))?;
        Ok(policy)
    }

    /// Row lengths of the four inputs for one environment: grids, tcp, actions, mask.
    pub fn row_lengths(&self) -> [usize; 4] {
        let m = &self.metadata;
        [
            m.env.frames * m.channels.len() * m.env.rows * m.env.cols,
            m.env.frames * m.tcp_width,
            m.max_actions * m.action_token,
            m.action_types.len(),
        ]
    }

    /// Why the graph's inputs and outputs, as ONNX Runtime sees them, do not match the
    /// metadata, if they do not.
    fn check_signature(&self) -> Result<(), String> {
        let (inputs, outputs) = (self.session.inputs(), self.session.outputs());
        for (i, (name, dims)) in signature(&self.metadata).iter().enumerate() {
            let (side, declared) = if i < 4 { ("input", inputs) } else { ("output", outputs) };
            let Some(outlet) = declared.iter().find(|o| o.name() == *name) else {
                let names: Vec<&str> = declared.iter().map(Outlet::name).collect();
                return Err(format!(
                    "the graph has no {side} `{name}` (its {side}s: {}); not a riskrl policy of this contract",
                    riskrl_core::files::clip(&names.join(", "))
                ));
            };
            check_outlet(side, name, outlet.dtype(), dims)?;
        }
        if inputs.len() != 4 {
            return Err(format!(
                "the graph has {} inputs; a riskrl policy has exactly grids, tcp, actions and mask",
                inputs.len()
            ));
        }
        Ok(())
    }

    /// Evaluates the policy on `batch` rows of observations (row-major, each part as
    /// long as `row_lengths` says).
    ///
    /// # Errors
    /// `Error::Input` naming the policy file when the run fails or returns outputs of
    /// other sizes than its metadata promise.
    pub fn run(
        &mut self,
        batch: usize,
        grids: &[f32],
        tcp: &[f32],
        actions: &[f32],
        mask: &[f32],
    ) -> Result<PolicyHeads, Error> {
        let m = &self.metadata;
        let (t, h, w, k, p) = (m.env.frames, m.env.rows, m.env.cols, m.action_types.len(), m.params);
        let path = self.path.clone();
        let refuse = move |e: String| Error::Input(InputError::new(&path, "", e));
        let ort_error = |e: ort::Error| riskrl_core::files::clip(&e.to_string());
        let inputs = ort::inputs![
            INPUT_GRIDS => TensorRef::from_array_view(([batch, t, m.channels.len(), h, w], grids)).map_err(|e| refuse(ort_error(e)))?,
            INPUT_TCP => TensorRef::from_array_view(([batch, t, m.tcp_width], tcp)).map_err(|e| refuse(ort_error(e)))?,
            INPUT_ACTIONS => TensorRef::from_array_view(([batch, m.max_actions, m.action_token], actions)).map_err(|e| refuse(ort_error(e)))?,
            INPUT_MASK => TensorRef::from_array_view(([batch, k], mask)).map_err(|e| refuse(ort_error(e)))?,
        ];
        let outputs =
            self.session.run(inputs).map_err(|e| refuse(format!("the policy failed to run: {}", ort_error(e))))?;
        let take = |name: &str, len: usize| -> Result<Vec<f32>, Error> {
            let value = outputs.get(name).ok_or_else(|| refuse(format!("the policy returned no `{name}`")))?;
            let (_, data) = value
                .try_extract_tensor::<f32>()
                .map_err(|e| refuse(format!("output `{name}` is not an f32 tensor: {}", ort_error(e))))?;
            if data.len() != len {
                return Err(refuse(format!("output `{name}` has {} values; its metadata promise {len}", data.len())));
            }
            if data.iter().any(|v| !v.is_finite()) {
                return Err(refuse(format!(
                    "output `{name}` holds values that are not finite numbers: the policy is broken"
                )));
            }
            Ok(data.to_vec())
        };
        let param_log_std = take(OUTPUT_PARAM_LOG_STD, k * p)?;
        // exp(log_std) overflows f32 past about 88, and ∞ × a zero draw is NaN: a
        // standard deviation past e^20 in the [-1, 1] action scale is a broken policy.
        if param_log_std.iter().any(|&v| v > MAX_LOG_STD) {
            return Err(refuse(format!(
                "output `{OUTPUT_PARAM_LOG_STD}` holds values above {MAX_LOG_STD}: the policy is broken"
            )));
        }
        Ok(PolicyHeads {
            type_logits: take(OUTPUT_TYPE_LOGITS, batch * k)?,
            param_mean: take(OUTPUT_PARAM_MEAN, batch * k * p)?,
            param_log_std,
            value: take(OUTPUT_VALUE, batch)?,
        })
    }
}

/// Refuses an input or output of another element type or fixed size than `dims`
/// (`None`: the batch, any size).
fn check_outlet(side: &str, name: &str, dtype: &ValueType, dims: &[Option<usize>]) -> Result<(), String> {
    let ValueType::Tensor { ty, shape, .. } = dtype else {
        return Err(format!("{side} `{name}` is not a tensor"));
    };
    if *ty != ort::value::TensorElementType::Float32 {
        return Err(format!("{side} `{name}` holds {ty}, not 32-bit floats"));
    }
    check_declared(side, name, shape, dims)
}

/// The riskrl metadata of a policy file's bytes, once its graph passed the audit
/// against the exporter's (`onnx::audit`): (key, what is wrong) when it is not ONNX,
/// not a riskrl policy, or a graph that could build more than its budgets allow.
fn read_metadata(bytes: &[u8]) -> Result<PolicyMetadata, (String, String)> {
    let file = |m: &str| (String::new(), m.to_string());
    if bytes.is_empty() {
        return Err(file("is empty; give a policy file written by `riskrl train` or `riskrl export`"));
    }
    let model = ModelProto::decode(bytes)
        .map_err(|_| file("is not an ONNX model (it does not decode as one); give a policy file written by riskrl"))?;
    if model.graph.is_none() {
        return Err(file("is not an ONNX model (it holds no graph); give a policy file written by riskrl"));
    }
    let props: BTreeMap<String, String> =
        model.metadata_props.iter().map(|e| (e.key.clone(), e.value.clone())).collect();
    let in_metadata = |m: String| ("metadata".to_string(), m);
    let metadata = PolicyMetadata::from_props(&props).map_err(in_metadata)?;
    check_resolution(&metadata).map_err(in_metadata)?;
    super::audit::audit(&model, &metadata)?;
    Ok(metadata)
}

/// Refuses a policy resolution no cell could be observed at, before any environment is
/// built at it.
fn check_resolution(m: &PolicyMetadata) -> Result<(), String> {
    let e = &m.env;
    let grid_values =
        [e.frames, m.channels.len(), e.rows, e.cols].iter().try_fold(1usize, |acc, v| acc.checked_mul(*v));
    if e.frames < MIN_FRAMES || e.rows == 0 || e.cols == 0 || e.surface_points == 0 {
        return Err(format!(
            "the policy resolution ({} frames, {} × {} cells, {} surface points) has a size below the least of \
             2 frames, 1 cell and 1 point",
            e.frames, e.cols, e.rows, e.surface_points
        ));
    }
    let max_tcp_width = TCP_ROW_BASE + TCP_ROW_PER_ZONE * riskrl_core::cell::MAX_ZONES;
    if m.max_actions > riskrl_core::cell::MAX_ACTIONS || m.tcp_width > max_tcp_width {
        return Err(format!(
            "the policy reads {} actions and TCP rows of {} values; a cell has at most {} actions and {} zones \
             ({max_tcp_width} values)",
            m.max_actions,
            m.tcp_width,
            riskrl_core::cell::MAX_ACTIONS,
            riskrl_core::cell::MAX_ZONES
        ));
    }
    if grid_values.is_none_or(|v| v > MAX_GRID_VALUES) || e.surface_points > MAX_SURFACE_POINTS {
        return Err(format!(
            "the policy resolution ({} frames, {} × {} cells, {} surface points) is over the limit of \
             {MAX_GRID_VALUES} grid values and {MAX_SURFACE_POINTS} points",
            e.frames, e.cols, e.rows, e.surface_points
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bytes_that_are_not_a_riskrl_policy_are_named() {
        assert!(read_metadata(b"").unwrap_err().1.contains("empty"));
        let e = read_metadata(&[0xff; 64]).unwrap_err();
        assert!(e.1.contains("not an ONNX model"), "{e:?}");
        let bare = super::super::graph::GraphBuilder::new("g").finish("", &[]);
        let e = read_metadata(&super::super::graph::encode(&bare)).unwrap_err();
        assert_eq!(e.0, "metadata");
        assert!(e.1.contains("not a riskrl policy"), "{e:?}");
    }

    #[test]
    fn the_search_order_starts_with_the_cache_and_ends_in_system_folders() {
        let c = library_candidates();
        assert!(c[0].ends_with(Path::new("riskrl/onnxruntime").join(LIBRARY_FILE)), "{c:?}");
        assert_eq!(c.last().unwrap(), &Path::new("/lib/libonnxruntime.so"));
    }
}
