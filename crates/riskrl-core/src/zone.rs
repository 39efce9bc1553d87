//! A TCP speed-monitoring zone as a measures file writes it: a box with an optional
//! window. What the safety controller makes of it is `crate::controller`; what it
//! changes in the assessment, `crate::measures`.

use serde::{Deserialize, Serialize};

/// Highest z a TCP zone may reach: the proposer maps zone corners onto [0, 2.5 m], and
/// ISO 13857:2019 counts a hazard 2.5 m up as out of reach.
pub const ZONE_MAX_HEIGHT_M: f64 = 2.5;

/// An axis-aligned TCP speed-monitoring zone (m), active during `active` (s) or the
/// whole cycle, with its speed limit where the file sets one.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TcpZone {
    #[serde(rename = "min")]
    pub min_m: [f64; 3],
    #[serde(rename = "max")]
    pub max_m: [f64; 3],
    #[serde(default, rename = "active", skip_serializing_if = "Option::is_none")]
    pub active_s: Option<[f64; 2]>,
    /// The speed limit the safety controller holds the monitored points to in the
    /// zone, m/s, as it is to be set. Without one riskrl finds the highest limit (in
    /// whole mm/s) that makes the zone's frames acceptable, and says it; proposals write
    /// the limit they were judged with, so that a file means the same at every frame
    /// count.
    #[serde(default, rename = "speed_limit", skip_serializing_if = "Option::is_none")]
    pub speed_limit_mps: Option<f64>,
}

impl TcpZone {
    pub fn contains(&self, p: &nalgebra::Point3<f64>) -> bool {
        (0..3).all(|k| p[k] >= self.min_m[k] && p[k] <= self.max_m[k])
    }
    pub fn volume_m3(&self) -> f64 {
        (0..3).map(|k| self.max_m[k] - self.min_m[k]).product()
    }
}
