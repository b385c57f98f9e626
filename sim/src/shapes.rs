//! Triangle meshes for primitives (boxes, cylinders, spheres, capsules) and for URDF visuals,
//! placed in the world with smooth normals.

use nalgebra::{Isometry3, Point3, Vector3};

use crate::render::{SceneMesh, Vertex};

/// Builds a mesh vertex by vertex.
#[derive(Debug, Default)]
pub struct MeshBuilder {
    mesh: SceneMesh,
}

impl MeshBuilder {
    /// An empty mesh that will carry `instance_id`.
    #[must_use]
    pub fn new(instance_id: u32) -> Self {
        Self {
            mesh: SceneMesh {
                instance_id,
                ..SceneMesh::default()
            },
        }
    }

    /// The finished mesh.
    #[must_use]
    pub fn finish(self) -> SceneMesh {
        self.mesh
    }

    fn push(
        &mut self,
        pose: &Isometry3<f64>,
        point: Point3<f64>,
        normal: Vector3<f64>,
        color: [f32; 3],
    ) -> u32 {
        let p = pose * point;
        let n = pose.rotation * normal;
        let index = self.mesh.vertices.len() as u32;
        self.mesh.vertices.push(Vertex {
            position: [p.x as f32, p.y as f32, p.z as f32],
            normal: [n.x as f32, n.y as f32, n.z as f32],
            color,
        });
        index
    }

    /// An axis-aligned box of full extents `size`, centred on `pose`'s origin.
    pub fn add_box(&mut self, pose: &Isometry3<f64>, size: [f64; 3], color: [f32; 3]) {
        let h = Vector3::new(size[0] / 2.0, size[1] / 2.0, size[2] / 2.0);
        for axis in 0..3 {
            for sign in [-1.0, 1.0] {
                let mut normal = Vector3::zeros();
                normal[axis] = sign;
                let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
                let corner = |a: f64, b: f64| {
                    let mut p = Vector3::zeros();
                    p[axis] = sign * h[axis];
                    p[u] = a * h[u];
                    p[v] = b * h[v];
                    Point3::from(p)
                };
                let quad = [
                    corner(-1.0, -1.0),
                    corner(1.0, -1.0),
                    corner(1.0, 1.0),
                    corner(-1.0, 1.0),
                ];
                let base: Vec<u32> = quad
                    .iter()
                    .map(|&p| self.push(pose, p, normal, color))
                    .collect();
                let order = if sign > 0.0 {
                    [0, 1, 2, 0, 2, 3]
                } else {
                    [0, 2, 1, 0, 3, 2]
                };
                self.mesh.indices.extend(order.iter().map(|&i| base[i]));
            }
        }
    }

