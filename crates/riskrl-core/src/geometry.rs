//! Plane geometry on the floor (x, y in metres): polygons and segments.

/// A floor point, metres in the world frame.
pub type FloorPoint = [f64; 2];

/// Axis-aligned floor rectangle, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FloorRect {
    pub min: FloorPoint,
    pub max: FloorPoint,
}

impl FloorRect {
    /// Does `other` lie inside this rectangle (boundary included, with a tolerance
    /// for coordinates written with a few decimals)?
    pub fn contains_rect(&self, other: &FloorRect) -> bool {
        const TOL_M: f64 = 1e-9;
        other.min[0] >= self.min[0] - TOL_M
            && other.min[1] >= self.min[1] - TOL_M
            && other.max[0] <= self.max[0] + TOL_M
            && other.max[1] <= self.max[1] + TOL_M
    }
}

/// Bounding rectangle of a non-empty point list.
pub fn bounding_rect(points: &[FloorPoint]) -> FloorRect {
    let mut r = FloorRect { min: [f64::INFINITY; 2], max: [f64::NEG_INFINITY; 2] };
    for p in points {
        for k in 0..2 {
            r.min[k] = r.min[k].min(p[k]);
            r.max[k] = r.max[k].max(p[k]);
        }
    }
    r
}

/// Even-odd point-in-polygon test (the polygon is implicitly closed).
pub fn point_in_polygon(p: FloorPoint, poly: &[FloorPoint]) -> bool {
    let mut inside = false;
    let mut j = poly.len() - 1;
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[j]);
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x_cross = a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
            if p[0] < x_cross {
                inside = !inside;
            }
        }
        j = i;
    }
    inside
}

fn cross(o: FloorPoint, a: FloorPoint, b: FloorPoint) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

fn on_segment(p: FloorPoint, a: FloorPoint, b: FloorPoint) -> bool {
    p[0] >= a[0].min(b[0]) && p[0] <= a[0].max(b[0]) && p[1] >= a[1].min(b[1]) && p[1] <= a[1].max(b[1])
}

/// Do the closed segments a–b and c–d share a point?
pub fn segments_intersect(a: FloorPoint, b: FloorPoint, c: FloorPoint, d: FloorPoint) -> bool {
    let d1 = cross(c, d, a);
    let d2 = cross(c, d, b);
    let d3 = cross(a, b, c);
    let d4 = cross(a, b, d);
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0)) && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0)) {
        return true;
    }
    (d1 == 0.0 && on_segment(a, c, d))
        || (d2 == 0.0 && on_segment(b, c, d))
        || (d3 == 0.0 && on_segment(c, a, b))
        || (d4 == 0.0 && on_segment(d, a, b))
}

/// Why a polygon is not a simple polygon, if it is not.
pub fn polygon_defect(poly: &[FloorPoint]) -> Option<String> {
    if poly.len() < 3 {
        return Some(format!("a polygon needs at least 3 points, this one has {}", poly.len()));
    }
    let n = poly.len();
    for i in 0..n {
        let j = (i + 1) % n;
        if poly[i] == poly[j] {
            return Some(format!("points {} and {} are the same", i + 1, j + 1));
        }
    }
    // Every pair of edges that are not neighbours must be disjoint; neighbours may
    // only share their common corner (checked by collinear overlap below).
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        for j in (i + 1)..n {
            let (c, d) = (poly[j], poly[(j + 1) % n]);
            let neighbours = j == i + 1 || (i == 0 && j == n - 1);
            if neighbours {
                // Adjacent edges fold back onto each other when collinear and opposite.
                let shared = if j == i + 1 { b } else { a };
                let (other_1, other_2) = if j == i + 1 { (a, d) } else { (b, c) };
                if cross(shared, other_1, other_2) == 0.0 {
                    let u = [other_1[0] - shared[0], other_1[1] - shared[1]];
                    let v = [other_2[0] - shared[0], other_2[1] - shared[1]];
                    if u[0] * v[0] + u[1] * v[1] > 0.0 {
                        return Some(format!("edges {} and {} fold back onto each other", i + 1, j + 1));
                    }
                }
            } else if segments_intersect(a, b, c, d) {
                return Some(format!("edges {} and {} cross (the polygon intersects itself)", i + 1, j + 1));
            }
        }
    }
    if polygon_area(poly).abs() < 1e-12 {
        return Some("the polygon has zero area".into());
    }
    None
}

