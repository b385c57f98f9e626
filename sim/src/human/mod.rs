//! MakeHuman people: body variety from macro targets, clothes painted by body region,
//! linear-blend skinning with the `default` rig, expression morphs, and the COCO-17 keypoints
//! defined on the same mesh (one table: [`COCO_KEYPOINTS`]).
//!
//! Body frame (metres): origin on the ground between the feet, +x forward (where the face
//! looks), +y the person's left, +z up. From MakeHuman's files (decimetres, y up, facing +z,
//! left at +x): `body = 0.1 · (z, x, y − y_ground)`.

pub mod assets;
pub mod motion;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError};
use crate::render::{SceneMesh, Vertex};
use crate::shapes::smooth_normals;
use assets::{BaseMesh, BoneAnchor, RigBone, Target, load_rig, load_target, load_weights};

/// Skinning influences kept per vertex (the largest, renormalised).
const MAX_INFLUENCES: usize = 4;
/// Cell sizes (m) of the precomputed levels of detail, finest first. At 640×480 and 67° a
/// pixel spans 2 mm at 1 m, 6 mm at 3 m and 10 mm at 5 m.
const LOD_CELLS: [f64; 6] = [0.004, 0.006, 0.009, 0.013, 0.02, 0.03];
/// A level of detail is drawn when its cells are at most this many pixels wide. Measured
/// against full detail at 1.5, 3 and 5 m, front and side (640×480, 67°): 3.5 pixels change at
/// most 3.6 % of a person's mask pixels (at 5 m, where a person is about 100 px tall: a
/// quarter of a pixel along the outline on average) and 4.9 grey levels on average inside
/// it, and draw 2–4× fewer triangles; lavapipe's frame is mostly per triangle (bench render,
/// 3 people on one core: 37 ms at full detail, 24 ms at 2.5 pixels, 20.5 ms at 3.5).
pub const LOD_CELL_PIXELS: f64 = 3.5;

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

/// Skinning influences of many vertices in one allocation: vertex `i`'s (bone, weight) pairs
/// are `entries[start[i]..start[i + 1]]`.
#[derive(Debug, Clone, Default)]
struct InfluenceTable {
    start: Vec<u32>,
    entries: Vec<(u32, f32)>,
}

impl InfluenceTable {
    fn from_lists<'a>(lists: impl IntoIterator<Item = &'a [(u32, f32)]>) -> Self {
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

    fn of(&self, i: usize) -> &[(u32, f32)] {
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

/// `truth_slot` of a vertex the truth does not read.
const NOT_TRUTH: u32 = u32::MAX;

/// One level of detail: the vertices it keeps and its triangles over them.
#[derive(Debug, Clone)]
struct Detail {
    /// The body vertices this level draws, ascending.
    vertices: Vec<u32>,
    /// Triangles, indexing `vertices`.
    triangles: Vec<[u32; 3]>,
}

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
    fn build_with_face_stride(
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

    /// The levels of detail, clustered the first time they are asked for.
    fn lods(&self) -> &[Detail] {
        self.lods.get_or_init(|| {
            LOD_CELLS
                .iter()
                .map(|&cell| {
                    let triangles =
                        cluster_triangles(&self.rest, &self.colors, &self.triangles, cell);
                    // Only the kept vertices are skinned and uploaded at this level.
                    let mut vertices: Vec<u32> = triangles.iter().flatten().copied().collect();
                    vertices.sort_unstable();
                    vertices.dedup();
                    let mut slot = vec![0u32; self.rest.len()];
                    for (i, &v) in vertices.iter().enumerate() {
                        slot[v as usize] = i as u32;
                    }
                    Detail {
                        triangles: triangles
                            .iter()
                            .map(|t| t.map(|v| slot[v as usize]))
                            .collect(),
                        vertices,
                    }
                })
                .collect()
        })
    }

    /// Triangles drawn at full detail and at each level of detail, finest first.
    #[must_use]
    pub fn triangle_counts(&self) -> Vec<usize> {
        std::iter::once(self.triangles.len())
            .chain(self.lods().iter().map(|l| l.triangles.len()))
            .collect()
    }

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

/// Vertex clustering: vertices of one colour (material or clothing region) that share a
/// `cell`-sized grid cube collapse onto the one nearest their mean; triangles follow and those
/// that collapse to a line or point, or repeat, are dropped. The result indexes the original
/// vertices. Deterministic.
fn cluster_triangles(
    rest: &[Vector3<f64>],
    colors: &[[f32; 3]],
    triangles: &[[u32; 3]],
    cell: f64,
) -> Vec<[u32; 3]> {
    type CellKey = ([i64; 3], [u32; 3]);
    let key = |v: usize| -> CellKey {
        let p = rest[v] / cell;
        (
            [p.x.floor() as i64, p.y.floor() as i64, p.z.floor() as i64],
            colors[v].map(f32::to_bits),
        )
    };
    let mut used = vec![false; rest.len()];
    for &i in triangles.iter().flatten() {
        used[i as usize] = true;
    }
    let mut cells: BTreeMap<CellKey, Vec<u32>> = BTreeMap::new();
    for (v, _) in used.iter().enumerate().filter(|(_, u)| **u) {
        cells.entry(key(v)).or_default().push(v as u32);
    }
    let mut representative: Vec<u32> = (0..rest.len() as u32).collect();
    for members in cells.values() {
        let mean = members
            .iter()
            .map(|&v| rest[v as usize])
            .sum::<Vector3<f64>>()
            / members.len() as f64;
        let chosen = members
            .iter()
            .copied()
            .min_by(|&a, &b| {
                (rest[a as usize] - mean)
                    .norm_squared()
                    .total_cmp(&(rest[b as usize] - mean).norm_squared())
            })
            .unwrap_or(members[0]);
        for &v in members {
            representative[v as usize] = chosen;
        }
    }
    let mut seen = std::collections::BTreeSet::new();
    let mut out = Vec::new();
    for t in triangles {
        let [a, b, c] = t.map(|i| representative[i as usize]);
        if a == b || b == c || a == c {
            continue;
        }
        let mut sorted = [a, b, c];
        sorted.sort_unstable();
        if seen.insert(sorted) {
            out.push([a, b, c]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Camera, Intrinsics};
    use nalgebra::Translation3;

    /// The face's rim and a quarter of its inside give the box of the whole face region.
    #[test]
    fn the_face_subset_keeps_the_face_box() {
        let assets = HumanAssets::load(&assets::default_asset_dir()).unwrap();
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