    /// A cylinder along `pose`'s z axis, centred on its origin, with caps.
    pub fn add_cylinder(
        &mut self,
        pose: &Isometry3<f64>,
        radius: f64,
        length: f64,
        color: [f32; 3],
    ) {
        const SEGMENTS: usize = 24;
        let half = length / 2.0;
        let ring: Vec<(f64, f64)> = (0..SEGMENTS)
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / SEGMENTS as f64;
                (a.cos(), a.sin())
            })
            .collect();
        let side: Vec<[u32; 2]> = ring
            .iter()
            .map(|&(c, s)| {
                let normal = Vector3::new(c, s, 0.0);
                [
                    self.push(
                        pose,
                        Point3::new(radius * c, radius * s, -half),
                        normal,
                        color,
                    ),
                    self.push(
                        pose,
                        Point3::new(radius * c, radius * s, half),
                        normal,
                        color,
                    ),
                ]
            })
            .collect();
        for i in 0..SEGMENTS {
            let j = (i + 1) % SEGMENTS;
            let (a, b, c, d) = (side[i][0], side[j][0], side[j][1], side[i][1]);
            self.mesh.indices.extend([a, b, c, a, c, d]);
        }
        for (z, normal) in [(-half, -1.0), (half, 1.0)] {
            let n = Vector3::new(0.0, 0.0, normal);
            let centre = self.push(pose, Point3::new(0.0, 0.0, z), n, color);
            let rim: Vec<u32> = ring
                .iter()
                .map(|&(c, s)| self.push(pose, Point3::new(radius * c, radius * s, z), n, color))
                .collect();
            for i in 0..SEGMENTS {
                let j = (i + 1) % SEGMENTS;
                if normal > 0.0 {
                    self.mesh.indices.extend([centre, rim[i], rim[j]]);
                } else {
                    self.mesh.indices.extend([centre, rim[j], rim[i]]);
                }
            }
        }
    }

    /// A sphere, or with `length > 0` a capsule along `pose`'s z axis.
    pub fn add_capsule(
        &mut self,
        pose: &Isometry3<f64>,
        radius: f64,
        length: f64,
        color: [f32; 3],
    ) {
        const SEGMENTS: usize = 24;
        const RINGS: usize = 12;
        let half = length / 2.0;
        let mut rows = Vec::with_capacity(RINGS + 2);
        for r in 0..=RINGS + 1 {
            // Two rows at the equator (one per hemisphere) stretch the capsule's cylinder.
            let (polar, offset) = if r <= RINGS / 2 {
                (std::f64::consts::PI * r as f64 / RINGS as f64, half)
            } else {
                (std::f64::consts::PI * (r - 1) as f64 / RINGS as f64, -half)
            };
            let row: Vec<u32> = (0..=SEGMENTS)
                .map(|s| {
                    let azimuth = std::f64::consts::TAU * s as f64 / SEGMENTS as f64;
                    let normal = Vector3::new(
                        polar.sin() * azimuth.cos(),
                        polar.sin() * azimuth.sin(),
                        polar.cos(),
                    );
                    let point = Point3::from(normal * radius + Vector3::new(0.0, 0.0, offset));
                    self.push(pose, point, normal, color)
                })
                .collect();
            rows.push(row);
        }
        for r in 0..rows.len() - 1 {
            for s in 0..SEGMENTS {
                let (a, b) = (rows[r][s], rows[r][s + 1]);
                let (c, d) = (rows[r + 1][s + 1], rows[r + 1][s]);
                self.mesh.indices.extend([a, d, c, a, c, b]);
            }
        }
    }

    /// An indexed triangle mesh (vertices in `pose`'s frame) with area-weighted smooth normals.
    pub fn add_triangles(
        &mut self,
        pose: &Isometry3<f64>,
        vertices: &[[f32; 3]],
        triangles: &[[u32; 3]],
        color: [f32; 3],
    ) {
        let normals = smooth_normals(vertices, triangles);
        let base = self.mesh.vertices.len() as u32;
        for (v, n) in vertices.iter().zip(&normals) {
            let p = Point3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2]));
            self.push(
                pose,
                p,
                Vector3::new(f64::from(n[0]), f64::from(n[1]), f64::from(n[2])),
                color,
            );
        }
        self.mesh
            .indices
            .extend(triangles.iter().flat_map(|t| t.map(|i| base + i)));
    }
}

/// Area-weighted vertex normals of an indexed triangle mesh.
#[must_use]
pub fn smooth_normals(vertices: &[[f32; 3]], triangles: &[[u32; 3]]) -> Vec<[f32; 3]> {
    let mut sums = vec![Vector3::<f32>::zeros(); vertices.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| Vector3::from(vertices[i as usize]));
        let face = (b - a).cross(&(c - a));
        for &i in t {
            sums[i as usize] += face;
        }
    }
    sums.into_iter()
        .map(|n| {
            let len = n.norm();
            if len > 0.0 {
                (n / len).into()
            } else {
                [0.0, 0.0, 1.0]
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_has_outward_normals_and_twelve_triangles() {
        let mut builder = MeshBuilder::new(3);
        builder.add_box(&Isometry3::identity(), [1.0, 2.0, 3.0], [1.0; 3]);
        let mesh = builder.finish();
        assert_eq!(mesh.indices.len(), 36);
        assert_eq!(mesh.instance_id, 3);
        for v in &mesh.vertices {
            let p = Vector3::from(v.position);
            assert!(p.dot(&Vector3::from(v.normal)) > 0.0);
        }
    }

    #[test]
    fn capsule_spans_its_length_plus_two_radii() {
        let mut builder = MeshBuilder::new(0);
        builder.add_capsule(&Isometry3::identity(), 0.1, 0.5, [1.0; 3]);
        let mesh = builder.finish();
        let top = mesh
            .vertices
            .iter()
            .map(|v| v.position[2])
            .fold(f32::MIN, f32::max);
        let bottom = mesh
            .vertices
            .iter()
            .map(|v| v.position[2])
            .fold(f32::MAX, f32::min);
        assert!((top - 0.35).abs() < 1e-6 && (bottom + 0.35).abs() < 1e-6);
    }

    #[test]
    fn smooth_normals_of_a_flat_quad_point_up() {
        let vertices = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
        ];
        let normals = smooth_normals(&vertices, &[[0, 1, 2], [0, 2, 3]]);
        assert!(normals.iter().all(|n| (n[2] - 1.0).abs() < 1e-6));
    }
}
