//! MakeHuman people: body variety from macro targets, clothes painted by body region,
//! linear-blend skinning with the `default` rig, expression morphs, and the COCO-17 keypoints
//! defined on the same mesh (one table: [`COCO_KEYPOINTS`]).
//!
//! Body frame (metres): origin on the ground between the feet, +x forward (where the face
//! looks), +y the person's left, +z up. From MakeHuman's files (decimetres, y up, facing +z,
//! left at +x): `body = 0.1 · (z, x, y − y_ground)`.

pub mod assets;
mod build;
mod lod;
pub mod motion;
mod skinning;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError};
use crate::render::SceneMesh;
use assets::{BaseMesh, RigBone, Target, load_rig, load_target, load_weights};
use lod::Detail;
pub use lod::LOD_CELL_PIXELS;
use skinning::InfluenceTable;

/// Skinning influences kept per vertex (the largest, renormalised).
const MAX_INFLUENCES: usize = 4;

/// Groups of `base.obj` that are drawn, and with which material.
const DRAWN_GROUPS: [(&str, Material); 6] = [
    ("body", Material::Body),
    ("helper-l-eye", Material::Eye),
    ("helper-r-eye", Material::Eye),
    ("helper-upper-teeth", Material::Teeth),
    ("helper-lower-teeth", Material::Teeth),
    ("helper-tongue", Material::MouthInterior),
];

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Material {
    Body,
    Eye,
    Teeth,
    MouthInterior,
}

/// Where each COCO-17 keypoint comes from, in COCO order. `Cube(name)`: the centroid of a
/// `joint-*` cube (a joint centre); the face points are found on the mesh at load time (see
/// [`HumanAssets::load`]). Every anchor is skinned like the mesh, so truth follows the pose.
pub const COCO_KEYPOINTS: [(&str, KeypointSource); 17] = [
    ("nose", KeypointSource::NoseTip),
    ("left_eye", KeypointSource::Cube("joint-l-eye")),
    ("right_eye", KeypointSource::Cube("joint-r-eye")),
    ("left_ear", KeypointSource::Ear { left: true }),
    ("right_ear", KeypointSource::Ear { left: false }),
    ("left_shoulder", KeypointSource::Cube("joint-l-shoulder")),
    ("right_shoulder", KeypointSource::Cube("joint-r-shoulder")),
    ("left_elbow", KeypointSource::Cube("joint-l-elbow")),
    ("right_elbow", KeypointSource::Cube("joint-r-elbow")),
    ("left_wrist", KeypointSource::Cube("joint-l-hand")),
    ("right_wrist", KeypointSource::Cube("joint-r-hand")),
    ("left_hip", KeypointSource::Cube("joint-l-upper-leg")),
    ("right_hip", KeypointSource::Cube("joint-r-upper-leg")),
    ("left_knee", KeypointSource::Cube("joint-l-knee")),
    ("right_knee", KeypointSource::Cube("joint-r-knee")),
    ("left_ankle", KeypointSource::Cube("joint-l-ankle")),
    ("right_ankle", KeypointSource::Cube("joint-r-ankle")),
];

/// How a COCO keypoint is placed on the MakeHuman mesh.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KeypointSource {
    /// Centroid of the named `joint-*` cube.
    Cube(&'static str),
    /// The most forward body vertex near the midline between eye and mouth height.
    NoseTip,
    /// The body vertex farthest out sideways at ear height (left or right).
    Ear {
        /// Left (+x in MakeHuman) or right ear.
        left: bool,
    },
}

