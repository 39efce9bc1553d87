//! What an assessment needs of the floor, cached between assessments: the accessible
//! area, the disc counts of each area, and the speed bounds found per frame.

use rayon::prelude::*;

use super::conditions::Conditions;
use super::model::RiskModel;
use super::outcome::FrameResult;
use crate::access::{AccessScratch, accessible_area};
use crate::grids::BitGrid;
use crate::scene::Scene;

/// For every cell of the grid padded by the largest reach, how many cells of a mask
/// (HAA ∩ area) lie within each reach disc: discs as sums of row spans over row prefix
/// sums (integral images), so no point ever loops over its disc.
///
/// Effective detection barriers stop reach: the floor is split into the regions they
/// separate, and a point only counts mask cells of its own region. Where a barrier
/// leaves a way round, the regions stay one and reach round its end is counted by
/// straight-line distance (an over-estimate of PO: conservative).
pub(super) struct DiscCounts {
    /// Region of each grid cell (`u16::MAX` on a barrier cell); empty without barriers.
    pub(super) region_of: Vec<u16>,
    /// Counts of region k, disc d, padded cell i at `(k * discs + d) * padded_cells + i`
    /// (one flat table: a point's lookup is one load); the last region counts the
    /// whole mask (points on a barrier cell or outside the grid).
    pub(super) counts: Vec<u32>,
    pub(super) discs: usize,
    pub(super) padded_cells: usize,
    /// Index of the last region, the whole mask.
    pub(super) whole: usize,
}

impl DiscCounts {
    pub(super) fn new(
        grid: &crate::cell::Grid,
        model: &RiskModel,
        haa: &BitGrid,
        area: &BitGrid,
        obstacles: &BitGrid,
    ) -> DiscCounts {
        let (nx, ny) = (grid.nx, grid.ny);
        let region_of = if obstacles.count() == 0 { Vec::new() } else { label_regions(obstacles) };
        let regions = region_of.iter().filter(|&&r| r != u16::MAX).map(|&r| r as usize + 1).max().unwrap_or(0);
        let padded_cells = (nx + 2 * model.pad) * (ny + 2 * model.pad);
        let mut counts = vec![0u32; (regions + 1) * model.discs.len() * padded_cells];
        for (k, block) in counts.chunks_mut(model.discs.len() * padded_cells).enumerate() {
            // k == regions: the whole mask.
            let in_mask = |ix: usize, iy: usize| {
                haa.get(ix, iy) && area.get(ix, iy) && (k == regions || region_of[iy * nx + ix] as usize == k)
            };
            disc_counts(model, nx, ny, &in_mask, block);
        }
        DiscCounts { region_of, counts, discs: model.discs.len(), padded_cells, whole: regions }
    }

    /// The counts for `haa`, from these counts for `old_haa` (same area, no reach
    /// obstacles on either side): each cell that entered or left the mask adds or
    /// removes its disc. Cheaper than recounting when a measure changes few cells.
    pub(super) fn updated(
        &self,
        grid: &crate::cell::Grid,
        model: &RiskModel,
        area: &BitGrid,
        old_haa: &BitGrid,
        haa: &BitGrid,
    ) -> DiscCounts {
        let whole = self.whole * self.discs * self.padded_cells;
        let mut per_disc = self.counts[whole..].to_vec();
        let (nx, pad) = (grid.nx, model.pad);
        let px_n = nx + 2 * pad;
        let query = &model.points.query_cells;
        for iy in 0..grid.ny {
            for ix in 0..nx {
                let (was, is) = (old_haa.get(ix, iy) && area.get(ix, iy), haa.get(ix, iy) && area.get(ix, iy));
                if was == is {
                    continue;
                }
                // The query cells whose discs hold this cell: those within the disc
                // around it (discs are symmetric), found row by row in the sorted list.
                for (d, disc) in model.discs.iter().enumerate() {
                    let r = disc.radius;
                    let counts = &mut per_disc[d * self.padded_cells..(d + 1) * self.padded_cells];
                    for (k, &w) in disc.half_widths.iter().enumerate() {
                        // Padded coordinates keep every index of the disc in range.
                        let y = iy + pad + k - r;
                        let (lo, hi) = ((y * px_n + ix + pad - w) as u32, (y * px_n + ix + pad + w) as u32);
                        let start = query.partition_point(|&q| q < lo);
                        for &q in query[start..].iter().take_while(|&&q| q <= hi) {
                            let c = &mut counts[q as usize];
                            if is { *c += 1 } else { *c -= 1 }
                        }
                    }
                }
            }
        }
        DiscCounts {
            region_of: Vec::new(),
            counts: per_disc,
            discs: self.discs,
            padded_cells: self.padded_cells,
            whole: 0,
        }
    }

