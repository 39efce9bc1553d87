//! `eval`: a proposal for every cell of a folder, in this process or as one shard of
//! a run over many machines, and `eval merge` of such a run's result files.

use std::path::PathBuf;

use riskrl_advise::eval::shard::Shard;
use riskrl_advise::eval::{EvalReport, Plan};
use riskrl_advise::propose::ProposeOptions;
use riskrl_core::error::{EXIT_OK, EXIT_UNACCEPTABLE, Error};
use riskrl_core::text::{count, fixed, shown_path};

use super::{Format, to_json};
use crate::output::{check_output_path, write_output};

/// How a report of many cells is given.
pub struct EvalOutput {
    pub format: Format,
    /// A plot of the share of cells accepted against the budget.
    pub svg: Option<PathBuf>,
}

/// An `eval` run.
pub enum EvalRequest {
    /// Every cell of `dir` in this process, reported.
    Whole { dir: PathBuf, options: ProposeOptions, output: EvalOutput },
    /// The cells of one shard, a result file each into `out`.
    Shard { dir: PathBuf, options: ProposeOptions, shard: Shard, out: PathBuf },
    /// The result files of a sharded run, reported as one run.
    Merge { inputs: Vec<PathBuf>, output: EvalOutput },
}

/// Runs `request`: exit 0 when every cell's proposal is accepted (a shard: once its
/// files are written), else 1.
pub fn run(request: &EvalRequest) -> Result<i32, Error> {
    match request {
        EvalRequest::Merge { inputs, output } => {
            check(output)?;
            let merged = riskrl_advise::eval::shard::merge(inputs)?;
            report(&merged, &shown_path(&inputs[0]), output)
        }
        EvalRequest::Whole { dir, options, output } => {
            check(output)?;
            let evaluated = riskrl_advise::eval::evaluate(dir, options)?;
            report(&evaluated, &shown_path(dir), output)
        }
        EvalRequest::Shard { dir, options, shard, out } => run_shard(dir, options, *shard, out),
    }
}

/// One shard: every cell of it is loaded and checked first (`Plan::new`), then each
/// proposal's result file is written as soon as it is made.
fn run_shard(
    dir: &std::path::Path,
    options: &ProposeOptions,
    shard: Shard,
    out: &std::path::Path,
) -> Result<i32, Error> {
    let cells = riskrl_advise::eval::find_cells(dir)?;
    shard.fits(cells.len())?;
    riskrl_advise::eval::shard::prepare_out(out)?;
    let plan = Plan::new(&cells, options, shard)?;
    for c in &plan.cells {
        let record = plan.evaluate(c)?;
        let path = record.write(out)?;
        let r = &record.result;
        println!(
            "{} (index {} of {} cells): {}, cost {}; wrote {}",
            c.entry,
            c.index,
            cells.len(),
            if r.accepted { "accepted" } else { "NOT accepted" },
            fixed(r.cost, 3),
            shown_path(&path)
        );
    }
    println!(
        "shard {}/{}: {} written to {}; report the run with `riskrl eval merge {}` once every shard is done",
        shard.index,
        shard.count,
        count(plan.cells.len(), "result", "results"),
        shown_path(out),
        shown_path(out)
    );
    Ok(EXIT_OK)
}

/// The SVG path can be written, before the work.
fn check(output: &EvalOutput) -> Result<(), Error> {
    match &output.svg {
        Some(path) => check_output_path(path, "--svg"),
        None => Ok(()),
    }
}

/// Prints an `eval` report (and writes its SVG); the exit code says whether every cell
/// is accepted.
fn report(report: &EvalReport, title: &str, output: &EvalOutput) -> Result<i32, Error> {
    let text = match output.format {
        Format::Table => riskrl_advise::eval::render_table(report),
        Format::Json => to_json(report)? + "\n",
        Format::Md => riskrl_advise::eval::render_markdown(report),
    };
    if let Some(path) = &output.svg {
        let times: Vec<Option<f64>> = report.cells.iter().map(|c| c.first_accepted_s).collect();
        let picture = riskrl_core::svg::acceptance_vs_budget(title, &times, report.summary.budget_s);
        write_output(path, "--svg", &picture)?;
    }
    print!("{text}");
    Ok(if report.summary.accepted == report.summary.cells { EXIT_OK } else { EXIT_UNACCEPTABLE })
}
