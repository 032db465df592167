//! One entry point for every input a measured car arrives in ([`import`]): the canonical CSV, an
//! AiM export or any other CSV, an ASAM MDF4 file, or a raw CAN log (candump / Vector ASC) with
//! its DBC. The source becomes a [`SignalSet`]; an explicit mapping (`--map`, `--mapping`) or the
//! proposal (`data::propose`) picks its channels; `build_recording` puts them on one time base;
//! the plausibility checks run on the result. What was chosen, how sure, and every warning come
//! back in [`Imported`].

use std::path::{Path, PathBuf};

use super::can;
use super::csv_format::parse_canonical;
use super::layout::{sniff_layout, LayoutKind};
use super::logger_csv::csv_signals;
use super::plausibility::{self, ChannelFacts, Warning};
use super::propose::propose;
use super::recording::{DataError, LoadReport, Recording};
use super::schema::{Quantity, META_CAR, META_TORQUE_SENSOR};
use super::signal_map::{channel_role, role_by_name, MappedChannel, SignalMapping, RAW_TORQUE};
use super::signals::SignalSet;
use super::time_base::{build_recording, build_table_recording};

/// How to read the inputs (the CLI's `--dbc/--map/--mapping/--invert/--car`).
#[derive(Clone, Debug, Default)]
pub struct ImportOptions {
    pub dbc: Option<PathBuf>,
    /// Further DBC files whose messages are added to `dbc`'s (the definitions of an assistance
    /// system's messages beside the car's own).
    pub more_dbc: Vec<PathBuf>,
    /// `CHANNEL=EXPR` pairs, applied over `mapping` and the proposal.
    pub maps: Vec<(String, String)>,
    pub mapping: Option<SignalMapping>,
    /// Channels or stems (`lat_acc`) whose sign to flip after mapping.
    pub invert: Vec<String>,
    pub car: Option<String>,
    /// Flip a channel whose sign the physics vote calls inverted beyond doubt
    /// (`plausibility::sure_inversion`), with a note saying so. The command line does by default
    /// (`--keep-sign` turns it off); the library's default keeps the file's sign and warns.
    pub fix_sign: bool,
    /// Use `mapping` (and `maps`) as they are: channels they leave out stay out instead of being
    /// proposed (the window's column-mapping dialog, where "(none)" is a choice).
    pub exact: bool,
}

impl ImportOptions {
    /// Parses `CHANNEL=EXPR`.
    pub fn parse_map(spec: &str) -> Result<(String, String), String> {
        let (c, e) = spec.split_once('=').ok_or_else(|| format!("--map {spec:?}: expected CHANNEL=EXPR"))?;
        let c = c.trim().to_ascii_lowercase();
        channel_role(&c)
            .ok_or_else(|| format!("--map {spec:?}: unknown channel {c:?}; use one of {}", super::signal_map::CHANNELS.join(", ")))?;
        Ok((c, e.trim().to_string()))
    }

    /// True when nothing beyond plain loading was asked.
    pub fn is_plain(&self) -> bool {
        self.dbc.is_none()
            && self.more_dbc.is_empty()
            && self.maps.is_empty()
            && self.mapping.is_none()
            && self.invert.is_empty()
            && self.car.is_none()
            && !self.fix_sign
            && !self.exact
    }
}

/// What kind of file an input is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum InputKind {
    Canonical,
    Csv,
    Mdf4,
    CanLog,
    /// A Racelogic VBOX file (`data::vbo`).
    Vbo,
    /// A MATLAB MAT-file, level 5 (`data::mat`).
    Mat,
}

impl InputKind {
    /// Whether the file's signals are chosen in the signal picker (named signals, each on its own
    /// clock) rather than a table's column-mapping dialog.
    pub fn has_signals(self) -> bool {
        match self {
            InputKind::CanLog | InputKind::Mdf4 | InputKind::Vbo | InputKind::Mat => true,
            InputKind::Canonical | InputKind::Csv => false,
        }
    }
}

/// One imported input.
#[derive(Clone, Debug)]
pub struct Imported {
    pub kind: InputKind,
    pub recording: Recording,
    /// The mapping used (empty for a canonical file).
    pub mapping: SignalMapping,
    /// Loader sentences (skipped lines, ignored frames, cut spans).
    pub notes: Vec<String>,
    pub warnings: Vec<Warning>,
    pub facts: Vec<ChannelFacts>,
    pub ignored_frames: usize,
    /// The raw signals, for a signal picker (CAN: a preview decode of every DBC signal).
    pub signals: Option<SignalSet>,
}