/// Expression units of MakeHuman (`targets/expression/units/caucasian/<name>.target.gz`) that
/// make up the named expressions, with weights at intensity 1. Chosen for what the 7-class
/// emotion network reads (see the shared note): happy is an open grin with teeth showing.
pub const EXPRESSIONS: [(&str, &[(&str, f64)]); 7] = [
    ("neutral", &[]),
    (
        "happy",
        &[
            ("mouth-upward-retraction", 1.5),
            ("mouth-corner-puller", 1.0),
            ("nose-left-elevation", 1.0),
            ("nose-right-elevation", 1.0),
            ("mouth-open", 0.35),
        ],
    ),
    (
        "surprise",
        // Measured on the default body at 1.3–1.7 m from the arm camera: a wider mouth than
        // this reads fear or neutral; high brows and wide eyes carry the class.
        &[
            ("mouth-open", 0.7),
            ("eyebrows-left-up", 1.5),
            ("eyebrows-right-up", 1.5),
            ("eyebrows-left-extern-up", 1.0),
            ("eyebrows-right-extern-up", 1.0),
            ("eye-left-opened-up", 1.5),
            ("eye-right-opened-up", 1.5),
        ],
    ),
    (
        "sad",
        &[
            ("eyebrows-left-inner-up", 1.5),
            ("eyebrows-right-inner-up", 1.5),
            ("mouth-depression", 1.5),
        ],
    ),
    (
        "angry",
        &[
            ("eyebrows-left-down", 1.2),
            ("eyebrows-right-down", 1.2),
            ("mouth-compression", 1.0),
            ("nose-left-dilatation", 0.8),
            ("nose-right-dilatation", 0.8),
        ],
    ),
    (
        "fear",
        &[
            ("eyebrows-left-inner-up", 1.0),
            ("eyebrows-right-inner-up", 1.0),
            ("eye-left-opened-up", 1.0),
            ("eye-right-opened-up", 1.0),
            ("mouth-retraction", 1.0),
        ],
    ),
    (
        "disgust",
        &[
            ("nose-left-elevation", 1.2),
            ("nose-right-elevation", 1.2),
            ("mouth-depression-retraction", 1.0),
            ("eyebrows-left-down", 0.6),
            ("eyebrows-right-down", 0.6),
        ],
    ),
];

/// Everything read from the asset folder once and shared by all people.
#[derive(Debug)]
pub struct HumanAssets {
    dir: PathBuf,
    base: BaseMesh,
    rig: Vec<RigBone>,
    weights: BTreeMap<String, Vec<(u32, f32)>>,
    /// Morph targets read so far: every body built from these assets reads the same few files,
    /// so each is parsed once.
    targets: std::sync::Mutex<BTreeMap<String, Arc<Target>>>,
}

/// Body shape and appearance of one person. Numbers are MakeHuman macro values in [0, 1].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BodyParams {
    /// 0 female … 1 male (default 0.5).
    pub gender: f64,
    /// 0 young adult (25) … 1 old (90) (default 0.1).
    pub age: f64,
    /// 0 short … 1 tall (default 0.5).
    pub height: f64,
    /// 0 thin … 1 heavy (default 0.5). The wheel's `universal-*` weight targets are empty, so
    /// weight is built from the waist, hip and bust circumference targets.
    pub weight: f64,
    /// Skin linear RGB.
    pub skin: [f32; 3],
    /// Shirt linear RGB (torso and upper arms).
    pub shirt: [f32; 3],
    /// Trousers linear RGB (pelvis and legs).
    pub trousers: [f32; 3],
    /// Shoes linear RGB.
    pub shoes: [f32; 3],
    /// Hair linear RGB: short hair painted on the scalp, above a hairline from the top of the
    /// forehead to the nape. `None` (the default) paints none: the shipped suites and the
    /// default intent model's data have bald people, so giving them hair would need a
    /// retrained model.
    pub hair: Option<[f32; 3]>,
}

impl Default for BodyParams {
    fn default() -> Self {
        Self {
            gender: 0.5,
            age: 0.1,
            height: 0.5,
            weight: 0.5,
            skin: [0.72, 0.5, 0.38],
            shirt: [0.12, 0.25, 0.55],
            trousers: [0.15, 0.15, 0.17],
            shoes: [0.06, 0.05, 0.05],
            hair: None,
        }
    }
}

impl HumanAssets {
    /// Reads the base mesh, the `default` rig and its weights from an `mpfb2` folder.
    pub fn load(dir: &Path) -> Result<Self> {
        if !dir.is_dir() {
            return Err(SimError::MissingAsset {
                path: dir.to_path_buf(),
                what: "MakeHuman asset folder",
                hint: " (run scripts/setup, or point HRI_BENCH_ASSETS at the extracted anny/data/mpfb2 folder)".to_owned(),
            });
        }
        let base = BaseMesh::load(&dir.join("3dobjs/base.obj"))?;
        let rig = load_rig(&dir.join("rigs/standard/rig.default.json"))?;
        let weights = load_weights(&dir.join("rigs/standard/weights.default.json"))?;
        Ok(Self {
            dir: dir.to_path_buf(),
            base,
            rig,
            weights,
            targets: std::sync::Mutex::new(BTreeMap::new()),
        })
    }

    /// The asset folder.
    #[must_use]
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    fn target(&self, relative: &str) -> Result<Arc<Target>> {
        // A poisoned lock only means another thread panicked mid-insert; the map stays valid.
        let mut cache = self
            .targets
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        if let Some(target) = cache.get(relative) {
            return Ok(Arc::clone(target));
        }
        let target = Arc::new(load_target(
            &self.dir.join("targets").join(relative),
            self.base.positions.len(),
        )?);
        cache.insert(relative.to_owned(), Arc::clone(&target));
        Ok(target)
    }

