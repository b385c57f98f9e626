//! MakeHuman people: skinning, ground truth against the rendered mask, bad assets.
//! Needs the assets that `scripts/setup` extracts (HRI_BENCH_ASSETS or the default cache).

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

use std::collections::BTreeMap;
use std::sync::OnceLock;

use hri_sim::human::assets::default_asset_dir;
use hri_sim::human::motion::{MotionState, Proportions, bone_rotations, placement};
use hri_sim::human::{BodyParams, HumanAssets, HumanBody, HumanPose, expression_units};
use hri_sim::{
    Camera, Intrinsics, RenderOptions, Renderer, Room, Scene, SimError, VISIBLE, person_truth,
};
use nalgebra::Point3;

fn assets() -> &'static HumanAssets {
    static ASSETS: OnceLock<HumanAssets> = OnceLock::new();
    ASSETS.get_or_init(|| {
        HumanAssets::load(&default_asset_dir(&hri_perception::cache_dir()))
            .expect("run scripts/setup first")
    })
}

/// `body` walking at 1.2 m/s at gait phase `phase`, placed at `root`.
fn walking_pose(
    body: &HumanBody,
    root: nalgebra::Isometry3<f64>,
    phase: f64,
    expression: Vec<(String, f64)>,
) -> HumanPose {
    let state = MotionState {
        speed: 1.2,
        gait_phase: phase,
        ..MotionState::default()
    };
    HumanPose {
        root,
        bones: bone_rotations(&Proportions::of(body).unwrap(), &root, &state),
        expression,
    }
}

#[test]
fn rest_pose_skinning_reproduces_the_rest_mesh() {
    let body = HumanBody::build(assets(), &BodyParams::default()).unwrap();
    let posed = body.pose(&HumanPose::default(), 1).unwrap();
    let mut worst = 0.0f64;
    // Drawn vertices are a subset of all; compare every drawn vertex with its rest position.
    let rest = body.rest_positions();
    let mut checked = 0;
    for (v, i) in posed.mesh.vertices.iter().zip(0..) {
        let r = rest[i];
        worst = worst.max((nalgebra::Vector3::from(v.position).cast::<f64>() - r).norm());
        checked += 1;
    }
    assert_eq!(checked, body.vertex_count());
    assert!(worst < 1e-5, "rest pose moved a vertex by {worst} m");
    // Stands on the ground, about 1.6–1.9 m tall, facing +x.
    let top = rest.iter().map(|p| p.z).fold(f64::MIN, f64::max);
    let bottom = rest.iter().map(|p| p.z).fold(f64::MAX, f64::min);
    assert!(
        bottom.abs() < 0.05 && (1.5..2.0).contains(&top),
        "{bottom}..{top}"
    );
    assert!(
        posed.keypoints[0].x > posed.keypoints[5].x,
        "the nose is in front of the shoulders"
    );
    assert!(
        posed.keypoints[5].y > posed.keypoints[6].y,
        "left shoulder is on the left (+y)"
    );
}

#[test]
fn macro_targets_change_the_body() {
    let tall = HumanBody::build(
        assets(),
        &BodyParams {
            height: 1.0,
            ..BodyParams::default()
        },
    )
    .unwrap();
    let short = HumanBody::build(
        assets(),
        &BodyParams {
            height: 0.0,
            ..BodyParams::default()
        },
    )
    .unwrap();
    let top = |b: &HumanBody| {
        b.rest_positions()
            .iter()
            .map(|p| p.z)
            .fold(f64::MIN, f64::max)
    };
    assert!(
        top(&tall) > top(&short) + 0.1,
        "{} vs {}",
        top(&tall),
        top(&short)
    );
    let bad = HumanBody::build(
        assets(),
        &BodyParams {
            gender: 1.5,
            ..BodyParams::default()
        },
    );
    assert!(matches!(bad, Err(SimError::InvalidArgument { .. })));
}

/// `body` standing relaxed at `root`, no expression.
fn standing_pose(body: &HumanBody, root: nalgebra::Isometry3<f64>) -> HumanPose {
    HumanPose {
        root,
        bones: bone_rotations(
            &Proportions::of(body).unwrap(),
            &root,
            &MotionState::default(),
        ),
        expression: Vec::new(),
    }
}

