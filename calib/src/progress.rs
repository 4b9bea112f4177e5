//! The progress line on stderr. A terminal gets one line rewritten in place; a log (stderr redirected) gets a
//! plain line at most every few seconds, so a run of minutes leaves a readable trace instead of thousands of
//! carriage returns. The same callback saves VTK frames of the running test when asked (`--vtk`).

use std::collections::BTreeMap;
use std::io::{IsTerminal, Write};
use std::path::PathBuf;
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
    frames: Option<Frames>,
}

/// Every `every`-th progress point of each test saved as a VTK frame in `dir`, with a `.pvd` series per test
/// rewritten after each frame, so a run killed midway leaves a series ParaView opens.
struct Frames {
    dir: PathBuf,
    every: u64,
    /// By test label: points seen, and the frames written (simulated time, file name).
    series: BTreeMap<String, (u64, Vec<(f64, String)>)>,
}

impl Frames {
    fn record(&mut self, label: &str, p: &Progress) -> rockdem::Result<()> {
        let name = file_stem(label);
        let (seen, frames) = self.series.entry(name.clone()).or_default();
        *seen += 1;
        if (*seen - 1) % self.every != 0 {
            return Ok(());
        }
        let file = format!("{name}_{:05}.vtu", frames.len());
        p.world.write_vtk(&self.dir.join(&file))?;
        frames.push((p.world.time(), file));
        rockdem::vtk::write_series(&self.dir.join(format!("{name}.pvd")), frames)
    }
}

/// A test label as a file name: `shear jsc 1 MPa` -> `shear_jsc_1_mpa`.
fn file_stem(label: &str) -> String {
    let words: Vec<String> = label
        .split(|c: char| !c.is_ascii_alphanumeric() && c != '.')
        .filter(|w| !w.is_empty())
        .map(str::to_ascii_lowercase)
        .collect();
    words.join("_")
}

impl ProgressLine {
    pub fn stderr() -> Self {
        ProgressLine {
            terminal: std::io::stderr().is_terminal(),
            last_shown: None,
            pending: None,
            open: false,
            shown_len: 0,
            frames: None,
        }
    }

    /// Saves every `every`-th progress point of each test as a VTK frame in `dir` (which must exist).
    pub fn with_frames(self, dir: PathBuf, every: u64) -> Self {
        ProgressLine {
            frames: Some(Frames {
                dir,
                every: every.max(1),
                series: BTreeMap::new(),
            }),
            ..self
        }
    }

    /// Shows `label`'s progress `p` (its text made by `describe`), and saves a frame of it where asked. A frame
    /// that cannot be written stops the frames with a note, not the test.
    pub fn point(&mut self, label: &str, p: &Progress, describe: fn(&str, &Progress) -> String) {
        if let Some(frames) = &mut self.frames {
            if let Err(e) = frames.record(label, p) {
                self.frames = None;
                self.note(&format!("vtk: {e}; no more frames"));
            }
        }
        self.update(describe(label, p));
    }

    /// A line of its own (a stage starting or ending), after closing the line being rewritten.
    pub fn note(&mut self, text: &str) {
        self.finish();
        write_stderr(&format!("{text}\n"));
    }

    fn update(&mut self, text: String) {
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
