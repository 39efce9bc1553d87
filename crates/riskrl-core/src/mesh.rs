//! Triangle meshes of link geometry: mesh files (STL, OBJ, COLLADA through
//! `mesh-loader`) and tessellated URDF primitives.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use nalgebra::{Isometry3, Point3};

/// A triangle soup in some frame, metres.
#[derive(Debug, Clone, Default)]
pub struct TriMesh {
    pub vertices: Vec<Point3<f64>>,
    pub triangles: Vec<[u32; 3]>,
}

impl TriMesh {
    /// Appends `other`, moved by `pose` and scaled per axis (scale applies first,
    /// in the geometry's own frame, as URDF's `<mesh scale>` does).
    pub fn append(&mut self, other: &TriMesh, pose: &Isometry3<f64>, scale: [f64; 3]) {
        let base = self.vertices.len() as u32;
        self.vertices
            .extend(other.vertices.iter().map(|v| pose * Point3::new(v.x * scale[0], v.y * scale[1], v.z * scale[2])));
        self.triangles.extend(other.triangles.iter().map(|t| [t[0] + base, t[1] + base, t[2] + base]));
    }

    /// Area of triangle `i`, m².
    pub fn triangle_area(&self, i: usize) -> f64 {
        let [a, b, c] = self.corners(i);
        (b - a).cross(&(c - a)).norm() / 2.0
    }

    pub fn corners(&self, i: usize) -> [Point3<f64>; 3] {
        let t = self.triangles[i];
        [self.vertices[t[0] as usize], self.vertices[t[1] as usize], self.vertices[t[2] as usize]]
    }

    pub fn area(&self) -> f64 {
        (0..self.triangles.len()).map(|i| self.triangle_area(i)).sum()
    }

    /// Largest distance of a vertex from the frame's origin, m (0 when empty).
    pub fn radius(&self) -> f64 {
        self.scaled_radius([1.0; 3])
    }

    /// [`TriMesh::radius`] of the mesh scaled per axis as [`TriMesh::append`] scales it.
    pub fn scaled_radius(&self, scale: [f64; 3]) -> f64 {
        self.vertices.iter().map(|v| (v.x * scale[0]).hypot(v.y * scale[1]).hypot(v.z * scale[2])).fold(0.0, f64::max)
    }
}

/// Segments used to tessellate round primitives: 24 around keeps the polygon within
/// 0.9 % of the true radius, well under a grid cell for robot-sized links.
const ROUND_SEGMENTS: usize = 24;

/// A box of edge lengths `size` centred on the origin.
pub fn tessellate_box(size: [f64; 3]) -> TriMesh {
    let h = [size[0] / 2.0, size[1] / 2.0, size[2] / 2.0];
    let vertices = (0..8)
        .map(|i| {
            Point3::new(
                if i & 1 == 0 { -h[0] } else { h[0] },
                if i & 2 == 0 { -h[1] } else { h[1] },
                if i & 4 == 0 { -h[2] } else { h[2] },
            )
        })
        .collect();
    let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
    let triangles = quads.iter().flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]).collect();
    TriMesh { vertices, triangles }
}

/// A cylinder along z, centred on the origin (URDF convention), with end caps.
pub fn tessellate_cylinder(radius: f64, length: f64) -> TriMesh {
    let mut m = TriMesh::default();
    let n = ROUND_SEGMENTS as u32;
    for &z in &[-length / 2.0, length / 2.0] {
        for k in 0..n {
            let a = std::f64::consts::TAU * k as f64 / n as f64;
            m.vertices.push(Point3::new(radius * a.cos(), radius * a.sin(), z));
        }
    }
    m.vertices.push(Point3::new(0.0, 0.0, -length / 2.0));
    m.vertices.push(Point3::new(0.0, 0.0, length / 2.0));
    let (bottom, top) = (2 * n, 2 * n + 1);
    for k in 0..n {
        let k1 = (k + 1) % n;
        m.triangles.push([k, k1, n + k1]);
        m.triangles.push([k, n + k1, n + k]);
        m.triangles.push([bottom, k1, k]);
        m.triangles.push([top, n + k, n + k1]);
    }
    m
}

