//! Frames and the few image operations the networks need (letterbox, crops, grey).

use crate::{PerceptionError, Result};

/// An RGB8 image, rows top to bottom, no padding.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Frame {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width × height × 3` bytes.
    pub rgb: Vec<u8>,
}

impl Frame {
    /// Wraps RGB8 bytes, checking the length.
    pub fn from_rgb(width: u32, height: u32, rgb: Vec<u8>) -> Result<Self> {
        if rgb.len() != width as usize * height as usize * 3 || width == 0 || height == 0 {
            return Err(PerceptionError::InvalidConfig {
                what: "frame",
                reason: format!(
                    "{width}×{height} RGB needs {} bytes, got {}",
                    width as usize * height as usize * 3,
                    rgb.len()
                ),
            });
        }
        Ok(Self { width, height, rgb })
    }

    /// Converts RGBA8 bytes (the renderer's output) to a frame.
    pub fn from_rgba(width: u32, height: u32, rgba: &[u8]) -> Result<Self> {
        let rgb = rgba
            .chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect();
        Self::from_rgb(width, height, rgb)
    }

    /// Reads a PNG (RGB, RGBA, grey or grey + alpha; 8 or 16 bits) as RGB8.
    pub fn read_png(path: &std::path::Path) -> Result<Self> {
        let io = |reason: String| PerceptionError::Io {
            path: path.to_path_buf(),
            reason,
        };
        let file = std::fs::File::open(path).map_err(|e| io(e.to_string()))?;
        let mut decoder = png::Decoder::new(std::io::BufReader::new(file));
        decoder.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
        let mut reader = decoder
            .read_info()
            .map_err(|e| io(format!("not a readable PNG: {e}")))?;
        let mut buffer = vec![0; reader.output_buffer_size()];
        let info = reader
            .next_frame(&mut buffer)
            .map_err(|e| io(format!("not a readable PNG: {e}")))?;
        let pixels = &buffer[..info.buffer_size()];
        let rgb: Vec<u8> = match info.color_type {
            png::ColorType::Rgb => pixels.to_vec(),
            png::ColorType::Rgba => pixels
                .chunks_exact(4)
                .flat_map(|p| [p[0], p[1], p[2]])
                .collect(),
            png::ColorType::Grayscale => pixels.iter().flat_map(|&g| [g, g, g]).collect(),
            png::ColorType::GrayscaleAlpha => pixels
                .chunks_exact(2)
                .flat_map(|p| [p[0], p[0], p[0]])
                .collect(),
            png::ColorType::Indexed => {
                return Err(io("indexed PNG left unexpanded".to_owned()));
            }
        };
        Self::from_rgb(info.width, info.height, rgb)
    }

    /// Writes the frame as an RGB PNG.
    pub fn write_png(&self, path: &std::path::Path) -> Result<()> {
        let io = |reason: String| PerceptionError::Io {
            path: path.to_path_buf(),
            reason,
        };
        let file = std::fs::File::create(path).map_err(|e| io(e.to_string()))?;
        let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), self.width, self.height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().map_err(|e| io(e.to_string()))?;
        writer
            .write_image_data(&self.rgb)
            .map_err(|e| io(e.to_string()))?;
        writer.finish().map_err(|e| io(e.to_string()))
    }

    /// Resamples the square region `[x, x + side) × [y, y + side)` (pixels, may extend past the
    /// border, which reads as black) to `size × size` RGB values in 0..255.
    #[must_use]
    pub fn crop_square(&self, x: f32, y: f32, side: f32, size: usize) -> Vec<f32> {
        self.crop(x, y, side / size as f32, size, size)
    }

    /// Resamples `width × height` output pixels of `step` frame pixels each, from `(x, y)` on
    /// (the region may extend past the border, which reads as black), to RGB values in 0..255.
    ///
    /// Each output value is the bilinear sample at the output pixel's centre (frame pixel
    /// centres at +0.5, clamped at the border). The taps and weights of a column or a row are
    /// the same for every pixel in it, so they are worked out once per axis; the arithmetic of
    /// each value is the per-pixel formula's, operation for operation.
    #[must_use]
    pub fn crop(&self, x: f32, y: f32, step: f32, width: usize, height: usize) -> Vec<f32> {
        let mut out = vec![0.0; width * height * 3];
        let columns = axis_taps(x, step, width, self.width);
        let rows = axis_taps(y, step, height, self.height);
        let stride = self.width as usize * 3;
        for (row, row_tap) in rows.iter().enumerate() {
            let Some(row_tap) = row_tap else { continue };
            let near_row = &self.rgb[row_tap.near * stride..][..stride];
            let far_row = &self.rgb[row_tap.far * stride..][..stride];
            let out_row = &mut out[row * width * 3..][..width * 3];
            for (pixel, column_tap) in out_row.chunks_exact_mut(3).zip(&columns) {
                let Some(column_tap) = column_tap else {
                    continue;
                };
                let (near, far) = (column_tap.near * 3, column_tap.far * 3);
                for (c, value) in pixel.iter_mut().enumerate() {
                    let top = f32::from(near_row[near + c]) * column_tap.near_weight
                        + f32::from(near_row[far + c]) * column_tap.far_weight;
                    let bottom = f32::from(far_row[near + c]) * column_tap.near_weight
                        + f32::from(far_row[far + c]) * column_tap.far_weight;
                    *value = top * row_tap.near_weight + bottom * row_tap.far_weight;
                }
            }
        }
        out
    }
}

