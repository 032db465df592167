//! ASAM MDF 4.x (`.mf4`) reader: every numeric channel of every channel group becomes a
//! [`Signal`] on its group's master (time) channel.
//!
//! Written here rather than taken from a crate: of the Rust readers, `mdf4-rs` 0.6 needs a newer
//! toolchain than this project's 1.95, and neither its 0.3 line nor `mf4-rs` reads unsorted data
//! groups (the layout bus loggers write); this one reads the subset below, checked against files
//! written by asammdf (tools/make_mdf4_fixtures.py).
//!
//! # The format subset read (all integers little-endian; links are absolute file offsets, 0 = nil)
//!
//! ```text
//! ID   offset 0, 64 bytes: "MDF     " | "4.10    " | program[8] | reserved[4] | version u16 (410) | ...
//! Every other block: "##XX" | reserved u32 | length u64 | link_count u64 | links u64[n] | data
//! HD   at 64. links: first DG, FH, CH, AT, EV, comment (MD: XML with <TX> and <e name=..>)
//!      data: start_time_ns u64 (UTC) | tz_offset_min i16 | dst_offset_min i16 | time_flags u8 | ...
//! DG   links: next DG, first CG, data (DT | DZ | DL | HL), comment
//!      data: rec_id_size u8 (0 = sorted: one CG, no record ids; 1/2/4/8 = unsorted)
//! CG   links: next CG, first CN, acquisition name (TX), acquisition source (SI), SR, comment
//!      data: record_id u64 | cycle_count u64 | flags u16 (bit 0: VLSD data) | path_sep u16 |
//!            reserved[4] | data_bytes u32 | inval_bytes u32
//!      record = [record id] data_bytes invalidation_bytes
//! CN   links: next CN, composition, name (TX), source (SI), conversion (CC), data, unit, comment
//!      data: type u8 (0 value, 1 VLSD, 2 master, 3 virtual master, 4 sync, 5 MLSD, 6 virtual)
//!            | sync_type u8 (1 = time) | data_type u8 (0/1 uint LE/BE, 2/3 int LE/BE, 4/5 float
//!            LE/BE, 6.. text and bytes) | bit_offset u8 | byte_offset u32 | bit_count u32 |
//!            flags u32 (bit 0 all invalid, bit 1 invalidation bit used) | inval_bit_pos u32 | ...
//! CC   links: name, unit, comment, inverse, refs[ref_count] (TX of a formula or of table texts)
//!      data: type u8 | precision u8 | flags u16 | ref_count u16 | val_count u16 | phys min, max f64
//!            | val f64[val_count]   (conversion.rs: which types)
//! TX   data: UTF-8, NUL-terminated.          MD: XML, NUL-terminated.
//! SI   links: name, path, comment; data: type u8 | bus_type u8 | flags u8
//! DT   data: the records.
//! DZ   data: original id "DT" | zip_type u8 (0 deflate, 1 transposed + deflate) | reserved u8 |
//!            zip_parameter u32 (columns = record length when transposed) | original length u64 |
//!            compressed length u64 | zlib stream
//! DL   links: next DL, data blocks (DT | DZ)...;   HL  links: first DL
//! ```
//!
//! Samples whose invalidation bit is set are dropped (counted in a warning); channels holding text
//! or bytes, or with a text-valued conversion, are skipped with a warning naming them.

mod blocks;
mod conversion;
mod records;

use blocks::{u16_at, u32_at, u64_at, u8_at, xml_element, xml_properties, Block, Mdf};
use conversion::Conversion;
use records::{GroupLayout, Layout};

use crate::data::{DataError, Signal, SignalSet};

/// Whether `bytes` start with the MDF identification ("MDF     "; unfinalized files say "UnFinMF ").
pub fn is_mdf4(bytes: &[u8]) -> bool {
    bytes.starts_with(b"MDF     ") || bytes.starts_with(b"UnFinMF ")
}