/// A sphere as a UV mesh; a capsule when `cylinder_length > 0` (the two hemispheres
/// pulled apart along z).
pub fn tessellate_sphere(radius: f64, cylinder_length: f64) -> TriMesh {
    let mut m = TriMesh::default();
    let rings = ROUND_SEGMENTS / 2;
    let n = ROUND_SEGMENTS;
    // Ring 0 and ring `rings` are the poles; the equator is duplicated for a capsule.
    let mut ring_z = Vec::new();
    for r in 0..=rings {
        let polar = std::f64::consts::PI * r as f64 / rings as f64;
        let offset = if r <= rings / 2 { cylinder_length / 2.0 } else { -cylinder_length / 2.0 };
        ring_z.push((polar, offset));
        if r == rings / 2 && cylinder_length > 0.0 {
            ring_z.push((polar, -cylinder_length / 2.0));
        }
    }
    for (polar, offset) in &ring_z {
        for k in 0..n {
            let a = std::f64::consts::TAU * k as f64 / n as f64;
            m.vertices.push(Point3::new(
                radius * polar.sin() * a.cos(),
                radius * polar.sin() * a.sin(),
                radius * polar.cos() + offset,
            ));
        }
    }
    for r in 0..ring_z.len() - 1 {
        for k in 0..n {
            let k1 = (k + 1) % n;
            let (a, b) = ((r * n + k) as u32, (r * n + k1) as u32);
            let (c, d) = (((r + 1) * n + k) as u32, ((r + 1) * n + k1) as u32);
            m.triangles.push([a, c, d]);
            m.triangles.push([a, d, b]);
        }
    }
    // Degenerate triangles at the poles have zero area and so are never sampled.
    m
}

/// Loads each mesh file once, however many links use it.
#[derive(Default)]
pub struct MeshCache {
    meshes: HashMap<PathBuf, Arc<TriMesh>>,
    bytes_read: u64,
}

impl MeshCache {
    /// The files read so far, sorted.
    pub fn paths(&self) -> Vec<PathBuf> {
        let mut p: Vec<PathBuf> = self.meshes.keys().cloned().collect();
        p.sort();
        p
    }

    /// The mesh in `path`, read on first use. `budget_bytes` caps the total size of
    /// mesh files one cell may make us read.
    pub fn get(&mut self, path: &Path, budget_bytes: u64) -> Result<Arc<TriMesh>, String> {
        if let Some(m) = self.meshes.get(path) {
            return Ok(m.clone());
        }
        let size = crate::files::regular_file_len(path, "mesh")?;
        if self.bytes_read.saturating_add(size) > budget_bytes {
            return Err(format!(
                "mesh {} would take the mesh files read over the budget of {budget_bytes} bytes (raise `budget.max_mesh_bytes` if you mean it)",
                path.display()
            ));
        }
        let bytes = crate::files::read_capped(path, "mesh", budget_bytes - self.bytes_read)?;
        self.bytes_read += bytes.len() as u64;
        let mesh = Arc::new(parse_mesh(&bytes, path)?);
        self.meshes.insert(path.to_path_buf(), mesh.clone());
        Ok(mesh)
    }
}

/// The mesh formats riskrl reads, by file extension.
const MESH_FORMATS: &str = ".stl, .obj and .dae (COLLADA)";

