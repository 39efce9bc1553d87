//! Errors a user can act on, and the exit codes they map to (README "Exit codes").
//!
//! Bad input is never a panic: every check that looks at a user's file returns an
//! [`InputError`] naming the file, the key path inside it and what is wrong, and the
//! CLI prints it and exits with code 2 before any report is written.

use std::fmt;
use std::path::{Path, PathBuf};

/// Exit code when every risk is acceptable and every check passed.
pub const EXIT_OK: i32 = 0;
/// Exit code when a residual risk is unacceptable or a check failed.
pub const EXIT_UNACCEPTABLE: i32 = 1;
/// Exit code for invalid input or usage.
pub const EXIT_INVALID_INPUT: i32 = 2;
/// Exit code for a failure at run time that is not the input's fault.
pub const EXIT_RUNTIME: i32 = 3;

/// A problem with a file the user gave us.
#[derive(Debug, Clone, PartialEq)]
pub struct InputError {
    /// The file that is wrong (the cell file, a URDF, a mesh, a trajectory CSV ...).
    pub file: PathBuf,
    /// Dotted key path inside the file (`robot.stopping.joints.elbow_joint.time`),
    /// or empty when the whole file is at fault.
    pub key: String,
    /// What is wrong, in plain words.
    pub message: String,
}

impl InputError {
    pub fn new(file: &Path, key: impl Into<String>, message: impl Into<String>) -> Self {
        InputError { file: file.to_path_buf(), key: key.into(), message: message.into() }
    }

    /// A mistake on the command line (exit 2), naming the option where a file would be
    /// named: "command line: `--budget`: ...".
    pub fn usage(option: &str, message: impl Into<String>) -> Self {
        InputError::new(Path::new("command line"), option, message)
    }
}

/// Longest message text printed: the checks quote the user's text short already; this
/// keeps a message one readable line even where a check forgot to.
const MAX_MESSAGE_CHARS: usize = 240;

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let file = crate::text::shown_path(&self.file);
        let message = crate::text::first_line(&self.message, MAX_MESSAGE_CHARS);
        if self.key.is_empty() {
            write!(f, "{file}: {message}")
        } else {
            write!(f, "{file}: `{}`: {message}", crate::text::quote(&self.key))
        }
    }
}

impl std::error::Error for InputError {}

/// Any error the command line reports.
#[derive(Debug)]
pub enum Error {
    /// The input is wrong: exit code 2.
    Input(InputError),
    /// Something failed that the input could not have prevented: exit code 3.
    Runtime(String),
}

impl Error {
    /// A mistake on the command line (exit 2), naming the option ([`InputError::usage`]).
    pub fn usage(option: &str, message: impl Into<String>) -> Error {
        Error::Input(InputError::usage(option, message))
    }
}

impl Error {
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Input(_) => EXIT_INVALID_INPUT,
            Error::Runtime(_) => EXIT_RUNTIME,
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Input(e) => write!(f, "invalid input: {e}"),
            Error::Runtime(m) => write!(f, "{m}"),
        }
    }
}

impl std::error::Error for Error {}

impl From<InputError> for Error {
    fn from(e: InputError) -> Self {
        Error::Input(e)
    }
}

/// The closest of `candidates` to `word`, if it is close enough to be a likely typo.
pub fn did_you_mean<'a>(word: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let mut best: Option<(usize, &str)> = None;
    for c in candidates {
        let d = edit_distance(word, c);
        if best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, c));
        }
    }
    // A third of the word's length (at least 1, at least 2 for longer words) catches
    // swapped, missing or extra letters without suggesting unrelated keys.
    let allowed = (word.chars().count() / 3).max(1).max(if word.len() > 5 { 2 } else { 1 });
    best.filter(|(d, _)| *d <= allowed).map(|(_, c)| c)
}

/// Levenshtein distance over characters.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0; b.len() + 1];
    for (i, ca) in a.chars().enumerate() {
        cur[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let cost = usize::from(ca != *cb);
            cur[j + 1] = (prev[j] + cost).min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn suggests_close_keys_only() {
        let keys = ["surface_points", "payload", "moving_mass"];
        assert_eq!(did_you_mean("surface_point", keys), Some("surface_points"));
        assert_eq!(did_you_mean("paylod", keys), Some("payload"));
        assert_eq!(did_you_mean("colour", keys), None);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
    }
}
