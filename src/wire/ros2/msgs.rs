//! The ROS 2 messages the bench speaks, as serde structs in their CDR field order, with their
//! `.msg` definitions (ROS 2 Jazzy's common_interfaces and vision_msgs 4.1.1). The definitions
//! give each type's `ros2msg` schema in a trace; the tests hold their RIHS01 hashes to those an
//! independent implementation (rosbags) computes from the same text and from its own copy of
//! the ROS definitions.

use serde::de::{SeqAccess, Visitor};
use serde::ser::SerializeTuple;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// `builtin_interfaces/msg/Time`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Time {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds within the second.
    pub nanosec: u32,
}

impl Time {
    /// `time_ns` nanoseconds of sim time (saturating at i32 seconds: 68 years).
    #[must_use]
    pub fn from_ns(time_ns: u64) -> Self {
        let sec = i32::try_from(time_ns / 1_000_000_000).unwrap_or(i32::MAX);
        // The remainder of a division by 10⁹ fits in a u32.
        let nanosec = u32::try_from(time_ns % 1_000_000_000).unwrap_or(0);
        Self { sec, nanosec }
    }

    /// The time in nanoseconds (`None` before zero).
    #[must_use]
    pub fn to_ns(self) -> Option<u64> {
        let sec = u64::try_from(self.sec).ok()?;
        Some(sec * 1_000_000_000 + u64::from(self.nanosec))
    }
}

/// `std_msgs/msg/Header`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// When the data was taken (the frame's sim time).
    pub stamp: Time,
    /// The coordinate frame.
    pub frame_id: String,
}

/// `sensor_msgs/msg/Image`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Image {
    /// Stamp and camera frame.
    pub header: Header,
    /// Rows.
    pub height: u32,
    /// Columns.
    pub width: u32,
    /// `rgb8`.
    pub encoding: String,
    /// 0.
    pub is_bigendian: u8,
    /// Bytes per row.
    pub step: u32,
    /// Pixels, rows top to bottom.
    #[serde(with = "octets")]
    pub data: Vec<u8>,
}

/// `sensor_msgs/msg/RegionOfInterest`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RegionOfInterest {
    /// px.
    pub x_offset: u32,
    /// px.
    pub y_offset: u32,
    /// px (0: the full image).
    pub height: u32,
    /// px (0: the full image).
    pub width: u32,
    /// Whether the region is of a rectified image.
    pub do_rectify: bool,
}

/// `sensor_msgs/msg/CameraInfo`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CameraInfo {
    /// Stamp and camera frame.
    pub header: Header,
    /// Rows.
    pub height: u32,
    /// Columns.
    pub width: u32,
    /// `plumb_bob`.
    pub distortion_model: String,
    /// Distortion coefficients (all zero: the renderer's pinhole).
    pub d: Vec<f64>,
    /// Intrinsic matrix, row-major.
    pub k: [f64; 9],
    /// Rectification (identity).
    pub r: [f64; 9],
    /// Projection matrix, row-major.
    pub p: [f64; 12],
    /// 0: no binning.
    pub binning_x: u32,
    /// 0: no binning.
    pub binning_y: u32,
    /// The full image.
    pub roi: RegionOfInterest,
}

/// `sensor_msgs/msg/JointState`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    /// Stamp.
    pub header: Header,
    /// Joint names, as in the URDF.
    pub name: Vec<String>,
    /// rad.
    pub position: Vec<f64>,
    /// Empty: not measured.
    pub velocity: Vec<f64>,
    /// Empty: not measured.
    pub effort: Vec<f64>,
}

/// `std_msgs/msg/MultiArrayDimension`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MultiArrayDimension {
    /// What the dimension counts.
    pub label: String,
    /// Its length.
    pub size: u32,
    /// Elements spanned by one step of the dimension before it.
    pub stride: u32,
}

/// `std_msgs/msg/MultiArrayLayout`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MultiArrayLayout {
    /// Outermost first.
    pub dim: Vec<MultiArrayDimension>,
    /// Padding before the first element.
    pub data_offset: u32,
}

/// `std_msgs/msg/Float32MultiArray`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Float32MultiArray {
    /// Shape.
    pub layout: MultiArrayLayout,
    /// Row-major values.
    pub data: Vec<f32>,
}

/// `std_msgs/msg/String`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StringMessage {
    /// The text.
    pub data: String,
}

/// `geometry_msgs/msg/Point`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Point {
    /// m.
    pub x: f64,
    /// m.
    pub y: f64,
    /// m.
    pub z: f64,
}

/// `geometry_msgs/msg/Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Self {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

/// `geometry_msgs/msg/Pose`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Position.
    pub position: Point,
    /// Orientation.
    pub orientation: Quaternion,
}

/// `geometry_msgs/msg/PoseWithCovariance`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseWithCovariance {
    /// Pose.
    pub pose: Pose,
    /// Row-major 6 × 6 covariance.
    pub covariance: Covariance,
}

