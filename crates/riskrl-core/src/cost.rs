//! What a set of measures costs the user, in one place: the cycle time the speed
//! limits add, the accessible floor the barriers take, the number of measures to buy
//! and install, and the volume × time over which the robot is slowed. Every proposer
//! ranks by it, polish lowers it, `verify` reports it for the engineer's own file.
//!
//! The total is a weighted sum of the four parts, each in the unit the report prints
//! it in (docs/risk-model.md, "What a proposal costs"). The default weights make 1 %
//! of the floor not covered by components worth 1 % of cycle time, a measure worth 1 % of cycle time, and
//! the zones' volume × time only a tie-breaker between zones of equal effect.

use serde::Serialize;

use crate::cell::CostWeights;
use crate::risk::Assessment;
use crate::scene::Scene;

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
        use crate::cell::CostOverrides;
        let parse = |text: &str| CostOverrides::parse(text);
        let w = CostWeights::default().overridden(&parse("floor=2, measure=0").unwrap()).unwrap();
        assert_eq!((w.floor, w.measure, w.cycle_time, w.zone_volume_time), (2.0, 0.0, 1.0, 1e-4));
        assert!(parse("speed=1").unwrap_err().contains("unknown cost weight"));
        assert!(parse("floor=x").unwrap_err().contains("not a number"));
        assert!(parse("floor").unwrap_err().contains("KEY=VALUE"));
        assert!(parse("floor=1,floor=2").unwrap_err().contains("given twice"));
        assert!(parse("floor=1e308").unwrap_err().contains("lies in"));
        assert!(parse("floor=-1").unwrap_err().contains("lies in"));
        assert!(parse("floor=NaN").unwrap_err().contains("lies in"));
        assert!(parse(" , ").unwrap_err().contains("at least one"));
        // Each weight is in range; together with the cell's they may still all be zero.
        let zero = parse("cycle_time=0,floor=0,measure=0,zone_volume_time=0").unwrap();
        assert_eq!(CostWeights::default().overridden(&zero).unwrap_err().1, "at least one cost weight must be above 0");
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
