//! Scenario files (what a person writes) and cases (one concrete, seeded variant of a file).

use std::path::{Path, PathBuf};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use toml::Spanned;

use crate::error::{Result, ScenarioError, line_column};
use crate::num::Num;

type N = Spanned<Num>;

/// Expression names the simulated faces know (the sim's presets).
const EXPRESSIONS: [&str; 7] = [
    "neutral", "happy", "surprise", "sad", "angry", "fear", "disgust",
];

/// One scenario file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name, unique in its suite.
    pub name: String,
    /// What the scenario shows.
    #[serde(default)]
    pub description: String,
    /// Seed of every random draw (with the variant index).
    #[serde(default)]
    pub seed: u64,
    /// Number of concrete cases this file expands into.
    #[serde(default = "one")]
    pub variants: Spanned<u32>,
    /// Camera faults injected into every case (the syntax of `--faults`, checked by the bench;
    /// they take the place of `--faults`).
    #[serde(default)]
    pub faults: Option<String>,
    /// Length of the run, s of sim time.
    pub duration: N,
    /// Camera settings.
    #[serde(default = "spanned_default")]
    pub camera: Spanned<Camera>,
    /// Robot start pose.
    #[serde(default = "spanned_default")]
    pub robot: Spanned<RobotSpec>,
    /// Room.
    #[serde(default)]
    pub room: RoomSpec,
    /// The key light and the ambient light (absent: the bench's one look).
    #[serde(default)]
    pub light: Option<Spanned<LightSpec>>,
    /// The camera sensor's gain and noise (absent: a clean image).
    #[serde(default)]
    pub sensor: Option<Spanned<SensorSpec>>,
    /// Pass criteria.
    #[serde(default = "spanned_default")]
    pub criteria: Spanned<Criteria>,
    /// The people and their scripts.
    #[serde(default)]
    pub person: Vec<PersonSpec>,
    #[serde(skip)]
    path: PathBuf,
}

fn spanned_default<T: Default>() -> Spanned<T> {
    Spanned::new(0..0, T::default())
}

fn one() -> Spanned<u32> {
    Spanned::new(0..0, 1)
}

/// Camera settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Camera {
    /// Image width, px.
    pub width: u32,
    /// Image height, px.
    pub height: u32,
    /// Horizontal field of view, degrees.
    pub fov: f64,
    /// Frames per second of sim time.
    pub rate: f64,
    /// On the arm's `camera_link`, or fixed.
    pub mount: CameraMount,
    /// Fixed mount: camera position in the world, m.
    pub position: [f64; 3],
    /// Fixed mount: the point it looks at, m.
    pub look_at: [f64; 3],
}

/// A scenario camera's horizontal field of view unless its `[camera]` says otherwise, degrees:
/// the one default of every camera the bench builds (`render --fov` too).
pub const DEFAULT_FOV_DEG: f64 = 65.0;

impl Default for Camera {
    fn default() -> Self {
        Self {
            width: 640,
            height: 480,
            fov: DEFAULT_FOV_DEG,
            rate: 15.0,
            mount: CameraMount::Arm,
            position: [0.0, 0.0, 1.2],
            look_at: [3.0, 0.0, 1.2],
        }
    }
}

/// Where the camera sits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum CameraMount {
    /// On the arm's flange (`camera_link`), moving with it.
    Arm,
    /// At `position`, looking at `look_at`.
    Fixed,
}

/// Robot start pose.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct RobotSpec {
    /// Joint positions at t = 0, rad (joint1 … joint6); absent: the camera looks level down
    /// the room (at 1.3 m above the floor, 3 m ahead).
    pub start: Option<Vec<f64>>,
}

/// Room presets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum RoomPreset {
    /// Walls, floor and a few shelves (the paper's Env 1).
    Library,
    /// A long, narrow room (Env 2).
    Corridor,
    /// Walls and floor only.
    Empty,
}

/// Room settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct RoomSpec {
    /// The preset.
    pub preset: RoomPreset,
}

/// The lighting, as written: a key light from a direction, its strength and colour
/// temperature, and the ambient light's strength. Each field's default is today's look.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightSpec {
    /// Where the key light comes from, degrees about the vertical (0 = from +x, behind the
    /// people, 90 = from +y).
    #[serde(default = "light_azimuth")]
    pub azimuth: N,
    /// How high it stands, degrees above the horizon.
    #[serde(default = "light_elevation")]
    pub elevation: N,
    /// Key light strength, a factor on today's (1).
    #[serde(default = "unit")]
    pub intensity: N,
    /// Key light colour temperature, K (2 700 warm … 6 500 daylight).
    #[serde(default = "light_temperature")]
    pub temperature: N,
    /// Ambient strength, a factor on today's (1).
    #[serde(default = "unit")]
    pub ambient: N,
}

/// Today's key light comes from above the camera's side: azimuth and elevation of the
/// direction it travels, `(-0.4, 0.3, -1.0)`, reversed.
fn light_azimuth() -> N {
    Spanned::new(
        0..0,
        Num::Fixed(0.3f64.atan2(-0.4).to_degrees() + 180.0 - 360.0),
    )
}

fn light_elevation() -> N {
    Spanned::new(0..0, Num::Fixed(1.0f64.atan2(0.5).to_degrees()))
}

fn light_temperature() -> N {
    Spanned::new(0..0, Num::Fixed(4_500.0))
}

