//! `inspect`: what riskrl reads from a cell file, before any assessment.

use std::path::Path;

use riskrl_core::cell::Cell;
use riskrl_core::error::{EXIT_OK, Error};
use riskrl_core::inspect::{inspect, render_tables};
use riskrl_core::scene::Scene;

use super::{to_json, warn_of_the_file};

/// Prints what `cell` holds: tables, or JSON.
pub fn run(cell: &Path, json: bool) -> Result<i32, Error> {
    let cell = Cell::load(cell)?;
    warn_of_the_file(&cell);
    let scene = Scene::build(&cell)?;
    let report = inspect(&cell, &scene);
    if json {
        println!("{}", to_json(&report)?);
    } else {
        print!("{}", render_tables(&cell, &scene, &report));
    }
    Ok(EXIT_OK)
}
