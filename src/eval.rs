//! `riskrl eval DIR`: a proposal for every cell of a folder, each verified at the
//! cell's own resolution, and the figures over the set — evidence over many
//! workstations rather than one.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use comfy_table::{Table, presets::UTF8_FULL_CONDENSED};
use serde::Serialize;

use crate::error::{Error, InputError};
use crate::propose::{Proposal, ProposeOptions, Proposer, propose};
use crate::text::{count, fixed, shown_path, signed};

/// More cells than this in one folder is a mistake (each costs up to the budget).
pub const MAX_EVAL_CELLS: usize = 10_000;

/// One cell's result.
#[derive(Debug, Clone, Serialize)]
pub struct CellResult {
    /// The cell's `name`.
    pub cell: String,
    pub file: String,
    pub accepted: bool,
    /// Ids of the checks that fail with the proposed measures.
    pub failing_checks: Vec<&'static str>,
    /// Residual highest risk level with the measures.
    pub max_risk: u8,
    pub unacceptable: usize,
    /// Episode return of the proposal at the policy resolution.
    pub reward: f64,
    /// Share of the floor not covered by components that the measures close (0.1 = a
    /// tenth), as the cost counts it.
    pub floor_lost: f64,
    pub cycle_time_increase: f64,
    /// The proposal's cost (`crate::cost`, the cell's weights).
    pub cost: f64,
    /// One TCP zone over the whole grid, the baseline every row is judged against.
    pub whole_grid_zone: BaselineResult,
    /// The proposal's cycle-time increase over the whole-grid zone's, when both are
    /// accepted (and the zone slows the cycle at all).
    pub ratio_to_whole_grid: Option<f64>,
    /// The proposal costs what the whole-grid zone costs: nothing was gained over it.
    pub at_whole_grid_cost: bool,
    /// The engineer's file beside the cell (`measures.yaml` beside a `cell.yaml`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub engineer: Option<BaselineResult>,
    /// m³·s.
    pub tcp_volume_time: f64,
    pub measures: usize,
    /// Whole proposal: loading, search and verification, s.
    pub wall_s: f64,
    /// Seconds from the start until the first accepted proposal (search: of search).
    pub first_accepted_s: Option<f64>,
    /// Complete action sequences tried: the search's assessments, the policy's rollouts.
    pub assessments: u64,
}

/// A baseline's figures in an `eval` row.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct BaselineResult {
    pub accepted: bool,
    pub cycle_time_increase: f64,
    pub floor_lost: f64,
    pub cost: f64,
}

impl BaselineResult {
    fn of(b: &crate::propose::Baseline) -> BaselineResult {
        BaselineResult {
            accepted: b.accepted,
            cycle_time_increase: b.cost.cycle_time_increase,
            floor_lost: b.cost.floor_lost,
            cost: b.cost.total,
        }
    }
}

impl CellResult {
    fn of(path: &Path, p: &Proposal) -> CellResult {
        let after = &p.report.summary;
        let cost = p.report.cost.expect("a proposal is costed");
        let baseline = |name: &str| p.baselines.iter().find(|b| b.name == name).map(BaselineResult::of);
        let whole = baseline("whole_grid_zone").expect("every proposal is costed beside the whole-grid zone");
        let both = p.accepted() && whole.accepted;
        CellResult {
            cell: p.report.cell.clone(),
            file: shown_path(path),
            accepted: p.accepted(),
            failing_checks: p.report.checks.iter().filter(|c| !c.passed).map(|c| c.id).collect(),
            max_risk: after.max_risk,
            unacceptable: after.unacceptable,
            reward: p.proposer.reward(),
            floor_lost: cost.floor_lost,
            cycle_time_increase: after.cycle_time_increase,
            cost: cost.total,
            ratio_to_whole_grid: (both && whole.cycle_time_increase > 0.0)
                .then(|| after.cycle_time_increase / whole.cycle_time_increase),
            at_whole_grid_cost: both && (cost.total - whole.cost).abs() <= crate::cost::COST_EPSILON,
            whole_grid_zone: whole,
            engineer: baseline("engineer"),
            tcp_volume_time: after.tcp_volume_time,
            measures: p.measures.len(),
            wall_s: p.wall_s,
            first_accepted_s: p.proposer.first_accepted_s(),
            assessments: p.proposer.sequences(),
        }
    }
}

