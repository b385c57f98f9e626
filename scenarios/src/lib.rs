//! # hri-scenarios
//!
//! The scenario file format of hri-bench (TOML, documented in `scenarios/README.md` and
//! `scenarios/schema.json`): room, camera, robot start, people with timed scripts of actions,
//! the intent ground truth ("from the start of action N"), pass criteria, and randomisation
//! (any number may be a distribution; `variants = N` expands one file into N seeded cases).
//!
//! Errors name the file, line and column. Knows nothing of the simulator: [`Case`] is plain
//! data that the bench turns into a world.

mod error;
mod model;
mod num;

pub use error::{Result, ScenarioError};
pub use model::{
    Action, ActionSpec, BodyCase, BodySpec, Camera, CameraMount, Case, Criteria, DEFAULT_FOV_DEG,
    Deadline, Effect, ExpressionSpec, Gaze, Light, LightSpec, Overlay, OverlaySpec, Parameter,
    PersonCase, PersonSpec, RobotSpec, RoomPreset, RoomSpec, Scenario, Sensor, SensorSpec,
    StartPose, When, WhenSpec, load, load_str, load_suite, scenario_files,
};
pub use num::Num;
