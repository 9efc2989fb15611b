//! Progress bars as an observer of the steppers (the stepper knows nothing of them): indicatif
//! on stderr, shown only when stderr is a terminal, not `--quiet`, and the run has lasted more
//! than half a second.

use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle, WeakProgressBar};

use crate::integrate::Observer;

/// An ETA is shown once the bar has run this long and done this fraction: before, the rate
/// (and so the ETA) is dominated by start-up and reads hours for a run of seconds.
const ETA_AFTER: Duration = Duration::from_secs(2);
const ETA_FRACTION: f32 = 0.02;

/// The style of every bar: `LABEL [=====>   ] COUNT elapsed 0:12 eta 0:30`, the ETA only once
/// meaningful ([`ETA_AFTER`], [`ETA_FRACTION`]); `count` is the indicatif template of the
/// count (`{percent:>3}%`, `{pos}/{len} runs`).
fn style(count: &str) -> ProgressStyle {
    ProgressStyle::with_template(&format!(
        "{{prefix}} [{{bar:40}}] {count} elapsed {{elapsed}}{{eta_when}}"
    ))
    .unwrap_or_else(|_| ProgressStyle::default_bar())
    .with_key(
        "eta_when",
        |s: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
            if s.elapsed() >= ETA_AFTER && s.fraction() >= ETA_FRACTION {
                let eta = s.eta().as_secs();
                let _ = write!(w, " eta {}:{:02}", eta / 60, eta % 60);
            }
        },
    )
    .progress_chars("=> ")
}

/// Every live bar made here (weakly: a dropped bar leaves the list when the next is made), so
/// that [`clear_all`] can take them off the terminal from the interrupt handler's thread.
static BARS: Mutex<Vec<WeakProgressBar>> = Mutex::new(Vec::new());
/// Set by [`clear_all`]: no bar draws afterwards.
static CLEARED: AtomicBool = AtomicBool::new(false);

fn register(bar: &ProgressBar) {
    if let Ok(mut bars) = BARS.lock() {
        bars.retain(|b| b.upgrade().is_some());
        bars.push(bar.downgrade());
    }
}

/// Clear every bar from the terminal and keep them off it (they draw to a hidden target from
/// now on), so that a message written next starts on a clean line: called before the
/// interrupt message (SIGINT / SIGTERM), from the signal handler's thread while the bars may
/// still be advanced by the run.
pub fn clear_all() {
    CLEARED.store(true, Ordering::SeqCst);
    if let Ok(bars) = BARS.lock() {
        for bar in bars.iter().filter_map(WeakProgressBar::upgrade) {
            // under the bar's own lock: a draw from the run's thread comes before the clear
            // or finds the bar finished (drawn as nothing) and then hidden
            bar.finish_and_clear();
            bar.set_draw_target(ProgressDrawTarget::hidden());
        }
    }
}

/// A bar counting `total` items (sweep runs), labelled `label`, drawn on stderr from the start
/// when stderr is a terminal and not `quiet`, hidden otherwise.
pub fn counter(label: &str, unit: &str, total: u64, quiet: bool) -> ProgressBar {
    let target = if !quiet && !CLEARED.load(Ordering::SeqCst) && std::io::stderr().is_terminal() {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    };
    let bar = ProgressBar::with_draw_target(Some(total), target);
    bar.set_style(style(&format!("{{pos}}/{{len}} {unit}")));
    bar.set_prefix(label.to_owned());
    register(&bar);
    bar
}

/// A progress bar that appears after `delay` if enabled.
pub struct ProgressObserver {
    bar: ProgressBar,
    started: Instant,
    enabled: bool,
    shown: bool,
    delay: Duration,
}

impl ProgressObserver {
    /// A bar labelled `label`; `quiet` disables it, as does a stderr that is not a terminal.
    pub fn new(label: &str, quiet: bool) -> Self {
        let bar = ProgressBar::with_draw_target(Some(0), ProgressDrawTarget::hidden());
        bar.set_style(style("{percent:>3}%"));
        bar.set_prefix(label.to_owned());
        register(&bar);
        ProgressObserver {
            bar,
            started: Instant::now(),
            enabled: !quiet && std::io::stderr().is_terminal(),
            shown: false,
            delay: Duration::from_millis(500),
        }
    }

    /// Whether the bar will ever draw.
    pub fn enabled(&self) -> bool {
        self.enabled
    }

    /// Advance to `pos` of the total.
    pub fn set(&mut self, pos: u64) {
        if self.enabled && !self.shown && self.started.elapsed() > self.delay {
            if CLEARED.load(Ordering::SeqCst) {
                return;
            }
            self.bar.set_draw_target(ProgressDrawTarget::stderr());
            self.shown = true;
        }
        self.bar.set_position(pos);
    }

    /// Set the total.
    pub fn set_total(&mut self, total: u64) {
        self.bar.set_length(total);
    }

    /// Remove the bar.
    pub fn finish(&mut self) {
        self.bar.finish_and_clear();
    }
}

impl Observer for ProgressObserver {
    fn observe_init(&mut self, total_steps: usize) {
        self.set_total(total_steps as u64);
    }
    fn observe_step(&mut self, step: usize) {
        self.set(step as u64);
    }
    fn observe_final(&mut self) {
        self.finish();
    }
}

/// An observer that does nothing.
pub struct Silent;

impl Observer for Silent {}