/// The two frame pixels one output column (or row) interpolates between, and their weights.
#[derive(Debug, Clone, Copy)]
struct Tap {
    near: usize,
    far: usize,
    /// 1 − t.
    near_weight: f32,
    /// t, the distance from `near`'s centre.
    far_weight: f32,
}

/// The taps of `count` output pixels of `step` frame pixels each from `start` on, along an
/// axis of `limit` frame pixels; `None` where the pixel centre falls outside the frame.
fn axis_taps(start: f32, step: f32, count: usize, limit: u32) -> Vec<Option<Tap>> {
    let last = limit.saturating_sub(1) as usize;
    (0..count)
        .map(|i| {
            let centre = start + (i as f32 + 0.5) * step;
            if centre < 0.0 || centre >= limit as f32 {
                return None;
            }
            let position = (centre - 0.5).clamp(0.0, last as f32);
            // Non-negative after the clamp, so truncation is the floor (and NaN gives 0, as
            // floor then cast would).
            let near = position as usize;
            let t = position - near as f32;
            Some(Tap {
                near,
                far: (near + 1).min(last),
                near_weight: 1.0 - t,
                far_weight: t,
            })
        })
        .collect()
}

/// `value.round() as i32` (halves away from zero), without the call to libm's `roundf` that
/// x86-64's baseline instruction set needs: the crops feed the int32 networks by the
/// hundred thousand values.
#[must_use]
pub fn round_to_i32(value: f32) -> i32 {
    let truncated = value as i32;
    // Exact: |value| < 2²³ here whenever it has a fraction at all.
    let fraction = value - truncated as f32;
    if fraction >= 0.5 {
        truncated.saturating_add(1)
    } else if fraction <= -0.5 {
        truncated.saturating_sub(1)
    } else {
        truncated
    }
}

/// How an image was fitted into a network input: `input = image × scale + pad`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Letterbox {
    /// Input width in pixels.
    pub width: usize,
    /// Input height in pixels.
    pub height: usize,
    /// Input pixels per image pixel.
    pub scale: f32,
    /// Left padding in input pixels.
    pub pad_x: f32,
    /// Top padding in input pixels.
    pub pad_y: f32,
}

impl Letterbox {
    /// Fits `width × height` into a `size × size` square, centred, aspect kept.
    #[must_use]
    pub fn fit(width: u32, height: u32, size: usize) -> Self {
        Self::fit_into(width, height, size, size, size)
    }

    /// Scales `width × height` so that its long side is `long_side`, into an input whose
    /// short side is the scaled one rounded up to a multiple of `multiple` (padding centred):
    /// for a network that takes any multiple of 32, a 4:3 frame needs no padding rows.
    #[must_use]
    pub fn fit_long_side(width: u32, height: u32, long_side: usize, multiple: usize) -> Self {
        let scale = long_side as f32 / width.max(height) as f32;
        let short = |side: u32| {
            let scaled = (side as f32 * scale).round() as usize;
            scaled.div_ceil(multiple.max(1)) * multiple.max(1)
        };
        let (input_w, input_h) = if width >= height {
            (long_side, short(height))
        } else {
            (short(width), long_side)
        };
        Self::fit_into(width, height, input_w, input_h, long_side)
    }