/// The camera sensor, as written: what the image goes through after rendering.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorSpec {
    /// Exposure × gain, a factor on every pixel (1: as rendered).
    #[serde(default = "unit")]
    pub gain: N,
    /// Read noise: Gaussian, σ in 8-bit levels, the same on every pixel.
    #[serde(default = "zero")]
    pub read_noise: N,
    /// Shot noise: Gaussian, σ = this × √(the pixel's level), brighter pixels noisier.
    #[serde(default = "zero")]
    pub shot_noise: N,
}

/// A concrete sensor (every number drawn).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Sensor {
    /// Gain factor.
    pub gain: f64,
    /// Read noise σ, levels.
    pub read_noise: f64,
    /// Shot noise factor.
    pub shot_noise: f64,
}

/// Concrete lighting (every number drawn).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Light {
    /// Degrees about the vertical the key light comes from.
    pub azimuth: f64,
    /// Degrees above the horizon.
    pub elevation: f64,
    /// Key light strength factor.
    pub intensity: f64,
    /// Key light colour temperature, K.
    pub temperature: f64,
    /// Ambient strength factor.
    pub ambient: f64,
}

impl Default for RoomSpec {
    fn default() -> Self {
        Self {
            preset: RoomPreset::Library,
        }
    }
}

/// A late bound of the criteria: seconds after the truth onset, or the intending person's
/// arrival (the end of their last walk from the onset on) plus an offset, written
/// `"arrival"`, `"arrival+0.5"` or `"arrival-1"`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Deadline {
    /// Seconds after the onset.
    Seconds(f64),
    /// Seconds after the intending person arrives (0: the arrival itself).
    Arrival(f64),
}

impl Deadline {
    /// The bound as sim time, for a person whose onset is `onset` and who arrived at `arrival`
    /// (`None`: not within the case, so the case's `end` bounds it).
    #[must_use]
    pub fn resolve(self, onset: f64, arrival: Option<f64>, end: f64) -> f64 {
        match self {
            Self::Seconds(s) => onset + s,
            Self::Arrival(offset) => arrival.map_or(end, |a| a + offset),
        }
    }

    /// `"arrival"`, `"arrival+0.5"`, `"arrival-1"`.
    fn parse_arrival(text: &str) -> Option<Self> {
        let rest = text.trim().strip_prefix("arrival")?.trim();
        if rest.is_empty() {
            return Some(Self::Arrival(0.0));
        }
        let offset: f64 = rest.replace(' ', "").parse().ok()?;
        (offset.is_finite() && (rest.starts_with('+') || rest.starts_with('-')))
            .then_some(Self::Arrival(offset))
    }
}

impl std::fmt::Display for Deadline {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Seconds(s) => write!(f, "{s} s"),
            Self::Arrival(o) if *o == 0.0 => f.write_str("arrival"),
            Self::Arrival(o) => write!(f, "arrival{o:+}"),
        }
    }
}

impl Serialize for Deadline {
    fn serialize<S: serde::Serializer>(
        &self,
        serializer: S,
    ) -> std::result::Result<S::Ok, S::Error> {
        match self {
            Self::Seconds(s) => serializer.serialize_f64(*s),
            Self::Arrival(_) => serializer.serialize_str(&self.to_string()),
        }
    }
}

impl schemars::JsonSchema for Deadline {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "Deadline".into()
    }

    fn json_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
        schemars::json_schema!({
            "description": "Seconds after the onset, or \"arrival\" (optionally \"arrival+S\" / \"arrival-S\").",
            "anyOf": [
                {"type": "number"},
                {"type": "string", "pattern": "^\\s*arrival\\s*([+-]\\s*[0-9.eE+-]+)?\\s*$"}
            ]
        })
    }
}

