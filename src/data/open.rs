//! The window's way in for one file: its bytes, what the user chose for it before, and the
//! library's answer — a recording, a CAN/MDF4 import, or the question to ask (columns to map,
//! signals to choose). The format is recognised once (`import::sniff_kind`), and the library, not
//! the window, decides when a proposal is sure enough to load without asking ([`CONFIDENT`]) and
//! when the physics disputes a sign so the user must look.

use std::path::{Path, PathBuf};

use super::csv_text::capped_list;
use super::import::{dbcs_next_to, import_bytes, import_csv_set, sniff_kind, ImportOptions, Imported};
use super::logger_csv::{csv_signals, time_column};
use super::propose::propose;
use super::schema::Quantity;
use super::signal_map::{MappedChannel, SignalMapping};
use super::{parse_canonical, plausibility, sniff_layout, DataError, FileLayout, LayoutKind, LoadReport};

/// The proposal's confidence above which a logger CSV loads without asking.
pub const CONFIDENT: f64 = 0.6;

/// A logger CSV read through a column mapping.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Mapped {
    /// Its layout (`FileLayout::key`), under which the mapping is remembered.
    pub layout_key: String,
    /// The caller's remembered mapping was used (else the library's confident proposal).
    pub remembered: bool,
}

/// The columns of a logger CSV must be chosen (or confirmed).
#[derive(Debug)]
pub struct MappingQuestion {
    pub layout: FileLayout,
    /// What the library proposes: the time column and the channels it found (some may be missing).
    pub guess: Option<SignalMapping>,
    /// Why it did not load without asking (a reader's error, a disputed sign).
    pub reason: Option<String>,
}

/// The signals of a CAN log or MDF4 file must be chosen (or confirmed).
#[derive(Debug)]
pub struct SignalsQuestion {
    /// The one DBC next to the file, if any.
    pub dbc: Option<PathBuf>,
    /// The import with the proposed mapping, or why it failed (e.g. no DBC yet).
    pub preview: Result<Imported, String>,
}

/// What one file is.
#[derive(Debug)]
pub enum Opened {
    /// A canonical file, or a logger CSV (an AiM export among them) through a remembered or sure
    /// mapping: its warnings are the loader's notes and the plausibility checks'.
    Recording {
        report: Box<LoadReport>,
        mapped: Option<Mapped>,
    },
    /// A CAN log or MDF4 file with the signals chosen before.
    Imported(Box<Imported>),
    NeedsMapping(Box<MappingQuestion>),
    NeedsSignals(Box<SignalsQuestion>),
}

/// Open the bytes of the file at `path`. `signals`: the import options chosen before for a CAN
/// log or MDF4 file (None: propose and ask). `remembered`: the mapping the caller keeps for a CSV
/// layout key, if any.
pub fn open(
    bytes: &[u8],
    path: &Path,
    signals: Option<&ImportOptions>,
    remembered: &dyn Fn(&str) -> Option<SignalMapping>,
) -> Result<Opened, DataError> {
    let source = path.display().to_string();
    let bytes = super::import::strip_bom(bytes);
    if sniff_kind(bytes).has_signals() {
        return Ok(match signals {
            Some(opts) => Opened::Imported(Box::new(import_bytes(bytes, &source, opts)?)),
            None => {
                let dbcs = dbcs_next_to(path);
                let dbc = dbcs.first().cloned();
                let opts = ImportOptions { dbc: dbc.clone(), more_dbc: dbcs.into_iter().skip(1).collect(), ..ImportOptions::default() };
                let preview = import_bytes(bytes, &source, &opts).map_err(|e| e.to_string());
                Opened::NeedsSignals(Box::new(SignalsQuestion { dbc, preview }))
            }
        });
    }
    let layout = sniff_layout(bytes, &source)?;
    // A header that merely contains `time_s` is canonical only if the file parses as such or
    // carries the format line; otherwise it is a logger export like any other (as `import`).
    if layout.kind == LayoutKind::Canonical {
        match parse_canonical(bytes, &source) {
            Ok(report) => return Ok(Opened::Recording { report: Box::new(report), mapped: None }),
            Err(e) if layout.marked => return Err(e),
            Err(_) => {}
        }
    }
    Ok(open_logger_csv(bytes, &source, layout, remembered))
}

