//! Evaluation on many machines: `eval DIR --shard I/N --out OUT` proposes for the
//! cells whose place in the folder's sorted list is I modulo N and writes one JSON
//! file per cell into OUT; `eval merge OUT...` reads them back and summarises them as
//! one run would. The scheduler is the user's (a Slurm array, a Kubernetes Indexed
//! Job): riskrl only splits the folder the same way on every machine and refuses to
//! merge what does not belong together.
//!
//! Each result file holds the run's options ([`EvalRun`]); the merge refuses files of
//! different runs, a cell twice, a cell missing (a shard that did not run or finish),
//! and files that are cut short. A result is written under a temporary name and
//! renamed, so that a merge never sees half a file from a shard still running.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{CellEntry, CellResult, EvalReport, MAX_EVAL_CELLS, summarise};
use crate::propose::{ProposeOptions, Proposer};
use riskrl_core::error::{Error, InputError};
use riskrl_core::text::{quote, shown_path};

/// Shard `index` of `count`, counted from 0 as `SLURM_ARRAY_TASK_ID` (with
/// `--array=0-N-1`) and `JOB_COMPLETION_INDEX` count them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

/// The option's name in messages.
const SHARD_OPTION: &str = "--shard";

fn usage(option: &str, message: String) -> InputError {
    InputError::new(Path::new("command line"), option, message)
}

impl Shard {
    /// The whole folder in one process.
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    /// `I/N` as the command line gives it.
    ///
    /// # Errors
    /// Not two whole numbers, no shard, more shards than a folder may hold cells, or
    /// I not below N.
    pub fn parse(text: &str) -> Result<Shard, InputError> {
        let shape = || {
            usage(SHARD_OPTION, format!("`{}` is not I/N, shard I of N counted from 0 (0/3, 1/3 and 2/3)", quote(text)))
        };
        let (i, n) = text.split_once('/').ok_or_else(shape)?;
        let whole = |part: &str| part.parse::<usize>().map_err(|_| shape());
        let (index, count) = (whole(i)?, whole(n)?);
        if count == 0 {
            return Err(usage(SHARD_OPTION, "N is the number of shards, at least 1".into()));
        }
        if count > MAX_EVAL_CELLS {
            return Err(usage(
                SHARD_OPTION,
                format!("at most {MAX_EVAL_CELLS} shards (a folder holds at most that many cells); got {count}"),
            ));
        }
        if index >= count {
            return Err(usage(
                SHARD_OPTION,
                format!(
                    "shard {index} of {count} does not exist: shards are counted from 0 to {} (a Slurm array \
                     --array=0-{}, or JOB_COMPLETION_INDEX)",
                    count - 1,
                    count - 1
                ),
            ));
        }
        Ok(Shard { index, count })
    }

    /// The cell at `index` of the folder's sorted list is this shard's.
    pub fn holds(&self, index: usize) -> bool {
        index % self.count == self.index
    }

    /// Every shard of a folder of `cells` cells has at least one: a shard with none
    /// could not be told from one that never ran.
    ///
    /// # Errors
    /// More shards than cells.
    pub fn fits(&self, cells: usize) -> Result<(), InputError> {
        if self.count > cells {
            return Err(usage(
                SHARD_OPTION,
                format!(
                    "{} shards for a folder of {}: some shards would have no cell; use at most {}",
                    self.count,
                    riskrl_core::text::count(cells, "cell", "cells"),
                    riskrl_core::text::count(cells, "shard", "shards")
                ),
            ));
        }
        Ok(())
    }
}

/// What makes a run: everything that decides the results, the same in every file of
/// one run and compared by the merge.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvalRun {
    pub riskrl_version: String,
    /// `search cem` or `policy`.
    pub proposer: String,
    /// The policy file, as given, and the SHA-256 of its bytes.
    pub model: Option<String>,
    pub model_sha256: Option<String>,
    /// The policy's sampled rollouts.
    pub samples: Option<usize>,
    pub seed: u64,
    pub budget_s: f64,
    pub polish_moves: usize,
    pub alternatives: usize,
    /// `--cost` weights over the cells' own.
    pub cost: Option<String>,
    /// The folder's cells, and the SHA-256 of their names in order (one per line).
    pub cells: usize,
    pub cells_sha256: String,
    pub shards: usize,
}