impl<'de> Deserialize<'de> for Deadline {
    fn deserialize<D: serde::Deserializer<'de>>(
        deserializer: D,
    ) -> std::result::Result<Self, D::Error> {
        struct Visitor;
        impl serde::de::Visitor<'_> for Visitor {
            type Value = Deadline;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("seconds after the onset, or \"arrival\" (optionally \"arrival+S\" / \"arrival-S\")")
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> std::result::Result<Deadline, E> {
                Ok(Deadline::Seconds(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> std::result::Result<Deadline, E> {
                Ok(Deadline::Seconds(v as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> std::result::Result<Deadline, E> {
                Ok(Deadline::Seconds(v as f64))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> std::result::Result<Deadline, E> {
                Deadline::parse_arrival(v)
                    .ok_or_else(|| E::invalid_value(serde::de::Unexpected::Str(v), &self))
            }
        }
        deserializer.deserialize_any(Visitor)
    }
}

/// What a scenario must achieve to pass. Every criterion must be able to fail: a late bound
/// after the end of the scenario, or an early bound after the late one, is refused.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Criteria {
    /// The first decision on an intending person must fall within `[onset + early, late]`:
    /// `early` s from the truth onset (negative: before it) up to the late bound. Decisions
    /// before the window are early false alarms.
    pub onset_window: (f64, Deadline),
    /// Whether a decision on a person without intent (or on nobody) is tolerated.
    pub allow_false_alarms: bool,
    /// The arm must start greeting the intending person (not someone else) by this bound.
    pub response_within: Deadline,
    /// The share of this script's cases (variants) that must pass for the script's verdict
    /// to pass (default 1: every case).
    pub min_pass_rate: f64,
}

impl Default for Criteria {
    /// Decided from 1 s before the onset to 2 s after it (a decision needs a full 15-frame
    /// window and a 7-frame run, 1.33 s at 15 fps, so a tighter late bound could not be met by
    /// a person first seen at their onset), the greeting under way within 2.5 s.
    fn default() -> Self {
        Self {
            onset_window: (-1.0, Deadline::Seconds(2.0)),
            allow_false_alarms: false,
            response_within: Deadline::Seconds(2.5),
            min_pass_rate: 1.0,
        }
    }
}

/// A person's body.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodySpec {
    /// 0 = female … 1 = male.
    #[serde(default = "half")]
    pub gender: N,
    /// 0 … 1 (MakeHuman macro).
    #[serde(default = "half")]
    pub age: N,
    /// 0 … 1 (MakeHuman macro).
    #[serde(default = "half")]
    pub height: N,
    /// 0 … 1 (MakeHuman macro).
    #[serde(default = "half")]
    pub weight: N,
    /// Palette index of the skin tone (any integer; wraps; a distribution's draw is rounded
    /// down).
    #[serde(default = "zero")]
    pub skin: N,
    /// Palette index of the shirt colour.
    #[serde(default = "zero")]
    pub shirt: N,
    /// Palette index of the trousers colour.
    #[serde(default = "zero")]
    pub trousers: N,
    /// Palette index of the hair colour; absent: no hair (the shipped suites' people).
    #[serde(default)]
    pub hair: Option<N>,
}

/// A palette index from a drawn number: rounded down, at least 0.
fn palette(value: f64) -> u32 {
    value.floor().clamp(0.0, f64::from(u32::MAX)) as u32
}

fn half() -> N {
    Spanned::new(0..0, Num::Fixed(0.5))
}

impl Default for BodySpec {
    fn default() -> Self {
        Self {
            gender: half(),
            age: half(),
            height: half(),
            weight: half(),
            skin: zero(),
            shirt: zero(),
            trousers: zero(),
            hair: None,
        }
    }
}

/// A start pose on the floor.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartPose {
    /// World x, m (the robot stands at the origin looking along +x).
    pub x: N,
    /// World y, m.
    pub y: N,
    /// Heading, degrees (0 = +x, 90 = +y).
    #[serde(default = "zero")]
    pub heading: N,
}

fn zero() -> N {
    Spanned::new(0..0, Num::Fixed(0.0))
}

/// Where a person looks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(untagged)]
pub enum Gaze {
    /// `"robot"` (the camera) or `"ahead"`.
    Named(String),
    /// A world point, m.
    Point([f64; 3]),
}

/// One scripted action, as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum ActionSpec {
    /// Walk through floor points at a speed.
    Walk {
        /// Floor points `[x, y]`, m.
        to: Vec<[N; 2]>,
        /// m/s.
        speed: N,
        /// Walk through the last point without stopping: the next walk (or leave) takes over
        /// at speed, so speed changes and turns need no stop.
        #[serde(default)]
        through: bool,
    },
    /// Stand (idle sway) for a while.
    Idle {
        /// s.
        duration: N,
    },
    /// Same as idle: stop and stand.
    Stop {
        /// s.
        duration: N,
    },
    /// Turn on the spot to a heading.
    Turn {
        /// Degrees.
        heading: N,
    },
    /// Look at the robot, ahead, or a point (instant; holds until the next look).
    Look {
        /// Target.
        at: Gaze,
    },
    /// Raise the right hand and wave for a while.
    Wave {
        /// s.
        duration: N,
    },
    /// Ramp a facial expression (instant; the ramp runs alongside the next actions).
    Expression {
        /// Preset name.
        name: String,
        /// 0 … 1.5.
        #[serde(default = "unit")]
        intensity: N,
        /// Ramp time, s.
        #[serde(default = "zero")]
        ramp: N,
    },
    /// Walk to a point and leave the scene there (removed from the world on arrival).
    Leave {
        /// Floor point `[x, y]`, m.
        to: [N; 2],
        /// m/s.
        #[serde(default = "walk_speed")]
        speed: N,
    },
}

fn unit() -> N {
    Spanned::new(0..0, Num::Fixed(1.0))
}

fn walk_speed() -> N {
    Spanned::new(0..0, Num::Fixed(1.2))
}

/// A person, as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PersonSpec {
    /// Body parameters.
    #[serde(default)]
    pub body: BodySpec,
    /// Start pose.
    pub start: StartPose,
    /// Delay before the first action, s.
    #[serde(default = "zero")]
    pub delay: N,
    /// 1-based index of the action from whose start the person intends to interact; absent
    /// for someone who never does.
    pub intent_from: Option<Spanned<usize>>,
    /// The script.
    #[serde(default)]
    pub action: Vec<Spanned<ActionSpec>>,
    /// Gaze, expressions and gestures laid over the script, each with its own trigger.
    #[serde(default)]
    pub overlay: Vec<Spanned<OverlaySpec>>,
}

/// When an overlay starts, as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum WhenSpec {
    /// At this sim time, s.
    At(N),
    /// When the person's action N (1-based) starts.
    After(Spanned<usize>),
    /// Once the person is this close to the robot's base, m.
    Within(N),
    /// Once the person is this close to another person.
    Beside {
        /// The other person (1-based, in file order).
        person: Spanned<usize>,
        /// Distance, m.
        within: N,
    },
}

/// An expression an overlay ramps to, as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExpressionSpec {
    /// Preset name.
    pub name: String,
    /// 0 … 1.5.
    #[serde(default = "unit")]
    pub intensity: N,
    /// Ramp time, s.
    #[serde(default = "zero")]
    pub ramp: N,
}

