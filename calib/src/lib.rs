//! Calibration of rockdem micro parameters against laboratory macro targets.
