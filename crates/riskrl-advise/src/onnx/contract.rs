//! The contract between a trained policy file and `riskrl propose` (docs/training.md,
//! "The ONNX contract"): the names and shapes of the graph's inputs and outputs, and
//! the metadata properties that say which observations the network reads and which
//! cells it was trained on.
//!
//! Inputs (f32, batch first): `grids [B, N_T, C, N_H, N_W]`, `tcp [B, N_T, N_TCP]`,
//! `actions [B, N_max, A]`, `mask [B, K]` (1 for a valid action type, 0 otherwise).
//! Outputs: `type_logits [B, K]` (invalid types set to −1e9), `param_mean [B, K, P]`,
//! `param_log_std [K, P]`, `value [B]`. `riskrl.observation` says how the TCP rows
//! are scaled ([`Observation`]); files written before the key existed read version 1.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::env::{
    ACTION_TOKEN, ACTION_TYPES, CHANNELS, EnvConfig, EnvSpec, Observation, TCP_ROW_BASE, TCP_ROW_PER_ZONE,
};
use riskrl_core::cell::Cell;

pub const INPUT_GRIDS: &str = "grids";
pub const INPUT_TCP: &str = "tcp";
pub const INPUT_ACTIONS: &str = "actions";
pub const INPUT_MASK: &str = "mask";
pub const OUTPUT_TYPE_LOGITS: &str = "type_logits";
pub const OUTPUT_PARAM_MEAN: &str = "param_mean";
pub const OUTPUT_PARAM_LOG_STD: &str = "param_log_std";
pub const OUTPUT_VALUE: &str = "value";

/// The logit an invalid action type gets: its probability is exactly 0 in f32.
pub const MASKED_LOGIT: f32 = -1e9;

/// Parameters per action (P).
pub const PARAMS: usize = 3;

/// Version of this contract; a policy file of another version is refused.
pub const CONTRACT_VERSION: u32 = 1;

/// Largest cell file digested (the cell loader's own cap is smaller).
const DIGEST_MAX_BYTES: u64 = 16 << 20;

/// A cell the policy was trained on: its name and the SHA-256 of its file's bytes.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct TrainedCell {
    pub name: String,
    pub sha256: String,
}

/// How the policy was trained (metadata `riskrl.training`, JSON).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainingSummary {
    pub cells: Vec<TrainedCell>,
    pub steps: u64,
    pub seed: u64,
    pub envs: usize,
    pub wall_s: f64,
    /// The ranges of the training cells' robots, extents, cycles and areas (absent in
    /// files written before it was recorded).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub set: Option<super::training_set::TrainingSet>,
}

/// Everything the metadata properties of a policy file say.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PolicyMetadata {
    pub riskrl_version: String,
    pub contract: u32,
    /// The observation encoding the network was trained on (`riskrl.observation`;
    /// files written before the key existed are version 1).
    pub observation: Observation,
    /// The policy resolution: frames, floor grid and surface points of the
    /// environment the network was trained in.
    pub env: EnvConfig,
    pub channels: Vec<String>,
    pub tcp_width: usize,
    pub max_actions: usize,
    pub action_token: usize,
    pub action_types: Vec<String>,
    pub params: usize,
    pub training: TrainingSummary,
}

/// The metadata keys, in the order they are written.
const KEYS: [&str; 14] = [
    "riskrl.version",
    "riskrl.contract",
    "riskrl.observation",
    "riskrl.frames",
    "riskrl.rows",
    "riskrl.cols",
    "riskrl.surface_points",
    "riskrl.channels",
    "riskrl.tcp_width",
    "riskrl.max_actions",
    "riskrl.action_token",
    "riskrl.action_types",
    "riskrl.params",
    "riskrl.training",
];

impl PolicyMetadata {
    /// The metadata of a policy trained on environments of `spec`'s sizes.
    pub fn for_spec(spec: &EnvSpec, training: TrainingSummary) -> PolicyMetadata {
        PolicyMetadata::new(spec.config, spec.tcp_width(), spec.cell.file.measures.max_actions, training)
    }

