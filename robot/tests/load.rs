//! Loading URDFs: the embedded MyCobot, meshes in three formats, and one fixture per bad input.

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

use std::path::PathBuf;

use hri_robot::{
    Geometry, JointKind, LinkRole, LoadOptions, MeshResolver, RobotError, RobotModel, WarningKind,
};

fn fixture(name: &str) -> PathBuf {
    std::path::PathBuf::from(
        std::env::var("CARGO_MANIFEST_DIR")
            .expect("cargo sets CARGO_MANIFEST_DIR when it runs a test"),
    )
    .join("tests/fixtures")
    .join(name)
}

fn load(name: &str) -> Result<RobotModel, RobotError> {
    RobotModel::from_file(&fixture(name), &LoadOptions::default())
}

#[test]
fn embedded_mycobot_has_six_limited_revolute_joints_and_a_camera_frame() {
    let model = RobotModel::mycobot_320().unwrap();
    assert_eq!(model.name(), "mycobot_320");
    assert_eq!(model.dof(), 6);
    let names: Vec<&str> = model.dof_joints().map(|j| j.name.as_str()).collect();
    assert_eq!(
        names,
        ["joint1", "joint2", "joint3", "joint4", "joint5", "joint6"]
    );
    for joint in model.dof_joints() {
        assert_eq!(joint.kind, JointKind::Revolute);
        let limits = joint.limits.unwrap();
        assert!(limits.lower < 0.0 && limits.upper > 0.0);
        assert!((1.0..=3.0).contains(&limits.velocity), "{}", joint.name);
        assert!(limits.effort.is_finite() && limits.effort > 0.0);
    }
    let camera = model.link_index("camera_link").unwrap();
    let parent_joint = &model.joints()[model.links()[camera].parent_joint.unwrap()];
    assert_eq!(parent_joint.kind, JointKind::Fixed);
    assert_eq!(model.links()[parent_joint.parent].name, "link6");
    for link in model.links() {
        let inertial = link
            .inertial
            .unwrap_or_else(|| panic!("{} has no inertial", link.name));
        assert!(inertial.mass > 0.0);
        assert!(
            !link.visuals.is_empty() && !link.collisions.is_empty(),
            "{}",
            link.name
        );
    }
    let total: f64 = model
        .links()
        .iter()
        .filter_map(|l| l.inertial)
        .map(|i| i.mass)
        .sum();
    assert!((2.5..4.0).contains(&total), "total mass {total}");
    assert!(model.warnings().is_empty(), "{:?}", model.warnings());
}

#[test]
fn meshes_in_stl_obj_and_collada_load_through_search_roots() {
    let options = LoadOptions {
        mesh_resolver: MeshResolver::new(vec![fixture("meshes")]),
        ..LoadOptions::default()
    };
    let model = RobotModel::from_file(&fixture("meshes.urdf"), &options).unwrap();
    let extent = |link: &str| {
        let index = model.link_index(link).unwrap();
        let Geometry::Mesh { mesh, .. } = &model.links()[index].collisions[0].geometry else {
            panic!("{link}: not a mesh");
        };
        let max = mesh.vertices.iter().map(|v| v[0]).fold(f32::MIN, f32::max);
        let min = mesh.vertices.iter().map(|v| v[0]).fold(f32::MAX, f32::min);
        (mesh.triangles.len(), max - min)
    };
    assert_eq!(extent("base"), (12, 0.2));
    // OBJ scaled by 2: 0.05 m → 0.1 m.
    let (triangles, size) = extent("obj_link");
    assert_eq!(triangles, 4);
    assert!((size - 0.1).abs() < 1e-6, "{size}");
    // COLLADA in millimetres: 100 mm → 0.1 m.
    let (triangles, size) = extent("dae_link");
    assert_eq!(triangles, 4);
    assert!((size - 0.1).abs() < 1e-6, "{size}");
    // Visual meshes are kept for rendering.
    assert!(matches!(
        model.links()[0].visuals[0].geometry,
        Geometry::Mesh { .. }
    ));
    // And the whole thing simulates: convex hulls for every mesh.
    let mut sim = hri_robot::ArmSim::new(std::sync::Arc::new(model), Default::default()).unwrap();
    sim.step_n(10);
    assert_eq!(sim.world().colliders.len(), 3);
}

#[test]
fn unreadable_file_names_the_path() {
    let err = load("does_not_exist.urdf").unwrap_err();
    assert!(matches!(err, RobotError::Read { .. }), "{err:?}");
    assert!(err.to_string().contains("does_not_exist.urdf"), "{err}");
}

#[test]
fn invalid_xml_names_line_and_column() {
    let err = load("invalid_xml.urdf").unwrap_err();
    let RobotError::Xml { line, .. } = &err else {
        panic!("{err:?}");
    };
    assert_eq!(*line, 5, "{err}");
    assert!(err.to_string().contains("invalid_xml.urdf:5:"), "{err}");
}

#[test]
fn not_a_robot_document_is_a_schema_error() {
    let err =
        RobotModel::from_urdf_str("<sdf/>", "<string>", None, &LoadOptions::default()).unwrap_err();
    assert!(matches!(err, RobotError::Schema { .. }), "{err:?}");
}