    /// Mask cells within disc `d` of padded cell `padded_index`, seen from grid cell
    /// `cell` (`None` outside the grid).
    pub(super) fn count(&self, d: usize, padded_index: usize, cell: Option<usize>) -> u32 {
        let whole = self.whole;
        let k = match (self.region_of.is_empty(), cell) {
            (true, _) | (false, None) => whole,
            (false, Some(c)) => match self.region_of[c] {
                u16::MAX => whole,
                r => r as usize,
            },
        };
        self.counts[(k * self.discs + d) * self.padded_cells + padded_index]
    }
}

/// Disc counts of the cells where `in_mask` holds, for every reach disc of the model,
/// into `out` (disc after disc, each over the padded grid).
pub(super) fn disc_counts(
    model: &RiskModel,
    nx: usize,
    ny: usize,
    in_mask: &dyn Fn(usize, usize) -> bool,
    out: &mut [u32],
) {
    let pad = model.pad;
    let (px_n, py_n) = (nx + 2 * pad, ny + 2 * pad);
    // prefix[y * (px_n + 1) + x] = number of mask cells in padded row y before column x.
    let mut prefix = vec![0u32; py_n * (px_n + 1)];
    for y in 0..py_n {
        for x in 0..px_n {
            let inside = y >= pad && y < ny + pad && x >= pad && x < nx + pad && in_mask(x - pad, y - pad);
            prefix[y * (px_n + 1) + x + 1] = prefix[y * (px_n + 1) + x] + inside as u32;
        }
    }
    // Counts only where robot points look them up; elsewhere they stay 0, unread.
    for (disc, counts) in model.discs.iter().zip(out.chunks_mut(px_n * py_n)) {
        let r = disc.radius as i64;
        for &q in &model.points.query_cells {
            let (x, y) = ((q as usize % px_n) as i64, (q as usize / px_n) as i64);
            let mut sum = 0;
            for (k, &w) in disc.half_widths.iter().enumerate() {
                let yy = y + k as i64 - r;
                if yy < 0 || yy >= py_n as i64 {
                    continue;
                }
                let row = &prefix[yy as usize * (px_n + 1)..(yy as usize + 1) * (px_n + 1)];
                let x0 = (x - w as i64).max(0) as usize;
                let x1 = ((x + w as i64 + 1) as usize).min(px_n);
                sum += row[x1] - row[x0];
            }
            counts[q as usize] = sum;
        }
    }
}

/// 8-connected regions of the cells that are not obstacles; obstacle cells get
/// `u16::MAX`. Barriers are 4-connected supercover lines, so nothing leaks diagonally.
pub(super) fn label_regions(obstacles: &BitGrid) -> Vec<u16> {
    let (nx, ny) = (obstacles.nx, obstacles.ny);
    let mut label = vec![u16::MAX; nx * ny];
    let mut next: u16 = 0;
    let mut stack = Vec::new();
    for start in 0..nx * ny {
        if obstacles.get_index(start) || label[start] != u16::MAX {
            continue;
        }
        label[start] = next;
        stack.push(start);
        while let Some(i) = stack.pop() {
            let (x, y) = ((i % nx) as i64, (i / nx) as i64);
            for (dx, dy) in [(-1, -1), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1)] {
                let (qx, qy) = (x + dx, y + dy);
                if qx < 0 || qy < 0 || qx >= nx as i64 || qy >= ny as i64 {
                    continue;
                }
                let q = qy as usize * nx + qx as usize;
                if !obstacles.get_index(q) && label[q] == u16::MAX {
                    label[q] = next;
                    stack.push(q);
                }
            }
        }
        next = next.saturating_add(1).min(u16::MAX - 1);
    }
    label
}

