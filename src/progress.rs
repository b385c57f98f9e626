//! The one progress-bar style of the bench (indicatif, on stderr). Library functions that run
//! for more than a moment take a [`ProgressBar`]; pass [`ProgressBar::hidden`] for none.

pub use indicatif::ProgressBar;
use indicatif::ProgressStyle;

/// A bar of `len` steps labelled `what`, with the current item as its message and an ETA.
#[must_use]
pub fn bar(len: u64, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{{spinner}} {what} [{{bar:30}}] {{pos}}/{{len}} {{msg}} ({{elapsed}}, {{eta}} left)"
        ))
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}

/// A spinner for one long step of unknown length.
#[must_use]
pub fn spinner(what: &str) -> ProgressBar {
    let bar = ProgressBar::new_spinner();
    bar.set_style(
        ProgressStyle::with_template(&format!("{{spinner}} {what}… ({{elapsed}})"))
            .unwrap_or_else(|_| ProgressStyle::default_spinner()),
    );
    bar.enable_steady_tick(std::time::Duration::from_millis(200));
    bar
}

/// Says one line above `progress` on a terminal, or on stderr when the bar is hidden (no
/// terminal: a CI log still shows it).
pub fn say(progress: &ProgressBar, line: impl Into<String>) {
    let line = line.into();
    if progress.is_hidden() {
        eprintln!("{line}");
    } else {
        progress.println(line);
    }
}