/// Signed area (counter-clockwise positive), m².
pub fn polygon_area(poly: &[FloorPoint]) -> f64 {
    let n = poly.len();
    (0..n)
        .map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
        / 2.0
}

/// Distance from `p` to the segment a–b, metres.
pub fn point_segment_distance(p: FloorPoint, a: FloorPoint, b: FloorPoint) -> f64 {
    let ab = [b[0] - a[0], b[1] - a[1]];
    let ap = [p[0] - a[0], p[1] - a[1]];
    let len2 = ab[0] * ab[0] + ab[1] * ab[1];
    let t = if len2 > 0.0 { ((ap[0] * ab[0] + ap[1] * ab[1]) / len2).clamp(0.0, 1.0) } else { 0.0 };
    let q = [a[0] + t * ab[0] - p[0], a[1] + t * ab[1] - p[1]];
    (q[0] * q[0] + q[1] * q[1]).sqrt()
}

/// Triangles (index triples) covering a simple polygon, by ear clipping. O(n²), for
/// the handful of corners a floor polygon has.
pub fn triangulate_polygon(poly: &[FloorPoint]) -> Vec<[usize; 3]> {
    let ccw = polygon_area(poly) > 0.0;
    let mut idx: Vec<usize> = if ccw { (0..poly.len()).collect() } else { (0..poly.len()).rev().collect() };
    let mut out = Vec::with_capacity(poly.len().saturating_sub(2));
    let mut guard = 0;
    while idx.len() > 3 && guard < 10 * poly.len() * poly.len() {
        guard += 1;
        let n = idx.len();
        let ear = (0..n).find(|&i| {
            let (a, b, c) = (poly[idx[(i + n - 1) % n]], poly[idx[i]], poly[idx[(i + 1) % n]]);
            if cross(a, b, c) <= 0.0 {
                return false;
            }
            // No other corner inside the candidate ear.
            idx.iter().all(|&k| {
                let p = poly[k];
                if p == a || p == b || p == c {
                    return true;
                }
                !(cross(a, b, p) >= 0.0 && cross(b, c, p) >= 0.0 && cross(c, a, p) >= 0.0)
            })
        });
        let Some(i) = ear else { break };
        out.push([idx[(i + n - 1) % n], idx[i], idx[(i + 1) % n]]);
        idx.remove(i);
    }
    if idx.len() == 3 {
        out.push([idx[0], idx[1], idx[2]]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_is_simple_bowtie_is_not() {
        let sq = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        assert_eq!(polygon_defect(&sq), None);
        assert!((polygon_area(&sq) - 1.0).abs() < 1e-12);
        let bowtie = [[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]];
        assert!(polygon_defect(&bowtie).unwrap().contains("cross"));
        assert!(polygon_defect(&sq[..2]).unwrap().contains("at least 3"));
        let spike = [[0.0, 0.0], [2.0, 0.0], [1.0, 0.0], [1.0, 1.0]];
        assert!(polygon_defect(&spike).is_some());
    }

    #[test]
    fn inside_test() {
        let tri = [[0.0, 0.0], [2.0, 0.0], [0.0, 2.0]];
        assert!(point_in_polygon([0.5, 0.5], &tri));
        assert!(!point_in_polygon([1.5, 1.5], &tri));
        assert!((point_segment_distance([0.0, 1.0], [-1.0, 0.0], [1.0, 0.0]) - 1.0).abs() < 1e-12);
    }
}

#[cfg(test)]
mod triangulation_tests {
    use super::*;

    #[test]
    fn l_shape_triangulates_to_its_area() {
        let l = [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 1.0], [1.0, 2.0], [0.0, 2.0]];
        for poly in [l.to_vec(), l.iter().rev().copied().collect()] {
            let tris = triangulate_polygon(&poly);
            assert_eq!(tris.len(), 4);
            let area: f64 = tris.iter().map(|t| polygon_area(&[poly[t[0]], poly[t[1]], poly[t[2]]]).abs()).sum();
            assert!((area - 3.0).abs() < 1e-12);
        }
    }
}
