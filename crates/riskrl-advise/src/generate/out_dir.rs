//! The output folder of `riskrl generate`: created, or emptied of an earlier run's
//! output, and nothing else touched (riskrl never deletes a user's files).

use std::path::Path;

use super::arms::ARMS;
use super::{CELL_FILES, MARKER_FILE};
use riskrl_core::error::Error;
use riskrl_core::files::plain_io_error;
use riskrl_core::text::shown_path;

/// Creates `dir`, or checks that it is empty or holds only an earlier run's output
/// (the marker file, `robots/` with the built-in URDFs, `cell-*/` with the files of
/// [`CELL_FILES`]), which is then removed. Anything else in it is refused: riskrl
/// never deletes a user's files.
pub(super) fn prepare_out_dir(dir: &Path) -> Result<(), Error> {
    let shown = shown_path(dir);
    if !dir.exists() {
        let parent = match dir.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        if !parent.is_dir() {
            return Err(Error::usage(
                "--out",
                format!("the folder {} does not exist; create it first", shown_path(parent)),
            ));
        }
        return std::fs::create_dir(dir)
            .map_err(|e| Error::usage("--out", format!("cannot create {shown}: {}", plain_io_error(&e))));
    }
    if !dir.is_dir() {
        return Err(Error::usage("--out", format!("{shown} is not a folder")));
    }
    let entries = list_dir(dir)?;
    if entries.is_empty() {
        return Ok(());
    }
    let refuse = |what: &str| {
        Error::usage(
            "--out",
            format!("{shown} holds {what}, which `riskrl generate` did not write; give an empty or new folder"),
        )
    };
    if !entries.iter().any(|n| n == MARKER_FILE) {
        return Err(refuse("files"));
    }
    let mut cell_dirs = Vec::new();
    for name in &entries {
        let path = dir.join(name);
        let written = if name == MARKER_FILE {
            is_plain(&path, FileKind::File)
        } else if name == "robots" {
            holds_only_robots(&path)?
        } else if name.starts_with("cell-") && is_plain(&path, FileKind::Folder) {
            cell_dirs.push(path.clone());
            list_dir(&path)?.iter().all(|n| CELL_FILES.contains(&n.as_str()) && is_plain(&path.join(n), FileKind::File))
        } else {
            false
        };
        if !written {
            return Err(refuse(&format!("`{}`", riskrl_core::text::quote(name))));
        }
    }
    let remove = |r: std::io::Result<()>, path: &Path| {
        r.map_err(|e| Error::Runtime(format!("cannot remove {}: {}", shown_path(path), plain_io_error(&e))))
    };
    for d in cell_dirs {
        for name in CELL_FILES {
            let file = d.join(name);
            if file.exists() {
                remove(std::fs::remove_file(&file), &file)?;
            }
        }
        remove(std::fs::remove_dir(&d), &d)?;
    }
    Ok(())
}

/// Whether `robots/` holds nothing but the built-in URDFs in their folders.
fn holds_only_robots(dir: &Path) -> Result<bool, Error> {
    if !is_plain(dir, FileKind::Folder) {
        return Ok(false);
    }
    for name in list_dir(dir)? {
        let folder = dir.join(&name);
        let Some(arm) = ARMS.iter().find(|a| a.name == name) else { return Ok(false) };
        if !is_plain(&folder, FileKind::Folder) {
            return Ok(false);
        }
        let urdf = format!("{}.urdf", arm.name);
        if !list_dir(&folder)?.iter().all(|n| *n == urdf && is_plain(&folder.join(n), FileKind::File)) {
            return Ok(false);
        }
    }
    Ok(true)
}

#[derive(Clone, Copy, PartialEq)]
enum FileKind {
    File,
    Folder,
}

/// Whether `path` is a file or folder of its own, not a symbolic link: a link in an
/// earlier output would make riskrl overwrite or delete a file elsewhere.
fn is_plain(path: &Path, kind: FileKind) -> bool {
    std::fs::symlink_metadata(path).is_ok_and(|m| match kind {
        FileKind::File => m.is_file(),
        FileKind::Folder => m.is_dir(),
    })
}

fn list_dir(dir: &Path) -> Result<Vec<String>, Error> {
    let read = std::fs::read_dir(dir)
        .map_err(|e| Error::usage("--out", format!("cannot read {}: {}", shown_path(dir), plain_io_error(&e))))?;
    let mut names = Vec::new();
    for entry in read {
        let entry = entry
            .map_err(|e| Error::usage("--out", format!("cannot read {}: {}", shown_path(dir), plain_io_error(&e))))?;
        names.push(entry.file_name().to_string_lossy().into_owned());
    }
    names.sort();
    Ok(names)
}
