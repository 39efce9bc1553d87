//! Contact type (docs/risk-model.md §5): a moving robot point clamps a body region when a fixed
//! surface lies ahead of it, along its direction of motion, within the ISO 13854
//! minimum gap of that region plus the point's travel until it stops. Otherwise the
//! contact is transient (the person can recoil).
//!
//! Fixed surfaces are the workstation components, physical barriers (walls of their
//! height) and, for thighs and lower legs, the floor when the point moves downwards.
//! Clamping between two robot links is not modelled.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::query::{PointQuery, Ray};
use parry3d_f64::shape::{Cuboid, Cylinder, SharedShape, TriMesh};

use crate::cell::{Component, ComponentShape};
use crate::geometry::{FloorPoint, triangulate_polygon};

/// One solid a body part can be pressed against.
#[derive(Clone)]
pub struct FixedSurface {
    pub name: String,
    pose: Isometry3<f64>,
    shape: SharedShape,
    /// The solid's bounding box, for skipping it without a ray cast.
    aabb: Aabb,
}

impl FixedSurface {
    fn new(name: String, pose: Isometry3<f64>, shape: SharedShape) -> FixedSurface {
        let aabb = shape.compute_aabb(&pose);
        FixedSurface { name, pose, shape, aabb }
    }
}

/// The fixed surfaces of a cell, for ray casts.
#[derive(Default, Clone)]
pub struct FixedSurfaces {
    pub surfaces: Vec<FixedSurface>,
}

impl std::fmt::Debug for FixedSurfaces {
    /// The names: the shapes are parry's and say little printed.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.surfaces.iter().map(|s| &s.name)).finish()
    }
}

/// The nearest fixed surface ahead of a point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceHit {
    /// Index into [`FixedSurfaces::surfaces`].
    pub surface: usize,
    /// Distance along the motion, m.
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
        let (pose, shape) = match &c.shape {
            ComponentShape::Cuboid(b) => {
                let half =
                    Vector3::new(b.max_m[0] - b.min_m[0], b.max_m[1] - b.min_m[1], b.max_m[2] - b.min_m[2]) / 2.0;
                let centre = Vector3::new(b.min_m[0], b.min_m[1], b.min_m[2]) + half;
                (
                    Isometry3::from_parts(Translation3::from(centre), UnitQuaternion::identity()),
                    SharedShape::new(Cuboid::new(half)),
                )
            }
            ComponentShape::Cylinder(cy) => {
                // parry's cylinder axis is y: turn it upright.
                let pose = Isometry3::from_parts(
                    Translation3::new(cy.center_m[0], cy.center_m[1], cy.height_m / 2.0),
                    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
                );
                (pose, SharedShape::new(Cylinder::new(cy.height_m / 2.0, cy.radius_m)))
            }
            ComponentShape::Prism { polygon, height_m } => (Isometry3::identity(), prism_mesh(polygon, 0.0, *height_m)),
        };
        self.surfaces.push(FixedSurface::new(c.name.clone(), pose, shape));
    }

    /// A wall of `height_m` and `thickness_m` along a floor polyline (a fence).
    pub fn add_wall(&mut self, name: &str, points: &[FloorPoint], height_m: f64, thickness_m: f64) {
        for w in points.windows(2) {
            let (a, b) = (Vector3::new(w[0][0], w[0][1], 0.0), Vector3::new(w[1][0], w[1][1], 0.0));
            let along = b - a;
            let len = along.norm();
            if len <= 0.0 {
                continue;
            }
            let yaw = along.y.atan2(along.x);
            let centre = (a + b) / 2.0 + Vector3::new(0.0, 0.0, height_m / 2.0);
            let pose =
                Isometry3::from_parts(Translation3::from(centre), UnitQuaternion::from_euler_angles(0.0, 0.0, yaw));
            let half = Vector3::new(len / 2.0, thickness_m / 2.0, height_m / 2.0);
            self.surfaces.push(FixedSurface::new(name.to_string(), pose, SharedShape::new(Cuboid::new(half))));
        }
    }

    /// The nearest surface hit by the ray from `origin` along the unit `direction`
    /// within `max_m`. A point already inside a solid (the robot passing through a
    /// component: a layout error) gets the distance to where the ray leaves it, so such
    /// contacts lean towards clamping, the conservative side.
    /// Surfaces before index `first` are skipped.
    pub fn nearest_ahead(
        &self,
        first: usize,
        origin: &Point3<f64>,
        direction: &Vector3<f64>,
        max_m: f64,
    ) -> Option<SurfaceHit> {
        let ray = Ray::new(*origin, *direction);
        let mut best: Option<SurfaceHit> = None;
        for (i, s) in self.surfaces.iter().enumerate().skip(first) {
            // A solid farther than `max_m` from the origin cannot be hit within it.
            if s.aabb.distance_to_local_point(origin, true) > max_m {
                continue;
            }
            if let Some(toi) = s.shape.cast_ray(&s.pose, &ray, max_m, false)
                && best.is_none_or(|b| toi < b.distance_m)
            {
                best = Some(SurfaceHit { surface: i, distance_m: toi });
            }
        }
        best
    }
}

