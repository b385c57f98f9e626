//! Self-contained SVG charts (axes, ticks, labels, legend, optional quantile bands), and their
//! PNG rasterisation with resvg, for the plots of `tune`, `intent rvae` and the reports.

use std::fmt::Write as _;

use crate::error::{Error, Result};

/// A line series for [`line_chart`].
pub struct Series<'a> {
    /// Legend.
    pub name: &'a str,
    /// Colour (CSS).
    pub color: &'a str,
    /// Points.
    pub points: Vec<(f64, f64)>,
    /// Draw markers instead of a line.
    pub markers: bool,
    /// Optional band (x, low, high) drawn under the line.
    pub band: Vec<(f64, f64, f64)>,
}

/// One series in chart coordinates (`sx`, `sy`): its band, then its line or markers.
fn draw_series(svg: &mut String, s: &Series<'_>, sx: &dyn Fn(f64) -> f64, sy: &dyn Fn(f64) -> f64) {
    // A point with a non-finite coordinate cannot be drawn (browsers drop a whole polyline
    // that holds one): it is left out, so the chart shows what can be shown.
    let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
    let band: Vec<(f64, f64, f64)> = s
        .band
        .iter()
        .copied()
        .filter(|&(x, lo, hi)| finite(&[sx(x), sy(lo), sy(hi)]))
        .collect();
    let points: Vec<(f64, f64)> = s
        .points
        .iter()
        .copied()
        .filter(|&(x, y)| finite(&[sx(x), sy(y)]))
        .collect();
    let s = &Series {
        name: s.name,
        color: s.color,
        points,
        markers: s.markers,
        band,
    };
    if !s.band.is_empty() {
        let mut path = String::new();
        for (x, _, hi) in &s.band {
            let _ = write!(path, "{:.1},{:.1} ", sx(*x), sy(*hi));
        }
        for (x, lo, _) in s.band.iter().rev() {
            let _ = write!(path, "{:.1},{:.1} ", sx(*x), sy(*lo));
        }
        let _ = write!(
            svg,
            r#"<polygon points="{path}" fill="{}" fill-opacity="0.2" stroke="none"/>"#,
            s.color
        );
    }
    // A line needs two points; a single point is drawn as a marker.
    if s.markers || s.points.len() < 2 {
        for (x, y) in &s.points {
            let _ = write!(
                svg,
                r#"<circle cx="{:.1}" cy="{:.1}" r="3" fill="{}"/>"#,
                sx(*x),
                sy(*y),
                s.color
            );
        }
    } else {
        let points: String = s
            .points
            .iter()
            .map(|(x, y)| format!("{:.1},{:.1} ", sx(*x), sy(*y)))
            .collect();
        let _ = write!(
            svg,
            r#"<polyline points="{points}" fill="none" stroke="{}" stroke-width="2"/>"#,
            s.color
        );
    }
}

