//! A data group's records: its data blocks joined (DT, DZ, DL lists, HL headers), split per
//! channel group by record id when the group is unsorted, and channel values cut out of them.

use std::borrow::Cow;
use std::collections::HashSet;
use std::io::Read;

use super::blocks::{u32_at, u64_at, u8_at, Block, Mdf};
use crate::data::DataError;

/// The largest expansion deflate can achieve (RFC 1951: 258 bytes from 2 bits, about 1032:1);
/// a DZ block claiming more is corrupt, and is refused before anything is allocated.
const DEFLATE_MAX_RATIO: u64 = 1032;

/// Most bytes the DZ blocks of one data group may inflate to (256 MB), checked against the
/// lengths the blocks declare before anything is allocated: a small file of zeros compressed
/// 1000:1 is refused at once instead of filling the memory.
pub(super) const MAX_INFLATED_BYTES: u64 = 256 << 20;

/// The data of the data group `dg`: one DT's bytes borrowed, anything else joined into one buffer.
/// Every data block may appear once, so a corrupt list cannot repeat or loop.
pub(super) fn group_data<'a>(mdf: &Mdf<'a>, dg: &Block) -> Result<Cow<'a, [u8]>, DataError> {
    let at = dg.link(2);
    if at == 0 {
        return Ok(Cow::Borrowed(&[]));
    }
    let first = mdf.follow(dg, "its data", at, &[b"DT", b"DZ", b"DL", b"HL", b"DV", b"DI", b"RD", b"RV", b"RI"])?;
    match &first.id {
        b"DT" => Ok(Cow::Borrowed(first.data)),
        b"DZ" => Ok(Cow::Owned(inflate(mdf, &first, &mut { MAX_INFLATED_BYTES })?)),
        b"DL" | b"HL" => {
            let list = if &first.id == b"HL" { mdf.follow(&first, "its first data list", first.link(0), &[b"DL"])? } else { first };
            let mut out = Vec::new();
            let mut budget = MAX_INFLATED_BYTES;
            let mut seen = HashSet::new();
            let lists = mdf.chain(&list, "data list", list.at, b"DL", 0)?;
            for dl in &lists {
                for (k, &at) in dl.links.iter().enumerate().skip(1) {
                    if at == 0 {
                        continue;
                    }
                    if !seen.insert(at) {
                        return Err(mdf.block_error(
                            "##DL",
                            dl.at,
                            format!("its data link {k} points to offset {at}, a block the list already holds"),
                        ));
                    }
                    let b = mdf.follow(dl, &format!("data block {k}"), at, &[b"DT", b"DZ"])?;
                    if &b.id == b"DT" {
                        out.extend_from_slice(b.data);
                    } else {
                        out.extend_from_slice(&inflate(mdf, &b, &mut budget)?);
                    }
                }
            }
            Ok(Cow::Owned(out))
        }
        _ => Err(mdf.block_error(
            &first.tag(),
            first.at,
            "column-oriented (DV/DI) and reduction (RD) data blocks are not supported; SteerTune reads DT, DZ, DL and HL",
        )),
    }
}

