//! End-to-end: `hri-bench check` passes the README's example script, and warns (non-zero with
//! `--deny-warnings`) on scripts a constant detector passes: one written as a first try from
//! the template (intent from the first action, the person in view from their onset) and a
//! shipped script whose onset window was widened until it cannot fail, which `run` refuses.

#![allow(clippy::unwrap_used)] // a panic is how a test reports failure

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn package_dir() -> PathBuf {
    std::env::var_os("CARGO_MANIFEST_DIR")
        .expect("cargo sets CARGO_MANIFEST_DIR when it runs a test")
        .into()
}

fn check(path: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hri-bench"))
        .arg("check")
        .arg(path)
        .args(["--variants", "4", "--deny-warnings"])
        .current_dir(package_dir())
        .output()
        .unwrap()
}

#[test]
fn check_passes_the_readme_example_and_warns_on_scripts_a_constant_passes() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("cli_check");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let readme = std::fs::read_to_string(package_dir().join("README.md")).unwrap();
    let example = readme
        .split("```toml\n")
        .nth(1)
        .and_then(|rest| rest.split("```").next())
        .unwrap();
    let example_file = dir.join("my-approach.toml");
    std::fs::write(&example_file, example).unwrap();
    let output = check(&example_file);
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(stdout.starts_with("ok "), "{stdout}");

    // A first script: intent from the first action, in view from the onset on.
    let first = dir.join("first.toml");
    std::fs::write(
        &first,
        r#"name = "first"
seed = 3
duration = 8.0
[[person]]
start = { x = 5.0, y = 0.0, heading = 180 }
intent_from = 1
[[person.action]]
look = { at = "robot" }
[[person.action]]
walk = { to = [[1.5, 0.0]], speed = 1.0 }
"#,
    )
    .unwrap();
    let output = check(&first);
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(!output.status.success(), "{stdout}");
    assert!(stdout.contains("an always-on detector passes"), "{stdout}");

    // A shipped script with an onset window that no decision can miss.
    let shipped = std::fs::read_to_string(
        package_dir().join("scenarios/suites/library/direct-approach.toml"),
    )
    .unwrap();
    let widened = dir.join("widened.toml");
    let mut text: String = shipped
        .lines()
        .filter(|line| !line.trim_start().starts_with("onset_window"))
        .collect::<Vec<_>>()
        .join("\n");
    text = text.replacen("[criteria]", "[criteria]\nonset_window = [-50, 11.5]", 1);
    assert!(
        text.contains("onset_window = [-50"),
        "no [criteria] table in the script"
    );
    std::fs::write(&widened, text).unwrap();
    let output = check(&widened);
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(!output.status.success(), "{stdout}");
    assert!(stdout.contains("an always-on detector passes"), "{stdout}");

    // `run` refuses it before anything runs, naming the file and the bound past the arrival.
    let report = dir.join("widened-report");
    let output = Command::new(env!("CARGO_BIN_EXE_hri-bench"))
        .arg("run")
        .arg(&widened)
        .args(["--variants", "1", "--report"])
        .arg(&report)
        .current_dir(package_dir())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "{stderr}");
    assert!(
        stderr.contains("widened.toml")
            && stderr.contains("unable to judge a detector")
            && stderr.contains("after arriving"),
        "{stderr}"
    );
    assert!(!report.join("report.json").exists(), "it ran: {stderr}");
}
