//! Contact type (docs/risk-model.md §5): a moving robot point clamps a body region when a fixed
//! surface lies within the ISO 13854 minimum gap of that region plus the point's travel
//! until it stops, from anywhere the point is over the frame's interval (its box,
//! docs/risk-model.md §9.1). Otherwise the contact is transient (the person can recoil).
//! The direction of motion is not looked at: over an interval it is known only within a
//! cone, and a test that takes no direction shrinks with the box, so that finer frames
//! never find a clamp that coarser ones did not (the safe side: a point moving along
//! a surface near it counts as clamping).
//!
//! Fixed surfaces are the workstation components, physical barriers (walls of their
//! height) and, for thighs and lower legs, the floor. Clamping between two robot links
//! is not modelled.

use nalgebra::Point3;

use crate::cell::{Component, ComponentShape};
use crate::geometry::{FloorPoint, point_in_polygon, point_segment_distance, segments_intersect};

/// What a fixed solid looks like from above: every one of them (components, fence
/// walls) is upright, the same shape at every height of its span.
#[derive(Debug, Clone, PartialEq)]
enum Section {
    /// An axis-aligned rectangle.
    Rect {
        min: FloorPoint,
        max: FloorPoint,
    },
    Disc {
        centre: FloorPoint,
        radius_m: f64,
    },
    /// A simple polygon (a prism component, a fence wall's footprint).
    Polygon(Vec<FloorPoint>),
}

/// One solid a body part can be pressed against: a cross-section from `z_m[0]` to
/// `z_m[1]` up.
#[derive(Debug, Clone)]
pub struct FixedSurface {
    pub name: String,
    section: Section,
    z_m: [f64; 2],
    /// The section's bounding rectangle: a box farther from it is farther still.
    bounds: [FloorPoint; 2],
}

impl FixedSurface {
    fn new(name: String, section: Section, z_m: [f64; 2]) -> FixedSurface {
        let bounds = match &section {
            Section::Rect { min, max } => [*min, *max],
            Section::Disc { centre, radius_m } => {
                [[centre[0] - radius_m, centre[1] - radius_m], [centre[0] + radius_m, centre[1] + radius_m]]
            }
            Section::Polygon(poly) => {
                let r = crate::geometry::bounding_rect(poly);
                [r.min, r.max]
            }
        };
        FixedSurface { name, section, z_m, bounds }
    }
}

/// The fixed surfaces of a cell.
#[derive(Default, Clone)]
pub struct FixedSurfaces {
    pub surfaces: Vec<FixedSurface>,
}

impl std::fmt::Debug for FixedSurfaces {
    /// The names: the shapes say little printed.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.surfaces.iter().map(|s| &s.name)).finish()
    }
}

/// The nearest fixed surface to where a point is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceHit {
    /// Index into [`FixedSurfaces::surfaces`].
    pub surface: usize,
    /// Distance from the point's box, m.
    pub distance_m: f64,
}

impl FixedSurfaces {
    pub fn from_components(components: &[Component]) -> FixedSurfaces {
        let mut s = FixedSurfaces::default();
        for c in components {
            s.add_component(c);
        }
        s
    }

    pub fn add_component(&mut self, c: &Component) {
        let (section, z_m) = match &c.shape {
            ComponentShape::Cuboid(b) => (
                Section::Rect { min: [b.min_m[0], b.min_m[1]], max: [b.max_m[0], b.max_m[1]] },
                [b.min_m[2], b.max_m[2]],
            ),
            ComponentShape::Cylinder(cy) => {
                (Section::Disc { centre: cy.center_m, radius_m: cy.radius_m }, [0.0, cy.height_m])
            }
            ComponentShape::Prism { polygon, height_m } => (Section::Polygon(polygon.clone()), [0.0, *height_m]),
        };
        self.surfaces.push(FixedSurface::new(c.name.clone(), section, z_m));
    }