impl EvalRun {
    /// The run of `options` over the folder's `cells` in `shards` shards; `model_sha256`
    /// is the policy file's digest (policy proposer).
    pub fn new(options: &ProposeOptions, model_sha256: Option<String>, cells: &[CellEntry], shards: usize) -> EvalRun {
        let names: Vec<&str> = cells.iter().map(|c| c.entry.as_str()).collect();
        let (proposer, seed) = match &options.proposer {
            Proposer::Search(cem) => ("search cem", cem.seed),
            Proposer::Policy(p) => ("policy", p.seed),
        };
        // A search started from a policy is another run than a cold one: the policy is
        // part of it.
        let policy = options.policy();
        let (model, samples) = (policy.map(|p| shown_path(&p.model)), policy.map(|p| p.samples));
        EvalRun {
            riskrl_version: env!("CARGO_PKG_VERSION").into(),
            proposer: proposer.into(),
            model,
            model_sha256,
            samples,
            seed,
            budget_s: options.budget.as_secs_f64(),
            polish_moves: options.polish_moves,
            alternatives: options.alternatives,
            cost: options.cost.as_ref().map(|c| c.text().to_string()),
            cells: cells.len(),
            cells_sha256: crate::onnx::contract::sha256_hex(names.join("\n").as_bytes()),
            shards,
        }
    }

    /// The first key whose value differs from `other`'s, with both values as JSON.
    fn first_difference(&self, other: &EvalRun) -> Option<(String, String, String)> {
        let (a, b) = (serde_json::to_value(self).ok()?, serde_json::to_value(other).ok()?);
        let (a, b) = (a.as_object()?, b.as_object()?);
        a.iter().find(|(k, v)| b.get(*k) != Some(v)).map(|(k, v)| {
            let theirs = b.get(k).map(|w| w.to_string()).unwrap_or_default();
            (k.clone(), v.to_string(), theirs)
        })
    }
}

/// What a result file is, its first key.
pub const RECORD_FORMAT: &str = "riskrl eval result 1";

/// A result file is far smaller than this (a few kilobytes); more is not one.
pub const MAX_RECORD_BYTES: u64 = 1 << 20;

/// One cell's result as a shard writes it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CellRecord {
    /// [`RECORD_FORMAT`].
    pub format: String,
    pub run: EvalRun,
    /// The shard that wrote it.
    pub shard: usize,
    /// The cell's place in the folder's sorted list.
    pub index: usize,
    /// The cell's name in the folder (its file, or its folder for a `cell.yaml`).
    pub entry: String,
    pub result: CellResult,
}

impl CellRecord {
    pub fn new(run: &EvalRun, shard: Shard, c: &CellEntry, result: CellResult) -> CellRecord {
        CellRecord {
            format: RECORD_FORMAT.into(),
            run: run.clone(),
            shard: shard.index,
            index: c.index,
            entry: c.entry.clone(),
            result,
        }
    }

    /// The file's text: pretty JSON, numbers rounded as every riskrl JSON rounds them.
    pub fn text(&self) -> Result<String, Error> {
        riskrl_core::text::to_json_pretty(self)
            .map(|t| t + "\n")
            .map_err(|e| Error::Runtime(format!("cannot write JSON: {e}")))
    }

    /// The record as its file reads back: a whole run is summarised from exactly the
    /// numbers a merge of shard files would see.
    pub fn canonical(&self) -> Result<CellRecord, Error> {
        serde_json::from_str(&self.text()?).map_err(|e| Error::Runtime(format!("cannot read back JSON: {e}")))
    }

    /// The file this record goes to in `out`.
    pub fn path_in(&self, out: &Path) -> PathBuf {
        out.join(format!("{}.json", self.entry))
    }