/// A self-contained SVG line chart with axes, ticks, labels and a legend.
#[must_use]
pub fn line_chart(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series<'_>],
    x_range: (f64, f64),
    y_range: (f64, f64),
) -> String {
    let (w, h, left, right, top, bottom) = (640.0, 420.0, 64.0, 20.0, 36.0, 52.0);
    let (x0, x1) = x_range;
    let (y0, y1) = y_range;
    let sx = |x: f64| left + (x - x0) / (x1 - x0).max(1e-12) * (w - left - right);
    let sy = |y: f64| h - bottom - (y - y0) / (y1 - y0).max(1e-12) * (h - top - bottom);
    let mut svg = String::new();
    let _ = write!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="12">"#
    );
    let _ = write!(
        svg,
        r#"<rect width="{w}" height="{h}" fill="white"/><text x="{}" y="22" text-anchor="middle" font-size="15">{}</text>"#,
        w / 2.0,
        escape(title)
    );
    for i in 0..=5 {
        let fx = x0 + (x1 - x0) * i as f64 / 5.0;
        let fy = y0 + (y1 - y0) * i as f64 / 5.0;
        let _ = write!(
            svg,
            r##"<line x1="{0}" y1="{1}" x2="{0}" y2="{2}" stroke="#e5e5e5"/><text x="{0}" y="{3}" text-anchor="middle">{4}</text>"##,
            sx(fx),
            top,
            h - bottom,
            h - bottom + 16.0,
            tick(fx)
        );
        let _ = write!(
            svg,
            r##"<line x1="{0}" y1="{1}" x2="{2}" y2="{1}" stroke="#e5e5e5"/><text x="{3}" y="{4}" text-anchor="end">{5}</text>"##,
            left,
            sy(fy),
            w - right,
            left - 6.0,
            sy(fy) + 4.0,
            tick(fy)
        );
    }
    let _ = write!(
        svg,
        r##"<rect x="{left}" y="{top}" width="{}" height="{}" fill="none" stroke="#333"/>"##,
        w - left - right,
        h - top - bottom
    );
    let _ = write!(
        svg,
        r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
        (left + w - right) / 2.0,
        h - 12.0,
        escape(x_label)
    );
    let _ = write!(
        svg,
        r#"<text transform="translate(16 {}) rotate(-90)" text-anchor="middle">{}</text>"#,
        (top + h - bottom) / 2.0,
        escape(y_label)
    );
    for (i, s) in series.iter().enumerate() {
        draw_series(&mut svg, s, &sx, &sy);
        let ly = top + 14.0 + 16.0 * i as f64;
        let _ = write!(
            svg,
            r#"<rect x="{}" y="{}" width="12" height="4" fill="{}"/><text x="{}" y="{}">{}</text>"#,
            left + 12.0,
            ly - 4.0,
            s.color,
            left + 30.0,
            ly + 1.0,
            escape(s.name)
        );
    }
    svg.push_str("</svg>\n");
    svg
}

/// Rasterises an SVG chart to PNG (text in the system's sans-serif font; the setup installs
/// DejaVu).
pub fn svg_to_png(svg: &str, path: &std::path::Path) -> Result<()> {
    let tree = svg_tree(svg, path)?;
    let size = tree.size().to_int_size();
    let mut pixmap = resvg::tiny_skia::Pixmap::new(size.width(), size.height())
        .ok_or_else(|| Error::bad_file(path, "empty chart"))?;
    resvg::render(
        &tree,
        resvg::tiny_skia::Transform::default(),
        &mut pixmap.as_mut(),
    );
    write_png(&pixmap, path)
}

/// Parses an SVG with the bench's fonts; `path` names the picture it is for in errors.
pub(crate) fn svg_tree(svg: &str, path: &std::path::Path) -> Result<resvg::usvg::Tree> {
    let mut options = resvg::usvg::Options::default();
    options.fontdb_mut().load_system_fonts();
    options.fontdb_mut().set_sans_serif_family("DejaVu Sans");
    options.font_family = "DejaVu Sans".to_owned();
    resvg::usvg::Tree::from_str(svg, &options)
        .map_err(|e| Error::bad_file(path, format!("bad SVG: {e}")))
}

/// Encodes a pixmap as PNG into `path`.
pub(crate) fn write_png(pixmap: &resvg::tiny_skia::Pixmap, path: &std::path::Path) -> Result<()> {
    let png = pixmap
        .encode_png()
        .map_err(|e| Error::bad_file(path, format!("cannot encode the PNG: {e}")))?;
    crate::error::write(path, png)
}

fn tick(v: f64) -> String {
    if v.abs() >= 100.0 || v == v.round() {
        format!("{v:.0}")
    } else {
        format!("{v:.2}")
    }
}