/// A logger CSV: through the mapping remembered for its layout, else through the proposal when
/// it is sure enough and the physics does not dispute a sign, else the question, with why.
fn open_logger_csv(bytes: &[u8], source: &str, layout: FileLayout, remembered: &dyn Fn(&str) -> Option<SignalMapping>) -> Opened {
    let key = layout.key();
    let ask = |layout: FileLayout, guess: Option<SignalMapping>, reason: Option<String>| {
        Opened::NeedsMapping(Box::new(MappingQuestion { layout, guess, reason }))
    };
    if let Some(mapping) = remembered(&key) {
        return match read_mapped_csv(bytes, source, &mapping) {
            Ok(report) => Opened::Recording { report: Box::new(report), mapped: Some(Mapped { layout_key: key, remembered: true }) },
            Err(e) => ask(layout, Some(mapping), Some(e.to_string())),
        };
    }
    let set = match csv_signals(bytes, source, None) {
        Ok(set) => set,
        Err(e) => {
            // No column says time: the other columns are still proposed by their names, read on
            // the first column as the clock (a table's clock comes first), which the dialog
            // offers as the time, saying no name says so.
            let first = layout.columns.first().cloned().unwrap_or_default();
            // A name with spaces or operators is one signal when quoted (`signal_map::Expr`).
            let first = if first.contains(|c: char| c.is_whitespace() || c == '+' || c == '*') { format!("\"{first}\"") } else { first };
            let clock = MappedChannel {
                source: first,
                unit: String::new(),
                inverted: false,
                confidence: 0.3,
                reason: "the first column; no name says time".into(),
            };
            let guess = csv_signals(bytes, source, Some(&clock)).ok().map(|set| {
                let mut g = propose(&set);
                g.channels.insert(Quantity::Time.canonical_channel().to_string(), clock);
                g
            });
            return ask(layout, guess, Some(e.to_string()));
        }
    };
    let mut guess = propose(&set);
    if let Ok(tc) = time_column(&layout, None, source) {
        let entry = MappedChannel { source: tc.name, unit: tc.unit, inverted: false, confidence: 1.0, reason: "its name says time".into() };
        guess.channels.insert(Quantity::Time.canonical_channel().to_string(), entry);
    }
    // Columns the reader had to leave out are why a channel may be missing.
    let left_out = (!set.unusable.is_empty()).then(|| {
        format!("{source}: columns left out: {}", capped_list(set.unusable.iter().map(|(name, why)| format!("{name} ({why})")), "; "))
    });
    match sure_of(&guess) {
        // Names, units and values decide; only a file whose channels stay ambiguous asks.
        Some(confidence) if confidence >= CONFIDENT => {
            // A sign the physics is sure of is flipped with a note, as on the command line.
            let opts = ImportOptions { mapping: Some(guess.clone()), exact: true, fix_sign: true, ..ImportOptions::default() };
            match import_csv_set(set, &opts) {
                // A sign the physics disputes but is not sure of stays a question for the user.
                Ok(imp) if sign_dispute(&imp).is_some() => {
                    let reason = sign_dispute(&imp);
                    ask(layout, Some(guess), reason)
                }
                Ok(imp) => {
                    let mut report = report_of(imp);
                    report.warnings.push(format!("{source}: columns chosen from their names and units ({:.0} % sure)", confidence * 100.0));
                    Opened::Recording { report: Box::new(report), mapped: Some(Mapped { layout_key: key, remembered: false }) }
                }
                Err(e) => ask(layout, Some(guess), Some(e.to_string())),
            }
        }
        _ => ask(layout, Some(guess), left_out),
    }
}

/// The proposal's lowest confidence among the channels a fit needs (speed, angle, the lateral
/// acceleration when there is one), or None when speed, angle or every response is missing.
fn sure_of(m: &SignalMapping) -> Option<f64> {
    let c = |q: Quantity| m.get(q).map(|(_, e)| e.confidence);
    let (speed, angle) = (c(Quantity::Speed)?, c(Quantity::SteerAngle)?);
    if [Quantity::LatAcc, Quantity::YawRate, Quantity::SteerTorque].iter().all(|&q| m.get(q).is_none()) {
        return None;
    }
    Some(speed.min(angle).min(c(Quantity::LatAcc).unwrap_or(1.0)))
}

/// A logger CSV read through `mapping` as it is (the column-mapping dialog's choice, a mapping
/// remembered for the file's layout): channels it leaves out stay out.
pub fn read_mapped_csv(bytes: &[u8], source: &str, mapping: &SignalMapping) -> Result<LoadReport, DataError> {
    let opts = ImportOptions { mapping: Some(mapping.clone()), exact: true, ..ImportOptions::default() };
    import_bytes(bytes, source, &opts).map(report_of)
}

/// An import as the window lists a run's sentences: the loader's notes, then the plausibility
/// warnings naming the file.
fn report_of(imp: Imported) -> LoadReport {
    let mut warnings = imp.notes;
    warnings.extend(imp.warnings.into_iter().map(|w| format!("{}: {}", imp.recording.source, w.message)));
    LoadReport { recording: imp.recording, warnings, skipped_rows: 0 }
}

/// The plausibility checks' sign warnings, joined, if the physics disputes a channel's sign.
fn sign_dispute(imp: &Imported) -> Option<String> {
    let w: Vec<&str> = imp.warnings.iter().filter(|w| w.kind == plausibility::Kind::Sign).map(|w| w.message.as_str()).collect();
    (!w.is_empty()).then(|| w.join(" "))
}