/// Inflates a DZ block (zlib deflate, optionally transposed: the bytes of each record column
/// stored together), checking the lengths it declares against the file first.
fn inflate(mdf: &Mdf, dz: &Block, budget: &mut u64) -> Result<Vec<u8>, DataError> {
    let d = dz.data;
    let bad = |m: String| Err(mdf.block_error("##DZ", dz.at, m));
    if d.len() < 24 {
        return bad(format!("its data section has {} bytes, fewer than the 24 of its fields", d.len()));
    }
    if &d[0..2] != b"DT" {
        return bad(format!("it compresses a ##{} block; only compressed ##DT data is read", String::from_utf8_lossy(&d[0..2])));
    }
    let (zip_type, columns, org_len, comp_len) = (u8_at(d, 2), u32_at(d, 4) as u64, u64_at(d, 8), u64_at(d, 16));
    if comp_len > (d.len() - 24) as u64 {
        return bad(format!("it declares {comp_len} compressed bytes but holds {}", d.len() - 24));
    }
    if org_len > comp_len.saturating_mul(DEFLATE_MAX_RATIO).saturating_add(1024) {
        return bad(format!("{comp_len} compressed bytes cannot inflate to the {org_len} it declares"));
    }
    if zip_type > 1 {
        return bad(format!("compression type {zip_type} is not deflate (0) or transposed deflate (1)"));
    }
    if org_len > *budget {
        return bad(format!(
            "it inflates to {org_len} bytes, more than the {} MB SteerTune inflates per data group (with the blocks before it)",
            MAX_INFLATED_BYTES >> 20
        ));
    }
    *budget -= org_len;
    // Reserve at most 64 MB up front: the declared length is only trusted as far as the stream
    // really inflates.
    let mut out = Vec::with_capacity(org_len.min(64 << 20) as usize);
    let mut z = flate2::read::ZlibDecoder::new(&d[24..24 + comp_len as usize]).take(org_len + 1);
    if let Err(e) = z.read_to_end(&mut out) {
        return bad(format!("its data does not inflate ({e})"));
    }
    if out.len() as u64 != org_len {
        return bad(format!("its data inflates to {} bytes, not the {org_len} it declares", out.len()));
    }
    if zip_type == 1 && columns > 1 {
        // Transposition covers whole rows only; the remainder is stored as is.
        let c = columns as usize;
        let rows = out.len() / c;
        if rows > 1 {
            let mut plain = vec![0u8; out.len()];
            for (col, column) in out[..rows * c].chunks_exact(rows).enumerate() {
                for (row, &byte) in column.iter().enumerate() {
                    plain[row * c + col] = byte;
                }
            }
            plain[rows * c..].copy_from_slice(&out[rows * c..]);
            out = plain;
        }
    }
    Ok(out)
}

/// What splitting needs to know of a channel group.
pub(super) struct GroupLayout {
    pub record_id: u64,
    /// Data bytes plus invalidation bytes, without the record id.
    pub record_len: usize,
    /// A VLSD group: records are a u32 length and that many bytes.
    pub vlsd: bool,
    pub label: String,
}

/// Splits a data group's data into each channel group's records (without record ids). A sorted
/// group (no record ids) borrows the data; a partial record at the end is dropped with a warning.
pub(super) fn split<'a>(
    mdf: &Mdf,
    dg: &Block,
    id_size: usize,
    groups: &[GroupLayout],
    data: &'a [u8],
    warnings: &mut Vec<String>,
) -> Result<Vec<Cow<'a, [u8]>>, DataError> {
    let mut tail = |what: &str, extra: usize| {
        warnings.push(format!("{}: the data of {what} ends with a partial record of {extra} bytes; it was ignored", mdf.source));
    };
    if id_size == 0 {
        return match groups {
            [] => Ok(Vec::new()),
            [g] => {
                if g.record_len == 0 {
                    return Ok(vec![Cow::Borrowed(&[])]);
                }
                let whole = data.len() / g.record_len * g.record_len;
                if whole < data.len() {
                    tail(&g.label, data.len() - whole);
                }
                Ok(vec![Cow::Borrowed(&data[..whole])])
            }
            _ => {
                Err(mdf.block_error("##DG", dg.at, format!("it holds {} channel groups but its records carry no record id", groups.len())))
            }
        };
    }
    if ![1, 2, 4, 8].contains(&id_size) {
        return Err(mdf.block_error("##DG", dg.at, format!("record id size {id_size} is not 0, 1, 2, 4 or 8 bytes")));
    }
    let mut out: Vec<Vec<u8>> = groups.iter().map(|_| Vec::new()).collect();
    let mut i = 0;
    while i < data.len() {
        if i + id_size > data.len() {
            tail("an unsorted data group", data.len() - i);
            break;
        }
        let id = match id_size {
            1 => data[i] as u64,
            2 => u16::from_le_bytes([data[i], data[i + 1]]) as u64,
            4 => u32_at(data, i) as u64,
            _ => u64_at(data, i),
        };
        let Some(k) = groups.iter().position(|g| g.record_id == id) else {
            return Err(mdf.block_error(
                "##DG",
                dg.at,
                format!("record id {id} at byte {i} of its data belongs to none of its {} channel groups", groups.len()),
            ));
        };
        let start = i + id_size;
        let len = if groups[k].vlsd {
            if start + 4 > data.len() {
                tail(&groups[k].label, data.len() - i);
                break;
            }
            4 + u32_at(data, start) as usize
        } else {
            groups[k].record_len
        };
        if len > data.len() - start {
            tail(&groups[k].label, data.len() - i);
            break;
        }
        if !groups[k].vlsd {
            out[k].extend_from_slice(&data[start..start + len]);
        }
        i = start + len;
    }
    Ok(out.into_iter().map(Cow::Owned).collect())
}

