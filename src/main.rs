//! The `riskrl` command line: parses arguments and hands each subcommand to the
//! library. Exit codes: 0 all risks acceptable, 1 residual unacceptable risk or a
//! failed check, 2 invalid input or usage, 3 runtime failure.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};

use riskrl::cell::Cell;
use riskrl::error::{EXIT_INVALID_INPUT, EXIT_OK, EXIT_UNACCEPTABLE, Error};
use riskrl::report::{Report, render_markdown, render_table};
use riskrl::risk::{Conditions, RiskModel, assess};
use riskrl::inspect::{inspect, render_tables};
use riskrl::scene::Scene;

/// Risk assessment and prevention-measure advice for collaborative robot
/// workstations (ISO 12100, ISO 10218-2:2025, ISO/TS 15066).
#[derive(Parser)]
#[command(name = "riskrl", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Show what riskrl reads from a cell file: robot, masses, joints against their
    /// limits, the trajectory and its TCP speeds, the grid and the areas.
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
    /// Exits 0 when every risk is acceptable, 1 when not.
    Assess {
        /// The workstation's cell file (YAML, schema version 1).
        cell: PathBuf,
        /// Report format: `table` for people, `json` for programs, `md` for a design checklist.
        #[arg(long, value_enum, default_value_t = Format::Table)]
        format: Format,
        /// Also write a top view of the cell with the risk heat map to this SVG file.
        #[arg(long, value_name = "FILE")]
        svg: Option<PathBuf>,
    },
}

#[derive(Clone, Copy, ValueEnum)]
enum Format {
    Table,
    Json,
    Md,
}

fn run(cli: Cli) -> Result<i32, Error> {
    match cli.command {
        Command::Inspect { cell, json } => {
            let cell = Cell::load(&cell)?;
            let scene = Scene::build(&cell)?;
            let report = inspect(&cell, &scene);
            if json {
                let text = serde_json::to_string_pretty(&report).map_err(|e| Error::Runtime(format!("cannot write JSON: {e}")))?;
                println!("{text}");
            } else {
                print!("{}", render_tables(&cell, &scene, &report));
            }
            Ok(EXIT_OK)
        }
        Command::Assess { cell, format, svg } => {
            let cell = Cell::load(&cell)?;
            let scene = Scene::build(&cell)?;
            let model = RiskModel::new(&cell, &scene)?;
            let conditions = Conditions::baseline(&cell, &scene);
            let assessment = assess(&scene, &model, &conditions);
            let report = Report::new(&cell, &scene, &model, &conditions, &assessment, Vec::new());
            // Everything is rendered before anything is written: no partial output.
            let text = match format {
                Format::Table => render_table(&report),
                Format::Json => serde_json::to_string_pretty(&report).map_err(|e| Error::Runtime(format!("cannot write JSON: {e}")))? + "\n",
                Format::Md => render_markdown(&report, &cell, &model),
            };
            if let Some(path) = svg {
                let picture = riskrl::svg::top_view(&cell, &scene, &model, &assessment);
                std::fs::write(&path, picture).map_err(|e| Error::Runtime(format!("cannot write {}: {e}", path.display())))?;
            }
            print!("{text}");
            Ok(if report.summary.accepted { EXIT_OK } else { EXIT_UNACCEPTABLE })
        }
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            // --help and --version are not errors.
            let code = if e.use_stderr() { EXIT_INVALID_INPUT } else { EXIT_OK };
            let _ = e.print();
            return ExitCode::from(code as u8);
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
