//! The polish runs of one proposal: their starts (the proposer's answer, grown until
//! it holds, and the whole-grid zone), the runs themselves on a shared clock, the walk
//! back to the last set the refined check holds, and the cost frontier.

use super::*;

/// The whole-grid zone, costed, and whether it can start polish.
pub(super) struct WholeGrid {
    pub(super) measures: Vec<Measure>,
    /// Accepted at the cell's own resolution and at twice its frames.
    pub(super) start: Option<Cost>,
    pub(super) baseline: Baseline,
}

/// A starting point of polish: accepted at the cell's own resolution and at twice
/// its frames.
#[derive(Clone)]
pub(super) struct Start {
    pub(super) origin: &'static str,
    pub(super) measures: Vec<Measure>,
    pub(super) cost: Cost,
}

/// What the polish runs share: the cell, its judges and the clock.
pub(super) struct PolishSession<'a> {
    pub(super) assessed: &'a AssessedCell,
    pub(super) refiner: &'a Refiner,
    pub(super) judge: CellJudge<'a>,
    pub(super) policy_judge: PolicyJudge<'a>,
    pub(super) bounds: Bounds,
    pub(super) deadline: Instant,
    /// Most sets a polish run judges at each resolution.
    pub(super) polish_moves: usize,
    /// Sets judged at the cell's own resolution outside polish (starts, walk-backs).
    pub(super) verified: usize,
    pub(super) runs: Vec<PolishRun>,
}

/// The alternatives' weights: each favours one part of the cost tenfold.
pub(super) fn favouring(weights: &CostWeights, favours: &str) -> CostWeights {
    let mut w = *weights;
    match favours {
        "most floor" => w.floor *= 10.0,
        "least cycle time" => w.cycle_time *= 10.0,
        "fewest measures" => w.measure = (w.measure * 10.0).max(0.1),
        _ => {}
    }
    w
}

/// What each alternative favours, after the proposal (the user's weights).
pub(super) const FAVOURS: [&str; MAX_ALTERNATIVES] =
    ["least cost", "most floor", "least cycle time", "fewest measures"];

