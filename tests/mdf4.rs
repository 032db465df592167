//! The MDF4 reader against files written by asammdf, the reference implementation
//! (tools/make_mdf4_fixtures.py writes each `NAME.mf4` and asammdf's reading of it as `NAME.json`),
//! and against corrupt files: one sentence naming the file and the block's offset, never a panic.

use std::path::PathBuf;

use proptest::prelude::*;
use serde_json::Value;
use steertune::data::{is_mdf4, read_mdf4, SignalSet};

fn fixture_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/mdf4").join(name)
}

fn bytes(name: &str) -> Vec<u8> {
    std::fs::read(fixture_path(&format!("{name}.mf4"))).unwrap()
}

fn load(name: &str) -> SignalSet {
    let set = read_mdf4(&bytes(name), &format!("{name}.mf4")).unwrap_or_else(|e| panic!("{e}"));
    set.validate().unwrap();
    set
}

/// Exact for integers (asammdf returns integer arrays where no conversion applies), 1e-12
/// relative for floats.
fn same(expected: &Value, got: f64) -> bool {
    if let Some(i) = expected.as_i64() {
        return got == i as f64;
    }
    if let Some(u) = expected.as_u64() {
        return got == u as f64;
    }
    let e = expected.as_f64().unwrap();
    (got - e).abs() <= 1e-12 * e.abs().max(1e-300) || got == e
}

/// Every channel asammdf reads is there with the same group, unit, comment, times and values;
/// nothing else is; every channel asammdf gives as non-numeric is skipped with a warning.
fn check_against_reference(name: &str) -> SignalSet {
    let set = load(name);
    let text = std::fs::read_to_string(fixture_path(&format!("{name}.json"))).unwrap();
    let reference: Value = serde_json::from_str(&text).unwrap();
    let channels = reference["channels"].as_array().unwrap();
    assert_eq!(set.signals.len(), channels.len(), "{name}: {:?}", set.signals.iter().map(|s| s.qualified_name()).collect::<Vec<_>>());
    for c in channels {
        let (group, cname) = (c["group"].as_str().unwrap(), c["name"].as_str().unwrap());
        let s = set.signals.iter().find(|s| s.group == group && s.name == cname).unwrap_or_else(|| panic!("{name}: no {group}.{cname}"));
        assert_eq!(s.unit, c["unit"].as_str().unwrap(), "{name}: unit of {cname}");
        assert_eq!(s.comment, c["comment"].as_str().unwrap(), "{name}: comment of {cname}");
        let (times, values) = (c["time_s"].as_array().unwrap(), c["values"].as_array().unwrap());
        assert_eq!(s.len(), values.len(), "{name}: samples of {cname}");
        for (i, (t, v)) in times.iter().zip(values).enumerate() {
            assert!(same(t, s.time_s[i]), "{name}: {cname} time {i}: {} vs {t}", s.time_s[i]);
            assert!(same(v, s.values[i]), "{name}: {cname} value {i}: {} vs {v}", s.values[i]);
        }
        let invalid = c["invalid"].as_u64().unwrap();
        let warned = set.warnings.iter().any(|w| w.contains(&format!("channel {cname} ")) && w.contains(&format!("{invalid} of")));
        assert_eq!(warned, invalid > 0, "{name}: invalid samples of {cname}: {:?}", set.warnings);
        if !c["integer_raw"].as_bool().unwrap() {
            assert_eq!(s.resolution, None, "{name}: {cname} is a float channel");
        }
    }
    // Nothing else is warned about (no partial records, no record counts that disagree).
    for w in &set.warnings {
        assert!(w.contains("marked invalid") || w.contains("is skipped"), "{name}: {w}");
    }
    for skipped in reference["skipped"].as_array().unwrap() {
        let cname = skipped["name"].as_str().unwrap();
        assert!(
            set.warnings.iter().any(|w| w.contains(&format!("channel {cname} ")) && w.contains("skipped")),
            "{name}: {cname}: {:?}",
            set.warnings
        );
    }
    set
}

