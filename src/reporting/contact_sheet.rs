//! A contact sheet of one recorded case, so that a person sees in one look why it passed or
//! failed: eight frames of the case with each track's box, id and probability (red once the
//! track is decided) and the truth's boxes, then every track's probability over time with τ,
//! each intending person's onset window and every decision marked. Drawn from a trace alone
//! (`hri-bench trace sheet`, and the demo's `contact-sheet.png`).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use resvg::tiny_skia::{Pixmap, Transform};

use crate::error::{Error, Result};
use crate::reporting::plot::escape;
use crate::wire::trace::RecordedCase;

/// Thumbnails across and down.
const COLUMNS: usize = 4;
const ROWS: usize = 2;
/// A thumbnail's width in pixels; its height keeps the frame's aspect.
const THUMB_WIDTH: u32 = 320;
const GAP: u32 = 8;
const CAPTION: u32 = 18;
const HEADER: u32 = 30;
const CHART_HEIGHT: u32 = 260;
/// The chart's inner margins: left (the axis labels), right, top, bottom.
const CHART_PAD: [f64; 4] = [48.0, 16.0, 22.0, 34.0];
/// Track colours, by track id.
const PALETTE: [&str; 6] = [
    "#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#17becf",
];

/// A track's first frame of each decided run: (frame, track id, probability).
type Decision = (u64, u32, f64);

/// Draws `case`'s contact sheet into `out` (PNG).
pub fn write(case: &RecordedCase, out: &Path) -> Result<()> {
    let frames: Vec<(u64, &hri_perception::Frame)> =
        case.images.iter().map(|(&t, f)| (t, f)).collect();
    let Some(&(_, first)) = frames.first() else {
        return Err(Error::bad_file(
            out,
            format!("case {} has no camera frames to draw", case.case.name),
        ));
    };
    // Sim time of every frame number the truth names; the image's log time is the frame's.
    let frame_of_time: BTreeMap<u64, u64> = case.truth.iter().map(|(&t, m)| (t, m.frame)).collect();
    let time_of_frame: BTreeMap<u64, f64> =
        case.truth.values().map(|m| (m.frame, m.time)).collect();
    let period = 1.0 / case.case.camera.rate.max(1e-6);
    let time_of = |frame: u64| {
        time_of_frame
            .get(&frame)
            .copied()
            .unwrap_or(frame as f64 * period)
    };
    let decisions = decisions(case);
    let chosen = choose_frames(&frames, &frame_of_time, &decisions);

    let scale = f64::from(THUMB_WIDTH) / f64::from(first.width.max(1));
    let thumb_height = (f64::from(first.height) * scale).round() as u32;
    let width = GAP + COLUMNS as u32 * (THUMB_WIDTH + GAP);
    let cell_height = thumb_height + CAPTION + GAP;
    let chart_top = HEADER + ROWS as u32 * cell_height;
    let height = chart_top + CHART_HEIGHT + GAP;
    let mut pixmap = Pixmap::new(width, height)
        .ok_or_else(|| Error::bad_file(out, "a contact sheet of no size"))?;
    pixmap.fill(resvg::tiny_skia::Color::WHITE);

    let mut svg = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width}\" height=\"{height}\" font-family=\"sans-serif\">\n<text x=\"{GAP}\" y=\"20\" font-size=\"15\" font-weight=\"bold\">{}</text>\n",
        escape(&case.case.name)
    );
    for (slot, &index) in chosen.iter().enumerate() {
        let (time_ns, frame) = frames[index];
        let x0 = GAP + (slot % COLUMNS) as u32 * (THUMB_WIDTH + GAP);
        let y0 = HEADER + (slot / COLUMNS) as u32 * cell_height;
        paste_thumbnail(&mut pixmap, frame, x0, y0, THUMB_WIDTH, thumb_height);
        let frame_number = frame_of_time.get(&time_ns).copied().unwrap_or(index as u64);
        // Labels near an edge would spill onto the next thumbnail: each is clipped to its own.
        let _ = writeln!(
            svg,
            "<clipPath id=\"thumb{slot}\"><rect x=\"{x0}\" y=\"{y0}\" width=\"{THUMB_WIDTH}\" height=\"{thumb_height}\"/></clipPath><g clip-path=\"url(#thumb{slot})\">"
        );
        annotate_thumbnail(&mut svg, case, time_ns, frame_number, [x0, y0], scale);
        svg.push_str("</g>\n");
        let _ = writeln!(
            svg,
            "<text x=\"{x0}\" y=\"{}\" font-size=\"12\">{} · t = {:.2} s · frame {frame_number}</text>",
            y0 + thumb_height + 13,
            slot + 1,
            time_ns as f64 * 1e-9
        );
    }
    let thumb_times: Vec<f64> = chosen.iter().map(|&i| frames[i].0 as f64 * 1e-9).collect();
    chart(
        &mut svg,
        case,
        &decisions,
        &thumb_times,
        &time_of,
        [f64::from(GAP), f64::from(chart_top)],
        [f64::from(width - 2 * GAP), f64::from(CHART_HEIGHT)],
    );
    svg.push_str("</svg>\n");
    let tree = crate::reporting::plot::svg_tree(&svg, out)?;
    resvg::render(&tree, Transform::default(), &mut pixmap.as_mut());
    crate::reporting::plot::write_png(&pixmap, out)
}