/// Escapes text for SVG and HTML.
#[must_use]
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The MINT-RVAE training loss per epoch (total and each weighted term) as `path` (PNG).
#[cfg(feature = "burn")]
pub fn write_rvae_loss(
    training: &hri_intent::rvae::RvaeRecord,
    path: &std::path::Path,
) -> Result<()> {
    let epochs = &training.epochs;
    let weights = &training.options.loss;
    let series = |name: &'static str,
                  color: &'static str,
                  f: &dyn Fn(&hri_intent::rvae::RvaeEpoch) -> f64| Series {
        name,
        color,
        points: epochs
            .iter()
            .enumerate()
            .map(|(i, e)| ((i + 1) as f64, f(e)))
            .collect(),
        markers: false,
        band: Vec::new(),
    };
    let curves = [
        series("total", "#222222", &|e| e.total),
        series("λp·L_pose", "#1f77b4", &|e| weights.pose_weight * e.pose),
        series("λe·L_emo", "#2ca02c", &|e| {
            weights.emotion_weight * e.emotion
        }),
        series("λy·L_label", "#d62728", &|e| {
            weights.label_weight * e.label
        }),
        series("β·L_KL", "#9467bd", &|e| e.beta * e.kl),
    ];
    let top = curves
        .iter()
        .flat_map(|c| c.points.iter().map(|p| p.1))
        .filter(|v| v.is_finite())
        .fold(0.0f64, f64::max);
    let svg = line_chart(
        "MINT-RVAE training loss",
        "epoch",
        "loss",
        &curves,
        (1.0, epochs.len().max(2) as f64),
        (0.0, top.max(1e-6) * 1.05),
    );
    svg_to_png(&svg, path)
}

/// Real against synthetic windows in their first two principal axes, with the discriminative
/// score in the title: `embedding.svg` and `embedding.png` in `dir`.
pub fn write_embedding(
    points: &[Vec<[f64; 2]>],
    discriminative_score: f64,
    dir: &std::path::Path,
) -> Result<()> {
    let all: Vec<[f64; 2]> = points.iter().flatten().copied().collect();
    let range = |axis: usize| {
        let lo = all.iter().map(|p| p[axis]).fold(f64::INFINITY, f64::min);
        let hi = all
            .iter()
            .map(|p| p[axis])
            .fold(f64::NEG_INFINITY, f64::max);
        let pad = (hi - lo).max(1e-6) * 0.05;
        (lo - pad, hi + pad)
    };
    let series = |name: &'static str, color: &'static str, group: usize| Series {
        name,
        color,
        points: points
            .get(group)
            .map(|g| g.iter().map(|p| (p[0], p[1])).collect())
            .unwrap_or_default(),
        markers: true,
        band: Vec::new(),
    };
    let title =
        format!("Real vs MINT-RVAE windows (PCA); discriminative score {discriminative_score:.3}");
    let svg = line_chart(
        &title,
        "principal axis 1",
        "principal axis 2",
        &[
            series("real", "#1f77b4", 0),
            series("synthetic", "#ff7f0e", 1),
        ],
        range(0),
        range(1),
    );
    crate::error::write(&dir.join("embedding.svg"), &svg)?;
    svg_to_png(&svg, &dir.join("embedding.png"))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn points_that_cannot_be_drawn_are_left_out() {
        let svg = line_chart(
            "ROC",
            "FPR",
            "TPR",
            &[Series {
                name: "frame",
                color: "#1f77b4",
                points: vec![
                    (0.0, f64::INFINITY),
                    (0.2, 0.7),
                    (f64::NAN, 0.5),
                    (1.0, 1.0),
                ],
                markers: false,
                band: vec![(0.0, f64::NEG_INFINITY, 0.1), (1.0, 0.9, 1.0)],
            }],
            (0.0, 1.0),
            (0.0, 1.0),
        );
        assert!(!svg.contains("inf") && !svg.contains("NaN"), "{svg}");
        assert!(
            svg.contains("polyline"),
            "the two finite points still make a line"
        );
    }

    #[test]
    fn charts_are_svg_with_their_labels_and_rasterise() {
        let svg = line_chart(
            "ROC",
            "FPR",
            "TPR",
            &[Series {
                name: "frame <1>",
                color: "#1f77b4",
                points: vec![(0.0, 0.0), (0.2, 0.7), (1.0, 1.0)],
                markers: false,
                band: vec![(0.0, 0.0, 0.1), (1.0, 0.9, 1.0)],
            }],
            (0.0, 1.0),
            (0.0, 1.0),
        );
        assert!(svg.starts_with("<svg") && svg.contains("polyline") && svg.contains(">FPR<"));
        assert!(svg.contains("frame &lt;1&gt;") && svg.contains("polygon"));
        let png = std::env::temp_dir().join(format!("plot-{}.png", std::process::id()));
        svg_to_png(&svg, &png).unwrap();
        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        assert!(bytes.len() > 2000, "{} bytes", bytes.len());
    }
}
