//! Clearance of the arm's geometry from the components and the floor along the whole
//! interpolated path (docs/generate.md, "Motion").
//!
//! Each link's collision geometry — the triangle mesh the scene samples its surface
//! points on — is split into its connected pieces (one per URDF primitive or mesh),
//! and each piece is replaced by its convex hull, which contains it. The components
//! of a generated cell are boxes and upright cylinders, also convex, so parry's GJK
//! distance between the two is exact. The path is sampled so that no point of the arm
//! moves more than [`PATH_STEP_M`] between samples: a point between two samples is
//! then within half a step of one of them, and a clearance of [`MIN_CLEARANCE_M`] plus
//! half a step at every sample leaves at least [`MIN_CLEARANCE_M`] everywhere on the
//! path, between the samples included.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use parry3d_f64::bounding_volume::{Aabb, BoundingVolume};
use parry3d_f64::shape::{ConvexPolyhedron, Cuboid, Cylinder, Shape};

use super::layout::{Part, Rect, Shape as PartShape};
use riskrl_core::kinematics::{JointMap, link_poses};
use riskrl_core::robot::{JointKind, Robot};
use riskrl_core::trajectory::JointPath;

/// Largest distance any point of the arm moves between two samples of the path, m.
pub(super) const PATH_STEP_M: f64 = 0.02;

/// Smallest gap left between the arm and a component or the floor anywhere on the
/// path, m: a program that brushes a table top is no program.
pub(super) const MIN_CLEARANCE_M: f64 = 0.01;

/// Most samples of one path: a path that needs more moves absurdly fast.
const MAX_SAMPLES: usize = 200_000;

/// The arm's geometry as convex pieces, and how far each joint can swing a point.
pub(super) struct ArmGeometry {
    /// Convex hull of each connected piece of a link's collision mesh, with its link.
    pieces: Vec<(usize, ConvexPolyhedron)>,
    /// Per URDF joint: an upper bound of the distance from the joint's origin to any
    /// point of the links it moves, m (a revolute joint turning by Δq moves no point
    /// further than Δq times it).
    lever_m: Vec<f64>,
    /// The link the arm is mounted by, which sits on its mount.
    root: usize,
}

impl ArmGeometry {
    pub(super) fn new(robot: &Robot) -> ArmGeometry {
        let mut pieces = Vec::new();
        for (l, link) in robot.links.iter().enumerate() {
            for vertices in connected_pieces(&link.surface) {
                if let Some(hull) = ConvexPolyhedron::from_convex_hull(&vertices) {
                    pieces.push((l, hull));
                }
            }
        }
        // reach[l]: the farthest a point of link l or of the links below it lies from
        // l's frame origin, along the chain of joint offsets (links in root-first order).
        let mut reach: Vec<f64> = robot.links.iter().map(|l| l.surface.radius()).collect();
        for &j in robot.order.iter().rev() {
            let joint = &robot.joints[j];
            let below = joint.origin.translation.vector.norm() + reach[joint.child];
            reach[joint.parent] = reach[joint.parent].max(below);
        }
        let lever_m = robot.joints.iter().map(|j| reach[j.child]).collect();
        ArmGeometry { pieces, lever_m, root: robot.root }
    }
}

/// The vertices of each connected piece of a mesh (triangles sharing a vertex).
fn connected_pieces(mesh: &riskrl_core::mesh::TriMesh) -> Vec<Vec<Point3<f64>>> {
    let n = mesh.vertices.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(parent: &mut [usize], mut v: usize) -> usize {
        while parent[v] != v {
            parent[v] = parent[parent[v]];
            v = parent[v];
        }
        v
    }
    for t in &mesh.triangles {
        let a = root(&mut parent, t[0] as usize);
        for &other in &t[1..] {
            let b = root(&mut parent, other as usize);
            parent[b] = a;
        }
    }
    let mut pieces: std::collections::BTreeMap<usize, Vec<Point3<f64>>> = Default::default();
    for v in 0..n {
        let r = root(&mut parent, v);
        pieces.entry(r).or_default().push(mesh.vertices[v]);
    }
    pieces.into_values().filter(|p| p.len() >= 4).collect()
}

/// One convex solid the arm must keep clear of.
struct Obstacle {
    name: String,
    pose: Isometry3<f64>,
    shape: Box<dyn Shape>,
    aabb: Aabb,
    /// The robot's own mount, on which its root link stands.
    mount: bool,
}