    /// A wall of `height_m` and `thickness_m` along a floor polyline (a fence): one
    /// solid per segment.
    pub fn add_wall(&mut self, name: &str, points: &[FloorPoint], height_m: f64, thickness_m: f64) {
        for w in points.windows(2) {
            let (a, b) = (w[0], w[1]);
            let along = [b[0] - a[0], b[1] - a[1]];
            let len = (along[0] * along[0] + along[1] * along[1]).sqrt();
            if len <= 0.0 {
                continue;
            }
            let h = thickness_m / 2.0;
            let normal = [-along[1] / len * h, along[0] / len * h];
            let corners = vec![
                [a[0] + normal[0], a[1] + normal[1]],
                [b[0] + normal[0], b[1] + normal[1]],
                [b[0] - normal[0], b[1] - normal[1]],
                [a[0] - normal[0], a[1] - normal[1]],
            ];
            self.surfaces.push(FixedSurface::new(name.to_string(), Section::Polygon(corners), [0.0, height_m]));
        }
    }

    /// The nearest surface within `max_m` of the box from `lo` to `hi`, and how far
    /// (exactly: both are upright prisms, so the distance is the floor distance of their
    /// sections and the height gap of their spans, put together). A box that overlaps a
    /// solid (the robot passing through a component: a layout error) is at distance 0,
    /// the clamping side. Surfaces before index `first` are skipped.
    pub fn nearest_to_box(&self, first: usize, lo: &Point3<f64>, hi: &Point3<f64>, max_m: f64) -> Option<SurfaceHit> {
        let mut best: Option<SurfaceHit> = None;
        for (i, s) in self.surfaces.iter().enumerate().skip(first) {
            let dz = (s.z_m[0] - hi.z).max(lo.z - s.z_m[1]).max(0.0);
            let [bmin, bmax] = s.bounds;
            let bx = (bmin[0] - hi.x).max(lo.x - bmax[0]).max(0.0);
            let by = (bmin[1] - hi.y).max(lo.y - bmax[1]).max(0.0);
            if bx * bx + by * by + dz * dz > max_m * max_m {
                continue;
            }
            let dxy = section_distance(&s.section, [lo.x, lo.y], [hi.x, hi.y]);
            let d = (dxy * dxy + dz * dz).sqrt();
            if d <= max_m && best.is_none_or(|b| d < b.distance_m) {
                best = Some(SurfaceHit { surface: i, distance_m: d });
            }
        }
        best
    }
}

