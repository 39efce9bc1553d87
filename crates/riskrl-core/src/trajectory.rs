//! The joint trajectory: interpolation between waypoints and frame times.

use crate::cell::{Interpolation, Waypoints};

/// The frame count that refines `frames` by halving every frame interval: twice the
/// frames for a cycle (N intervals), 2N − 1 for an open path (N − 1 intervals, both ends
/// kept). Only such a count keeps every old frame time and splits every interval in
/// two, so that each new interval lies within an old one — what makes the interval
/// bounds of a finer count lie within those of the coarser (docs/risk-model.md §9.2).
pub fn finer_frames(frames: usize, cycle: bool) -> usize {
    if cycle { 2 * frames } else { 2 * frames - 1 }
}

/// A joint-space path through the waypoints, evaluable at any time of the cycle.
#[derive(Debug, Clone)]
pub struct JointPath {
    times_s: Vec<f64>,
    /// `values[joint][k]`: the waypoint values per joint.
    values: Vec<Vec<f64>>,
    /// Spline second derivatives per joint and knot (empty for linear).
    second: Vec<Vec<f64>>,
    pub cycle: bool,
}

impl JointPath {
    pub fn new(wp: &Waypoints, interpolation: Interpolation) -> JointPath {
        let n_joints = wp.joints.len();
        let values: Vec<Vec<f64>> = (0..n_joints).map(|j| wp.q.iter().map(|row| row[j]).collect()).collect();
        let cycle = wp.is_cycle();
        let second = match interpolation {
            Interpolation::Linear => Vec::new(),
            Interpolation::Cubic => values.iter().map(|y| spline_second_derivatives(&wp.times_s, y, cycle)).collect(),
        };
        JointPath { times_s: wp.times_s.clone(), values, second, cycle }
    }

    pub fn start_s(&self) -> f64 {
        self.times_s[0]
    }
    pub fn duration_s(&self) -> f64 {
        self.times_s[self.times_s.len() - 1] - self.times_s[0]
    }
    pub fn joint_count(&self) -> usize {
        self.values.len()
    }
    /// Times of the waypoints, s.
    pub fn waypoint_times(&self) -> &[f64] {
        &self.times_s
    }

    /// Frame times: `N` frames uniform over the cycle (a cycle's last waypoint is its
    /// first, so it is not repeated: `t_k = t_0 + k·T/N`); an open path includes both
    /// ends (`t_k = t_0 + k·T/(N−1)`).
    pub fn frame_times(&self, frames: usize) -> Vec<f64> {
        let (t0, span) = (self.start_s(), self.duration_s());
        let step = if self.cycle { span / frames as f64 } else { span / (frames - 1) as f64 };
        (0..frames).map(|k| t0 + k as f64 * step).collect()
    }

    /// Joint values at time `t_s` into `out` (one per trajectory joint).
    pub fn sample(&self, t_s: f64, out: &mut [f64]) {
        let ts = &self.times_s;
        let t = t_s.clamp(ts[0], ts[ts.len() - 1]);
        // Interval i with ts[i] <= t <= ts[i+1].
        let i = match ts.partition_point(|&x| x <= t) {
            0 => 0,
            p => (p - 1).min(ts.len() - 2),
        };
        let h = ts[i + 1] - ts[i];
        let (a, b) = ((ts[i + 1] - t) / h, (t - ts[i]) / h);
        for (j, o) in out.iter_mut().enumerate() {
            let y = &self.values[j];
            *o = a * y[i] + b * y[i + 1];
            if let Some(m) = self.second.get(j) {
                *o += ((a * a * a - a) * m[i] + (b * b * b - b) * m[i + 1]) * h * h / 6.0;
            }
        }
    }
}

/// What one joint does over a stretch of the path that lies within one waypoint
/// segment: the exact figures of the interpolating polynomial, which the bounds of
/// docs/risk-model.md §9.2 are built from.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct JointSpan {
    /// Total variation ∫|q̇| dt: the distance the joint moves, turning points counted
    /// both ways, rad (or m).
    pub travel: f64,
    /// Largest |q̇| over the stretch, rad/s (or m/s).
    pub peak_speed: f64,
    /// Largest |q̈| over the stretch, rad/s² (or m/s²).
    pub peak_acceleration: f64,
    /// q̇ at the stretch's start and end, taken inside the segment (a linear path's
    /// speed jumps at a waypoint), rad/s (or m/s).
    pub speed_from: f64,
    pub speed_to: f64,
}

