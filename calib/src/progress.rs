//! The progress line on stderr. A terminal gets one line rewritten in place; a log (stderr redirected) gets a
//! plain line at most every few seconds, so a run of minutes leaves a readable trace instead of thousands of
//! carriage returns.

use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

use rockdem::lab::Progress;

/// Often enough to look live, rarely enough not to slow the run down with terminal writes.
const TERMINAL_EVERY: Duration = Duration::from_millis(200);
const LOG_EVERY: Duration = Duration::from_secs(5);

pub struct ProgressLine {
    terminal: bool,
    last_shown: Option<Instant>,
    /// The latest state, not yet shown.
    pending: Option<String>,
    /// A terminal line is being rewritten and needs a newline before anything else is printed.
    open: bool,
    /// Length of the line on screen, so a shorter one can blank its tail.
    shown_len: usize,
}

impl ProgressLine {
    pub fn stderr() -> Self {
        ProgressLine {
            terminal: std::io::stderr().is_terminal(),
            last_shown: None,
            pending: None,
            open: false,
            shown_len: 0,
        }
    }

    /// A line of its own (a stage starting or ending), after closing the line being rewritten.
    pub fn note(&mut self, text: &str) {
        self.finish();
        write_stderr(&format!("{text}\n"));
    }

    pub fn update(&mut self, text: String) {
        let every = if self.terminal {
            TERMINAL_EVERY
        } else {
            LOG_EVERY
        };
        self.pending = Some(text);
        let due = match self.last_shown {
            Some(t) => t.elapsed() >= every,
            None => true,
        };
        if due {
            self.show();
        }
    }

    /// Ends the current line with its latest state, so the final numbers of a test stay on screen.
    pub fn finish(&mut self) {
        self.show();
        if self.open {
            write_stderr("\n");
            self.open = false;
        }
        self.last_shown = None;
        self.shown_len = 0;
    }

    fn show(&mut self) {
        let Some(text) = self.pending.take() else {
            return;
        };
        if self.terminal {
            let width = self.shown_len;
            write_stderr(&format!("\r{text:<width$}"));
            self.shown_len = text.len();
            self.open = true;
        } else {
            write_stderr(&format!("{text}\n"));
        }
        self.last_shown = Some(Instant::now());
    }
}

/// Progress is a courtesy: a closed stderr must not stop the run, so write errors are ignored.
fn write_stderr(text: &str) {
    let mut err = std::io::stderr().lock();
    let _ = err.write_all(text.as_bytes());
    let _ = err.flush();
}

/// `ucs: step 12000  strain 0.31%  stress 4.12 MPa  peak 4.12 MPa`
pub fn describe(label: &str, p: &Progress) -> String {
    format!(
        "{label}: step {}  strain {:.2}%  stress {:.2} MPa  peak {:.2} MPa",
        p.step,
        100.0 * p.strain,
        p.stress / 1e6,
        p.peak / 1e6
    )
}

/// `shear jsc 1 MPa: step 12000  displacement 0.31 mm  shear stress 0.52 MPa  peak 0.60 MPa`: the shear test
/// reports its displacement [m] where the others report strain.
pub fn describe_shear(label: &str, p: &Progress) -> String {
    format!(
        "{label}: step {}  displacement {:.3} mm  shear stress {:.3} MPa  peak {:.3} MPa",
        p.step,
        1e3 * p.strain,
        p.stress / 1e6,
        p.peak / 1e6
    )
}