/// Figures over the set. Medians of the proposals' costs are over the accepted cells
/// only: an unaccepted proposal's cost says nothing about what safety costs.
#[derive(Debug, Clone, Serialize)]
pub struct EvalSummary {
    pub cells: usize,
    pub accepted: usize,
    pub acceptance_rate: f64,
    /// Budget per cell (proposer, polish, verification), s.
    pub budget_s: f64,
    /// The policy file (policy proposer only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
    pub seed: u64,
    pub median_wall_s: Option<f64>,
    pub median_first_accepted_s: Option<f64>,
    pub median_cycle_time_increase: Option<f64>,
    pub median_floor_lost: Option<f64>,
    pub median_tcp_volume_time: Option<f64>,
    /// Cells where the whole-grid zone alone is accepted.
    pub whole_grid_accepted: usize,
    /// Median over the whole-grid zone's accepted cells of its cycle-time increase.
    pub whole_grid_median_cycle_time_increase: Option<f64>,
    /// Median of the rows' `ratio_to_whole_grid`.
    pub median_ratio_to_whole_grid: Option<f64>,
    /// Accepted cells whose proposal costs less than the whole-grid zone.
    pub cheaper_than_whole_grid: usize,
    /// Accepted cells left at the whole-grid zone's cost.
    pub at_whole_grid_cost: usize,
    /// Cells with an engineer's file, and how many of them the proposal is accepted
    /// and cheaper than it.
    pub with_engineer_file: usize,
    pub cheaper_than_engineer: usize,
    /// In how many cells each check fails.
    pub failing_checks: BTreeMap<&'static str, usize>,
}

/// The JSON document of `eval`.
#[derive(Debug, Clone, Serialize)]
pub struct EvalReport {
    pub summary: EvalSummary,
    pub cells: Vec<CellResult>,
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 { v[n / 2] } else { (v[n / 2 - 1] + v[n / 2]) / 2.0 })
}

/// The cell files of a folder, sorted: every `*.yaml` / `*.yml` directly in it whose
/// name does not start with `measures`, and every `cell.yaml` one folder down.
pub fn find_cells(dir: &Path) -> Result<Vec<PathBuf>, InputError> {
    let refuse = |m: String| InputError::new(dir, "", m);
    if !dir.is_dir() {
        return Err(refuse("is not a folder; `riskrl eval` takes a folder of cell files".into()));
    }
    let entries =
        std::fs::read_dir(dir).map_err(|e| refuse(format!("cannot read: {}", crate::files::plain_io_error(&e))))?;
    let mut cells = Vec::new();
    for entry in entries.flatten() {
        let path = entry.path();
        let name = entry.file_name().to_string_lossy().to_lowercase();
        let yaml = name.ends_with(".yaml") || name.ends_with(".yml");
        if path.is_file() && yaml && !name.starts_with("measures") {
            cells.push(path);
        } else if path.is_dir() && path.join("cell.yaml").is_file() {
            cells.push(path.join("cell.yaml"));
        }
        if cells.len() > MAX_EVAL_CELLS {
            return Err(refuse(format!("holds more than {MAX_EVAL_CELLS} cell files; evaluate it in parts")));
        }
    }
    if cells.is_empty() {
        return Err(refuse("holds no cell files (`*.yaml` in it, or `*/cell.yaml` one folder down)".into()));
    }
    cells.sort();
    Ok(cells)
}

