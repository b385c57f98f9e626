//! The pinhole camera: intrinsics from image size and field of view, extrinsics as an optical
//! frame (z forward, x right, y down) in the world, and the one projection function that the
//! renderer, the ground truth and everything else use.

use nalgebra::{Isometry3, Matrix3, Matrix4, Point3, Vector3};
use serde::{Deserialize, Serialize};

/// Pinhole intrinsics in pixels. Pixel `(i, j)` covers `[i, i+1) × [j, j+1)`, so the centre of
/// the top-left pixel is `(0.5, 0.5)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    /// Image width, px.
    pub width: u32,
    /// Image height, px.
    pub height: u32,
    /// Focal length along x, px.
    pub fx: f64,
    /// Focal length along y, px.
    pub fy: f64,
    /// Principal point x, px.
    pub cx: f64,
    /// Principal point y, px.
    pub cy: f64,
}

/// Horizontal field of view of the bench's camera, degrees: the scenarios' default
/// ([`hri_scenarios::DEFAULT_FOV_DEG`]), so `render` draws what a case sees.
pub const DEFAULT_HFOV_DEG: f64 = hri_scenarios::DEFAULT_FOV_DEG;

impl Intrinsics {
    /// Square pixels, principal point at the image centre, horizontal field of view in degrees.
    #[must_use]
    pub fn from_fov(width: u32, height: u32, hfov_deg: f64) -> Self {
        let fx = f64::from(width) / 2.0 / (hfov_deg.to_radians() / 2.0).tan();
        Self {
            width,
            height,
            fx,
            fy: fx,
            cx: f64::from(width) / 2.0,
            cy: f64::from(height) / 2.0,
        }
    }

    /// Pixel coordinates of a point in the optical frame; `None` behind the camera.
    #[must_use]
    pub fn project(&self, point_in_camera: &Point3<f64>) -> Option<[f64; 2]> {
        if point_in_camera.z <= 1e-9 {
            return None;
        }
        Some([
            self.fx * point_in_camera.x / point_in_camera.z + self.cx,
            self.fy * point_in_camera.y / point_in_camera.z + self.cy,
        ])
    }
}

/// A camera in the world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Intrinsics.
    pub intrinsics: Intrinsics,
    /// Optical frame in the world (z = optical axis, x = image right, y = image down).
    pub world_from_camera: Isometry3<f64>,
    /// Near clipping distance, m (default `0.05`).
    pub near: f64,
    /// Far clipping distance, m (default `50`).
    pub far: f64,
}

/// [`Camera::project`] with the camera's pose prepared: what [`Camera::projector`] returns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projector {
    rotation: Matrix3<f64>,
    translation: Vector3<f64>,
    intrinsics: Intrinsics,
}

impl Projector {
    /// Pixel coordinates and depth of a world point; `None` behind the camera.
    #[must_use]
    pub fn project(&self, point_in_world: &Point3<f64>) -> Option<([f64; 2], f64)> {
        let in_camera = Point3::from(self.rotation * point_in_world.coords + self.translation);
        self.intrinsics
            .project(&in_camera)
            .map(|px| (px, in_camera.z))
    }
}

impl Camera {
    /// A camera with the default clipping range.
    #[must_use]
    pub fn new(intrinsics: Intrinsics, world_from_camera: Isometry3<f64>) -> Self {
        Self {
            intrinsics,
            world_from_camera,
            near: 0.05,
            far: 50.0,
        }
    }

    /// An optical frame at `eye` looking at `target`, with image "down" as close to world −z as
    /// the view allows (a level camera).
    #[must_use]
    pub fn look_at(intrinsics: Intrinsics, eye: Point3<f64>, target: Point3<f64>) -> Self {
        let forward = (target - eye).normalize();
        let mut right = forward.cross(&nalgebra::Vector3::z());
        if right.norm() < 1e-9 {
            right = nalgebra::Vector3::x();
        }
        let right = right.normalize();
        let down = forward.cross(&right);
        let rotation = nalgebra::Rotation3::from_basis_unchecked(&[right, down, forward]);
        let world_from_camera = Isometry3::from_parts(
            eye.coords.into(),
            nalgebra::UnitQuaternion::from_rotation_matrix(&rotation),
        );
        Self::new(intrinsics, world_from_camera)
    }

