//! The measures as `--out` writes them: rounded and clamped into the cell, and the
//! measures file text `riskrl verify` reads.

use super::*;

/// Coordinates of written measures are rounded to 1 mm (steps per metre): far below
/// what anyone builds to, and it keeps the file readable.
pub(super) const FILE_LENGTH_STEPS_PER_M: f64 = 1e3;
/// Times of written windows are rounded to 1 ms (steps per second).
pub(super) const FILE_TIME_STEPS_PER_S: f64 = 1e3;

/// `x` rounded to a whole number of 1/`steps`: dividing the whole number (rather than
/// multiplying by the step) gives the double nearest to the decimal, which prints
/// as that short decimal and reads back as the same value.
pub(super) fn round_to(x: f64, steps: f64) -> f64 {
    // Adding 0.0 turns a negative zero into zero.
    (x * steps).round() / steps + 0.0
}

/// The measures as they will be written: rounded, and clamped into the cell's grid,
/// cycle and zone height (the policy grid may reach past a cell that is not square).
/// The result is what gets verified, so clamping can never pass a measure unchecked.
pub fn file_form(measures: &[Measure], cell: &Cell) -> Vec<Measure> {
    let r = cell.grid.rect();
    let (t0, t1) = (cell.waypoints.times_s[0], cell.waypoints.times_s[cell.waypoints.times_s.len() - 1]);
    let floor = |p: &[f64; 2]| {
        [
            round_to(p[0], FILE_LENGTH_STEPS_PER_M).clamp(r.min[0], r.max[0]),
            round_to(p[1], FILE_LENGTH_STEPS_PER_M).clamp(r.min[1], r.max[1]),
        ]
    };
    let window = |w: [f64; 2]| {
        [round_to(w[0], FILE_TIME_STEPS_PER_S).clamp(t0, t1), round_to(w[1], FILE_TIME_STEPS_PER_S).clamp(t0, t1)]
    };
    let space = |p: [f64; 3]| {
        let [x, y] = floor(&[p[0], p[1]]);
        [x, y, round_to(p[2], FILE_LENGTH_STEPS_PER_M).clamp(0.0, ZONE_MAX_HEIGHT_M)]
    };
    measures
        .iter()
        .map(|m| match m {
            Measure::PhysicalBarrier(b) => {
                Measure::PhysicalBarrier(PhysicalBarrier { points: b.points.iter().map(floor).collect() })
            }
            Measure::DetectionBarrier(b) => Measure::DetectionBarrier(DetectionBarrier {
                points: b.points.iter().map(floor).collect(),
                active_s: window(b.active_s),
            }),
            Measure::TcpZone(z) => Measure::TcpZone(TcpZone {
                min_m: space(z.min_m),
                max_m: space(z.max_m),
                active_s: z.active_s.map(window),
                speed_limit_mps: None,
            }),
        })
        .collect()
}

/// The measures file text `riskrl verify` reads, flow style as an engineer writes it.
pub fn measures_file_text(measures: &[Measure], cell: &Cell, accepted: bool, proposer: &str) -> String {
    let mut s = format!(
        "# Prevention measures proposed by riskrl {} ({proposer}) for the cell `{}`.\n# {}\n# Check with: riskrl verify {} --measures <this file>\nriskrl: 1\nmeasures:",
        env!("CARGO_PKG_VERSION"),
        riskrl_core::text::quote(&cell.file.name),
        if accepted {
            "Accepted at the cell's own resolution when written."
        } else {
            "NOT accepted: verify lists what still fails."
        },
        riskrl_core::text::shown_path(&cell.path)
    );
    if measures.is_empty() {
        s.push_str(" []\n");
        return s;
    }
    s.push('\n');
    for m in measures {
        s.push_str(&format!("  - {}\n", measure_line(m)));
    }
    s
}

/// One measure as a line of the measures file (flow style).
pub fn measure_line(m: &Measure) -> String {
    let pt = |p: &[f64]| format!("[{}]", p.iter().map(|v| format!("{v}")).collect::<Vec<_>>().join(", "));
    let pts = |ps: &[[f64; 2]]| format!("[{}]", ps.iter().map(|p| pt(p)).collect::<Vec<_>>().join(", "));
    match m {
        Measure::PhysicalBarrier(b) => format!("physical_barrier: {{ points: {} }}", pts(&b.points)),
        Measure::DetectionBarrier(b) => {
            format!("detection_barrier: {{ points: {}, active: {} }}", pts(&b.points), pt(&b.active_s))
        }
        Measure::TcpZone(z) => format!(
            "tcp_zone: {{ min: {}, max: {}{}{} }}",
            pt(&z.min_m),
            pt(&z.max_m),
            z.active_s.map(|w| format!(", active: {}", pt(&w))).unwrap_or_default(),
            z.speed_limit_mps.map(|v| format!(", speed_limit: {v}")).unwrap_or_default()
        ),
    }
}