/// More decoded samples than this (over all channels, 2^25 = 33.5 M) is refused rather than
/// allocated: at most about 512 MB of times and values, hours of a test drive.
const MAX_SAMPLES: usize = 1 << 25;

/// Reads an MDF 4.x file (`source` labels messages). Every numeric channel of every channel group
/// becomes a [`Signal`] with its group's master time; `metadata` carries the header fields.
pub fn read_mdf4(bytes: &[u8], source: &str) -> Result<SignalSet, DataError> {
    let mdf = Mdf { bytes, source };
    let version = identification(&mdf)?;
    let hd = mdf.block(64, "the header block", &[b"HD"])?;
    let mut set = SignalSet::new(source);
    set.metadata = header_metadata(&mdf, &hd, version)?;
    let mut index = 0;
    let mut samples = 0;
    for dg in mdf.chain(&hd, "data group", hd.link(0), b"DG", 0)? {
        let mut groups = Vec::new();
        for cg in mdf.chain(&dg, "channel group", dg.link(1), b"CG", 0)? {
            groups.push(read_group(&mdf, &cg, index, &mut set)?);
            index += 1;
        }
        if groups.is_empty() {
            continue;
        }
        let data = records::group_data(&mdf, &dg)?;
        let layouts: Vec<GroupLayout> = groups
            .iter()
            .map(|g| GroupLayout {
                record_id: g.record_id,
                record_len: g.record_len,
                vlsd: g.vlsd,
                label: format!("channel group '{}'", g.name),
            })
            .collect();
        let parts = records::split(&mdf, &dg, u8_at(dg.data, 0) as usize, &layouts, &data, &mut set.warnings)?;
        for (g, part) in groups.iter().zip(&parts) {
            decode_group(&mdf, g, part, &mut set, &mut samples)?;
        }
    }
    Ok(set)
}

/// Checks the ID block; returns the version number (e.g. 410).
fn identification(mdf: &Mdf) -> Result<u16, DataError> {
    let b = mdf.bytes;
    if b.len() < 64 {
        return Err(mdf.error(format!("{} bytes is too short for an MDF file (its identification block alone has 64)", b.len())));
    }
    if b.starts_with(b"UnFinMF ") {
        return Err(
            mdf.error("the MDF file is unfinalized (its logger did not close it); finalize it with the logger's tool or asammdf first")
        );
    }
    if !b.starts_with(b"MDF     ") {
        return Err(mdf.error("not an MDF file: it does not start with \"MDF     \""));
    }
    let text = String::from_utf8_lossy(&b[8..16]).trim().to_string();
    let version = u16_at(b, 28);
    let version = if version == 0 { text.replace('.', "").parse().unwrap_or(0) } else { version };
    if !(400..500).contains(&version) {
        return Err(mdf.error(format!(
            "MDF version {text} (identification block, offset 8) is not supported: SteerTune reads MDF 4.x; convert the file with asammdf or the logger's tool"
        )));
    }
    Ok(version)
}

fn header_metadata(mdf: &Mdf, hd: &Block, version: u16) -> Result<Vec<(String, String)>, DataError> {
    let mut meta = vec![("mdf_version".to_string(), format!("{}.{:02}", version / 100, version % 100))];
    let program = String::from_utf8_lossy(&mdf.bytes[16..24]).trim_matches(|c: char| c == '\0' || c.is_whitespace()).to_string();
    if !program.is_empty() {
        meta.push(("mdf_program".to_string(), program));
    }
    if hd.data.len() >= 8 {
        let ns = u64_at(hd.data, 0);
        let local = u8_at(hd.data, 12) & 1 == 1;
        meta.push(("start_time".to_string(), format!("{}{}", iso8601(ns), if local { "" } else { "Z" })));
    }
    let comment = mdf.text(hd, "the file comment", hd.link(5))?;
    if comment.starts_with('<') {
        if let Some(tx) = xml_element(&comment, "TX").filter(|t| !t.is_empty()) {
            meta.push(("comment".to_string(), tx));
        }
        meta.extend(xml_properties(&comment).into_iter().filter(|(_, v)| !v.is_empty()));
    } else if !comment.is_empty() {
        meta.push(("comment".to_string(), comment));
    }
    Ok(meta)
}