/// The `.dbc` files in the folder of `path`, in name order (a car's own and, beside it, the
/// definitions of an assistance system's messages); empty when there is none.
pub fn dbcs_next_to(path: &Path) -> Vec<PathBuf> {
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let Ok(entries) = std::fs::read_dir(dir) else { return Vec::new() };
    let mut found: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("dbc")) && p.is_file())
        .take(16)
        .collect();
    found.sort();
    found
}

/// What kind of input `bytes` are, without parsing them fully: the one place a format is
/// recognised (the CLI's and the window's imports both dispatch on it). MDF4 first, finalised
/// (`MDF     `) or not (`UnFinMF `): its binary magic cannot be mistaken; then a CAN log's line
/// format; everything else is a CSV (canonical or a logger's, told apart by `sniff_layout`).
pub fn sniff_kind(bytes: &[u8]) -> InputKind {
    if super::mdf4::is_mdf4(bytes) {
        InputKind::Mdf4
    } else if super::mat::is_mat(bytes) {
        InputKind::Mat
    } else if can::detect_format(bytes).is_some() {
        InputKind::CanLog
    } else if super::vbo::is_vbo(bytes) {
        InputKind::Vbo
    } else {
        InputKind::Csv
    }
}

/// `bytes` without a leading UTF-8 byte-order mark.
pub fn strip_bom(bytes: &[u8]) -> &[u8] {
    bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes)
}

/// Reads a file, naming it in the error.
fn read(path: &Path) -> Result<Vec<u8>, DataError> {
    super::bounded::read_bounded(path, super::bounded::MAX_RECORDING_BYTES, "a recording")
        .map_err(|e| DataError::io(path.display().to_string(), "read", e))
}

/// The inputs grouped into drives, in the order given: CAN logs whose frames span overlapping
/// times (at least half of the shorter one) are one drive on one clock, such as a car's bus log
/// and the log of the frames a driver-assistance computer sent beside it; every other input is a
/// drive of its own. A file that cannot be read stays alone (its import names the problem).
pub fn drives(paths: &[PathBuf]) -> Vec<Vec<PathBuf>> {
    let span = |p: &Path| -> Option<(f64, f64, can::logfile::LogFormat)> {
        let bytes = read(p).ok()?;
        if sniff_kind(&bytes) != InputKind::CanLog {
            return None;
        }
        let format = can::detect_format(&bytes)?;
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        can::for_each_frame(&bytes, "", |f| {
            lo = lo.min(f.time_s);
            hi = hi.max(f.time_s);
            true
        })
        .ok()?;
        (hi > lo).then_some((lo, hi, format))
    };
    // Each drive: its files and the span its CAN logs cover, and their format (logs of one drive
    // are read as one log, so they share a format).
    type Drive = (Vec<PathBuf>, Option<(f64, f64, can::logfile::LogFormat)>);
    let mut groups: Vec<Drive> = Vec::new();
    for p in paths {
        let s = span(p);
        let joins = s.and_then(|(a, b, f)| {
            groups.iter().position(|(_, g)| {
                g.is_some_and(|(c, d, gf)| {
                    let overlap = b.min(d) - a.max(c);
                    gf == f && overlap > 0.5 * (b - a).min(d - c)
                })
            })
        });
        match joins {
            Some(i) => {
                let g = &mut groups[i];
                g.0.push(p.clone());
                if let (Some((a, b, f)), Some((c, d, _))) = (s, g.1) {
                    g.1 = Some((a.min(c), b.max(d), f));
                }
            }
            None => groups.push((vec![p.clone()], s)),
        }
    }
    groups.into_iter().map(|(g, _)| g).collect()
}

/// Imports one drive: one input, or several CAN logs of one drive on one clock ([`drives`]),
/// decoded together into one recording (their frames read as one log), with a note naming them.
pub fn import_drive(paths: &[PathBuf], opts: &ImportOptions) -> Result<Imported, DataError> {
    match paths {
        [] => Err(DataError::in_file("", "no input given")),
        [one] => import(one, opts),
        many => {
            let mut bytes = Vec::new();
            let mut format = None;
            for p in many {
                let b = read(p)?;
                let this = can::detect_format(&b).ok_or_else(|| {
                    DataError::in_file(p.display().to_string(), "only CAN logs of one drive can be read together as one recording")
                })?;
                if let Some(first) = format.filter(|&f| f != this) {
                    return Err(DataError::in_file(
                        p.display().to_string(),
                        format!("the CAN logs of one drive read together must be of one format; this one is {this:?}, the first {first:?}"),
                    ));
                }
                format = Some(this);
                bytes.extend_from_slice(&b);
                // Text logs are read line by line; BLF files one after another (each its header).
                if this != can::logfile::LogFormat::Blf && !bytes.ends_with(b"\n") {
                    bytes.push(b'\n');
                }
            }
            let names: Vec<String> = many.iter().map(|p| p.display().to_string()).collect();
            let source = names.join(" + ");
            let mut imp = import_bytes(&bytes, &source, opts)?;
            imp.notes.insert(0, format!("one drive from {} CAN logs on one clock: {}", many.len(), names.join(", ")));
            Ok(imp)
        }
    }
}