    /// The metadata of a policy at resolution `env` reading TCP rows of `tcp_width`
    /// values and `max_actions` action tokens (channels, action types and parameters are
    /// this riskrl's).
    pub fn new(env: EnvConfig, tcp_width: usize, max_actions: usize, training: TrainingSummary) -> PolicyMetadata {
        PolicyMetadata {
            riskrl_version: env!("CARGO_PKG_VERSION").into(),
            contract: CONTRACT_VERSION,
            observation: Observation::CURRENT,
            env,
            channels: CHANNELS.iter().map(|c| c.to_string()).collect(),
            tcp_width,
            max_actions,
            action_token: ACTION_TOKEN,
            action_types: ACTION_TYPES.iter().map(|c| c.to_string()).collect(),
            params: PARAMS,
            training,
        }
    }

    /// `(key, value)` pairs for the model's `metadata_props`.
    pub fn to_props(&self) -> Vec<(String, String)> {
        let training = serde_json::to_string(&self.training).expect("plain data serialises");
        let values = [
            self.riskrl_version.clone(),
            self.contract.to_string(),
            u32::from(self.observation).to_string(),
            self.env.frames.to_string(),
            self.env.rows.to_string(),
            self.env.cols.to_string(),
            self.env.surface_points.to_string(),
            self.channels.join(","),
            self.tcp_width.to_string(),
            self.max_actions.to_string(),
            self.action_token.to_string(),
            self.action_types.join(","),
            self.params.to_string(),
            training,
        ];
        KEYS.iter().map(|k| k.to_string()).zip(values).collect()
    }

    /// Reads the properties back.
    ///
    /// # Errors
    /// A missing key or a value that does not parse, as a sentence naming the key.
    pub fn from_props(props: &BTreeMap<String, String>) -> Result<PolicyMetadata, String> {
        let get = |key: &str| props.get(key).ok_or_else(|| format!("the metadata has no {key}; not a riskrl policy"));
        let number = |key: &str| -> Result<usize, String> {
            let v = get(key)?;
            v.trim().parse::<usize>().map_err(|_| format!("metadata {key} is {v:?}, not a whole number"))
        };
        let list = |key: &str| -> Result<Vec<String>, String> { Ok(get(key)?.split(',').map(String::from).collect()) };
        let contract = {
            let v = get("riskrl.contract")?;
            v.trim().parse::<u32>().map_err(|_| format!("metadata riskrl.contract is {v:?}, not a contract version"))?
        };
        if contract != CONTRACT_VERSION {
            return Err(format!(
                "the policy follows contract version {contract}; this riskrl reads version {CONTRACT_VERSION}"
            ));
        }
        // Absent in the files of riskrl 0.1, which all read version 1.
        let observation = match props.get("riskrl.observation") {
            None => Observation::V1,
            Some(v) => v.trim().parse::<u32>().ok().and_then(|n| Observation::try_from(n).ok()).ok_or_else(|| {
                format!(
                    "metadata riskrl.observation is {v:?}; this riskrl feeds observation versions 1 and {}",
                    u32::from(Observation::CURRENT)
                )
            })?,
        };
        let training = serde_json::from_str(get("riskrl.training")?).map_err(|e| {
            format!("metadata riskrl.training does not parse: {}", riskrl_core::files::clip(&e.to_string()))
        })?;
        Ok(PolicyMetadata {
            riskrl_version: get("riskrl.version")?.clone(),
            contract,
            observation,
            env: EnvConfig {
                frames: number("riskrl.frames")?,
                rows: number("riskrl.rows")?,
                cols: number("riskrl.cols")?,
                surface_points: number("riskrl.surface_points")?,
            },
            channels: list("riskrl.channels")?,
            tcp_width: number("riskrl.tcp_width")?,
            max_actions: number("riskrl.max_actions")?,
            action_token: number("riskrl.action_token")?,
            action_types: list("riskrl.action_types")?,
            params: number("riskrl.params")?,
            training,
        })
    }

