//! The canonical SteerTune recording CSV (MODEL.md §13): reader, writer, and the
//! line/field tokenizer and row engine the logger importers share.
//!
//! ```text
//! # steertune-recording: 1
//! # car: Toyota Avensis
//! time_s,speed_kmh,steer_angle_deg,steer_torque_nm,lat_acc_g
//! 0.00,49.8,0.4,0.03,0.002
//! ```
//!
//! Lines are split by hand rather than with the `csv` crate's reader because
//! every message must name the *physical* line, blank lines must be counted
//! rather than silently skipped, and invalid UTF-8 must be pinned to its line.
//! Quoted fields (with `""` escapes) are supported on a single line.

mod reader;
pub(super) mod rows;
#[cfg(test)]
pub(super) mod tests;
mod writer;

pub use reader::parse_canonical;
pub use writer::{recording_to_csv_string, write_canonical, write_recording};