/// The accessible area and disc counts for one set of blocked cells and reach
/// obstacles: what an evaluation needs of the floor, independent of the robot's speed.
pub struct FloorState {
    /// Tells floor states apart for the frame memo (unique within its cache).
    pub(super) id: u64,
    pub(super) blocked: BitGrid,
    pub(super) obstacles: BitGrid,
    pub(super) haa: BitGrid,
    /// One per area.
    pub(super) counts: Vec<DiscCounts>,
}

/// Floor states kept between evaluations: the TCP-zone search and the environment
/// re-assess the same floor at many speeds.
#[derive(Default, Clone)]
pub struct FloorCache {
    pub(super) entries: Vec<std::sync::Arc<FloorState>>,
    pub(super) next_id: u64,
    /// Full frame results by (frame, speed ratio, floor state, surfaces): a measure
    /// that slows some frames or changes nothing of the floor leaves the others as
    /// they were.
    pub(super) frames: std::collections::HashMap<(usize, (u64, u64), u64, u64), std::sync::Arc<FrameResult>>,
    /// What [`frames_at_or_below`] found of a frame, by (frame, floor state, surfaces,
    /// level): a zone's search tries one frame at many speeds.
    pub(super) bounds: std::collections::HashMap<(usize, u64, u64, u8), SpeedBounds>,
    /// The accessible-area buffers, reused by every floor state computed.
    pub(super) access: AccessScratch,
    /// Evaluate frames one after another on the calling thread: for callers that
    /// already run many evaluations in parallel (the vectorised environment), where
    /// splitting each one again only costs.
    pub sequential: bool,
}

impl FloorState {
    /// The accessible area (HAA) of this floor.
    pub fn haa(&self) -> &BitGrid {
        &self.haa
    }
}

impl FloorCache {
    /// Smallest number of items per parallel task: all of them when sequential.
    pub(super) fn min_len(&self) -> usize {
        if self.sequential { usize::MAX } else { 1 }
    }
}

/// Frame results a cache keeps before it starts afresh.
pub(super) const FRAME_MEMO_ENTRIES: usize = 256;

/// Speed bounds a cache keeps before it starts afresh.
pub(super) const BOUNDS_MEMO_ENTRIES: usize = 4096;

/// The speed ratio and stop time of a frame, the two things of a speed limit a frame's
/// risk depends on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct FrameSpeed {
    pub(super) ratio: f64,
    pub(super) stop_time_s: f64,
    pub(super) monitored_limit_mps: f64,
}

impl FrameSpeed {
    pub(super) fn at(cond: &Conditions, t: usize) -> FrameSpeed {
        FrameSpeed {
            ratio: cond.speed_ratio[t],
            stop_time_s: cond.stop_time_s[t],
            monitored_limit_mps: cond.monitored_limit_mps[t],
        }
    }

    /// Neither faster nor stopping later than `other`.
    pub(super) fn within(&self, other: &FrameSpeed) -> bool {
        self.ratio <= other.ratio
            && self.stop_time_s <= other.stop_time_s
            && self.monitored_limit_mps <= other.monitored_limit_mps
    }
}

/// What is known of one frame on one floor: the fastest speed found acceptable and
/// the slowest found not. Risk never falls as a point moves faster or stops later
/// (the speed, the travel to a stop, the contact and its severity all grow with
/// them), so anything within an acceptable speed is acceptable and anything beyond
/// an unacceptable one is not: the same monotony the zone search relies on.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct SpeedBounds {
    pub(super) acceptable: Option<FrameSpeed>,
    pub(super) unacceptable: Option<FrameSpeed>,
}

