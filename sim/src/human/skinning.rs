//! Posing a body: bone transforms from a [`HumanPose`], linear-blend skinning of the drawn
//! level of detail and of the vertices the truth reads, keypoints, face and outline.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use super::lod::{LOD_CELL_PIXELS, LOD_CELLS};
use super::*;
use crate::error::{Result, SimError};
use crate::render::{SceneMesh, Vertex};
use crate::shapes::smooth_normals;

/// Skinning influences of many vertices in one allocation: vertex `i`'s (bone, weight) pairs
/// are `entries[start[i]..start[i + 1]]`.
#[derive(Debug, Clone, Default)]
pub(super) struct InfluenceTable {
    start: Vec<u32>,
    entries: Vec<(u32, f32)>,
}

impl InfluenceTable {
    pub(super) fn from_lists<'a>(lists: impl IntoIterator<Item = &'a [(u32, f32)]>) -> Self {
        let mut table = Self {
            start: vec![0],
            entries: Vec::new(),
        };
        for list in lists {
            table.entries.extend_from_slice(list);
            table.start.push(table.entries.len() as u32);
        }
        table
    }

    pub(super) fn of(&self, i: usize) -> &[(u32, f32)] {
        &self.entries[self.start[i] as usize..self.start[i + 1] as usize]
    }
}

/// A bone's rest-to-world transform as a column-major rotation matrix and a translation.
#[derive(Debug, Clone, Copy)]
struct BoneTransform {
    columns: [[f64; 3]; 3],
    translation: [f64; 3],
}

impl BoneTransform {
    /// `R · p + t`, summed in nalgebra's order (column by column), written out so that the
    /// per-vertex loop stays free of generic matrix code.
    #[inline]
    fn apply(&self, p: &Vector3<f64>) -> [f64; 3] {
        let [c0, c1, c2] = &self.columns;
        let t = &self.translation;
        [
            c0[0] * p.x + c1[0] * p.y + c2[0] * p.z + t[0],
            c0[1] * p.x + c1[1] * p.y + c2[1] * p.z + t[1],
            c0[2] * p.x + c1[2] * p.y + c2[2] * p.z + t[2],
        ]
    }
}

/// Linear-blend skinning of one vertex: the weighted sum of its bones' transforms of `point`.
#[inline]
fn skin_vertex(
    influences: &[(u32, f32)],
    transforms: &[BoneTransform],
    point: &Vector3<f64>,
) -> Point3<f64> {
    let mut out = [0.0f64; 3];
    for &(bone, weight) in influences {
        let moved = transforms[bone as usize].apply(point);
        let weight = f64::from(weight);
        for (sum, coordinate) in out.iter_mut().zip(moved) {
            *sum += coordinate * weight;
        }
    }
    Point3::new(out[0], out[1], out[2])
}

impl HumanBody {
    /// Skins the body into the world at full detail. Expression units must have been prepared.
    pub fn pose(&self, pose: &HumanPose, instance_id: u32) -> Result<PosedHuman> {
        self.pose_with_detail(pose, instance_id, 0.0)
    }

    /// Like [`Self::pose`], drawing the coarsest level of detail whose cells are at most
    /// [`LOD_CELL_PIXELS`] pixels of `pixel_size` (m: the width one pixel covers at the
    /// person's distance, [`crate::Camera::pixel_size_at`]), so that far people cost fewer
    /// sub-pixel triangles; `0` draws full detail. Vertices, normals, keypoints and the face
    /// are those of the full mesh at every level: the truth does not change with the detail.
    pub fn pose_with_detail(
        &self,
        pose: &HumanPose,
        instance_id: u32,
        pixel_size: f64,
    ) -> Result<PosedHuman> {
        self.pose_impl(pose, instance_id, pixel_size, false)
    }

    /// The keypoints, face, joints and outline of [`Self::pose`] without the drawable mesh
    /// (its `mesh` is empty): skins only the vertices the truth reads, for runs that do not
    /// render (the oracle mode). The values are those of [`Self::pose`].
    pub fn pose_for_truth(&self, pose: &HumanPose) -> Result<PosedHuman> {
        self.pose_impl(pose, 0, 0.0, true)
    }

    /// Each bone's transform from the rest body frame to the world, as a rotation matrix and a
    /// translation (cheaper per skinned vertex than a quaternion).
    fn bone_transforms(&self, pose: &HumanPose) -> Result<Vec<BoneTransform>> {
        let mut local = vec![UnitQuaternion::identity(); self.bones.len()];
        for (name, rotation) in &pose.bones {
            local[self.bone(name)?] = *rotation;
        }
        // Global bone transforms (body frame): G = G_parent · T(head) · R · T(−head).
        let mut global: Vec<Isometry3<f64>> = Vec::with_capacity(self.bones.len());
        for (bone, rotation) in self.bones.iter().zip(&local) {
            let about_head =
                Translation3::from(bone.head) * *rotation * Translation3::from(-bone.head);
            let transform = match bone.parent {
                Some(p) => global[p] * about_head,
                None => about_head,
            };
            global.push(transform);
        }
        Ok(global
            .iter()
            .map(|g| {
                let world = pose.root * g;
                let rotation = world.rotation.to_rotation_matrix().into_inner();
                let column = |j: usize| [rotation[(0, j)], rotation[(1, j)], rotation[(2, j)]];
                let t = world.translation.vector;
                BoneTransform {
                    columns: [column(0), column(1), column(2)],
                    translation: [t.x, t.y, t.z],
                }
            })
            .collect())
    }