#[test]
fn uncompressed_sorted_file_reads_as_asammdf_reads_it() {
    let set = check_against_reference("sorted");
    let meta = |k: &str| set.metadata.iter().find(|(key, _)| key == k).map(|(_, v)| v.as_str());
    assert_eq!(meta("author"), Some("SteerTune fixtures"));
    assert_eq!(meta("subject"), Some("uncompressed sorted, one group"));
    assert_eq!(meta("start_time"), Some("2024-05-17T09:30:00.000Z"));
    assert_eq!(meta("mdf_version"), Some("4.10"));
    let torque = set.signals.iter().find(|s| s.name == "steer_torque").unwrap();
    assert_eq!((torque.group.as_str(), torque.unit.as_str(), torque.resolution), ("steering", "Nm", Some(0.01)));
    assert!(set.warnings.is_empty(), "{:?}", set.warnings);
}

#[test]
fn groups_at_different_rates_with_every_numeric_conversion() {
    for name in ["multi_rate", "deflate", "transposed", "v420", "fragmented", "fragmented_dz"] {
        let set = check_against_reference(name);
        let rate = |n: &str| {
            let s = set.signals.iter().find(|s| s.name == n).unwrap();
            (s.len() - 1) as f64 / (s.time_s[s.len() - 1] - s.time_s[0])
        };
        assert!(
            (rate("steer_angle") - 100.0).abs() < 1e-6
                && (rate("yaw_rate") - 50.0).abs() < 1e-6
                && (rate("ambient_temp") - 10.0).abs() < 1e-6
        );
        let speed = set.signals.iter().find(|s| s.name == "vehicle_speed").unwrap();
        assert_eq!((speed.group.as_str(), speed.resolution), ("body 50 Hz", Some(0.01)));
        // The value-to-text channel is the one skipped, and it says why.
        assert!(set.warnings.iter().any(|w| w.contains("drive_mode") && w.contains("text")), "{:?}", set.warnings);
    }
}

#[test]
fn compressed_files_hold_the_same_values_as_the_uncompressed_one() {
    let plain = load("multi_rate");
    let v420 = load("v420");
    assert_eq!(plain.signals, v420.signals, "same source data, transposed deflate in MDF 4.20");
    // The same data in many DT blocks under a DL list, and in DZ blocks under HL + DL.
    assert_eq!(plain.signals, load("fragmented").signals);
    assert_eq!(plain.signals, load("fragmented_dz").signals);
    let deflate = load("deflate");
    let transposed = load("transposed");
    assert_eq!(deflate.signals, transposed.signals);
    assert!(deflate.signals[0].len() > plain.signals[0].len());
}

#[test]
fn unsorted_groups_with_every_record_id_size() {
    let first = check_against_reference("unsorted_id1");
    for k in [2, 4, 8] {
        let set = check_against_reference(&format!("unsorted_id{k}"));
        assert_eq!(set.signals, first.signals);
    }
    let flagged = first.signals.iter().find(|s| s.name == "flagged").unwrap();
    assert_eq!(flagged.len(), 19, "6 of 25 samples carry the invalidation bit");
    let be = first.signals.iter().find(|s| s.name == "be_counter").unwrap();
    assert_eq!(&be.values[..3], [7.0, 1007.0, 2007.0]);
}

#[test]
fn bit_fields_and_invalidation_bits() {
    let set = check_against_reference("bitfields");
    assert_eq!(set.signals.len(), 9);
    let set = check_against_reference("invalidation");
    let gaps = set.signals.iter().find(|s| s.name == "angle_with_gaps").unwrap();
    assert_eq!(gaps.len(), 200 - 29);
}

#[test]
fn the_measured_rav4_minute_as_decoded_channels() {
    let set = check_against_reference("rav4_decoded");
    let angle = set.signals.iter().find(|s| s.qualified_name() == "STEER_ANGLE_SENSOR.STEER_ANGLE").unwrap();
    assert_eq!((angle.unit.as_str(), angle.resolution), ("deg", Some(1.5)));
    assert!(angle.len() > 4000, "about 83 Hz for a minute: {}", angle.len());
    assert!(is_mdf4(&bytes("rav4_decoded")));
}

// ---- bad input ----

fn error(bytes: &[u8]) -> String {
    match read_mdf4(bytes, "bad.mf4") {
        Ok(_) => panic!("bad input loaded"),
        Err(e) => e.to_string(),
    }
}

/// Offsets of every block with the id `tag` (e.g. `b"##CN"`).
fn find_blocks(b: &[u8], tag: &[u8; 4]) -> Vec<usize> {
    b.windows(4).enumerate().filter(|(i, w)| i % 8 == 0 && *w == tag).map(|(i, _)| i).collect()
}

