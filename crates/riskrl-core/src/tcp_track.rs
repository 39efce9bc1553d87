//! The TCP's track: the programmed path cut into short stretches that never depend on
//! the frames (the TCP and every monitored point move about [`TRACK_STEP_M`] in each),
//! each with a ball that holds the TCP throughout it and the range of the monitored
//! points' speeds (docs/risk-model.md §9.2, §10.4). Zones are judged on it — held where
//! every stretch of a frame's interval lies inside, slowing the program where some
//! stretch may be inside — and the slowed program is timed over its stretches, so the
//! cycle time of a measures file is the same at every frame count.

use nalgebra::Point3;
use rayon::prelude::*;

use crate::motion_bounds::{AxisLevers, Chains, JointAxes, PathMotion, stretch_bound};
use crate::trajectory::JointSpan;

/// How far the TCP (or a monitored point) moves in one stretch of the track, about, m:
/// the zone checks' resolution.
pub const TRACK_STEP_M: f64 = 0.005;

/// Longest stretch of the track, s: the monitored speeds' bounds, which the program's
/// caps and the held frames' credit come from, are within α·h/2 of the true speeds.
pub const TRACK_STEP_S: f64 = 0.005;

/// Most stretches of a track: past this they get longer, not the work larger.
pub const MAX_TRACK_STRETCHES: usize = 20_000;

/// One stretch of the TCP's track.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackPiece {
    /// Programmed time span, s.
    pub from_s: f64,
    pub to_s: f64,
    /// The TCP stays within `tcp_radius_m` of `tcp_centre`.
    pub tcp_centre: Point3<f64>,
    pub tcp_radius_m: f64,
    /// The fastest monitored point's speed stays within these at the programmed
    /// speed, m/s.
    pub monitored_max_mps: f64,
    pub monitored_min_mps: f64,
    /// The fastest joint's highest |q̇| here, rad/s: how fast the program can change
    /// its speed here (`crate::slowed_program`).
    pub fastest_joint_rad_s: f64,
}

impl TrackPiece {
    pub fn duration_s(&self) -> f64 {
        self.to_s - self.from_s
    }
}

/// The whole track, in time order, covering the path.
#[derive(Debug, Clone, Default)]
pub struct TcpTrack {
    pub pieces: Vec<TrackPiece>,
    /// Each piece's duration and fastest joint, as the slowed program reads them.
    pub lengths_s: Vec<f64>,
    pub fastest_joint_rad_s: Vec<f64>,
}

impl TcpTrack {
    /// The track of the path's stretches between `cuts`; `tcp` and `monitored` are (link,
    /// point in the link's frame) of the TCP and of every point whose speed the safety
    /// controller limits.
    pub fn build<'a>(
        chains: &Chains,
        motion: &(dyn Fn() -> PathMotion<'a> + Sync),
        cuts: &[f64],
        tcp: (usize, Point3<f64>),
        monitored: &[(usize, Point3<f64>)],
    ) -> TcpTrack {
        let pieces: Vec<TrackPiece> = cuts
            .par_windows(2)
            .map(|w| {
                let (from_s, to_s) = (w[0], w[1]);
                let mut motion = motion();
                let robot = motion.robot();
                let (mut at_from, mut at_to) = (JointAxes::new(robot), JointAxes::new(robot));
                at_from.at(&mut motion, from_s);
                at_to.at(&mut motion, to_s);
                let mut spans = vec![JointSpan::default(); robot.joints.len()];
                let segment = motion.segment_of(from_s, to_s);
                motion.spans(segment, from_s, to_s, &mut spans);
                let (mut a, mut b) = (AxisLevers::new(), AxisLevers::new());
                let mut bound = |(link, local): (usize, Point3<f64>)| {
                    let chain = chains.of_link(link);
                    a.fill(chain, &at_from, link, &local);
                    b.fill(chain, &at_to, link, &local);
                    stretch_bound(robot, chain, &a, &b, &spans, to_s - from_s)
                };
                let t = bound(tcp);
                let (mut fastest, mut slowest_bound) = (t.speed_max_mps, t.speed_min_mps);
                for &m in monitored {
                    let m = bound(m);
                    fastest = fastest.max(m.speed_max_mps);
                    slowest_bound = slowest_bound.max(m.speed_min_mps);
                }
                TrackPiece {
                    from_s,
                    to_s,
                    tcp_centre: t.centre,
                    tcp_radius_m: t.radius_m,
                    monitored_max_mps: fastest,
                    monitored_min_mps: slowest_bound,
                    fastest_joint_rad_s: spans.iter().map(|s| s.peak_speed).fold(0.0, f64::max),
                }
            })
            .collect();
        let lengths_s = pieces.iter().map(TrackPiece::duration_s).collect();
        let fastest_joint_rad_s = pieces.iter().map(|p: &TrackPiece| p.fastest_joint_rad_s).collect();
        TcpTrack { pieces, lengths_s, fastest_joint_rad_s }
    }

    /// The pieces that share time with `[from_s, to_s]`: those overlapping it, or, for
    /// an instant, those it lies in.
    pub fn overlapping(&self, from_s: f64, to_s: f64) -> std::ops::Range<usize> {
        let p = &self.pieces;
        if from_s < to_s {
            let first = p.partition_point(|x| x.to_s <= from_s);
            let end = p.partition_point(|x| x.from_s < to_s);
            first..end.max(first)
        } else {
            let first = p.partition_point(|x| x.to_s < from_s);
            let end = p.partition_point(|x| x.from_s <= from_s);
            first..end.max(first)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn track(cuts: &[f64]) -> TcpTrack {
        let piece = |w: &[f64]| TrackPiece {
            from_s: w[0],
            to_s: w[1],
            tcp_centre: Point3::origin(),
            tcp_radius_m: 0.0,
            monitored_max_mps: 0.0,
            monitored_min_mps: 0.0,
            fastest_joint_rad_s: 0.0,
        };
        TcpTrack {
            pieces: cuts.windows(2).map(piece).collect(),
            lengths_s: Vec::new(),
            fastest_joint_rad_s: Vec::new(),
        }
    }

    #[test]
    fn a_frame_interval_shares_the_pieces_it_overlaps_and_an_instant_on_a_cut_both_beside_it() {
        let t = track(&[0.0, 0.1, 0.2, 0.3]);
        // Ending on a cut: the piece after it shares no time.
        assert_eq!(t.overlapping(0.0, 0.2), 0..2);
        assert_eq!(t.overlapping(0.05, 0.25), 0..3);
        assert_eq!(t.overlapping(0.12, 0.18), 1..2);
        // An instant on a cut is in both pieces beside it (the safe side); inside one,
        // in that one.
        assert_eq!(t.overlapping(0.2, 0.2), 1..3);
        assert_eq!(t.overlapping(0.15, 0.15), 1..2);
        assert_eq!(t.overlapping(0.3, 0.3), 2..3);
    }
}
