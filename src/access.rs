//! Human accessible area (HAA, DESIGN §5): where a person can stand, given the cells
//! blocked by components, barriers and effective detection barriers.
//!
//! A person needs `clearance` of free floor around their centre. The free floor is
//! eroded by that radius (so a gap narrower than twice the clearance is closed), the
//! remaining centres are flood-filled (8-connected) from the access cells, and the
//! reached centres are dilated back by the clearance. Outside the grid is open floor:
//! it blocks nothing, and with `access: border` people come in from there.

use crate::cell::{Access, Grid};
use crate::grids::{BitGrid, DistanceScratch, rasterize_segment_supercover, squared_distance_transform};

/// Tolerance on distances in cells, for values that are equal on paper.
const TOL_CELLS: f64 = 1e-9;

/// Reusable buffers for [`accessible_area`]: no allocation per call once warm.
#[derive(Debug, Default, Clone)]
pub struct AccessScratch {
    distance: Vec<f64>,
    dt: DistanceScratch,
    centres: Option<BitGrid>,
    reached: Option<BitGrid>,
    stack: Vec<usize>,
}

/// Where people enter, as grid cells, resolved once per cell file.
#[derive(Debug, Clone)]
pub struct Entry {
    cells: BitGrid,
}

impl Entry {
    pub fn new(grid: &Grid, access: &Access) -> Entry {
        let mut cells = BitGrid::for_grid(grid);
        match access {
            Access::Border => {
                for ix in 0..grid.nx {
                    cells.set(ix, 0);
                    cells.set(ix, grid.ny - 1);
                }
                for iy in 0..grid.ny {
                    cells.set(0, iy);
                    cells.set(grid.nx - 1, iy);
                }
            }
            Access::Segments(segs) => {
                for s in segs {
                    rasterize_segment_supercover(grid, s[0], s[1], &mut cells);
                }
            }
        }
        Entry { cells }
    }
}

/// Computes HAA into `out` for the `blocked` cells.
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
    // A centre is valid when its distance to the nearest blocked cell's edge is at
    // least the clearance: centre-to-centre distance minus half a cell.
    squared_distance_transform(blocked, &mut scratch.distance, &mut scratch.dt);
    let centres = scratch.centres.get_or_insert_with(|| BitGrid::new(nx, ny));
    if centres.nx != nx || centres.ny != ny {
        *centres = BitGrid::new(nx, ny);
    }
    centres.clear();
    let need = r_cells + 0.5;
    for i in 0..nx * ny {
        if !blocked.get_index(i) && scratch.distance[i] >= need * need - TOL_CELLS {
            centres.set(i % nx, i / nx);
        }
    }
    // Flood fill over valid centres from the entry cells.
    let reached = scratch.reached.get_or_insert_with(|| BitGrid::new(nx, ny));
    if reached.nx != nx || reached.ny != ny {
        *reached = BitGrid::new(nx, ny);
    }
    reached.clear();
    scratch.stack.clear();
    for (ix, iy) in entry.cells.iter_set() {
        if centres.get(ix, iy) && !reached.get(ix, iy) {
            reached.set(ix, iy);
            scratch.stack.push(iy * nx + ix);
        }
    }
    while let Some(i) = scratch.stack.pop() {
        let (x, y) = ((i % nx) as i64, (i / nx) as i64);
        for (dx, dy) in [(-1, -1), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1)] {
            let (qx, qy) = (x + dx, y + dy);
            if qx < 0 || qy < 0 || qx >= nx as i64 || qy >= ny as i64 {
                continue;
            }
            let (qx, qy) = (qx as usize, qy as usize);
            if centres.get(qx, qy) && !reached.get(qx, qy) {
                reached.set(qx, qy);
                scratch.stack.push(qy * nx + qx);
            }
        }
    }
    // Dilate the reached centres back by the clearance: the floor their bodies cover.
    squared_distance_transform(reached, &mut scratch.distance, &mut scratch.dt);
    out.clear();
    for i in 0..nx * ny {
        if !blocked.get_index(i) && scratch.distance[i] <= r_cells * r_cells + TOL_CELLS {
            out.set(i % nx, i / nx);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A wall across the grid at x = 1.0 m with a gap of `gap_m` in the middle.
    fn wall_with_gap(gap_m: f64) -> (Grid, BitGrid) {
        let grid = Grid { origin_m: [0.0, 0.0], cell_m: 0.05, nx: 60, ny: 60 };
        let mut blocked = BitGrid::for_grid(&grid);
        let gap_cells = (gap_m / grid.cell_m).round() as usize;
        let lo = (grid.ny - gap_cells) / 2;
        for iy in 0..grid.ny {
            if iy < lo || iy >= lo + gap_cells {
                blocked.set(20, iy);
            }
        }
        (grid, blocked)
    }

    fn reachable_behind_wall(gap_m: f64) -> bool {
        let (grid, blocked) = wall_with_gap(gap_m);
        // People enter only on the left edge.
        let entry = Entry::new(&grid, &Access::Segments(vec![[[0.0, 0.0], [0.0, 3.0]]]));
        let mut out = BitGrid::for_grid(&grid);
        accessible_area(&grid, &blocked, 0.25, &entry, &mut AccessScratch::default(), &mut out);
        out.get(40, 30)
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
