//! `report.html` in a real browser: a failing run (the never-on reference detector on a short
//! approach) and its comparison with itself are opened in headless Chromium (Debian's
//! package, which `scripts/setup` installs); the rendered page must hold its plots and the
//! link to the failing case's MCAP trace, and draw more than a blank page. Needs what
//! `scripts/setup` installs.

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

use std::path::{Path, PathBuf};
use std::process::Command;

const SHORT: &str = r#"name = "html-walk"
seed = 21
duration = 4.0
[criteria]
onset_window = [-1.0, "arrival"]
response_within = "arrival+0.5"
[[person]]
start = { x = 4.5, y = 0.2, heading = 180 }
intent_from = 1
[[person.action]]
look = { at = "robot" }
[[person.action]]
walk = { to = [[2.2, 0.0]], speed = 1.0 }
"#;

fn bench(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_hri-bench"))
        .args(args)
        .current_dir(
            std::env::var("CARGO_MANIFEST_DIR")
                .expect("cargo sets CARGO_MANIFEST_DIR when it runs a test"),
        )
        .output()
        .unwrap()
}

/// Chromium's rendered DOM of `page`, and a screenshot of it.
fn render(page: &Path, screenshot: &Path) -> String {
    let chromium = ["/usr/bin/chromium", "/usr/bin/chromium-browser"]
        .into_iter()
        .find(|p| Path::new(p).is_file())
        .expect("no Chromium: scripts/setup installs Debian's chromium package");
    let profile = page.with_extension("profile");
    // The flags that keep a headless Chromium off the network (this machine has none).
    let common = [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--window-size=1200,2400",
    ];
    let url = format!("file://{}", page.display());
    let dom = Command::new(chromium)
        .args(common)
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg("--dump-dom")
        .arg(&url)
        .output()
        .unwrap();
    assert!(
        dom.status.success(),
        "{}",
        String::from_utf8_lossy(&dom.stderr)
    );
    let shot = Command::new(chromium)
        .args(common)
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("--screenshot={}", screenshot.display()))
        .arg(&url)
        .output()
        .unwrap();
    assert!(
        shot.status.success(),
        "{}",
        String::from_utf8_lossy(&shot.stderr)
    );
    String::from_utf8(dom.stdout).unwrap()
}

/// The share of a PNG's pixels that are not white.
fn ink(png: &Path) -> f64 {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(png).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buffer = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buffer).unwrap();
    let channels = info.color_type.samples();
    let pixels = &buffer[..info.buffer_size()];
    let inked = pixels
        .chunks(channels)
        .filter(|p| p.iter().take(3).any(|&c| c < 200))
        .count();
    inked as f64 / (pixels.len() / channels) as f64
}

#[test]
fn the_report_renders_its_plots_and_trace_links_in_chromium() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("report-html");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let scenario = dir.join("walk.toml");
    std::fs::write(&scenario, SHORT).unwrap();
    let fixtures = dir.join("fixtures");
    assert!(
        bench(&["fixtures", fixtures.to_str().unwrap()])
            .status
            .success()
    );
    let report = dir.join("run");
    let run = bench(&[
        "run",
        scenario.to_str().unwrap(),
        "--model",
        fixtures.join("never-on.onnx").to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ]);
    assert!(!run.status.success(), "never-on passed an approach");
    let page = report.join("report.html");
    let html = std::fs::read_to_string(&page).unwrap();
    // Self-contained: nothing is loaded from elsewhere (the SVG namespace URI is a name).
    for fetch in [
        "src=\"http",
        "href=\"http",
        "url(http",
        "@import",
        "<script src",
        "<link",
    ] {
        assert!(!html.contains(fetch), "the page fetches something: {fetch}");
    }

    let dom = render(&page, &dir.join("run.png"));
    assert!(
        dom.matches("<svg class=\"plot").count() >= 2,
        "plots missing: {dom}"
    );
    assert!(
        dom.contains("class=\"plot probability\""),
        "no probability plot"
    );
    assert!(dom.contains("html-walk"), "the failing case is not shown");
    let link = "href=\"failed-trace-html-walk.mcap\"";
    assert!(dom.contains(link), "no link to the trace: {dom}");
    assert!(
        report.join("failed-trace-html-walk.mcap").is_file(),
        "the link points nowhere"
    );
    assert!(dom.contains("id=\"summary\"") && dom.contains("id=\"scripts\""));
    let drawn = ink(&dir.join("run.png"));
    assert!(drawn > 0.01, "the page rendered almost blank ({drawn})");

    // The comparison of the run with itself: its own page, no regression.
    let compared = dir.join("compare");
    let compare = bench(&[
        "compare",
        report.to_str().unwrap(),
        report.to_str().unwrap(),
        "--report",
        compared.to_str().unwrap(),
    ]);
    assert!(
        compare.status.success(),
        "{}",
        String::from_utf8_lossy(&compare.stderr)
    );
    let dom = render(&compared.join("report.html"), &dir.join("compare.png"));
    assert!(dom.contains("id=\"metrics\"") && dom.contains("no significant regression"));
    assert!(dom.contains("<svg class=\"plot"));
}
