//! A proposer's candidate, what it costs and how candidates are ranked: every
//! proposer (the policy's rollouts, the search, polish) ranks with the same order, so
//! that "better" means the same thing to each of them and to the user.
//!
//! The order: a success (every risk acceptable and every check passed at the
//! resolution it was judged at) before a failure; among successes the cheaper by the
//! user's cost (`riskrl_core::cost`); among failures the smaller shortfall, then the higher
//! episode return, which is what leads a search towards success.

use std::cmp::Ordering;

use crate::env::{Action, Env, Episode};
use riskrl_core::cell::Cell;
use riskrl_core::cost::{COST_EPSILON, Cost};
use riskrl_core::measures::Measure;

/// One complete episode, or a set of measures changed by polish: what it builds and
/// how good it is at the resolution it was judged at.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    /// The actions that built it (empty for a set polish changed).
    pub actions: Vec<Action>,
    /// The measures, in world coordinates.
    pub measures: Vec<Measure>,
    /// Episode return (sum of rewards, success bonus and penalties included).
    pub episode_return: f64,
    /// Every risk acceptable and every check passed.
    pub success: bool,
    /// How far from success: hazards above the acceptable level plus failed checks.
    pub shortfall: usize,
    /// What the measures cost.
    pub cost: Cost,
}

impl Candidate {
    /// The candidate an episode in `env` ended with.
    pub fn of_episode(episode: Episode, env: &Env) -> Candidate {
        let cell = &env.spec().cell;
        let measures = env.measures().to_vec();
        Candidate {
            cost: env.spec().cost_of(env.applied(), measures.len()),
            shortfall: shortfall(env.applied(), cell),
            actions: episode.actions,
            measures,
            episode_return: episode.episode_return,
            success: episode.success,
        }
    }

    /// The order of the module comment: `Ordering::Less` when `self` is better.
    pub fn compare(&self, other: &Candidate) -> Ordering {
        other.success.cmp(&self.success).then_with(|| {
            if self.success {
                cheaper_first(&self.cost, &other.cost).then(other.episode_return.total_cmp(&self.episode_return))
            } else {
                self.shortfall.cmp(&other.shortfall).then(other.episode_return.total_cmp(&self.episode_return))
            }
        })
    }

    pub fn better_than(&self, other: &Candidate) -> bool {
        self.compare(other) == Ordering::Less
    }
}

/// Cheaper first; totals within `COST_EPSILON` are equal (float noise must not order).
pub fn cheaper_first(a: &Cost, b: &Cost) -> Ordering {
    if (a.total - b.total).abs() <= COST_EPSILON { Ordering::Equal } else { a.total.total_cmp(&b.total) }
}

/// Hazards above the acceptable level plus failed checks (and mandatory access cut off).
pub fn shortfall(applied: &riskrl_core::measures::Applied, cell: &Cell) -> usize {
    let acceptable = cell.file.risk.acceptable;
    let unacceptable = applied.assessment.hazards.iter().filter(|h| h.worst.level > acceptable).count();
    let failed = applied.checks(cell.file.measures.tcp_zone.min_speed_ratio).iter().filter(|c| !c.passed).count();
    unacceptable + failed + usize::from(!applied.assessment.mhaa_blocked.is_empty())
}

/// Sorts best first by [`Candidate::compare`] (stable: on a tie the earlier stays
/// ahead) and keeps one candidate per set of measures, the better one.
pub fn rank(mut candidates: Vec<Candidate>) -> Vec<Candidate> {
    candidates.sort_by(Candidate::compare);
    let mut ranked: Vec<Candidate> = Vec::with_capacity(candidates.len());
    for c in candidates {
        if !ranked.iter().any(|r| r.measures == c.measures) {
            ranked.push(c);
        }
    }
    ranked
}

#[cfg(test)]
mod tests {
    use super::*;
    use riskrl_core::cell::CostWeights;
    use riskrl_core::measures::PhysicalBarrier;

    fn candidate(fence_x: f64, episode_return: f64, success: bool, cycle_time_increase: f64) -> Candidate {
        let fence = PhysicalBarrier { points: vec![[fence_x, 0.0], [fence_x, 1.0]] };
        Candidate {
            actions: Vec::new(),
            measures: vec![Measure::PhysicalBarrier(fence)],
            episode_return,
            success,
            shortfall: usize::from(!success),
            cost: Cost::new(&CostWeights::default(), cycle_time_increase, 0.0, 1, 0.0),
        }
    }

    fn order(ranked: &[Candidate]) -> Vec<f64> {
        ranked
            .iter()
            .map(|c| {
                let Measure::PhysicalBarrier(b) = &c.measures[0] else { unreachable!() };
                b.points[0][0]
            })
            .collect()
    }

    #[test]
    fn successes_rank_by_cost_failures_by_return_and_the_same_measures_count_once() {
        let ranked = rank(vec![
            candidate(0.0, 2.0, false, 0.0),
            candidate(1.0, 0.9, true, 0.5),
            candidate(2.0, 0.1, true, 0.2),
            candidate(1.0, 0.4, true, 0.5),
            candidate(3.0, 0.5, true, 0.2),
            candidate(4.0, 3.0, false, 0.0),
        ]);
        // The cheapest successes first (a tie of cost goes to the higher return), the
        // second fence at 1.0 (the poorer episode) dropped, failures last by return.
        assert_eq!(order(&ranked), [3.0, 2.0, 1.0, 4.0, 0.0]);
        assert_eq!(ranked[2].episode_return, 0.9);
    }
}