impl PolishSession<'_> {
    pub(super) fn whole_grid_zone(&mut self) -> WholeGrid {
        let measures = whole_grid_zone(&self.assessed.cell);
        self.verified += 1;
        let (_, report) = self.assessed.verify(&measures);
        let cost = report.cost.unwrap_or_else(|| Cost::new(&self.assessed.cell.file.cost, 0.0, 0.0, 0, 0.0));
        let start = if report.summary.accepted { polish::Judge::judge(&mut self.judge, &measures) } else { None };
        WholeGrid {
            measures,
            start,
            baseline: Baseline { name: "whole_grid_zone", file: None, accepted: report.summary.accepted, cost },
        }
    }

    /// The proposer's raw answer, the whole-grid zone and `also_from` when accepted,
    /// cheapest first. The raw answer is the cheaper of the policy's `deterministic` rollout and
    /// the best of `ranked`, each as the cell's own resolution accepts it. Candidates
    /// that failed at the policy resolution are tried too, the deterministic one
    /// first: the cell's own frames bound each interval more tightly than the
    /// policy's few, so a set near the least that holds (what an imitating policy
    /// proposes) often fails there and is accepted here.
    pub(super) fn starts(
        &mut self,
        deterministic: Option<&Candidate>,
        ranked: &[(Candidate, Option<bool>)],
        whole: &WholeGrid,
        also_from: Option<&[Measure]>,
    ) -> (Vec<Start>, RawProposal) {
        let mut out = Vec::new();
        let best = deterministic.or(ranked.first().map(|(c, _)| c)).map_or(0, |c| c.measures.len());
        let mut raw = RawProposal { accepted: false, cost: None, measures: best, growth: 0.0 };
        let mut tried: Vec<Vec<Measure>> = Vec::new();
        let mut found: Option<(Vec<Measure>, Cost)> = None;
        let mut raw_growth = 0.0;
        let first = deterministic.map(|c| (c, None));
        for (k, (c, verdict)) in
            first.into_iter().chain(ranked.iter().take(STARTS_TRIED).map(|(c, v)| (c, *v))).enumerate()
        {
            if verdict == Some(false) || Instant::now() >= self.deadline {
                continue;
            }
            let measures = file_form(&c.measures, &self.assessed.cell);
            if tried.contains(&measures) {
                continue;
            }
            self.verified += 1;
            let mut cost = polish::Judge::judge(&mut self.judge, &measures);
            tried.push(measures.clone());
            let mut measures = measures;
            // The deterministic answer, refused, is grown until it holds: its zones
            // first, then its barriers with them.
            let barriers = measures.iter().any(|m| !matches!(m, Measure::TcpZone(_)));
            if k == 0 && deterministic.is_some() && cost.is_none() {
                'growing: for growth in GROWTH {
                    let zones = polish::grown(&measures, growth, &self.bounds);
                    let both = barriers.then(|| polish::barriers_grown(&zones, growth, &self.bounds));
                    for bigger in std::iter::once(zones).chain(both) {
                        if Instant::now() >= self.deadline {
                            break 'growing;
                        }
                        // In file form, as every set judged: what is accepted is what is written.
                        let bigger = polish::Judge::normalize(&self.judge, bigger);
                        self.verified += 1;
                        if let Some(c) = polish::Judge::judge(&mut self.judge, &bigger) {
                            (measures, cost) = (bigger, Some(c));
                            raw_growth = growth;
                            break 'growing;
                        }
                    }
                }
            }
            if let Some(cost) = cost {
                if found.as_ref().is_none_or(|(_, f)| cheaper_first(&cost, f).is_lt()) {
                    found = Some((measures, cost));
                }
                // The deterministic answer and the best of the rest: no more.
                if k > 0 || deterministic.is_none() {
                    break;
                }
            }
        }
        if let Some((measures, cost)) = found {
            raw = RawProposal { accepted: true, cost: Some(cost), measures: measures.len(), growth: raw_growth };
            out.push(Start { origin: "proposer", measures, cost });
        }
        if let Some(cost) = whole.start
            && !out.iter().any(|s| s.measures == whole.measures)
        {
            out.push(Start { origin: "whole_grid_zone", measures: whole.measures.clone(), cost });
        }
        if let Some(measures) = also_from.map(|m| file_form(m, &self.assessed.cell))
            && !out.iter().any(|s| s.measures == measures)
        {
            self.verified += 1;
            if let Some(cost) = polish::Judge::judge(&mut self.judge, &measures) {
                out.push(Start { origin: "reference", measures, cost });
            }
        }
        out.sort_by(|a, b| cheaper_first(&a.cost, &b.cost));
        (out, raw)
    }

    /// Polishes every start, then the best for each alternative's weights; returns
    /// the accepted results that pass the refined check, cheapest (by the user's
    /// weights) first, for the caller's frontier of at most `wanted`.
    pub(super) fn polish_all(&mut self, starts: &[Start], wanted: usize) -> Vec<Alternative> {
        let weights = self.assessed.cell.file.cost;
        let mut results: Vec<Alternative> = Vec::new();
        let runs = starts.len() + wanted - 1;
        for (k, start) in starts.iter().enumerate() {
            let share = self.share(runs - k);
            if let Some((measures, cost, refined)) = self.polish_one(start, &weights, start.origin, share) {
                results.push(Alternative { favours: FAVOURS[0], start: start.origin, measures, cost, refined });
            }
        }
        results.sort_by(|a, b| cheaper_first(&a.cost, &b.cost));
        if let Some(best) = results.first().cloned() {
            for (k, favours) in FAVOURS.iter().enumerate().take(wanted).skip(1) {
                let share = self.share(wanted - k);
                let from = Start { origin: favours, measures: best.measures.clone(), cost: best.cost };
                let w = favouring(&weights, favours);
                if let Some((measures, cost, refined)) = self.polish_one(&from, &w, favours, share) {
                    results.push(Alternative {
                        favours,
                        start: favours,
                        measures,
                        cost: cost.reweighted(&weights),
                        refined,
                    });
                }
            }
        }
        results.sort_by(|a, b| cheaper_first(&a.cost, &b.cost));
        results
    }

    /// An equal share of the time left among `runs` runs.
    pub(super) fn share(&self, runs: usize) -> Duration {
        self.deadline.saturating_duration_since(Instant::now()) / runs.max(1) as u32
    }

    /// One start polished under `weights` within `share`: at the policy resolution,
    /// then at the cell's own, then walked back to the last set the refined check
    /// accepts. `None` when not even the start passes the refined check.
    pub(super) fn polish_one(
        &mut self,
        start: &Start,
        weights: &CostWeights,
        label: &'static str,
        share: Duration,
    ) -> Option<(Vec<Measure>, Cost, RefinedCheck)> {
        let began = Instant::now();
        let end = (began + share).min(self.deadline);
        let mut walked_back = 0;
        // At the policy resolution, when the start is accepted there.
        self.policy_judge.weights = *weights;
        let coarse_cost = polish::Judge::judge(&mut self.policy_judge, &start.measures);
        let mut chain = vec![(start.measures.clone(), start.cost.reweighted(weights))];
        let mut policy_stats = None;
        if let Some(cost) = coarse_cost {
            let p = polish(
                start.measures.clone(),
                cost,
                &mut self.policy_judge,
                &self.bounds,
                began + share / 2,
                self.polish_moves,
            );
            policy_stats = Some(p.stats);
            // The last of its sets that the cell's own resolution accepts.
            self.judge.weights = *weights;
            let judge = &mut self.judge;
            let mut verified = 0;
            let found = last_accepted(p.history.len(), &mut |i| {
                verified += 1;
                polish::Judge::judge(judge, &p.history[i].0).is_some()
            });
            self.verified += verified;
            if found > 0 {
                walked_back += p.history.len() - 1 - found;
                let measures = p.history[found].0.clone();
                self.verified += 1;
                if let Some(cost) = polish::Judge::judge(&mut self.judge, &measures) {
                    chain.push((measures, cost));
                }
            } else {
                walked_back += p.history.len() - 1;
            }
        }
        self.judge.weights = *weights;
        let (from, cost) = chain.last().cloned().expect("the start is in the chain");
        let p = polish(from, cost, &mut self.judge, &self.bounds, end, self.polish_moves);
        chain.extend(p.history.into_iter().skip(1));
        self.judge.weights = self.assessed.cell.file.cost;
        // The refined check, from the cheapest back.
        let refiner = self.refiner;
        let assessed = self.assessed;
        let mut checks: Vec<(usize, RefinedCheck)> = Vec::new();
        let found = last_refined(chain.len(), &mut |i| {
            let (_, report) = assessed.verify(&chain[i].0);
            let check = refiner.check(&chain[i].0, &report);
            let holds = check.holds;
            checks.push((i, check));
            holds
        });
        let result_cost = found.map(|i| chain[i].1.reweighted(&self.assessed.cell.file.cost).total);
        self.runs.push(PolishRun {
            start: label,
            policy_resolution: policy_stats,
            cell_resolution: p.stats,
            result_cost,
            walked_back: walked_back + found.map_or(chain.len(), |i| chain.len() - 1 - i),
            refined_holds: found.is_some(),
        });
        let i = found?;
        let check = checks.into_iter().find(|(j, _)| *j == i).map(|(_, c)| c)?;
        Some((chain[i].0.clone(), chain[i].1.reweighted(&self.assessed.cell.file.cost), check))
    }
}

