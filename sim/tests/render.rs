//! Rendering: determinism, the camera following the arm, padding for odd widths.

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

use hri_robot::{MYCOBOT_CAMERA_LINK, RobotModel};
use hri_sim::{
    Camera, Intrinsics, MeshBuilder, RenderOptions, Renderer, Room, Scene, arm_camera, arm_mesh,
    link_poses_in_world,
};
use nalgebra::{Isometry3, Point3};

const HOME: [f64; 6] = [0.0, -0.6, 1.2, 0.9, 0.0, 0.0];

fn scene_with_arm(model: &RobotModel, q: &[f64]) -> Scene {
    let poses = link_poses_in_world(model, &Isometry3::identity(), q).unwrap();
    Scene {
        meshes: vec![Room::default().mesh(), arm_mesh(model, &poses)],
        ..Scene::default()
    }
}

#[test]
fn same_scene_same_bytes_and_odd_widths_read_back() {
    let model = RobotModel::mycobot_320().unwrap();
    let mut renderer = Renderer::new().unwrap();
    let scene = scene_with_arm(&model, &HOME);
    // 333 px: 1332 bytes per row, padded to 1536 for the copy.
    let camera = Camera::look_at(
        Intrinsics::from_fov(333, 250, 67.0),
        Point3::new(2.0, 1.0, 0.6),
        Point3::new(0.0, 0.0, 0.2),
    );
    let options = RenderOptions {
        instance_ids: true,
        depth: true,
    };
    let first = renderer.render(&scene, &camera, options).unwrap();
    let second = renderer.render(&scene, &camera, options).unwrap();
    assert_eq!(first.rgb.len(), 333 * 250 * 3);
    assert!(first == second, "two renders of one scene differ");
    // The arm is in view: its white links are brighter than anything in the room.
    let brightest = first.rgb.chunks_exact(3).map(|p| p[0]).max().unwrap();
    assert!(brightest > 200, "{brightest}");
    let depth = first.depth.as_ref().unwrap();
    assert!(
        depth.iter().all(|d| d.is_finite() && *d > 0.0),
        "the room closes every ray"
    );
    std::fs::create_dir_all(env!("CARGO_TARGET_TMPDIR")).unwrap();
    first
        .write_png(&std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("arm_from_outside.png"))
        .unwrap();
}

#[test]
fn ids_and_depth_of_a_box_in_front_of_the_camera() {
    let mut renderer = Renderer::new().unwrap();
    let mut builder = MeshBuilder::new(7);
    builder.add_box(
        &Isometry3::translation(3.0, 0.0, 1.0),
        [0.2, 1.0, 1.0],
        [0.9, 0.2, 0.2],
    );
    let scene = Scene {
        meshes: vec![builder.finish()],
        ..Scene::default()
    };
    let camera = Camera::look_at(
        Intrinsics::from_fov(64, 48, 60.0),
        Point3::new(0.0, 0.0, 1.0),
        Point3::new(3.0, 0.0, 1.0),
    );
    let frame = renderer
        .render(
            &scene,
            &camera,
            RenderOptions {
                instance_ids: true,
                depth: true,
            },
        )
        .unwrap();
    let ids = frame.instance_ids.unwrap();
    let depth = frame.depth.unwrap();
    let centre = 24 * 64 + 32;
    assert_eq!(ids[centre], 7);
    assert!((depth[centre] - 2.9).abs() < 1e-3, "{}", depth[centre]);
    assert_eq!(ids[0], 0);
    assert!(depth[0].is_infinite());
    // The colour is the same whether or not ids and depth are read back.
    let plain = renderer
        .render(&scene, &camera, RenderOptions::default())
        .unwrap();
    assert!(plain.rgb == frame.rgb && plain.instance_ids.is_none() && plain.depth.is_none());
    // Ids live in the colour target's 8-bit alpha: the largest works, one more is refused.
    let mut widest = scene.clone();
    widest.meshes[0].instance_id = hri_sim::MAX_INSTANCE_ID;
    let options = RenderOptions {
        instance_ids: true,
        depth: false,
    };
    let ids_255 = renderer
        .render(&widest, &camera, options)
        .unwrap()
        .instance_ids
        .unwrap();
    assert_eq!(ids_255[centre], 255);
    widest.meshes[0].instance_id = 256;
    let error = renderer
        .render(&widest, &camera, options)
        .unwrap_err()
        .to_string();
    assert!(
        error.contains("instance id") && error.contains("256"),
        "{error}"
    );
    // The box face spans ±0.5 m at 2.9 m: ±fx·0.5/2.9 px about the centre.
    let fx = camera.intrinsics.fx;
    let half_width = fx * 0.5 / 2.9;
    let covered = (0..64).filter(|&x| ids[24 * 64 + x] == 7).count() as f64;
    assert!(
        (covered - 2.0 * half_width).abs() <= 2.0,
        "{covered} vs {}",
        2.0 * half_width
    );
}

#[test]
fn camera_follows_the_arm_as_fk_predicts() {
    let model = RobotModel::mycobot_320().unwrap();
    let intrinsics = Intrinsics::from_fov(640, 480, 67.0);
    let marker = Point3::new(2.0, 0.3, 0.5);
    let mut renderer = Renderer::new().unwrap();
    let facing = model
        .look_at(
            MYCOBOT_CAMERA_LINK,
            &marker,
            &HOME,
            &hri_robot::LookAtOptions::default(),
        )
        .unwrap();
    let moved = |dq: [f64; 6]| -> Vec<f64> { facing.iter().zip(dq).map(|(a, b)| a + b).collect() };
    for q in [
        moved([0.0; 6]),
        moved([0.15, 0.0, 0.0, 0.0, 0.0, 0.0]),
        moved([0.0, 0.05, -0.1, 0.1, -0.1, 0.3]),
    ] {
        let camera = arm_camera(
            &model,
            &Isometry3::identity(),
            &q,
            MYCOBOT_CAMERA_LINK,
            intrinsics,
        )
        .unwrap();
        let ([u, v], _) = camera.project(&marker).unwrap();
        // Render a small bright cube at the marker and find its centroid in the id buffer.
        let mut builder = MeshBuilder::new(9);
        builder.add_box(
            &Isometry3::translation(marker.x, marker.y, marker.z),
            [0.04, 0.04, 0.04],
            [1.0, 1.0, 0.0],
        );
        let scene = Scene {
            meshes: vec![builder.finish()],
            ..Scene::default()
        };
        let frame = renderer
            .render(
                &scene,
                &camera,
                RenderOptions {
                    instance_ids: true,
                    depth: false,
                },
            )
            .unwrap();
        let ids = frame.instance_ids.unwrap();
        let (mut sx, mut sy, mut n) = (0.0, 0.0, 0.0);
        for (i, &id) in ids.iter().enumerate() {
            if id == 9 {
                sx += (i % 640) as f64 + 0.5;
                sy += (i / 640) as f64 + 0.5;
                n += 1.0;
            }
        }
        assert!(
            n > 4.0,
            "marker not visible at {q:?} (projected to {u}, {v})"
        );
        assert!(
            (sx / n - u).abs() < 1.0 && (sy / n - v).abs() < 1.0,
            "{q:?}: rendered ({}, {}) vs FK ({u}, {v})",
            sx / n,
            sy / n
        );
    }
}
