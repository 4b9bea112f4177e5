//! Calibration of rockdem micro parameters against laboratory macro targets.
//!
//! [`calibrate`] fits micro parameters to macro targets (`calibrate --targets`); [`measure`] builds a specimen from a micro-parameter file and runs a virtual
//! lab test on it ([`joints`] the closure and direct shear tests of a jointed specimen); [`report`] turns the result into a table, CSV files and plots ([`plot`]); [`progress`]
//! keeps the user informed during a run that takes minutes.

pub mod calibrate;
pub mod joints;
pub mod measure;
pub mod plot;
pub mod progress;
pub mod report;

/// Why a command failed, split by who has to act: the user's input (exit code 2, like a usage error) or the
/// run itself (exit code 1).
#[derive(Debug, Clone, PartialEq)]
pub enum Failure {
    Input(String),
    Run(String),
}

impl Failure {
    pub fn exit_code(&self) -> u8 {
        match self {
            Failure::Input(_) => 2,
            Failure::Run(_) => 1,
        }
    }

    pub fn message(&self) -> &str {
        match self {
            Failure::Input(m) | Failure::Run(m) => m,
        }
    }
}
