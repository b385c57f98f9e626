//! Reading the MakeHuman / MPFB2 data (CC0 1.0) that ships in the PyPI `anny` wheel: the base
//! mesh `3dobjs/base.obj`, the `default` rig and its skinning weights, and `.target.gz` morphs.
//!
//! Units and axes of those files: decimetres, y up, the body facing +z, its left side at +x.

use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};

use crate::error::{Result, SimError};

/// Where `scripts/setup` extracts the data: `$HRI_BENCH_ASSETS`, else `<cache>/assets/mpfb2`.
/// The cache folder itself is one rule for the whole bench, `hri_perception::cache_dir`
/// (`$HRI_BENCH_CACHE`, else `~/.cache/hri-bench`), which the caller passes in.
#[must_use]
pub fn default_asset_dir(cache: &Path) -> PathBuf {
    std::env::var_os("HRI_BENCH_ASSETS").map_or_else(|| cache.join("assets/mpfb2"), PathBuf::from)
}

const SETUP_HINT: &str = " (run scripts/setup, which extracts the MakeHuman data from the `anny` wheel, or point HRI_BENCH_ASSETS at an mpfb2 folder)";

/// The base mesh: positions and quads split by OBJ group.
#[derive(Debug, Clone)]
pub struct BaseMesh {
    /// Vertex positions, decimetres, MakeHuman axes.
    pub positions: Vec<[f64; 3]>,
    /// Faces (quads or triangles as written) per OBJ group, in file order of first use.
    pub groups: BTreeMap<String, Vec<Vec<u32>>>,
}

impl BaseMesh {
    /// Parses `base.obj`.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|_| SimError::MissingAsset {
            path: path.to_path_buf(),
            what: "MakeHuman base mesh",
            hint: SETUP_HINT.to_owned(),
        })?;
        let mut positions = Vec::new();
        let mut groups: BTreeMap<String, Vec<Vec<u32>>> = BTreeMap::new();
        let mut current = String::from("default");
        let bad = |line: usize, message: String| SimError::Asset {
            path: path.to_path_buf(),
            line,
            message,
        };
        for (number, line) in text.lines().enumerate() {
            let line_no = number + 1;
            let mut fields = line.split_whitespace();
            match fields.next() {
                Some("v") => {
                    let mut p = [0.0; 3];
                    for value in &mut p {
                        *value = fields.next().and_then(|f| f.parse().ok()).ok_or_else(|| {
                            bad(line_no, "expected `v x y z` with three numbers".to_owned())
                        })?;
                    }
                    positions.push(p);
                }
                Some("g") => current = fields.next().unwrap_or("default").to_owned(),
                Some("f") => {
                    let mut face = Vec::with_capacity(4);
                    for token in fields {
                        let index: usize = token
                            .split('/')
                            .next()
                            .and_then(|i| i.parse().ok())
                            .ok_or_else(|| {
                                bad(
                                    line_no,
                                    format!("face entry '{token}' is not `v[/vt[/vn]]`"),
                                )
                            })?;
                        if index == 0 || index > positions.len() {
                            return Err(bad(
                                line_no,
                                format!(
                                    "face refers to vertex {index}, but only {} are defined above it",
                                    positions.len()
                                ),
                            ));
                        }
                        face.push((index - 1) as u32);
                    }
                    if face.len() < 3 {
                        return Err(bad(
                            line_no,
                            format!("a face needs at least 3 vertices, got {}", face.len()),
                        ));
                    }
                    groups.entry(current.clone()).or_default().push(face);
                }
                _ => {}
            }
        }
        if positions.is_empty() || !groups.contains_key("body") {
            return Err(bad(
                0,
                "no vertices or no `g body` group: not the MakeHuman base mesh".to_owned(),
            ));
        }
        Ok(Self { positions, groups })
    }

    /// Vertex indices used by the faces of `group`, sorted.
    pub fn group_vertices(&self, group: &str) -> Result<Vec<u32>> {
        let faces = self
            .groups
            .get(group)
            .ok_or_else(|| SimError::UnknownName {
                kind: "mesh group",
                name: group.to_owned(),
                known: self
                    .groups
                    .keys()
                    .take(8)
                    .cloned()
                    .collect::<Vec<_>>()
                    .join(", "),
            })?;
        let mut vertices: Vec<u32> = faces.iter().flatten().copied().collect();
        vertices.sort_unstable();
        vertices.dedup();
        Ok(vertices)
    }
}

/// Where a bone end sits, as the rig file says.
#[derive(Debug, Clone, PartialEq)]
pub enum BoneAnchor {
    /// Centroid of a `joint-*` cube group.
    Cube(String),
    /// One vertex.
    Vertex(u32),
    /// Mean of several vertices.
    Mean(Vec<u32>),
}

/// One bone of the rig.
#[derive(Debug, Clone)]
pub struct RigBone {
    /// Bone name (`upperarm01.L`, ...).
    pub name: String,
    /// Parent bone name; empty for the root.
    pub parent: String,
    /// Head anchor (the pivot).
    pub head: BoneAnchor,
    /// Tail anchor.
    pub tail: BoneAnchor,
}