/// A look, expression or wave laid over a person's script (which goes on meanwhile: a
/// person can glance at the robot while walking past), as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OverlaySpec {
    /// Its trigger.
    pub when: WhenSpec,
    /// Look at the robot, ahead or a point.
    pub look: Option<Gaze>,
    /// Ramp an expression.
    pub expression: Option<ExpressionSpec>,
    /// Wave for this long, s.
    pub wave: Option<N>,
    /// A look's length, s, after which the script's gaze returns (absent: it holds until the
    /// script's next look).
    pub hold: Option<N>,
}

/// When an overlay starts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum When {
    /// At this sim time, s.
    At(f64),
    /// When the person's action with this 0-based index starts.
    After(usize),
    /// Once the person is this close to the robot's base, m.
    Within(f64),
    /// Once the person is this close to another person.
    Beside {
        /// The other person's id (0-based).
        person: u32,
        /// Distance, m.
        within: f64,
    },
}

/// What an overlay does.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Effect {
    /// Look somewhere, for `hold` s or until the script's next look.
    Look {
        /// Target.
        at: Gaze,
        /// How long, s.
        hold: Option<f64>,
    },
    /// Ramp an expression.
    Expression {
        /// Preset.
        name: String,
        /// Target intensity.
        intensity: f64,
        /// Ramp, s.
        ramp: f64,
    },
    /// Wave for this long, s.
    Wave(f64),
}

/// One concrete overlay.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Overlay {
    /// Its trigger.
    pub when: When,
    /// What it does.
    pub effect: Effect,
}

/// One concrete action (every number drawn).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Action {
    /// Walk through floor points.
    Walk {
        /// Points, m.
        to: Vec<[f64; 2]>,
        /// m/s.
        speed: f64,
        /// Through the last point without stopping.
        #[serde(default, skip_serializing_if = "std::ops::Not::not")]
        through: bool,
    },
    /// Stand for a while.
    Idle {
        /// s.
        duration: f64,
    },
    /// Turn on the spot.
    Turn {
        /// rad.
        heading: f64,
    },
    /// Set the gaze target.
    Look {
        /// Target.
        at: Gaze,
    },
    /// Wave.
    Wave {
        /// s.
        duration: f64,
    },
    /// Ramp an expression.
    Expression {
        /// Preset.
        name: String,
        /// Target intensity.
        intensity: f64,
        /// Ramp, s.
        ramp: f64,
    },
    /// Walk out and disappear.
    Leave {
        /// Point, m.
        to: [f64; 2],
        /// m/s.
        speed: f64,
    },
}

/// Concrete body parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct BodyCase {
    /// 0 … 1.
    pub gender: f64,
    /// 0 … 1.
    pub age: f64,
    /// 0 … 1.
    pub height: f64,
    /// 0 … 1.
    pub weight: f64,
    /// Palette indices.
    pub skin: u32,
    /// Palette index.
    pub shirt: u32,
    /// Palette index.
    pub trousers: u32,
    /// Palette index; `None`: no hair.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hair: Option<u32>,
}

/// One concrete person.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct PersonCase {
    /// 0-based person index (the id in truth and scores).
    pub id: u32,
    /// Body.
    pub body: BodyCase,
    /// Start position, m.
    pub start: [f64; 2],
    /// Start heading, rad.
    pub heading: f64,
    /// Delay before the first action, s.
    pub delay: f64,
    /// 0-based index of the action that starts the intent, if any.
    pub intent_from: Option<usize>,
    /// The script.
    pub actions: Vec<Action>,
    /// Looks, expressions and gestures laid over the script.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub overlays: Vec<Overlay>,
}

/// One concrete, seeded run of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Case {
    /// `name` or `name#variant` when the file has several variants.
    pub name: String,
    /// The file it came from.
    pub source: PathBuf,
    /// Variant index.
    pub variant: u32,
    /// Seed used for this variant's draws (and any run-time randomness).
    pub seed: u64,
    /// s.
    pub duration: f64,
    /// Camera.
    pub camera: Camera,
    /// Robot start, rad (absent: looking down the room).
    pub robot_start: Option<Vec<f64>>,
    /// Room preset.
    pub room: RoomPreset,
    /// Lighting, when the file sets it (absent: the bench's one look).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub light: Option<Light>,
    /// The camera sensor, when the file sets it (absent: a clean image).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensor: Option<Sensor>,
    /// Pass criteria.
    pub criteria: Criteria,
    /// Camera faults of the file (`--faults` syntax), if it sets them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub faults: Option<String>,
    /// People.
    pub people: Vec<PersonCase>,
}

impl Case {
    /// Frames in the whole case: `duration × camera.rate`, rounded down (the last partial
    /// frame period is not run).
    #[must_use]
    pub fn frame_count(&self) -> u64 {
        (self.duration * self.camera.rate).floor() as u64
    }
}

