//! Floor grids as bitsets, and rasterization of floor shapes onto them.

use crate::cell::{Component, ComponentShape, Grid};
use crate::geometry::{FloorPoint, point_in_polygon};

/// One bit per floor cell, row-major (`iy * nx + ix`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BitGrid {
    pub nx: usize,
    pub ny: usize,
    words: Vec<u64>,
}

impl BitGrid {
    pub fn new(nx: usize, ny: usize) -> BitGrid {
        BitGrid { nx, ny, words: vec![0; (nx * ny).div_ceil(64)] }
    }
    pub fn for_grid(g: &Grid) -> BitGrid {
        BitGrid::new(g.nx, g.ny)
    }
    pub fn len(&self) -> usize {
        self.nx * self.ny
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    #[inline]
    pub fn get(&self, ix: usize, iy: usize) -> bool {
        let i = iy * self.nx + ix;
        self.words[i >> 6] >> (i & 63) & 1 == 1
    }
    #[inline]
    pub fn get_index(&self, i: usize) -> bool {
        self.words[i >> 6] >> (i & 63) & 1 == 1
    }
    #[inline]
    pub fn set(&mut self, ix: usize, iy: usize) {
        let i = iy * self.nx + ix;
        self.words[i >> 6] |= 1 << (i & 63);
    }
    pub fn clear(&mut self) {
        self.words.fill(0);
    }
    pub fn count(&self) -> usize {
        self.words.iter().map(|w| w.count_ones() as usize).sum()
    }
    /// `self |= other`.
    pub fn union_with(&mut self, other: &BitGrid) {
        for (a, b) in self.words.iter_mut().zip(&other.words) {
            *a |= b;
        }
    }
    /// Is any cell set in both?
    pub fn intersects(&self, other: &BitGrid) -> bool {
        self.words.iter().zip(&other.words).any(|(a, b)| a & b != 0)
    }
    /// Iterates over the set cells as (ix, iy).
    pub fn iter_set(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        let nx = self.nx;
        self.words.iter().enumerate().flat_map(move |(w, &bits)| {
            let mut b = bits;
            std::iter::from_fn(move || {
                if b == 0 {
                    return None;
                }
                let t = b.trailing_zeros() as usize;
                b &= b - 1;
                Some(w * 64 + t)
            })
        }).map(move |i| (i % nx, i / nx))
    }
}

/// Cells whose centre lies inside the polygon: the floor an area or a mandatory
/// access zone covers.
pub fn rasterize_polygon_centers(grid: &Grid, poly: &[FloorPoint], out: &mut BitGrid) {
    let (lo, hi) = cell_range(grid, poly.iter().copied());
    for iy in lo.1..=hi.1 {
        for ix in lo.0..=hi.0 {
            if point_in_polygon(grid.center(ix, iy), poly) {
                out.set(ix, iy);
            }
        }
    }
}

/// Cells a component's floor shape touches at all (conservative: a person cannot
/// stand in a cell a component partly fills).
pub fn rasterize_component(grid: &Grid, c: &Component, out: &mut BitGrid) {
    let r = c.floor_rect();
    let (lo, hi) = cell_range(grid, [r.min, r.max].into_iter());
    for iy in lo.1..=hi.1 {
        for ix in lo.0..=hi.0 {
            let p = grid.center(ix, iy);
            let touched = match &c.shape {
                // Cells overlapping the rectangle: [min, max] is closed, so a box whose
                // edge lies on a cell boundary does not claim the neighbour cell.
                ComponentShape::Cuboid(b) => {
                    let h = grid.cell_m / 2.0 - 1e-9;
                    p[0] + h > b.min_m[0] && p[0] - h < b.max_m[0] && p[1] + h > b.min_m[1] && p[1] - h < b.max_m[1]
                }
                ComponentShape::Cylinder(cy) => {
                    let h = grid.cell_m / 2.0;
                    let dx = (p[0] - cy.center_m[0]).abs() - h;
                    let dy = (p[1] - cy.center_m[1]).abs() - h;
                    dx.max(0.0).hypot(dy.max(0.0)) < cy.radius_m
                }
                ComponentShape::Prism { polygon, .. } => {
                    point_in_polygon(p, polygon)
                        || (0..polygon.len()).any(|k| segment_touches_cell(grid, ix, iy, polygon[k], polygon[(k + 1) % polygon.len()]))
                }
            };
            if touched {
                out.set(ix, iy);
            }
        }
    }
}

/// Does the segment a–b pass through the open square of cell (ix, iy)?
fn segment_touches_cell(grid: &Grid, ix: usize, iy: usize, a: FloorPoint, b: FloorPoint) -> bool {
    let x0 = grid.origin_m[0] + ix as f64 * grid.cell_m;
    let y0 = grid.origin_m[1] + iy as f64 * grid.cell_m;
    let (x1, y1) = (x0 + grid.cell_m, y0 + grid.cell_m);
    // Liang–Barsky clipping against the cell square.
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let mut t0: f64 = 0.0;
    let mut t1: f64 = 1.0;
    for (p, q) in [(-dx, a[0] - x0), (dx, x1 - a[0]), (-dy, a[1] - y0), (dy, y1 - a[1])] {
        if p == 0.0 {
            if q <= 0.0 {
                return false;
            }
        } else {
            let r = q / p;
            if p < 0.0 { t0 = t0.max(r) } else { t1 = t1.min(r) }
        }
    }
    t1 - t0 > 1e-12
}

/// The inclusive cell index range covering a set of floor points, clamped to the grid.
fn cell_range(grid: &Grid, pts: impl Iterator<Item = FloorPoint>) -> ((usize, usize), (usize, usize)) {
    let mut lo = (usize::MAX, usize::MAX);
    let mut hi = (0, 0);
    for p in pts {
        let fx = ((p[0] - grid.origin_m[0]) / grid.cell_m).floor().clamp(0.0, (grid.nx - 1) as f64) as usize;
        let fy = ((p[1] - grid.origin_m[1]) / grid.cell_m).floor().clamp(0.0, (grid.ny - 1) as f64) as usize;
        lo = (lo.0.min(fx), lo.1.min(fy));
        hi = (hi.0.max(fx), hi.1.max(fy));
    }
    (lo, hi)
}

/// The workstation components' footprint (WC): cells people cannot stand in.
pub fn component_footprint(grid: &Grid, components: &[Component]) -> BitGrid {
    let mut wc = BitGrid::for_grid(grid);
    for c in components {
        rasterize_component(grid, c, &mut wc);
    }
    wc
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cell::{BoxSpec, CylinderSpec};

    fn grid() -> Grid {
        Grid { origin_m: [0.0, 0.0], cell_m: 0.1, nx: 10, ny: 10 }
    }

    #[test]
    fn box_on_cell_boundaries_claims_exactly_its_cells() {
        let c = Component { name: "t".into(), shape: ComponentShape::Cuboid(BoxSpec { min_m: [0.2, 0.2, 0.0], max_m: [0.5, 0.4, 1.0] }) };
        let mut g = BitGrid::for_grid(&grid());
        rasterize_component(&grid(), &c, &mut g);
        assert_eq!(g.count(), 3 * 2);
        assert!(g.get(2, 2) && g.get(4, 3) && !g.get(5, 3) && !g.get(1, 2));
    }

    #[test]
    fn cylinder_and_polygon_areas_are_plausible() {
        let c = Component { name: "p".into(), shape: ComponentShape::Cylinder(CylinderSpec { center_m: [0.5, 0.5], radius_m: 0.2, height_m: 1.0 }) };
        let mut g = BitGrid::for_grid(&grid());
        rasterize_component(&grid(), &c, &mut g);
        // π·0.2² = 0.126 m² = 12.6 cells; the conservative cover adds the rim.
        assert!(g.count() >= 13 && g.count() <= 24, "{}", g.count());
        let mut a = BitGrid::for_grid(&grid());
        rasterize_polygon_centers(&grid(), &[[0.0, 0.0], [1.0, 0.0], [1.0, 0.5]], &mut a);
        assert!((a.count() as f64 - 25.0).abs() <= 5.0, "{}", a.count());
        assert_eq!(a.iter_set().count(), a.count());
    }
}