    /// Offsets of an expression unit, e.g. `mouth-open`; errors name the known units.
    pub fn expression_unit(&self, unit: &str) -> Result<Target> {
        let dir = self.dir.join("targets/expression/units/caucasian");
        let path = dir.join(format!("{unit}.target.gz"));
        if !path.is_file() {
            let mut known: Vec<String> = std::fs::read_dir(&dir)
                .map(|entries| {
                    entries
                        .filter_map(|e| e.ok())
                        .filter_map(|e| {
                            e.file_name()
                                .to_str()
                                .map(|n| n.trim_end_matches(".target.gz").to_owned())
                        })
                        .collect()
                })
                .unwrap_or_default();
            known.sort();
            return Err(SimError::UnknownName {
                kind: "expression unit",
                name: unit.to_owned(),
                known: known.join(", "),
            });
        }
        load_target(&path, self.base.positions.len())
    }
}

/// Sparse per-vertex offsets in the body frame, metres.
type BodyOffsets = Vec<(u32, Vector3<f64>)>;

/// One skinned bone: pivot (head) in the body frame and its parent.
#[derive(Debug, Clone)]
struct Bone {
    name: String,
    parent: Option<usize>,
    head: Vector3<f64>,
}

/// A person's body built from [`BodyParams`]: rest mesh in the body frame, rig, colours.
#[derive(Debug, Clone)]
pub struct HumanBody {
    params: BodyParams,
    rest: Vec<Vector3<f64>>,
    /// Triangles drawn (indices into `rest`).
    triangles: Vec<[u32; 3]>,
    colors: Vec<[f32; 3]>,
    bones: Vec<Bone>,
    /// Per vertex: up to [`MAX_INFLUENCES`] (bone, weight), weights summing to 1.
    influences: InfluenceTable,
    /// COCO anchors: vertex sets whose skinned centroid is the keypoint.
    keypoints: Vec<Vec<u32>>,
    /// Face vertices (front of the head), for the face box.
    face: Vec<u32>,
    /// Expression offsets loaded so far, body frame, metres.
    expressions: BTreeMap<String, Arc<BodyOffsets>>,
    head_bone: usize,
    /// The bones of [`crate::KEY_JOINTS`] this rig has, in that order.
    key_bones: Vec<usize>,
    /// Coarser meshes, one per [`LOD_CELLS`] entry; built on first use, since truth-only
    /// runs never draw.
    lods: std::sync::OnceLock<Vec<Detail>>,
    /// Per vertex: its index in `truth_rest`, or [`NOT_TRUTH`].
    truth_slot: Vec<u32>,
    /// Rest positions and influences of the vertices the truth reads (keypoint anchors, face,
    /// outline; all that [`HumanBody::pose_for_truth`] skins), ascending: the truth is skinned
    /// from these contiguous copies, not by gathering from the whole mesh.
    truth_rest: Vec<Vector3<f64>>,
    truth_influences: InfluenceTable,
}

/// `truth_slot` of a vertex the truth does not read.
const NOT_TRUTH: u32 = u32::MAX;

/// The state of a person at one instant.
#[derive(Debug, Clone, Default)]
pub struct HumanPose {
    /// Body frame in the world.
    pub root: Isometry3<f64>,
    /// Rotation of each named bone about its head, in its parent's (posed) frame with the body
    /// frame's axes (x forward, y left, z up). Bones not named keep their rest orientation.
    pub bones: BTreeMap<String, UnitQuaternion<f64>>,
    /// Expression units and weights (see [`EXPRESSIONS`] for named expressions).
    pub expression: Vec<(String, f64)>,
}

/// A posed person: world-space vertices and keypoints.
#[derive(Debug, Clone)]
pub struct PosedHuman {
    /// The mesh to draw.
    pub mesh: SceneMesh,
    /// World positions of the 17 COCO keypoints.
    pub keypoints: [Point3<f64>; 17],
    /// World positions of the face vertices: the rim of the face region and a quarter of its
    /// inside (what decides the face box's extent).
    pub face: Vec<Point3<f64>>,
    /// Head position and forward direction in the world (for facing tests).
    pub head: (Point3<f64>, Vector3<f64>),
    /// World positions of the key joints ([`crate::KEY_JOINTS`]), by bone name (bone heads).
    pub joints: BTreeMap<String, Point3<f64>>,
    /// Every [`OUTLINE_STRIDE`]-th vertex in the world: the extent of the body without
    /// rendering it (the oracle truth's box).
    pub outline: Vec<Point3<f64>>,
}

