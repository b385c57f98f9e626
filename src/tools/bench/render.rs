//! `hri-bench bench render`: frames/s of the render side, side by side with pyrender.

use std::path::{Path, PathBuf};
use std::time::Instant;

use hri_sim::human::motion::{MotionState, Proportions, bone_rotations, placement};
use hri_sim::human::{BodyParams, HumanAssets, HumanBody, HumanPose};
use hri_sim::{Camera, Intrinsics, RenderOptions, Renderer, Room, Scene, SceneMesh};
use indicatif::ProgressBar;
use nalgebra::Point3;
use serde::Serialize;

use super::{median, run_peer_script};
use crate::error::{Error, Result};

/// What `bench render` measures.
#[derive(Debug, Clone)]
pub struct RenderBenchOptions {
    /// Frames measured per case.
    pub frames: usize,
    /// Image width, px.
    pub width: u32,
    /// Image height, px.
    pub height: u32,
    /// Python with pyrender for the peer run (default: the venv that `scripts/setup --peer` makes).
    pub peer_python: Option<PathBuf>,
    /// Draw people at full detail instead of the level of detail of their distance
    /// (`HumanBody::pose_with_detail`), which is what the scenarios draw.
    pub full_detail: bool,
    /// Skip the peer run.
    pub no_peer: bool,
}

impl Default for RenderBenchOptions {
    fn default() -> Self {
        Self {
            frames: 40,
            width: 640,
            height: 480,
            peer_python: None,
            full_detail: false,
            no_peer: false,
        }
    }
}

/// One scene size.
#[derive(Debug, Clone, Serialize)]
pub struct RenderCase {
    /// People in the scene.
    pub people: usize,
    /// Skin every person, build the scene, render colour + ids + depth, read back.
    pub full_frame_ms: f64,
    /// Frames per second of full frames.
    pub full_frame_fps: f64,
    /// CPU time of the process per full frame, all threads (not counting time the machine
    /// gave to others: on a shared machine this is the steadier figure).
    pub full_frame_cpu_ms: f64,
    /// Of which: CPU skinning of the people.
    pub skinning_ms: f64,
    /// Triangles drawn in the last frame (room and people).
    pub triangles: usize,
    /// The same, scene fixed: render colour + ids + depth and read back.
    pub render_only_ms: f64,
    /// pyrender drawing the same fixed scene (colour + depth readback), when available.
    pub peer_render_ms: Option<f64>,
    /// peer_render_ms / render_only_ms, from this run.
    pub peer_ratio: Option<f64>,
}

/// `bench render`'s figures.
#[derive(Debug, Clone, Serialize)]
pub struct RenderReport {
    /// The wgpu adapter.
    pub adapter: String,
    /// px.
    pub width: u32,
    /// px.
    pub height: u32,
    /// Frames measured per case.
    pub frames: usize,
    /// Whether people were drawn at full detail.
    pub full_detail: bool,
    /// 1 and 3 people.
    pub cases: Vec<RenderCase>,
    /// How the peer ran, or why not.
    pub peer: String,
}

fn write_scene(dir: &Path, scene: &Scene, camera: &Camera) -> Result<()> {
    crate::error::create_dir(dir)?;
    let mut names = Vec::new();
    for (k, mesh) in scene.meshes.iter().enumerate() {
        let name = format!("mesh_{k}.bin");
        let mut bytes = Vec::new();
        bytes.extend((mesh.vertices.len() as u32).to_le_bytes());
        bytes.extend((mesh.indices.len() as u32).to_le_bytes());
        for field in 0..3 {
            for v in &mesh.vertices {
                let values = [v.position, v.normal, v.color][field];
                for x in values {
                    bytes.extend(x.to_le_bytes());
                }
            }
        }
        for i in &mesh.indices {
            bytes.extend(i.to_le_bytes());
        }
        crate::error::write(&dir.join(&name), bytes)?;
        names.push(name);
    }
    let m = camera.world_from_camera.to_homogeneous();
    let rows: Vec<Vec<f64>> = (0..4)
        .map(|r| (0..4).map(|c| m[(r, c)]).collect())
        .collect();
    let k = camera.intrinsics;
    let desc = serde_json::json!({
        "meshes": names,
        "intrinsics": {"width": k.width, "height": k.height, "fx": k.fx, "fy": k.fy, "cx": k.cx, "cy": k.cy},
        "world_from_camera": rows,
        "ambient": scene.ambient,
        "background": scene.background,
        "light_direction": [scene.light_direction.x, scene.light_direction.y, scene.light_direction.z],
    });
    crate::error::write(&dir.join("scene.json"), desc.to_string())?;
    Ok(())
}