    /// Why a cell's observations at this policy's resolution do not fit the
    /// network, or `None` when they do. `spec` is the cell's environment built with
    /// `self.env`.
    pub fn misfit(&self, spec: &EnvSpec) -> Option<String> {
        let ours = PolicyMetadata::for_spec(spec, self.training.clone());
        let mut differences = Vec::new();
        if ours.channels != self.channels {
            differences.push(format!(
                "grid channels {} (this riskrl: {})",
                self.channels.join(","),
                ours.channels.join(",")
            ));
        }
        if ours.action_types != self.action_types || ours.params != self.params {
            differences.push(format!(
                "action types {} with {} parameters (this riskrl: {} with {})",
                self.action_types.join(","),
                self.params,
                ours.action_types.join(","),
                ours.params
            ));
        }
        if ours.action_token != self.action_token {
            differences.push(format!("action tokens of {} (this riskrl: {})", self.action_token, ours.action_token));
        }
        if ours.max_actions != self.max_actions {
            differences.push(format!("measures.max_actions {} (this cell: {})", self.max_actions, ours.max_actions));
        }
        if ours.tcp_width != self.tcp_width {
            differences.push(format!(
                "TCP rows of {} values, i.e. measures.tcp_zone.max_zones {} (this cell: {})",
                self.tcp_width,
                zones_of(self.tcp_width),
                zones_of(ours.tcp_width)
            ));
        }
        (!differences.is_empty()).then(|| format!("the policy was trained for {}", differences.join(", ")))
    }

    /// Was the policy trained on this cell (same name and digest)? `None`: not on any
    /// cell of this name; `Some(false)`: on another version of it.
    pub fn trained_on(&self, name: &str, sha256: &str) -> Option<bool> {
        let same_name: Vec<&TrainedCell> = self.training.cells.iter().filter(|c| c.name == name).collect();
        (!same_name.is_empty()).then(|| same_name.iter().any(|c| c.sha256 == sha256))
    }
}

/// Zones shown in a TCP row of `width` values (see `EnvSpec::tcp_width`).
fn zones_of(width: usize) -> usize {
    width.saturating_sub(TCP_ROW_BASE) / TCP_ROW_PER_ZONE
}

/// SHA-256 of bytes, in hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// The digest of a cell as a policy has seen it: SHA-256 over the cell file, its URDF
/// and its trajectory CSV (each file's length, then its bytes), in hex. The policy file
/// records it for each training cell, so that `propose` can tell a cell the policy has
/// seen from one changed since, in the robot or the motion as much as in the layout.
/// Meshes are not included: a changed mesh under the same URDF goes unnoticed.
///
/// # Errors
/// When a file cannot be read (a message naming it).
pub fn cell_digest(cell: &Cell) -> Result<String, String> {
    let mut files = vec![(cell.path.as_path(), "cell file"), (cell.file.robot.urdf.as_path(), "URDF")];
    if let Some(csv) = &cell.file.trajectory.csv {
        files.push((csv.as_path(), "trajectory CSV"));
    }
    let mut all = Vec::new();
    for (path, what) in files {
        let bytes = riskrl_core::files::read_capped(path, what, DIGEST_MAX_BYTES)?;
        all.extend_from_slice(&(bytes.len() as u64).to_le_bytes());
        all.extend_from_slice(&bytes);
    }
    Ok(sha256_hex(&all))
}