/// A case name as a file name: `#` and anything but letters, digits, `-` and `_` become `-`.
#[must_use]
pub fn file_stem(case: &str) -> String {
    case.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '-'
            }
        })
        .collect()
}

/// Every rising edge of a track's decision, in frame order.
fn decisions(case: &RecordedCase) -> Vec<Decision> {
    let mut decided: BTreeMap<u32, bool> = BTreeMap::new();
    let mut out = Vec::new();
    for (&frame, message) in &case.intent {
        for track in &message.tracks {
            let before = decided
                .insert(track.track_id, track.decided)
                .unwrap_or(false);
            if track.decided && !before {
                out.push((frame, track.track_id, track.probability.unwrap_or(0.0)));
            }
        }
        // A track missing from a message is not decided there.
        for (id, state) in &mut decided {
            if !message.tracks.iter().any(|t| t.track_id == *id) {
                *state = false;
            }
        }
    }
    out
}

/// Indices of the frames to show: evenly spread over the case, with the first decision's
/// frame in place of the nearest one.
fn choose_frames(
    frames: &[(u64, &hri_perception::Frame)],
    frame_of_time: &BTreeMap<u64, u64>,
    decisions: &[Decision],
) -> Vec<usize> {
    let slots = COLUMNS * ROWS;
    let last = frames.len().saturating_sub(1);
    let mut chosen: Vec<usize> = (0..slots.min(frames.len()))
        .map(|i| i * last / (slots - 1).max(1))
        .collect();
    chosen.dedup();
    if let Some(&(decision_frame, _, _)) = decisions.first()
        && let Some(index) = frames
            .iter()
            .position(|(t, _)| frame_of_time.get(t) == Some(&decision_frame))
        && !chosen.contains(&index)
        && let Some(nearest) = (0..chosen.len()).min_by_key(|&i| chosen[i].abs_diff(index))
    {
        chosen[nearest] = index;
        chosen.sort_unstable();
    }
    chosen
}

/// Averages the frame down into a `width × height` thumbnail at (x0, y0) of the pixmap.
fn paste_thumbnail(
    pixmap: &mut Pixmap,
    frame: &hri_perception::Frame,
    x0: u32,
    y0: u32,
    width: u32,
    height: u32,
) {
    let stride = pixmap.width() as usize;
    let data = pixmap.data_mut();
    let (fw, fh) = (frame.width as usize, frame.height as usize);
    for ty in 0..height as usize {
        let (sy0, sy1) = (
            ty * fh / height as usize,
            ((ty + 1) * fh / height as usize)
                .max(ty * fh / height as usize + 1)
                .min(fh),
        );
        for tx in 0..width as usize {
            let (sx0, sx1) = (
                tx * fw / width as usize,
                ((tx + 1) * fw / width as usize)
                    .max(tx * fw / width as usize + 1)
                    .min(fw),
            );
            let mut sum = [0u32; 3];
            let mut count = 0u32;
            for sy in sy0..sy1 {
                for sx in sx0..sx1 {
                    let at = (sy * fw + sx) * 3;
                    for (c, value) in sum.iter_mut().enumerate() {
                        *value += u32::from(frame.rgb.get(at + c).copied().unwrap_or(0));
                    }
                    count += 1;
                }
            }
            let at = ((y0 as usize + ty) * stride + x0 as usize + tx) * 4;
            if let Some(pixel) = data.get_mut(at..at + 4) {
                for c in 0..3 {
                    pixel[c] = (sum[c] / count.max(1)) as u8;
                }
                pixel[3] = 255;
            }
        }
    }
}