fn default_peer_python() -> PathBuf {
    crate::paths::cache_dir().join("peer-venv/bin/python")
}

fn run_peer(python: &Path, dir: &Path, frames: usize) -> Result<f64> {
    let value = run_peer_script(
        python,
        "scripts/peer_render.py",
        &[dir.as_os_str(), frames.to_string().as_ref()],
        &[("PYOPENGL_PLATFORM", "egl")],
    )?;
    value["median_ms"]
        .as_f64()
        .ok_or_else(|| Error::invalid("pyrender", "no median_ms in its output"))
}

/// The room and every body posed at time `t`, walking across the view at 2.5–3.5 m, so the
/// load stays the same every frame.
fn walking_people(
    bodies: &[HumanBody],
    proportions: &[Proportions],
    room_mesh: &SceneMesh,
    camera: &Camera,
    floor_z: f64,
    t: f64,
    full_detail: bool,
) -> Result<Vec<SceneMesh>> {
    let mut meshes: Vec<SceneMesh> = vec![room_mesh.clone()];
    for (i, (body, p)) in bodies.iter().zip(proportions).enumerate() {
        // Walking across the view at 2.5–3.5 m, so the load stays the same every frame.
        let x = 2.5 + 0.5 * i as f64;
        let y = 1.2 - (1.2 * t + 0.8 * i as f64).rem_euclid(2.4);
        let root = placement(x, y, floor_z, -std::f64::consts::FRAC_PI_2);
        let state = MotionState {
            speed: 1.2,
            gait_phase: t * 0.9,
            ..MotionState::default()
        };
        let pose = HumanPose {
            root,
            bones: bone_rotations(p, &root, &state),
            expression: Vec::new(),
        };
        let pixel = if full_detail {
            0.0
        } else {
            camera.pixel_size_at(&Point3::from(root.translation.vector))
        };
        meshes.push(body.pose_with_detail(&pose, i as u32 + 1, pixel)?.mesh);
    }
    Ok(meshes)
}

