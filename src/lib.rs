//! riskrl — risk assessment and prevention-measure advice for collaborative robot
//! workstations (ISO 12100, ISO 10218-2:2025, ISO/TS 15066).
//!
//! The modules follow the data flow of docs/risk-model.md §1: a [`cell`] file is
//! loaded and validated; the [`robot`] comes from its URDF ([`mesh`] for geometry,
//! [`kinematics`] for poses); the [`trajectory`] is resampled into the per-frame
//! [`scene`], whose footprints live on [`grids`]. The [`risk`] model assesses the
//! scene ([`body`], [`contact`], [`access`], [`limits`]) at a frame count the verdict
//! has converged at ([`convergence`]); [`measures`] are applied and
//! assessed again, TCP zones as the robot's safety [`controller`] can carry them out,
//! with the program slowed for them and its cycle timed by [`slowed_program`]; [`cost`] prices them for the user; [`refine`] checks a verdict at
//! finer sampling; [`reasons`] says why each measure is there. The decision process
//! [`env`] is what the proposers act in: [`propose`] holds the candidate and its
//! ranking, the trained policy's rollouts (run by [`onnx`]), the cross-entropy search
//! and polish; training ([`learn`], the `train` feature) is not on that path. The
//! results are written by [`report`] (tables and JSON), [`record`] (the Markdown
//! risk-reduction record), [`svg`], and over many cells by [`eval`] and [`generate`].

// Numeric kernels index several parallel arrays with one loop variable; iterator
// chains would hide which arrays move together.
#![allow(clippy::needless_range_loop)]

pub mod access;
pub mod body;
pub mod cell;
pub mod check;
pub mod contact;
pub mod controller;
pub mod convergence;
pub mod cost;
pub mod env;
pub mod error;
pub mod eval;
pub mod files;
pub mod frame_bounds;
pub mod generate;
pub mod geometry;
pub mod grids;
pub mod inspect;
pub mod kinematics;
pub mod learn;
pub mod limits;
pub mod measures;
pub mod mesh;
pub mod motion_bounds;
pub mod onnx;
pub mod propose;
pub mod reasons;
pub mod record;
pub mod refine;
pub mod report;
pub mod risk;
pub mod rng;
pub mod robot;
pub mod scene;
pub mod slowed_program;
pub mod svg;
pub mod tcp_track;
pub mod text;
pub mod trajectory;
pub mod yaml;
pub mod zone;