    /// Writes the record into `out` under a temporary name, then renames it: a reader
    /// sees the whole file or none.
    ///
    /// # Errors
    /// The file cannot be written (exit 3: `out` was found writable before the work).
    pub fn write(&self, out: &Path) -> Result<PathBuf, Error> {
        let path = self.path_in(out);
        let partial = out.join(format!("{}.json.{}.partial", self.entry, std::process::id()));
        let failed = |e: std::io::Error| {
            let _ = std::fs::remove_file(&partial);
            Error::Runtime(format!("cannot write {}: {}", shown_path(&path), riskrl_core::files::plain_io_error(&e)))
        };
        std::fs::write(&partial, self.text()?).map_err(failed)?;
        std::fs::rename(&partial, &path).map_err(failed)?;
        Ok(path)
    }
}

/// Makes `out` ready for result files: a folder (created if missing) riskrl can write
/// in, found so before any proposal.
///
/// # Errors
/// `out` is a file, cannot be created or cannot be written in.
pub fn prepare_out(out: &Path) -> Result<(), InputError> {
    let refuse = |why: String| usage("--out", format!("{}: {why}", shown_path(out)));
    if out.exists() && !out.is_dir() {
        return Err(refuse("is not a folder; --out is the folder the result files go to".into()));
    }
    let io = |e: std::io::Error| riskrl_core::files::plain_io_error(&e);
    std::fs::create_dir_all(out).map_err(|e| refuse(format!("cannot create the folder: {}", io(e))))?;
    let probe = out.join(format!(".riskrl-write-test.{}", std::process::id()));
    std::fs::write(&probe, b"").map_err(|e| refuse(format!("cannot write in the folder: {}", io(e))))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// The result files named by `inputs`: the `*.json` directly in each folder (a
/// shard's temporary files end otherwise), and each file as given.
fn record_files(inputs: &[PathBuf]) -> Result<Vec<PathBuf>, InputError> {
    let mut files = Vec::new();
    for input in inputs {
        let refuse = |m: String| InputError::new(input, "", m);
        if input.is_dir() {
            let entries = std::fs::read_dir(input)
                .map_err(|e| refuse(format!("cannot read: {}", riskrl_core::files::plain_io_error(&e))))?;
            let mut here: Vec<PathBuf> = entries
                .flatten()
                .map(|e| e.path())
                .filter(|p| p.is_file() && p.extension().is_some_and(|x| x == "json"))
                .collect();
            if here.is_empty() {
                return Err(refuse("holds no eval results (`*.json` written by `riskrl eval --shard`)".into()));
            }
            here.sort();
            files.extend(here);
        } else if input.exists() {
            files.push(input.clone());
        } else {
            return Err(refuse("cannot read: no such file or folder".into()));
        }
        if files.len() > MAX_EVAL_CELLS {
            return Err(refuse(format!("makes more than {MAX_EVAL_CELLS} result files, more than a run has cells")));
        }
    }
    Ok(files)
}

/// One result file, read and checked on its own.
fn read_record(path: &Path) -> Result<CellRecord, InputError> {
    let refuse = |m: String| InputError::new(path, "", m);
    let text = riskrl_core::files::read_capped_text(path, "eval result", MAX_RECORD_BYTES).map_err(refuse)?;
    let record: CellRecord = serde_json::from_str(&text).map_err(|e| {
        refuse(if e.is_eof() {
            format!(
                "is cut short (line {}): a copy that did not finish, or not a riskrl eval result; copy it again or \
                 rerun its shard",
                e.line()
            )
        } else {
            format!("is not a result file of `riskrl eval --shard` {}: {e}", env!("CARGO_PKG_VERSION"))
        })
    })?;
    if record.format != RECORD_FORMAT {
        return Err(refuse(format!("`format` is `{}`; this riskrl reads `{RECORD_FORMAT}`", quote(&record.format))));
    }
    let run = &record.run;
    let inconsistent = if !(1..=MAX_EVAL_CELLS).contains(&run.cells) {
        Some(format!("`run.cells` is {}, not 1 to {MAX_EVAL_CELLS}", run.cells))
    } else if !(1..=run.cells).contains(&run.shards) {
        Some(format!("`run.shards` is {}, not 1 to the {} cells", run.shards, run.cells))
    } else if record.index >= run.cells {
        Some(format!("`index` {} is not below the run's {} cells", record.index, run.cells))
    } else if record.shard != record.index % run.shards {
        Some(format!(
            "`shard` {} is not the shard of cell index {} of {} shards",
            record.shard, record.index, run.shards
        ))
    } else {
        None
    };
    match inconsistent {
        Some(why) => Err(refuse(format!("is inconsistent: {why}; it was not written by `riskrl eval --shard`"))),
        None => Ok(record),
    }
}

/// The results of one run, read from the result files `inputs` (files, or folders of
/// them) and summarised as one run over the whole folder is.
///
/// # Errors
/// A file that cannot be read, is cut short or is not a result file; files of
/// different runs; a cell twice; a cell missing.
pub fn merge(inputs: &[PathBuf]) -> Result<EvalReport, Error> {
    let files = record_files(inputs)?;
    let mut first: Option<(PathBuf, EvalRun)> = None;
    let mut slots: Vec<Option<(PathBuf, CellResult)>> = Vec::new();
    for file in files {
        let record = read_record(&file)?;
        let (first_file, run) = first.get_or_insert_with(|| (file.clone(), record.run.clone()));
        if let Some((key, mine, theirs)) = record.run.first_difference(run) {
            return Err(InputError::new(
                &file,
                format!("run.{key}"),
                format!(
                    "is {} here but {} in {}: the files are of different runs of `riskrl eval`; merge one run's \
                     files (rerun the shards of one run into a fresh folder)",
                    quote(&mine),
                    quote(&theirs),
                    shown_path(first_file)
                ),
            )
            .into());
        }
        slots.resize(run.cells, None);
        let slot = &mut slots[record.index];
        if let Some((other, _)) = slot {
            return Err(InputError::new(
                &file,
                "index",
                format!(
                    "cell {} (`{}`) is also in {}: merge each cell's result once",
                    record.index,
                    quote(&record.entry),
                    shown_path(other)
                ),
            )
            .into());
        }
        *slot = Some((file, record.result));
    }
    let Some((_, run)) = first else {
        return Err(usage("eval merge", "give the result folders (or files) of a sharded run".into()).into());
    };
    if let Some(missing) = slots.iter().position(Option::is_none) {
        let shard = missing % run.shards;
        return Err(InputError::new(
            &inputs[0],
            "",
            format!(
                "no result for the cell at index {missing} of {}, which shard {shard}/{} evaluates{}: that shard \
                 did not run or did not finish; rerun it with `--shard {shard}/{}` and the same options",
                run.cells,
                run.shards,
                if inputs.len() > 1 { format!(" (in the {} inputs given)", inputs.len()) } else { String::new() },
                run.shards
            ),
        )
        .into());
    }
    let rows = slots.into_iter().flatten().map(|(_, r)| r).collect();
    Ok(summarise(&run, rows))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse_and_split_the_folder() {
        assert_eq!(Shard::parse("0/1").unwrap(), Shard::WHOLE);
        assert_eq!(Shard::parse("2/3").unwrap(), Shard { index: 2, count: 3 });
        for bad in ["3/3", "0/0", "1/x", "x/3", "1", "1/3/5", "-1/3", " 1/3", "1/99999999999999999999", "0/10001", ""] {
            let e = Shard::parse(bad).expect_err(bad);
            assert_eq!(e.key, "--shard", "{bad}");
        }
        // Cells 0..7 over 3 shards: 0, 3, 6 | 1, 4, 7 | 2, 5 — each exactly once.
        let shards: Vec<Shard> = (0..3).map(|i| Shard { index: i, count: 3 }).collect();
        let of = |s: &Shard| (0..8).filter(|k| s.holds(*k)).collect::<Vec<_>>();
        assert_eq!(of(&shards[0]), [0, 3, 6]);
        assert_eq!(of(&shards[1]), [1, 4, 7]);
        assert_eq!(of(&shards[2]), [2, 5]);
        assert!(shards[0].fits(3).is_ok());
        assert!(shards[0].fits(2).is_err(), "a third shard of two cells would have none");
    }
}