/// Imports one input file.
pub fn import(path: &Path, opts: &ImportOptions) -> Result<Imported, DataError> {
    let bytes = read(path)?;
    import_bytes(&bytes, &path.display().to_string(), opts)
}

/// [`import`] on bytes already read (`source` names them in messages).
pub fn import_bytes(bytes: &[u8], source: &str, opts: &ImportOptions) -> Result<Imported, DataError> {
    // A text file's byte-order mark (Windows editors write one) is no part of its first line.
    let bytes = strip_bom(bytes);
    match sniff_kind(bytes) {
        InputKind::CanLog => {
            let dbc_path = opts.dbc.as_ref().ok_or_else(|| {
                DataError::in_file(source, "this is a raw CAN log; give the car's DBC file with --dbc FILE.dbc to decode it")
            })?;
            let mut db = can::Dbc::load(dbc_path)?;
            for more in &opts.more_dbc {
                db.merge(can::Dbc::load(more)?)?;
            }
            return import_can(bytes, source, &db, opts);
        }
        InputKind::Mdf4 => {
            let set = super::mdf4::read_mdf4(bytes, source)?;
            return finish(InputKind::Mdf4, set, opts, 0, None);
        }
        InputKind::Vbo => {
            let set = super::vbo::vbo_signals(bytes, source)?;
            return finish(InputKind::Vbo, set, opts, 0, None);
        }
        InputKind::Mat => {
            let set = super::mat::mat_signals(bytes, source)?;
            return finish(InputKind::Mat, set, opts, 0, None);
        }
        InputKind::Csv | InputKind::Canonical => {}
    }
    let layout = sniff_layout(bytes, source)?;
    // A CSV whose header merely contains `time_s` is canonical only if it parses as such or
    // carries the format line; otherwise it is a logger export like any other.
    let canonical = match layout.kind {
        LayoutKind::Canonical => match parse_canonical(bytes, source) {
            Ok(r) => Some(r),
            Err(e) if layout.marked => return Err(e),
            Err(_) => None,
        },
        _ => None,
    };
    if let Some(report) = canonical {
        let mut rec = report.recording;
        apply_inversions(&mut rec, opts)?;
        if let Some(car) = &opts.car {
            rec.set_meta(META_CAR, car);
        }
        let (warnings, facts) = plausibility::check(&rec);
        return Ok(Imported {
            kind: InputKind::Canonical,
            recording: rec,
            mapping: SignalMapping::default(),
            notes: report.warnings,
            warnings,
            facts,
            ignored_frames: 0,
            signals: None,
        });
    }
    // The time column the user named (`--map time_s=…`, the mapping), else the one named time.
    let given = given_mapping(opts);
    let set = csv_signals(bytes, source, given.get(Quantity::Time).map(|(_, e)| e))?;
    finish(InputKind::Csv, set, opts, 0, None)
}

/// [`import_bytes`] for the signals of a logger CSV already read (`logger_csv::csv_signals`).
pub fn import_csv_set(set: SignalSet, opts: &ImportOptions) -> Result<Imported, DataError> {
    finish(InputKind::Csv, set, opts, 0, None)
}

/// The mapping as the user gave it: the file's (`--mapping`) with the `--map` overrides.
fn given_mapping(opts: &ImportOptions) -> SignalMapping {
    let mut m = opts.mapping.clone().unwrap_or_default();
    for (channel, expr) in &opts.maps {
        // The channel name is the unit (`speed_kmh`), but a CSV's time column keeps its file's.
        let unit = match channel_role(channel) {
            Some((Quantity::Time, _)) | None => String::new(),
            Some((_, u)) => u.to_string(),
        };
        let entry = MappedChannel { source: expr.clone(), unit, inverted: false, confidence: 1.0, reason: "given with --map".into() };
        m.set(channel, entry).expect("parse_map checked the channel");
    }
    m
}