/// Proposes for every cell of `dir`. Every cell is loaded first, so that a broken file
/// is named before any search time is spent.
pub fn evaluate(dir: &Path, options: &ProposeOptions) -> Result<EvalReport, Error> {
    let paths = find_cells(dir)?;
    // A policy that cannot read one of the cells is refused before the first proposal.
    let policy = match &options.proposer {
        Proposer::Policy(config) => Some(crate::onnx::runtime::Policy::load(&config.model)?),
        Proposer::Search(_) => None,
    };
    for p in &paths {
        let cell = crate::cell::Cell::load(p)?;
        crate::scene::Scene::build(&cell)?;
        if let Some(policy) = &policy {
            crate::propose::policy_env(policy, &cell)?;
        }
    }
    let mut cells = Vec::with_capacity(paths.len());
    for p in &paths {
        // Each proposal (scenes, reports) is dropped after its row: a folder of many
        // cells needs the memory of one.
        let options = ProposeOptions { against: crate::propose::engineer_file_beside(p), ..options.clone() };
        cells.push(CellResult::of(p, &propose(p, &options)?));
    }
    let accepted: Vec<&CellResult> = cells.iter().filter(|c| c.accepted).collect();
    let of_accepted = |f: fn(&CellResult) -> f64| median(accepted.iter().map(|c| f(c)).collect());
    let mut failing_checks = BTreeMap::new();
    for c in &cells {
        for id in &c.failing_checks {
            *failing_checks.entry(*id).or_insert(0) += 1;
        }
    }
    let summary = EvalSummary {
        cells: cells.len(),
        accepted: accepted.len(),
        acceptance_rate: accepted.len() as f64 / cells.len() as f64,
        budget_s: options.budget.as_secs_f64(),
        model: match &options.proposer {
            Proposer::Search(_) => None,
            Proposer::Policy(p) => Some(shown_path(&p.model)),
        },
        seed: match &options.proposer {
            Proposer::Search(cem) => cem.seed,
            Proposer::Policy(p) => p.seed,
        },
        median_wall_s: median(cells.iter().map(|c| c.wall_s).collect()),
        median_first_accepted_s: median(cells.iter().filter_map(|c| c.first_accepted_s).collect()),
        median_cycle_time_increase: of_accepted(|c| c.cycle_time_increase),
        median_floor_lost: of_accepted(|c| c.floor_lost),
        median_tcp_volume_time: of_accepted(|c| c.tcp_volume_time),
        whole_grid_accepted: cells.iter().filter(|c| c.whole_grid_zone.accepted).count(),
        whole_grid_median_cycle_time_increase: median(
            cells
                .iter()
                .filter(|c| c.whole_grid_zone.accepted)
                .map(|c| c.whole_grid_zone.cycle_time_increase)
                .collect(),
        ),
        median_ratio_to_whole_grid: median(cells.iter().filter_map(|c| c.ratio_to_whole_grid).collect()),
        cheaper_than_whole_grid: accepted
            .iter()
            .filter(|c| !c.whole_grid_zone.accepted || c.cost < c.whole_grid_zone.cost - crate::cost::COST_EPSILON)
            .count(),
        at_whole_grid_cost: cells.iter().filter(|c| c.at_whole_grid_cost).count(),
        with_engineer_file: cells.iter().filter(|c| c.engineer.is_some()).count(),
        cheaper_than_engineer: accepted
            .iter()
            .filter(|c| c.engineer.is_some_and(|e| !e.accepted || c.cost < e.cost - crate::cost::COST_EPSILON))
            .count(),
        failing_checks,
    };
    Ok(EvalReport { summary, cells })
}

fn opt(v: Option<f64>, f: impl Fn(f64) -> String) -> String {
    v.map(f).unwrap_or_else(|| "–".into())
}

/// Rows of the per-cell table, shared by the table and Markdown views.
fn rows(r: &EvalReport) -> (Vec<&'static str>, Vec<Vec<String>>) {
    let header = vec![
        "cell",
        "verdict",
        "failing checks",
        "residual risk",
        "reward",
        "floor lost",
        "cycle time",
        "zone volume × time (m³·s)",
        "cost",
        "whole-grid zone: cycle time, cost",
        "cycle time ÷ whole-grid's",
        "first accepted (s)",
        "wall time (s)",
    ];
    let rows = r
        .cells
        .iter()
        .map(|c| {
            vec![
                c.cell.clone(),
                if c.accepted { "accepted".into() } else { "NOT ACCEPTED".into() },
                if c.failing_checks.is_empty() { "–".into() } else { c.failing_checks.join(", ") },
                format!("{} ({} unacceptable)", c.max_risk, c.unacceptable),
                fixed(c.reward, 3),
                format!("{} %", fixed(c.floor_lost * 100.0, 1)),
                format!("{} %", signed(c.cycle_time_increase * 100.0, 1)),
                fixed(c.tcp_volume_time, 3),
                fixed(c.cost, 3),
                if c.whole_grid_zone.accepted {
                    format!(
                        "{} %, {}",
                        signed(c.whole_grid_zone.cycle_time_increase * 100.0, 1),
                        fixed(c.whole_grid_zone.cost, 3)
                    )
                } else {
                    "not accepted".into()
                },
                opt(c.ratio_to_whole_grid, |r| fixed(r, 2)),
                opt(c.first_accepted_s, |t| fixed(t, 2)),
                fixed(c.wall_s, 2),
            ]
        })
        .collect();
    (header, rows)
}