    fn fit_into(width: u32, height: u32, input_w: usize, input_h: usize, long: usize) -> Self {
        let scale = long as f32 / width.max(height) as f32;
        Self {
            width: input_w,
            height: input_h,
            scale,
            pad_x: (input_w as f32 - width as f32 * scale) / 2.0,
            pad_y: (input_h as f32 - height as f32 * scale) / 2.0,
        }
    }

    /// Input pixel → image pixel.
    #[must_use]
    pub fn to_image(&self, x: f32, y: f32) -> (f32, f32) {
        ((x - self.pad_x) / self.scale, (y - self.pad_y) / self.scale)
    }

    /// The letterboxed input as interleaved RGB values 0..255 (`height × width × 3`, HWC),
    /// padding black.
    #[must_use]
    pub fn apply(&self, frame: &Frame) -> Vec<f32> {
        frame.crop(
            -self.pad_x / self.scale,
            -self.pad_y / self.scale,
            1.0 / self.scale,
            self.width,
            self.height,
        )
    }
}

/// Intersection over union of two `[x, y, w, h]` boxes.
#[must_use]
pub fn iou(a: [f32; 4], b: [f32; 4]) -> f32 {
    let ix = (a[0] + a[2]).min(b[0] + b[2]) - a[0].max(b[0]);
    let iy = (a[1] + a[3]).min(b[1] + b[3]) - a[1].max(b[1]);
    if ix <= 0.0 || iy <= 0.0 {
        return 0.0;
    }
    let inter = ix * iy;
    inter / (a[2] * a[3] + b[2] * b[3] - inter).max(f32::EPSILON)
}

