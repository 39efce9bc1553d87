//! `generate`: a folder of workstations for training and evaluation.

use riskrl_advise::generate::{GenerateRequest, generate};
use riskrl_core::error::{EXIT_OK, Error};
use riskrl_core::text::{count, shown_path};

/// Writes the cells of `request` and says how many.
pub fn run(request: &GenerateRequest) -> Result<i32, Error> {
    let written = generate(request)?;
    println!("wrote {} to {}", count(written.len(), "cell", "cells"), shown_path(&request.out_dir));
    Ok(EXIT_OK)
}