impl SpeedBounds {
    pub(super) fn decides(&self, speed: &FrameSpeed) -> Option<bool> {
        if self.acceptable.is_some_and(|a| speed.within(&a)) {
            Some(true)
        } else if self.unacceptable.is_some_and(|u| u.within(speed)) {
            Some(false)
        } else {
            None
        }
    }

    pub(super) fn learn(&mut self, speed: FrameSpeed, acceptable: bool) {
        if acceptable {
            if self.acceptable.is_none_or(|a| speed.ratio > a.ratio) {
                self.acceptable = Some(speed);
            }
        } else if self.unacceptable.is_none_or(|u| speed.ratio < u.ratio) {
            self.unacceptable = Some(speed);
        }
    }
}

/// Floor states a cache keeps; the oldest is dropped first.
pub(super) const FLOOR_CACHE_ENTRIES: usize = 16;

/// Up to this many changed accessible cells, disc counts are updated from a cached
/// floor rather than recounted (each changed cell costs about one disc area per reach).
pub(super) const INCREMENTAL_CELLS: usize = 96;

impl FloorCache {
    /// The floor state of `blocked` cells without reach obstacles (walls and fences
    /// only): its accessible area, from the cache when an evaluation had it.
    pub fn without_obstacles(
        &mut self,
        grid: &crate::cell::Grid,
        model: &RiskModel,
        blocked: &BitGrid,
    ) -> std::sync::Arc<FloorState> {
        self.get(grid, model, blocked, &BitGrid::for_grid(grid))
    }

    pub(super) fn get(
        &mut self,
        grid: &crate::cell::Grid,
        model: &RiskModel,
        blocked: &BitGrid,
        obstacles: &BitGrid,
    ) -> std::sync::Arc<FloorState> {
        if let Some(e) = self.entries.iter().find(|e| &e.blocked == blocked && &e.obstacles == obstacles) {
            return e.clone();
        }
        let mut haa = BitGrid::for_grid(grid);
        accessible_area(grid, blocked, model.clearance_m, &model.entry, &mut self.access, &mut haa);
        // Without reach obstacles, start from the cached floor closest to this one.
        let base = (obstacles.count() == 0)
            .then(|| {
                self.entries
                    .iter()
                    .filter(|e| e.obstacles.count() == 0)
                    .min_by_key(|e| e.haa.difference_count(&haa))
                    .filter(|e| e.haa.difference_count(&haa) <= INCREMENTAL_CELLS)
            })
            .flatten()
            .cloned();
        let counts = match base {
            Some(b) => {
                model.areas.iter().zip(&b.counts).map(|(a, c)| c.updated(grid, model, &a.cells, &b.haa, &haa)).collect()
            }
            None => model
                .areas
                .par_iter()
                .with_min_len(self.min_len())
                .map(|a| DiscCounts::new(grid, model, &haa, &a.cells, obstacles))
                .collect(),
        };
        self.next_id += 1;
        let state = std::sync::Arc::new(FloorState {
            id: self.next_id,
            blocked: blocked.clone(),
            obstacles: obstacles.clone(),
            haa,
            counts,
        });
        if self.entries.len() >= FLOOR_CACHE_ENTRIES {
            self.entries.remove(0);
        }
        self.entries.push(state.clone());
        state
    }
}

/// The floor state of each frame an evaluation looks at.
pub(super) struct Prepared {
    /// `None` for frames not looked at.
    pub(super) floor: Vec<Option<std::sync::Arc<FloorState>>>,
}

impl Prepared {
    pub(super) fn new(
        scene: &Scene,
        model: &RiskModel,
        cond: &Conditions,
        frames: &[usize],
        cache: &mut FloorCache,
    ) -> Prepared {
        let mut floor = vec![None; scene.frames()];
        for &t in frames {
            floor[t] = Some(cache.get(&scene.grid, model, &cond.blocked[t], &cond.reach_obstacles[t]));
        }
        Prepared { floor }
    }

    pub(super) fn state(&self, t: usize) -> &FloorState {
        self.floor[t].as_deref().unwrap_or_else(|| unreachable!("frame {t} was not prepared"))
    }
}

#[cfg(test)]
mod disc_count_tests {
    use super::*;
    use crate::risk::workspace_sharing;

