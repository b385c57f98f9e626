//! Levels of detail: coarser meshes over the same vertices (vertex clustering), chosen by
//! the size of a pixel at the person so that far people cost fewer sub-pixel triangles.

use std::collections::BTreeMap;

use nalgebra::Vector3;

use super::HumanBody;

/// Cell sizes (m) of the precomputed levels of detail, finest first. At 640×480 and 67° a
/// pixel spans 2 mm at 1 m, 6 mm at 3 m and 10 mm at 5 m.
pub(super) const LOD_CELLS: [f64; 6] = [0.004, 0.006, 0.009, 0.013, 0.02, 0.03];
/// A level of detail is drawn when its cells are at most this many pixels wide. Measured
/// against full detail at 1.5, 3 and 5 m, front and side (640×480, 67°): 3.5 pixels change at
/// most 3.6 % of a person's mask pixels (at 5 m, where a person is about 100 px tall: a
/// quarter of a pixel along the outline on average) and 4.9 grey levels on average inside
/// it, and draw 2–4× fewer triangles; lavapipe's frame is mostly per triangle (bench render,
/// 3 people on one core: 37 ms at full detail, 24 ms at 2.5 pixels, 20.5 ms at 3.5).
pub const LOD_CELL_PIXELS: f64 = 3.5;

/// One level of detail: the vertices it keeps and its triangles over them.
#[derive(Debug, Clone)]
pub(super) struct Detail {
    /// The body vertices this level draws, ascending.
    pub(super) vertices: Vec<u32>,
    /// Triangles, indexing `vertices`.
    pub(super) triangles: Vec<[u32; 3]>,
}

impl HumanBody {
    /// The levels of detail, clustered the first time they are asked for.
    pub(super) fn lods(&self) -> &[Detail] {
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
}

/// Vertex clustering: vertices of one colour (material or clothing region) that share a
/// `cell`-sized grid cube collapse onto the one nearest their mean; triangles follow and those
/// that collapse to a line or point, or repeat, are dropped. The result indexes the original
/// vertices. Deterministic.
pub(super) fn cluster_triangles(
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