/// A `float64[36]`: serde derives fixed arrays up to 32 elements only.
#[derive(Debug, Clone, PartialEq)]
pub struct Covariance(pub [f64; 36]);

impl Default for Covariance {
    fn default() -> Self {
        Self([0.0; 36])
    }
}

impl Serialize for Covariance {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut tuple = serializer.serialize_tuple(36)?;
        for value in &self.0 {
            tuple.serialize_element(value)?;
        }
        tuple.end()
    }
}

impl<'de> Deserialize<'de> for Covariance {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Values;
        impl<'de> Visitor<'de> for Values {
            type Value = Covariance;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("36 float64")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Covariance, A::Error> {
                let mut values = [0.0; 36];
                for (i, value) in values.iter_mut().enumerate() {
                    *value = seq
                        .next_element()?
                        .ok_or_else(|| serde::de::Error::invalid_length(i, &self))?;
                }
                Ok(Covariance(values))
            }
        }
        deserializer.deserialize_tuple(36, Values)
    }
}

/// `vision_msgs/msg/ObjectHypothesis`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectHypothesis {
    /// The class.
    pub class_id: String,
    /// Its score.
    pub score: f64,
}

/// `vision_msgs/msg/ObjectHypothesisWithPose`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectHypothesisWithPose {
    /// Class and score.
    pub hypothesis: ObjectHypothesis,
    /// Unused (zero pose).
    pub pose: PoseWithCovariance,
}

/// `vision_msgs/msg/Point2D`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Point2D {
    /// px.
    pub x: f64,
    /// px.
    pub y: f64,
}

/// `vision_msgs/msg/Pose2D`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose2D {
    /// Centre, px.
    pub position: Point2D,
    /// rad (0).
    pub theta: f64,
}

/// `vision_msgs/msg/BoundingBox2D`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct BoundingBox2D {
    /// Centre.
    pub center: Pose2D,
    /// Width, px.
    pub size_x: f64,
    /// Height, px.
    pub size_y: f64,
}

/// `vision_msgs/msg/Detection2D`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Detection2D {
    /// Stamp and camera frame.
    pub header: Header,
    /// Classes with scores.
    pub results: Vec<ObjectHypothesisWithPose>,
    /// The box.
    pub bbox: BoundingBox2D,
    /// The track id.
    pub id: String,
}

/// `vision_msgs/msg/Detection2DArray`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Detection2DArray {
    /// Stamp and camera frame.
    pub header: Header,
    /// One per person.
    pub detections: Vec<Detection2D>,
}

/// `uint8[]` as CDR writes it: a length, then the bytes in one copy.
mod octets {
    use serde::{Deserializer, Serializer};

    pub fn serialize<S: Serializer>(bytes: &[u8], serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_bytes(bytes)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(deserializer: D) -> Result<Vec<u8>, D::Error> {
        struct Bytes;
        impl serde::de::Visitor<'_> for Bytes {
            type Value = Vec<u8>;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("uint8[]")
            }
            fn visit_bytes<E: serde::de::Error>(self, v: &[u8]) -> Result<Vec<u8>, E> {
                Ok(v.to_vec())
            }
            fn visit_borrowed_bytes<E: serde::de::Error>(self, v: &[u8]) -> Result<Vec<u8>, E> {
                Ok(v.to_vec())
            }
        }
        deserializer.deserialize_bytes(Bytes)
    }
}

