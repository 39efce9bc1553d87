//! What prevention measures change, frame by frame: the conditions an assessment runs under.

use super::model::RiskModel;
use crate::cell::Cell;
use crate::contact::FixedSurfaces;
use crate::grids::BitGrid;
use crate::scene::Scene;
use crate::slowed_program::SlowedProgram;

/// What prevention measures change, per frame. [`Conditions::baseline`] is the cell
/// without measures.
#[derive(Clone)]
pub struct Conditions {
    /// Cells people cannot stand in, per frame (components, barriers, effective DBs).
    pub blocked: Vec<BitGrid>,
    /// Speed ratio SR_t per frame at which the risk is assessed (1 = programmed
    /// speed): what the zones' limits guarantee, their tolerance included.
    pub speed_ratio: Vec<f64>,
    /// The speed the zones' safety functions hold the monitored points to per frame,
    /// their tolerance included (infinite where no zone holds the frame), m/s: a robot
    /// point is assessed at no more than this times its speed per unit monitored speed
    /// ([`crate::frame_bounds::FrameBounds::per_monitored`]).
    pub monitored_limit_mps: Vec<f64>,
    /// The program as slowed for the zones, ramps included: its cycle time.
    pub program: SlowedProgram,
    /// Stop time T_s per frame at that speed, s.
    pub stop_time_s: Vec<f64>,
    /// Stopping robot occupancy per frame at that speed (SRO) where light curtains
    /// needed it at a lower speed; `None`: the scene's, at full speed ([`Conditions::sro_at`]).
    pub sro: Option<Vec<BitGrid>>,
    /// Surfaces a body part can be clamped against.
    pub surfaces: FixedSurfaces,
    /// Cells reach cannot pass, per frame: effective detection barriers (reaching
    /// through one trips the stop). Empty grids when there are none.
    pub reach_obstacles: Vec<BitGrid>,
    /// Identifies the surfaces beyond the components (0: none), so that remembered
    /// frame results are only reused with the same surfaces.
    pub surfaces_key: u64,
}

impl Conditions {
    /// The stopping footprint of frame `t` under these conditions.
    pub fn sro_at<'a>(&'a self, scene: &'a Scene, t: usize) -> &'a BitGrid {
        match &self.sro {
            Some(sro) => &sro[t],
            None => &scene.sro()[t],
        }
    }

    pub fn baseline(cell: &Cell, scene: &Scene) -> Conditions {
        Conditions::with_surfaces(scene, FixedSurfaces::from_components(&cell.components))
    }

    /// [`Conditions::baseline`] with the model's components, built when the model was.
    pub fn of_model(scene: &Scene, model: &RiskModel) -> Conditions {
        Conditions::with_surfaces(scene, model.components.clone())
    }

    pub(super) fn with_surfaces(scene: &Scene, surfaces: FixedSurfaces) -> Conditions {
        let n = scene.frames();
        Conditions {
            blocked: vec![scene.wc.clone(); n],
            speed_ratio: vec![1.0; n],
            monitored_limit_mps: vec![f64::INFINITY; n],
            program: scene.programmed(),
            stop_time_s: scene.stop_time_s.clone(),
            sro: None,
            surfaces,
            reach_obstacles: vec![BitGrid::for_grid(&scene.grid); n],
            surfaces_key: 0,
        }
    }
}
