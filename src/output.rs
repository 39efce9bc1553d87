//! The files a command writes (`--out`, `--svg`): checked before any work, written
//! whole or not at all.

use std::io::Write;
use std::path::{Path, PathBuf};

use riskrl_core::error::Error;
use riskrl_core::files::plain_io_error;
use riskrl_core::text::shown_path;

/// Refuses an output path the run could not write at its end, before the run: a folder
/// that does not exist, a path that is a folder or not a regular file, a folder that
/// takes no new file (read-only, or a full device: a byte is written to a probe file
/// beside it, and the probe removed).
pub fn check_output_path(path: &Path, option: &str) -> Result<(), Error> {
    let folder = folder_of(path);
    if !folder.is_dir() {
        return Err(Error::usage(option, format!("the folder {} does not exist; create it first", shown_path(folder))));
    }
    if let Ok(meta) = std::fs::metadata(path) {
        if meta.is_dir() {
            return Err(Error::usage(option, format!("{} is a folder; name a file in it", shown_path(path))));
        }
        if !meta.is_file() {
            return Err(Error::usage(option, format!("{} is not a regular file; name a file", shown_path(path))));
        }
    }
    let probe = probe_path(path);
    let written = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
        .and_then(|mut f| f.write_all(b"\n").and_then(|()| f.sync_all()));
    let _ = std::fs::remove_file(&probe);
    written.map_err(|e| Error::usage(option, format!("cannot write in {}: {}", shown_path(folder), plain_io_error(&e))))
}

/// Writes an output file whole: to a temporary file beside it, then renamed over it,
/// so that a failure leaves no partial file. A failure is the option's usage error.
pub fn write_output(path: &Path, option: &str, text: &str) -> Result<(), Error> {
    let part = part_path(path);
    let written = std::fs::write(&part, text).and_then(|()| std::fs::rename(&part, path));
    written.map_err(|e| {
        let _ = std::fs::remove_file(&part);
        Error::usage(option, format!("cannot write {}: {}", shown_path(path), plain_io_error(&e)))
    })
}

fn folder_of(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// A name beside `path` no other run of this process uses.
fn beside(path: &Path, tag: &str) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    folder_of(path).join(format!(".{name}.{tag}-{}", std::process::id()))
}

fn probe_path(path: &Path) -> PathBuf {
    beside(path, "riskrl-probe")
}

fn part_path(path: &Path) -> PathBuf {
    beside(path, "riskrl-part")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_folder_a_device_and_a_missing_folder_are_refused_before_the_work() {
        let dir = std::env::temp_dir().join(format!("riskrl-output-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let refusal = |p: &Path| check_output_path(p, "--out").unwrap_err().to_string();
        assert!(refusal(&dir).contains("is a folder"), "{}", refusal(&dir));
        assert!(refusal(&dir.join("no/such.yaml")).contains("does not exist"));
        if Path::new("/dev/full").exists() {
            assert!(refusal(Path::new("/dev/full")).contains("not a regular file"));
        }
        let ok = dir.join("proposed.yaml");
        check_output_path(&ok, "--out").unwrap();
        assert!(!ok.exists(), "the check leaves no file");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0, "nor a probe");
        write_output(&ok, "--out", "measures: []\n").unwrap();
        assert_eq!(std::fs::read_to_string(&ok).unwrap(), "measures: []\n");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1, "no part file is left");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