fn set_u64(b: &mut [u8], at: usize, v: u64) {
    b[at..at + 8].copy_from_slice(&v.to_le_bytes());
}

#[test]
fn wrong_version_and_not_mdf() {
    let mut b = bytes("sorted");
    b[8..16].copy_from_slice(b"3.30    ");
    b[28..30].copy_from_slice(&330u16.to_le_bytes());
    assert_eq!(
        error(&b),
        "bad.mf4: MDF version 3.30 (identification block, offset 8) is not supported: SteerTune reads MDF 4.x; convert the file with asammdf or the logger's tool"
    );
    let e = error(b"time_s,speed\n0,1\n0.1,2\n                                                               ");
    assert_eq!(e, "bad.mf4: not an MDF file: it does not start with \"MDF     \"");
}

#[test]
fn a_truncated_file_names_the_block_it_cuts() {
    let b = bytes("multi_rate");
    let e = error(&b[..b.len() / 2]);
    assert!(e.starts_with("bad.mf4: MDF block ##HD at offset 64: its link to the first data group points to offset"), "{e}");
    assert!(e.ends_with(&format!("outside the file of {} bytes", b.len() / 2)), "{e}");
    for cut in (0..b.len()).step_by(61) {
        if let Err(e) = read_mdf4(&b[..cut], "cut.mf4") {
            assert!(e.to_string().starts_with("cut.mf4: "), "{e}");
        }
    }
}

#[test]
fn a_corrupt_block_id_names_the_block_and_its_offset() {
    let mut b = bytes("sorted");
    let cn = find_blocks(&b, b"##CN")[1];
    b[cn + 2..cn + 4].copy_from_slice(b"Q7");
    let e = error(&b);
    assert!(e.contains(&format!("MDF block ##Q7 at offset {cn}")) && e.contains("expected ##CN"), "{e}");
}

#[test]
fn a_link_outside_the_file() {
    let mut b = bytes("sorted");
    let dg = find_blocks(&b, b"##DG")[0];
    let len = b.len() as u64;
    set_u64(&mut b, dg + 24 + 16, len + 4096);
    assert_eq!(
        error(&b),
        format!(
            "bad.mf4: MDF block ##DG at offset {dg}: its link to its data points to offset {}, outside the file of {len} bytes",
            len + 4096
        )
    );
}

#[test]
fn a_dz_block_that_does_not_inflate() {
    let mut b = bytes("deflate");
    let dz = find_blocks(&b, b"##DZ")[0];
    // Past the 24-byte header and the 24 bytes of DZ fields: the zlib stream.
    for byte in &mut b[dz + 48 + 2..dz + 48 + 40] {
        *byte ^= 0x5A;
    }
    let e = error(&b);
    assert!(e.starts_with(&format!("bad.mf4: MDF block ##DZ at offset {dz}: its data")) && e.contains("inflate"), "{e}");
    let mut b = bytes("deflate");
    set_u64(&mut b, dz + 24 + 8, u64::MAX / 2);
    let e = error(&b);
    assert!(e.contains(&format!("##DZ at offset {dz}")) && e.contains("cannot inflate"), "{e}");
}

#[test]
fn looping_chains_end() {
    // A channel whose next link points to itself.
    let mut b = bytes("sorted");
    let cn = find_blocks(&b, b"##CN")[2];
    set_u64(&mut b, cn + 24, cn as u64);
    let e = error(&b);
    assert!(e.contains(&format!("##CN at offset {cn}")) && e.contains("loops"), "{e}");
    // A data group list coming back to the first group.
    let mut b = bytes("multi_rate");
    let dgs = find_blocks(&b, b"##DG");
    set_u64(&mut b, dgs[dgs.len() - 1] + 24, dgs[0] as u64);
    assert!(error(&b).contains("loops"));
}

#[test]
fn time_that_goes_backwards_names_the_group_and_record() {
    // Records are 8-byte time + payload in the sorted fixture; swap the times of records 3 and 4.
    let mut b = bytes("sorted");
    let dt = find_blocks(&b, b"##DT")[0] + 24;
    let record = 8 + 8 + 4 + 2 + 1;
    let (r3, r4) = (dt + 2 * record, dt + 3 * record);
    let t3: [u8; 8] = b[r3..r3 + 8].try_into().unwrap();
    let t4: [u8; 8] = b[r4..r4 + 8].try_into().unwrap();
    b[r3..r3 + 8].copy_from_slice(&t4);
    b[r4..r4 + 8].copy_from_slice(&t3);
    let e = error(&b);
    assert!(e.contains("channel group 'steering'") && e.contains("at record 4 is not after 0.03 s at record 3"), "{e}");
}