/// The index of the last of `len` sets in a chain that `ok` accepts, when the first
/// is known to be accepted: the last if it is, else found by bisection (polish
/// tightens the set step by step, so the sets after a refusal are mostly refused too).
pub(super) fn last_accepted(len: usize, ok: &mut dyn FnMut(usize) -> bool) -> usize {
    let last = len - 1;
    if last == 0 || ok(last) {
        return last;
    }
    let (mut lo, mut hi) = (0, last);
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        if ok(mid) { lo = mid } else { hi = mid }
    }
    lo
}

/// The last of `len` sets in a chain that `ok` accepts, `None` when not even the
/// first is. Each check is a refined check (several assessments at finer sampling),
/// so the search steps back from the end by 1, 2, 4, … sets (a refusal mostly comes
/// from polish's last, tightest moves), then bisects between the first set that holds
/// and the refused one after it: a long chain is not walked back further than its
/// refusals go, at a handful more checks.
pub(super) fn last_refined(len: usize, ok: &mut dyn FnMut(usize) -> bool) -> Option<usize> {
    let (mut i, mut step) = (len - 1, 1);
    let mut refused = None;
    loop {
        if ok(i) {
            break;
        }
        if i == 0 {
            return None;
        }
        refused = Some(i);
        i = i.saturating_sub(step);
        step *= 2;
    }
    let (mut lo, mut hi) = (i, refused.unwrap_or(i));
    while hi > lo + 1 {
        let mid = (lo + hi) / 2;
        if ok(mid) { lo = mid } else { hi = mid }
    }
    Some(lo)
}