/// Summary lines, shared by the table and Markdown views.
fn summary_lines(s: &EvalSummary) -> Vec<String> {
    let mut lines = vec![
        format!(
            "{} of {} accepted ({} %) {}, seed {}.",
            s.accepted,
            count(s.cells, "cell", "cells"),
            fixed(s.acceptance_rate * 100.0, 1),
            proposer_words(s),
            s.seed
        ),
        format!(
            "Medians: wall time {} s per cell; first accepted proposal after {} s; over accepted cells: cycle time {}, floor lost {}, zone volume × time {} m³·s.",
            opt(s.median_wall_s, |v| fixed(v, 2)),
            opt(s.median_first_accepted_s, |v| fixed(v, 2)),
            opt(s.median_cycle_time_increase, |v| format!("{} %", signed(v * 100.0, 1))),
            opt(s.median_floor_lost, |v| format!("{} %", fixed(v * 100.0, 1))),
            opt(s.median_tcp_volume_time, |v| fixed(v, 3))
        ),
        format!(
            "Baseline, one TCP zone over the whole grid: accepted on {} of {}, median cycle time {}. The proposal is \
             cheaper on {} of the accepted cells and left at its cost on {}; median cycle time ÷ the zone's {}.",
            s.whole_grid_accepted,
            s.cells,
            opt(s.whole_grid_median_cycle_time_increase, |v| format!("{} %", signed(v * 100.0, 1))),
            s.cheaper_than_whole_grid,
            s.at_whole_grid_cost,
            opt(s.median_ratio_to_whole_grid, |v| fixed(v, 2))
        ),
    ];
    if s.with_engineer_file > 0 {
        lines.push(format!(
            "Engineer's files (measures.yaml beside the cell) on {}: the proposal is accepted and cheaper on {}.",
            count(s.with_engineer_file, "cell", "cells"),
            s.cheaper_than_engineer
        ));
    }
    if !s.failing_checks.is_empty() {
        let failing: Vec<String> =
            s.failing_checks.iter().map(|(id, n)| format!("{id} in {}", count(*n, "cell", "cells"))).collect();
        lines.push(format!("Failing checks: {}.", failing.join(", ")));
    }
    lines
}

/// How the proposals were made, for the summary line.
fn proposer_words(s: &EvalSummary) -> String {
    let budget = crate::text::number(s.budget_s);
    match &s.model {
        Some(model) => format!("by the policy {model} with a budget of {budget} s per cell"),
        None => format!("by search with a budget of {budget} s per cell"),
    }
}

/// The table view of `eval`.
pub fn render_table(r: &EvalReport) -> String {
    let (header, rows) = rows(r);
    let mut t = Table::new();
    t.load_style(UTF8_FULL_CONDENSED).set_header(header);
    for row in rows {
        t.add_row(row);
    }
    let mut out = format!("{t}\n");
    for line in summary_lines(&r.summary) {
        out.push_str(&line);
        out.push('\n');
    }
    out
}

/// The Markdown view of `eval`.
pub fn render_markdown(r: &EvalReport) -> String {
    let (header, rows) = rows(r);
    let by = if r.summary.model.is_some() { "a trained policy" } else { "search" };
    let mut md = format!("# Evaluation: proposals by {by}\n\n");
    for line in summary_lines(&r.summary) {
        md.push_str(&format!("{line}\n\n"));
    }
    md.push_str(&format!("| {} |\n|{}\n", header.join(" | "), "---|".repeat(header.len())));
    for row in rows {
        let cells: Vec<String> = row.iter().map(|c| c.replace('|', "/")).collect();
        md.push_str(&format!("| {} |\n", cells.join(" | ")));
    }
    md
}