/// The components of a generated cell, and the floor.
pub(super) struct Obstacles(Vec<Obstacle>);

impl Obstacles {
    /// `parts[mount]` is the robot's mount.
    pub(super) fn new(parts: &[Part], mount: usize) -> Obstacles {
        let mut list: Vec<Obstacle> = parts
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let r = p.rect;
                let (pose, shape): (Isometry3<f64>, Box<dyn Shape>) = match p.shape {
                    PartShape::Box | PartShape::Polygon => {
                        let half = Vector3::new((r.x1 - r.x0) / 2.0, (r.y1 - r.y0) / 2.0, p.top_m / 2.0);
                        let centre = Translation3::new((r.x0 + r.x1) / 2.0, (r.y0 + r.y1) / 2.0, p.top_m / 2.0);
                        (Isometry3::from_parts(centre, UnitQuaternion::identity()), Box::new(Cuboid::new(half)))
                    }
                    PartShape::Cylinder => {
                        // parry's cylinder axis is y: turn it upright.
                        let centre = Translation3::new((r.x0 + r.x1) / 2.0, (r.y0 + r.y1) / 2.0, p.top_m / 2.0);
                        let upright = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2);
                        (
                            Isometry3::from_parts(centre, upright),
                            Box::new(Cylinder::new(p.top_m / 2.0, (r.x1 - r.x0) / 2.0)),
                        )
                    }
                };
                let aabb = shape.compute_aabb(&pose);
                Obstacle { name: p.name.clone(), pose, shape, aabb, mount: i == mount }
            })
            .collect();
        // The floor: a slab under z = 0, wider than any cell.
        let floor_pose = Isometry3::translation(0.0, 0.0, -0.5);
        let floor: Box<dyn Shape> = Box::new(Cuboid::new(Vector3::new(1.0e3, 1.0e3, 0.5)));
        let aabb = floor.compute_aabb(&floor_pose);
        list.push(Obstacle { name: "the floor".into(), pose: floor_pose, shape: floor, aabb, mount: false });
        Obstacles(list)
    }
}

/// The arm on its base, for placing it at joint values.
pub(super) struct ArmPose<'a> {
    pub robot: &'a Robot,
    pub base: Isometry3<f64>,
    pub map: &'a JointMap,
    pub geometry: &'a ArmGeometry,
}

/// What a path sweep found.
pub(super) struct Sweep {
    /// The fastest any point of the arm's geometry moves, m/s (a rigid link's points
    /// move at convex combinations of its hull's vertex velocities).
    pub peak_point_speed_mps: f64,
    /// The floor rectangle the arm's pieces cover over the path.
    pub footprint: Rect,
}

