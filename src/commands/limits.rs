//! `limits`: the two calculators, ISO/TS 15066 permissible speeds per body region for a
//! robot, and the ISO 13855 minimum distance of a light curtain.

use std::path::PathBuf;

use riskrl_core::body::BodyModel;
use riskrl_core::cell::Cell;
use riskrl_core::error::{EXIT_OK, Error};
use riskrl_core::limits::{
    Iso13855Edition, iso13855_min_distance, render_min_distance, render_speed_limits, speed_limits,
};

use super::to_json;

/// What `limits` works out.
pub enum LimitsRequest {
    /// The ISO 13855 minimum distance for an overall stopping time and a resolution.
    MinDistance { stop_time_s: f64, resolution_m: f64, edition: Iso13855Edition },
    /// Permissible speeds for the robot of a cell file.
    SpeedsOfCell { cell: PathBuf },
    /// Permissible speeds for a robot given by its masses.
    Speeds { moving_mass_kg: f64, payload_kg: f64, contact_area_m2: f64 },
}

/// Runs `request`, printing a table (or JSON).
pub fn run(request: &LimitsRequest, json: bool) -> Result<i32, Error> {
    let (body, m, l, area) = match request {
        LimitsRequest::MinDistance { stop_time_s: t, resolution_m: d, edition } => {
            let dist = iso13855_min_distance(*t, *d, *edition)
                .map_err(|e| Error::usage("--stop-time, --resolution", e.to_string()))?;
            if json {
                println!("{}", to_json(&serde_json::json!({ "iso13855": dist }))?);
            } else {
                print!("{}", render_min_distance(&dist, *t, *d));
            }
            return Ok(EXIT_OK);
        }
        LimitsRequest::SpeedsOfCell { cell } => {
            let cell = Cell::load(cell)?;
            let robot = riskrl_core::robot::Robot::load(&cell)?;
            let body = cell.file.risk.body_model(&cell.path)?;
            let r = &cell.file.robot;
            let tcp = robot.link_index(&r.tcp.link).unwrap_or(robot.root);
            (body, robot.moving_mass_kg(r.moving_mass, tcp), r.payload_kg, r.contact_area_m2)
        }
        LimitsRequest::Speeds { moving_mass_kg, payload_kg, contact_area_m2 } => {
            (BodyModel::iso_ts_15066(), *moving_mass_kg, *payload_kg, *contact_area_m2)
        }
    };
    let table = speed_limits(&body, m, l, area)
        .map_err(|e| Error::usage("--moving-mass, --payload, --contact-area", e.to_string()))?;
    if json {
        println!("{}", to_json(&table)?);
    } else {
        print!("{}", render_speed_limits(&table, &body));
    }
    Ok(EXIT_OK)
}
