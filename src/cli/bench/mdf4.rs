//! `steertune bench` figures for the MDF4 reader: MB/s over a generated file of about 50 MB,
//! sorted and uncompressed, unsorted (two channel groups interleaved by record id), and
//! deflate-compressed. The file is written here with the few blocks it needs (the reader's tests
//! use files written by asammdf instead).

use std::io::Write;
use std::time::Instant;

use serde_json::{json, Map, Value};

use crate::data::read_mdf4;

/// Channels per record after the time: four i16 with a linear conversion and two f32.
const RECORD: usize = 8 + 4 * 2 + 2 * 4;

struct Writer(Vec<u8>);

impl Writer {
    fn block(&mut self, tag: &[u8; 2], links: &[u64], data: &[u8]) -> u64 {
        while !self.0.len().is_multiple_of(8) {
            self.0.push(0);
        }
        let at = self.0.len() as u64;
        self.0.extend_from_slice(b"##");
        self.0.extend_from_slice(tag);
        self.0.extend_from_slice(&[0; 4]);
        self.0.extend_from_slice(&((24 + 8 * links.len() + data.len()) as u64).to_le_bytes());
        self.0.extend_from_slice(&(links.len() as u64).to_le_bytes());
        for l in links {
            self.0.extend_from_slice(&l.to_le_bytes());
        }
        self.0.extend_from_slice(data);
        at
    }

    fn text(&mut self, s: &str) -> u64 {
        let mut d = s.as_bytes().to_vec();
        d.resize((s.len() + 8) / 8 * 8, 0);
        self.block(b"TX", &[], &d)
    }

    /// One channel group's CN chain: time, then the six data channels.
    fn channels(&mut self, prefix: &str) -> u64 {
        let mut lin = vec![1u8, 0, 0, 0, 0, 0, 2, 0];
        lin.extend_from_slice(&[0; 16]);
        lin.extend_from_slice(&0.5f64.to_le_bytes());
        lin.extend_from_slice(&0.01f64.to_le_bytes());
        let cc = self.block(b"CC", &[0, 0, 0, 0], &lin);
        let mut next = 0;
        for k in (0..7).rev() {
            let (cn_type, sync, data_type, offset, bits, conv) = match k {
                0 => (2u8, 1u8, 4u8, 0u32, 64u32, 0),
                1..=4 => (0, 0, 2, 8 + 2 * (k as u32 - 1), 16, cc),
                _ => (0, 0, 4, 16 + 4 * (k as u32 - 5), 32, 0),
            };
            let mut d = vec![cn_type, sync, data_type, 0];
            d.extend_from_slice(&offset.to_le_bytes());
            d.extend_from_slice(&bits.to_le_bytes());
            d.extend_from_slice(&[0; 12 + 48]);
            let name = self.text(&format!("{prefix}{k}"));
            next = self.block(b"CN", &[next, 0, name, 0, conv, 0, 0, 0], &d);
        }
        next
    }

    fn group(&mut self, next: u64, first_cn: u64, record_id: u64, cycles: u64) -> u64 {
        let mut d = record_id.to_le_bytes().to_vec();
        d.extend_from_slice(&cycles.to_le_bytes());
        d.extend_from_slice(&[0; 8]);
        d.extend_from_slice(&(RECORD as u32).to_le_bytes());
        d.extend_from_slice(&0u32.to_le_bytes());
        self.block(b"CG", &[next, first_cn, 0, 0, 0, 0], &d)
    }
}

fn record(out: &mut Vec<u8>, i: usize) {
    let t = i as f64 * 1e-3;
    out.extend_from_slice(&t.to_le_bytes());
    for k in 0..4 {
        out.extend_from_slice(&(((t * (k + 1) as f64).sin() * 20_000.0) as i16).to_le_bytes());
    }
    for k in 0..2 {
        out.extend_from_slice(&((t * (k + 2) as f64).cos() as f32).to_le_bytes());
    }
}

