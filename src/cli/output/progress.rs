//! Progress on long batch work (`study`, `optimize`, `simulate` sweeps, `simulate-road`,
//! `analyze`, `replay`): drawn on stderr, and only when stderr is a terminal, so `--json`,
//! `--csv` and anything piped or captured (tests, CI) never see a byte of it. Results stay on
//! stdout; a bar is cleared before they are printed. Every bar draws through [`bars`], which
//! the logger (main.rs) also writes through, so a log line lands above the bars, not inside one.

use std::io::IsTerminal as _;
use std::sync::OnceLock;
use std::time::Duration;

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressFinish, ProgressStyle};

/// How often a spinner redraws by itself (work that reports no steps still shows it is alive).
const TICK: Duration = Duration::from_millis(120);

/// Steps between updates of a bar moved from a per-step callback (an update costs about as
/// much as a thousand steps).
pub const EVERY_STEPS: u64 = 4096;

fn target() -> ProgressDrawTarget {
    if std::io::stderr().is_terminal() {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    }
}

/// The one set of bars and spinners on stderr, hidden when stderr is not a terminal.
pub fn bars() -> &'static MultiProgress {
    static BARS: OnceLock<MultiProgress> = OnceLock::new();
    BARS.get_or_init(|| MultiProgress::with_draw_target(target()))
}

/// A bar over `total` steps of `what` (e.g. "simulate-road"), with the elapsed time and an
/// estimate of what is left; move it with `set_position`.
pub fn bar(what: &str, total: u64) -> ProgressBar {
    let template = format!(
        "{{spinner}} {what} [{{elapsed_precise}}] {{bar:40}} {{percent:>3}}% of {{human_len}} steps ({{eta}} left)"
    );
    // Cleared when dropped too, so an error message does not follow a stale bar.
    let bar = bars().add(ProgressBar::new(total.max(1)).with_finish(ProgressFinish::AndClear));
    bar.set_style(
        ProgressStyle::with_template(&template).unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}

/// A spinner for work of unknown length: `what` and the phase set with `set_message`, with the
/// elapsed time.
pub fn spinner(what: &str) -> ProgressBar {
    let template = format!("{{spinner}} {what} [{{elapsed_precise}}] {{msg}}");
    let spinner = bars().add(ProgressBar::no_length().with_finish(ProgressFinish::AndClear));
    spinner.set_style(
        ProgressStyle::with_template(&template)
            .unwrap_or_else(|_| ProgressStyle::default_spinner()),
    );
    spinner.enable_steady_tick(TICK);
    spinner
}

#[cfg(test)]
mod tests {
    #[test]
    fn nothing_is_drawn_when_stderr_is_not_a_terminal() {
        use std::io::IsTerminal as _;
        if std::io::stderr().is_terminal() {
            return; // run by hand in a terminal: the bars draw, as they should
        }
        assert!(super::bar("x", 10).is_hidden());
        assert!(super::spinner("x").is_hidden());
    }
}