fn truth_fraction_inside_mask(distance: f64, turn_deg: f64) -> (usize, usize) {
    let intrinsics = Intrinsics::from_fov(640, 480, 67.0);
    let eye = Point3::new(0.0, 0.0, 1.2 - 0.75);
    let room = Room::default();
    let camera = Camera::look_at(intrinsics, eye, Point3::new(distance, 0.0, eye.z));
    let body = HumanBody::build(assets(), &BodyParams::default()).unwrap();
    let root = placement(
        distance,
        0.0,
        room.floor_z,
        std::f64::consts::PI + turn_deg.to_radians(),
    );
    let pose = standing_pose(&body, root);
    // The level of detail the product draws at this distance.
    let pixel = camera.pixel_size_at(&Point3::from(root.translation.vector));
    let person = body.pose_with_detail(&pose, 1, pixel).unwrap();
    let scene = Scene {
        meshes: vec![room.mesh(), person.mesh.clone()],
        ..Scene::default()
    };
    let frame = Renderer::new()
        .unwrap()
        .render(
            &scene,
            &camera,
            RenderOptions {
                instance_ids: true,
                depth: true,
            },
        )
        .unwrap();
    let truth = person_truth(0, &person, &camera, &frame, None);
    assert!(
        truth.joints_3d.contains_key("head") && truth.joints_3d.len() == hri_sim::KEY_JOINTS.len()
    );
    let ids = frame.instance_ids.as_ref().unwrap();
    let visible: Vec<&[f64; 3]> = truth
        .keypoints
        .iter()
        .filter(|k| k[2] == f64::from(VISIBLE))
        .collect();
    // Within 2 px of a mask pixel counts as inside (keypoints near a silhouette edge).
    let inside = visible
        .iter()
        .filter(|k| {
            let (u, v) = (k[0] as i64, k[1] as i64);
            (-2..=2).any(|dy| {
                (-2..=2).any(|dx| {
                    let (x, y) = (u + dx, v + dy);
                    (0..640).contains(&x)
                        && (0..480).contains(&y)
                        && ids[(y * 640 + x) as usize] == 1
                })
            })
        })
        .count();
    assert!(truth.bbox.is_some());
    (inside, visible.len())
}

#[test]
fn visible_truth_keypoints_fall_inside_the_rendered_mask() {
    let mut results = BTreeMap::new();
    for distance in [1.5, 3.0, 5.0] {
        for turn in [0.0, 90.0] {
            let (inside, visible) = truth_fraction_inside_mask(distance, turn);
            assert!(
                visible >= 8,
                "{distance} m, {turn}°: only {visible} keypoints visible"
            );
            results.insert(format!("{distance}m/{turn}deg"), (inside, visible));
        }
    }
    let inside: usize = results.values().map(|r| r.0).sum();
    let visible: usize = results.values().map(|r| r.1).sum();
    assert!(inside as f64 >= 0.95 * visible as f64, "{results:?}");
}

#[test]
fn expressions_move_the_face_and_unknown_names_are_refused() {
    let mut body = HumanBody::build(assets(), &BodyParams::default()).unwrap();
    let happy = expression_units("happy", 1.0).unwrap();
    body.prepare_expressions(assets(), &happy).unwrap();
    let neutral = body.pose(&HumanPose::default(), 1).unwrap();
    let smiling = body
        .pose(
            &HumanPose {
                expression: happy,
                ..HumanPose::default()
            },
            1,
        )
        .unwrap();
    let moved = neutral
        .mesh
        .vertices
        .iter()
        .zip(&smiling.mesh.vertices)
        .filter(|(a, b)| a.position != b.position)
        .count();
    assert!(moved > 50, "{moved} vertices moved");
    let err = expression_units("smug", 1.0).unwrap_err();
    assert!(err.to_string().contains("happy"), "{err}");
    let err = body
        .prepare_expressions(assets(), &[("mouth-wiggle".to_owned(), 1.0)])
        .unwrap_err();
    assert!(
        matches!(err, SimError::UnknownName { .. }) && err.to_string().contains("mouth-open"),
        "{err}"
    );
}