#[test]
fn unknown_joint_type_names_joint_type_and_line() {
    let err = load("unknown_joint_type.urdf").unwrap_err();
    let RobotError::UnknownJointType {
        joint, found, line, ..
    } = &err
    else {
        panic!("{err:?}");
    };
    assert_eq!(
        (joint.as_str(), found.as_str(), *line),
        ("hinge", "revolut", 7)
    );
}

#[test]
fn joint_with_missing_parent_link() {
    let err = load("missing_parent.urdf").unwrap_err();
    let RobotError::MissingLink {
        joint, role, link, ..
    } = &err
    else {
        panic!("{err:?}");
    };
    assert_eq!(
        (joint.as_str(), *role, link.as_str()),
        ("hinge", LinkRole::Parent, "bsae")
    );
}

#[test]
fn joint_with_missing_child_link() {
    let err = load("missing_child.urdf").unwrap_err();
    let RobotError::MissingLink { role, link, .. } = &err else {
        panic!("{err:?}");
    };
    assert_eq!((*role, link.as_str()), (LinkRole::Child, "forearm"));
}

#[test]
fn more_than_one_root() {
    let err = load("two_roots.urdf").unwrap_err();
    let RobotError::MultipleRoots { roots, .. } = &err else {
        panic!("{err:?}");
    };
    assert_eq!(roots, &["base", "stray"]);
}

#[test]
fn cycles_are_reported_with_their_links() {
    let err = load("cycle.urdf").unwrap_err();
    let RobotError::Cycle { links, .. } = &err else {
        panic!("{err:?}");
    };
    let mut links = links.clone();
    links.sort();
    assert_eq!(links, ["b", "c"]);
}

#[test]
fn zero_mass_is_refused() {
    let err = load("zero_mass.urdf").unwrap_err();
    let RobotError::NonPositiveMass {
        link, mass, line, ..
    } = &err
    else {
        panic!("{err:?}");
    };
    assert_eq!((link.as_str(), *mass, *line), ("arm", 0.0, 5));
}

#[test]
fn negative_inertia_is_refused() {
    let err = load("bad_inertia.urdf").unwrap_err();
    let RobotError::InvalidInertia { link, reason, .. } = &err else {
        panic!("{err:?}");
    };
    assert_eq!(link, "arm");
    assert!(reason.contains("positive"), "{reason}");
}

#[test]
fn triangle_inequality_violations_are_refused() {
    let text = std::fs::read_to_string(fixture("bad_inertia.urdf"))
        .unwrap()
        .replace(r#"iyy="-0.01""#, r#"iyy="0.001""#)
        .replace(r#"izz="0.01""#, r#"izz="0.5""#);
    let err = RobotModel::from_urdf_str(&text, "x", None, &LoadOptions::default()).unwrap_err();
    let RobotError::InvalidInertia { reason, .. } = &err else {
        panic!("{err:?}");
    };
    assert!(reason.contains("triangle"), "{reason}");
}

#[test]
fn missing_mesh_names_link_and_every_path_tried() {
    let options = LoadOptions {
        mesh_resolver: MeshResolver::new(vec![PathBuf::from("/opt/robots")]),
        ..LoadOptions::default()
    };
    let err = RobotModel::from_file(&fixture("missing_mesh.urdf"), &options).unwrap_err();
    let RobotError::MeshNotFound {
        link,
        filename,
        tried,
        ..
    } = &err
    else {
        panic!("{err:?}");
    };
    assert_eq!(link, "arm");
    assert_eq!(filename, "package://nowhere_description/meshes/arm.stl");
    assert_eq!(
        tried,
        &[PathBuf::from(
            "/opt/robots/nowhere_description/meshes/arm.stl"
        )]
    );
    assert!(
        err.to_string()
            .contains("/opt/robots/nowhere_description/meshes/arm.stl")
    );
}

#[test]
fn harmless_elements_warn_instead_of_failing() {
    let model = load("harmless_extras.urdf").unwrap();
    assert_eq!(model.dof(), 2);
    let ignored: Vec<&str> = model
        .warnings()
        .iter()
        .filter_map(|w| match &w.kind {
            WarningKind::IgnoredElement { element, .. } => Some(element.as_str()),
            _ => None,
        })
        .collect();
    assert_eq!(ignored, ["mimic", "transmission", "gazebo"]);
    let mimic = &model.warnings()[0];
    assert_eq!(mimic.line, Some(22));
    assert!(mimic.to_string().contains("finger_joint"), "{mimic}");
}

#[test]
fn floating_joints_are_refused_as_unsupported() {
    let text = std::fs::read_to_string(fixture("unknown_joint_type.urdf"))
        .unwrap()
        .replace("revolut", "floating");
    let err = RobotModel::from_urdf_str(&text, "x", None, &LoadOptions::default()).unwrap_err();
    assert!(
        matches!(err, RobotError::UnsupportedJointType { .. }),
        "{err:?}"
    );
}

#[test]
fn revolute_without_limit_is_refused() {
    let text = std::fs::read_to_string(fixture("unknown_joint_type.urdf"))
        .unwrap()
        .replace("revolut", "revolute")
        .replace(
            r#"<limit lower="-1" upper="1" velocity="1" effort="1"/>"#,
            "",
        );
    let err = RobotModel::from_urdf_str(&text, "x", None, &LoadOptions::default()).unwrap_err();
    assert!(matches!(err, RobotError::InvalidLimits { .. }), "{err:?}");
}
