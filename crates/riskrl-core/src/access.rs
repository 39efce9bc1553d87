//! Human accessible area (HAA, docs/risk-model.md §8): where a person can stand, given the cells
//! blocked by components, barriers and effective detection barriers.
//!
//! A person needs `clearance` of free floor around their centre. The free floor is
//! eroded by that radius (so a gap narrower than twice the clearance is closed), the
//! remaining centres are flood-filled (8-connected) from the access cells, and the
//! reached centres are dilated back by the clearance. Outside the grid is open floor:
//! it blocks nothing in the erosion, and with `access: border` people come in from
//! there and may walk round outside. With entry segments the rest of the grid's
//! boundary is a wall: people come in only at the segments and the fill stays on the
//! grid, so a fence from wall to wall separates what lies behind it.

use crate::cell::{Access, Grid};
use crate::grids::{BitGrid, RowBits, rasterize_segment_supercover};

/// Tolerance on distances in cells, for values that are equal on paper.
const TOL_CELLS: f64 = 1e-9;

/// Reusable buffers for [`accessible_area`], all on the padded grid: no allocation
/// per call once warm.
#[derive(Debug, Default, Clone)]
pub struct AccessScratch {
    blocked: RowBits,
    centres: RowBits,
    reached: RowBits,
    /// The floor the reached centres' bodies cover.
    covered: RowBits,
    spread: RowBits,
    stack: Vec<usize>,
}

/// Where people enter, resolved once per cell file.
#[derive(Debug, Clone)]
pub struct Entry {
    /// From anywhere outside the grid.
    border: bool,
    /// Entry cells on the grid (for entry segments).
    cells: BitGrid,
    /// The cells of each entry segment, in the cell file's order.
    segments: Vec<BitGrid>,
}

impl Entry {
    pub fn new(grid: &Grid, access: &Access) -> Entry {
        let mut cells = BitGrid::for_grid(grid);
        let mut segments = Vec::new();
        if let Access::Segments(segs) = access {
            for s in segs {
                let mut one = BitGrid::for_grid(grid);
                rasterize_segment_supercover(grid, s[0], s[1], &mut one);
                cells.union_with(&one);
                segments.push(one);
            }
        }
        Entry { border: matches!(access, Access::Border), cells, segments }
    }

    /// Indices of the entry segments where nobody can stand with `blocked` cells: every
    /// cell of the segment lies within the clearance of something blocked, so the
    /// segment lets nobody in.
    pub fn segments_without_standing_room(&self, grid: &Grid, blocked: &BitGrid, clearance_m: f64) -> Vec<usize> {
        let mut scratch = AccessScratch::default();
        let pad = valid_centres(grid, blocked, clearance_m, &mut scratch);
        let centres = &scratch.centres;
        (0..self.segments.len())
            .filter(|&k| !self.segments[k].iter_set().any(|(x, y)| centres.get(x + pad, y + pad)))
            .collect()
    }
}

/// Computes HAA into `out` for the `blocked` cells.
///
/// The work runs on the grid padded with free floor a little wider than the
/// clearance, because outside the grid is open floor: a person standing just outside
/// covers cells at the grid's edge, and with `access: border` people arrive from the
/// padding's outer ring.
pub fn accessible_area(
    grid: &Grid,
    blocked: &BitGrid,
    clearance_m: f64,
    entry: &Entry,
    scratch: &mut AccessScratch,
    out: &mut BitGrid,
) {
    let (nx, ny) = (grid.nx, grid.ny);
    let r_cells = clearance_m / grid.cell_m;
    let pad = valid_centres(grid, blocked, clearance_m, scratch);
    let (px, py) = (nx + 2 * pad, ny + 2 * pad);
    let centres = &scratch.centres;
    // With entry segments nobody walks round outside the grid: the fill stays on it.
    let (lo_x, hi_x, lo_y, hi_y) = if entry.border { (0, px, 0, py) } else { (pad, pad + nx, pad, pad + ny) };
    // Flood fill over valid centres from the entry cells.
    let reached = &mut scratch.reached;
    reached.reset(px, py);
    scratch.stack.clear();
    let seed = |x: usize, y: usize, reached: &mut RowBits, stack: &mut Vec<usize>| {
        if centres.get(x, y) && !reached.get(x, y) {
            reached.set(x, y);
            stack.push(y * px + x);
        }
    };
    if entry.border {
        for x in 0..px {
            seed(x, 0, reached, &mut scratch.stack);
            seed(x, py - 1, reached, &mut scratch.stack);
        }
        for y in 0..py {
            seed(0, y, reached, &mut scratch.stack);
            seed(px - 1, y, reached, &mut scratch.stack);
        }
    }
    for (x, y) in entry.cells.iter_set() {
        seed(x + pad, y + pad, reached, &mut scratch.stack);
    }
    while let Some(i) = scratch.stack.pop() {
        let (x, y) = ((i % px) as i64, (i / px) as i64);
        for (dx, dy) in [(-1, -1), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1)] {
            let (qx, qy) = (x + dx, y + dy);
            if qx < lo_x as i64 || qy < lo_y as i64 || qx >= hi_x as i64 || qy >= hi_y as i64 {
                continue;
            }
            let (qx, qy) = (qx as usize, qy as usize);
            if centres.get(qx, qy) && !reached.get(qx, qy) {
                reached.set(qx, qy);
                scratch.stack.push(qy * px + qx);
            }
        }
    }
    // Dilate the reached centres back by the clearance: the floor their bodies cover,
    // cells whose centre lies within the clearance of a reached centre.
    let cover = |d2: usize| d2 as f64 <= r_cells * r_cells + TOL_CELLS;
    reached.dilate_disc(r_cells.ceil() as usize + 1, &cover, &mut scratch.spread, &mut scratch.covered);
    out.clear();
    for iy in 0..ny {
        for ix in 0..nx {
            if !blocked.get(ix, iy) && scratch.covered.get(ix + pad, iy + pad) {
                out.set(ix, iy);
            }
        }
    }
}