/// Each type's `.msg` text (comments and constants left out: they are not part of the hash),
/// `pkg/msg/Type` → fields.
pub const DEFINITIONS: [(&str, &str); 21] = [
    ("builtin_interfaces/msg/Time", "int32 sec\nuint32 nanosec\n"),
    (
        "std_msgs/msg/Header",
        "builtin_interfaces/Time stamp\nstring frame_id\n",
    ),
    (
        "sensor_msgs/msg/Image",
        "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\n\
         uint8 is_bigendian\nuint32 step\nuint8[] data\n",
    ),
    (
        "sensor_msgs/msg/RegionOfInterest",
        "uint32 x_offset\nuint32 y_offset\nuint32 height\nuint32 width\nbool do_rectify\n",
    ),
    (
        "sensor_msgs/msg/CameraInfo",
        "std_msgs/Header header\nuint32 height\nuint32 width\nstring distortion_model\n\
         float64[] d\nfloat64[9] k\nfloat64[9] r\nfloat64[12] p\nuint32 binning_x\n\
         uint32 binning_y\nRegionOfInterest roi\n",
    ),
    (
        "sensor_msgs/msg/JointState",
        "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\n\
         float64[] effort\n",
    ),
    (
        "std_msgs/msg/MultiArrayDimension",
        "string label\nuint32 size\nuint32 stride\n",
    ),
    (
        "std_msgs/msg/MultiArrayLayout",
        "MultiArrayDimension[] dim\nuint32 data_offset\n",
    ),
    (
        "std_msgs/msg/Float32MultiArray",
        "MultiArrayLayout layout\nfloat32[] data\n",
    ),
    ("std_msgs/msg/String", "string data\n"),
    (
        "geometry_msgs/msg/Point",
        "float64 x\nfloat64 y\nfloat64 z\n",
    ),
    (
        "geometry_msgs/msg/Quaternion",
        "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
    ),
    (
        "geometry_msgs/msg/Pose",
        "Point position\nQuaternion orientation\n",
    ),
    (
        "geometry_msgs/msg/PoseWithCovariance",
        "Pose pose\nfloat64[36] covariance\n",
    ),
    (
        "vision_msgs/msg/ObjectHypothesis",
        "string class_id\nfloat64 score\n",
    ),
    (
        "vision_msgs/msg/ObjectHypothesisWithPose",
        "ObjectHypothesis hypothesis\ngeometry_msgs/PoseWithCovariance pose\n",
    ),
    ("vision_msgs/msg/Point2D", "float64 x\nfloat64 y\n"),
    (
        "vision_msgs/msg/Pose2D",
        "Point2D position\nfloat64 theta\n",
    ),
    (
        "vision_msgs/msg/BoundingBox2D",
        "Pose2D center\nfloat64 size_x\nfloat64 size_y\n",
    ),
    (
        "vision_msgs/msg/Detection2D",
        "std_msgs/Header header\nObjectHypothesisWithPose[] results\nBoundingBox2D bbox\n\
         string id\n",
    ),
    (
        "vision_msgs/msg/Detection2DArray",
        "std_msgs/Header header\nDetection2D[] detections\n",
    ),
];

/// The `.msg` text of `type_name` (`pkg/msg/Type`).
#[must_use]
pub fn definition(type_name: &str) -> Option<&'static str> {
    DEFINITIONS
        .iter()
        .find(|(name, _)| *name == type_name)
        .map(|(_, text)| *text)
}

/// The types `type_name`'s fields use, directly or not, each once, in the order first met.
fn dependencies(type_name: &str) -> Vec<&'static str> {
    let mut found: Vec<&'static str> = Vec::new();
    let mut pending = vec![type_name.to_owned()];
    while let Some(name) = pending.pop() {
        let Some(text) = definition(&name) else {
            continue;
        };
        let package = name.split('/').next().unwrap_or_default();
        for line in text.lines() {
            let Some(field_type) = line.split_whitespace().next() else {
                continue;
            };
            let base = field_type.split('[').next().unwrap_or(field_type);
            if !base.chars().next().is_some_and(char::is_uppercase) && !base.contains('/') {
                continue;
            }
            let full = match base.split_once('/') {
                Some((pkg, ty)) => format!("{pkg}/msg/{ty}"),
                None => format!("{package}/msg/{base}"),
            };
            if let Some((known, _)) = DEFINITIONS.iter().find(|(n, _)| *n == full)
                && !found.contains(known)
                && *known != type_name
            {
                found.push(known);
                pending.insert(0, full);
            }
        }
    }
    found
}

/// The `ros2msg` schema of `type_name` as MCAP and Foxglove read it: its definition, then each
/// type it uses after a line of `=` and `MSG: pkg/Type`. `None` for a type not listed.
#[must_use]
pub fn ros2msg_schema(type_name: &str) -> Option<String> {
    let mut text = definition(type_name)?.to_owned();
    for dependency in dependencies(type_name) {
        let short = dependency.replacen("/msg/", "/", 1);
        text.push_str(&"=".repeat(80));
        text.push_str(&format!("\nMSG: {short}\n"));
        text.push_str(definition(dependency).unwrap_or_default());
    }
    Some(text)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn a_schema_holds_every_type_it_uses_once() {
        let schema = ros2msg_schema("vision_msgs/msg/Detection2DArray").unwrap();
        for used in [
            "MSG: std_msgs/Header",
            "MSG: builtin_interfaces/Time",
            "MSG: vision_msgs/Detection2D",
            "MSG: vision_msgs/BoundingBox2D",
            "MSG: vision_msgs/Point2D",
            "MSG: geometry_msgs/PoseWithCovariance",
            "MSG: geometry_msgs/Quaternion",
        ] {
            assert_eq!(schema.matches(used).count(), 1, "{used} in\n{schema}");
        }
        assert!(schema.starts_with("std_msgs/Header header\n"));
        assert_eq!(
            ros2msg_schema("std_msgs/msg/String").unwrap(),
            "string data\n"
        );
        assert!(ros2msg_schema("std_msgs/msg/Bool").is_none());
    }

    #[test]
    fn time_survives_nanoseconds() {
        let time = Time::from_ns(2_733_333_333);
        assert_eq!((time.sec, time.nanosec), (2, 733_333_333));
        assert_eq!(time.to_ns(), Some(2_733_333_333));
        assert_eq!(
            Time {
                sec: -1,
                nanosec: 0
            }
            .to_ns(),
            None
        );
    }
}
