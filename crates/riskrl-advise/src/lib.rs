//! riskrl's advisor: proposals of prevention measures for a workstation that
//! `riskrl-core` assesses. The decision process [`env`] is what the proposers act in;
//! [`propose`] holds the candidates and their ranking, the trained policy's rollouts
//! (run by [`onnx`]), the cross-entropy search and polish; [`eval`] runs them over
//! folders of cells and [`generate`] writes such folders. Nothing here imports the
//! training (`riskrl-train`).

#![allow(clippy::needless_range_loop)]

pub mod env;
pub mod eval;
pub mod generate;
pub mod onnx;
pub mod propose;
