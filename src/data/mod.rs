//! Recorded test runs: the [`Recording`] type (SI units, MODEL.md §13) and every way a
//! measured run comes in: the canonical SteerTune CSV, AiM Race Studio exports, other logger CSVs
//! (names, units and values proposed into a mapping), raw CAN logs with their DBC, and ASAM MDF4
//! files; plus the physics' plausibility checks and atomic saving.
//!
//! The ways in: [`import::import`] reads any source into a recording with its mapping, notes and
//! warnings (the CLI); [`open::open`] answers for one file in the window (a recording, or the
//! question to ask: columns to map, signals to choose); [`read_recording`] reads only canonical
//! files and AiM exports (benches and tests). Formats are recognised in one place,
//! [`import::sniff_kind`].
//!
//! Every reader returns a [`LoadReport`] or an import, or one [`DataError`] sentence naming file,
//! line and column; no input bytes make them panic (property and mutation tests here and in
//! `tests/fuzz_readers.rs`). Nothing here depends on the rest of the crate.

pub mod atomic;
pub mod bounded;
mod can;
pub mod clock;
mod csv_format;
pub mod csv_text;
pub mod files;
pub mod import;
mod layout;
mod logger_csv;
#[cfg(test)]
pub(crate) mod logger_tests;
mod mat;
mod mdf4;
pub mod open;
pub mod plausibility;
pub mod propose;
pub mod recording;
pub mod schema;
pub mod signal_map;
pub mod signals;
pub mod time_base;
mod vbo;

use std::path::Path;

pub use atomic::atomic_write;
pub use bounded::read_bounded;
pub use can::{for_each_frame, Dbc};
pub use csv_format::{parse_canonical, recording_to_csv_string, write_canonical, write_recording};
pub use layout::{layout_key, sniff_layout, FileLayout, LayoutKind};
pub use mdf4::{is_mdf4, read_mdf4};
pub use recording::{ColumnRef, DataError, LoadReport, Recording};
pub use schema::{Quantity, Unit, G};
pub use signals::{Signal, SignalSet};

/// Loads a recording from disk: canonical files directly, AiM exports through the proposal;
/// any other logger CSV is refused with a request for a mapping (`data::import` and
/// `data::open` read every other source).
pub fn read_recording(path: &Path) -> Result<LoadReport, DataError> {
    let source = path.display().to_string();
    let bytes = bounded::read_bounded(path, bounded::MAX_RECORDING_BYTES, "a recording").map_err(|e| DataError::io(&source, "read", e))?;
    let layout = sniff_layout(&bytes, &source)?;
    match layout.kind {
        LayoutKind::Canonical => parse_canonical(&bytes, &source),
        LayoutKind::Aim => import::import_bytes(&bytes, &source, &import::ImportOptions::default())
            .map(|imp| LoadReport { recording: imp.recording, warnings: imp.notes, skipped_rows: 0 }),
        LayoutKind::Generic => Err(DataError::in_file(
            &source,
            format!(
                "not a SteerTune recording or an AiM export; map its time, speed, steering angle and lateral acceleration columns (columns on line {}: {})",
                layout.header_line,
                logger_csv::column_list(&layout.columns)
            ),
        )),
    }
}

#[cfg(test)]
mod proptests {
    use super::csv_format::tests::{assert_close, GOOD};
    use super::logger_tests::{generic_mapping, AIM, GENERIC};
    use super::signal_map::SignalMapping;
    use super::*;
    use proptest::prelude::*;

    /// Runs every entry point on `bytes`; they may fail but must not panic,
    /// and whatever loads must satisfy the recording invariants.
    fn exercise(bytes: &[u8], mapping: &SignalMapping) {
        let mapped = open::read_mapped_csv(bytes, "p.csv", mapping);
        let imported = import::import_bytes(bytes, "p.csv", &import::ImportOptions::default()).map(|i| LoadReport {
            recording: i.recording,
            warnings: i.notes,
            skipped_rows: 0,
        });
        let opened = match open::open(bytes, Path::new("p.csv"), None, &|_| Some(mapping.clone())) {
            Ok(open::Opened::Recording { report, .. }) => Ok(*report),
            Ok(_) => Err(DataError::in_file("p.csv", "asked")),
            Err(e) => Err(e),
        };
        if let Ok(layout) = sniff_layout(bytes, "p.csv") {
            let _ = layout.key();
        }
        for r in [parse_canonical(bytes, "p.csv"), mapped, imported, opened].into_iter().flatten() {
            r.recording.validate().unwrap();
            // Whatever loads must also save and reload.
            let text = recording_to_csv_string(&r.recording);
            let back = parse_canonical(text.as_bytes(), "p.csv").unwrap();
            assert_close(&r.recording, &back.recording);
        }
    }

    /// Bytes that matter to the parsers, so mutations hit interesting cases.
    fn interesting_byte() -> impl Strategy<Value = u8> {
        prop_oneof![
            Just(b','),
            Just(b';'),
            Just(b'\t'),
            Just(b'\n'),
            Just(b'\r'),
            Just(b'"'),
            Just(b'#'),
            Just(b':'),
            Just(b'-'),
            Just(b'.'),
            Just(b'e'),
            Just(b'0'),
            Just(b'9'),
            Just(b' '),
            Just(0xff),
            Just(0xc3),
            any::<u8>(),
        ]
    }

    #[derive(Clone, Debug)]
    enum Edit {
        Insert(usize, u8),
        Replace(usize, u8),
        Delete(usize, usize),
        DuplicateLine(usize),
    }

