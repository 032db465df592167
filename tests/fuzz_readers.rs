//! A deterministic mutation fuzzer over the fixtures of every reader (candump, Vector ASC, Vector
//! BLF, DBC, MDF4, MATLAB MAT-files, CSV), run by `cargo test` on stable Rust: a fixed seed and a fixed number of cases per
//! reader, so it is the same every run (each reader prints how long its cases took). The
//! mutations are byte flips, random bytes, truncation, repeated and deleted chunks, 8-byte words
//! overwritten with huge lengths or links (MDF4), numbers replaced by huge ones (text formats),
//! and link cycles (MDF4 links pointing back to their own block). Each reader must return a value
//! or one error sentence naming the file; a panic fails the test with the reader, the case number
//! and the seed, so it can be replayed.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::time::Instant;

use steertune::data::import::{import_bytes, ImportOptions};
use steertune::data::{for_each_frame, Dbc};
use steertune::data::{parse_canonical, read_mdf4};

const SEED: u64 = 0x5EED_2026_0021;
/// Cases per reader.
const CASES: usize = 1000;

/// splitmix64: small, fast and the same on every platform.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next() % n as u64) as usize
        }
    }
}

const HUGE_WORDS: [u64; 6] = [u64::MAX, 1 << 63, 1 << 40, 0xFFFF_FFFF, 1 << 31, 0];
const HUGE_NUMBERS: [&str; 8] = ["1e308", "-1e308", "NaN", "inf", "99999999999999999999", "1e-320", "-0", "4294967296"];

/// One mutation of `b`; `binary` chooses the word-sized edits of MDF4.
fn mutate(rng: &mut Rng, b: &mut Vec<u8>, binary: bool) {
    if b.is_empty() {
        b.push(rng.next() as u8);
        return;
    }
    let len = b.len();
    match rng.below(8) {
        0 => {
            // Flip a few bits.
            for _ in 0..1 + rng.below(8) {
                let i = rng.below(len);
                b[i] ^= 1 << rng.below(8);
            }
        }
        1 => {
            // Random bytes.
            for _ in 0..1 + rng.below(16) {
                let i = rng.below(len);
                b[i] = rng.next() as u8;
            }
        }
        2 => b.truncate(rng.below(len)),
        3 => {
            // Repeat a chunk.
            let a = rng.below(len);
            let n = rng.below((len - a).min(4096)) + 1;
            let chunk = b[a..a + n].to_vec();
            let at = rng.below(len);
            b.splice(at..at, chunk);
        }
        4 => {
            // Delete a chunk.
            let a = rng.below(len);
            let n = rng.below((len - a).min(4096)) + 1;
            b.drain(a..a + n);
        }
        5 if binary && len >= 8 => {
            // A huge length, count or link in an 8-aligned word (MDF4 fields are 8-aligned).
            let i = rng.below(len / 8) * 8;
            let w = HUGE_WORDS[rng.below(HUGE_WORDS.len())];
            b[i..i + 8].copy_from_slice(&w.to_le_bytes());
        }
        6 if binary && len >= 32 => {
            // A link cycle: a block's link pointing back at the block itself.
            let starts: Vec<usize> = (0..len - 4).filter(|&i| b[i] == b'#' && b[i + 1] == b'#').collect();
            if let Some(&at) = starts.get(rng.below(starts.len().max(1))) {
                let link = at + 24 + 8 * rng.below(4);
                if link + 8 <= len {
                    b[link..link + 8].copy_from_slice(&(at as u64).to_le_bytes());
                }
            }
        }
        _ if !binary => {
            // Replace a number with a huge one.
            let digits: Vec<usize> = (0..len).filter(|&i| b[i].is_ascii_digit()).collect();
            if let Some(&i) = digits.get(rng.below(digits.len().max(1))) {
                let mut j = i;
                while j < len && (b[j].is_ascii_digit() || b[j] == b'.') {
                    j += 1;
                }
                let with = HUGE_NUMBERS[rng.below(HUGE_NUMBERS.len())].as_bytes().to_vec();
                b.splice(i..j, with);
            }
        }
        _ => {
            let i = rng.below(len);
            b.insert(i, rng.next() as u8);
        }
    }
}