/// One scene of `people` walking: full frames (skinning, render, readback), render only, and
/// pyrender on the last scene when `peer_python` is given; the peer's failure, if any.
#[allow(clippy::too_many_arguments)] // The scene's parts, each borrowed from the one set-up.
fn render_case(
    args: &RenderBenchOptions,
    people: usize,
    assets: &HumanAssets,
    room: &Room,
    camera: &Camera,
    renderer: &mut Renderer,
    peer_python: Option<&Path>,
    progress: &ProgressBar,
) -> Result<(RenderCase, Option<String>)> {
    progress.set_message(format!("{people} people: full frames"));
    let bodies: Vec<HumanBody> = (0..people)
        .map(|i| {
            HumanBody::build(
                assets,
                &BodyParams {
                    gender: if i % 2 == 0 { 0.8 } else { 0.2 },
                    ..BodyParams::default()
                },
            )
        })
        .collect::<Result<_, _>>()?;
    let proportions: Vec<Proportions> = bodies
        .iter()
        .map(Proportions::of)
        .collect::<Result<_, _>>()?;
    let room_mesh = room.mesh();
    let mut full = Vec::with_capacity(args.frames);
    let mut full_cpu = Vec::with_capacity(args.frames);
    let mut skinning = Vec::with_capacity(args.frames);
    let mut last_scene = Scene::default();
    let render_options = RenderOptions {
        instance_ids: true,
        depth: true,
    };
    for frame in 0..=args.frames {
        let t = frame as f64 / 15.0;
        let start = Instant::now();
        let cpu_start = crate::process::cpu_time_s();
        let meshes = walking_people(
            &bodies,
            &proportions,
            &room_mesh,
            camera,
            room.floor_z,
            t,
            args.full_detail,
        )?;
        let skinned = start.elapsed().as_secs_f64() * 1e3;
        let scene = Scene {
            meshes,
            ..Scene::default()
        };
        renderer.render(&scene, camera, render_options)?;
        // Frame 0 compiles shaders and allocates targets: not measured.
        if frame > 0 {
            full.push(start.elapsed().as_secs_f64() * 1e3);
            full_cpu.push((crate::process::cpu_time_s() - cpu_start) * 1e3);
            skinning.push(skinned);
            progress.inc(1);
        }
        last_scene = scene;
    }
    progress.set_message(format!("{people} people: render only"));
    let mut render_only = Vec::with_capacity(args.frames);
    for _ in 0..args.frames {
        let start = Instant::now();
        renderer.render(&last_scene, camera, render_options)?;
        render_only.push(start.elapsed().as_secs_f64() * 1e3);
        progress.inc(1);
    }
    let render_only = median(render_only);
    let mut peer_failure = None;
    let peer_render_ms = if let Some(peer_python) = peer_python {
        progress.set_message(format!("{people} people: pyrender"));
        let dir =
            std::env::temp_dir().join(format!("hri-bench-peer-{}-{people}", std::process::id()));
        write_scene(&dir, &last_scene, camera)?;
        let result = run_peer(peer_python, &dir, args.frames);
        let _ = std::fs::remove_dir_all(&dir);
        match result {
            Ok(ms) => Some(ms),
            Err(e) => {
                peer_failure = Some(format!("pyrender failed: {e}"));
                None
            }
        }
    } else {
        None
    };
    let full_ms = median(full);
    let case = RenderCase {
        people,
        full_frame_ms: full_ms,
        full_frame_fps: 1e3 / full_ms,
        full_frame_cpu_ms: median(full_cpu),
        skinning_ms: median(skinning),
        triangles: last_scene.meshes.iter().map(|m| m.indices.len() / 3).sum(),
        render_only_ms: render_only,
        peer_render_ms,
        peer_ratio: peer_render_ms.map(|p| p / render_only),
    };
    Ok((case, peer_failure))
}

/// Skinning, render and readback per frame with 1 and 3 walking people, and pyrender on the
/// same scene when it is installed. `progress` counts frames.
pub fn measure(options: &RenderBenchOptions, progress: &ProgressBar) -> Result<RenderReport> {
    let args = options;
    if args.frames == 0 {
        return Err(Error::invalid("--frames", "0; expected at least 1"));
    }
    let assets = HumanAssets::load(&crate::paths::asset_dir())?;
    let room = Room::default();
    let camera = Camera::look_at(
        Intrinsics::from_fov(args.width, args.height, hri_sim::DEFAULT_HFOV_DEG),
        Point3::new(0.1, 0.0, room.floor_z + 1.2),
        Point3::new(3.0, 0.0, room.floor_z + 1.1),
    );
    let mut renderer = Renderer::new()?;
    let peer_python = args.peer_python.clone().unwrap_or_else(default_peer_python);
    let peer_available = !args.no_peer && peer_python.is_file();
    progress.set_length((args.frames * 2 * 2) as u64);
    let mut cases = Vec::new();
    let mut peer_note = if peer_available {
        format!("pyrender via {}", peer_python.display())
    } else if args.no_peer {
        "skipped (--no-peer)".to_owned()
    } else {
        format!(
            "not run: no Python at {} (scripts/setup --peer installs pyrender there)",
            peer_python.display()
        )
    };
    for people in [1usize, 3] {
        let peer = peer_available.then_some(peer_python.as_path());
        let (case, peer_failure) = render_case(
            args,
            people,
            &assets,
            &room,
            &camera,
            &mut renderer,
            peer,
            progress,
        )?;
        if let Some(failure) = peer_failure {
            peer_note = failure;
        }
        cases.push(case);
    }
    Ok(RenderReport {
        adapter: renderer.adapter_description(),
        width: args.width,
        height: args.height,
        frames: args.frames,
        full_detail: args.full_detail,
        cases,
        peer: peer_note,
    })
}