impl JointSpan {
    /// The span of a joint that moves `factor` times as much as this one (a mimic
    /// joint).
    pub fn scaled(&self, factor: f64) -> JointSpan {
        JointSpan {
            travel: self.travel * factor.abs(),
            peak_speed: self.peak_speed * factor.abs(),
            peak_acceleration: self.peak_acceleration * factor.abs(),
            speed_from: self.speed_from * factor,
            speed_to: self.speed_to * factor,
        }
    }
}

impl JointPath {
    /// The waypoint segment `[t_i, t_{i+1}]` that time `t_s` lies in (the last one at
    /// the path's end).
    pub fn segment_at(&self, t_s: f64) -> usize {
        let ts = &self.times_s;
        match ts.partition_point(|&x| x <= t_s) {
            0 => 0,
            p => (p - 1).min(ts.len() - 2),
        }
    }

    /// [`JointSpan`] of every trajectory column over `[from_s, to_s]`, which must lie
    /// within waypoint segment `segment` (from ≤ to), into `out`.
    pub fn segment_span(&self, segment: usize, from_s: f64, to_s: f64, out: &mut [JointSpan]) {
        let ts = &self.times_s;
        let (t0, h) = (ts[segment], ts[segment + 1] - ts[segment]);
        let (ba, bb) = (((from_s - t0) / h).clamp(0.0, 1.0), ((to_s - t0) / h).clamp(0.0, 1.0));
        for (j, o) in out.iter_mut().enumerate() {
            let y = &self.values[j];
            let slope = (y[segment + 1] - y[segment]) / h;
            *o = match self.second.get(j) {
                None => JointSpan {
                    travel: slope.abs() * (bb - ba) * h,
                    peak_speed: slope.abs(),
                    peak_acceleration: 0.0,
                    speed_from: slope,
                    speed_to: slope,
                },
                Some(m) => {
                    let (mi, mj) = (m[segment], m[segment + 1]);
                    // With B = (t − t_i)/h: q̇ = c2·B² + c1·B + c0, q̈ = (1 − B)·m_i + B·m_j.
                    let c2 = h * (mj - mi) / 2.0;
                    let c1 = h * mi;
                    let c0 = slope - h * (2.0 * mi + mj) / 6.0;
                    let speed = |b: f64| (c2 * b + c1) * b + c0;
                    let value = |b: f64| {
                        let a = 1.0 - b;
                        a * y[segment]
                            + b * y[segment + 1]
                            + ((a * a * a - a) * mi + (b * b * b - b) * mj) * h * h / 6.0
                    };
                    // The turning points of q inside the stretch split it into
                    // monotone pieces, whose travels are their value changes.
                    let mut cuts = [ba, bb, bb, bb];
                    let mut k = 1;
                    if c2 != 0.0 {
                        let disc = c1 * c1 - 4.0 * c2 * c0;
                        if disc > 0.0 {
                            let r = disc.sqrt();
                            let (mut x, mut z) = ((-c1 - r) / (2.0 * c2), (-c1 + r) / (2.0 * c2));
                            if x > z {
                                std::mem::swap(&mut x, &mut z);
                            }
                            for root in [x, z] {
                                if root > ba && root < bb {
                                    cuts[k] = root;
                                    k += 1;
                                }
                            }
                        }
                    } else if c1 != 0.0 {
                        let root = -c0 / c1;
                        if root > ba && root < bb {
                            cuts[k] = root;
                            k += 1;
                        }
                    }
                    cuts[k] = bb;
                    let travel: f64 = (0..k).map(|i| (value(cuts[i + 1]) - value(cuts[i])).abs()).sum();
                    let mut peak = speed(ba).abs().max(speed(bb).abs());
                    if c2 != 0.0 {
                        let vertex = -c1 / (2.0 * c2);
                        if vertex > ba && vertex < bb {
                            peak = peak.max(speed(vertex).abs());
                        }
                    }
                    let accel = |b: f64| ((1.0 - b) * mi + b * mj).abs();
                    JointSpan {
                        travel,
                        peak_speed: peak,
                        peak_acceleration: accel(ba).max(accel(bb)),
                        speed_from: speed(ba),
                        speed_to: speed(bb),
                    }
                }
            };
        }
    }
}