/// A closed triangle mesh of a vertical prism over a simple polygon.
fn prism_mesh(polygon: &[FloorPoint], z0: f64, z1: f64) -> SharedShape {
    let n = polygon.len() as u32;
    let mut vertices = Vec::with_capacity(2 * polygon.len());
    for z in [z0, z1] {
        vertices.extend(polygon.iter().map(|p| Point3::new(p[0], p[1], z)));
    }
    let mut indices = Vec::new();
    for t in triangulate_polygon(polygon) {
        let t = [t[0] as u32, t[1] as u32, t[2] as u32];
        indices.push([t[0], t[2], t[1]]);
        indices.push([t[0] + n, t[1] + n, t[2] + n]);
    }
    for i in 0..n {
        let j = (i + 1) % n;
        indices.push([i, j, j + n]);
        indices.push([i, j + n, i + n]);
    }
    match TriMesh::new(vertices, indices) {
        Ok(mesh) => SharedShape::new(mesh),
        // A validated simple polygon always meshes; keep a degenerate cuboid otherwise.
        Err(_) => SharedShape::new(Cuboid::new(Vector3::zeros())),
    }
}

/// Distance along a downward motion to the floor, m (`None` when not moving down).
pub fn floor_ahead(origin: &Point3<f64>, direction: &Vector3<f64>) -> Option<f64> {
    (direction.z < -1e-9).then(|| origin.z.max(0.0) / -direction.z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cell::{BoxSpec, CylinderSpec};

    #[test]
    fn rays_find_boxes_cylinders_prisms_and_walls() {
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
        let down = -Vector3::z();
        let hit = s.nearest_ahead(0, &Point3::new(0.5, 0.5, 0.9), &down, 1.0).unwrap();
        assert_eq!(s.surfaces[hit.surface].name, "table");
        assert!((hit.distance_m - 0.1).abs() < 1e-9);
        let hit = s.nearest_ahead(0, &Point3::new(2.0, 0.0, 1.0), &Vector3::x(), 2.0).unwrap();
        assert!((hit.distance_m - 0.8).abs() < 1e-9, "{hit:?}");
        // Above the notch of the L there is nothing; above its arm there is.
        assert!(s.nearest_ahead(0, &Point3::new(6.5, 1.5, 1.2), &down, 1.0).is_none());
        let hit = s.nearest_ahead(0, &Point3::new(5.5, 1.5, 1.2), &down, 1.0).unwrap();
        assert!((hit.distance_m - 0.2).abs() < 1e-9);
        s.add_wall("fence", &[[0.0, -1.0], [1.0, -1.0]], 1.4, 0.05);
        let hit = s.nearest_ahead(0, &Point3::new(0.5, -0.5, 1.0), &-Vector3::y(), 1.0).unwrap();
        assert_eq!(s.surfaces[hit.surface].name, "fence");
        assert!((hit.distance_m - 0.475).abs() < 1e-9);
        assert!(s.nearest_ahead(0, &Point3::new(0.5, -0.5, 1.5), &-Vector3::y(), 1.0).is_none());
        assert_eq!(floor_ahead(&Point3::new(0.0, 0.0, 0.3), &down), Some(0.3));
        assert_eq!(floor_ahead(&Point3::new(0.0, 0.0, 0.3), &Vector3::x()), None);
    }
}
