//! The canonical writer: a [`Recording`] as a SteerTune recording file, saved atomically.

use std::io::{self, Write};
use std::path::Path;

use crate::data::atomic::atomic_write;
use crate::data::recording::{DataError, Recording};
use crate::data::schema::{FORMAT_KEY, FORMAT_VERSION, G};

/// A channel's samples and the conversion from SI to the file's unit.
type OutColumn<'a> = (&'a [f64], fn(f64) -> f64);

/// Writes `rec` as a canonical file: the format line, metadata in order, the
/// header `time_s,speed_kmh,steer_angle_deg[,steer_torque_nm],lat_acc_g[,yaw_rate_dps],extras…`
/// and one row per sample. Numbers use Rust's shortest round-trip formatting,
/// so reading the output back reproduces `rec` up to the unit conversions.
/// The caller should [`Recording::validate`] first (as [`write_recording`] does).
pub fn write_canonical<W: Write>(rec: &Recording, mut out: W) -> io::Result<()> {
    writeln!(out, "# {FORMAT_KEY}: {FORMAT_VERSION}")?;
    for (key, value) in &rec.metadata {
        if key == FORMAT_KEY {
            continue;
        }
        if value.is_empty() {
            writeln!(out, "# {key}:")?;
        } else {
            writeln!(out, "# {key}: {value}")?;
        }
    }

    let mut names: Vec<&str> = vec!["time_s", "speed_kmh", "steer_angle_deg"];
    let mut columns: Vec<OutColumn> = vec![(&rec.time_s, |v| v), (&rec.speed_mps, |v| v * 3.6), (&rec.steer_angle_rad, f64::to_degrees)];
    if let Some(torque) = &rec.steer_torque_nm {
        names.push("steer_torque_nm");
        columns.push((torque, |v| v));
    }
    if let Some(ay) = &rec.lat_acc_mps2 {
        names.push("lat_acc_g");
        columns.push((ay, |v| v / G));
    }
    if let Some(yaw) = &rec.yaw_rate_radps {
        names.push("yaw_rate_dps");
        columns.push((yaw, f64::to_degrees));
    }
    for (name, values) in &rec.extra {
        names.push(name);
        columns.push((values, |v| v));
    }

    // The csv writer quotes extra names that contain commas or quotes.
    let mut header = csv::WriterBuilder::new().terminator(csv::Terminator::Any(b'\n')).from_writer(Vec::new());
    header.write_record(&names).map_err(io::Error::other)?;
    out.write_all(&header.into_inner().map_err(|e| io::Error::other(e.to_string()))?)?;

    let mut row = String::new();
    for i in 0..rec.len() {
        row.clear();
        for (c, (values, convert)) in columns.iter().enumerate() {
            if c > 0 {
                row.push(',');
            }
            let v = values.get(i).copied().unwrap_or(f64::NAN);
            // `{}` on f64 is the shortest text that parses back to the same value.
            let _ = std::fmt::Write::write_fmt(&mut row, format_args!("{}", convert(v)));
        }
        row.push('\n');
        out.write_all(row.as_bytes())?;
    }
    out.flush()
}

/// The canonical file text for `rec` (see [`write_canonical`]).
pub fn recording_to_csv_string(rec: &Recording) -> String {
    let mut buf = Vec::new();
    // Writing to a Vec cannot fail and every piece is valid UTF-8.
    let _ = write_canonical(rec, &mut buf);
    String::from_utf8_lossy(&buf).into_owned()
}

/// Validates `rec` and saves it atomically as a canonical file at `path`.
pub fn write_recording(rec: &Recording, path: &Path) -> Result<(), DataError> {
    rec.validate()?;
    // Values finite in SI can still overflow in the file's units (m/s -> km/h).
    let overflow = |name: &str, values: &[f64], convert: fn(f64) -> f64| {
        values
            .iter()
            .position(|&v| !convert(v).is_finite())
            .map(|i| DataError::in_file(&rec.source, format!("sample {} of {name} is too large to store", i + 1)))
    };
    let checks = [
        overflow("speed_mps", &rec.speed_mps, |v| v * 3.6),
        overflow("steer_angle_rad", &rec.steer_angle_rad, f64::to_degrees),
        overflow("yaw_rate_radps", rec.yaw_rate_radps.as_deref().unwrap_or(&[]), f64::to_degrees),
    ];
    if let Some(err) = checks.into_iter().flatten().next() {
        return Err(err);
    }
    let text = recording_to_csv_string(rec);
    atomic_write(path, text.as_bytes()).map_err(|e| DataError::io(path.display().to_string(), "write", e))
}
