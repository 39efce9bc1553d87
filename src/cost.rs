//! What a set of measures costs the user, in one place: the cycle time the speed
//! limits add, the accessible floor the barriers take, the number of measures to buy
//! and install, and the volume × time over which the robot is slowed. Every proposer
//! ranks by it, polish lowers it, `verify` reports it for the engineer's own file.
//!
//! The total is a weighted sum of the four parts, each in the unit the report prints
//! it in (docs/risk-model.md, "What a proposal costs"). The default weights make 1 %
//! of the floor not covered by components worth 1 % of cycle time, a measure worth 1 % of cycle time, and
//! the zones' volume × time only a tie-breaker between zones of equal effect.

use serde::{Deserialize, Serialize};

use crate::risk::Assessment;
use crate::scene::Scene;

/// Weights of the cost's parts (cell file `cost:`; `--cost` on the command line).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CostWeights {
    /// Per unit of relative cycle-time increase (1 = +100 %).
    #[serde(default = "d_one")]
    pub cycle_time: f64,
    /// Per unit of the share of the floor not covered by components lost (1 = all of it).
    #[serde(default = "d_one")]
    pub floor: f64,
    /// Per measure.
    #[serde(default = "d_measure")]
    pub measure: f64,
    /// Per m³·s of TCP zone volume × active time.
    #[serde(default = "d_volume_time")]
    pub zone_volume_time: f64,
}

fn d_one() -> f64 {
    1.0
}
fn d_measure() -> f64 {
    0.01
}
fn d_volume_time() -> f64 {
    1e-4
}

impl Default for CostWeights {
    fn default() -> Self {
        CostWeights { cycle_time: d_one(), floor: d_one(), measure: d_measure(), zone_volume_time: d_volume_time() }
    }
}

/// The largest weight accepted: a million times the cycle time's default already
/// makes the other parts vanish; more is a typo.
pub const MAX_WEIGHT: f64 = 1e6;

impl CostWeights {
    /// The weights with their cell-file keys, in the order they are written.
    pub fn named(&self) -> [(&'static str, f64); 4] {
        [
            ("cycle_time", self.cycle_time),
            ("floor", self.floor),
            ("measure", self.measure),
            ("zone_volume_time", self.zone_volume_time),
        ]
    }

    /// The first weight that is not a finite number in [0, MAX_WEIGHT], with why; all
    /// zero is refused too (every file would cost the same).
    pub fn invalid(&self) -> Option<(&'static str, String)> {
        for (key, w) in self.named() {
            if !(0.0..=MAX_WEIGHT).contains(&w) {
                return Some((key, format!("a cost weight lies in [0, {MAX_WEIGHT}], got {}", crate::text::number(w))));
            }
        }
        if self.named().iter().all(|(_, w)| *w == 0.0) {
            return Some(("cycle_time", "at least one cost weight must be above 0".into()));
        }
        None
    }

    /// These weights with `key=value` pairs (comma-separated, the cell-file keys) set.
    ///
    /// # Errors
    /// An unknown key, a value that is not a number, or weights `invalid` refuses.
    pub fn with_overrides(mut self, text: &str) -> Result<CostWeights, String> {
        let mut seen: Vec<&str> = Vec::new();
        for pair in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let (key, value) =
                pair.split_once('=').ok_or_else(|| format!("`{pair}` is not KEY=VALUE (e.g. cycle_time=1,floor=2)"))?;
            let value: f64 =
                value.trim().parse().map_err(|_| format!("`{}` in `{pair}` is not a number", value.trim()))?;
            let slot = match key.trim() {
                "cycle_time" => &mut self.cycle_time,
                "floor" => &mut self.floor,
                "measure" => &mut self.measure,
                "zone_volume_time" => &mut self.zone_volume_time,
                other => {
                    return Err(format!(
                        "unknown cost weight `{other}`; the weights are cycle_time, floor, measure, zone_volume_time"
                    ));
                }
            };
            // A key given twice would silently take the last value.
            if seen.contains(&key.trim()) {
                return Err(format!("`{}` is given twice; give each weight once", key.trim()));
            }
            seen.push(key.trim());
            *slot = value;
        }
        match self.invalid() {
            Some((key, why)) => Err(format!("{key}: {why}")),
            None => Ok(self),
        }
    }
}

/// What a set of measures costs, part by part, and the weighted total.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Cost {
    /// Relative increase of the cycle time (0.25 = +25 %).
    pub cycle_time_increase: f64,
    /// Share of the floor not covered by components that is no longer accessible, mean
    /// over frames (0.05 = 5 %).
    pub floor_lost: f64,
    pub measures: usize,
    /// Σ over TCP zones of volume × active time, m³·s.
    pub zone_volume_time_m3s: f64,
    /// The weighted sum.
    pub total: f64,
}