/// Where a channel's raw value sits in a record and how to read it.
#[derive(Clone, Copy, Debug)]
pub(super) struct Layout {
    /// 0/1 unsigned LE/BE, 2/3 signed LE/BE, 4/5 float LE/BE.
    pub data_type: u8,
    pub byte_offset: usize,
    pub bit_offset: u32,
    pub bit_count: u32,
}

impl Layout {
    /// Bytes from `byte_offset` the value spans.
    pub fn span(&self) -> usize {
        (self.bit_offset as usize + self.bit_count as usize).div_ceil(8)
    }

    pub fn is_integer(&self) -> bool {
        self.data_type <= 3
    }
}

/// Appends the raw value of every record (records of `record_len` bytes) to `out`. The caller has
/// checked that `byte_offset + span() <= record_len` and that the type and bit count are valid.
pub(super) fn extract(records: &[u8], record_len: usize, l: Layout, out: &mut Vec<f64>) {
    let o = l.byte_offset;
    let recs = records.chunks_exact(record_len);
    out.reserve(recs.len());
    macro_rules! fixed {
        ($t:ty, $n:expr, $from:ident) => {
            out.extend(recs.map(|r| <$t>::$from(r[o..o + $n].try_into().expect("span checked")) as f64))
        };
    }
    let aligned = l.bit_offset == 0;
    match (l.data_type, l.bit_count, aligned) {
        (0, 8, true) => out.extend(recs.map(|r| r[o] as f64)),
        (2, 8, true) => out.extend(recs.map(|r| r[o] as i8 as f64)),
        (0, 16, true) => fixed!(u16, 2, from_le_bytes),
        (1, 16, true) => fixed!(u16, 2, from_be_bytes),
        (2, 16, true) => fixed!(i16, 2, from_le_bytes),
        (3, 16, true) => fixed!(i16, 2, from_be_bytes),
        (0, 32, true) => fixed!(u32, 4, from_le_bytes),
        (1, 32, true) => fixed!(u32, 4, from_be_bytes),
        (2, 32, true) => fixed!(i32, 4, from_le_bytes),
        (3, 32, true) => fixed!(i32, 4, from_be_bytes),
        (0, 64, true) => fixed!(u64, 8, from_le_bytes),
        (1, 64, true) => fixed!(u64, 8, from_be_bytes),
        (2, 64, true) => fixed!(i64, 8, from_le_bytes),
        (3, 64, true) => fixed!(i64, 8, from_be_bytes),
        (4, 32, _) => fixed!(f32, 4, from_le_bytes),
        (5, 32, _) => fixed!(f32, 4, from_be_bytes),
        (4, 64, _) => fixed!(f64, 8, from_le_bytes),
        (5, 64, _) => fixed!(f64, 8, from_be_bytes),
        _ => {
            let span = l.span();
            let big = l.data_type == 1 || l.data_type == 3;
            let signed = l.data_type == 2 || l.data_type == 3;
            let mask = if l.bit_count >= 64 { u64::MAX } else { (1u64 << l.bit_count) - 1 };
            let shift = 64 - l.bit_count;
            out.extend(recs.map(|r| {
                // Up to 9 bytes (7 bits of offset + 64 bits); big-endian reads the bytes as one
                // big-endian number, and the bit offset counts from its least significant bit.
                let bytes = &r[o..o + span];
                let mut v: u128 = 0;
                if big {
                    for &b in bytes {
                        v = (v << 8) | b as u128;
                    }
                } else {
                    for &b in bytes.iter().rev() {
                        v = (v << 8) | b as u128;
                    }
                }
                let u = ((v >> l.bit_offset) as u64) & mask;
                if signed {
                    (((u << shift) as i64) >> shift) as f64
                } else {
                    u as f64
                }
            }))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn values(records: &[u8], len: usize, data_type: u8, byte_offset: usize, bit_offset: u32, bit_count: u32) -> Vec<f64> {
        let mut out = Vec::new();
        extract(records, len, Layout { data_type, byte_offset, bit_offset, bit_count }, &mut out);
        out
    }

    #[test]
    fn integers_at_any_bit_position() {
        // 0xA5C3 little-endian: bits 4..15 = 0xA5C, as a signed 12-bit number -1444.
        let rec = [0xC3, 0xA5, 0x00];
        assert_eq!(values(&rec, 3, 0, 0, 4, 12), [0xA5C as f64]);
        assert_eq!(values(&rec, 3, 2, 0, 4, 12), [(0xA5C as f64) - 4096.0]);
        assert_eq!(values(&rec, 3, 0, 0, 0, 16), [0xA5C3 as f64]);
        assert_eq!(values(&rec, 3, 1, 0, 0, 16), [0xC3A5 as f64]);
        assert_eq!(values(&rec, 3, 1, 0, 4, 12), [0xC3A as f64]);
        assert_eq!(values(&rec, 3, 3, 0, 0, 16), [(0xC3A5 as f64) - 65536.0]);
        assert_eq!(values(&rec, 3, 0, 1, 7, 1), [1.0]);
        let all = [0xFFu8; 9];
        assert_eq!(values(&all, 9, 0, 0, 7, 64), [u64::MAX as f64]);
        assert_eq!(values(&all, 9, 2, 0, 3, 64), [-1.0]);
        assert_eq!(values(&[1, 2, 3, 4], 2, 0, 0, 0, 16), [513.0, 1027.0]);
    }

    #[test]
    fn unsorted_records_go_to_their_groups() {
        let groups = [
            GroupLayout { record_id: 7, record_len: 2, vlsd: false, label: "a".into() },
            GroupLayout { record_id: 9, record_len: 1, vlsd: false, label: "b".into() },
            GroupLayout { record_id: 3, record_len: 0, vlsd: true, label: "v".into() },
        ];
        let data = [7, 1, 2, 9, 5, 3, 2, 0, 0, 0, b'h', b'i', 7, 3, 4, 9];
        let bytes = [0u8; 64];
        let mdf = Mdf { bytes: &bytes, source: "u.mf4" };
        let dg = Block { id: *b"DG", at: 100, links: vec![], data: &[] };
        let mut warnings = Vec::new();
        let out = split(&mdf, &dg, 1, &groups, &data, &mut warnings).unwrap();
        assert_eq!(out[0].as_ref(), [1, 2, 3, 4]);
        assert_eq!(out[1].as_ref(), [5]);
        assert_eq!(warnings.len(), 1, "the last record of b is cut short: {warnings:?}");
        let e = split(&mdf, &dg, 1, &groups, &[4, 0], &mut warnings).err().unwrap().to_string();
        assert!(e.contains("##DG at offset 100") && e.contains("record id 4 at byte 0"), "{e}");
    }
}
