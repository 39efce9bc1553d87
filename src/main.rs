//! The `riskrl` command line: the flags, turned into typed and checked options
//! before any work, and each subcommand handed to `riskrl::commands`. Exit codes: 0 all risks acceptable, 1 residual unacceptable risk or a
//! failed check, 2 invalid input or usage, 3 runtime failure.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};

use riskrl::commands::Format;
use riskrl::error::{EXIT_INVALID_INPUT, EXIT_OK, Error};

/// The exit codes, shown under every `--help`.
const EXIT_CODES_HELP: &str = "Exit codes:
  0  accepted: every risk acceptable and every check passed, with or without conditions
     (stand-in or default inputs, sampling rules not met; with --strict: none may stand)
     (inspect, limits: done)
  1  residual unacceptable risk or a failed check (with --strict: or a condition stands)
  2  invalid input or usage (the message names the file, the key and what is wrong)
  3  runtime failure that the input could not have prevented";

/// Risk assessment and prevention-measure advice for collaborative robot
/// workstations (ISO 12100, ISO 10218-2:2025, ISO/TS 15066).
#[derive(Parser)]
#[command(name = "riskrl", version, about, long_about = None, after_help = EXIT_CODES_HELP)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Show what riskrl reads from a cell file: robot, masses, joints against their
    /// limits, the trajectory and its TCP speeds, the grid and the areas.
    #[command(after_help = EXIT_CODES_HELP)]
    Inspect {
        /// The workstation's cell file (YAML, schema version 1).
        cell: PathBuf,
        /// Print JSON for other programs instead of tables.
        #[arg(long)]
        json: bool,
    },
    /// Assess collision and crushing risks: for every human area, body region and
    /// robot link, where and when the moving robot can strike or clamp a person, at
    /// what speed against the ISO/TS 15066 permissible speed, and the risk level.
    /// Exits 0 when every risk is acceptable, 1 when not (2 for invalid input, 3 for a
    /// runtime failure).
    #[command(after_help = EXIT_CODES_HELP)]
    Assess {
        /// The workstation's cell file (YAML, schema version 1).
        cell: PathBuf,
        /// Report format: `table` for people, `json` for programs, `md` for a design checklist.
        #[arg(long, value_enum, default_value_t = Format::Table)]
        format: Format,
        /// Prevention measures to apply (a measures file): the report then shows the
        /// risks with them, against the risks without.
        #[arg(long, value_name = "FILE")]
        measures: Option<PathBuf>,
        /// Also write a top view of the cell with the risk heat map to this SVG file.
        #[arg(long, value_name = "FILE")]
        svg: Option<PathBuf>,
        /// Exit 1 unless the verdict is ACCEPTED without conditions: while any input is
        /// a declared stand-in, a riskrl default or missing, or a sampling rule is not met.
        #[arg(long)]
        strict: bool,
    },
    /// Verify proposed prevention measures: re-assess the cell with them and check that
    /// every risk is acceptable, mandatory access stays reachable, every light curtain
    /// is far enough from the stopping robot, no fence is hit and every speed limit is
    /// at or above the minimum. Exits 0 when all checks pass, 1 when one fails (2 for
    /// invalid input, 3 for a runtime failure).
    #[command(after_help = EXIT_CODES_HELP)]
    Verify {
        /// The workstation's cell file (YAML, schema version 1).
        cell: PathBuf,
        /// The measures file to verify.
        #[arg(long, value_name = "FILE")]
        measures: PathBuf,
        /// Also check the verdict at finer sampling: twice the frames, half the grid
        /// cell, twice the surface points, each alone and all together. Exits 1 when
        /// the verdict or any check changes.
        #[arg(long)]
        refine: bool,
        /// Cost weights over the cell file's `cost:`, e.g. `floor=2,measure=0.05`
        /// (keys cycle_time, floor, measure, zone_volume_time).
        #[arg(long, value_name = "KEY=VALUE,...", value_parser = riskrl::cell::CostOverrides::parse)]
        cost: Option<riskrl::cell::CostOverrides>,
        /// Report format: `table` for people, `json` for programs, `md` for a design checklist.
        #[arg(long, value_enum, default_value_t = Format::Table)]
        format: Format,
        /// Also write a top view of the cell with the risk heat map to this SVG file.
        #[arg(long, value_name = "FILE")]
        svg: Option<PathBuf>,
        /// Exit 1 unless the verdict is ACCEPTED without conditions: while any input is
        /// a declared stand-in, a riskrl default or missing, or a sampling rule is not met.
        #[arg(long)]
        strict: bool,
    },
    /// Propose prevention measures: a trained policy (or, with --search, a search)
    /// proposes fences, light curtains and TCP speed zones that make every risk
    /// acceptable; polish then makes them as cheap as it can (cycle time, floor,
    /// measures). The proposal is verified at the cell's own resolution as `verify`
    /// would and at finer sampling (`verify --refine`), costed beside one speed zone
    /// over the whole grid and the engineer's own file, and the cell is reported before
    /// and after with the reason for each measure. Exits 0 when the proposal is
    /// accepted, 1 when none is (the best found is reported with what still fails; 2
    /// for invalid input, 3 for a runtime failure).
    #[command(after_help = EXIT_CODES_HELP)]
    Propose {
        /// The workstation's cell file (YAML, schema version 1).
        cell: PathBuf,
        #[command(flatten)]
        proposer: ProposerArgs,
        /// Write the proposed measures to this measures file (for `riskrl verify`).
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
        /// Report format: `table` for people, `json` for programs, `md` for a design checklist.
        #[arg(long, value_enum, default_value_t = Format::Table)]
        format: Format,
        /// Also write the top views without and with the measures, side by side, to this SVG file.
        #[arg(long, value_name = "FILE")]
        svg: Option<PathBuf>,
        /// Exit 1 unless the verdict is ACCEPTED without conditions: while any input is
        /// a declared stand-in, a riskrl default or missing, or a sampling rule is not met.
        #[arg(long)]
        strict: bool,
    },
    /// Write the policy of a training folder (`riskrl train --out DIR`) as an ONNX
    /// file for `riskrl propose --model`. Needs a build with `--features train`.
    #[command(after_help = EXIT_CODES_HELP)]
    Export {
        /// The training folder, or the checkpoint.json in it.
        checkpoint: PathBuf,
        /// The ONNX file to write.
        #[arg(long, value_name = "FILE")]
        out: PathBuf,
    },
    /// Evaluate the proposer over a folder of cells (`*.yaml` in it, `*/cell.yaml` one
    /// folder down): per cell and in summary, accepted or not, which check fails, the
    /// residual risk, the reward and what the measures cost against the whole-grid zone
    /// and the planted reference (`reference.measures.yaml` beside a `cell.yaml`).
    /// Exits 0 when every cell's proposal is accepted, 1 when one is not. With --shard
    /// I/N --out OUT, proposes for one shard of the cells and writes a result file per
    /// cell (exit 0 once written); `riskrl eval merge OUT...` then reports them as one run.
    #[command(
        after_help = EXIT_CODES_HELP,
        args_conflicts_with_subcommands = true,
        subcommand_negates_reqs = true
    )]
    Eval(EvalArgs),
    /// Look up limits: the ISO/TS 15066 permissible speed per body region for a robot
    /// (from a cell file, or from --moving-mass and --payload), or, with --stop-time and
    /// --resolution, the ISO 13855 minimum distance of a light curtain.
    #[command(after_help = EXIT_CODES_HELP)]
    Limits {
        /// A cell file whose robot to use (masses, payload, contact area, body overrides).
        cell: Option<PathBuf>,
        /// Total mass of the moving robot parts M, kg.
        #[arg(long, allow_negative_numbers = true, value_name = "KG", conflicts_with = "cell", requires = "payload")]
        moving_mass: Option<f64>,
        /// Effective payload m_L (tool, gripper and part), kg.
        #[arg(long, allow_negative_numbers = true, value_name = "KG", requires = "moving_mass")]
        payload: Option<f64>,
        /// Smallest robot contact area for the pressure limit, m² (default 1 cm²).
        #[arg(long, allow_negative_numbers = true, value_name = "M2", conflicts_with = "cell")]
        contact_area: Option<f64>,
        /// Overall stopping time T of the machine and the protective device, s.
        #[arg(long, allow_negative_numbers = true, value_name = "S", requires = "resolution", conflicts_with_all = ["cell", "moving_mass"])]
        stop_time: Option<f64>,
        /// Detection capability (resolution) d of the light curtain, m.
        #[arg(long, allow_negative_numbers = true, value_name = "M", requires = "stop_time")]
        resolution: Option<f64>,
        /// Edition of ISO 13855 (2024 is refused until its tables are verified).
        #[arg(long, default_value = "2010", value_name = "YEAR")]
        edition: String,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Train the PPO policy on one or more cells: prints progress, writes metrics,
    /// checkpoints and the best deterministic episode as a measures file for `verify`.
    /// Needs a build with `--features train`.
    #[command(after_help = EXIT_CODES_HELP)]
    Train(TrainArgs),
    /// Write procedurally generated, valid workstation cells: the arm6 or arm7 robot on
    /// a table or pedestal, work tables and conveyors, pillars and racks, an operator
    /// station with a mandatory loading area, a third-party aisle, and a pick-and-place
    /// cycle over the work surfaces. Each cell goes to DIR/cell-<seed>-<k>/cell.yaml and
    /// references the robots in DIR/robots/, so DIR can be moved as a whole. The same
    /// seed writes the same files. DIR is created if missing; an existing DIR must be
    /// empty or hold only the output of an earlier `riskrl generate`, which is replaced.
    #[command(after_help = EXIT_CODES_HELP)]
    Generate {
        /// Seed of the random draws (any whole number from 0 to 2^64 - 1).
        #[arg(long, allow_negative_numbers = true)]
        seed: u64,
        /// How many cells to write (1 to 10 000).
        #[arg(long, allow_negative_numbers = true)]
        count: usize,
        /// The folder to write into.
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Which workstations: `default`, the four families (an aisle, a hand-over, an
        /// enclosure, a shared table), each with one kind of measure as its answer; `hard`,
        /// a shelf at head height beside a walkway, where only a fence together with
        /// speed zones is accepted and no zone alone ever is.
        #[arg(long, value_enum, default_value_t = GenerateMix::Default)]
        mix: GenerateMix,
    },
}

/// `riskrl generate --mix`.
#[derive(Clone, Copy, PartialEq, ValueEnum)]
enum GenerateMix {
    Default,
    Hard,
}

/// `riskrl eval` options.
#[derive(clap::Args)]
struct EvalArgs {
    #[command(subcommand)]
    merge: Option<EvalMerge>,
    /// The folder of cell files (`./merge` for a folder named merge).
    #[arg(required = true)]
    dir: Option<PathBuf>,
    #[command(flatten)]
    proposer: ProposerArgs,
    /// Propose for shard I of N only: the cells whose place in the folder's sorted list
    /// is I modulo N (I from 0 to N-1, as SLURM_ARRAY_TASK_ID or JOB_COMPLETION_INDEX).
    /// Needs --out.
    #[arg(long, value_name = "I/N", allow_hyphen_values = true)]
    shard: Option<String>,
    /// Write one result file per cell into this folder (created if missing), for
    /// `riskrl eval merge`; without --shard, the whole folder as shard 0/1.
    #[arg(long, value_name = "OUT")]
    out: Option<PathBuf>,
    #[command(flatten)]
    report: EvalReportArgs,
}

/// How `eval` and `eval merge` report.
#[derive(clap::Args)]
struct EvalReportArgs {
    /// Report format: `table` for people, `json` for programs, `md` for a design checklist [default: table].
    #[arg(long, value_enum)]
    format: Option<Format>,
    /// Also write a plot of the share of cells accepted against the search budget to this SVG file.
    #[arg(long, value_name = "FILE")]
    svg: Option<PathBuf>,
}

#[derive(Subcommand)]
enum EvalMerge {
    /// Report the result files of a sharded run (`riskrl eval DIR --shard I/N --out OUT`)
    /// as one run over the whole folder: the same summary from the same results. Refuses files
    /// of different runs, a cell twice, a cell missing and files cut short. Exits 0 when
    /// every cell's proposal is accepted, 1 when one is not.
    #[command(after_help = EXIT_CODES_HELP)]
    Merge {
        /// The folders the shards wrote into (their `*.json`), or result files.
        #[arg(required = true, value_name = "OUT")]
        inputs: Vec<PathBuf>,
        #[command(flatten)]
        report: EvalReportArgs,
    },
}

/// `riskrl train` options (the command needs a build with `--features train`).
#[derive(clap::Args)]
struct TrainArgs {
    /// The cell files to train on (their observations must have the same sizes).
    #[arg(required = true)]
    cells: Vec<PathBuf>,
    /// Total environment steps (a resumed run counts on from its checkpoint).
    #[arg(long, allow_negative_numbers = true, value_name = "N", default_value_t = 1_000_000)]
    steps: u64,
    /// Environments stepped together (each episode on a cell drawn from CELL...).
    #[arg(long, allow_negative_numbers = true, value_name = "E", default_value_t = 32)]
    envs: usize,
    /// Seed of initialisation, sampling and minibatches.
    #[arg(long, allow_negative_numbers = true, value_name = "S", default_value_t = 0)]
    seed: u64,
    /// Where the network runs.
    #[arg(long, value_enum, default_value_t = TrainDevice::Cpu)]
    device: TrainDevice,
    /// Folder for metrics.jsonl, the checkpoint and the best measures files (created if missing).
    #[arg(long, value_name = "DIR", default_value = "train-out")]
    out: PathBuf,
    /// Continue from the checkpoint in --out (network, step count, configuration).
    #[arg(long)]
    resume: bool,
    /// Frames of the policy's view of the cycle.
    #[arg(long, allow_negative_numbers = true, value_name = "N", default_value_t = 8)]
    frames: usize,
    /// Cells per side of the policy's floor grid.
    #[arg(long, allow_negative_numbers = true, value_name = "N", default_value_t = 32)]
    grid: usize,
    /// Updates between deterministic evaluations and checkpoints.
    #[arg(long, allow_negative_numbers = true, value_name = "N", default_value_t = 10)]
    eval_every: u64,
    /// PPO passes over each rollout (a resumed run keeps its own).
    #[arg(long, allow_negative_numbers = true, value_name = "N", default_value_t = 2)]
    epochs: usize,
    /// Minibatches each pass is split into (a resumed run keeps its own).
    #[arg(long, allow_negative_numbers = true, value_name = "N", default_value_t = 8)]
    minibatches: usize,
    /// The first layers that read each frame's grids (a resumed run keeps its own):
    /// 8 × 8 patches into 32 channels, the same into 16 (narrow), or three strided
    /// 3 × 3 convolutions.
    #[arg(long, value_enum, default_value_t = TrainEncoder::Narrow)]
    encoder: TrainEncoder,
    /// Transformer encoder layers (a resumed run keeps its own).
    #[arg(long, allow_negative_numbers = true, value_name = "N", default_value_t = 1)]
    layers: usize,
    /// Before PPO, clone an expert: `riskrl propose` with this policy (its proposal
    /// and the whole-grid zone, each polished) on every training cell; the network
    /// learns to propose what that ends on (docs/training.md, "Imitating the expert").
    /// With --steps 0, cloning alone.
    #[arg(long, value_name = "POLICY.onnx")]
    imitate: Option<PathBuf>,
    /// Sets each of the expert's polish runs judges at most.
    #[arg(long, allow_negative_numbers = true, value_name = "N", default_value_t = 1000, requires = "imitate")]
    expert_moves: usize,
    /// The expert's time per cell, s.
    #[arg(long, allow_negative_numbers = true, value_name = "S", default_value_t = 60.0, requires = "imitate")]
    expert_budget: f64,
    /// Passes of cloning over the expert's answers.
    #[arg(long, allow_negative_numbers = true, value_name = "N", default_value_t = 60, requires = "imitate")]
    imitation_epochs: usize,
}

#[derive(Clone, Copy, PartialEq, ValueEnum)]
enum TrainEncoder {
    Patches,
    Narrow,
    Strided,
}

#[derive(Clone, Copy, PartialEq, ValueEnum)]
enum TrainDevice {
    Cpu,
    Cuda,
}

/// Which proposer, and its settings.
#[derive(clap::Args)]
struct ProposerArgs {
    /// A trained policy (ONNX). Default: models/policy.onnx, looked for beside the riskrl
    /// executable and in the folders above it, then in the current folder, then in the
    /// checkout riskrl was built from. With --search, the search starts from this
    /// policy's rollouts (none named: a cold start).
    #[arg(long, value_name = "FILE")]
    model: Option<PathBuf>,
    /// Sampled rollouts of the policy beside its deterministic one [default: 16].
    #[arg(long, allow_negative_numbers = true, value_name = "K")]
    samples: Option<usize>,
    /// Propose by search instead of a trained model: `cem`, the cross-entropy method.
    #[arg(long, value_enum, value_name = "METHOD")]
    search: Option<SearchMethod>,
    /// Seconds per cell for the proposer, polish and the verifications (loading the
    /// cell comes on top) [default: 5 with a policy, 20 with --search].
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
    budget: Option<f64>,
    /// Report up to N accepted proposals on the cost frontier (least cost, most floor,
    /// least cycle time, fewest measures).
    #[arg(long, allow_negative_numbers = true, value_name = "N", default_value_t = 1)]
    alternatives: usize,
    /// The engineer's own measures file, costed beside the proposal [default:
    /// measures.yaml beside the cell file, when there is one].
    #[arg(long, value_name = "FILE")]
    against: Option<PathBuf>,
    /// Cost weights over the cell file's `cost:`, e.g. `floor=2,measure=0.05` (keys
    /// cycle_time, floor, measure, zone_volume_time).
    #[arg(long, value_name = "KEY=VALUE,...", value_parser = riskrl::cell::CostOverrides::parse)]
    cost: Option<riskrl::cell::CostOverrides>,
    /// Most sets of measures each polish run tries, at each resolution: with a budget
    /// that does not run out first, the same proposal on every machine [default: 5000].
    #[arg(long, allow_negative_numbers = true, value_name = "N")]
    polish_moves: Option<usize>,
    /// Seed of the search or of the policy's sampled rollouts: the same seed gives the
    /// same proposal (for the search: for the same iterations).
    #[arg(long, allow_negative_numbers = true, value_name = "S", default_value_t = 0)]
    seed: u64,
}

#[derive(Clone, Copy, ValueEnum)]
enum SearchMethod {
    Cem,
}

/// The longest search budget accepted, s: a day; more is a typo of units.
const MAX_BUDGET_S: f64 = 86_400.0;
/// The search's budget when none is given, s.
const DEFAULT_SEARCH_BUDGET_S: f64 = 20.0;
/// The policy's budget (rollouts, polish, verification) when none is given, s.
const DEFAULT_POLICY_BUDGET_S: f64 = 5.0;
/// Sampled rollouts of the policy when none are asked for.
const DEFAULT_SAMPLES: usize = 16;

impl ProposerArgs {
    fn options(&self) -> Result<riskrl::propose::ProposeOptions, Error> {
        use riskrl::propose::{MAX_ALTERNATIVES, PolicyRollouts, ProposeOptions, Proposer};
        if self.polish_moves.is_some_and(|n| n > riskrl::propose::MAX_POLISH_EVALUATIONS) {
            return Err(Error::usage(
                "--polish-moves",
                format!("at most {} sets per polish run", riskrl::propose::MAX_POLISH_EVALUATIONS),
            ));
        }
        // Checked here rather than by clap: its refusals run over several lines.
        if self.search.is_some() && self.model.is_none() && self.samples.is_some() {
            return Err(Error::usage(
                "--samples",
                "sets the policy's rollouts; a search without --model has none (it has --budget)",
            ));
        }
        if !(1..=MAX_ALTERNATIVES).contains(&self.alternatives) {
            return Err(Error::usage(
                "--alternatives",
                format!("asks for 1 to {MAX_ALTERNATIVES} proposals; got {}", self.alternatives),
            ));
        }
        let default_budget = if self.search.is_some() { DEFAULT_SEARCH_BUDGET_S } else { DEFAULT_POLICY_BUDGET_S };
        let budget = self.budget.unwrap_or(default_budget);
        if !(budget > 0.0 && budget <= MAX_BUDGET_S) {
            return Err(Error::usage(
                "--budget",
                format!(
                    "the budget is seconds, more than 0 and at most {MAX_BUDGET_S}; got {}",
                    riskrl::text::number(budget)
                ),
            ));
        }
        // The policy's rollouts, whether it proposes or starts a search.
        let samples = self.samples.unwrap_or(DEFAULT_SAMPLES);
        if samples > riskrl::propose::policy::MAX_SAMPLES {
            return Err(Error::usage(
                "--samples",
                format!("at most {} sampled rollouts; got {samples}", riskrl::propose::policy::MAX_SAMPLES),
            ));
        }
        let policy = |model: PathBuf| PolicyRollouts { model, samples, seed: self.seed };
        let proposer = if self.search.is_none() {
            let model = match &self.model {
                Some(m) => m.clone(),
                None => riskrl::commands::model_file::default_model()?,
            };
            Proposer::Policy(policy(model))
        } else {
            Proposer::Search(riskrl::propose::cem::CemConfig { seed: self.seed, ..Default::default() })
        };
        let mut options = ProposeOptions::new(proposer, std::time::Duration::from_secs_f64(budget));
        options.progress = self.search.is_some();
        options.alternatives = self.alternatives;
        options.against = self.against.clone();
        options.cost = self.cost.clone();
        options.polish_moves = self.polish_moves.unwrap_or(riskrl::propose::MAX_POLISH_EVALUATIONS);
        // A policy named beside a search seeds it with its rollouts.
        if self.search.is_some() {
            options.warm_start = self.model.clone().map(policy);
        }
        Ok(options)
    }
}

fn run(cli: Cli) -> Result<i32, Error> {
    use riskrl::commands::{assess, eval, generate, inspect, limits, propose};
    match cli.command {
        Command::Inspect { cell, json } => inspect::run(&cell, json),
        Command::Assess { cell, measures, format, svg, strict } => {
            assess::run(&assess::AssessRequest { cell, measures, refine: false, cost: None, format, svg, strict })
        }
        Command::Verify { cell, measures, refine, cost, format, svg, strict } => {
            assess::run(&assess::AssessRequest { cell, measures: Some(measures), refine, cost, format, svg, strict })
        }
        Command::Propose { cell, proposer, out, format, svg, strict } => {
            let options = proposer.options()?;
            propose::run(&propose::ProposeRequest { cell, options, out, format, svg, strict })
        }
        Command::Eval(args) => eval::run(&args.request()?),
        Command::Limits { cell, moving_mass, payload, contact_area, stop_time, resolution, edition, json } => {
            let request = limits_request(cell, moving_mass, payload, contact_area, stop_time, resolution, &edition)?;
            limits::run(&request, json)
        }
        Command::Train(args) => train(args),
        Command::Export { checkpoint, out } => export(&checkpoint, &out),
        Command::Generate { seed, count, out, mix } => {
            let mix = match mix {
                GenerateMix::Default => riskrl::generate::Mix::Default,
                GenerateMix::Hard => riskrl::generate::Mix::Hard,
            };
            generate::run(&riskrl::generate::GenerateRequest { seed, count, out_dir: out, mix })
        }
    }
}

impl EvalArgs {
    /// The run the flags ask for, checked: a shard needs a folder for its result files
    /// and gives no report; `--against` names one cell's file, which `eval` does not have.
    fn request(self) -> Result<riskrl::commands::eval::EvalRequest, Error> {
        use riskrl::commands::eval::{EvalOutput, EvalRequest};
        use riskrl::eval::shard::Shard;
        let output = |r: EvalReportArgs| EvalOutput { format: r.format.unwrap_or(Format::Table), svg: r.svg };
        if let Some(EvalMerge::Merge { inputs, report }) = self.merge {
            return Ok(EvalRequest::Merge { inputs, output: output(report) });
        }
        let dir = self.dir.expect("clap requires DIR without a subcommand");
        if self.proposer.against.is_some() {
            return Err(Error::usage(
                "--against",
                "names one engineer's file for one cell; `eval` costs the measures.yaml beside each cell.yaml",
            ));
        }
        let options = self.proposer.options()?;
        let Some(out) = self.out else {
            if self.shard.is_some() {
                return Err(Error::usage("--shard", "writes a result file per cell: give --out FOLDER for them"));
            }
            return Ok(EvalRequest::Whole { dir, options, output: output(self.report) });
        };
        let shard = match &self.shard {
            Some(text) => Shard::parse(text)?,
            None => Shard::WHOLE,
        };
        if self.report.format.is_some() || self.report.svg.is_some() {
            let option = if self.report.format.is_some() { "--format" } else { "--svg" };
            return Err(Error::usage(
                option,
                "a shard writes result files; the report comes from `riskrl eval merge OUT...`",
            ));
        }
        Ok(EvalRequest::Shard { dir, options, shard, out })
    }
}

/// Which calculator the `limits` flags ask for, checked.
fn limits_request(
    cell: Option<PathBuf>,
    moving_mass: Option<f64>,
    payload: Option<f64>,
    contact_area: Option<f64>,
    stop_time: Option<f64>,
    resolution: Option<f64>,
    edition: &str,
) -> Result<riskrl::commands::limits::LimitsRequest, Error> {
    use riskrl::commands::limits::LimitsRequest;
    if let (Some(stop_time_s), Some(resolution_m)) = (stop_time, resolution) {
        let edition =
            edition.parse().map_err(|e: riskrl::limits::LimitsError| Error::usage("--edition", e.to_string()))?;
        return Ok(LimitsRequest::MinDistance { stop_time_s, resolution_m, edition });
    }
    match (cell, moving_mass, payload) {
        (Some(cell), _, _) => Ok(LimitsRequest::SpeedsOfCell { cell }),
        (None, Some(moving_mass_kg), Some(payload_kg)) => {
            Ok(LimitsRequest::Speeds { moving_mass_kg, payload_kg, contact_area_m2: contact_area.unwrap_or(1.0e-4) })
        }
        _ => Err(Error::usage(
            "limits",
            "give a cell file, or --moving-mass and --payload, or --stop-time and --resolution",
        )),
    }
}

/// `train`: the flags as training options.
#[cfg(feature = "train")]
fn train(a: TrainArgs) -> Result<i32, Error> {
    use riskrl::learn::policy::FrameEncoder;
    let env = riskrl::env::EnvConfig { frames: a.frames, rows: a.grid, cols: a.grid, ..Default::default() };
    let imitate = match a.imitate {
        Some(expert) => {
            if !(a.expert_budget > 0.0 && a.expert_budget <= MAX_BUDGET_S) {
                return Err(Error::usage(
                    "--expert-budget",
                    format!(
                        "the budget is seconds, more than 0 and at most {MAX_BUDGET_S}; got {}",
                        riskrl::text::number(a.expert_budget)
                    ),
                ));
            }
            Some(riskrl::learn::imitate::ImitationOptions {
                expert,
                polish_moves: a.expert_moves,
                budget: std::time::Duration::from_secs_f64(a.expert_budget),
                epochs: a.imitation_epochs,
            })
        }
        None => None,
    };
    riskrl::commands::train::run(riskrl::learn::train::TrainOptions {
        cells: a.cells,
        steps: a.steps,
        envs: a.envs,
        seed: a.seed,
        cuda: a.device == TrainDevice::Cuda,
        out: a.out,
        resume: a.resume,
        env,
        eval_every: a.eval_every,
        epochs: a.epochs,
        minibatches: a.minibatches,
        policy: riskrl::learn::policy::PolicyConfig {
            encoder: match a.encoder {
                TrainEncoder::Patches => FrameEncoder::Patches { patch: 8 },
                TrainEncoder::Narrow => FrameEncoder::NarrowPatches { patch: 8 },
                TrainEncoder::Strided => FrameEncoder::Strided,
            },
            layers: a.layers,
            ..Default::default()
        },
        progress: true,
        imitate,
    })
}

#[cfg(feature = "train")]
fn export(checkpoint: &Path, out: &Path) -> Result<i32, Error> {
    riskrl::commands::train::export(checkpoint, out)
}

#[cfg(not(feature = "train"))]
fn export(_: &Path, _: &Path) -> Result<i32, Error> {
    Err(Error::usage(
        "export",
        "this build has no libtorch to read checkpoints; build riskrl with `--features train` (see docs/training.md)",
    ))
}

#[cfg(not(feature = "train"))]
fn train(_: TrainArgs) -> Result<i32, Error> {
    Err(Error::usage(
        "train",
        "this build has no training; build riskrl with `--features train` (see docs/training.md)",
    ))
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        // --help and --version are not errors.
        Err(e) if !e.use_stderr() => {
            let _ = e.print();
            return ExitCode::from(EXIT_OK as u8);
        }
        // No subcommand: the help, as `riskrl --help` (on stderr, exit 2).
        Err(e) if e.kind() == clap::error::ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
            let _ = e.print();
            return ExitCode::from(EXIT_INVALID_INPUT as u8);
        }
        // A refusal is one line, as every other: clap's message up to its usage lines
        // (the option or argument is named there), joined.
        Err(e) => {
            let text = e.render().to_string();
            let said: Vec<&str> =
                text.lines().map(str::trim).take_while(|l| !l.is_empty() && !l.starts_with("Usage:")).collect();
            eprintln!("riskrl: command line: {} (see --help)", said.join(" ").trim_start_matches("error: "));
            return ExitCode::from(EXIT_INVALID_INPUT as u8);
        }
    };
    match run(cli) {
        Ok(code) => ExitCode::from(code as u8),
        Err(e) => {
            eprintln!("riskrl: {e}");
            ExitCode::from(e.exit_code() as u8)
        }
    }
}