/// Parses mesh bytes; the format comes from the extension.
pub fn parse_mesh(bytes: &[u8], path: &Path) -> Result<TriMesh, String> {
    let Some(ext) = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase) else {
        return Err(format!(
            "mesh {} has no file extension, which tells its format: riskrl reads {MESH_FORMATS}",
            path.display()
        ));
    };
    let loader = mesh_loader::Loader::default();
    let mut up_axis = UpAxis::Z;
    let scene = match ext.as_str() {
        "stl" => match stl_kind(bytes, path)? {
            StlKind::Ascii => loader.load_stl_from_slice(bytes, path),
            // Many binary STL files start their free-form 80-byte header with "solid",
            // which makes mesh-loader's sniffing read them as ASCII: blank it.
            StlKind::Binary => {
                let mut copy = bytes.to_vec();
                copy[..5].copy_from_slice(b"\0\0\0\0\0");
                loader.load_stl_from_slice(&copy, path)
            }
        },
        "dae" => {
            up_axis = collada_up_axis(bytes, path)?;
            loader.load_collada_from_slice(bytes, path)
        }
        "obj" => {
            check_obj_indices(bytes, path)?;
            loader.load_obj_from_slice(bytes, path)
        }
        other => {
            return Err(format!(
                "mesh {}: the format `.{}` is not supported (riskrl reads {MESH_FORMATS})",
                path.display(),
                crate::files::clip(other)
            ));
        }
    }
    .map_err(|e| {
        format!("mesh {} cannot be read: {}", path.display(), crate::files::clip(&e.to_string().replace('\n', " ")))
    })?;
    let mut out = TriMesh::default();
    for m in &scene.meshes {
        let base = out.vertices.len() as u32;
        out.vertices.extend(m.vertices.iter().map(|v| up_axis.to_z_up([v[0] as f64, v[1] as f64, v[2] as f64])));
        for f in &m.faces {
            if f.iter().any(|&i| i as usize >= m.vertices.len()) {
                return Err(format!("mesh {} has a face with a vertex index out of range", path.display()));
            }
            out.triangles.push([f[0] + base, f[1] + base, f[2] + base]);
        }
    }
    if out.triangles.is_empty() {
        return Err(format!("mesh {} holds no triangles", path.display()));
    }
    if out.vertices.iter().any(|v| !v.coords.iter().all(|c| c.is_finite())) {
        return Err(format!("mesh {} has NaN or infinite vertex coordinates", path.display()));
    }
    Ok(out)
}

enum StlKind {
    Ascii,
    Binary,
}

/// Whether an STL is ASCII or binary. A binary STL has exactly 84 + 50·n bytes, n
/// being the triangle count at offset 80; an ASCII one starts with `solid` and is
/// text. A file that is neither (a binary STL cut short or padded) is refused rather
/// than read as garbage, or trusted for a count that makes the loader reserve
/// gigabytes.
fn stl_kind(bytes: &[u8], path: &Path) -> Result<StlKind, String> {
    let declared = (bytes.len() >= 84).then(|| u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64);
    if declared.is_some_and(|n| bytes.len() as u64 == 84 + 50 * n) {
        return Ok(StlKind::Binary);
    }
    let text_start = bytes.iter().position(|b| !b.is_ascii_whitespace()).unwrap_or(bytes.len());
    let looks_ascii = bytes[text_start..].starts_with(b"solid")
        && bytes.iter().take(4096).all(|&b| b.is_ascii_graphic() || b.is_ascii_whitespace());
    match declared {
        Some(n) if !looks_ascii => Err(format!(
            "mesh {} is a binary STL that declares {n} triangles ({} bytes) but has {} bytes: it is cut short or corrupt",
            path.display(),
            84 + 50 * n,
            bytes.len()
        )),
        _ => Ok(StlKind::Ascii),
    }
}

/// OBJ counts vertices from 1 (negative indices count back from the last one); an
/// index 0 is an export bug that loaders read as garbage or refuse in their own words.
fn check_obj_indices(bytes: &[u8], path: &Path) -> Result<(), String> {
    let text = String::from_utf8_lossy(bytes);
    for (i, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        if !matches!(words.next(), Some("f" | "l" | "p")) {
            continue;
        }
        if words.any(|w| w.split('/').any(|index| index == "0")) {
            return Err(format!("mesh {}: line {} uses index 0, but OBJ indices start at 1", path.display(), i + 1));
        }
    }
    Ok(())
}

/// Which axis a COLLADA file calls up (`<asset><up_axis>`). mesh-loader ignores
/// it; URDF is z-up.
#[derive(Debug, Clone, Copy, PartialEq)]
enum UpAxis {
    X,
    Y,
    Z,
}

impl UpAxis {
    /// The point in z-up coordinates. The COLLADA 1.4.1 specification (`<up_axis>`)
    /// names the axes: Y_UP has right +X, up +Y, in +Z; Z_UP has right +X, up +Z,
    /// in −Y; X_UP has right −Y, up +X, in +Z. Mapping right, up and in onto Z_UP's
    /// gives proper rotations: Y_UP (x, y, z) → (x, −z, y), X_UP (x, y, z) → (−y, −z, x).
    fn to_z_up(self, [x, y, z]: [f64; 3]) -> Point3<f64> {
        match self {
            UpAxis::Z => Point3::new(x, y, z),
            UpAxis::Y => Point3::new(x, -z, y),
            UpAxis::X => Point3::new(-y, -z, x),
        }
    }
}