impl Cost {
    pub fn new(
        weights: &CostWeights,
        cycle_time_increase: f64,
        floor_lost: f64,
        measures: usize,
        zone_volume_time_m3s: f64,
    ) -> Cost {
        let total = weights.cycle_time * cycle_time_increase
            + weights.floor * floor_lost
            + weights.measure * measures as f64
            + weights.zone_volume_time * zone_volume_time_m3s;
        Cost { cycle_time_increase, floor_lost, measures, zone_volume_time_m3s, total }
    }

    /// The cost of `measures` (their count) whose assessment is `after`, against the
    /// cell without measures `before`, both on `scene`.
    pub fn of(
        weights: &CostWeights,
        scene: &Scene,
        before: &Assessment,
        after: &Assessment,
        measures: usize,
        zone_volume_time_m3s: f64,
    ) -> Cost {
        let increase = after.program.increase();
        let lost = (haa_fraction(scene, before) - haa_fraction(scene, after)).max(0.0);
        Cost::new(weights, increase, lost, measures, zone_volume_time_m3s)
    }

    /// The same parts under other weights.
    pub fn reweighted(&self, weights: &CostWeights) -> Cost {
        Cost::new(weights, self.cycle_time_increase, self.floor_lost, self.measures, self.zone_volume_time_m3s)
    }

    /// No part is higher than `other`'s and one is lower: cheaper whatever the weights.
    pub fn dominates(&self, other: &Cost) -> bool {
        let le = self.cycle_time_increase <= other.cycle_time_increase + COST_EPSILON
            && self.floor_lost <= other.floor_lost + COST_EPSILON
            && self.measures <= other.measures
            && self.zone_volume_time_m3s <= other.zone_volume_time_m3s + COST_EPSILON;
        le && self.total < other.total - COST_EPSILON
    }

    /// One line: the total and its parts, as the reports print it.
    pub fn describe(&self) -> String {
        format!(
            "cost {}: cycle time {} %, floor lost {} % of the floor not covered by components, {}, zones {} m³·s",
            crate::text::fixed(self.total, 3),
            crate::text::signed(self.cycle_time_increase * 100.0, 1),
            crate::text::fixed(self.floor_lost * 100.0, 1),
            crate::text::count(self.measures, "measure", "measures"),
            crate::text::fixed(self.zone_volume_time_m3s, 2),
        )
    }
}

/// Costs closer than this are equal: float noise must not make a move "cheaper".
pub const COST_EPSILON: f64 = 1e-9;

/// Mean over frames of the accessible share of the floor not covered by components.
pub fn haa_fraction(scene: &Scene, a: &Assessment) -> f64 {
    let free = scene.wc.len() - scene.wc.count();
    if free == 0 || a.haa.is_empty() {
        return 0.0;
    }
    a.haa.iter().map(|h| h.count() as f64 / free as f64).sum::<f64>() / a.haa.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_total_is_the_documented_weighted_sum() {
        // +100 % cycle time, 5 % floor, 2 measures, 10 m³·s with the defaults:
        // 1 × 1.0 + 1 × 0.05 + 0.01 × 2 + 1e-4 × 10 = 1.071.
        let c = Cost::new(&CostWeights::default(), 1.0, 0.05, 2, 10.0);
        assert!((c.total - 1.071).abs() < 1e-12, "{}", c.total);
    }

    #[test]
    fn overrides_set_named_weights_and_refuse_the_rest() {
        let w = CostWeights::default().with_overrides("floor=2, measure=0").unwrap();
        assert_eq!((w.floor, w.measure, w.cycle_time), (2.0, 0.0, 1.0));
        assert!(CostWeights::default().with_overrides("speed=1").unwrap_err().contains("unknown cost weight"));
        assert!(CostWeights::default().with_overrides("floor=x").unwrap_err().contains("not a number"));
        assert!(CostWeights::default().with_overrides("floor").unwrap_err().contains("KEY=VALUE"));
        assert!(CostWeights::default().with_overrides("floor=1,floor=2").unwrap_err().contains("given twice"));
        assert!(CostWeights::default().with_overrides("floor=1e308").unwrap_err().contains("lies in"));
        assert!(CostWeights::default().with_overrides("floor=-1").unwrap_err().contains("lies in"));
        assert!(CostWeights::default().with_overrides("floor=NaN").unwrap_err().contains("lies in"));
        let zero = "cycle_time=0,floor=0,measure=0,zone_volume_time=0";
        assert!(CostWeights::default().with_overrides(zero).unwrap_err().contains("above 0"));
    }

    #[test]
    fn domination_needs_every_part_no_higher() {
        let w = CostWeights::default();
        let a = Cost::new(&w, 0.3, 0.0, 2, 5.0);
        assert!(a.dominates(&Cost::new(&w, 0.6, 0.08, 2, 20.0)));
        // Cheaper in total, but the other has the shorter cycle: not dominating.
        let b = Cost::new(&w, 0.25, 0.1, 2, 5.0);
        assert!(a.total < b.total && !a.dominates(&b));
        assert!(!a.dominates(&a));
    }
}
