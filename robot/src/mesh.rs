//! Mesh references in URDFs: resolving `package://` and relative paths, and reading STL, COLLADA
//! and OBJ files into one triangle-mesh type.

use std::path::{Path, PathBuf};

/// A triangle mesh in the link's units (metres after the URDF `scale` is applied).
#[derive(Debug, Clone, PartialEq)]
pub struct TriMesh {
    /// Vertex positions.
    pub vertices: Vec<[f32; 3]>,
    /// Triangles as indices into `vertices`.
    pub triangles: Vec<[u32; 3]>,
}

impl TriMesh {
    /// The same mesh with every vertex multiplied component-wise by `scale`.
    #[must_use]
    pub fn scaled(&self, scale: [f64; 3]) -> TriMesh {
        TriMesh {
            vertices: self
                .vertices
                .iter()
                .map(|v| {
                    [
                        (f64::from(v[0]) * scale[0]) as f32,
                        (f64::from(v[1]) * scale[1]) as f32,
                        (f64::from(v[2]) * scale[2]) as f32,
                    ]
                })
                .collect(),
            triangles: self.triangles.clone(),
        }
    }
}

/// Where mesh files are looked for.
///
/// A `package://NAME/rest` reference is tried as `ROOT/NAME/rest` for every search root, then
/// as `ROOT/rest` for a root whose last component is `NAME` itself. A relative path is tried
/// against the URDF's own folder first, then against every search root. `file://` and absolute
/// paths are used as they are.
#[derive(Debug, Clone, Default)]
pub struct MeshResolver {
    /// Folders to search, in order.
    pub search_roots: Vec<PathBuf>,
}

impl MeshResolver {
    /// A resolver over the given roots.
    #[must_use]
    pub fn new(search_roots: Vec<PathBuf>) -> Self {
        Self { search_roots }
    }

    /// The candidate paths for `filename`, in the order they are tried.
    #[must_use]
    pub fn candidates(&self, filename: &str, urdf_dir: Option<&Path>) -> Vec<PathBuf> {
        let mut out = Vec::new();
        if let Some(rest) = filename.strip_prefix("package://") {
            let (package, inner) = rest.split_once('/').unwrap_or((rest, ""));
            for root in &self.search_roots {
                out.push(root.join(package).join(inner));
            }
            for root in &self.search_roots {
                if root.file_name().is_some_and(|n| n == package) {
                    out.push(root.join(inner));
                }
            }
        } else if let Some(abs) = filename.strip_prefix("file://") {
            out.push(PathBuf::from(abs));
        } else {
            let path = Path::new(filename);
            if path.is_absolute() {
                out.push(path.to_path_buf());
            } else {
                if let Some(dir) = urdf_dir {
                    out.push(dir.join(path));
                }
                for root in &self.search_roots {
                    out.push(root.join(path));
                }
            }
        }
        out
    }

    /// The first candidate that exists, or every path tried.
    pub fn resolve(
        &self,
        filename: &str,
        urdf_dir: Option<&Path>,
    ) -> Result<PathBuf, Vec<PathBuf>> {
        let candidates = self.candidates(filename, urdf_dir);
        match candidates.iter().find(|p| p.is_file()) {
            Some(found) => Ok(found.clone()),
            None => Err(candidates),
        }
    }
}

/// Reads an STL (binary or ASCII), COLLADA (`.dae`, honouring `<unit meter=...>`) or Wavefront
/// OBJ file into one merged triangle mesh. The error is a human-readable reason.
pub fn load_mesh_file(path: &Path) -> Result<TriMesh, String> {
    let extension = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    let loader = mesh_loader::Loader::default();
    let scene = match extension.as_str() {
        "stl" => loader.load_stl(path),
        "dae" => loader.load_collada(path),
        "obj" => loader.load_obj(path),
        other => {
            return Err(format!(
                "unsupported mesh format '.{other}' (expected .stl, .dae or .obj)"
            ));
        }
    }
    .map_err(|e| e.to_string())?;

    let mut mesh = TriMesh {
        vertices: Vec::new(),
        triangles: Vec::new(),
    };
    for part in &scene.meshes {
        let offset = u32::try_from(mesh.vertices.len())
            .map_err(|_| "mesh has more than 2^32 vertices".to_owned())?;
        mesh.vertices.extend_from_slice(&part.vertices);
        mesh.triangles.extend(
            part.faces
                .iter()
                .map(|f| [f[0] + offset, f[1] + offset, f[2] + offset]),
        );
    }
    if mesh.triangles.is_empty() {
        return Err("the file holds no triangles".to_owned());
    }
    let vertex_count = mesh.vertices.len();
    if let Some(bad) = mesh
        .triangles
        .iter()
        .flatten()
        .find(|&&i| i as usize >= vertex_count)
    {
        return Err(format!(
            "a face refers to vertex {bad}, but the mesh has {vertex_count}"
        ));
    }
    Ok(mesh)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn package_urls_try_every_root_then_roots_named_like_the_package() {
        let resolver = MeshResolver::new(vec![
            PathBuf::from("/a"),
            PathBuf::from("/b/my_description"),
        ]);
        let tried = resolver.candidates("package://my_description/meshes/x.stl", None);
        assert_eq!(
            tried,
            vec![
                PathBuf::from("/a/my_description/meshes/x.stl"),
                PathBuf::from("/b/my_description/my_description/meshes/x.stl"),
                PathBuf::from("/b/my_description/meshes/x.stl"),
            ]
        );
    }

    #[test]
    fn relative_paths_try_the_urdf_folder_first() {
        let resolver = MeshResolver::new(vec![PathBuf::from("/root")]);
        let tried = resolver.candidates("meshes/x.obj", Some(Path::new("/urdf")));
        assert_eq!(
            tried,
            vec![
                PathBuf::from("/urdf/meshes/x.obj"),
                PathBuf::from("/root/meshes/x.obj"),
            ]
        );
    }

    #[test]
    fn unsupported_extensions_are_named() {
        let err = load_mesh_file(Path::new("/nonexistent/mesh.ply")).unwrap_err();
        assert!(err.contains(".ply"), "{err}");
    }
}