    #[test]
    fn updated_counts_equal_a_recount() {
        let (_, scene, model) = workspace_sharing();
        let grid = &scene.grid;
        let mut old_haa = BitGrid::for_grid(grid);
        accessible_area(grid, &scene.wc, model.clearance_m, &model.entry, &mut AccessScratch::default(), &mut old_haa);
        let mut blocked = scene.wc.clone();
        for ix in 10..50 {
            blocked.set(ix, 45);
        }
        let mut haa = BitGrid::for_grid(grid);
        accessible_area(grid, &blocked, model.clearance_m, &model.entry, &mut AccessScratch::default(), &mut haa);
        assert!(haa.difference_count(&old_haa) > 0);
        let none = BitGrid::for_grid(grid);
        for area in &model.areas {
            let before = DiscCounts::new(grid, &model, &old_haa, &area.cells, &none);
            let recount = DiscCounts::new(grid, &model, &haa, &area.cells, &none);
            let updated = before.updated(grid, &model, &area.cells, &old_haa, &haa);
            assert!(recount.counts == updated.counts, "area {}", area.name);
        }
    }
}

#[cfg(test)]
mod speed_bounds_tests {
    use super::*;
    use crate::risk::{frames_at_or_below, workspace_sharing};
    use crate::scene::SweepScratch;

    fn speed(ratio: f64, stop_time_s: f64) -> FrameSpeed {
        FrameSpeed { ratio, stop_time_s, monitored_limit_mps: f64::INFINITY }
    }

    #[test]
    fn bounds_decide_only_what_the_speeds_tried_imply() {
        let mut b = SpeedBounds::default();
        assert_eq!(b.decides(&speed(0.5, 0.3)), None);
        b.learn(speed(0.5, 0.3), true);
        b.learn(speed(0.8, 0.4), false);
        // Slower and stopping sooner than an acceptable speed: acceptable.
        assert_eq!(b.decides(&speed(0.4, 0.3)), Some(true));
        // Slower but stopping later: unknown.
        assert_eq!(b.decides(&speed(0.4, 0.35)), None);
        // Faster and stopping later than an unacceptable speed: unacceptable.
        assert_eq!(b.decides(&speed(0.9, 0.45)), Some(false));
        assert_eq!(b.decides(&speed(0.9, 0.35)), None);
        assert_eq!(b.decides(&speed(0.6, 0.35)), None);
        // A faster acceptable speed widens what is known; a slower one does not narrow it.
        b.learn(speed(0.6, 0.35), true);
        b.learn(speed(0.45, 0.3), true);
        assert_eq!(b.decides(&speed(0.55, 0.33)), Some(true));
    }

    /// Frame by frame, at speeds up and down a ladder: a cache that remembers what it
    /// found answers as a fresh evaluation does.
    #[test]
    fn remembered_bounds_answer_as_fresh_evaluations() {
        let (cell, scene, model) = workspace_sharing();
        let mut scratch = SweepScratch::new(&scene);
        let mut warm = FloorCache { sequential: true, ..FloorCache::default() };
        let ratios = [1.0, 0.5, 0.75, 0.25, 0.6, 0.1, 0.9, 0.3, 0.55, 0.05, 1.0, 0.2];
        let mut answers = Vec::new();
        for t in 0..scene.frames() {
            for &r in &ratios {
                let mut cond = Conditions::baseline(&cell, &scene);
                cond.speed_ratio[t] = r;
                cond.stop_time_s[t] = scene.stop_time(t, r, f64::INFINITY, &mut scratch);
                let fresh =
                    frames_at_or_below(&scene, &model, &cond, &[t], model.acceptable, &mut FloorCache::default());
                assert_eq!(
                    frames_at_or_below(&scene, &model, &cond, &[t], model.acceptable, &mut warm),
                    fresh,
                    "{t} {r}"
                );
                answers.push(fresh);
            }
        }
        // Both answers occur, so that the bounds were used both ways.
        assert!(answers.contains(&true) && answers.contains(&false));
        assert!(!warm.bounds.is_empty());
    }
}
