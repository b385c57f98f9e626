//! `hri-bench bench render`: frames/s of the render side, side by side with pyrender.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use anyhow::{Context, bail};
use clap::Args;
use hri_sim::human::motion::{MotionState, Proportions, bone_rotations, placement};
use hri_sim::human::{BodyParams, HumanAssets, HumanBody, HumanPose, assets::default_asset_dir};
use hri_sim::{Camera, Intrinsics, RenderOptions, Renderer, Room, Scene, SceneMesh};
use indicatif::{ProgressBar, ProgressStyle};
use nalgebra::Point3;
use serde::Serialize;

#[derive(Debug, Args)]
pub struct RenderBenchArgs {
    /// Frames measured per case.
    #[arg(long, default_value_t = 40)]
    frames: usize,
    /// Image width, px.
    #[arg(long, default_value_t = 640)]
    width: u32,
    /// Image height, px.
    #[arg(long, default_value_t = 480)]
    height: u32,
    /// Python with pyrender for the peer run (default: the venv that `scripts/setup --peer` makes).
    #[arg(long)]
    peer_python: Option<PathBuf>,
    /// Draw people at full detail instead of the level of detail of their distance
    /// (`HumanBody::pose_with_detail`), which is what the scenarios draw.
    #[arg(long)]
    full_detail: bool,
    /// Skip the peer run.
    #[arg(long)]
    no_peer: bool,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Serialize)]
struct Case {
    people: usize,
    /// Skin every person, build the scene, render colour + ids + depth, read back.
    full_frame_ms: f64,
    full_frame_fps: f64,
    /// CPU time of the process per full frame, all threads (not counting time the machine
    /// gave to others: on a shared machine this is the steadier figure).
    full_frame_cpu_ms: f64,
    /// Of which: CPU skinning of the people.
    skinning_ms: f64,
    /// Triangles drawn in the last frame (room and people).
    triangles: usize,
    /// The same, scene fixed: render colour + ids + depth and read back.
    render_only_ms: f64,
    /// pyrender drawing the same fixed scene (colour + depth readback), when available.
    peer_render_ms: Option<f64>,
    /// peer_render_ms / render_only_ms, from this run.
    peer_ratio: Option<f64>,
}

#[derive(Debug, Serialize)]
struct Report {
    adapter: String,
    width: u32,
    height: u32,
    frames: usize,
    cases: Vec<Case>,
    peer: String,
}

fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    values.get(values.len() / 2).copied().unwrap_or(f64::NAN)
}

fn write_scene(dir: &Path, scene: &Scene, camera: &Camera) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir)?;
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
        std::fs::write(dir.join(&name), bytes)?;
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
    std::fs::write(dir.join("scene.json"), serde_json::to_string(&desc)?)?;
    Ok(())
}

fn default_peer_python() -> PathBuf {
    let cache = std::env::var_os("HRI_BENCH_CACHE").map_or_else(
        || {
            Path::new(&std::env::var_os("HOME").unwrap_or_else(|| ".".into()))
                .join(".cache/hri-bench")
        },
        PathBuf::from,
    );
    cache.join("peer-venv/bin/python")
}

fn run_peer(python: &Path, dir: &Path, frames: usize) -> anyhow::Result<f64> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/peer_render.py");
    let output = Command::new(python)
        .arg(&script)
        .arg(dir)
        .arg(frames.to_string())
        .env("PYOPENGL_PLATFORM", "egl")
        .output()
        .with_context(|| format!("cannot run {}", python.display()))?;
    if !output.status.success() {
        bail!(
            "pyrender failed: {}",
            String::from_utf8_lossy(&output.stderr)
                .lines()
                .last()
                .unwrap_or("no output")
        );
    }
    let value: serde_json::Value =
        serde_json::from_slice(&output.stdout).context("pyrender printed no JSON")?;
    value["median_ms"]
        .as_f64()
        .context("no median_ms in pyrender's output")
}