/// The fastest speed and the largest acceleration of one joint along the interpolated
/// path, and its fastest speed on each interval between waypoints.
#[derive(Debug, Clone, PartialEq)]
pub struct JointRates {
    /// Largest |q̇| on each interval between consecutive waypoints, rad/s (or m/s).
    pub interval_speed: Vec<f64>,
    /// Largest |q̇| anywhere on the path.
    pub speed: f64,
    /// Largest |q̈| anywhere on the path, rad/s² (or m/s²).
    pub acceleration: f64,
}

impl JointPath {
    /// Exact speed and acceleration bounds of every joint along the interpolated path.
    ///
    /// Cubic: the spline's acceleration is linear between waypoints, so its largest
    /// value is at a waypoint; its speed is quadratic, so its largest value on an
    /// interval is at an end or where the acceleration crosses zero. Linear: the speed
    /// is constant on each interval; a corner has no finite acceleration, so the
    /// acceleration counted there is the change of speed between the two intervals over
    /// the mean of their durations — that of the smooth motion the rows sample (an open
    /// path starts and ends at rest).
    pub fn rates(&self) -> Vec<JointRates> {
        let ts = &self.times_s;
        let n = ts.len();
        let h: Vec<f64> = (0..n - 1).map(|i| ts[i + 1] - ts[i]).collect();
        (0..self.values.len())
            .map(|j| {
                let y = &self.values[j];
                let slope: Vec<f64> = (0..n - 1).map(|i| (y[i + 1] - y[i]) / h[i]).collect();
                let (interval_speed, acceleration) = match self.second.get(j) {
                    Some(m) => {
                        let speed_at = |i: usize, b: f64| {
                            let a = 1.0 - b;
                            slope[i] - (3.0 * a * a - 1.0) * h[i] * m[i] / 6.0
                                + (3.0 * b * b - 1.0) * h[i] * m[i + 1] / 6.0
                        };
                        let speeds: Vec<f64> = (0..n - 1)
                            .map(|i| {
                                let mut peak = speed_at(i, 0.0).abs().max(speed_at(i, 1.0).abs());
                                if (m[i] > 0.0) != (m[i + 1] > 0.0) && m[i] != m[i + 1] {
                                    let b = m[i] / (m[i] - m[i + 1]);
                                    peak = peak.max(speed_at(i, b.clamp(0.0, 1.0)).abs());
                                }
                                peak
                            })
                            .collect();
                        (speeds, m.iter().map(|v| v.abs()).fold(0.0, f64::max))
                    }
                    None => {
                        let corner = |before: f64, after: f64, span: f64| (after - before).abs() / span;
                        let mut peak: f64 = 0.0;
                        for k in 1..n - 1 {
                            peak = peak.max(corner(slope[k - 1], slope[k], (h[k - 1] + h[k]) / 2.0));
                        }
                        if self.cycle {
                            peak = peak.max(corner(slope[n - 2], slope[0], (h[n - 2] + h[0]) / 2.0));
                        } else if n > 1 {
                            peak = peak.max(corner(0.0, slope[0], h[0] / 2.0));
                            peak = peak.max(corner(slope[n - 2], 0.0, h[n - 2] / 2.0));
                        }
                        (slope.iter().map(|s| s.abs()).collect(), peak)
                    }
                };
                let speed = interval_speed.iter().copied().fold(0.0, f64::max);
                JointRates { interval_speed, speed, acceleration }
            })
            .collect()
    }
}