/// The shape of each input and output the metadata promise, in the order inputs
/// (grids, tcp, actions, mask) then outputs, the batch dimension as `None`.
pub fn signature(m: &PolicyMetadata) -> [(&'static str, Vec<Option<usize>>); 8] {
    let (t, h, w, k, p) = (m.env.frames, m.env.rows, m.env.cols, m.action_types.len(), m.params);
    [
        (INPUT_GRIDS, vec![None, Some(t), Some(m.channels.len()), Some(h), Some(w)]),
        (INPUT_TCP, vec![None, Some(t), Some(m.tcp_width)]),
        (INPUT_ACTIONS, vec![None, Some(m.max_actions), Some(m.action_token)]),
        (INPUT_MASK, vec![None, Some(k)]),
        (OUTPUT_TYPE_LOGITS, vec![None, Some(k)]),
        (OUTPUT_PARAM_MEAN, vec![None, Some(k), Some(p)]),
        (OUTPUT_PARAM_LOG_STD, vec![Some(k), Some(p)]),
        (OUTPUT_VALUE, vec![None]),
    ]
}

/// Refuses a declared shape (−1 for a symbolic dimension) that does not fit `dims`
/// (`None`: the batch, any size).
pub fn check_declared(side: &str, name: &str, shape: &[i64], dims: &[Option<usize>]) -> Result<(), String> {
    let shown = |d: &[i64]| {
        d.iter().map(|v| if *v < 0 { "?".to_string() } else { v.to_string() }).collect::<Vec<_>>().join(" × ")
    };
    let expected: Vec<i64> = dims.iter().map(|d| d.map_or(-1, |v| v as i64)).collect();
    // A symbolic dimension (-1) in the file fits any size; a fixed one must be ours.
    let fits = shape.len() == dims.len()
        && shape.iter().zip(dims).all(|(got, want)| *got < 0 || want.is_none_or(|w| *got == w as i64));
    if !fits {
        return Err(format!("{side} `{name}` is declared {}, its metadata say {}", shown(shape), shown(&expected)));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn metadata() -> PolicyMetadata {
        PolicyMetadata {
            riskrl_version: "0.1.0".into(),
            contract: CONTRACT_VERSION,
            observation: Observation::CURRENT,
            env: EnvConfig { frames: 16, rows: 32, cols: 32, surface_points: 200 },
            channels: CHANNELS.iter().map(|c| c.to_string()).collect(),
            tcp_width: 12,
            max_actions: 16,
            action_token: ACTION_TOKEN,
            action_types: ACTION_TYPES.iter().map(|c| c.to_string()).collect(),
            params: PARAMS,
            training: TrainingSummary {
                cells: vec![TrainedCell { name: "a, b".into(), sha256: "00ff".into() }],
                steps: 4096,
                seed: 3,
                envs: 16,
                wall_s: 12.5,
                set: None,
            },
        }
    }

    #[test]
    fn metadata_round_trips_through_the_properties() {
        let m = metadata();
        let props: BTreeMap<String, String> = m.to_props().into_iter().collect();
        assert_eq!(props.len(), KEYS.len());
        assert_eq!(PolicyMetadata::from_props(&props).unwrap(), m);
    }

    #[test]
    fn missing_or_broken_metadata_is_named() {
        let mut props: BTreeMap<String, String> = metadata().to_props().into_iter().collect();
        props.insert("riskrl.rows".into(), "thirty".into());
        let e = PolicyMetadata::from_props(&props).unwrap_err();
        assert!(e.contains("riskrl.rows") && e.contains("thirty"), "{e}");
        props.remove("riskrl.frames");
        let e = PolicyMetadata::from_props(&props).unwrap_err();
        assert!(e.contains("riskrl.frames") && e.contains("not a riskrl policy"), "{e}");
        let mut props: BTreeMap<String, String> = metadata().to_props().into_iter().collect();
        props.insert("riskrl.contract".into(), "9".into());
        assert!(PolicyMetadata::from_props(&props).unwrap_err().contains("contract version 9"));
    }

    #[test]
    fn a_policy_without_an_observation_version_reads_version_1() {
        let mut props: BTreeMap<String, String> = metadata().to_props().into_iter().collect();
        assert_eq!(props["riskrl.observation"], "2");
        props.remove("riskrl.observation");
        assert_eq!(PolicyMetadata::from_props(&props).unwrap().observation, Observation::V1);
        props.insert("riskrl.observation".into(), "3".into());
        let e = PolicyMetadata::from_props(&props).unwrap_err();
        assert!(e.contains("riskrl.observation") && e.contains("\"3\"") && e.contains("versions 1 and 2"), "{e}");
    }

    #[test]
    fn the_digest_is_sha256_and_covers_the_robot_and_the_motion() {
        // FIPS 180-2, appendix B.1: SHA-256("abc").
        assert_eq!(sha256_hex(b"abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
        let examples = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
        let cell = Cell::load(&examples.join("workspace-sharing/cell.yaml")).unwrap();
        let digest = cell_digest(&cell).unwrap();
        assert_eq!(digest.len(), 64);
        let mut other_robot = cell.clone();
        other_robot.file.robot.urdf = examples.join("robots/arm7/arm7.urdf");
        assert_ne!(cell_digest(&other_robot).unwrap(), digest, "another URDF is another cell");
    }
}