/// Marks in `scratch.centres` the valid standing centres on the grid padded with free
/// floor a little wider than the clearance (returned, in cells): a centre is valid when
/// its distance to the nearest blocked cell's edge is at least the clearance.
fn valid_centres(grid: &Grid, blocked: &BitGrid, clearance_m: f64, scratch: &mut AccessScratch) -> usize {
    let (nx, ny) = (grid.nx, grid.ny);
    let r_cells = clearance_m / grid.cell_m;
    let pad = r_cells.ceil() as usize + 1;
    let (px, py) = (nx + 2 * pad, ny + 2 * pad);
    let padded = &mut scratch.blocked;
    padded.reset(px, py);
    for (x, y) in blocked.iter_set() {
        padded.set(x + pad, y + pad);
    }
    // Centre-to-centre distance minus half a cell is the distance to the cell's edge:
    // a centre is invalid when a blocked cell's centre lies nearer than clearance + ½.
    let need = r_cells + 0.5;
    let too_near = |d2: usize| (d2 as f64) < need * need - TOL_CELLS;
    padded.dilate_disc(need.ceil() as usize + 1, &too_near, &mut scratch.spread, &mut scratch.centres);
    scratch.centres.invert();
    pad
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A closed room (walls one cell thick, x and y from 1.0 to 2.0 m) with a gap of
    /// `gap_m` in its left wall: is its middle reachable from outside the grid?
    fn reachable_behind_wall(gap_m: f64) -> bool {
        let grid = Grid { origin_m: [0.0, 0.0], cell_m: 0.05, nx: 60, ny: 60 };
        let mut blocked = BitGrid::for_grid(&grid);
        let gap_cells = (gap_m / grid.cell_m).round() as usize;
        let lo = 30 - gap_cells / 2;
        for k in 20..=40 {
            blocked.set(k, 20);
            blocked.set(k, 40);
            blocked.set(40, k);
            if k < lo || k >= lo + gap_cells {
                blocked.set(20, k);
            }
        }
        let entry = Entry::new(&grid, &Access::Border);
        let mut out = BitGrid::for_grid(&grid);
        accessible_area(&grid, &blocked, 0.25, &entry, &mut AccessScratch::default(), &mut out);
        out.get(30, 30)
    }

    #[test]
    fn gap_under_twice_the_clearance_is_closed() {
        assert!(!reachable_behind_wall(0.45));
        assert!(!reachable_behind_wall(0.0));
    }

    #[test]
    fn gap_over_twice_the_clearance_is_open() {
        assert!(reachable_behind_wall(0.55));
        assert!(reachable_behind_wall(1.0));
    }

    #[test]
    fn a_strip_between_a_component_and_the_grid_edge_is_reached_from_outside() {
        // A box ending 0.2 m inside the grid edge: narrower than a person, but someone
        // standing just outside the grid covers the strip.
        let grid = Grid { origin_m: [0.0, 0.0], cell_m: 0.05, nx: 40, ny: 40 };
        let mut blocked = BitGrid::for_grid(&grid);
        for ix in 0..grid.nx {
            for iy in 4..40 {
                blocked.set(ix, iy);
            }
        }
        let mut out = BitGrid::for_grid(&grid);
        accessible_area(
            &grid,
            &blocked,
            0.25,
            &Entry::new(&grid, &Access::Border),
            &mut AccessScratch::default(),
            &mut out,
        );
        assert_eq!(out.count(), 4 * 40, "the whole strip is accessible");
    }

    #[test]
    fn open_floor_is_all_accessible_and_blocked_cells_never_are() {
        let grid = Grid { origin_m: [0.0, 0.0], cell_m: 0.1, nx: 20, ny: 10 };
        let mut blocked = BitGrid::for_grid(&grid);
        let entry = Entry::new(&grid, &Access::Border);
        let mut out = BitGrid::for_grid(&grid);
        let mut scratch = AccessScratch::default();
        accessible_area(&grid, &blocked, 0.25, &entry, &mut scratch, &mut out);
        assert_eq!(out.count(), 200);
        for ix in 5..8 {
            for iy in 3..6 {
                blocked.set(ix, iy);
            }
        }
        accessible_area(&grid, &blocked, 0.25, &entry, &mut scratch, &mut out);
        assert!(!out.intersects(&blocked));
        // A person can stand right against the block.
        assert!(out.get(4, 4) && out.get(8, 4));
    }
}