/// Floor distance from the rectangle `lo`–`hi` to a section (0 where they overlap).
fn section_distance(section: &Section, lo: FloorPoint, hi: FloorPoint) -> f64 {
    let to_rect = |p: FloorPoint| {
        let dx = (lo[0] - p[0]).max(p[0] - hi[0]).max(0.0);
        let dy = (lo[1] - p[1]).max(p[1] - hi[1]).max(0.0);
        (dx * dx + dy * dy).sqrt()
    };
    match section {
        Section::Rect { min, max } => {
            let dx = (min[0] - hi[0]).max(lo[0] - max[0]).max(0.0);
            let dy = (min[1] - hi[1]).max(lo[1] - max[1]).max(0.0);
            (dx * dx + dy * dy).sqrt()
        }
        Section::Disc { centre, radius_m } => (to_rect(*centre) - radius_m).max(0.0),
        Section::Polygon(poly) => {
            let corners = [lo, [hi[0], lo[1]], hi, [lo[0], hi[1]]];
            let n = poly.len();
            let edges = || (0..n).map(|k| (poly[k], poly[(k + 1) % n]));
            let overlap = poly.iter().any(|&p| to_rect(p) == 0.0)
                || point_in_polygon(lo, poly)
                || edges().any(|(a, b)| (0..4).any(|k| segments_intersect(a, b, corners[k], corners[(k + 1) % 4])));
            if overlap {
                return 0.0;
            }
            // Apart, two convex pieces (the rectangle, an edge) are nearest at an end
            // of one of them.
            let to_vertices = poly.iter().map(|&p| to_rect(p)).fold(f64::INFINITY, f64::min);
            let to_edges = edges()
                .flat_map(|(a, b)| corners.iter().map(move |&c| point_segment_distance(c, a, b)))
                .fold(f64::INFINITY, f64::min);
            to_vertices.min(to_edges)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cell::{BoxSpec, CylinderSpec};

    #[test]
    fn boxes_find_the_nearest_box_cylinder_prism_and_wall() {
        let comps = vec![
            Component {
                name: "table".into(),
                shape: ComponentShape::Cuboid(BoxSpec { min_m: [0.0, 0.0, 0.0], max_m: [1.0, 1.0, 0.8] }),
            },
            Component {
                name: "pillar".into(),
                shape: ComponentShape::Cylinder(CylinderSpec { center_m: [3.0, 0.0], radius_m: 0.2, height_m: 2.0 }),
            },
            Component {
                name: "l".into(),
                shape: ComponentShape::Prism {
                    polygon: vec![[5.0, 0.0], [7.0, 0.0], [7.0, 1.0], [6.0, 1.0], [6.0, 2.0], [5.0, 2.0]],
                    height_m: 1.0,
                },
            },
        ];
        let mut s = FixedSurfaces::from_components(&comps);
        // A 0.1 m cube whose bottom is 0.1 m over the table top.
        let near = |s: &FixedSurfaces, lo: [f64; 3], hi: [f64; 3], max: f64| {
            s.nearest_to_box(0, &Point3::from(lo), &Point3::from(hi), max)
        };
        let hit = near(&s, [0.45, 0.45, 0.9], [0.55, 0.55, 1.0], 1.0).unwrap();
        assert_eq!(s.surfaces[hit.surface].name, "table");
        assert!((hit.distance_m - 0.1).abs() < 1e-9, "{hit:?}");
        // Beside the pillar: from x = 2.0 to the cylinder's face at 2.8.
        let hit = near(&s, [1.9, -0.05, 0.95], [2.0, 0.05, 1.05], 2.0).unwrap();
        assert_eq!(s.surfaces[hit.surface].name, "pillar");
        assert!((hit.distance_m - 0.8).abs() < 1e-6, "{hit:?}");
        // Over the notch of the L the nearest solid is its arm beside it (0.5 m off
        // in y, 0.2 m up): not within 0.3 m; over the arm it is 0.2 m down.
        assert!(near(&s, [6.5, 1.5, 1.2], [6.5, 1.5, 1.2], 0.3).is_none());
        let hit = near(&s, [5.5, 1.5, 1.2], [5.5, 1.5, 1.2], 1.0).unwrap();
        assert!((hit.distance_m - 0.2).abs() < 1e-9, "{hit:?}");
        // Nothing farther than asked for; a box reaching into a solid is at 0.
        assert!(near(&s, [0.45, 0.45, 0.9], [0.55, 0.55, 1.0], 0.05).is_none());
        assert_eq!(near(&s, [0.9, 0.9, 0.7], [1.1, 1.1, 0.9], 1.0).map(|h| h.distance_m), Some(0.0));
        s.add_wall("fence", &[[0.0, -1.0], [1.0, -1.0]], 1.4, 0.05);
        let hit = s.nearest_to_box(3, &Point3::new(0.5, -0.5, 1.0), &Point3::new(0.5, -0.5, 1.0), 1.0).unwrap();
        // A rectangle overlapping the L's notch corner, none of its vertices inside.
        assert_eq!(near(&s, [5.8, 0.8, 0.5], [6.2, 1.2, 0.6], 1.0).map(|h| h.distance_m), Some(0.0));
        assert_eq!(s.surfaces[hit.surface].name, "fence");
        assert!((hit.distance_m - 0.475).abs() < 1e-9);
        // Over the fence's top by 0.1 m and 0.475 m beside it.
        let hit = s.nearest_to_box(3, &Point3::new(0.5, -0.5, 1.5), &Point3::new(0.5, -0.5, 1.5), 1.0).unwrap();
        assert!((hit.distance_m - (0.475f64.powi(2) + 0.1f64.powi(2)).sqrt()).abs() < 1e-9);
    }
}