/// Greedy non-maximum suppression: indices of `scores` kept, best first.
#[must_use]
pub fn nms(boxes: &[[f32; 4]], scores: &[f32], iou_threshold: f32) -> Vec<usize> {
    let mut order: Vec<usize> = (0..boxes.len()).collect();
    order.sort_by(|&a, &b| scores[b].total_cmp(&scores[a]).then(a.cmp(&b)));
    let mut kept: Vec<usize> = Vec::new();
    for candidate in order {
        if kept
            .iter()
            .all(|&k| iou(boxes[k], boxes[candidate]) <= iou_threshold)
        {
            kept.push(candidate);
        }
    }
    kept
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn letterbox_round_trips_coordinates() {
        let lb = Letterbox::fit(640, 480, 256);
        assert!((lb.scale - 0.4).abs() < 1e-6);
        assert!((lb.pad_y - 32.0).abs() < 1e-4 && lb.pad_x.abs() < 1e-4);
        let (x, y) = lb.to_image(128.0, 128.0);
        assert!((x - 320.0).abs() < 1e-3 && (y - 240.0).abs() < 1e-3);
        // MoveNet's fit: a 4:3 frame fills 256 × 192 with no padding.
        let lb = Letterbox::fit_long_side(640, 480, 256, 32);
        assert_eq!((lb.width, lb.height), (256, 192));
        assert!(lb.pad_x.abs() < 1e-4 && lb.pad_y.abs() < 1e-4);
        let (x, y) = lb.to_image(128.0, 96.0);
        assert!((x - 320.0).abs() < 1e-3 && (y - 240.0).abs() < 1e-3);
        // A portrait 100 × 300 frame: 86 px wide scaled, padded to 96.
        let lb = Letterbox::fit_long_side(100, 300, 256, 32);
        assert_eq!((lb.width, lb.height), (96, 256));
        assert!((lb.pad_x - (96.0 - 100.0 * 256.0 / 300.0) / 2.0).abs() < 1e-4);
    }

    #[test]
    fn iou_and_nms() {
        assert!((iou([0.0, 0.0, 2.0, 2.0], [1.0, 0.0, 2.0, 2.0]) - 1.0 / 3.0).abs() < 1e-6);
        assert_eq!(iou([0.0, 0.0, 1.0, 1.0], [5.0, 5.0, 1.0, 1.0]), 0.0);
        let boxes = [
            [0.0, 0.0, 2.0, 2.0],
            [0.1, 0.0, 2.0, 2.0],
            [5.0, 5.0, 1.0, 1.0],
        ];
        assert_eq!(nms(&boxes, &[0.5, 0.9, 0.7], 0.5), vec![1, 2]);
    }

    /// The per-pixel bilinear sample `crop` used to call for every value: the definition the
    /// per-axis taps must reproduce bit for bit.
    fn reference_sample(frame: &Frame, x: f32, y: f32, c: usize) -> f32 {
        let (w, h) = (i64::from(frame.width), i64::from(frame.height));
        let fx = (x - 0.5).clamp(0.0, (w - 1) as f32);
        let fy = (y - 0.5).clamp(0.0, (h - 1) as f32);
        let (x0, y0) = (fx.floor() as i64, fy.floor() as i64);
        let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
        let (tx, ty) = (fx - x0 as f32, fy - y0 as f32);
        let at = |xx: i64, yy: i64| f32::from(frame.rgb[((yy * w + xx) * 3) as usize + c]);
        let top = at(x0, y0) * (1.0 - tx) + at(x1, y0) * tx;
        let bottom = at(x0, y1) * (1.0 - tx) + at(x1, y1) * tx;
        top * (1.0 - ty) + bottom * ty
    }

    fn reference_crop(
        frame: &Frame,
        x: f32,
        y: f32,
        step: f32,
        width: usize,
        height: usize,
    ) -> Vec<f32> {
        let mut out = vec![0.0; width * height * 3];
        for row in 0..height {
            let sy = y + (row as f32 + 0.5) * step;
            for col in 0..width {
                let sx = x + (col as f32 + 0.5) * step;
                if sx < 0.0 || sy < 0.0 || sx >= frame.width as f32 || sy >= frame.height as f32 {
                    continue;
                }
                for c in 0..3 {
                    out[(row * width + col) * 3 + c] = reference_sample(frame, sx, sy, c);
                }
            }
        }
        out
    }

    #[test]
    fn crops_are_the_per_pixel_bilinear_sample_bit_for_bit() {
        // A frame of pseudo-random bytes (a fixed LCG), odd-sized so that no axis is special.
        let (width, height) = (37_u32, 23_u32);
        let mut state = 12345_u32;
        let rgb = (0..width * height * 3)
            .map(|_| {
                state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                (state >> 24) as u8
            })
            .collect();
        let frame = Frame::from_rgb(width, height, rgb).unwrap();
        // Inside, across every border, upscaled, downscaled, fractional origins, one pixel.
        let regions: [(f32, f32, f32, usize, usize); 7] = [
            (0.0, 0.0, 1.0, 37, 23),
            (-4.3, -2.7, 0.61, 41, 29),
            (20.2, 10.9, 0.37, 64, 64),
            (-30.0, -30.0, 2.9, 40, 40),
            (5.5, 3.25, 1.75, 9, 17),
            (36.6, 22.6, 0.1, 8, 8),
            (12.0, 7.0, 13.0, 1, 1),
        ];
        for (x, y, step, w, h) in regions {
            let fast = frame.crop(x, y, step, w, h);
            let reference = reference_crop(&frame, x, y, step, w, h);
            let fast_bits: Vec<u32> = fast.iter().map(|v| v.to_bits()).collect();
            let reference_bits: Vec<u32> = reference.iter().map(|v| v.to_bits()).collect();
            assert_eq!(fast_bits, reference_bits, "crop at ({x}, {y}) step {step}");
        }
    }

    #[test]
    fn rounding_matches_round_then_cast() {
        let mut values = vec![
            0.0_f32, -0.0, 0.5, -0.5, 1.5, 2.5, -2.5, 254.5, 255.0, 0.49999997,
        ];
        values.extend([
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            3e9,
            -3e9,
            8_388_607.5,
        ]);
        values.extend([
            2_147_483_520.0,
            -2_147_483_648.0,
            f32::MAX,
            f32::MIN_POSITIVE,
        ]);
        values.extend((0..20_000).map(|i| i as f32 * 0.0137 - 10.0));
        values.extend((0..=510).map(|i| i as f32 * 0.5));
        for value in values {
            assert_eq!(round_to_i32(value), value.round() as i32, "{value}");
        }
    }

    #[test]
    fn crop_reads_pixels_and_black_outside() {
        let frame = Frame::from_rgb(2, 1, vec![10, 20, 30, 200, 100, 50]).unwrap();
        let crop = frame.crop_square(0.0, 0.0, 1.0, 1);
        assert_eq!(&crop[..3], &[10.0, 20.0, 30.0]);
        let outside = frame.crop_square(-5.0, -5.0, 1.0, 1);
        assert_eq!(&outside[..3], &[0.0, 0.0, 0.0]);
        assert!(Frame::from_rgb(2, 2, vec![0; 3]).is_err());
    }
}