#[test]
fn missing_asset_folder_and_corrupt_obj_give_clear_errors() {
    let err = HumanAssets::load(std::path::Path::new("/nonexistent/mpfb2")).unwrap_err();
    assert!(err.to_string().contains("scripts/setup"), "{err}");
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("corrupt-mpfb2");
    std::fs::create_dir_all(dir.join("3dobjs")).unwrap();
    std::fs::write(
        dir.join("3dobjs/base.obj"),
        "v 0 0 0\nv 1 0\ng body\nf 1 2 3\n",
    )
    .unwrap();
    let err = HumanAssets::load(&dir).unwrap_err();
    let SimError::Asset { line, .. } = &err else {
        panic!("{err:?}")
    };
    assert_eq!(*line, 2, "{err}");
    std::fs::write(
        dir.join("3dobjs/base.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\ng body\nf 1 2 9\n",
    )
    .unwrap();
    let err = HumanAssets::load(&dir).unwrap_err();
    assert!(
        err.to_string().contains(":5:") && err.to_string().contains("vertex 9"),
        "{err}"
    );
}

#[test]
fn frames_with_people_are_deterministic() {
    let body = HumanBody::build(assets(), &BodyParams::default()).unwrap();
    let root = placement(2.5, 0.2, -0.75, 3.0);
    let pose = walking_pose(&body, root, 0.3, Vec::new());
    let camera = Camera::look_at(
        Intrinsics::from_fov(320, 240, 67.0),
        Point3::new(0.0, 0.0, 0.45),
        Point3::new(2.5, 0.0, 0.2),
    );
    let render = || {
        let person = body.pose(&pose, 1).unwrap();
        let scene = Scene {
            meshes: vec![Room::default().mesh(), person.mesh],
            ..Scene::default()
        };
        Renderer::new()
            .unwrap()
            .render(&scene, &camera, RenderOptions::default())
            .unwrap()
            .rgb
    };
    assert!(render() == render());
}

#[test]
fn levels_of_detail_keep_the_silhouette_and_the_truth() {
    let body = HumanBody::build(assets(), &BodyParams::default()).unwrap();
    let counts = body.triangle_counts();
    assert!(
        counts.windows(2).all(|w| w[1] < w[0]),
        "each level is coarser: {counts:?}"
    );
    let intrinsics = Intrinsics::from_fov(640, 480, 67.0);
    let room = Room::default();
    let mut renderer = Renderer::new().unwrap();
    for distance in [3.0, 5.0] {
        let eye = Point3::new(0.0, 0.0, 0.45);
        let camera = Camera::look_at(intrinsics, eye, Point3::new(distance, 0.0, eye.z));
        let root = placement(distance, 0.0, room.floor_z, std::f64::consts::PI);
        let pose = HumanPose {
            root,
            ..HumanPose::default()
        };
        let pixel = camera.pixel_size_at(&Point3::from(root.translation.vector));
        let full = body.pose(&pose, 1).unwrap();
        let coarse = body.pose_with_detail(&pose, 1, pixel).unwrap();
        assert!(coarse.mesh.indices.len() < full.mesh.indices.len());
        assert_eq!(coarse.keypoints, full.keypoints, "truth is the full mesh's");
        let mask = |mesh: &hri_sim::SceneMesh, renderer: &mut Renderer| {
            let scene = Scene {
                meshes: vec![room.mesh(), mesh.clone()],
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
            frame.instance_ids.unwrap()
        };
        let (a, b) = (
            mask(&full.mesh, &mut renderer),
            mask(&coarse.mesh, &mut renderer),
        );
        let area = a.iter().filter(|&&i| i == 1).count();
        let differing = a
            .iter()
            .zip(&b)
            .filter(|(x, y)| (**x == 1) != (**y == 1))
            .count();
        // The product's 3.5-pixel cells change 2.3 % at 5 m (front); full detail 0.
        assert!(
            (differing as f64) < 0.04 * area as f64,
            "{distance} m: {differing} of {area} mask pixels differ"
        );
    }
}

#[test]
fn truth_only_posing_matches_the_full_pose() {
    let mut body = HumanBody::build(assets(), &BodyParams::default()).unwrap();
    let expression = expression_units("happy", 0.8).unwrap();
    body.prepare_expressions(assets(), &expression).unwrap();
    let root = placement(2.0, 0.5, -0.75, 2.0);
    let pose = walking_pose(&body, root, 0.3, expression);
    let full = body.pose(&pose, 1).unwrap();
    let sparse = body.pose_for_truth(&pose).unwrap();
    assert!(sparse.mesh.vertices.is_empty() && !full.mesh.vertices.is_empty());
    assert_eq!(sparse.keypoints, full.keypoints);
    assert_eq!(sparse.face, full.face);
    assert_eq!(sparse.outline, full.outline);
    assert_eq!(sparse.joints, full.joints);
    assert_eq!(
        full.outline.len(),
        body.vertex_count().div_ceil(hri_sim::human::OUTLINE_STRIDE)
    );
}

#[test]
fn the_oracle_box_from_the_outline_matches_the_rendered_mask() {
    // Oracle mode has no image: its box is the projected outline's extent. It must agree with
    // the box of the rendered id mask, the truth of rendered runs.
    let body = HumanBody::build(assets(), &BodyParams::default()).unwrap();
    let intrinsics = Intrinsics::from_fov(640, 480, 67.0);
    let room = Room::default();
    let mut renderer = Renderer::new().unwrap();
    let eye = Point3::new(0.0, 0.0, 0.45);
    for (distance, heading) in [(1.5, 3.0), (3.0, 1.6), (3.0, 3.1), (5.0, 2.4)] {
        let camera = Camera::look_at(intrinsics, eye, Point3::new(distance, 0.0, 0.2));
        let root = placement(distance, 0.1, room.floor_z, heading);
        let pose = walking_pose(&body, root, 0.4, Vec::new());
        let person = body.pose(&pose, 1).unwrap();
        let scene = Scene {
            meshes: vec![room.mesh(), person.mesh.clone()],
            ..Scene::default()
        };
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
        let rendered = person_truth(0, &person, &camera, &frame, None)
            .bbox
            .unwrap();
        let oracle = hri_sim::person_truth_unrendered(
            0,
            &body.pose_for_truth(&pose).unwrap(),
            &camera,
            None,
        )
        .bbox
        .unwrap();
        let worst = rendered
            .iter()
            .zip(&oracle)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        // Within 2 % of the person's height in pixels, and 3 px.
        let allowed = (0.02 * rendered[3]).max(3.0);
        assert!(
            worst <= allowed,
            "{distance} m, heading {heading}: rendered {rendered:?} vs oracle {oracle:?} ({worst:.1} px > {allowed:.1})"
        );
    }
}

/// Short hair recolours the top and back of the head, inside the person, and nothing from the
/// eyes down.
#[test]
fn hair_paints_the_scalp_and_leaves_the_face() {
    let intrinsics = Intrinsics::from_fov(640, 480, 67.0);
    let room = Room::default();
    let camera = Camera::look_at(
        intrinsics,
        Point3::new(0.0, 0.0, 1.5),
        Point3::new(1.5, 0.0, 1.5),
    );
    let root = placement(1.5, 0.0, room.floor_z, std::f64::consts::PI);
    let mut renderer = Renderer::new().unwrap();
    let mut draw = |hair: Option<[f32; 3]>| {
        let params = BodyParams {
            hair,
            ..BodyParams::default()
        };
        let body = HumanBody::build(assets(), &params).unwrap();
        let pose = standing_pose(&body, root);
        let person = body.pose(&pose, 1).unwrap();
        let scene = Scene {
            meshes: vec![room.mesh(), person.mesh.clone()],
            ..Scene::default()
        };
        let options = RenderOptions {
            instance_ids: true,
            depth: true,
        };
        let frame = renderer.render(&scene, &camera, options).unwrap();
        let truth = person_truth(0, &person, &camera, &frame, None);
        (frame, truth)
    };
    let (bald, truth) = draw(None);
    let (haired, _) = draw(Some([0.05, 0.03, 0.02]));
    let eyes_row = truth.keypoints[1][1].min(truth.keypoints[2][1]);
    let ids = bald.instance_ids.as_ref().unwrap();
    let (mut changed, mut below_eyes, mut outside) = (0, 0, 0);
    for (i, (a, b)) in bald.rgb.chunks(3).zip(haired.rgb.chunks(3)).enumerate() {
        if a != b {
            changed += 1;
            below_eyes += usize::from((i / 640) as f64 > eyes_row);
            outside += usize::from(ids[i] != 1);
        }
    }
    assert!(changed > 500, "hair changed only {changed} pixels");
    assert_eq!((below_eyes, outside), (0, 0), "of {changed} changed pixels");
    // The silhouette is the same: hair is paint, not geometry.
    assert_eq!(bald.instance_ids, haired.instance_ids);
}

/// Person 0 through `source`'s first case without rendering: the frames in which their face
/// is toward the camera (a truth face box), and where they stand at the end.
fn facing_and_end(source: &str) -> (usize, [f64; 2]) {
    let scenario = hri_scenarios::load_str(source, std::path::Path::new("overlay.toml")).unwrap();
    let mut world = hri_sim::World::new(&scenario.case(0), assets(), false).unwrap();
    let (mut facing, mut end) = (0, [f64::NAN; 2]);
    for _ in 0..world.frame_count() {
        let observation = world.observe().unwrap();
        for person in observation.truth.iter().filter(|p| p.id == 0) {
            facing += usize::from(person.truth.face_box.is_some());
            end = person.position;
        }
        world.advance_frame();
    }
    (facing, end)
}

/// Overlays laid over the script: a timed glance turns a face that looks elsewhere to the
/// camera for its hold and back; a glance triggered by distance leaves the walk as it was.
#[test]
fn overlays_turn_the_face_for_their_hold_without_stopping_the_walk() {
    let standing = |overlay: &str| {
        format!(
            "name = \"glance\"\nduration = 4.0\n[[person]]\nstart = {{ x = 3.0, y = 0.3, heading = 90 }}\n\
             [[person.action]]\nlook = {{ at = \"ahead\" }}\n[[person.action]]\nidle = {{ duration = 5.0 }}\n{overlay}"
        )
    };
    let (plain, _) = facing_and_end(&standing(""));
    assert_eq!(plain, 0, "looking ahead, sideways to the camera");
    let (glancing, _) = facing_and_end(&standing(
        "[[person.overlay]]\nwhen = { at = 1.0 }\nlook = \"robot\"\nhold = 1.0\n",
    ));
    // 1 s at 15 fps: about 15 frames (the head turns at once in the sim).
    assert!((12..=18).contains(&glancing), "{glancing}");
    let walking = |overlay: &str| {
        format!(
            "name = \"pass\"\nduration = 5.0\n[[person]]\nstart = {{ x = 3.0, y = 2.5, heading = -90 }}\n\
             [[person.action]]\nlook = {{ at = \"ahead\" }}\n[[person.action]]\n\
             walk = {{ to = [[3.0, -2.5]], speed = 1.2 }}\n{overlay}"
        )
    };
    let (_, plain_end) = facing_and_end(&walking(""));
    let (_, glance_end) = facing_and_end(&walking(
        "[[person.overlay]]\nwhen = { within = 3.3 }\nlook = \"robot\"\nhold = 1.5\n",
    ));
    assert_eq!(plain_end, glance_end, "the glance changed the walk");
    assert!(plain_end[1] < -2.0, "{plain_end:?}");
}

/// A scripted walk through its last point: the next walk takes over at speed, so the person
/// never stands between the two (with `through = false` they do).
#[test]
fn a_walk_through_keeps_the_person_moving_into_the_next_walk() {
    let slowest_step = |through: bool| {
        let source = format!(
            "name = \"through\"\nduration = 6.0\n[[person]]\nstart = {{ x = 6.0, y = 2.0, heading = 180 }}\n\
             [[person.action]]\nwalk = {{ to = [[4.0, 2.0]], speed = 1.4, through = {through} }}\n\
             [[person.action]]\nwalk = {{ to = [[2.0, 0.0]], speed = 1.0 }}\n"
        );
        let scenario =
            hri_scenarios::load_str(&source, std::path::Path::new("through.toml")).unwrap();
        let mut world = hri_sim::World::new(&scenario.case(0), assets(), false).unwrap();
        let mut positions = Vec::new();
        for _ in 0..world.frame_count() {
            let observation = world.observe().unwrap();
            positions.extend(observation.truth.iter().map(|p| p.position));
            world.advance_frame();
        }
        // Frame-to-frame steps while between 5 m and 3 m out (the junction at 4 m).
        positions
            .windows(2)
            .filter(|w| (3.0..5.0).contains(&w[0][0]))
            .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
            .fold(f64::INFINITY, f64::min)
    };
    assert!(slowest_step(true) > 0.04, "{}", slowest_step(true));
    assert!(slowest_step(false) < 0.01, "{}", slowest_step(false));
}

/// The first frame of a one-person scene with `tables` (e.g. a `[light]` table), its RGB.
fn first_frame(tables: &str) -> Vec<u8> {
    let source = format!(
        "name = \"lit\"\nduration = 1.0\n{tables}\n[[person]]\nstart = {{ x = 2.5, y = 0.0, heading = 180 }}\n"
    );
    let scenario = hri_scenarios::load_str(&source, std::path::Path::new("lit.toml")).unwrap();
    let mut world = hri_sim::World::new(&scenario.case(0), assets(), true).unwrap();
    world.observe().unwrap().image.unwrap().rgb
}

/// The mean RGB of the first frame of a one-person scene lit by `light` (a `[light]` table's
/// body, or none).
fn mean_rgb(light: Option<&str>) -> [f64; 3] {
    let light = light.map_or(String::new(), |body| format!("[light]\n{body}\n"));
    let image = Image(first_frame(&light));
    let mut sum = [0.0; 3];
    for pixel in image.0.chunks(3) {
        for (s, v) in sum.iter_mut().zip(pixel) {
            *s += f64::from(*v);
        }
    }
    let n = (image.0.len() / 3) as f64;
    sum.map(|s| s / n)
}

struct Image(Vec<u8>);

/// A `[sensor]` table: its noise is seeded (the same frame twice), zero-mean (the mean level
/// stays), and its gain brightens.
#[test]
fn the_sensor_table_adds_seeded_noise_and_gain() {
    let clean = first_frame("");
    let noisy = first_frame("[sensor]\nread_noise = 4.0\nshot_noise = 0.5");
    assert_eq!(
        noisy,
        first_frame("[sensor]\nread_noise = 4.0\nshot_noise = 0.5")
    );
    let mean = |rgb: &[u8]| rgb.iter().map(|v| f64::from(*v)).sum::<f64>() / rgb.len() as f64;
    let spread = clean
        .iter()
        .zip(&noisy)
        .map(|(a, b)| (f64::from(*a) - f64::from(*b)).powi(2))
        .sum::<f64>()
        / clean.len() as f64;
    // σ² ≈ 16 + 0.25 × level (about 120): about 46, less where levels clamp.
    assert!((20.0..70.0).contains(&spread), "{spread}");
    assert!((mean(&clean) - mean(&noisy)).abs() < 1.0);
    assert!(mean(&first_frame("[sensor]\ngain = 1.5")) > mean(&clean) + 20.0);
}

/// A `[light]` table at its defaults looks as today; a dim light darkens the frame, a warm one
/// reddens it against its blue.
#[test]
fn the_light_table_defaults_to_todays_look_and_changes_it_when_asked() {
    let today = mean_rgb(None);
    let defaults = mean_rgb(Some("intensity = 1.0"));
    for i in 0..3 {
        assert!(
            (today[i] - defaults[i]).abs() < 0.5,
            "{today:?} vs {defaults:?}"
        );
    }
    let dim = mean_rgb(Some("intensity = 0.3\nambient = 0.3"));
    // Frames are sRGB and the background is unlit: a third of the light is about 3/4 the mean.
    assert!(
        dim.iter().sum::<f64>() < 0.85 * today.iter().sum::<f64>(),
        "{today:?} {dim:?}"
    );
    let warm = mean_rgb(Some("temperature = 2700"));
    let cool = mean_rgb(Some("temperature = 9000"));
    assert!(
        warm[0] / warm[2] > cool[0] / cool[2] + 0.05,
        "{warm:?} {cool:?}"
    );
}