    /// Pixel coordinates and depth (distance along the optical axis, m) of a world point;
    /// `None` behind the camera. The single projection used by renderer and ground truth.
    #[must_use]
    pub fn project(&self, point_in_world: &Point3<f64>) -> Option<([f64; 2], f64)> {
        self.projector().project(point_in_world)
    }

    /// [`Self::project`] for many points: the world-to-camera rotation is made a matrix once.
    #[must_use]
    pub fn projector(&self) -> Projector {
        let camera_from_world = self.world_from_camera.inverse();
        Projector {
            rotation: camera_from_world.rotation.to_rotation_matrix().into_inner(),
            translation: camera_from_world.translation.vector,
            intrinsics: self.intrinsics,
        }
    }

    /// Width in metres that one pixel covers at `point_in_world`'s depth (depth / fx); what
    /// [`crate::human::HumanBody::pose_with_detail`] takes. Infinite behind the camera.
    #[must_use]
    pub fn pixel_size_at(&self, point_in_world: &Point3<f64>) -> f64 {
        let depth = self
            .world_from_camera
            .inverse_transform_point(point_in_world)
            .z;
        if depth <= 0.0 {
            return f64::INFINITY;
        }
        depth / self.intrinsics.fx
    }

    /// The 4×4 matrix from world coordinates to wgpu clip space that realises [`Self::project`]
    /// (x_ndc = 2u/W − 1, y_ndc = 1 − 2v/H, depth in [0, 1] from near to far).
    #[must_use]
    pub fn clip_from_world(&self) -> Matrix4<f64> {
        let k = &self.intrinsics;
        let (w, h) = (f64::from(k.width), f64::from(k.height));
        let (n, f) = (self.near, self.far);
        let clip_from_camera = Matrix4::new(
            2.0 * k.fx / w,
            0.0,
            2.0 * k.cx / w - 1.0,
            0.0, //
            0.0,
            -2.0 * k.fy / h,
            1.0 - 2.0 * k.cy / h,
            0.0, //
            0.0,
            0.0,
            f / (f - n),
            -f * n / (f - n), //
            0.0,
            0.0,
            1.0,
            0.0,
        );
        clip_from_camera * self.world_from_camera.inverse().to_homogeneous()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clip_matrix_agrees_with_projection() {
        let intrinsics = Intrinsics::from_fov(333, 240, 67.0);
        let camera = Camera::look_at(
            intrinsics,
            Point3::new(0.0, 0.0, 1.2),
            Point3::new(3.0, 0.5, 1.0),
        );
        let point = Point3::new(2.5, 0.8, 1.6);
        let ([u, v], depth) = camera.project(&point).unwrap();
        let clip = camera.clip_from_world() * point.to_homogeneous();
        let ndc_x = clip.x / clip.w;
        let ndc_y = clip.y / clip.w;
        assert!((ndc_x - (2.0 * u / 333.0 - 1.0)).abs() < 1e-12);
        assert!((ndc_y - (1.0 - 2.0 * v / 240.0)).abs() < 1e-12);
        assert!((clip.w - depth).abs() < 1e-12);
    }

    #[test]
    fn look_at_is_level() {
        let intrinsics = Intrinsics::from_fov(640, 480, 67.0);
        let camera = Camera::look_at(
            intrinsics,
            Point3::new(0.0, 0.0, 1.2),
            Point3::new(3.0, 0.0, 1.2),
        );
        let ([u, v], depth) = camera.project(&Point3::new(3.0, 0.0, 1.2)).unwrap();
        assert!((u - 320.0).abs() < 1e-9 && (v - 240.0).abs() < 1e-9 && (depth - 3.0).abs() < 1e-9);
        // A point above the target is higher in the image (smaller v).
        let ([_, v_up], _) = camera.project(&Point3::new(3.0, 0.0, 1.7)).unwrap();
        assert!(v_up < v);
        // A point to the left (+y when looking along +x) is left in the image.
        let ([u_left, _], _) = camera.project(&Point3::new(3.0, 0.5, 1.2)).unwrap();
        assert!(u_left < u);
    }

    #[test]
    fn default_fov_gives_a_webcam_focal_length() {
        // 65° across 640 px: fx = 320 / tan 32.5° ≈ 502 px, a USB webcam's.
        let k = Intrinsics::from_fov(640, 480, DEFAULT_HFOV_DEG);
        assert!((480.0..510.0).contains(&k.fx), "{}", k.fx);
    }
}
