//! The robot program as it runs with the zones' speed limits, and its cycle time
//! (docs/risk-model.md §10.4).
//!
//! The program keeps its path and is slowed in time: a time-scaling s ∈ (0, 1] of the
//! programmed motion, joint speeds s·q̇. A zone caps s on the frames where the program
//! must stay within the zone's limit; the program cannot change s in no time, so it
//! slows down before those frames and speeds up after them at the safety controller's
//! joint acceleration a. With programmed time τ and real time T (dτ/dT = s), a joint's
//! speed is q̇_j(τ)·s, and a change of s changes it at q̇_j·ds/dT = q̇_j·s·ds/dτ =
//! q̇_j·½·d(s²)/dτ: within a, |d(s²)/dτ| ≤ 2a / max_j |q̇_j|. s² changes at most linearly
//! in programmed time, as v² = v₀² + 2a·d on a straight line.
//!
//! s is held at the boundaries of the frame intervals (frame t's interval is half a
//! frame step either side of it), s² linear between them: the fastest profile under
//! the caps is found by one pass forward and one backward (the time-optimal speed
//! profile under an acceleration bound), and each interval of length L takes
//! ∫ dτ / s = 2L / (s₀ + s₁) — exact for s² linear.
//!
//! Not modelled: the programmed path's own acceleration adds to the ramp's (q̈·s²,
//! at most the programmed q̈ since s ≤ 1); the same acceleration bound holds for every
//! joint; prismatic joints take the same figure in m/s².

/// The slowed program: the time-scaling at the frame-interval boundaries and the cycle
/// time it gives.
#[derive(Debug, Clone, PartialEq)]
pub struct SlowedProgram {
    /// s at the boundaries: boundary k is where frame k's interval starts, boundary n
    /// where the last one ends (in a cycle, boundary n is boundary 0 and not kept).
    pub boundary_ratio: Vec<f64>,
    /// The cycle time with the ramps, s.
    pub cycle_time_s: f64,
    /// The cycle time with the same caps changed in no time at the frame boundaries,
    /// s: what a model without ramps counts.
    pub instant_cycle_time_s: f64,
    /// The programmed cycle time, summed over the same intervals (so that an unslowed
    /// program's increase is exactly zero), s.
    pub programmed_cycle_time_s: f64,
}

impl SlowedProgram {
    /// The program as written over intervals of `lengths_s`: s = 1 throughout.
    pub fn programmed(lengths_s: &[f64], cycle: bool) -> SlowedProgram {
        let ones = vec![1.0; lengths_s.len()];
        slow(&ones, &vec![f64::INFINITY; lengths_s.len()], lengths_s, cycle)
    }

    /// The fastest program with s ≤ `caps[t]` over frame t's whole interval (of
    /// programmed length `lengths_s[t]`), changing s at `joint_acceleration_rad_s2` at
    /// most where the fastest joint moves at `joint_speed[t]` (rad/s).
    pub fn new(
        caps: &[f64],
        joint_speed: &[f64],
        lengths_s: &[f64],
        cycle: bool,
        joint_acceleration_rad_s2: f64,
    ) -> SlowedProgram {
        let increments: Vec<f64> = joint_speed
            .iter()
            .zip(lengths_s)
            .map(
                |(&fastest, &length)| {
                    if fastest > 0.0 { 2.0 * joint_acceleration_rad_s2 * length / fastest } else { f64::INFINITY }
                },
            )
            .collect();
        slow(caps, &increments, lengths_s, cycle)
    }

    /// The cycle time's increase over the programmed one, as a share (0.1 = +10 %).
    pub fn increase(&self) -> f64 {
        if self.programmed_cycle_time_s > 0.0 { self.cycle_time_s / self.programmed_cycle_time_s - 1.0 } else { 0.0 }
    }

    /// The same for the cycle time with instant speed changes.
    pub fn instant_increase(&self) -> f64 {
        if self.programmed_cycle_time_s > 0.0 {
            self.instant_cycle_time_s / self.programmed_cycle_time_s - 1.0
        } else {
            0.0
        }
    }

    /// The lowest s anywhere in the cycle.
    pub fn slowest(&self) -> f64 {
        self.boundary_ratio.iter().copied().fold(1.0, f64::min)
    }
}

