//! The window's way in for one file: its bytes, what the user chose for it before, and the
//! library's answer — a recording, a CAN/MDF4 import, or the question to ask (columns to map,
//! signals to choose). The format is recognised once (`import::sniff_kind`), and the library, not
//! the window, decides when a proposal is sure enough to load without asking ([`CONFIDENT`]) and
//! when the physics disputes a sign so the user must look.

use std::path::{Path, PathBuf};

use super::import::{column_mapping_proposal, dbc_next_to, import_bytes, sniff_kind, ImportOptions, Imported, InputKind};
use super::{
    guess_mapping, parse_canonical, plausibility, read_aim, read_mapped, sniff_layout, ColumnMapping, DataError, FileLayout, LayoutKind,
    LoadReport, Recording,
};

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
    pub guess: Option<ColumnMapping>,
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
    /// A canonical file, an AiM export, or a logger CSV through a remembered or sure mapping.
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
/// log or MDF4 file (None: propose and ask). `remembered`: the column mapping the caller keeps for
/// a CSV layout key, if any.
pub fn open(
    bytes: &[u8],
    path: &Path,
    signals: Option<&ImportOptions>,
    remembered: &dyn Fn(&str) -> Option<ColumnMapping>,
) -> Result<Opened, DataError> {
    let source = path.display().to_string();
    if matches!(sniff_kind(bytes), InputKind::CanLog | InputKind::Mdf4) {
        return Ok(match signals {
            Some(opts) => Opened::Imported(Box::new(import_bytes(bytes, &source, opts)?)),
            None => {
                let dbc = dbc_next_to(path);
                let opts = ImportOptions { dbc: dbc.clone(), ..ImportOptions::default() };
                let preview = import_bytes(bytes, &source, &opts).map_err(|e| e.to_string());
                Opened::NeedsSignals(Box::new(SignalsQuestion { dbc, preview }))
            }
        });
    }
    let layout = sniff_layout(bytes, &source)?;
    let key = layout.key();
    let ask = |layout: FileLayout, guess: Option<ColumnMapping>, reason: Option<String>| {
        Ok(Opened::NeedsMapping(Box::new(MappingQuestion { layout, guess, reason })))
    };
    // A header that merely contains `time_s` is canonical only if the file parses as such or
    // carries the format line; otherwise it is a logger export like any other (as `import`).
    let mut kind = layout.kind;
    if kind == LayoutKind::Canonical {
        match parse_canonical(bytes, &source) {
            Ok(report) => return Ok(Opened::Recording { report: Box::new(report), mapped: None }),
            Err(e) if layout.marked => return Err(e),
            Err(_) => kind = LayoutKind::Generic,
        }
    }
    match (kind, remembered(&key)) {
        (_, Some(mapping)) => Ok(Opened::Recording {
            report: Box::new(read_mapped(bytes, &source, &mapping)?),
            mapped: Some(Mapped { layout_key: key, remembered: true }),
        }),
        (LayoutKind::Aim, None) => match read_aim(bytes, &source, None) {
            Ok(report) => Ok(Opened::Recording { report: Box::new(report), mapped: None }),
            Err(e) => {
                let guess = guess_mapping(&layout);
                ask(layout, guess, Some(e.to_string()))
            }
        },
        // A logger export (a canonical-looking header that did not parse is one too).
        (LayoutKind::Generic | LayoutKind::Canonical, None) => match column_mapping_proposal(bytes, &source) {
            // Names, units and values decide; only a file whose channels stay ambiguous asks.
            Some((m, confidence)) if confidence >= CONFIDENT => match read_mapped(bytes, &source, &m) {
                // A sign the physics disputes stays a question for the user.
                Ok(r) if sign_dispute(&r.recording).is_some() => {
                    let reason = sign_dispute(&r.recording);
                    ask(layout, Some(m), reason)
                }
                Ok(mut report) => {
                    report.warnings.push(format!("{source}: columns chosen from their names and units ({:.0} % sure)", confidence * 100.0));
                    Ok(Opened::Recording { report: Box::new(report), mapped: Some(Mapped { layout_key: key, remembered: false }) })
                }
                Err(e) => Err(e),
            },
            proposal => {
                let guess = proposal.map(|p| p.0).or_else(|| guess_mapping(&layout));
                ask(layout, guess, None)
            }
        },
    }
}

/// The plausibility checks' sign warnings, joined, if the physics disputes a channel's sign.
fn sign_dispute(rec: &Recording) -> Option<String> {
    let w: Vec<String> = plausibility::check(rec).0.into_iter().filter(|w| w.kind == plausibility::Kind::Sign).map(|w| w.message).collect();
    (!w.is_empty()).then(|| w.join(" "))
}