/// Reads and validates one scenario file.
pub fn load(path: &Path) -> Result<Scenario> {
    let source = std::fs::read_to_string(path).map_err(|e| ScenarioError::Io {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    load_str(&source, path)
}

/// Parses and validates scenario text; `path` names it in errors.
pub fn load_str(source: &str, path: &Path) -> Result<Scenario> {
    let at = |span: std::ops::Range<usize>, message: String| {
        let (line, column) = line_column(source, span.start);
        ScenarioError::Invalid {
            path: path.to_path_buf(),
            line,
            column,
            message,
        }
    };
    let mut scenario: Scenario = toml::from_str(source).map_err(|e| {
        at(
            e.span().unwrap_or(0..0),
            e.message().trim().replace('\n', " "),
        )
    })?;
    scenario.path = path.to_path_buf();
    scenario
        .validate()
        .map_err(|(span, message)| at(span, message))?;
    Ok(scenario)
}

/// Reads every `*.toml` in a folder (sorted by file name), or one file.
pub fn load_suite(path: &Path) -> Result<Vec<Scenario>> {
    if path.is_file() {
        return Ok(vec![load(path)?]);
    }
    let files = scenario_files(path)?;
    if files.is_empty() {
        return Err(ScenarioError::Io {
            path: path.to_path_buf(),
            reason: "no *.toml scenario files in this folder".to_owned(),
        });
    }
    files.iter().map(|f| load(f)).collect()
}

/// The scenario files (`*.toml`) directly in `folder`, sorted: what [`load_suite`] loads.
pub fn scenario_files(folder: &Path) -> Result<Vec<PathBuf>> {
    let entries = std::fs::read_dir(folder).map_err(|e| ScenarioError::Io {
        path: folder.to_path_buf(),
        reason: format!("{e} (expected a scenario file or a folder of them)"),
    })?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    Ok(files)
}

type Problem = (std::ops::Range<usize>, String);

fn check(value: &N, what: &str, low: f64, high: f64) -> std::result::Result<(), Problem> {
    let num = value.get_ref();
    if let Some(problem) = num.problem() {
        return Err((value.span(), format!("{what}: {problem}")));
    }
    let (a, b) = num.bounds();
    if a < low || b > high {
        return Err((
            value.span(),
            format!("{what}: values reach [{a}, {b}], expected within [{low}, {high}]"),
        ));
    }
    Ok(())
}

impl Scenario {
    /// The file this scenario was read from.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Criteria that can fail: bounds in order, late bounds before the end of the scenario,
    /// `"arrival"` only where every intending person walks after their onset.
    fn validate_criteria(&self) -> std::result::Result<(), Problem> {
        let criteria = self.criteria.get_ref();
        let whole = self.criteria.span();
        let (early, late) = criteria.onset_window;
        if !(0.0..=1.0).contains(&criteria.min_pass_rate) {
            return Err((
                whole,
                format!(
                    "criteria.min_pass_rate = {}: expected a share in [0, 1]",
                    criteria.min_pass_rate
                ),
            ));
        }
        // Without an intending person the bounds judge nobody.
        if self.person.iter().all(|p| p.intent_from.is_none()) {
            return Ok(());
        }
        // The shortest the scenario can be: a late bound past it can never fail.
        let shortest = self.duration.get_ref().bounds().0;
        if !early.is_finite() {
            return Err((
                whole,
                format!("criteria.onset_window = [{early}, {late}]: expected a finite early bound"),
            ));
        }
        for (what, deadline, after) in [
            ("criteria.onset_window's late bound", late, early),
            ("criteria.response_within", criteria.response_within, 0.0),
        ] {
            match deadline {
                Deadline::Seconds(s) if !s.is_finite() || s <= after => {
                    return Err((
                        whole,
                        format!("{what} = {s} s: expected a finite bound after {after} s"),
                    ));
                }
                Deadline::Seconds(s) if s >= shortest => {
                    return Err((
                        whole,
                        format!(
                            "{what} = {s} s after the onset falls after the end of the scenario ({shortest} s): it can never fail; use a bound inside it or \"arrival\""
                        ),
                    ));
                }
                Deadline::Seconds(_) => {}
                Deadline::Arrival(_) => {
                    for (i, person) in self.person.iter().enumerate() {
                        if let Some(from) = &person.intent_from
                            && !person.action[*from.get_ref() - 1..]
                                .iter()
                                .any(|a| matches!(a.get_ref(), ActionSpec::Walk { .. }))
                        {
                            return Err((
                                whole,
                                format!(
                                    "{what} = \"arrival\": person {} does not walk from their onset (action {}) on, so they never arrive",
                                    i + 1,
                                    from.get_ref()
                                ),
                            ));
                        }
                    }
                }
            }
        }
        Ok(())
    }

    fn validate(&self) -> std::result::Result<(), Problem> {
        if self.name.trim().is_empty() {
            return Err((0..0, "name: expected a non-empty string".to_owned()));
        }
        if let Some(light) = &self.light {
            let l = light.get_ref();
            check(&l.azimuth, "light.azimuth (deg)", -720.0, 720.0)?;
            check(&l.elevation, "light.elevation (deg)", 0.0, 90.0)?;
            check(&l.intensity, "light.intensity", 0.0, 5.0)?;
            check(&l.temperature, "light.temperature (K)", 1_500.0, 15_000.0)?;
            check(&l.ambient, "light.ambient", 0.0, 5.0)?;
        }
        if let Some(sensor) = &self.sensor {
            let c = sensor.get_ref();
            check(&c.gain, "sensor.gain", 0.05, 10.0)?;
            check(&c.read_noise, "sensor.read_noise (levels)", 0.0, 64.0)?;
            check(&c.shot_noise, "sensor.shot_noise", 0.0, 8.0)?;
        }
        if !(1..=10_000).contains(self.variants.get_ref()) {
            return Err((
                self.variants.span(),
                format!("variants = {}: expected 1..=10000", self.variants.get_ref()),
            ));
        }
        check(&self.duration, "duration (s)", 0.5, 600.0)?;
        let c = self.camera.get_ref();
        let whole = self.camera.span();
        if !(32..=4096).contains(&c.width) || !(32..=4096).contains(&c.height) {
            return Err((
                whole,
                format!(
                    "camera: {}×{} px, expected 32..=4096 each",
                    c.width, c.height
                ),
            ));
        }
        if !(10.0..=170.0).contains(&c.fov) {
            return Err((
                whole,
                format!("camera.fov = {}: expected 10–170 degrees", c.fov),
            ));
        }
        if !(1.0..=60.0).contains(&c.rate) {
            return Err((
                whole,
                format!("camera.rate = {}: expected 1–60 frames/s", c.rate),
            ));
        }
        let robot = self.robot.get_ref();
        if let Some(start) = &robot.start
            && (start.len() != 6 || start.iter().any(|q| !q.is_finite()))
        {
            return Err((
                self.robot.span(),
                format!("robot.start: expected 6 finite joint angles (rad), got {start:?}"),
            ));
        }
        for person in &self.person {
            let b = &person.body;
            for (value, what) in [
                (&b.gender, "body.gender"),
                (&b.age, "body.age"),
                (&b.height, "body.height"),
                (&b.weight, "body.weight"),
            ] {
                check(value, what, 0.0, 1.0)?;
            }
            for (value, what) in [
                (&b.skin, "body.skin"),
                (&b.shirt, "body.shirt"),
                (&b.trousers, "body.trousers"),
            ]
            .into_iter()
            .chain(b.hair.as_ref().map(|h| (h, "body.hair")))
            {
                check(value, &format!("{what} (palette index)"), 0.0, 10_000.0)?;
            }
            check(&person.start.x, "start.x (m)", -50.0, 50.0)?;
            check(&person.start.y, "start.y (m)", -50.0, 50.0)?;
            check(&person.start.heading, "start.heading (deg)", -720.0, 720.0)?;
            check(&person.delay, "delay (s)", 0.0, 600.0)?;
            if let Some(index) = &person.intent_from
                && (*index.get_ref() == 0 || *index.get_ref() > person.action.len())
            {
                return Err((
                    index.span(),
                    format!(
                        "intent_from = {}: expected an action number 1..={} (1-based)",
                        index.get_ref(),
                        person.action.len()
                    ),
                ));
            }
            for action in &person.action {
                validate_action(action)?;
            }
            for overlay in &person.overlay {
                validate_overlay(overlay, person.action.len(), self.person.len())?;
            }
        }
        self.validate_criteria()
    }

    /// Every concrete case of this file, in variant order.
    #[must_use]
    pub fn expand(&self) -> Vec<Case> {
        (0..*self.variants.get_ref())
            .map(|v| self.case(v))
            .collect()
    }

    /// Variant `variant` (draws from a ChaCha8 stream seeded by the file's seed and the variant).
    #[must_use]
    pub fn case(&self, variant: u32) -> Case {
        let seed = self
            .seed
            .wrapping_mul(1_000_003)
            .wrapping_add(u64::from(variant));
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut draw = |n: &N| n.get_ref().draw(&mut rng);
        let mut people = Vec::with_capacity(self.person.len());
        for (id, p) in self.person.iter().enumerate() {
            let body = BodyCase {
                gender: draw(&p.body.gender),
                age: draw(&p.body.age),
                height: draw(&p.body.height),
                weight: draw(&p.body.weight),
                // Drawn after the body's shape: files with plain indices draw what they did.
                skin: palette(draw(&p.body.skin)),
                shirt: palette(draw(&p.body.shirt)),
                trousers: palette(draw(&p.body.trousers)),
                hair: p.body.hair.as_ref().map(|h| palette(draw(h))),
            };
            let start = [draw(&p.start.x), draw(&p.start.y)];
            let heading = draw(&p.start.heading).to_radians();
            let delay = draw(&p.delay);
            let actions = p
                .action
                .iter()
                .map(|a| match a.get_ref() {
                    ActionSpec::Walk { to, speed, through } => Action::Walk {
                        to: to.iter().map(|[x, y]| [draw(x), draw(y)]).collect(),
                        speed: draw(speed),
                        through: *through,
                    },
                    ActionSpec::Idle { duration } | ActionSpec::Stop { duration } => Action::Idle {
                        duration: draw(duration),
                    },
                    ActionSpec::Turn { heading } => Action::Turn {
                        heading: draw(heading).to_radians(),
                    },
                    ActionSpec::Look { at } => Action::Look { at: at.clone() },
                    ActionSpec::Wave { duration } => Action::Wave {
                        duration: draw(duration),
                    },
                    ActionSpec::Expression {
                        name,
                        intensity,
                        ramp,
                    } => Action::Expression {
                        name: name.clone(),
                        intensity: draw(intensity),
                        ramp: draw(ramp),
                    },
                    ActionSpec::Leave { to: [x, y], speed } => Action::Leave {
                        to: [draw(x), draw(y)],
                        speed: draw(speed),
                    },
                })
                .collect();
            // Drawn after the actions: a file without overlays draws what it always did.
            let overlays = p
                .overlay
                .iter()
                .map(|o| {
                    let o = o.get_ref();
                    let when = match &o.when {
                        WhenSpec::At(at) => When::At(draw(at)),
                        WhenSpec::After(a) => When::After(*a.get_ref() - 1),
                        WhenSpec::Within(d) => When::Within(draw(d)),
                        WhenSpec::Beside { person, within } => When::Beside {
                            person: (*person.get_ref() - 1) as u32,
                            within: draw(within),
                        },
                    };
                    let effect = if let Some(at) = &o.look {
                        Effect::Look {
                            at: at.clone(),
                            hold: o.hold.as_ref().map(&mut draw),
                        }
                    } else if let Some(e) = &o.expression {
                        Effect::Expression {
                            name: e.name.clone(),
                            intensity: draw(&e.intensity),
                            ramp: draw(&e.ramp),
                        }
                    } else {
                        Effect::Wave(o.wave.as_ref().map_or(1.0, &mut draw))
                    };
                    Overlay { when, effect }
                })
                .collect();
            people.push(PersonCase {
                id: id as u32,
                body,
                start,
                heading,
                delay,
                intent_from: p.intent_from.as_ref().map(|i| *i.get_ref() - 1),
                actions,
                overlays,
            });
        }
        let duration = draw(&self.duration);
        // Drawn last: a file without a light table draws what it always did.
        let light = self.light.as_ref().map(|l| {
            let l = l.get_ref();
            Light {
                azimuth: draw(&l.azimuth),
                elevation: draw(&l.elevation),
                intensity: draw(&l.intensity),
                temperature: draw(&l.temperature),
                ambient: draw(&l.ambient),
            }
        });
        let sensor = self.sensor.as_ref().map(|c| {
            let c = c.get_ref();
            Sensor {
                gain: draw(&c.gain),
                read_noise: draw(&c.read_noise),
                shot_noise: draw(&c.shot_noise),
            }
        });
        Case {
            name: if *self.variants.get_ref() > 1 {
                format!("{}#{variant}", self.name)
            } else {
                self.name.clone()
            },
            source: self.path.clone(),
            variant,
            seed,
            duration,
            camera: self.camera.get_ref().clone(),
            robot_start: self.robot.get_ref().start.clone(),
            room: self.room.preset,
            light,
            sensor,
            criteria: self.criteria.get_ref().clone(),
            faults: self.faults.clone(),
            people,
        }
    }
}

/// One number of a scenario file that is a distribution: what `hri-bench search` samples.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// Where it is in the file: `duration`, `person1.start.y`, `person2.action3.speed`,
    /// `person1.action1.to2.x` (people, actions and points counted from 1, as `intent_from`).
    pub name: String,
    /// Its text's byte range in the file (the whole `{ uniform = [...] }`).
    pub span: std::ops::Range<usize>,
    /// The distribution.
    pub num: Num,
}

impl Scenario {
    /// Every number of the file that is a distribution, in the order [`Scenario::case`]
    /// draws them.
    #[must_use]
    pub fn parameters(&self) -> Vec<Parameter> {
        let mut found = Vec::new();
        let mut note = |name: String, n: &N| {
            if !matches!(n.get_ref(), Num::Fixed(_)) {
                found.push(Parameter {
                    name,
                    span: n.span(),
                    num: *n.get_ref(),
                });
            }
        };
        for (index, p) in self.person.iter().enumerate() {
            let at = format!("person{}", index + 1);
            for (field, n) in [
                ("gender", &p.body.gender),
                ("age", &p.body.age),
                ("height", &p.body.height),
                ("weight", &p.body.weight),
                ("skin", &p.body.skin),
                ("shirt", &p.body.shirt),
                ("trousers", &p.body.trousers),
            ] {
                note(format!("{at}.body.{field}"), n);
            }
            if let Some(hair) = &p.body.hair {
                note(format!("{at}.body.hair"), hair);
            }
            note(format!("{at}.start.x"), &p.start.x);
            note(format!("{at}.start.y"), &p.start.y);
            note(format!("{at}.start.heading"), &p.start.heading);
            note(format!("{at}.delay"), &p.delay);
            for (a, action) in p.action.iter().enumerate() {
                let at = format!("{at}.action{}", a + 1);
                match action.get_ref() {
                    ActionSpec::Walk { to, speed, .. } => {
                        for (k, [x, y]) in to.iter().enumerate() {
                            note(format!("{at}.to{}.x", k + 1), x);
                            note(format!("{at}.to{}.y", k + 1), y);
                        }
                        note(format!("{at}.speed"), speed);
                    }
                    ActionSpec::Idle { duration }
                    | ActionSpec::Stop { duration }
                    | ActionSpec::Wave { duration } => note(format!("{at}.duration"), duration),
                    ActionSpec::Turn { heading } => note(format!("{at}.heading"), heading),
                    ActionSpec::Look { .. } => {}
                    ActionSpec::Expression {
                        intensity, ramp, ..
                    } => {
                        note(format!("{at}.intensity"), intensity);
                        note(format!("{at}.ramp"), ramp);
                    }
                    ActionSpec::Leave { to: [x, y], speed } => {
                        note(format!("{at}.to.x"), x);
                        note(format!("{at}.to.y"), y);
                        note(format!("{at}.speed"), speed);
                    }
                }
            }
            for (k, overlay) in p.overlay.iter().enumerate() {
                let at = format!("{at}.overlay{}", k + 1);
                let o = overlay.get_ref();
                match &o.when {
                    WhenSpec::At(n) => note(format!("{at}.when.at"), n),
                    WhenSpec::Within(n) => note(format!("{at}.when.within"), n),
                    WhenSpec::Beside { within, .. } => note(format!("{at}.when.within"), within),
                    WhenSpec::After(_) => {}
                }
                if o.look.is_some() {
                    if let Some(hold) = &o.hold {
                        note(format!("{at}.hold"), hold);
                    }
                } else if let Some(e) = &o.expression {
                    note(format!("{at}.intensity"), &e.intensity);
                    note(format!("{at}.ramp"), &e.ramp);
                } else if let Some(wave) = &o.wave {
                    note(format!("{at}.wave"), wave);
                }
            }
        }
        note("duration".to_owned(), &self.duration);
        if let Some(light) = &self.light {
            let l = light.get_ref();
            for (field, n) in [
                ("azimuth", &l.azimuth),
                ("elevation", &l.elevation),
                ("intensity", &l.intensity),
                ("temperature", &l.temperature),
                ("ambient", &l.ambient),
            ] {
                note(format!("light.{field}"), n);
            }
        }
        if let Some(sensor) = &self.sensor {
            let c = sensor.get_ref();
            for (field, n) in [
                ("gain", &c.gain),
                ("read_noise", &c.read_noise),
                ("shot_noise", &c.shot_noise),
            ] {
                note(format!("sensor.{field}"), n);
            }
        }
        found
    }
}

fn validate_overlay(
    overlay: &Spanned<OverlaySpec>,
    actions: usize,
    people: usize,
) -> std::result::Result<(), Problem> {
    let spec = overlay.get_ref();
    let effects = usize::from(spec.look.is_some())
        + usize::from(spec.expression.is_some())
        + usize::from(spec.wave.is_some());
    if effects != 1 {
        return Err((
            overlay.span(),
            format!(
                "an overlay has {effects} effects; expected exactly one of look, expression or wave"
            ),
        ));
    }
    if spec.hold.is_some() && spec.look.is_none() {
        return Err((
            overlay.span(),
            "hold: only a look holds for a while; expected it with look".to_owned(),
        ));
    }
    match &spec.when {
        WhenSpec::At(at) => check(at, "when.at (s)", 0.0, 3600.0)?,
        WhenSpec::Within(d) => check(d, "when.within (m)", 0.0, 100.0)?,
        WhenSpec::After(a) if *a.get_ref() == 0 || *a.get_ref() > actions => {
            return Err((
                a.span(),
                format!(
                    "when.after = {}: expected an action number 1..={actions} (1-based)",
                    a.get_ref()
                ),
            ));
        }
        WhenSpec::After(_) => {}
        WhenSpec::Beside { person, within } => {
            if *person.get_ref() == 0 || *person.get_ref() > people {
                return Err((
                    person.span(),
                    format!(
                        "when.beside.person = {}: expected a person number 1..={people} (1-based)",
                        person.get_ref()
                    ),
                ));
            }
            check(within, "when.beside.within (m)", 0.0, 100.0)?;
        }
    }
    if let Some(hold) = &spec.hold {
        check(hold, "hold (s)", 0.0, 600.0)?;
    }
    if let Some(wave) = &spec.wave {
        check(wave, "wave (s)", 0.0, 600.0)?;
    }
    if let Some(e) = &spec.expression {
        if !EXPRESSIONS.contains(&e.name.as_str()) {
            return Err((
                overlay.span(),
                format!(
                    "expression.name = \"{}\": expected one of {}",
                    e.name,
                    EXPRESSIONS.join(", ")
                ),
            ));
        }
        check(&e.intensity, "expression.intensity", 0.0, 1.5)?;
        check(&e.ramp, "expression.ramp (s)", 0.0, 60.0)?;
    }
    Ok(())
}

fn validate_action(action: &Spanned<ActionSpec>) -> std::result::Result<(), Problem> {
    match action.get_ref() {
        ActionSpec::Walk { to, speed, .. } => {
            if to.is_empty() {
                return Err((
                    action.span(),
                    "walk.to: expected at least one [x, y] point".to_owned(),
                ));
            }
            for [x, y] in to {
                check(x, "walk.to x (m)", -50.0, 50.0)?;
                check(y, "walk.to y (m)", -50.0, 50.0)?;
            }
            check(speed, "walk.speed (m/s)", 0.05, 3.0)
        }
        ActionSpec::Idle { duration } | ActionSpec::Stop { duration } => {
            check(duration, "duration (s)", 0.0, 600.0)
        }
        ActionSpec::Wave { duration } => check(duration, "wave.duration (s)", 0.0, 600.0),
        ActionSpec::Turn { heading } => check(heading, "turn.heading (deg)", -720.0, 720.0),
        ActionSpec::Look { at } => match at {
            Gaze::Named(name) if name != "robot" && name != "ahead" => Err((
                action.span(),
                format!("look.at = {name:?}: expected \"robot\", \"ahead\" or [x, y, z]"),
            )),
            _ => Ok(()),
        },
        ActionSpec::Expression {
            name,
            intensity,
            ramp,
        } => {
            if !EXPRESSIONS.contains(&name.as_str()) {
                return Err((
                    action.span(),
                    format!(
                        "expression.name = {name:?}: expected one of {}",
                        EXPRESSIONS.join(", ")
                    ),
                ));
            }
            check(intensity, "expression.intensity", 0.0, 1.5)?;
            check(ramp, "expression.ramp (s)", 0.0, 60.0)
        }
        ActionSpec::Leave { to: [x, y], speed } => {
            check(x, "leave.to x (m)", -50.0, 50.0)?;
            check(y, "leave.to y (m)", -50.0, 50.0)?;
            check(speed, "leave.speed (m/s)", 0.05, 3.0)
        }
    }
}