    fn pose_impl(
        &self,
        pose: &HumanPose,
        instance_id: u32,
        pixel_size: f64,
        truth_only: bool,
    ) -> Result<PosedHuman> {
        let to_world = self.bone_transforms(pose)?;
        let mut morphs: Vec<(&BodyOffsets, f64)> = Vec::with_capacity(pose.expression.len());
        for (unit, weight) in &pose.expression {
            let offsets = self
                .expressions
                .get(unit)
                .ok_or_else(|| SimError::UnknownName {
                    kind: "expression unit (not prepared)",
                    name: unit.clone(),
                    known: self
                        .expressions
                        .keys()
                        .cloned()
                        .collect::<Vec<_>>()
                        .join(", "),
                })?;
            morphs.push((offsets.as_ref(), *weight));
        }
        let skin =
            |v: usize, point: &Vector3<f64>| skin_vertex(self.influences.of(v), &to_world, point);
        // The truth: morphs first (in the rest frame), then the skeleton, for just the vertices
        // it reads, in a dense list indexed by `truth_slot`. Both modes read these values.
        let mut shaped_truth = std::borrow::Cow::Borrowed(self.truth_rest.as_slice());
        for (offsets, weight) in &morphs {
            let shaped = shaped_truth.to_mut();
            for (i, d) in offsets.iter() {
                let slot = self.truth_slot[*i as usize];
                if slot != NOT_TRUTH {
                    shaped[slot as usize] += d * *weight;
                }
            }
        }
        let skinned_truth: Vec<Point3<f64>> = shaped_truth
            .iter()
            .enumerate()
            .map(|(slot, p)| skin_vertex(self.truth_influences.of(slot), &to_world, p))
            .collect();
        let at = |v: u32| skinned_truth[self.truth_slot[v as usize] as usize];
        // Rounded as the vertex buffer is.
        let outline = (0..self.rest.len() as u32)
            .step_by(OUTLINE_STRIDE)
            .map(|v| {
                let p = at(v);
                Point3::new(p.x as f32, p.y as f32, p.z as f32).cast::<f64>()
            })
            .collect();
        let centroid = |set: &[u32]| {
            let sum: Vector3<f64> = set.iter().map(|&v| at(v).coords).sum();
            Point3::from(sum / set.len() as f64)
        };
        let mut keypoints = [Point3::origin(); 17];
        for (slot, anchor) in keypoints.iter_mut().zip(&self.keypoints) {
            *slot = centroid(anchor);
        }
        let head_transform = &to_world[self.head_bone];
        let head = (
            Point3::from(head_transform.apply(&self.bones[self.head_bone].head)),
            Vector3::from(head_transform.columns[0]),
        );
        let joints = self
            .key_bones
            .iter()
            .map(|&b| {
                let bone = &self.bones[b];
                (
                    bone.name.clone(),
                    Point3::from(to_world[b].apply(&bone.head)),
                )
            })
            .collect();
        let face = self.face.iter().map(|&v| at(v)).collect();
        let mesh = if truth_only {
            SceneMesh::default()
        } else {
            self.drawable(&morphs, &skin, instance_id, pixel_size)
        };
        Ok(PosedHuman {
            mesh,
            keypoints,
            face,
            head,
            joints,
            outline,
        })
    }

    /// The drawn mesh at the level of detail of `pixel_size`: only that level's vertices are
    /// shaped, skinned and uploaded, and its normals are those of its own triangles.
    fn drawable(
        &self,
        morphs: &[(&BodyOffsets, f64)],
        skin: &dyn Fn(usize, &Vector3<f64>) -> Point3<f64>,
        instance_id: u32,
        pixel_size: f64,
    ) -> SceneMesh {
        let shaped: std::borrow::Cow<'_, [Vector3<f64>]> = if morphs.is_empty() {
            std::borrow::Cow::Borrowed(&self.rest)
        } else {
            let mut shaped = self.rest.clone();
            for (offsets, weight) in morphs {
                for (i, d) in offsets.iter() {
                    shaped[*i as usize] += d * *weight;
                }
            }
            std::borrow::Cow::Owned(shaped)
        };
        let skinned = |v: usize| {
            let p = skin(v, &shaped[v]);
            [p.x as f32, p.y as f32, p.z as f32]
        };
        let level = LOD_CELLS
            .iter()
            .rposition(|&cell| cell <= LOD_CELL_PIXELS * pixel_size);
        // The vertices this level keeps (all at full detail) and its triangles over them.
        let (kept, triangles): (Option<&[u32]>, &[[u32; 3]]) = match level {
            Some(l) => {
                let detail = &self.lods()[l];
                (Some(&detail.vertices), &detail.triangles)
            }
            None => (None, &self.triangles),
        };
        let body_vertex = |i: usize| kept.map_or(i, |ids| ids[i] as usize);
        let count = kept.map_or(self.rest.len(), <[u32]>::len);
        let positions: Vec<[f32; 3]> = (0..count).map(|i| skinned(body_vertex(i))).collect();
        let normals = smooth_normals(&positions, triangles);
        SceneMesh {
            vertices: positions
                .iter()
                .zip(&normals)
                .enumerate()
                .map(|(i, (p, n))| Vertex {
                    position: *p,
                    normal: *n,
                    color: self.colors[body_vertex(i)],
                })
                .collect(),
            indices: triangles.iter().flatten().copied().collect(),
            instance_id,
        }
    }
}