/// Second derivatives of the C² cubic spline through (t, y): natural ends for an
/// open path (zero curvature at both ends), periodic for a cycle (y[last] = y[0]).
fn spline_second_derivatives(t: &[f64], y: &[f64], cycle: bool) -> Vec<f64> {
    let n = t.len();
    let h: Vec<f64> = (0..n - 1).map(|i| t[i + 1] - t[i]).collect();
    let slope: Vec<f64> = (0..n - 1).map(|i| (y[i + 1] - y[i]) / h[i]).collect();
    if !cycle {
        let mut m = vec![0.0; n];
        if n < 3 {
            return m;
        }
        // Tridiagonal system for the interior knots 1..n-2 (Thomas algorithm).
        let k = n - 2;
        let mut diag: Vec<f64> = (0..k).map(|i| 2.0 * (h[i] + h[i + 1])).collect();
        let mut rhs: Vec<f64> = (0..k).map(|i| 6.0 * (slope[i + 1] - slope[i])).collect();
        for i in 1..k {
            let w = h[i] / diag[i - 1];
            diag[i] -= w * h[i];
            rhs[i] -= w * rhs[i - 1];
        }
        m[k] = rhs[k - 1] / diag[k - 1];
        for i in (0..k - 1).rev() {
            m[i + 1] = (rhs[i] - h[i + 1] * m[i + 2]) / diag[i];
        }
        return m;
    }
    // Periodic: unknowns m_0..m_{p-1}, p = n-1 intervals, m_p = m_0.
    let p = n - 1;
    let prev = |i: usize| (i + p - 1) % p;
    let sub: Vec<f64> = (0..p).map(|i| h[prev(i)]).collect();
    let diag: Vec<f64> = (0..p).map(|i| 2.0 * (h[prev(i)] + h[i])).collect();
    let sup: Vec<f64> = h.clone();
    let rhs: Vec<f64> = (0..p).map(|i| 6.0 * (slope[i] - slope[prev(i)])).collect();
    let mut m = solve_cyclic_tridiagonal(&sub, &diag, &sup, &rhs);
    m.push(m[0]);
    m
}

/// Solves a cyclic tridiagonal system: row i has `sub[i]` at column i−1, `diag[i]` at
/// i and `sup[i]` at i+1, columns taken modulo the size. Dense elimination for tiny
/// systems (where the cyclic corners coincide with the band), Sherman–Morrison
/// otherwise.
fn solve_cyclic_tridiagonal(sub: &[f64], diag: &[f64], sup: &[f64], rhs: &[f64]) -> Vec<f64> {
    let p = diag.len();
    if p <= 3 {
        let mut a = vec![vec![0.0; p + 1]; p];
        for i in 0..p {
            a[i][(i + p - 1) % p] += sub[i];
            a[i][i] += diag[i];
            a[i][(i + 1) % p] += sup[i];
            a[i][p] = rhs[i];
        }
        for c in 0..p {
            let pivot = (c..p).max_by(|&x, &y| a[x][c].abs().total_cmp(&a[y][c].abs())).unwrap_or(c);
            a.swap(c, pivot);
            for r in 0..p {
                if r != c && a[c][c] != 0.0 {
                    let f = a[r][c] / a[c][c];
                    for k in c..=p {
                        a[r][k] -= f * a[c][k];
                    }
                }
            }
        }
        return (0..p).map(|i| if a[i][i] != 0.0 { a[i][p] / a[i][i] } else { 0.0 }).collect();
    }
    // A = B + u vᵀ with u = (γ, 0.., sup[p-1]), v = (1, 0.., sub[0]/γ).
    let gamma = -diag[0];
    let mut b = diag.to_vec();
    b[0] -= gamma;
    b[p - 1] -= sup[p - 1] * sub[0] / gamma;
    let x = solve_tridiagonal(sub, &b, sup, rhs);
    let mut u = vec![0.0; p];
    u[0] = gamma;
    u[p - 1] = sup[p - 1];
    let z = solve_tridiagonal(sub, &b, sup, &u);
    let v_dot = |w: &[f64]| w[0] + sub[0] / gamma * w[p - 1];
    let factor = v_dot(&x) / (1.0 + v_dot(&z));
    x.iter().zip(&z).map(|(xi, zi)| xi - factor * zi).collect()
}