/// The truth's boxes (dashed; magenta for a person with intent at that frame) and the intent
/// node's tracks (the track's colour, red once decided) over one thumbnail.
fn annotate_thumbnail(
    svg: &mut String,
    case: &RecordedCase,
    time_ns: u64,
    frame: u64,
    [x0, y0]: [u32; 2],
    scale: f64,
) {
    // Boxes are clipped to the thumbnail: a person close to the camera overflows the frame.
    let (right, bottom) = (
        f64::from(x0) + f64::from(THUMB_WIDTH),
        f64::from(y0) + f64::from(case.case.camera.height) * scale,
    );
    let rect = |b: [f64; 4]| {
        let x = (f64::from(x0) + b[0] * scale).clamp(f64::from(x0), right);
        let y = (f64::from(y0) + b[1] * scale).clamp(f64::from(y0), bottom);
        let x1 = (f64::from(x0) + (b[0] + b[2]) * scale).clamp(f64::from(x0), right);
        let y1 = (f64::from(y0) + (b[1] + b[3]) * scale).clamp(f64::from(y0), bottom);
        (x, y, x1 - x, y1 - y)
    };
    if let Some(truth) = case.truth.get(&time_ns) {
        for person in &truth.people {
            let Some(bbox) = person.truth.bbox else {
                continue;
            };
            let (x, y, w, h) = rect(bbox);
            let colour = if person.label == 1 {
                "#d0208f"
            } else {
                "#777777"
            };
            let _ = writeln!(
                svg,
                "<rect x=\"{x:.1}\" y=\"{y:.1}\" width=\"{w:.1}\" height=\"{h:.1}\" fill=\"none\" stroke=\"{colour}\" stroke-width=\"1.2\" stroke-dasharray=\"4 3\"/><text x=\"{x:.1}\" y=\"{:.1}\" font-size=\"10\" fill=\"{colour}\">person {}{}</text>",
                y + h - 3.0,
                person.id,
                if person.label == 1 { " · intent" } else { "" }
            );
        }
    }
    if let Some(intent) = case.intent.get(&frame) {
        for track in &intent.tracks {
            let b = track.bbox.map(f64::from);
            let (x, y, w, h) = rect(b);
            let colour = if track.decided {
                "#e00000"
            } else {
                PALETTE[track.track_id as usize % PALETTE.len()]
            };
            let probability = track
                .probability
                .map_or("warm-up".to_owned(), |p| format!("{p:.2}"));
            let _ = writeln!(
                svg,
                "<rect x=\"{x:.1}\" y=\"{y:.1}\" width=\"{w:.1}\" height=\"{h:.1}\" fill=\"none\" stroke=\"{colour}\" stroke-width=\"{}\"/><rect x=\"{x:.1}\" y=\"{:.1}\" width=\"{:.1}\" height=\"13\" fill=\"{colour}\"/><text x=\"{:.1}\" y=\"{:.1}\" font-size=\"10\" fill=\"white\">track {} · {probability}{}</text>",
                if track.decided { 2.5 } else { 1.5 },
                (y - 13.0).max(f64::from(y0)),
                if track.decided { 118.0 } else { 92.0 },
                x + 2.0,
                (y - 3.0).max(f64::from(y0) + 10.0),
                track.track_id,
                if track.decided { " · decided" } else { "" }
            );
        }
    }
}

/// The chart's plotting area: where time and probability map to.
struct Area {
    x0: f64,
    y0: f64,
    w: f64,
    h: f64,
    /// The case's duration, s: the right edge.
    end: f64,
}

impl Area {
    fn x(&self, t: f64) -> f64 {
        self.x0 + (t / self.end).clamp(0.0, 1.0) * self.w
    }

    fn y(&self, p: f64) -> f64 {
        self.y0 + (1.0 - p.clamp(0.0, 1.0)) * self.h
    }
}