pub fn run(args: &RenderBenchArgs) -> anyhow::Result<()> {
    if args.frames == 0 {
        bail!("--frames must be at least 1");
    }
    let assets = HumanAssets::load(&default_asset_dir())?;
    let room = Room::default();
    let camera = Camera::look_at(
        Intrinsics::from_fov(args.width, args.height, hri_sim::DEFAULT_HFOV_DEG),
        Point3::new(0.1, 0.0, room.floor_z + 1.2),
        Point3::new(3.0, 0.0, room.floor_z + 1.1),
    );
    let mut renderer = Renderer::new()?;
    let peer_python = args.peer_python.clone().unwrap_or_else(default_peer_python);
    let peer_available = !args.no_peer && peer_python.is_file();
    let progress = ProgressBar::new((args.frames * 2 * 2) as u64);
    progress.set_style(
        ProgressStyle::with_template("{spinner} {msg:<28} [{bar:30}] {pos}/{len} frames")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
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
        progress.set_message(format!("{people} people: full frames"));
        let bodies: Vec<HumanBody> = (0..people)
            .map(|i| {
                HumanBody::build(
                    &assets,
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
            let mut meshes: Vec<SceneMesh> = vec![room_mesh.clone()];
            for (i, (body, p)) in bodies.iter().zip(&proportions).enumerate() {
                // Walking across the view at 2.5–3.5 m, so the load stays the same every frame.
                let x = 2.5 + 0.5 * i as f64;
                let y = 1.2 - (1.2 * t + 0.8 * i as f64).rem_euclid(2.4);
                let root = placement(x, y, room.floor_z, -std::f64::consts::FRAC_PI_2);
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
                let pixel = if args.full_detail {
                    0.0
                } else {
                    camera.pixel_size_at(&Point3::from(root.translation.vector))
                };
                meshes.push(body.pose_with_detail(&pose, i as u32 + 1, pixel)?.mesh);
            }
            let skinned = start.elapsed().as_secs_f64() * 1e3;
            let scene = Scene {
                meshes,
                ..Scene::default()
            };
            renderer.render(&scene, &camera, render_options)?;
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
            renderer.render(&last_scene, &camera, render_options)?;
            render_only.push(start.elapsed().as_secs_f64() * 1e3);
            progress.inc(1);
        }
        let render_only = median(render_only);
        let peer_render_ms = if peer_available {
            progress.set_message(format!("{people} people: pyrender"));
            let dir = std::env::temp_dir()
                .join(format!("hri-bench-peer-{}-{people}", std::process::id()));
            write_scene(&dir, &last_scene, &camera)?;
            let result = run_peer(&peer_python, &dir, args.frames);
            let _ = std::fs::remove_dir_all(&dir);
            match result {
                Ok(ms) => Some(ms),
                Err(e) => {
                    peer_note = format!("pyrender failed: {e}");
                    None
                }
            }
        } else {
            None
        };
        let full_ms = median(full);
        cases.push(Case {
            people,
            full_frame_ms: full_ms,
            full_frame_fps: 1e3 / full_ms,
            full_frame_cpu_ms: median(full_cpu),
            skinning_ms: median(skinning),
            triangles: last_scene.meshes.iter().map(|m| m.indices.len() / 3).sum(),
            render_only_ms: render_only,
            peer_render_ms,
            peer_ratio: peer_render_ms.map(|p| p / render_only),
        });
    }
    progress.finish_and_clear();
    let report = Report {
        adapter: renderer.adapter_description(),
        width: args.width,
        height: args.height,
        frames: args.frames,
        cases,
        peer: peer_note,
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    println!(
        "render benchmark, {}×{} on {}, median of {} frames, people at {}",
        report.width,
        report.height,
        report.adapter,
        report.frames,
        if args.full_detail {
            "full detail"
        } else {
            "the level of detail of their distance"
        }
    );
    for case in &report.cases {
        println!(
            "  {} people: full frame {:>6.1} ms ({:>5.1} fps; CPU {:>5.1} ms; skinning {:>5.1} ms; {} triangles), render+readback {:>6.1} ms{}",
            case.people,
            case.full_frame_ms,
            case.full_frame_fps,
            case.full_frame_cpu_ms,
            case.skinning_ms,
            case.triangles,
            case.render_only_ms,
            match (case.peer_render_ms, case.peer_ratio) {
                (Some(p), Some(r)) => format!(", pyrender {p:.1} ms (peer/ours {r:.2}x)"),
                _ => String::new(),
            }
        );
    }
    println!("  peer: {}", report.peer);
    Ok(())
}