fn solve_tridiagonal(sub: &[f64], diag: &[f64], sup: &[f64], rhs: &[f64]) -> Vec<f64> {
    let p = diag.len();
    let mut c = vec![0.0; p];
    let mut d = vec![0.0; p];
    c[0] = sup[0] / diag[0];
    d[0] = rhs[0] / diag[0];
    for i in 1..p {
        let den = diag[i] - sub[i] * c[i - 1];
        c[i] = sup[i] / den;
        d[i] = (rhs[i] - sub[i] * d[i - 1]) / den;
    }
    let mut x = vec![0.0; p];
    x[p - 1] = d[p - 1];
    for i in (0..p - 1).rev() {
        x[i] = d[i] - c[i] * x[i + 1];
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn wp(times: &[f64], q: &[f64]) -> Waypoints {
        Waypoints {
            joints: vec!["j".into()],
            times_s: times.to_vec(),
            q: q.iter().map(|x| vec![*x]).collect(),
            source: PathBuf::new(),
            key: String::new(),
        }
    }

    #[test]
    fn linear_passes_through_waypoints_and_midpoints() {
        let p = JointPath::new(&wp(&[0.0, 1.0, 3.0], &[0.0, 1.0, -1.0]), Interpolation::Linear);
        let mut out = [0.0];
        p.sample(0.5, &mut out);
        assert!((out[0] - 0.5).abs() < 1e-12);
        p.sample(2.0, &mut out);
        assert!(out[0].abs() < 1e-12);
        assert_eq!(p.frame_times(3), vec![0.0, 1.5, 3.0]);
    }

    #[test]
    fn cubic_interpolates_and_reproduces_a_cubic_free_spline() {
        // Natural spline through samples of a line is the line itself.
        let p = JointPath::new(&wp(&[0.0, 1.0, 2.5, 4.0], &[1.0, 3.0, 6.0, 9.0]), Interpolation::Cubic);
        let mut out = [0.0];
        for t in [0.0, 0.3, 1.0, 1.7, 2.5, 3.9] {
            p.sample(t, &mut out);
            assert!((out[0] - (1.0 + 2.0 * t)).abs() < 1e-12, "t={t}");
        }
    }

    #[test]
    fn rates_of_a_linear_path_are_its_slopes_and_corner_changes() {
        // Slopes 1 then -1 (over 1 s and 2 s): the corner changes speed by 2 over the
        // mean duration 1.5 s; the open path starts from rest (1 over half of 1 s: 2,
        // the largest) and stops at rest (1 over half of 2 s).
        let p = JointPath::new(&wp(&[0.0, 1.0, 3.0], &[0.0, 1.0, -1.0]), Interpolation::Linear);
        let r = &p.rates()[0];
        assert_eq!(r.interval_speed, vec![1.0, 1.0]);
        assert_eq!(r.speed, 1.0);
        assert!((r.acceleration - 2.0).abs() < 1e-12, "{}", r.acceleration);
    }

    #[test]
    fn rates_of_a_cubic_path_match_finite_differences() {
        let times = [0.0, 1.0, 2.5, 3.0, 4.0];
        let q = [0.0, 1.0, 0.2, 0.4, 0.0];
        let p = JointPath::new(&wp(&times, &q), Interpolation::Cubic);
        let r = &p.rates()[0];
        // Dense central differences never exceed the exact bounds and come within 1e-3.
        let (mut speed, mut acc) = (0.0_f64, 0.0_f64);
        let (mut a, mut b, mut c) = ([0.0], [0.0], [0.0]);
        let dt = 1e-4;
        let mut t = dt;
        while t < 4.0 - dt {
            p.sample(t - dt, &mut a);
            p.sample(t, &mut b);
            p.sample(t + dt, &mut c);
            speed = speed.max(((c[0] - a[0]) / (2.0 * dt)).abs());
            acc = acc.max(((c[0] - 2.0 * b[0] + a[0]) / (dt * dt)).abs());
            t += dt;
        }
        assert!(speed <= r.speed + 1e-6 && speed > r.speed - 1e-3, "{speed} vs {}", r.speed);
        assert!(acc <= r.acceleration + 1e-3 && acc > r.acceleration - 1e-2, "{acc} vs {}", r.acceleration);
    }

    #[test]
    fn periodic_spline_is_smooth_across_the_seam() {
        let times = [0.0, 1.0, 2.0, 3.0, 4.0];
        let q = [0.0, 1.0, 0.0, -1.0, 0.0];
        let p = JointPath::new(&wp(&times, &q), Interpolation::Cubic);
        assert!(p.cycle);
        let mut a = [0.0];
        let mut b = [0.0];
        let eps = 1e-6;
        // Slope just after the start equals slope just before the end.
        p.sample(eps, &mut a);
        p.sample(4.0 - eps, &mut b);
        let slope_start = a[0] / eps;
        let slope_end = -b[0] / eps;
        assert!((slope_start - slope_end).abs() < 1e-4, "{slope_start} vs {slope_end}");
        for (t, y) in times.iter().zip(q) {
            p.sample(*t, &mut a);
            assert!((a[0] - y).abs() < 1e-12);
        }
        assert_eq!(p.frame_times(4), vec![0.0, 1.0, 2.0, 3.0]);
    }
}