// ---- fuzz ----

const FIXTURES: [&str; 9] =
    ["sorted", "multi_rate", "deflate", "transposed", "unsorted_id2", "bitfields", "invalidation", "v420", "fragmented_dz"];

#[derive(Clone, Debug)]
enum Edit {
    Byte(usize, u8),
    /// Overwrite an 8-byte field (a link, a length) at an 8-aligned offset with an offset into
    /// the file or a wild value.
    Link(usize, u64),
    Truncate(usize),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(p, v)| Edit::Byte(p, v)),
        (any::<usize>(), prop_oneof![0u64..20_000, any::<u64>(), Just(0), Just(64)]).prop_map(|(p, v)| Edit::Link(p, v)),
        any::<usize>().prop_map(Edit::Truncate),
    ]
}

fn exercise(b: &[u8]) {
    if let Ok(set) = read_mdf4(b, "fuzz.mf4") {
        set.validate().unwrap();
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 384, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_bytes_never_panic(mut b in proptest::collection::vec(any::<u8>(), 0..2000), header in any::<bool>()) {
        if header && b.len() >= 64 {
            b[..8].copy_from_slice(b"MDF     ");
            b[28..30].copy_from_slice(&410u16.to_le_bytes());
            if b.len() >= 68 {
                b[64..68].copy_from_slice(b"##HD");
            }
        }
        exercise(&b);
    }

    #[test]
    fn mutated_fixtures_never_panic(which in 0..FIXTURES.len(), edits in proptest::collection::vec(edit(), 1..6)) {
        let mut b = bytes(FIXTURES[which]);
        for e in edits {
            match e {
                Edit::Byte(p, v) => { let n = b.len(); b[p % n] = v; }
                Edit::Link(p, v) if b.len() >= 8 => { let at = (p % (b.len() / 8)) * 8; set_u64(&mut b, at, v); }
                Edit::Link(..) => {}
                Edit::Truncate(p) => { let n = b.len(); b.truncate(p % n + 1); }
            }
            if b.is_empty() { break; }
        }
        exercise(&b);
    }
}

#[test]
fn a_channel_with_every_sample_invalid_is_skipped_and_said() {
    // The invalidation fixture's records: 26 data bytes and one invalidation byte (bit 0 for
    // angle_with_gaps, bit 1 for counts_with_gaps); set every bit.
    let mut b = bytes("invalidation");
    let dt = find_blocks(&b, b"##DT")[0] + 24;
    for r in 0..200 {
        b[dt + r * 27 + 26] = 0xFF;
    }
    let set = read_mdf4(&b, "all_invalid.mf4").unwrap();
    assert_eq!(set.signals.iter().map(|s| s.name.as_str()).collect::<Vec<_>>(), ["always_valid"]);
    for name in ["angle_with_gaps", "counts_with_gaps"] {
        let w = format!("all_invalid.mf4: channel {name} of group 'with invalidation' is skipped: all 200 of its samples are marked invalid in the file");
        assert!(set.warnings.contains(&w), "{:?}", set.warnings);
    }
}

#[test]
fn an_mdf4_file_imports_with_a_proposed_mapping_and_the_sign_check() {
    use steertune::data::import::{import_bytes, ImportOptions};
    let imported = import_bytes(&bytes("rav4_decoded"), "rav4_decoded.mf4", &ImportOptions::default()).unwrap();
    let sources: Vec<&str> = imported.mapping.channels.values().map(|c| c.source.as_str()).collect();
    for wanted in ["KINEMATICS.ACCEL_Y", "KINEMATICS.YAW_RATE", "SPEED.SPEED", "STEER_ANGLE_SENSOR.STEER_ANGLE"] {
        assert!(sources.iter().any(|s| s.contains(wanted)), "{wanted} not in {sources:?}");
    }
    // The RAV4's ACCEL_Y is positive to the right: the plausibility check says so.
    assert!(imported.warnings.iter().any(|w| w.message.contains("inverted")), "{:?}", imported.warnings);
    assert!(imported.recording.len() > 4000);
}