/// The profile of [`SlowedProgram::new`] for frame caps, the largest change of s² over
/// each frame's interval, and the intervals' lengths.
pub fn slow(caps: &[f64], increments: &[f64], lengths: &[f64], cycle: bool) -> SlowedProgram {
    let n = caps.len();
    let boundaries = if cycle { n } else { n + 1 };
    // Boundary k lies between frames k - 1 and k: both caps hold there.
    let frame = |k: usize| -> Option<usize> { if k < n { Some(k) } else { None } };
    let before = |k: usize| -> Option<usize> {
        if k > 0 {
            Some(k - 1)
        } else if cycle {
            Some(n - 1)
        } else {
            None
        }
    };
    let mut u: Vec<f64> = (0..boundaries)
        .map(|k| {
            let a = frame(k).map_or(1.0, |t| caps[t]);
            let b = before(k).map_or(1.0, |t| caps[t]);
            let s = a.min(b).clamp(0.0, 1.0);
            s * s
        })
        .collect();
    // The next boundary after k, over frame k's interval.
    let next = |k: usize| if cycle { (k + 1) % n } else { k + 1 };
    if cycle {
        // Start both passes at the lowest boundary: no pass can lower it, so one turn
        // each way settles the whole ring.
        let start = (0..boundaries).min_by(|&a, &b| u[a].total_cmp(&u[b])).unwrap_or(0);
        for i in 0..n {
            let k = (start + i) % n;
            let m = next(k);
            u[m] = u[m].min(u[k] + increments[k]);
        }
        for i in 0..n {
            let m = (start + n - i) % n;
            let k = (m + n - 1) % n;
            u[k] = u[k].min(u[m] + increments[k]);
        }
    } else {
        for k in 0..n {
            u[k + 1] = u[k + 1].min(u[k] + increments[k]);
        }
        for k in (0..n).rev() {
            u[k] = u[k].min(u[k + 1] + increments[k]);
        }
    }
    let boundary_ratio: Vec<f64> = u.iter().map(|v| v.sqrt()).collect();
    let mut cycle_time_s = 0.0;
    let mut instant_cycle_time_s = 0.0;
    let mut programmed_cycle_time_s = 0.0;
    for t in 0..n {
        let (s0, s1) = (boundary_ratio[t], boundary_ratio[next(t)]);
        cycle_time_s += 2.0 * lengths[t] / (s0 + s1);
        instant_cycle_time_s += lengths[t] / caps[t].min(1.0);
        programmed_cycle_time_s += lengths[t];
    }
    SlowedProgram { boundary_ratio, cycle_time_s, instant_cycle_time_s, programmed_cycle_time_s }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn without_caps_the_cycle_time_is_the_programmed_one() {
        let p = slow(&[1.0; 5], &[0.1; 5], &[0.05, 0.1, 0.1, 0.1, 0.05], false);
        assert!((p.cycle_time_s - 0.4).abs() < 1e-12);
        assert_eq!(p.boundary_ratio, vec![1.0; 6]);
    }

    #[test]
    fn a_ramp_on_a_constant_speed_segment_takes_the_time_of_uniform_deceleration() {
        // One joint at a constant 1 rad/s, frames 0.1 s apart, slowed to half speed
        // from frame 6 on, with a = 1.25 rad/s²: by hand, the joint slows from 1 to
        // 0.5 rad/s in (1 - 0.5) / 1.25 = 0.4 s, over (1 + 0.5) / 2 · 0.4 = 0.3 rad of
        // its path, i.e. the 0.3 s of programmed time of frames 3 to 5.
        let (omega, a, dt) = (1.0, 1.25, 0.1);
        let n = 10;
        let caps: Vec<f64> = (0..n).map(|t| if t >= 6 { 0.5 } else { 1.0 }).collect();
        let increments = vec![2.0 * a * dt / omega; n];
        let p = slow(&caps, &increments, &vec![dt; n], false);
        let ramp: f64 = (3..6).map(|t| 2.0 * dt / (p.boundary_ratio[t] + p.boundary_ratio[t + 1])).sum();
        assert!((ramp - 0.4).abs() < 1e-9, "ramp {ramp}");
        // Frames 0-2 at full speed (0.3 s), 6-9 at half (4 · 0.2 s), and the ramp.
        assert!((p.cycle_time_s - (0.3 + 0.4 + 0.8)).abs() < 1e-9, "{}", p.cycle_time_s);
        // Without the ramp the model would count frames 3-5 at full speed.
        assert!((p.instant_cycle_time_s - (0.6 + 0.8)).abs() < 1e-9);
        // The speed-up after a capped stretch mirrors the slow-down before it.
        let up: Vec<f64> = caps.iter().rev().copied().collect();
        let q = slow(&up, &increments, &vec![dt; n], false);
        assert!((q.cycle_time_s - p.cycle_time_s).abs() < 1e-12);
    }

    #[test]
    fn a_cycle_ramps_across_its_end() {
        // Capped at frame 0 only: the ramps reach back over the end of the cycle.
        let n = 8;
        let mut caps = vec![1.0; n];
        caps[0] = 0.5;
        let p = slow(&caps, &vec![0.25; n], &vec![0.1; n], true);
        assert!(p.boundary_ratio[n - 1] < 1.0, "slowing before frame 0 starts in the frame before it");
        assert!((p.boundary_ratio[0] - 0.5).abs() < 1e-12 && (p.boundary_ratio[1] - 0.5).abs() < 1e-12);
        assert!(p.cycle_time_s > p.instant_cycle_time_s);
    }

    #[test]
    fn the_profile_never_exceeds_a_cap_nor_changes_faster_than_allowed() {
        let caps = [1.0, 0.3, 1.0, 1.0, 0.6, 0.6, 1.0, 0.2, 1.0];
        let inc = [0.2, 0.5, 0.1, 0.3, 0.2, 0.4, 0.1, 0.2, 0.3];
        for cycle in [false, true] {
            let p = slow(&caps, &inc, &[0.1; 9], cycle);
            let n = caps.len();
            for t in 0..n {
                let next = if cycle { (t + 1) % n } else { t + 1 };
                let (a, b) = (p.boundary_ratio[t], p.boundary_ratio[next]);
                assert!(a <= caps[t] + 1e-12 && b <= caps[t] + 1e-12, "frame {t} over its cap");
                assert!((a * a - b * b).abs() <= inc[t] + 1e-12, "frame {t} changes too fast");
            }
        }
    }
}
