//! SVG top view of a cell (being written).

use crate::cell::Cell;
use crate::risk::{Assessment, RiskModel};
use crate::scene::Scene;

/// The top view as an SVG document.
pub fn top_view(cell: &Cell, scene: &Scene, model: &RiskModel, assessment: &Assessment) -> String {
    let _ = (cell, scene, model, assessment);
    String::new()
}