/// The results no other result dominates (no part higher, one lower), one per set of
/// measures, cheapest first, at most `wanted`.
pub(super) fn frontier(mut results: Vec<Alternative>, wanted: usize) -> Vec<Alternative> {
    results.sort_by(|a, b| cheaper_first(&a.cost, &b.cost));
    let mut out: Vec<Alternative> = Vec::new();
    for r in &results {
        let dominated = results.iter().any(|o| o.cost.dominates(&r.cost));
        if !dominated && !out.iter().any(|o| o.measures == r.measures) {
            out.push(r.clone());
        }
    }
    out.truncate(wanted);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_last_accepted_set_is_found_by_bisection_and_the_last_refined_by_stepping_back_then_bisection() {
        // Sets 0..=6 accepted, 7..=19 refused.
        let mut asked = Vec::new();
        let found = last_accepted(20, &mut |i| {
            asked.push(i);
            i <= 6
        });
        assert_eq!(found, 6);
        assert!(asked.len() <= 6, "{asked:?}");
        let mut asked = Vec::new();
        let found = last_refined(20, &mut |i| {
            asked.push(i);
            i <= 6
        });
        // 19, 18, 16, 12, 4: the first that holds; then between 4 and 12: 8, 6, 7.
        assert_eq!((found, asked), (Some(6), vec![19, 18, 16, 12, 4, 8, 6, 7]));
        // A long chain whose early sets hold: stepping back alone would land on the start.
        let found = last_refined(69, &mut |i| i <= 3);
        assert_eq!(found, Some(3));
        assert_eq!(last_refined(5, &mut |_| false), None, "not even the start holds");
        assert_eq!(last_refined(1, &mut |_| true), Some(0));
    }

    fn alternative(favours: &'static str, ct: f64, floor: f64, measures: usize) -> Alternative {
        let zone = TcpZone { min_m: [0.0, 0.0, ct], max_m: [1.0, 1.0, 2.0], active_s: None, speed_limit_mps: None };
        Alternative {
            favours,
            start: "proposer",
            measures: vec![Measure::TcpZone(zone)],
            cost: Cost::new(&CostWeights::default(), ct, floor, measures, 0.0),
            refined: RefinedCheck { holds: true, verdicts: Vec::new() },
        }
    }

    #[test]
    fn the_frontier_keeps_the_undominated_cheapest_first() {
        let kept = frontier(
            vec![
                alternative("most floor", 0.9, 0.0, 1),
                alternative("least cost", 0.3, 0.05, 2),
                alternative("fewest measures", 0.6, 0.06, 2),
                alternative("least cycle time", 0.2, 0.3, 3),
            ],
            4,
        );
        let names: Vec<&str> = kept.iter().map(|a| a.favours).collect();
        // (0.6, 0.06, 2) is dominated by (0.3, 0.05, 2); the rest trade one part for another.
        assert_eq!(names, ["least cost", "least cycle time", "most floor"]);
        assert_eq!(frontier(kept, 1).len(), 1);
    }
}