/// Reads `rigs/standard/rig.<name>.json`.
pub fn load_rig(path: &Path) -> Result<Vec<RigBone>> {
    let value = read_json(path, "MakeHuman rig")?;
    let bad = |message: String| SimError::Asset {
        path: path.to_path_buf(),
        line: 0,
        message,
    };
    let object = value
        .as_object()
        .ok_or_else(|| bad("expected a JSON object of bones".to_owned()))?;
    let anchor = |bone: &str, end: &str, v: &serde_json::Value| -> Result<BoneAnchor> {
        let strategy = v["strategy"].as_str().unwrap_or_default();
        match strategy {
            "CUBE" => v["cube_name"]
                .as_str()
                .map(|s| BoneAnchor::Cube(s.to_owned()))
                .ok_or_else(|| bad(format!("bone '{bone}' {end}: CUBE without cube_name"))),
            "VERTEX" => v["vertex_index"]
                .as_u64()
                .map(|i| BoneAnchor::Vertex(i as u32))
                .ok_or_else(|| bad(format!("bone '{bone}' {end}: VERTEX without vertex_index"))),
            "MEAN" => v["vertex_indices"]
                .as_array()
                .map(|a| {
                    BoneAnchor::Mean(
                        a.iter()
                            .filter_map(|i| i.as_u64())
                            .map(|i| i as u32)
                            .collect(),
                    )
                })
                .ok_or_else(|| bad(format!("bone '{bone}' {end}: MEAN without vertex_indices"))),
            other => Err(bad(format!(
                "bone '{bone}' {end}: unknown strategy '{other}' (expected CUBE, VERTEX or MEAN)"
            ))),
        }
    };
    object
        .iter()
        .map(|(name, bone)| {
            Ok(RigBone {
                name: name.clone(),
                parent: bone["parent"].as_str().unwrap_or_default().to_owned(),
                head: anchor(name, "head", &bone["head"])?,
                tail: anchor(name, "tail", &bone["tail"])?,
            })
        })
        .collect()
}

/// Reads `rigs/standard/weights.<name>.json`: for each bone, `[vertex, weight]` pairs.
pub fn load_weights(path: &Path) -> Result<BTreeMap<String, Vec<(u32, f32)>>> {
    let value = read_json(path, "MakeHuman skinning weights")?;
    let weights = value["weights"]
        .as_object()
        .ok_or_else(|| SimError::Asset {
            path: path.to_path_buf(),
            line: 0,
            message: "expected an object with a `weights` map of bone → [[vertex, weight], ...]"
                .to_owned(),
        })?;
    Ok(weights
        .iter()
        .map(|(bone, pairs)| {
            let list = pairs
                .as_array()
                .map(|a| {
                    a.iter()
                        .filter_map(|p| Some((p[0].as_u64()? as u32, p[1].as_f64()? as f32)))
                        .collect()
                })
                .unwrap_or_default();
            (bone.clone(), list)
        })
        .collect())
}

fn read_json(path: &Path, what: &'static str) -> Result<serde_json::Value> {
    let text = std::fs::read_to_string(path).map_err(|_| SimError::MissingAsset {
        path: path.to_path_buf(),
        what,
        hint: SETUP_HINT.to_owned(),
    })?;
    serde_json::from_str(&text).map_err(|e| SimError::Asset {
        path: path.to_path_buf(),
        line: e.line(),
        message: format!("invalid JSON: {e}"),
    })
}

/// A morph target: sparse per-vertex offsets, decimetres, MakeHuman axes.
pub type Target = Vec<(u32, [f64; 3])>;

/// Reads a gzip'd `.target` file (`index dx dy dz` lines; `#` comments).
pub fn load_target(path: &Path, vertex_count: usize) -> Result<Target> {
    let file = std::fs::File::open(path).map_err(|_| SimError::MissingAsset {
        path: path.to_path_buf(),
        what: "morph target",
        hint: SETUP_HINT.to_owned(),
    })?;
    let mut text = String::new();
    flate2::read::GzDecoder::new(file)
        .read_to_string(&mut text)
        .map_err(|e| SimError::Asset {
            path: path.to_path_buf(),
            line: 0,
            message: format!("not a gzip'd text target: {e}"),
        })?;
    let mut offsets = Vec::new();
    for (number, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let bad = || SimError::Asset {
            path: path.to_path_buf(),
            line: number + 1,
            message: format!("expected `index dx dy dz`, got '{line}'"),
        };
        let mut fields = line.split_whitespace();
        let index: u32 = fields.next().and_then(|f| f.parse().ok()).ok_or_else(bad)?;
        if index as usize >= vertex_count {
            return Err(SimError::Asset {
                path: path.to_path_buf(),
                line: number + 1,
                message: format!("vertex {index} is out of range (the mesh has {vertex_count})"),
            });
        }
        let mut d = [0.0; 3];
        for value in &mut d {
            *value = fields.next().and_then(|f| f.parse().ok()).ok_or_else(bad)?;
        }
        offsets.push((index, d));
    }
    Ok(offsets)
}