/// Runs `reader` on `CASES` mutations of each seed input; every error must be one line naming
/// `source`.
fn fuzz(name: &str, seeds: &[Vec<u8>], binary: bool, source: &str, reader: impl Fn(&[u8]) -> Result<(), String>) {
    let mut rng = Rng(SEED ^ name.bytes().fold(0u64, |h, c| h.wrapping_mul(31).wrapping_add(u64::from(c))));
    // The unmutated inputs read, so the mutations start from something valid.
    for (k, seed) in seeds.iter().enumerate() {
        if let Err(e) = reader(seed) {
            panic!("{name}: seed input {k} does not read: {e}");
        }
    }
    let start = Instant::now();
    let mut ran = 0;
    for case in 0..CASES {
        let mut b = seeds[case % seeds.len()].clone();
        for _ in 0..1 + rng.below(4) {
            mutate(&mut rng, &mut b, binary);
        }
        let outcome = catch_unwind(AssertUnwindSafe(|| reader(&b)));
        match outcome {
            Ok(Ok(())) => {}
            Ok(Err(e)) => {
                assert!(!e.contains('\n'), "{name} case {case} (seed {SEED:#x}): the error is more than one line: {e}");
                assert!(e.contains(source), "{name} case {case} (seed {SEED:#x}): the error does not name {source}: {e}");
            }
            Err(_) => panic!("{name} case {case} (seed {SEED:#x}) panicked"),
        }
        ran += 1;
    }
    assert_eq!(ran, CASES, "{name}: every case runs");
    println!("{name}: {CASES} cases in {:.1} s", start.elapsed().as_secs_f64());
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn rav4() -> PathBuf {
    root().join("assets/measured/rav4-2017")
}

/// The first `n` lines of the RAV4 candump log.
fn candump_head(n: usize) -> String {
    let text = std::fs::read_to_string(rav4().join("rav4_2018-08-02_seg40.log")).unwrap();
    text.lines().take(n).map(|l| format!("{l}\n")).collect()
}

/// The same frames as a Vector ASC log.
fn asc_of(candump: &str) -> String {
    let mut t = String::from("date Mon Jan 1 00:00:00.000 am 2018\nbase hex  timestamps absolute\ninternal events logged\n");
    t.push_str("Begin Triggerblock Mon Jan 1 00:00:00.000 am 2018\n   0.000000 Start of measurement\n");
    let mut t0 = None;
    for l in candump.lines() {
        let (Some(close), Some(hash)) = (l.find(')'), l.find('#')) else { continue };
        let time: f64 = l[1..close].parse().unwrap();
        let t0 = *t0.get_or_insert(time);
        let id = l[close + 1..hash].split_whitespace().last().unwrap();
        let data = &l[hash + 1..];
        let bytes: Vec<&str> = (0..data.len() / 2).map(|i| &data[2 * i..2 * i + 2]).collect();
        t.push_str(&format!("   {:.6} 1  {id}             Rx   d {} {}\n", time - t0, bytes.len(), bytes.join(" ")));
    }
    t.push_str("End TriggerBlock\n");
    t
}

fn dbc_opts() -> ImportOptions {
    ImportOptions { dbc: Some(rav4().join("toyota_2017.dbc")), ..ImportOptions::default() }
}

#[test]
fn candump_logs() {
    let seeds = vec![candump_head(3000).into_bytes()];
    let opts = dbc_opts();
    fuzz("candump", &seeds, false, "drive.log", |b| {
        for_each_frame(b, "drive.log", |_| true).map_err(|e| e.to_string())?;
        import_bytes(b, "drive.log", &opts).map(|_| ()).map_err(|e| e.to_string())
    });
}

#[test]
fn asc_logs() {
    let seeds = vec![asc_of(&candump_head(3000)).into_bytes()];
    let opts = dbc_opts();
    fuzz("asc", &seeds, false, "drive.asc", |b| {
        for_each_frame(b, "drive.asc", |_| true).map_err(|e| e.to_string())?;
        import_bytes(b, "drive.asc", &opts).map(|_| ()).map_err(|e| e.to_string())
    });
}

#[test]
fn blf_logs() {
    let dir = root().join("tests/fixtures/blf");
    let seeds: Vec<Vec<u8>> =
        ["mixed.blf", "rav4_4s_zlib.blf", "rav4_4s_plain.blf"].iter().map(|n| std::fs::read(dir.join(n)).unwrap()).collect();
    let opts = dbc_opts();
    fuzz("blf", &seeds, true, "drive.blf", |b| {
        for_each_frame(b, "drive.blf", |_| true).map_err(|e| e.to_string())?;
        // The mixed file's frames are not the RAV4's: its import may refuse, naming the file.
        if let Err(e) = import_bytes(b, "drive.blf", &opts) {
            let e = e.to_string();
            assert!(!e.contains('\n') && e.starts_with("drive.blf"), "import: {e}");
        }
        Ok(())
    });
}

#[test]
fn mat_files() {
    let dir = root().join("tests/fixtures/mat");
    let seeds: Vec<Vec<u8>> =
        ["drive_vectors.mat", "drive_struct.mat", "drive_signals.mat"].iter().map(|n| std::fs::read(dir.join(n)).unwrap()).collect();
    let opts = ImportOptions { fix_sign: true, ..ImportOptions::default() };
    fuzz("mat", &seeds, true, "run.mat", |b| import_bytes(b, "run.mat", &opts).map(|_| ()).map_err(|e| e.to_string()));
}

#[test]
fn dbc_files() {
    let seeds = vec![std::fs::read(rav4().join("toyota_2017.dbc")).unwrap()];
    fuzz("dbc", &seeds, false, "car.dbc", |b| Dbc::parse(&String::from_utf8_lossy(b), "car.dbc").map(|_| ()).map_err(|e| e.to_string()));
}

#[test]
fn mdf4_files() {
    let dir = root().join("tests/fixtures/mdf4");
    let seeds: Vec<Vec<u8>> = ["sorted", "multi_rate", "deflate", "transposed", "fragmented", "fragmented_dz", "unsorted_id2", "bitfields"]
        .iter()
        .map(|n| std::fs::read(dir.join(format!("{n}.mf4"))).unwrap())
        .collect();
    let opts = ImportOptions::default();
    fuzz("mdf4", &seeds, true, "run.mf4", |b| {
        read_mdf4(b, "run.mf4").map_err(|e| e.to_string())?;
        // The fixtures are not all drives (no speed channel, say): the import may refuse them, in
        // one sentence naming the file.
        if let Err(e) = import_bytes(b, "run.mf4", &opts) {
            let e = e.to_string();
            assert!(!e.contains('\n') && e.starts_with("run.mf4"), "import: {e}");
        }
        Ok(())
    });
}

#[test]
fn csv_files() {
    let mut seeds = vec![std::fs::read(root().join("assets/examples/logger-no-torque.csv")).unwrap()];
    let demo = root().join("assets/demo/demo-hatch-1330/run1/synth_b35_v25.csv");
    let text = std::fs::read_to_string(&demo).unwrap();
    // A few hundred rows keep every case fast.
    seeds.push(text.lines().take(400).map(|l| format!("{l}\n")).collect::<String>().into_bytes());
    let opts = ImportOptions::default();
    fuzz("csv", &seeds, false, "run.csv", |b| {
        let _ = parse_canonical(b, "run.csv").map_err(|e| e.to_string());
        // The window's way in must not panic either; its questions are answers, not errors.
        steertune::data::open::open(b, std::path::Path::new("run.csv"), None, &|_| None).map_err(|e| e.to_string())?;
        import_bytes(b, "run.csv", &opts).map(|_| ()).map_err(|e| e.to_string())
    });
}

/// The mutations are real and reproducible: splitmix64 from `SEED` gives the published sequence
/// (its first output for seed 0 is 0xE220A8397B1DCDAF, Vigna's reference), so a failing case
/// replays from its number; and nearly every mutant differs from its seed (a mutator that left the
/// input alone would pass every reader and test nothing). Breaking `Rng::next` or making `mutate`
/// a no-op fails this test.
#[test]
fn the_mutations_are_reproducible_and_change_the_input() {
    assert_eq!(Rng(0).next(), 0xE220_A839_7B1D_CDAF, "splitmix64's reference output");
    let seed = b"(1.0) can0 123#00\n(1.01) can0 123#01\n(1.02) can0 124#0203\n".to_vec();
    let mut rng = Rng(SEED);
    let changed = (0..200)
        .filter(|_| {
            let mut m = seed.clone();
            mutate(&mut rng, &mut m, false);
            m != seed
        })
        .count();
    assert!(changed >= 190, "only {changed} of 200 mutants differ from their seed");
    let _ = Path::new("");
}