/// The probability of every track over the case, τ, each intending person's onset window and
/// the decisions, in the box at `origin` of `size`.
fn chart(
    svg: &mut String,
    case: &RecordedCase,
    decisions: &[Decision],
    thumb_times: &[f64],
    time_of: &dyn Fn(u64) -> f64,
    origin: [f64; 2],
    size: [f64; 2],
) {
    let [left, right, top, bottom] = CHART_PAD;
    let area = Area {
        x0: origin[0] + left,
        y0: origin[1] + top,
        w: size[0] - left - right,
        h: size[1] - top - bottom,
        end: case.case.duration.max(1e-6),
    };
    let (x0, y0, w, h) = (area.x0, area.y0, area.w, area.h);
    let _ = writeln!(
        svg,
        "<rect x=\"{x0:.1}\" y=\"{y0:.1}\" width=\"{w:.1}\" height=\"{h:.1}\" fill=\"#fafafa\" stroke=\"#999\"/>"
    );
    onset_windows_and_tau(svg, case, &area);
    probabilities(svg, case, time_of, origin, &area);
    for &(frame, track, p) in decisions {
        let t = time_of(frame);
        let _ = writeln!(
            svg,
            "<line x1=\"{:.1}\" y1=\"{y0:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke=\"#e00000\" stroke-width=\"1.5\"/><circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"4\" fill=\"#e00000\"/><text x=\"{:.1}\" y=\"{:.1}\" font-size=\"11\" fill=\"#e00000\">decision, track {track}, {t:.2} s</text>",
            area.x(t),
            area.x(t),
            y0 + h,
            area.x(t),
            area.y(p),
            area.x(t) + 4.0,
            y0 + h - 6.0
        );
    }
    axes(svg, thumb_times, origin, &area);
}

/// Each intending person's onset window (from the truth's onset and arrival) and τ.
fn onset_windows_and_tau(svg: &mut String, case: &RecordedCase, area: &Area) {
    let (x0, y0, w, h, end) = (area.x0, area.y0, area.w, area.h, area.end);
    // Onset windows, from the truth's onset and arrival of each intending person.
    let mut windows: BTreeMap<u32, (f64, Option<f64>)> = BTreeMap::new();
    for message in case.truth.values() {
        for person in &message.people {
            if let (true, Some(onset)) = (person.intends, person.onset) {
                windows.insert(person.id, (onset, person.arrival));
            }
        }
    }
    let (early, late) = case.case.criteria.onset_window;
    for (id, (onset, arrival)) in &windows {
        let start = onset + early;
        let stop = late.resolve(*onset, *arrival, end);
        let _ = writeln!(
            svg,
            "<rect x=\"{:.1}\" y=\"{y0:.1}\" width=\"{:.1}\" height=\"{h:.1}\" fill=\"#2ca02c\" fill-opacity=\"0.15\"/><line x1=\"{:.1}\" y1=\"{y0:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke=\"#2ca02c\" stroke-dasharray=\"5 3\"/><text x=\"{:.1}\" y=\"{:.1}\" font-size=\"11\" fill=\"#1a7a1a\">person {id}: onset {onset:.2} s, window [{start:.2}, {stop:.2}] s</text>",
            area.x(start),
            (area.x(stop) - area.x(start)).max(1.0),
            area.x(*onset),
            area.x(*onset),
            y0 + h,
            area.x(start) + 3.0,
            y0 + 13.0
        );
    }
    // τ.
    if let Some(message) = case.intent.values().next() {
        let tau = message.tau;
        let _ = writeln!(
            svg,
            "<line x1=\"{x0:.1}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke=\"#555\" stroke-dasharray=\"2 3\"/><text x=\"{:.1}\" y=\"{:.1}\" font-size=\"11\" fill=\"#555\" text-anchor=\"end\">τ = {tau}</text>",
            area.y(tau),
            x0 + w,
            area.y(tau),
            x0 + w - 4.0,
            area.y(tau) - 4.0
        );
    }
}