/// The up axis of a COLLADA document, read while streaming it (which also refuses
/// absurd nesting before mesh-loader builds its tree).
fn collada_up_axis(bytes: &[u8], path: &Path) -> Result<UpAxis, String> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        format!("mesh {} is not UTF-8 text (byte {}), so it is no COLLADA file", path.display(), e.valid_up_to())
    })?;
    // The schema's default is Y_UP, but a file without `<up_axis>` was read as it is
    // before this check existed and exporters of robot parts write the element: keep
    // reading such a file unrotated rather than turning meshes that were right.
    let mut up = None;
    let mut in_asset = false;
    let mut in_up_axis = false;
    crate::files::walk_xml(text, "mesh", path, |step| -> Result<(), String> {
        match step {
            crate::files::XmlStep::Open(tag) => {
                in_asset |= tag.depth == 1 && tag.name == "asset";
                in_up_axis = in_asset && tag.depth == 2 && tag.name == "up_axis";
            }
            crate::files::XmlStep::Text(t) if in_up_axis => {
                up = Some(match t.trim() {
                    "X_UP" => UpAxis::X,
                    "Y_UP" => UpAxis::Y,
                    "Z_UP" => UpAxis::Z,
                    other => {
                        return Err(format!(
                            "mesh {}: <up_axis> is `{}`; COLLADA allows X_UP, Y_UP and Z_UP",
                            path.display(),
                            crate::files::clip(other)
                        ));
                    }
                });
            }
            crate::files::XmlStep::Close { depth } => {
                in_up_axis = false;
                in_asset &= depth > 1;
            }
            crate::files::XmlStep::Text(_) => {}
        }
        Ok(())
    })?;
    Ok(up.unwrap_or(UpAxis::Z))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn primitive_areas_are_close_to_exact() {
        let b = tessellate_box([1.0, 2.0, 3.0]);
        assert!((b.area() - 22.0).abs() < 1e-12);
        let c = tessellate_cylinder(0.1, 1.0);
        let exact = std::f64::consts::TAU * 0.1 * 1.0 + 2.0 * std::f64::consts::PI * 0.01;
        assert!((c.area() - exact).abs() / exact < 0.02);
        let s = tessellate_sphere(1.0, 0.0);
        let exact = 4.0 * std::f64::consts::PI;
        assert!((s.area() - exact).abs() / exact < 0.03);
        let cap = tessellate_sphere(1.0, 2.0);
        let exact = 4.0 * std::f64::consts::PI + std::f64::consts::TAU * 2.0;
        assert!((cap.area() - exact).abs() / exact < 0.03);
    }

    #[test]
    fn binary_stl_with_solid_header_is_binary() {
        let mut bytes = vec![0u8; 84 + 50];
        bytes[..11].copy_from_slice(b"solid robot");
        bytes[80] = 1;
        // One triangle: normal (0,0,0), corners (0,0,0), (1,0,0), (0,1,0).
        let corners: [[f32; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        for (k, c) in corners.iter().enumerate() {
            for (j, x) in c.iter().enumerate() {
                let at = 84 + 12 + k * 12 + j * 4;
                bytes[at..at + 4].copy_from_slice(&x.to_le_bytes());
            }
        }
        let m = parse_mesh(&bytes, Path::new("t.stl")).unwrap();
        assert_eq!(m.triangles.len(), 1);
        assert!((m.area() - 0.5).abs() < 1e-9);
        // The same file with a count that disagrees with its size is refused, however
        // its header starts, instead of being read as ASCII garbage.
        bytes[80] = 7;
        let e = parse_mesh(&bytes, Path::new("t.stl")).unwrap_err();
        assert!(e.contains("declares 7 triangles (434 bytes) but has 134 bytes"), "{e}");
    }

    #[test]
    fn obj_index_0_and_missing_extensions_are_refused_in_words() {
        let e = parse_mesh(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/0/1 2 3\n", Path::new("m.obj")).unwrap_err();
        assert!(e.contains("line 4 uses index 0, but OBJ indices start at 1"), "{e}");
        assert!(parse_mesh(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\n", Path::new("m.obj")).is_ok());
        let e = parse_mesh(b"", Path::new("meshes/base")).unwrap_err();
        assert!(e.contains("no file extension") && e.contains(".stl, .obj and .dae"), "{e}");
    }
}