/// `YYYY-MM-DDTHH:MM:SS.fff` of nanoseconds since 1970 (civil-from-days, proleptic Gregorian).
fn iso8601(ns: u64) -> String {
    let secs = ns / 1_000_000_000;
    let millis = ns / 1_000_000 % 1000;
    let (days, rem) = ((secs / 86_400) as i64, secs % 86_400);
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!("{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}.{millis:03}", rem / 3600, rem / 60 % 60, rem % 60)
}

/// A channel group with its channels, as read from its CG and CN blocks.
struct Group {
    at: u64,
    name: String,
    record_id: u64,
    cycles: u64,
    vlsd: bool,
    data_bytes: usize,
    record_len: usize,
    channels: Vec<Channel>,
}

struct Channel {
    at: u64,
    name: String,
    unit: String,
    comment: String,
    cn_type: u8,
    sync_type: u8,
    layout: Layout,
    /// Byte and bit of the invalidation bit in the record, when the channel uses one.
    inval: Option<(usize, u8)>,
    conversion: Conversion,
}

fn read_group(mdf: &Mdf, cg: &Block, index: usize, set: &mut SignalSet) -> Result<Group, DataError> {
    let d = cg.data;
    if d.len() < 32 {
        return Err(mdf.block_error("##CG", cg.at, format!("its data section has {} bytes, fewer than the 32 the format needs", d.len())));
    }
    let name = mdf.plain_text(cg, "the acquisition name", cg.link(2))?;
    let name = if name.is_empty() { format!("group {index}") } else { name };
    if cg.link(3) != 0 {
        let si = mdf.follow(cg, "the acquisition source", cg.link(3), &[b"SI"])?;
        let source = mdf.plain_text(&si, "the source name", si.link(0))?;
        if !source.is_empty() {
            set.metadata.push((format!("{name} source"), source));
        }
    }
    let (data_bytes, inval_bytes) = (u32_at(d, 24) as usize, u32_at(d, 28) as usize);
    let mut g = Group {
        at: cg.at,
        record_id: u64_at(d, 0),
        cycles: u64_at(d, 8),
        vlsd: u16_at(d, 16) & 1 == 1,
        data_bytes,
        record_len: data_bytes + inval_bytes,
        channels: Vec::new(),
        name,
    };
    if g.vlsd {
        return Ok(g);
    }
    for cn in mdf.chain(cg, "channel", cg.link(1), b"CN", 0)? {
        if let Some(c) = read_channel(mdf, &cn, &g, set)? {
            g.channels.push(c);
        }
    }
    Ok(g)
}

