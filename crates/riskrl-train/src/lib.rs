//! Learning to propose measures (docs/training.md, "Policy network"): PPO over a vectorised environment with a
//! hybrid action (a masked categorical action type plus Gaussian parameters).
//!
//! The environment trait, the rollout storage and CartPole need no libtorch; the
//! networks and the PPO update do. The whole crate is the `riskrl` command's `train`
//! feature.

pub mod cartpole;
pub mod risk_env;
pub mod rollout;

pub mod adam;
pub mod export;
pub mod imitate;
pub mod mlp;
pub mod policy;
pub mod ppo;
pub mod train;

/// A file the training could not read or write, named.
fn file_error(what: &str, path: &std::path::Path, e: impl std::fmt::Display) -> riskrl_core::error::Error {
    riskrl_core::error::Error::Runtime(format!("cannot {what} {}: {e}", riskrl_core::text::shown_path(path)))
}

/// A cell name as a file name: letters, digits, '-' and '_' kept, the rest '_'.
fn safe_file_stem(name: &str) -> String {
    let s: String = name
        .chars()
        .take(80)
        .map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' })
        .collect();
    if s.is_empty() { "cell".into() } else { s }
}

/// How one part of an observation is kept in the rollout buffer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Encoding {
    /// Any f32, stored as is.
    Float,
    /// Values k / `steps` for k in 0..=255 (grid channels are 0/1 or a level 0..5),
    /// stored as the byte k: a 64 × 64 rollout of f32 grid stacks would not fit memory.
    Levels { steps: u8 },
}

/// A named, contiguous slice of an environment's flat observation row.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ObsPart {
    pub name: &'static str,
    pub len: usize,
    pub encoding: Encoding,
}

/// What the learner needs to know about an environment's observations and actions.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EnvShape {
    /// The parts of one observation row, in order.
    pub observation: Vec<ObsPart>,
    /// K: number of action types (the categorical head).
    pub action_types: usize,
    /// P: number of continuous parameters per action (0 for a plain discrete task).
    pub params: usize,
}

impl EnvShape {
    pub fn obs_len(&self) -> usize {
        self.observation.iter().map(|p| p.len).sum()
    }

    /// Each part of `row` (one observation row) with its values.
    pub fn parts_of<'a>(&'a self, row: &'a [f32]) -> impl Iterator<Item = (&'a ObsPart, &'a [f32])> {
        self.observation.iter().scan(0, move |at, part| {
            *at += part.len;
            Some((part, &row[*at - part.len..*at]))
        })
    }

    /// The values of a row in parts encoded as levels, and in float parts.
    pub fn encoded_lens(&self) -> (usize, usize) {
        self.observation.iter().fold((0, 0), |(l, f), p| match p.encoding {
            Encoding::Levels { .. } => (l + p.len, f),
            Encoding::Float => (l, f + p.len),
        })
    }
}

/// Rows of 8 values with parts of both encodings interleaved (floats 2, levels k/5 3,
/// floats 1, levels k/2 2), for tests of how rows are split and stored.
#[cfg(test)]
pub(crate) fn interleaved_shape() -> EnvShape {
    let part = |name, len, encoding| ObsPart { name, len, encoding };
    EnvShape {
        observation: vec![
            part("a", 2, Encoding::Float),
            part("b", 3, Encoding::Levels { steps: 5 }),
            part("c", 1, Encoding::Float),
            part("d", 2, Encoding::Levels { steps: 2 }),
        ],
        action_types: 1,
        params: 0,
    }
}

/// What one environment reports after a step.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Outcome {
    pub reward: f32,
    /// The episode reached a terminal state: nothing follows, its value is 0.
    pub terminated: bool,
    /// The episode was cut off by a limit the observation does not show (a time
    /// limit): the learner bootstraps it with the value of its final observation.
    pub truncated: bool,
    /// The episode ended having reached its goal (for success rates).
    pub success: bool,
}

impl Outcome {
    pub fn ended(&self) -> bool {
        self.terminated || self.truncated
    }
}

/// A vector of environments stepped together with fixed-length rollouts.
pub trait VecEnvironment {
    fn shape(&self) -> EnvShape;
    fn num_envs(&self) -> usize;
    /// Writes every environment's observation row (`num_envs × obs_len`), its valid
    /// action types (`num_envs × K`) and, per type, the parameters that type uses
    /// (`num_envs × K × P`): the log-probability of an action sums only those.
    fn observe(&self, obs: &mut [f32], type_mask: &mut [bool], param_use: &mut [bool]);
    /// Steps each environment with its type and raw parameter sample (`num_envs × P`,
    /// unclipped: clipping to the valid range is the environment's job). Ended
    /// episodes are reset; a truncated one first writes its final observation into
    /// its row of `final_obs`, for the bootstrap.
    fn step(&mut self, kinds: &[usize], params: &[f32], out: &mut [Outcome], final_obs: &mut [f32]);
}