/// A file of `n` records: sorted (`id_size` 0, one group) or unsorted (two groups, ids 1 and 2,
/// alternating), the data in one DT or one DZ block.
fn generate(n: usize, id_size: usize, deflate: bool) -> Vec<u8> {
    let mut w = Writer(vec![0; 64 + 104]);
    let mut data = Vec::with_capacity(n * (RECORD + id_size));
    let groups = if id_size == 0 { 1 } else { 2 };
    for i in 0..n {
        if id_size > 0 {
            data.extend_from_slice(&((i % 2 + 1) as u64).to_le_bytes()[..id_size]);
        }
        record(&mut data, i);
    }
    let mut cg = 0;
    for g in (0..groups).rev() {
        let cn = w.channels(&format!("g{g}_ch"));
        let cycles = (n + groups - 1 - g) / groups;
        cg = w.group(cg, cn, g as u64 + 1, cycles as u64);
    }
    let dt = if deflate {
        let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::fast());
        z.write_all(&data).expect("in memory");
        let packed = z.finish().expect("in memory");
        let mut d = b"DT".to_vec();
        d.extend_from_slice(&[0, 0, 0, 0, 0, 0]);
        d.extend_from_slice(&(data.len() as u64).to_le_bytes());
        d.extend_from_slice(&(packed.len() as u64).to_le_bytes());
        d.extend_from_slice(&packed);
        w.block(b"DZ", &[], &d)
    } else {
        w.block(b"DT", &[], &data)
    };
    let mut dg = vec![id_size as u8];
    dg.extend_from_slice(&[0; 7]);
    let dg = w.block(b"DG", &[0, cg, dt, 0], &dg);
    let mut id = b"MDF     4.10    bench   ".to_vec();
    id.resize(64, 0);
    id[28..30].copy_from_slice(&410u16.to_le_bytes());
    w.0[..64].copy_from_slice(&id);
    let mut hd = b"##HD\0\0\0\0".to_vec();
    hd.extend_from_slice(&104u64.to_le_bytes());
    hd.extend_from_slice(&6u64.to_le_bytes());
    hd.extend_from_slice(&dg.to_le_bytes());
    hd.resize(104, 0);
    w.0[64..168].copy_from_slice(&hd);
    w.0
}

/// MB/s (of record data decoded) for each layout, best of three reads.
pub fn bench_figures() -> Result<Map<String, Value>, String> {
    let n = 50_000_000 / RECORD;
    let mut m = Map::new();
    for (key, id_size, deflate) in
        [("mdf4_read_sorted_mb_per_s", 0, false), ("mdf4_read_unsorted_mb_per_s", 1, false), ("mdf4_read_deflate_mb_per_s", 0, true)]
    {
        let file = generate(n, id_size, deflate);
        let mut best = f64::INFINITY;
        for _ in 0..3 {
            let t0 = Instant::now();
            let set = read_mdf4(&file, "bench.mf4").map_err(|e| e.to_string())?;
            best = best.min(t0.elapsed().as_secs_f64());
            let samples: usize = set.signals.iter().map(|s| s.len()).sum();
            if samples != n * 6 || !set.warnings.is_empty() {
                return Err(format!("bench.mf4 read {samples} samples, not {}: {:?}", n * 6, set.warnings));
            }
        }
        m.insert(key.into(), json!((n * (RECORD + id_size)) as f64 / 1e6 / best));
    }
    m.insert("mdf4_file_mb".into(), json!((n * RECORD) as f64 / 1e6));
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bench_file_reads_back() {
        for (id_size, deflate) in [(0, false), (2, false), (0, true)] {
            let set = read_mdf4(&generate(101, id_size, deflate), "b.mf4").unwrap();
            assert_eq!(set.signals.len(), if id_size == 0 { 6 } else { 12 });
            let s = &set.signals[0];
            let i = if id_size == 0 { 3 } else { 6 };
            // Sample 3 of g0_ch1: t = 3 ms (the sorted file) or 6 ms (every other record).
            assert_eq!(s.time_s[3], i as f64 * 1e-3);
            assert_eq!(s.values[3], 0.5 + 0.01 * (((i as f64 * 1e-3).sin() * 20_000.0) as i16) as f64);
            assert_eq!(s.resolution, Some(0.01));
        }
    }
}