/// A channel's description, or `None` (with a warning) when it cannot give numbers.
fn read_channel(mdf: &Mdf, cn: &Block, g: &Group, set: &mut SignalSet) -> Result<Option<Channel>, DataError> {
    let d = cn.data;
    if d.len() < 24 {
        return Err(mdf.block_error("##CN", cn.at, format!("its data section has {} bytes, fewer than the 24 the format needs", d.len())));
    }
    let name = mdf.plain_text(cn, "the channel name", cn.link(2))?;
    let (cn_type, sync_type, data_type) = (u8_at(d, 0), u8_at(d, 1), u8_at(d, 2));
    let layout = Layout { data_type, byte_offset: u32_at(d, 4) as usize, bit_offset: u8_at(d, 3) as u32, bit_count: u32_at(d, 8) };
    let flags = u32_at(d, 12);
    let mut skip = |why: String| {
        set.warnings.push(format!("{}: channel {name} of group '{}' is skipped: {why}", mdf.source, g.name));
        Ok(None)
    };
    let is_master = cn_type == 2 || cn_type == 3;
    if cn.link(1) != 0 {
        return skip("it is a structure or array (composition), which is not read".to_string());
    }
    match cn_type {
        0 | 2 | 3 | 6 => {}
        1 | 5 => return skip("its samples have variable length (text or bytes)".to_string()),
        4 => return skip("it is a synchronisation channel".to_string()),
        t => return skip(format!("channel type {t} is not one MDF 4.2 defines")),
    }
    let virtual_ = cn_type == 3 || cn_type == 6;
    if !virtual_ {
        if data_type > 5 {
            return skip(format!("it holds text, bytes or a date (data type {data_type}), not numbers"));
        }
        let valid_bits = if data_type >= 4 { matches!(layout.bit_count, 32 | 64) } else { (1..=64).contains(&layout.bit_count) };
        if !valid_bits {
            return skip(format!("{} bits is not a size SteerTune reads for data type {data_type}", layout.bit_count));
        }
        if layout.byte_offset.saturating_add(layout.span()) > g.data_bytes {
            return Err(mdf.block_error(
                "##CN",
                cn.at,
                format!("channel {name} reaches byte {} of a {}-byte record", layout.byte_offset + layout.span(), g.data_bytes),
            ));
        }
    }
    if flags & 1 == 1 && !is_master {
        return skip("the file marks all of its samples invalid".to_string());
    }
    let inval = if flags & 2 == 2 && !is_master {
        let pos = u32_at(d, 16) as usize;
        if g.data_bytes + pos / 8 >= g.record_len {
            return Err(mdf.block_error(
                "##CN",
                cn.at,
                format!("channel {name}'s invalidation bit {pos} lies outside its record's invalidation bytes"),
            ));
        }
        Some((g.data_bytes + pos / 8, (pos % 8) as u8))
    } else {
        None
    };
    let (conversion, cc_unit) = conversion::read(mdf, cn, cn.link(4), "the conversion")?;
    let conversion = match conversion {
        Ok(c) => c,
        Err(why) => return skip(why.0),
    };
    let unit = mdf.plain_text(cn, "the unit", cn.link(6))?;
    let comment = mdf.plain_text(cn, "the comment", cn.link(7))?;
    Ok(Some(Channel {
        at: cn.at,
        name,
        unit: if unit.is_empty() { cc_unit } else { unit },
        comment,
        cn_type,
        sync_type,
        layout,
        inval,
        conversion,
    }))
}

/// Raw values of `c` for each record: the stored value, or the record index for a virtual channel.
fn raw_values(c: &Channel, records: &[u8], record_len: usize, n: usize) -> Vec<f64> {
    if c.cn_type == 3 || c.cn_type == 6 {
        return (0..n).map(|i| i as f64).collect();
    }
    let mut out = Vec::new();
    records::extract(records, record_len, c.layout, &mut out);
    out
}