impl ArmPose<'_> {
    fn poses(&self, q: &[f64], all: &mut [f64], out: &mut [Isometry3<f64>]) {
        self.map.fill(self.robot, q, all);
        link_poses(self.robot, &self.base, all, out);
    }

    /// Whether the arm at link poses `poses` keeps `required_m` from every obstacle;
    /// `Err` names the link and the obstacle that come closer.
    fn clear(&self, poses: &[Isometry3<f64>], obstacles: &Obstacles, required_m: f64) -> Result<(), String> {
        for (link, piece) in &self.geometry.pieces {
            let pose = poses[*link];
            // The hull's own box turned with it: looser than the hull's box, cheaper.
            let aabb = piece.local_aabb().transform_by(&pose).loosened(required_m);
            for o in &obstacles.0 {
                if (o.mount && *link == self.geometry.root) || !aabb.intersects(&o.aabb) {
                    continue;
                }
                let d = parry3d_f64::query::distance(&pose, piece, &o.pose, &*o.shape).unwrap_or(0.0);
                if d < required_m {
                    return Err(format!(
                        "{} comes within {:.3} m of {} (at least {:.3} m needed)",
                        self.robot.links[*link].name, d, o.name, required_m
                    ));
                }
            }
        }
        Ok(())
    }

    /// The largest speed of any point of the arm per unit of progress along the
    /// joint-space line from `a` to `b` (max |dp/ds| for s from 0 to 1), m, over 32
    /// pieces of the line: the vertices of the arm's hulls bound every point.
    pub(super) fn point_rate_m(&self, a: &[f64], b: &[f64]) -> f64 {
        const PIECES: usize = 32;
        let mut all = vec![0.0; self.robot.joints.len()];
        let mut poses = vec![Isometry3::identity(); self.robot.links.len()];
        let mut last: Vec<Point3<f64>> = Vec::new();
        let mut peak: f64 = 0.0;
        for k in 0..=PIECES {
            let f = k as f64 / PIECES as f64;
            let q: Vec<f64> = a.iter().zip(b).map(|(x, y)| x + f * (y - x)).collect();
            self.poses(&q, &mut all, &mut poses);
            let here: Vec<Point3<f64>> = self
                .geometry
                .pieces
                .iter()
                .flat_map(|(l, piece)| piece.points().iter().map(|v| poses[*l] * v))
                .collect();
            for (p, before) in here.iter().zip(&last) {
                peak = peak.max((p - before).norm() * PIECES as f64);
            }
            last = here;
        }
        peak
    }

    /// The arm at joint values `q` (trajectory columns) is clear of `obstacles` by the
    /// clearance a path sample needs.
    pub(super) fn pose_clear(&self, q: &[f64], obstacles: &Obstacles) -> Result<(), String> {
        let mut all = vec![0.0; self.robot.joints.len()];
        let mut poses = vec![Isometry3::identity(); self.robot.links.len()];
        self.poses(q, &mut all, &mut poses);
        self.clear(&poses, obstacles, MIN_CLEARANCE_M + PATH_STEP_M / 2.0)
    }

    /// Samples `path` from end to end so that no point of the arm moves more than
    /// [`PATH_STEP_M`] between samples, and checks the clearance at each.
    pub(super) fn sweep(&self, path: &JointPath, obstacles: &Obstacles) -> Result<Sweep, String> {
        let rates = path.rates();
        let columns = &self.map.columns;
        let mut all = vec![0.0; self.robot.joints.len()];
        let mut poses = vec![Isometry3::identity(); self.robot.links.len()];
        let mut row = vec![0.0; path.joint_count()];
        let required = MIN_CLEARANCE_M + PATH_STEP_M / 2.0;
        let mut footprint: Option<Rect> = None;
        let mut last: Vec<Point3<f64>> = Vec::new();
        let mut peak: f64 = 0.0;
        let mut samples = 0usize;
        let times = path.waypoint_times();
        for i in 0..times.len() - 1 {
            // An upper bound of any point's speed on this interval: Σ |q̇_j| · lever_j.
            let speed_bound: f64 = columns
                .iter()
                .enumerate()
                .map(|(c, &j)| {
                    let lever = match self.robot.joints[j].kind {
                        JointKind::Prismatic => 1.0,
                        _ => self.geometry.lever_m[j],
                    };
                    rates[c].interval_speed[i] * lever
                })
                .sum();
            let (t0, t1) = (times[i], times[i + 1]);
            let steps = ((speed_bound * (t1 - t0) / PATH_STEP_M).ceil() as usize).max(1);
            samples += steps;
            if samples > MAX_SAMPLES {
                return Err(format!("the path needs more than {MAX_SAMPLES} samples to check"));
            }
            // Every interval's samples start after its first time, but the path's first.
            let first = usize::from(i > 0);
            for s in first..=steps {
                let t = t0 + (t1 - t0) * s as f64 / steps as f64;
                path.sample(t, &mut row);
                self.poses(&row, &mut all, &mut poses);
                self.clear(&poses, obstacles, required).map_err(|why| format!("at t = {t:.3} s, {why}"))?;
                let dt = (t1 - t0) / steps as f64;
                let mut k = 0;
                for (link, piece) in &self.geometry.pieces {
                    let pose = poses[*link];
                    for v in piece.points() {
                        let w = pose * v;
                        if let Some(before) = last.get(k) {
                            peak = peak.max((w - before).norm() / dt);
                        }
                        if k < last.len() {
                            last[k] = w;
                        } else {
                            last.push(w);
                        }
                        k += 1;
                        let r = Rect { x0: w.x, y0: w.y, x1: w.x, y1: w.y };
                        footprint = Some(footprint.map_or(r, |f| f.union(&r)));
                    }
                }
            }
        }
        let footprint = footprint.ok_or("the arm has no geometry")?;
        Ok(Sweep { peak_point_speed_mps: peak, footprint })
    }
}
