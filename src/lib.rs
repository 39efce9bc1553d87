//! riskrl — risk assessment and prevention-measure advice for collaborative robot
//! workstations (ISO 12100, ISO 10218-2:2025, ISO/TS 15066).
//!
//! This crate is the `riskrl` command and the map of the whole flow; the work is done
//! by three crates, each a stage that imports only the ones before it (README "How the
//! code is organised"):
//!
//! - **riskrl-core**, the assessment, following the data flow of docs/risk-model.md
//!   §1: a [`cell`] file is loaded and validated ([`yaml`] reads it strictly); the
//!   [`robot`] comes from its URDF ([`mesh`] for geometry, [`kinematics`] for poses);
//!   the [`trajectory`] is resampled into the per-frame [`scene`], whose footprints live
//!   on [`grids`], bounded over each frame interval by [`motion_bounds`],
//!   [`frame_bounds`] and [`tcp_track`]. The [`risk`] model assesses the scene
//!   ([`body`], [`contact`], [`access`], [`limits`]) at a frame count the verdict has
//!   converged at ([`convergence`]); [`measures`] are applied and assessed again, TCP
//!   zones ([`zone`]) as the robot's safety [`controller`] can carry them out, with the
//!   program slowed for them and its cycle timed by [`slowed_program`]; [`cost`] prices
//!   them for the user; [`refine`] checks a verdict at finer sampling; [`reasons`] says
//!   why each measure is there. The results are written by [`report`] (tables, JSON and
//!   its [`check`]s), [`record`] (the Markdown risk-reduction record) and [`svg`];
//!   [`inspect`] shows what the scene computed.
//! - **riskrl-advise**, the proposers: the decision process [`env`] is what they act
//!   in; [`propose`] holds the candidates and their ranking, the trained policy's
//!   rollouts (run by [`onnx`]), the cross-entropy search and polish; [`eval`] runs them
//!   over folders of cells and [`generate`] writes such folders.
//! - **riskrl-train** (`learn`, the `train` feature): PPO and imitation with tch and the
//!   export to ONNX. Nothing on the advisor path imports it.
//!
//! [`commands`] runs each command from the options `main.rs` has parsed and checked;
//! [`output`] is how they write files.

pub use riskrl_core::{
    access, body, cell, check, contact, controller, convergence, cost, error, files, frame_bounds, geometry, grids,
    inspect, kinematics, limits, loaded, measures, mesh, motion_bounds, reasons, record, refine, report, risk, rng,
    robot, scene, slowed_program, svg, tcp_track, text, trajectory, yaml, zone,
};

pub use riskrl_advise::{env, eval, generate, onnx, propose};

#[cfg(feature = "train")]
pub use riskrl_train as learn;

pub mod commands;
pub mod output;