    fn edit() -> impl Strategy<Value = Edit> {
        prop_oneof![
            (any::<usize>(), interesting_byte()).prop_map(|(p, b)| Edit::Insert(p, b)),
            (any::<usize>(), interesting_byte()).prop_map(|(p, b)| Edit::Replace(p, b)),
            (any::<usize>(), 1usize..20).prop_map(|(p, n)| Edit::Delete(p, n)),
            any::<usize>().prop_map(Edit::DuplicateLine),
        ]
    }

    fn apply(base: &str, edits: &[Edit]) -> Vec<u8> {
        let mut b = base.as_bytes().to_vec();
        for e in edits {
            let len = b.len().max(1);
            match *e {
                Edit::Insert(p, c) => b.insert(p % (b.len() + 1), c),
                Edit::Replace(p, c) if !b.is_empty() => b[p % len] = c,
                Edit::Delete(p, n) if !b.is_empty() => {
                    let start = p % len;
                    b.drain(start..(start + n).min(b.len()));
                }
                Edit::DuplicateLine(p) => {
                    let lines: Vec<Vec<u8>> = b.split(|&c| c == b'\n').map(<[u8]>::to_vec).collect();
                    let i = p % lines.len();
                    let mut out = Vec::new();
                    for (k, l) in lines.iter().enumerate() {
                        out.extend_from_slice(l);
                        out.push(b'\n');
                        if k == i {
                            out.extend_from_slice(l);
                            out.push(b'\n');
                        }
                    }
                    b = out;
                }
                _ => {}
            }
        }
        b
    }

    /// The logger mapping with its columns, units and signs varied (some absent, some wrong).
    fn any_mapping() -> impl Strategy<Value = SignalMapping> {
        let column = prop_oneof![Just("t"), Just("v"), Just("delta"), Just("ay"), Just("comment"), Just("nope"), Just("t + v")];
        let unit = prop_oneof![Just(""), Just("ms"), Just("deg"), Just("g"), Just("m/s^2"), Just("mph"), Just("furlong")];
        (proptest::collection::vec((column, unit, any::<bool>()), 6), any::<u8>()).prop_map(|(picks, drop)| {
            let mut m = generic_mapping();
            for (k, ((channel, entry), (c, u, inv))) in m.channels.clone().into_iter().zip(picks).enumerate() {
                if drop & (1 << k) != 0 {
                    let e = signal_map::MappedChannel { source: c.into(), unit: u.into(), inverted: inv, ..entry };
                    m.channels.insert(channel, e);
                }
            }
            if drop & 0x80 != 0 {
                let e = signal_map::MappedChannel {
                    source: "comment".into(),
                    unit: String::new(),
                    inverted: false,
                    confidence: 1.0,
                    reason: String::new(),
                };
                m.channels.insert("steer_torque_nm".into(), e);
            }
            m
        })
    }

    fn finite() -> impl Strategy<Value = f64> {
        prop_oneof![-1e6..1e6f64, Just(0.0), Just(-0.0), -1e-300..1e-300f64, -1e300..1e300f64]
    }

    fn recording() -> impl Strategy<Value = Recording> {
        (2usize..40).prop_flat_map(|n| {
            (
                proptest::collection::vec(1e-6..10.0f64, n),
                proptest::collection::vec(finite(), n * 4),
                any::<bool>(),
                any::<bool>(),
                proptest::collection::vec(("[a-zA-Z][a-zA-Z0-9 ,\"]{0,8}[a-z]", "[ -~]{0,12}"), 0..4),
            )
                .prop_map(move |(steps, vals, torque, yaw, meta)| {
                    let mut t = Vec::with_capacity(n);
                    let mut acc = -1.0;
                    for s in steps {
                        acc += s;
                        t.push(acc);
                    }
                    let col = |k: usize| vals[k * n..(k + 1) * n].to_vec();
                    let mut rec = Recording::new("rt.csv");
                    rec.time_s = t;
                    rec.speed_mps = col(0);
                    rec.steer_angle_rad = col(1);
                    rec.lat_acc_mps2 = Some(col(2));
                    rec.steer_torque_nm = torque.then(|| col(3));
                    rec.yaw_rate_radps = yaw.then(|| col(3).iter().map(|v| v * 1e-3).collect());
                    for (i, (key, value)) in meta.into_iter().enumerate() {
                        rec.set_meta(&format!("k{i}_{}", key.replace(['"', ','], "")), value);
                        rec.extra.push((format!("x{i} {key}"), col(3)));
                    }
                    rec
                })
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

        #[test]
        fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..600), m in any_mapping()) {
            exercise(&bytes, &m);
        }

        #[test]
        fn mutated_files_never_panic(
            which in 0usize..3,
            edits in proptest::collection::vec(edit(), 1..8),
            m in any_mapping(),
        ) {
            let base = [GOOD, AIM, GENERIC][which];
            let bytes = apply(base, &edits);
            exercise(&bytes, &m);
            exercise(&bytes, &generic_mapping());
        }

        #[test]
        fn canonical_round_trip(rec in recording()) {
            rec.validate().unwrap();
            let text = recording_to_csv_string(&rec);
            let back = parse_canonical(text.as_bytes(), "rt.csv").unwrap();
            prop_assert!(back.warnings.is_empty(), "{:?}", back.warnings);
            assert_close(&rec, &back.recording);
        }
    }
}
