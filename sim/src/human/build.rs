//! Building a body: macro morphs, the rig fitted to the morphed mesh, skinning weights,
//! clothes painted by body region, the COCO anchors and the vertices the truth reads.

use std::collections::BTreeMap;
use std::sync::Arc;

use nalgebra::Vector3;

use super::assets::{BoneAnchor, Target};
use super::skinning::InfluenceTable;
use super::*;
use crate::error::{Result, SimError};

fn to_body(p: &[f64; 3], ground: f64) -> Vector3<f64> {
    Vector3::new(0.1 * p[2], 0.1 * p[0], 0.1 * (p[1] - ground))
}

fn offset_to_body(d: &[f64; 3]) -> Vector3<f64> {
    Vector3::new(0.1 * d[2], 0.1 * d[0], 0.1 * d[1])
}

/// Region of the body a bone belongs to, for painting clothes.
fn region(bone: &str) -> usize {
    const SHIRT: usize = 1;
    const TROUSERS: usize = 2;
    const SHOES: usize = 3;
    if bone.starts_with("foot") || bone.starts_with("toe") {
        SHOES
    } else if bone.starts_with("upperleg")
        || bone.starts_with("lowerleg")
        || bone.starts_with("pelvis")
        || bone == "root"
        || bone == "spine05"
    {
        TROUSERS
    } else if bone.starts_with("spine")
        || bone.starts_with("breast")
        || bone.starts_with("clavicle")
        || bone.starts_with("shoulder")
        || bone.starts_with("upperarm")
    {
        SHIRT
    } else {
        0 // skin: head, neck, face, forearms, hands
    }
}

impl HumanBody {
    /// Builds a body: macro morphs, rig fitted to the morphed mesh, clothes painted by region.
    pub fn build(assets: &HumanAssets, params: &BodyParams) -> Result<Self> {
        Self::build_with_face_stride(assets, params, FACE_INTERIOR_STRIDE)
    }