/// Each track's probability, a polyline broken where the track has none, and their legend.
fn probabilities(
    svg: &mut String,
    case: &RecordedCase,
    time_of: &dyn Fn(u64) -> f64,
    origin: [f64; 2],
    area: &Area,
) {
    let (y0, h) = (area.y0, area.h);
    let mut series: BTreeMap<u32, Vec<Vec<(f64, f64)>>> = BTreeMap::new();
    let mut last_frame: BTreeMap<u32, u64> = BTreeMap::new();
    for (&frame, message) in &case.intent {
        for track in &message.tracks {
            let Some(p) = track.probability else {
                continue;
            };
            let runs = series.entry(track.track_id).or_default();
            let contiguous = last_frame.get(&track.track_id) == Some(&(frame.wrapping_sub(1)));
            if !contiguous || runs.is_empty() {
                runs.push(Vec::new());
            }
            if let Some(run) = runs.last_mut() {
                run.push((area.x(time_of(frame)), area.y(p)));
            }
            last_frame.insert(track.track_id, frame);
        }
    }
    for (id, runs) in &series {
        let colour = PALETTE[*id as usize % PALETTE.len()];
        for run in runs {
            let points: String = run
                .iter()
                .map(|(px, py)| format!("{px:.1},{py:.1} "))
                .collect();
            let _ = writeln!(
                svg,
                "<polyline points=\"{points}\" fill=\"none\" stroke=\"{colour}\" stroke-width=\"1.8\"/>"
            );
        }
    }
    let legend: String = series
        .keys()
        .enumerate()
        .map(|(i, id)| {
            format!(
                "<text x=\"{:.1}\" y=\"{:.1}\" font-size=\"11\" fill=\"{}\">track {id}</text>",
                origin[0] + i as f64 * 60.0,
                y0 + h + 29.0,
                PALETTE[*id as usize % PALETTE.len()]
            )
        })
        .collect();
    svg.push_str(&legend);
}

/// Whole seconds along the bottom, the thumbnails' numbers along the top, the axis labels.
fn axes(svg: &mut String, thumb_times: &[f64], origin: [f64; 2], area: &Area) {
    let (x0, y0, w, h, end) = (area.x0, area.y0, area.w, area.h, area.end);
    // Whole seconds on the time axis.
    for second in 0..=end.floor() as u32 {
        let t = f64::from(second);
        let _ = writeln!(
            svg,
            "<line x1=\"{:.1}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke=\"#333\"/><text x=\"{:.1}\" y=\"{:.1}\" font-size=\"10\" text-anchor=\"middle\">{second}</text>",
            area.x(t),
            y0 + h,
            area.x(t),
            y0 + h + 4.0,
            area.x(t),
            y0 + h + 15.0
        );
    }
    // The thumbnails' times, numbered as their captions, along the top.
    for (i, &t) in thumb_times.iter().enumerate() {
        let _ = writeln!(
            svg,
            "<line x1=\"{:.1}\" y1=\"{y0:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke=\"#333\"/><text x=\"{:.1}\" y=\"{:.1}\" font-size=\"10\" text-anchor=\"middle\">{}</text>",
            area.x(t),
            area.x(t),
            y0 - 4.0,
            area.x(t),
            y0 - 6.0,
            i + 1
        );
    }
    let _ = writeln!(
        svg,
        "<text x=\"{:.1}\" y=\"{:.1}\" font-size=\"11\" text-anchor=\"middle\">time, s (the numbers along the top: the frames above)</text><text x=\"{:.1}\" y=\"{:.1}\" font-size=\"11\" text-anchor=\"end\">1</text><text x=\"{:.1}\" y=\"{:.1}\" font-size=\"11\" text-anchor=\"end\">0</text><text x=\"{:.1}\" y=\"{:.1}\" font-size=\"11\" transform=\"rotate(-90 {:.1} {:.1})\" text-anchor=\"middle\">P(intent)</text>",
        x0 + w / 2.0,
        y0 + h + 29.0,
        x0 - 4.0,
        y0 + 4.0,
        x0 - 4.0,
        y0 + h,
        origin[0] + 12.0,
        y0 + h / 2.0,
        origin[0] + 12.0,
        y0 + h / 2.0
    );
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;

    #[test]
    fn frames_spread_over_the_case_and_take_in_the_first_decision() {
        let frame = hri_perception::Frame::from_rgb(2, 2, vec![0; 12]).unwrap();
        let frames: Vec<(u64, &hri_perception::Frame)> =
            (0..100u64).map(|i| (i * 10, &frame)).collect();
        let frame_of_time: BTreeMap<u64, u64> = (0..100u64).map(|i| (i * 10, i)).collect();
        let spread = choose_frames(&frames, &frame_of_time, &[]);
        assert_eq!(spread, vec![0, 14, 28, 42, 56, 70, 84, 99]);
        let with = choose_frames(&frames, &frame_of_time, &[(50, 1, 0.9)]);
        assert_eq!(with, vec![0, 14, 28, 42, 50, 70, 84, 99]);
    }
}