/// [`given_mapping`], then the proposal for the channels it leaves open (unless `exact`).
fn resolve_mapping(set: &SignalSet, opts: &ImportOptions) -> SignalMapping {
    let mut m = given_mapping(opts);
    if opts.exact {
        return m;
    }
    // Roles the user left open are proposed, unless the proposal picks a signal the user
    // already mapped to another channel.
    let proposal = propose(set);
    for role in Quantity::CHANNELS {
        if m.get(role).is_none() {
            if let Some((k, v)) = proposal.get(role) {
                if !m.channels.values().any(|e| e.source == v.source) {
                    m.channels.insert(k.to_string(), v.clone());
                }
            }
        }
    }
    m
}

/// The channel `--invert NAME` flips; time and speed are refused, since a speed is never negative.
fn invert_role(name: &str, source: &str) -> Result<Quantity, DataError> {
    let role = role_by_name(name).ok_or_else(|| {
        DataError::in_file(source, format!("--invert {name:?}: not a channel (use steer_angle, steer_torque, lat_acc or yaw_rate)"))
    })?;
    if role == Quantity::Time {
        return Err(DataError::in_file(
            source,
            format!("--invert {name}: time cannot be inverted (invert steer_angle, steer_torque, lat_acc or yaw_rate)"),
        ));
    }
    if role == Quantity::Speed {
        return Err(DataError::in_file(
            source,
            format!("--invert {name}: a speed is never negative, so it cannot be inverted (invert steer_angle, steer_torque, lat_acc or yaw_rate)"),
        ));
    }
    if role == Quantity::SystemSteering {
        return Err(DataError::in_file(
            source,
            format!("--invert {name}: a steering request is on or off, not signed (invert steer_angle, steer_torque, lat_acc or yaw_rate)"),
        ));
    }
    Ok(role)
}

fn apply_inversions(rec: &mut Recording, opts: &ImportOptions) -> Result<(), DataError> {
    for name in &opts.invert {
        let role = invert_role(name, &rec.source)?;
        let flip = |v: &mut Vec<f64>| v.iter_mut().for_each(|x| *x = -*x);
        match role {
            // Refused by `invert_role`.
            Quantity::Time | Quantity::Speed | Quantity::SystemSteering => {}
            Quantity::SystemTorque => {
                if let Some((_, v)) = rec.extra.iter_mut().find(|(n, _)| n == super::schema::SYSTEM_TORQUE) {
                    flip(v)
                }
            }
            Quantity::SteerAngle => flip(&mut rec.steer_angle_rad),
            Quantity::LatAcc => {
                if let Some(v) = rec.lat_acc_mps2.as_mut() {
                    flip(v)
                }
            }
            Quantity::YawRate => {
                if let Some(v) = rec.yaw_rate_radps.as_mut() {
                    flip(v)
                }
            }
            Quantity::SteerTorque => {
                if let Some(v) = rec.steer_torque_nm.as_mut() {
                    flip(v)
                }
                if let Some((_, v)) = rec.extra.iter_mut().find(|(n, _)| n == RAW_TORQUE) {
                    flip(v)
                }
            }
        }
    }
    Ok(())
}