fn decode_group(mdf: &Mdf, g: &Group, records: &[u8], set: &mut SignalSet, samples: &mut usize) -> Result<(), DataError> {
    let data_channels = g.channels.iter().filter(|c| c.cn_type != 2 && c.cn_type != 3).count();
    if g.vlsd || data_channels == 0 {
        return Ok(());
    }
    let n = records.len().checked_div(g.record_len).unwrap_or(0);
    if n as u64 != g.cycles {
        set.warnings.push(format!(
            "{}: channel group '{}' declares {} records but its data holds {n}; the {n} were read",
            mdf.source, g.name, g.cycles
        ));
    }
    let skip_all = |set: &mut SignalSet, why: &str| {
        set.warnings.push(format!("{}: the {data_channels} channels of group '{}' are skipped: {why}", mdf.source, g.name));
        Ok(())
    };
    let Some(master) = g.channels.iter().find(|c| c.cn_type == 2 || c.cn_type == 3) else {
        return skip_all(set, "it has no master (time) channel");
    };
    if master.sync_type != 1 {
        return skip_all(set, &format!("its master channel {} is not a time (sync type {})", master.name, master.sync_type));
    }
    if n == 0 {
        return skip_all(set, "it has no records");
    }
    *samples = samples.saturating_add(n.saturating_mul(data_channels + 1));
    if *samples > MAX_SAMPLES {
        return Err(mdf.error(format!("the file decodes to more than {MAX_SAMPLES} samples; SteerTune does not load files this large")));
    }
    let mut time = raw_values(master, records, g.record_len, n);
    let integer_master = master.layout.is_integer() || master.cn_type == 3;
    master.conversion.apply_all(&mut time, integer_master);
    if let Some(i) = time.iter().position(|t| !t.is_finite()) {
        return Err(mdf.block_error(
            "##CG",
            g.at,
            format!("channel group '{}': time {} at record {} is not a number", g.name, time[i], i + 1),
        ));
    }
    if let Some(i) = time.windows(2).position(|w| w[1] <= w[0]) {
        return Err(mdf.block_error(
            "##CG",
            g.at,
            format!(
                "channel group '{}': time {} s at record {} is not after {} s at record {}; time must increase",
                g.name,
                time[i + 1],
                i + 2,
                time[i],
                i + 1
            ),
        ));
    }
    for c in g.channels.iter().filter(|c| c.cn_type != 2 && c.cn_type != 3) {
        let integer = c.layout.is_integer() || c.cn_type == 6;
        let mut values = raw_values(c, records, g.record_len, n);
        c.conversion.apply_all(&mut values, integer);
        let mut times = time.clone();
        if let Some((byte, bit)) = c.inval {
            let valid: Vec<bool> = records.chunks_exact(g.record_len).map(|r| r[byte] >> bit & 1 == 0).collect();
            let dropped = valid.iter().filter(|v| !**v).count();
            if dropped == n {
                set.warnings.push(format!(
                    "{}: channel {} of group '{}' is skipped: all {n} of its samples are marked invalid in the file",
                    mdf.source, c.name, g.name
                ));
                continue;
            }
            if dropped > 0 {
                let mut keep = valid.iter();
                values.retain(|_| *keep.next().expect("one flag per record"));
                let mut keep = valid.iter();
                times.retain(|_| *keep.next().expect("one flag per record"));
                set.warnings.push(format!(
                    "{}: channel {} of group '{}': {dropped} of {n} samples are marked invalid in the file and were dropped",
                    mdf.source, c.name, g.name
                ));
            }
        }
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(mdf.block_error(
                "##CN",
                c.at,
                format!("channel {} of group '{}': value {} at record {} is not a number", c.name, g.name, values[i], i + 1),
            ));
        }
        let resolution = if integer { c.conversion.slope() } else { None };
        set.signals.push(Signal {
            name: c.name.clone(),
            group: g.name.clone(),
            unit: c.unit.clone(),
            comment: c.comment.clone(),
            time_s: times,
            values,
            resolution,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn start_time_is_formatted_in_utc() {
        assert_eq!(iso8601(0), "1970-01-01T00:00:00.000");
        // 2024-05-17 09:30:00 UTC (leap year, after February).
        assert_eq!(iso8601(1_715_938_200_123_000_000), "2024-05-17T09:30:00.123");
        assert_eq!(iso8601(951_782_400 * 1_000_000_000), "2000-02-29T00:00:00.000");
    }

    #[test]
    fn identification_is_checked() {
        let mut id = b"MDF     3.30    test    ".to_vec();
        id.resize(64, 0);
        id[28..30].copy_from_slice(&330u16.to_le_bytes());
        let e = read_mdf4(&id, "old.mdf").unwrap_err().to_string();
        assert_eq!(e, "old.mdf: MDF version 3.30 (identification block, offset 8) is not supported: SteerTune reads MDF 4.x; convert the file with asammdf or the logger's tool");
        assert!(read_mdf4(b"MDF", "s.mf4").unwrap_err().to_string().contains("too short"));
        assert!(read_mdf4(&[b'x'; 80], "s.mf4").unwrap_err().to_string().contains("not an MDF file"));
        assert!(is_mdf4(&id) && !is_mdf4(b"time_s,x\n"));
    }
}
