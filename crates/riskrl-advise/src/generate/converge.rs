//! The frame count of a generated cell: at least the rule of docs/risk-model.md §14
//! for the motion's fastest point, and one at which the assessment has converged —
//! the same verdict, highest risk and set of unacceptable hazards at twice and four
//! times as many frames (docs/generate.md, "Frames").

use std::path::Path;

use riskrl_core::body::BodyModel;
use riskrl_core::cell::Cell;
pub(super) use riskrl_core::convergence::Verdict;
use riskrl_core::loaded::LoadedCell;
use riskrl_core::robot::Robot;

/// Fewest frames of a generated cell.
const MIN_FRAMES: usize = 16;

/// Frames are a multiple of this, so that the counts read as chosen, not computed.
const FRAME_STEP: usize = 8;

/// Most frames of a generated cell before its draw is given up: four times as many
/// must still assess within a second or so.
pub(super) const MAX_FRAMES: usize = 160;

/// Frames by the rule N ≥ cycle time × peak point speed / smallest reach, so that no
/// point moves further than a body region reaches between two frames.
pub(super) fn rule_frames(cycle_s: f64, peak_point_speed_mps: f64) -> usize {
    let reach = BodyModel::iso_ts_15066().regions().iter().map(|r| r.reach_m()).fold(f64::INFINITY, f64::min);
    // Less a hair, as the record's check of the rule does: float noise must not add a frame.
    let needed = (cycle_s * peak_point_speed_mps / reach - 1e-9).ceil() as usize;
    needed.max(MIN_FRAMES).div_ceil(FRAME_STEP) * FRAME_STEP
}

/// The cell file `text` as read from `path`, loaded with the already loaded `robot`.
pub(super) fn load_text(text: &str, path: &Path, robot: &Robot) -> Result<LoadedCell, String> {
    let cell = Cell::from_yaml(text, path).map_err(|e| e.to_string())?;
    LoadedCell::build(cell, robot.clone()).map_err(|e| e.to_string())
}

/// `verdicts` all equal the first (the cell's own frames against twice and four times).
pub(super) fn same_verdicts(verdicts: &[Verdict]) -> bool {
    verdicts.windows(2).all(|w| w[0] == w[1])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rule_asks_for_the_frames_a_hand_computes() {
        // 6 s at 1 m/s past a 0.15 m reach: 40 frames; 7 s at 1 m/s: 46.7, so 47, up to 48.
        assert_eq!(rule_frames(6.0, 1.0), 40);
        assert_eq!(rule_frames(7.0, 1.0), 48);
        // A slow cell still gets the fewest frames.
        assert_eq!(rule_frames(4.0, 0.1), 16);
    }
}