fn finish(
    kind: InputKind,
    set: SignalSet,
    opts: &ImportOptions,
    ignored_frames: usize,
    preview: Option<SignalSet>,
) -> Result<Imported, DataError> {
    set.validate().map_err(|e| DataError::in_file(&set.source, e))?;
    let mut mapping = resolve_mapping(&set, opts);
    if kind != InputKind::Csv {
        if let Some((k, _)) = mapping.get(Quantity::Time) {
            return Err(DataError::in_file(
                &set.source,
                format!("the mapping names a time column ({k}), which only a CSV has; the signals of a CAN log or MDF4 file carry their own times"),
            ));
        }
    }
    // A table (a CSV's or a VBOX file's rows) has one time base for all its columns.
    let table = matches!(kind, InputKind::Csv | InputKind::Vbo);
    let build = |m: &SignalMapping| if table { build_table_recording(&set, m) } else { build_recording(&set, m) };
    // Inversions are part of the mapping so a saved mapping reproduces the import.
    for name in &opts.invert {
        let role = invert_role(name, &set.source)?;
        let key = mapping.get(role).map(|(k, _)| k.to_string());
        match key {
            Some(k) => {
                let e = mapping.channels.get_mut(&k).expect("found above");
                e.inverted = !e.inverted;
            }
            None => return Err(DataError::in_file(&set.source, format!("--invert {name}: no {} channel is mapped", role.label()))),
        }
    }
    let mut report: LoadReport = build(&mapping)?;
    let mut fixed = None;
    if opts.fix_sign {
        if let Some((role, evidence)) = plausibility::sure_inversion(&report.recording) {
            // Not a channel the user already set the sign of.
            let asked = opts.invert.iter().any(|n| role_by_name(n) == Some(role));
            let key = mapping.channels.keys().find(|k| channel_role(k).map(|c| c.0) == Some(role)).cloned();
            if let (false, Some(k)) = (asked, key) {
                if let Some(e) = mapping.channels.get_mut(&k) {
                    e.inverted = !e.inverted;
                }
                report = build(&mapping)?;
                fixed = Some(format!(
                    "{evidence}: the sign of the {} was inverted, so it was flipped to ISO 8855 (positive to the left); --keep-sign keeps the file's sign",
                    role.label()
                ));
            }
        }
    }
    let mut rec = report.recording;
    if let Some(car) = &opts.car {
        rec.set_meta(META_CAR, car);
    }
    // A car's bus carries its EPS's own torsion-bar torque, not a measurement wheel's (MODEL.md §5.1).
    if matches!(kind, InputKind::CanLog | InputKind::Mdf4) && rec.meta(META_TORQUE_SENSOR).is_none() {
        rec.set_meta(META_TORQUE_SENSOR, "torsion_bar");
    }
    let mut notes = set.warnings.clone();
    notes.extend(report.warnings);
    notes.extend(fixed);
    let (warnings, facts) = plausibility::check(&rec);
    Ok(Imported { kind, recording: rec, mapping, notes, warnings, facts, ignored_frames, signals: Some(preview.unwrap_or(set)) })
}

/// Seconds of log decoded for every DBC signal to propose a mapping (enough for the value
/// ranges; the chosen signals are then decoded over the whole log).
const PREVIEW_S: f64 = 120.0;

fn import_can(bytes: &[u8], source: &str, db: &can::Dbc, opts: &ImportOptions) -> Result<Imported, DataError> {
    let all: Vec<can::SignalRef> = db.all_signals().collect();
    let (mut preview, _) = can::decode(bytes, source, db, &all, Some(PREVIEW_S))?;
    preview.signals.retain(|s| !s.is_empty());
    preview.warnings.clear();
    // Resolve the mapping on the preview, then decode only what it needs over the whole log.
    let mapping = {
        let mut o = opts.clone();
        o.invert.clear();
        resolve_mapping(&preview, &o)
    };
    let known: Vec<String> = preview.signals.iter().flat_map(|s| [s.qualified_name(), s.name.clone()]).collect();
    let mut wanted = Vec::new();
    for (channel, entry) in &mapping.channels {
        let expr = super::signal_map::Expr::parse(&entry.source, &known)
            .map_err(|e| DataError::in_file(source, format!("channel {channel}: {e}")))?;
        for t in &expr.terms {
            let r = db.resolve(&t.signal).map_err(|e| DataError::in_file(source, format!("channel {channel}: {e}")))?;
            if !wanted.contains(&r) {
                wanted.push(r);
            }
        }
    }
    let (set, stats) = can::decode(bytes, source, db, &wanted, None)?;
    for s in &set.signals {
        if s.is_empty() {
            return Err(DataError::in_file(source, format!("signal {} has no frames in this log (message id absent)", s.qualified_name())));
        }
    }
    let mut opts2 = opts.clone();
    opts2.mapping = Some(mapping);
    opts2.maps.clear();
    let mut out = finish(InputKind::CanLog, set, &opts2, stats.ignored_frames, Some(preview))?;
    out.notes.push(format!(
        "{source}: {} frames, {} decoded, {} ignored ({} of ids not in the DBC, {} not needed, {} on other interfaces)",
        stats.frames,
        stats.used_frames,
        stats.ignored_frames,
        stats.ignored_unknown_id,
        stats.ignored_not_needed,
        stats.ignored_other_interface
    ));
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_detection_for_every_format_an_unfinalised_mdf_included() {
        assert_eq!(sniff_kind(b"MDF     4.10    amdf4.10"), InputKind::Mdf4);
        assert_eq!(sniff_kind(b"UnFinMF 4.10    amdf4.10"), InputKind::Mdf4);
        assert_eq!(sniff_kind(b"(1600000000.000000) can0 123#0011223344556677\n"), InputKind::CanLog);
        assert_eq!(sniff_kind(b"time_s,speed_mps\n0,1\n"), InputKind::Csv);
    }
}