/// Stride of [`PosedHuman::outline`] through the mesh vertices.
pub const OUTLINE_STRIDE: usize = 14;
/// Face vertices this close to the face region's limits (MakeHuman decimetres: 1.5 cm) are
/// all in [`PosedHuman::face`]; of the others, one in [`FACE_INTERIOR_STRIDE`].
const FACE_RIM: f64 = 0.15;
/// See [`FACE_RIM`].
const FACE_INTERIOR_STRIDE: usize = 4;

impl HumanBody {
    /// The parameters it was built from.
    #[must_use]
    pub fn params(&self) -> &BodyParams {
        &self.params
    }

    /// Number of mesh vertices (drawn and helper geometry).
    #[must_use]
    pub fn vertex_count(&self) -> usize {
        self.rest.len()
    }

    /// Rest position of a bone's head (pivot) in the body frame.
    pub fn bone_head(&self, name: &str) -> Result<Vector3<f64>> {
        Ok(self.bones[self.bone(name)?].head)
    }

    fn bone(&self, name: &str) -> Result<usize> {
        self.bones.iter().position(|b| b.name == name).ok_or_else(|| SimError::UnknownName {
            kind: "bone",
            name: name.to_owned(),
            known: "root, spine01..05, neck01..03, head, upperarm01.L, lowerarm01.L, upperleg01.L, lowerleg01.L, foot.L, ... (rig.default.json)".to_owned(),
        })
    }

    /// The rest-pose mesh in the body frame with the expression-free shape (for tests).
    #[must_use]
    pub fn rest_positions(&self) -> &[Vector3<f64>] {
        &self.rest
    }
}

/// The weights of a named expression at `intensity` (0 = none, 1 = full), as unit weights.
pub fn expression_units(name: &str, intensity: f64) -> Result<Vec<(String, f64)>> {
    let (_, units) = EXPRESSIONS
        .iter()
        .find(|(n, _)| *n == name)
        .ok_or_else(|| SimError::UnknownName {
            kind: "expression",
            name: name.to_owned(),
            known: EXPRESSIONS
                .iter()
                .map(|(n, _)| *n)
                .collect::<Vec<_>>()
                .join(", "),
        })?;
    Ok(units
        .iter()
        .map(|(u, w)| ((*u).to_owned(), w * intensity))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Camera, Intrinsics};
    use nalgebra::Translation3;

    /// The face's rim and a quarter of its inside give the box of the whole face region.
    #[test]
    fn the_face_subset_keeps_the_face_box() {
        let assets =
            HumanAssets::load(&assets::default_asset_dir(&hri_perception::cache_dir())).unwrap();
        let mut worst: f64 = 0.0;
        for gender in [0.2, 0.8] {
            let params = BodyParams {
                gender,
                ..BodyParams::default()
            };
            let subset = HumanBody::build(&assets, &params).unwrap();
            let whole = HumanBody::build_with_face_stride(&assets, &params, 1).unwrap();
            assert!(subset.face.len() * 3 < whole.face.len());
            for distance in [1.5, 3.0, 5.0] {
                let camera = Camera::look_at(
                    Intrinsics::from_fov(640, 480, 67.0),
                    Point3::new(0.0, 0.0, 1.2),
                    Point3::new(distance, 0.0, 1.2),
                );
                for yaw in [-60.0f64, -30.0, 0.0, 30.0, 60.0, 80.0] {
                    let pose = HumanPose {
                        root: Isometry3::from_parts(
                            Translation3::new(distance, 0.0, 0.0),
                            UnitQuaternion::from_axis_angle(
                                &Vector3::z_axis(),
                                (180.0 + yaw).to_radians(),
                            ),
                        ),
                        ..HumanPose::default()
                    };
                    let face_box = |body: &HumanBody| {
                        let posed = body.pose_for_truth(&pose).unwrap();
                        crate::truth::person_truth_unrendered(0, &posed, &camera, None)
                            .face_box
                            .unwrap()
                    };
                    let (a, b) = (face_box(&subset), face_box(&whole));
                    let edges = |r: [f64; 4]| [r[0], r[1], r[0] + r[2], r[1] + r[3]];
                    for (x, y) in edges(a).iter().zip(edges(b)) {
                        worst = worst.max((x - y).abs());
                    }
                }
            }
        }
        assert!(worst < 0.5, "face box edges moved by {worst:.2} px");
    }
}
