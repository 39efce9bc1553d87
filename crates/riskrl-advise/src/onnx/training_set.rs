//! What a policy's training cells were like, recorded in its file (inside the
//! `riskrl.training` metadata), so that `propose` can say how far a new cell lies from
//! them: the robots, the floor grid's extent, the cycle's length and the number of
//! areas. A cell inside every range is no guarantee (the layout inside the grid can
//! still be unlike any training cell), and one outside a range is where a policy most
//! often proposes what `verify` rejects.

use serde::{Deserialize, Serialize};

use riskrl_core::cell::Cell;

/// The features of one cell that the training set's ranges cover.
#[derive(Debug, Clone, PartialEq)]
pub struct CellTraits {
    /// The robot's name in its URDF.
    pub robot: String,
    /// The floor grid's size, x and y, m.
    pub extent_m: [f64; 2],
    /// The trajectory from its first to its last waypoint, s.
    pub cycle_s: f64,
    /// Areas where people are expected.
    pub areas: usize,
}

impl CellTraits {
    pub fn of(cell: &Cell, robot_name: &str) -> CellTraits {
        let times = &cell.waypoints.times_s;
        let cycle_s = match (times.first(), times.last()) {
            (Some(first), Some(last)) => last - first,
            _ => 0.0,
        };
        CellTraits {
            robot: robot_name.to_string(),
            extent_m: [cell.grid.nx as f64 * cell.grid.cell_m, cell.grid.ny as f64 * cell.grid.cell_m],
            cycle_s,
            areas: cell.file.areas.len(),
        }
    }
}

/// A closed range of a feature over the training cells.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Range {
    pub min: f64,
    pub max: f64,
}

impl Range {
    fn of(values: impl Iterator<Item = f64>) -> Range {
        values.fold(Range { min: f64::INFINITY, max: f64::NEG_INFINITY }, |r, v| Range {
            min: r.min.min(v),
            max: r.max.max(v),
        })
    }

    fn contains(&self, v: f64) -> bool {
        // A value printed and parsed back (the metadata is JSON) is the same f64.
        (self.min..=self.max).contains(&v)
    }

    /// How far `v` lies outside, as a fraction of the nearer end (0 inside).
    fn excess(&self, v: f64) -> f64 {
        if v > self.max {
            (v - self.max) / self.max.abs().max(f64::MIN_POSITIVE)
        } else if v < self.min {
            (self.min - v) / self.min.abs().max(f64::MIN_POSITIVE)
        } else {
            0.0
        }
    }
}

/// The ranges of the training cells' features.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainingSet {
    /// Robot names, sorted, each once.
    pub robots: Vec<String>,
    pub extent_x_m: Range,
    pub extent_y_m: Range,
    pub cycle_s: Range,
    pub areas: Range,
}

impl TrainingSet {
    /// The ranges of `cells` (at least one).
    pub fn of(cells: &[CellTraits]) -> TrainingSet {
        let mut robots: Vec<String> = cells.iter().map(|c| c.robot.clone()).collect();
        robots.sort();
        robots.dedup();
        TrainingSet {
            robots,
            extent_x_m: Range::of(cells.iter().map(|c| c.extent_m[0])),
            extent_y_m: Range::of(cells.iter().map(|c| c.extent_m[1])),
            cycle_s: Range::of(cells.iter().map(|c| c.cycle_s)),
            areas: Range::of(cells.iter().map(|c| c.areas as f64)),
        }
    }

    /// Each feature of `cell` outside the training ranges, in words, the farthest first.
    pub fn outside(&self, cell: &CellTraits) -> Vec<String> {
        let mut out: Vec<(f64, String)> = Vec::new();
        if !self.robots.contains(&cell.robot) {
            out.push((f64::INFINITY, format!("robot {} (trained on {})", cell.robot, self.robots.join(", "))));
        }
        let mut range = |what: &str, v: f64, r: &Range, unit: &str, digits: usize| {
            if !r.contains(v) {
                out.push((
                    r.excess(v),
                    format!(
                        "{what} {v:.digits$}{unit} (trained {:.digits$}–{:.digits$}{unit}, {:.0} % beyond)",
                        r.min,
                        r.max,
                        100.0 * r.excess(v)
                    ),
                ));
            }
        };
        range("grid x extent", cell.extent_m[0], &self.extent_x_m, " m", 2);
        range("grid y extent", cell.extent_m[1], &self.extent_y_m, " m", 2);
        range("cycle", cell.cycle_s, &self.cycle_s, " s", 1);
        range("areas", cell.areas as f64, &self.areas, "", 0);
        out.sort_by(|a, b| b.0.total_cmp(&a.0));
        out.into_iter().map(|(_, s)| s).collect()
    }

    /// One line on where `cell` lies against the training set.
    pub fn describe(&self, cell: &CellTraits) -> String {
        let outside = self.outside(cell);
        if outside.is_empty() {
            format!(
                "it lies inside the training cells' ranges (robot {}; grid {:.2} × {:.2} m in {:.2}–{:.2} × \
                 {:.2}–{:.2} m; cycle {:.1} s in {:.1}–{:.1} s; {} areas in {:.0}–{:.0})",
                cell.robot,
                cell.extent_m[0],
                cell.extent_m[1],
                self.extent_x_m.min,
                self.extent_x_m.max,
                self.extent_y_m.min,
                self.extent_y_m.max,
                cell.cycle_s,
                self.cycle_s.min,
                self.cycle_s.max,
                cell.areas,
                self.areas.min,
                self.areas.max
            )
        } else {
            format!("it lies outside the training cells' ranges in {}", outside.join("; "))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn traits(robot: &str, x: f64, y: f64, cycle: f64, areas: usize) -> CellTraits {
        CellTraits { robot: robot.into(), extent_m: [x, y], cycle_s: cycle, areas }
    }

    #[test]
    fn ranges_cover_the_training_cells_and_name_what_lies_outside() {
        let set = TrainingSet::of(&[traits("arm6", 3.0, 2.0, 6.0, 2), traits("arm7", 5.0, 4.0, 10.0, 3)]);
        assert_eq!(set.robots, ["arm6", "arm7"]);
        assert_eq!(set.extent_x_m, Range { min: 3.0, max: 5.0 });
        assert_eq!(set.areas, Range { min: 2.0, max: 3.0 });
        assert!(set.outside(&traits("arm6", 4.0, 3.0, 8.0, 2)).is_empty());
        assert!(set.describe(&traits("arm6", 4.0, 3.0, 8.0, 2)).starts_with("it lies inside"));
        // 6 m against a 5 m maximum is 20 % beyond; cycle 3 s against 6 s is 50 % short.
        let far = set.outside(&traits("ur5e", 6.0, 3.0, 3.0, 2));
        assert_eq!(far.len(), 3, "{far:?}");
        assert_eq!(far[0], "robot ur5e (trained on arm6, arm7)");
        assert_eq!(far[1], "cycle 3.0 s (trained 6.0–10.0 s, 50 % beyond)");
        assert_eq!(far[2], "grid x extent 6.00 m (trained 3.00–5.00 m, 20 % beyond)");
    }

    #[test]
    fn the_set_survives_the_metadata_json() {
        let set = TrainingSet::of(&[traits("arm6", 3.35, 3.95, 6.123_456_789, 2)]);
        let back: TrainingSet = serde_json::from_str(&serde_json::to_string(&set).unwrap()).unwrap();
        assert_eq!(back, set);
        assert!(back.outside(&traits("arm6", 3.35, 3.95, 6.123_456_789, 2)).is_empty());
    }
}