    /// [`Self::build`] keeping one in `face_interior_stride` of the face's inside vertices.
    pub(super) fn build_with_face_stride(
        assets: &HumanAssets,
        params: &BodyParams,
        face_interior_stride: usize,
    ) -> Result<Self> {
        for (name, value) in [
            ("gender", params.gender),
            ("age", params.age),
            ("height", params.height),
            ("weight", params.weight),
        ] {
            if !(0.0..=1.0).contains(&value) {
                return Err(SimError::InvalidArgument {
                    what: "body parameter",
                    reason: format!("{name} = {value}; expected a value in [0, 1]"),
                });
            }
        }
        let base = &assets.base;
        let mut positions = base.positions.clone();
        let mut apply = |target: &Target, weight: f64| {
            if weight.abs() > 1e-9 {
                for (i, d) in target {
                    let p = &mut positions[*i as usize];
                    for k in 0..3 {
                        p[k] += d[k] * weight;
                    }
                }
            }
        };
        // Gender × age: the four caucasian corner targets, bilinear weights.
        let (g, a) = (params.gender, params.age);
        for (file, weight) in [
            ("caucasian-female-young", (1.0 - g) * (1.0 - a)),
            ("caucasian-male-young", g * (1.0 - a)),
            ("caucasian-female-old", (1.0 - g) * a),
            ("caucasian-male-old", g * a),
        ] {
            apply(
                &*assets.target(&format!("macrodetails/{file}.target.gz"))?,
                weight,
            );
        }
        // Height: min/max height targets of each gender, around the average (0.5).
        let (height_file, height_weight) = if params.height < 0.5 {
            ("minheight", (0.5 - params.height) * 2.0)
        } else {
            ("maxheight", (params.height - 0.5) * 2.0)
        };
        if height_weight > 0.0 {
            for (sex, w) in [("female", 1.0 - g), ("male", g)] {
                let file = format!(
                    "macrodetails/height/{sex}-young-averagemuscle-averageweight-{height_file}.target.gz"
                );
                apply(&*assets.target(&file)?, height_weight * w);
            }
        }
        // Weight from circumference targets (the universal weight targets are empty).
        let (direction, weight_amount) = if params.weight < 0.5 {
            ("decr", (0.5 - params.weight) * 2.0)
        } else {
            ("incr", (params.weight - 0.5) * 2.0)
        };
        if weight_amount > 0.0 {
            for measure in ["waist", "hips", "bust"] {
                apply(
                    &*assets.target(&format!(
                        "torso/measure-{measure}-circ-{direction}.target.gz"
                    ))?,
                    weight_amount,
                );
            }
        }

        let cube = |name: &str| -> Result<[f64; 3]> {
            let vertices = base.group_vertices(name)?;
            let n = vertices.len() as f64;
            let mut c = [0.0; 3];
            for &v in &vertices {
                for k in 0..3 {
                    c[k] += positions[v as usize][k] / n;
                }
            }
            Ok(c)
        };
        let ground = cube("joint-ground")?[1];
        let rest: Vec<Vector3<f64>> = positions.iter().map(|p| to_body(p, ground)).collect();

        // Bones, parents before children.
        let index_of: BTreeMap<&str, usize> = assets
            .rig
            .iter()
            .enumerate()
            .map(|(i, b)| (b.name.as_str(), i))
            .collect();
        let anchor_position = |anchor: &BoneAnchor| -> Result<Vector3<f64>> {
            Ok(match anchor {
                BoneAnchor::Cube(name) => to_body(&cube(name)?, ground),
                BoneAnchor::Vertex(v) => rest.get(*v as usize).copied().unwrap_or_default(),
                BoneAnchor::Mean(vs) => {
                    let sum: Vector3<f64> = vs.iter().filter_map(|v| rest.get(*v as usize)).sum();
                    sum / vs.len().max(1) as f64
                }
            })
        };
        let mut order: Vec<usize> = Vec::with_capacity(assets.rig.len());
        let mut placed = vec![false; assets.rig.len()];
        while order.len() < assets.rig.len() {
            let before = order.len();
            for (i, bone) in assets.rig.iter().enumerate() {
                let parent_ready = bone.parent.is_empty()
                    || index_of
                        .get(bone.parent.as_str())
                        .is_some_and(|&p| placed[p]);
                if !placed[i] && parent_ready {
                    placed[i] = true;
                    order.push(i);
                }
            }
            if order.len() == before {
                return Err(SimError::Asset {
                    path: assets.dir.join("rigs/standard/rig.default.json"),
                    line: 0,
                    message: "bones with missing parents or a parent cycle".to_owned(),
                });
            }
        }
        let mut rig_to_bone = vec![0usize; assets.rig.len()];
        let mut bones = Vec::with_capacity(order.len());
        for &i in &order {
            let rig_bone = &assets.rig[i];
            rig_to_bone[i] = bones.len();
            bones.push(Bone {
                name: rig_bone.name.clone(),
                parent: index_of
                    .get(rig_bone.parent.as_str())
                    .map(|&p| rig_to_bone[p]),
                head: anchor_position(&rig_bone.head)?,
            });
        }
        let bone_index: BTreeMap<String, usize> = bones
            .iter()
            .enumerate()
            .map(|(i, b)| (b.name.clone(), i))
            .collect();

        // Skinning influences: the largest few per vertex, renormalised.
        let mut all: Vec<Vec<(usize, f32)>> = vec![Vec::new(); rest.len()];
        for (bone, pairs) in &assets.weights {
            let Some(&b) = bone_index.get(bone) else {
                continue;
            };
            for &(v, w) in pairs {
                if let Some(list) = all.get_mut(v as usize) {
                    list.push((b, w));
                }
            }
        }
        let root = bone_index.get("root").copied().unwrap_or(0) as u32;
        let lists: Vec<Vec<(u32, f32)>> = all
            .into_iter()
            .map(|mut list| {
                list.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
                list.truncate(MAX_INFLUENCES);
                let total: f32 = list.iter().map(|(_, w)| w).sum();
                if total > 0.0 {
                    list.iter().map(|&(b, w)| (b as u32, w / total)).collect()
                } else {
                    vec![(root, 1.0)]
                }
            })
            .collect();
        let influences = InfluenceTable::from_lists(lists.iter().map(Vec::as_slice));
        // Clothes regions per bone, once, rather than per painted vertex.
        let bone_regions: Vec<usize> = bones.iter().map(|b| region(&b.name)).collect();

        // Drawn triangles and their colours.
        let mut triangles = Vec::new();
        let mut colors = vec![params.skin; rest.len()];
        let eye_height = (cube("joint-l-eye")?[1] + cube("joint-r-eye")?[1]) / 2.0;
        let head_depth = cube("joint-head")?[2];
        for (group, material) in DRAWN_GROUPS {
            let Some(faces) = base.groups.get(group) else {
                continue;
            };
            for face in faces {
                for k in 1..face.len() - 1 {
                    triangles.push([face[0], face[k], face[k + 1]]);
                }
                for &v in face {
                    colors[v as usize] = match material {
                        Material::Body => {
                            let main = influences.of(v as usize).iter().fold(
                                [0.0f32; 4],
                                |mut acc, &(b, w)| {
                                    acc[bone_regions[b as usize]] += w;
                                    acc
                                },
                            );
                            let best = (0..4)
                                .max_by(|&a, &b| main[a].total_cmp(&main[b]))
                                .unwrap_or(0);
                            [params.skin, params.shirt, params.trousers, params.shoes][best]
                        }
                        Material::Eye => [0.85, 0.85, 0.82],
                        Material::Teeth => [0.9, 0.88, 0.8],
                        Material::MouthInterior => [0.25, 0.05, 0.06],
                    };
                }
            }
        }

        // Irises: the front cap of each eyeball.
        for (group, cube_name) in [
            ("helper-l-eye", "joint-l-eye"),
            ("helper-r-eye", "joint-r-eye"),
        ] {
            let Ok(vertices) = base.group_vertices(group) else {
                continue;
            };
            let centre = to_body(&cube(cube_name)?, ground);
            let radius = vertices
                .iter()
                .map(|&v| (rest[v as usize] - centre).norm())
                .fold(0.0, f64::max);
            for &v in &vertices {
                let offset = rest[v as usize] - centre;
                if offset.x > 0.75 * radius {
                    colors[v as usize] = if offset.x > 0.93 * radius {
                        [0.02, 0.02, 0.02]
                    } else {
                        [0.22, 0.13, 0.07]
                    };
                }
            }
        }

        // Short hair, painted on the scalp like the clothes (the wheel's hair helper is long
        // hair that falls over the face): above a hairline that runs from the top of the
        // forehead down to the nape, clear of the ears.
        let body_vertices = base.group_vertices("body")?;
        if let Some(hair) = params.hair {
            for &v in &body_vertices {
                let p = positions[v as usize];
                let depth = ((head_depth + 0.6 - p[2]) / 1.2).clamp(0.0, 1.0);
                let hairline = eye_height + 0.45 - 1.05 * depth;
                let ear = p[0].abs() > 0.55 && p[1] < eye_height + 0.3;
                if p[1] > hairline && p[1] > eye_height - 1.0 && !ear {
                    colors[v as usize] = hair;
                }
            }
        }

        // COCO anchors and the face region.
        let mut keypoints = Vec::with_capacity(17);
        for (name, source) in COCO_KEYPOINTS {
            let anchor = match source {
                KeypointSource::Cube(group) => base.group_vertices(group)?,
                KeypointSource::NoseTip => body_vertices
                    .iter()
                    .copied()
                    .filter(|&v| {
                        let p = positions[v as usize];
                        p[0].abs() < 0.05 && p[1] < eye_height && p[1] > eye_height - 1.0
                    })
                    .max_by(|&a, &b| positions[a as usize][2].total_cmp(&positions[b as usize][2]))
                    .map(|v| vec![v])
                    .unwrap_or_default(),
                KeypointSource::Ear { left } => body_vertices
                    .iter()
                    .copied()
                    .filter(|&v| {
                        let p = positions[v as usize];
                        (p[1] - (eye_height - 0.2)).abs() < 0.35 && (p[0] > 0.0) == left
                    })
                    .max_by(|&a, &b| {
                        positions[a as usize][0]
                            .abs()
                            .total_cmp(&positions[b as usize][0].abs())
                    })
                    .map(|v| vec![v])
                    .unwrap_or_default(),
            };
            if anchor.is_empty() {
                return Err(SimError::Asset {
                    path: assets.dir.join("3dobjs/base.obj"),
                    line: 0,
                    message: format!("found no vertices for the COCO keypoint '{name}'"),
                });
            }
            keypoints.push(anchor);
        }
        // The face: the front of the head between chin and brow. Its box is an extent, which
        // the region's rim decides: every vertex within FACE_RIM of the region's limits is
        // kept, and every FACE_INTERIOR_STRIDE-th of the rest (nose, cheeks: the extent when
        // the head turns), a third of the vertices to skin per frame.
        let (bottom, top, front) = (eye_height - 1.3, eye_height + 0.9, head_depth + 0.3);
        let mut interior = 0usize;
        let face: Vec<u32> = body_vertices
            .iter()
            .copied()
            .filter(|&v| {
                let p = positions[v as usize];
                let margin = (p[1] - bottom)
                    .min(top - p[1])
                    .min(p[2] - front)
                    .min(0.75 - p[0].abs());
                if margin <= 0.0 {
                    return false;
                }
                if margin < FACE_RIM {
                    return true;
                }
                let keep = interior.is_multiple_of(face_interior_stride);
                interior += 1;
                keep
            })
            .collect();
        let head_bone = bone_index.get("head").copied().unwrap_or(0);
        let key_bones = crate::truth::KEY_JOINTS
            .iter()
            .filter_map(|name| bone_index.get(*name).copied())
            .collect();
        let mut truth_vertices: Vec<u32> = (0..rest.len() as u32)
            .step_by(OUTLINE_STRIDE)
            .chain(keypoints.iter().flatten().copied())
            .chain(face.iter().copied())
            .collect();
        truth_vertices.sort_unstable();
        truth_vertices.dedup();
        let mut truth_slot = vec![NOT_TRUTH; rest.len()];
        for (slot, &v) in truth_vertices.iter().enumerate() {
            truth_slot[v as usize] = slot as u32;
        }
        let truth_rest = truth_vertices.iter().map(|&v| rest[v as usize]).collect();
        let truth_influences =
            InfluenceTable::from_lists(truth_vertices.iter().map(|&v| influences.of(v as usize)));
        Ok(Self {
            params: params.clone(),
            rest,
            triangles,
            colors,
            bones,
            influences,
            keypoints,
            face,
            expressions: BTreeMap::new(),
            head_bone,
            key_bones,
            lods: std::sync::OnceLock::new(),
            truth_slot,
            truth_rest,
            truth_influences,
        })
    }

    /// Loads the expression units `pose` uses that are not loaded yet.
    pub fn prepare_expressions(
        &mut self,
        assets: &HumanAssets,
        units: &[(String, f64)],
    ) -> Result<()> {
        for (unit, _) in units {
            if !self.expressions.contains_key(unit) {
                let offsets = assets
                    .expression_unit(unit)?
                    .into_iter()
                    .map(|(i, d)| (i, offset_to_body(&d)))
                    .collect();
                self.expressions.insert(unit.clone(), Arc::new(offsets));
            }
        }
        Ok(())
    }
}
