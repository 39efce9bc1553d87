//! Floor grids as bitsets, and rasterization of floor shapes onto them.

use crate::cell::{Component, ComponentShape, Grid};
use crate::geometry::{FloorPoint, point_in_polygon};

/// One bit per floor cell, row-major (`iy * nx + ix`).
#[derive(Debug, PartialEq, Eq)]
pub struct BitGrid {
    pub nx: usize,
    pub ny: usize,
    words: Vec<u64>,
}

impl Clone for BitGrid {
    fn clone(&self) -> BitGrid {
        BitGrid { nx: self.nx, ny: self.ny, words: self.words.clone() }
    }

    /// Reuses the words' memory: the evaluations refill the same grids many times.
    fn clone_from(&mut self, source: &BitGrid) {
        self.nx = source.nx;
        self.ny = source.ny;
        self.words.clone_from(&source.words);
    }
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
    /// Number of cells where `self` and `other` differ.
    pub fn difference_count(&self, other: &BitGrid) -> usize {
        self.words.iter().zip(&other.words).map(|(a, b)| (a ^ b).count_ones() as usize).sum()
    }

    /// Iterates over the set cells as (ix, iy).
    pub fn iter_set(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        let nx = self.nx;
        self.words
            .iter()
            .enumerate()
            .flat_map(move |(w, &bits)| {
                let mut b = bits;
                std::iter::from_fn(move || {
                    if b == 0 {
                        return None;
                    }
                    let t = b.trailing_zeros() as usize;
                    b &= b - 1;
                    Some(w * 64 + t)
                })
            })
            .map(move |i| (i % nx, i / nx))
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
                        || (0..polygon.len())
                            .any(|k| segment_touches_cell(grid, ix, iy, polygon[k], polygon[(k + 1) % polygon.len()]))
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

/// Bits of a grid with every row starting on a word of its own, so that a row moves
/// along x by word shifts: what dilating by a disc needs. Rows are `row_words` words,
/// bit `x % 64` of word `x / 64`; bits past `nx` stay clear.
#[derive(Debug, Default)]
pub struct RowBits {
    pub nx: usize,
    pub ny: usize,
    row_words: usize,
    words: Vec<u64>,
}

impl RowBits {
    /// Makes this an `nx` × `ny` grid with no cell set, keeping its memory.
    pub fn reset(&mut self, nx: usize, ny: usize) {
        self.nx = nx;
        self.ny = ny;
        self.row_words = nx.div_ceil(64);
        self.words.clear();
        self.words.resize(self.row_words * ny, 0);
    }

    #[inline]
    pub fn get(&self, x: usize, y: usize) -> bool {
        self.words[y * self.row_words + (x >> 6)] >> (x & 63) & 1 == 1
    }

    #[inline]
    pub fn set(&mut self, x: usize, y: usize) {
        self.words[y * self.row_words + (x >> 6)] |= 1 << (x & 63);
    }

    fn row(&self, y: usize) -> &[u64] {
        &self.words[y * self.row_words..(y + 1) * self.row_words]
    }

    /// Clears the bits past `nx` in every row's last word.
    fn clear_tails(&mut self) {
        let used = self.nx % 64;
        if used == 0 {
            return;
        }
        let mask = (1u64 << used) - 1;
        for y in 0..self.ny {
            self.words[(y + 1) * self.row_words - 1] &= mask;
        }
    }

    /// Sets the cells that are clear and clears those that are set.
    pub fn invert(&mut self) {
        for w in &mut self.words {
            *w = !*w;
        }
        self.clear_tails();
    }

    /// `out` = every cell with a set cell of `self` at an offset (dx, dy) for which
    /// `within(dx² + dy²)`: the dilation by a disc. `within` holds up to some distance
    /// and not beyond it, and never beyond `max_offset` cells along an axis. The set
    /// cells of each row are spread along x one half-width at a time (into `spread`),
    /// and each output row takes the spread rows at the heights whose half-width that
    /// is: O(max_offset × cells / 64) word operations, and exact.
    pub fn dilate_disc(
        &self,
        max_offset: usize,
        within: &dyn Fn(usize) -> bool,
        spread: &mut RowBits,
        out: &mut RowBits,
    ) {
        out.reset(self.nx, self.ny);
        spread.clone_from(self);
        // The disc's half-width at each |dy| (None: the disc does not reach that row).
        let half_width: Vec<Option<usize>> =
            (0..=max_offset).map(|dy| (0..=max_offset).take_while(|&dx| within(dx * dx + dy * dy)).last()).collect();
        let Some(widest) = half_width.iter().flatten().copied().max() else { return };
        let (n, rw) = (self.ny, self.row_words);
        for w in 0..=widest {
            if w > 0 {
                for y in 0..n {
                    let dst = &mut spread.words[y * rw..(y + 1) * rw];
                    or_shifted(dst, self.row(y), w, true);
                    or_shifted(dst, self.row(y), w, false);
                }
            }
            for (dy, _) in half_width.iter().enumerate().filter(|(_, h)| **h == Some(w)) {
                for y in 0..n {
                    let sources = if dy == 0 { [Some(y), None] } else { [y.checked_sub(dy), Some(y + dy)] };
                    for ys in sources.into_iter().flatten().filter(|&ys| ys < n) {
                        for k in 0..rw {
                            out.words[y * rw + k] |= spread.words[ys * rw + k];
                        }
                    }
                }
            }
        }
        out.clear_tails();
    }
}

impl Clone for RowBits {
    fn clone(&self) -> RowBits {
        RowBits { nx: self.nx, ny: self.ny, row_words: self.row_words, words: self.words.clone() }
    }

    /// Reuses the words' memory.
    fn clone_from(&mut self, source: &RowBits) {
        self.nx = source.nx;
        self.ny = source.ny;
        self.row_words = source.row_words;
        self.words.clone_from(&source.words);
    }
}

/// `dst |= src` moved by `s` bits towards higher x (`up`) or lower x, across words.
fn or_shifted(dst: &mut [u64], src: &[u64], s: usize, up: bool) {
    let (q, r) = (s / 64, s % 64);
    let n = src.len();
    if q >= n {
        return;
    }
    if up {
        for k in q..n {
            let carry = if r > 0 && k > q { src[k - q - 1] >> (64 - r) } else { 0 };
            dst[k] |= (src[k - q] << r) | carry;
        }
    } else {
        for k in 0..n - q {
            let carry = if r > 0 && k + q + 1 < n { src[k + q + 1] << (64 - r) } else { 0 };
            dst[k] |= (src[k + q] >> r) | carry;
        }
    }
}

/// Cells a floor segment passes through, as a 4-connected supercover: where the
/// segment crosses a cell corner exactly, both side cells are taken, so nothing can
/// slip through diagonally. Parts outside the grid are skipped.
pub fn rasterize_segment_supercover(grid: &Grid, a: FloorPoint, b: FloorPoint, out: &mut BitGrid) {
    let to_cells = |p: FloorPoint| [(p[0] - grid.origin_m[0]) / grid.cell_m, (p[1] - grid.origin_m[1]) / grid.cell_m];
    let (pa, pb) = (to_cells(a), to_cells(b));
    let mut mark = |x: i64, y: i64| {
        if x >= 0 && y >= 0 && (x as usize) < grid.nx && (y as usize) < grid.ny {
            out.set(x as usize, y as usize);
        }
    };
    // A point on the far edge of the grid belongs to the last cell.
    let cell_index = |v: f64, n: usize| -> i64 {
        if v >= n as f64 && v <= n as f64 + 1e-9 { n as i64 - 1 } else { v.floor() as i64 }
    };
    let (mut x, mut y) = (cell_index(pa[0], grid.nx), cell_index(pa[1], grid.ny));
    let (xe, ye) = (cell_index(pb[0], grid.nx), cell_index(pb[1], grid.ny));
    let (dx, dy) = (pb[0] - pa[0], pb[1] - pa[1]);
    let (sx, sy) = (if dx > 0.0 { 1 } else { -1 }, if dy > 0.0 { 1 } else { -1 });
    let next_boundary = |p: f64, cell: i64, step: i64| if step > 0 { (cell + 1) as f64 - p } else { p - cell as f64 };
    let mut t_max_x = if dx != 0.0 { next_boundary(pa[0], x, sx) / dx.abs() } else { f64::INFINITY };
    let mut t_max_y = if dy != 0.0 { next_boundary(pa[1], y, sy) / dy.abs() } else { f64::INFINITY };
    let t_dx = if dx != 0.0 { 1.0 / dx.abs() } else { f64::INFINITY };
    let t_dy = if dy != 0.0 { 1.0 / dy.abs() } else { f64::INFINITY };
    mark(x, y);
    let steps = (xe - x).abs() + (ye - y).abs();
    for _ in 0..steps {
        if (t_max_x - t_max_y).abs() < 1e-12 {
            // Through a corner: take both neighbours, then the diagonal cell.
            mark(x + sx, y);
            mark(x, y + sy);
            x += sx;
            y += sy;
            t_max_x += t_dx;
            t_max_y += t_dy;
        } else if t_max_x < t_max_y {
            x += sx;
            t_max_x += t_dx;
        } else {
            y += sy;
            t_max_y += t_dy;
        }
        mark(x, y);
        if x == xe && y == ye {
            break;
        }
    }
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
        let c = Component {
            name: "t".into(),
            shape: ComponentShape::Cuboid(BoxSpec { min_m: [0.2, 0.2, 0.0], max_m: [0.5, 0.4, 1.0] }),
        };
        let mut g = BitGrid::for_grid(&grid());
        rasterize_component(&grid(), &c, &mut g);
        assert_eq!(g.count(), 3 * 2);
        assert!(g.get(2, 2) && g.get(4, 3) && !g.get(5, 3) && !g.get(1, 2));
    }

    #[test]
    fn cylinder_and_polygon_areas_are_plausible() {
        let c = Component {
            name: "p".into(),
            shape: ComponentShape::Cylinder(CylinderSpec { center_m: [0.5, 0.5], radius_m: 0.2, height_m: 1.0 }),
        };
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

#[cfg(test)]
mod dilation_tests {
    use super::*;

    /// Disc dilations against the definition, cell by cell: grids one word and three
    /// words wide (seeds on the word boundaries), discs from a point to 8 cells across.
    #[test]
    fn disc_dilation_matches_brute_force() {
        for (nx, ny, seeds) in [
            (13usize, 9usize, vec![(0usize, 0usize), (7, 3), (12, 8), (5, 7)]),
            (150, 7, vec![(0, 0), (63, 3), (64, 3), (127, 6), (128, 1), (149, 2), (100, 0)]),
        ] {
            let mut g = RowBits::default();
            g.reset(nx, ny);
            for &(x, y) in &seeds {
                g.set(x, y);
            }
            for r2 in [0.0f64, 2.0, 2.25, 6.25, 20.0, 70.0] {
                let within = |d2: usize| (d2 as f64) <= r2;
                let (mut spread, mut out) = (RowBits::default(), RowBits::default());
                g.dilate_disc(9, &within, &mut spread, &mut out);
                let mut set = 0;
                for y in 0..ny {
                    for x in 0..nx {
                        let expect = seeds.iter().any(|&(sx, sy)| {
                            let (dx, dy) = (sx.abs_diff(x), sy.abs_diff(y));
                            (dx * dx + dy * dy) as f64 <= r2
                        });
                        assert_eq!(out.get(x, y), expect, "{nx} × {ny}, r² {r2}, ({x}, {y})");
                        set += expect as usize;
                    }
                }
                // Nothing set past the grid's edge.
                assert_eq!(out.words.iter().map(|w| w.count_ones() as usize).sum::<usize>(), set);
            }
        }
    }

    #[test]
    fn inverting_leaves_the_row_tails_clear() {
        let mut g = RowBits::default();
        g.reset(70, 3);
        g.set(69, 2);
        g.invert();
        assert!(!g.get(69, 2) && g.get(0, 0) && g.get(68, 2));
        assert_eq!(g.words.iter().map(|w| w.count_ones() as usize).sum::<usize>(), 70 * 3 - 1);
    }
}

#[cfg(test)]
mod supercover_tests {
    use super::*;

    #[test]
    fn diagonal_segment_is_four_connected() {
        let g = Grid { origin_m: [0.0, 0.0], cell_m: 1.0, nx: 5, ny: 5 };
        let mut out = BitGrid::for_grid(&g);
        rasterize_segment_supercover(&g, [0.5, 0.5], [4.5, 4.5], &mut out);
        // Every step from (i,i) to (i+1,i+1) passes a corner: both side cells are in.
        for i in 0..4 {
            assert!(out.get(i, i) && out.get(i + 1, i) && out.get(i, i + 1));
        }
        let mut shallow = BitGrid::for_grid(&g);
        rasterize_segment_supercover(&g, [0.2, 0.3], [4.9, 2.1], &mut shallow);
        let cells: Vec<_> = shallow.iter_set().collect();
        // 4-connected: consecutive cells along x differ by one step.
        for &(x, y) in &cells {
            let n =
                cells.iter().filter(|&&(a, b)| (a as i64 - x as i64).abs() + (b as i64 - y as i64).abs() == 1).count();
            assert!(n >= 1, "isolated cell ({x},{y}) in {cells:?}");
        }
        assert!(shallow.get(0, 0) && shallow.get(4, 2));
    }
}
