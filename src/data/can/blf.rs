//! Vector Binary Logging Format (`.blf`, written by CANoe, CANalyzer, CANape and python-can;
//! MODEL.md §15.1), read object by object without allocating per frame.
//!
//! The layout (little-endian throughout):
//! - a file header `LOGG`, its size (u32), application and format versions, file and uncompressed
//!   sizes, object counts, then the measurement's start and stop as Windows `SYSTEMTIME`s (eight
//!   u16: year, month, weekday, day, hour, minute, second, millisecond) at byte 40;
//! - objects, each `LOBJ`, header size (u16), header version (u16), object size (u32), object type
//!   (u32), padded to four bytes. Header version 1 adds flags (u32), client index, object version,
//!   timestamp (u64); version 2 adds flags, timestamp status, object version, timestamp and the
//!   original timestamp. Flags 1: the timestamp counts 10 µs, flags 2: nanoseconds, from the start;
//! - log containers (type 10): a compression method (0 none, 2 zlib), the uncompressed size, then
//!   the inner objects, which may continue into the next container;
//! - frames: CAN_MESSAGE (1) and CAN_MESSAGE2 (86) `channel u16, flags u8, dlc u8, id u32, data[8]`;
//!   CAN_FD_MESSAGE (100) adds frame length, bit count, FD flags and the valid byte count before
//!   64 data bytes; CAN_FD_MESSAGE_64 (101) has its own 40-byte body before the data. Bit 31 of the
//!   id marks an extended id; flag 0x80 (0x10 in FD_64) a remote frame. Error frames, markers and
//!   every other object type carry no data and are counted, not decoded.
//!
//! A damaged object is skipped to the next `LOBJ` signature and counted; a file cut inside an
//! object ends there with what came before. Each container inflates to at most
//! [`MAX_CONTAINER_BYTES`], the file to at most [`MAX_INFLATED_BYTES`], so no file can make the
//! reader allocate or work without bound.

use std::io::Read;

use super::logfile::{Frame, LogStats};
use crate::data::csv_text::days_from_civil;
use crate::data::DataError;

/// The largest inflated container read (CANoe writes 128 kB ones).
pub const MAX_CONTAINER_BYTES: usize = 64 << 20;
/// The most inflated bytes one file may yield; the rest is not read, with a note.
pub const MAX_INFLATED_BYTES: u64 = 4 << 30;
/// An inner object larger than this is damage, not a frame.
const MAX_OBJECT_BYTES: usize = 1 << 20;

const LOG_CONTAINER: u32 = 10;
const CAN_MESSAGE: u32 = 1;
const CAN_MESSAGE2: u32 = 86;
const CAN_FD_MESSAGE: u32 = 100;
const CAN_FD_MESSAGE_64: u32 = 101;

/// Whether `bytes` start like a BLF file.
pub fn is_blf(bytes: &[u8]) -> bool {
    bytes.starts_with(b"LOGG")
}

fn u16_at(b: &[u8], i: usize) -> Option<u16> {
    b.get(i..i + 2).map(|s| u16::from_le_bytes([s[0], s[1]]))
}
fn u32_at(b: &[u8], i: usize) -> Option<u32> {
    b.get(i..i + 4).map(|s| u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
}
fn u64_at(b: &[u8], i: usize) -> Option<u64> {
    b.get(i..i + 8).map(|s| u64::from_le_bytes(s.try_into().expect("eight bytes")))
}

/// The header's start `SYSTEMTIME` at `at` as Unix seconds; None when it is zero or no date.
fn start_seconds(b: &[u8], at: usize) -> Option<f64> {
    let f: Vec<i64> = (0..8).map(|k| u16_at(b, at + 2 * k).map(i64::from)).collect::<Option<_>>()?;
    let (y, mo, d, h, mi, s, ms) = (f[0], f[1], f[3], f[4], f[5], f[6], f[7]);
    let valid = (1970..=9999).contains(&y) && (1..=12).contains(&mo) && (1..=31).contains(&d) && h < 24 && mi < 60 && s < 61 && ms < 1000;
    valid.then(|| (days_from_civil(y, mo, d) * 86_400 + h * 3600 + mi * 60 + s) as f64 + ms as f64 / 1e3)
}

/// The next `LOBJ` at `pos` or within the seven padding bytes after it.
fn signature_near(b: &[u8], pos: usize) -> Option<usize> {
    (pos..pos.saturating_add(8)).find(|&i| b.get(i..i + 4) == Some(b"LOBJ"))
}

/// The next `LOBJ` anywhere from `pos` on (resynchronising after damage).
fn next_signature(b: &[u8], pos: usize) -> Option<usize> {
    b.get(pos..)?.windows(4).position(|w| w == b"LOBJ").map(|i| pos + i)
}

/// What one inner object was.
enum Object {
    Frame {
        time_s: f64,
        channel: u16,
        id: u32,
        extended: bool,
        len: usize,
    },
    NonData,
    /// Not a well-formed object: resynchronise after the signature.
    Bad,
}

/// Parses the object whose signature is at `p` in `b` (the whole object is in `b`), copying its
/// data bytes into `data`.
fn parse_object(b: &[u8], p: usize, size: usize, start_s: f64, data: &mut [u8; 64]) -> Object {
    let (Some(header_size), Some(version), Some(kind)) = (u16_at(b, p + 4), u16_at(b, p + 6), u32_at(b, p + 12)) else {
        return Object::Bad;
    };
    let (fixed, flags, stamp) = match version {
        1 | 2 => (if version == 1 { 32 } else { 40 }, u32_at(b, p + 16), u64_at(b, p + 24)),
        _ => return Object::NonData,
    };
    let (Some(flags), Some(stamp)) = (flags, stamp) else { return Object::Bad };
    // The body starts after the header the object declares, when that is plausible.
    let header_size = usize::from(header_size);
    let body_at = if (fixed..=size).contains(&header_size) { header_size } else { fixed };
    if body_at > size {
        return Object::Bad;
    }
    let body = &b[p + body_at..p + size];
    let time_s = start_s + stamp as f64 * if flags == 1 { 1e-5 } else { 1e-9 };
    let frame = |channel: u16, raw_id: u32, len: usize| Object::Frame {
        time_s,
        channel,
        id: raw_id & 0x1FFF_FFFF,
        extended: raw_id & 0x8000_0000 != 0,
        len,
    };
    match kind {
        CAN_MESSAGE | CAN_MESSAGE2 => {
            let (Some(channel), Some(id)) = (u16_at(body, 0), u32_at(body, 4)) else { return Object::Bad };
            if body.len() < 16 {
                return Object::Bad;
            }
            if body[2] & 0x80 != 0 {
                return Object::NonData;
            }
            let len = usize::from(body[3]).min(8);
            data[..len].copy_from_slice(&body[8..8 + len]);
            frame(channel, id, len)
        }
        CAN_FD_MESSAGE => {
            let (Some(channel), Some(id)) = (u16_at(body, 0), u32_at(body, 4)) else { return Object::Bad };
            if body.len() < 20 {
                return Object::Bad;
            }
            if body[2] & 0x80 != 0 {
                return Object::NonData;
            }
            let len = usize::from(body[14]).min(64).min(body.len() - 20);
            data[..len].copy_from_slice(&body[20..20 + len]);
            frame(channel, id, len)
        }
        CAN_FD_MESSAGE_64 => {
            let (Some(id), Some(fd_flags)) = (u32_at(body, 4), u32_at(body, 12)) else { return Object::Bad };
            if body.len() < 40 {
                return Object::Bad;
            }
            if fd_flags & 0x10 != 0 {
                return Object::NonData;
            }
            let len = usize::from(body[2]).min(64).min(body.len() - 40);
            data[..len].copy_from_slice(&body[40..40 + len]);
            frame(u16::from(body[0]), id, len)
        }
        _ => Object::NonData,
    }
}

/// The reader's state across containers.
struct Reader<'f, F> {
    stats: LogStats,
    start_s: f64,
    data: [u8; 64],
    iface: String,
    f: &'f mut F,
    stopped: bool,
}

impl<F: FnMut(&Frame) -> bool> Reader<'_, F> {
    fn bad(&mut self, at: usize, what: &str) {
        self.stats.skipped_lines += 1;
        if self.stats.first_skipped.is_none() {
            self.stats.first_skipped = Some((self.stats.lines.max(1), format!("{what} at byte {at}")));
        }
    }

    /// Reads the whole objects of `b` from its start; returns where the unread rest begins (an
    /// object that continues in the next container). `offset`: where `b` sits in the file, for
    /// messages (inflated streams count from their container).
    fn objects(&mut self, b: &[u8], offset: usize) -> usize {
        let mut pos = 0;
        while !self.stopped {
            let Some(p) = signature_near(b, pos) else {
                if b.len().saturating_sub(pos) < 16 {
                    return pos;
                }
                match next_signature(b, pos) {
                    Some(q) => {
                        self.bad(offset + pos, "bytes that are no object");
                        pos = q;
                        continue;
                    }
                    // The rest may be the start of an object cut by the container's end.
                    None => return b.len().saturating_sub(3).max(pos),
                }
            };
            let Some(size) = u32_at(b, p + 8).map(|s| s as usize) else { return p };
            if !(16..=MAX_OBJECT_BYTES).contains(&size) {
                self.bad(offset + p, "an object of impossible size");
                pos = p + 4;
                continue;
            }
            if p + size > b.len() {
                return p;
            }
            self.stats.lines += 1;
            match parse_object(b, p, size, self.start_s, &mut self.data) {
                Object::Frame { time_s, channel, id, extended, len } => {
                    self.stats.frames += 1;
                    self.iface.clear();
                    self.iface.push_str(&channel.to_string());
                    let frame = Frame { line: self.stats.lines, time_s, iface: &self.iface, id, extended, data: &self.data[..len] };
                    if !(self.f)(&frame) {
                        self.stopped = true;
                    }
                }
                Object::NonData => self.stats.non_data += 1,
                Object::Bad => self.bad(offset + p, "a damaged object"),
            }
            pos = p + size;
        }
        pos
    }
}

/// Calls `f` for every data frame of the BLF file `bytes` until it returns `false`. Several BLF
/// files one after another (one drive's logs read together) are read in turn, each on its own
/// start time. Fails only when `bytes` are no BLF file.
pub fn for_each_frame(bytes: &[u8], source: &str, mut f: impl FnMut(&Frame) -> bool) -> Result<LogStats, DataError> {
    let mut r = Reader {
        stats: LogStats { binary: true, ..LogStats::default() },
        start_s: 0.0,
        data: [0; 64],
        iface: String::new(),
        f: &mut f,
        stopped: false,
    };
    let mut pending: Vec<u8> = Vec::new();
    let mut chunk: Vec<u8> = Vec::new();
    let mut inflated: u64 = 0;
    let mut pos = 0usize;
    let mut notes: Vec<String> = Vec::new();
    while pos < bytes.len() && !r.stopped {
        // A file header: this file's, or the next one's of logs read together.
        if bytes[pos..].starts_with(b"LOGG") {
            let size = u32_at(bytes, pos + 4).map_or(0, |s| s as usize);
            if !(72..=1 << 16).contains(&size) || pos + size > bytes.len() {
                if pos == 0 {
                    return Err(DataError::in_file(source, format!("not a readable BLF file: its header claims {size} bytes")));
                }
                r.bad(pos, "a damaged file header");
                pos += 4;
                continue;
            }
            r.start_s = start_seconds(bytes, pos + 40).unwrap_or(0.0);
            pending.clear();
            pos += size;
            continue;
        }
        let Some(p) = signature_near(bytes, pos) else {
            if bytes.len() - pos < 16 {
                break;
            }
            match next_signature(bytes, pos) {
                Some(q) => {
                    r.bad(pos, "bytes that are no object");
                    pos = q;
                    continue;
                }
                None => {
                    r.bad(pos, "bytes that are no object");
                    break;
                }
            }
        };
        let size = u32_at(bytes, p + 8).map_or(0, |s| s as usize);
        let kind = u32_at(bytes, p + 12).unwrap_or(0);
        if size < 16 {
            r.bad(p, "an object of impossible size");
            pos = p + 4;
            continue;
        }
        if p + size > bytes.len() {
            notes.push(format!("the file ends inside an object at byte {p}; the frames before it loaded"));
            break;
        }
        if kind == LOG_CONTAINER {
            let method = u16_at(bytes, p + 16).unwrap_or(u16::MAX);
            let payload = &bytes[(p + 32).min(p + size)..p + size];
            chunk.clear();
            let ok = match method {
                0 => {
                    chunk.extend_from_slice(payload);
                    true
                }
                2 => {
                    let mut z = flate2::read::ZlibDecoder::new(payload).take(MAX_CONTAINER_BYTES as u64 + 1);
                    z.read_to_end(&mut chunk).is_ok() && chunk.len() <= MAX_CONTAINER_BYTES
                }
                _ => false,
            };
            if !ok {
                r.bad(
                    p,
                    if method == 0 || method == 2 { "a container that does not inflate" } else { "a container of unknown compression" },
                );
                chunk.clear();
            }
            inflated += chunk.len() as u64;
            if inflated > MAX_INFLATED_BYTES {
                notes.push(format!(
                    "the file inflates to more than {} GiB; the objects after byte {p} were not read",
                    MAX_INFLATED_BYTES >> 30
                ));
                break;
            }
            pending.extend_from_slice(&chunk);
            let used = r.objects(&pending, p);
            pending.drain(..used);
        } else if pending.is_empty() {
            // An object outside any container, as some writers keep them.
            r.objects(&bytes[p..p + size], p);
        } else {
            r.bad(p, "an object between containers cutting one in two");
            pending.clear();
        }
        pos = p + size;
    }
    if !pending.is_empty() && !r.stopped {
        notes.push(format!("the last container ends inside an object; its {} bytes were not read", pending.len()));
    }
    r.stats.notes = notes;
    Ok(r.stats)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One CAN_MESSAGE object (header version 1, nanoseconds).
    fn can_object(t_ns: u64, channel: u16, id: u32, data: &[u8]) -> Vec<u8> {
        let mut body = Vec::new();
        body.extend_from_slice(&channel.to_le_bytes());
        body.push(0);
        body.push(data.len() as u8);
        body.extend_from_slice(&id.to_le_bytes());
        let mut d = [0u8; 8];
        d[..data.len()].copy_from_slice(data);
        body.extend_from_slice(&d);
        object(1, t_ns, &body)
    }

    fn object(kind: u32, t_ns: u64, body: &[u8]) -> Vec<u8> {
        let size = 32 + body.len();
        let mut o = b"LOBJ".to_vec();
        o.extend_from_slice(&32u16.to_le_bytes());
        o.extend_from_slice(&1u16.to_le_bytes());
        o.extend_from_slice(&(size as u32).to_le_bytes());
        o.extend_from_slice(&kind.to_le_bytes());
        o.extend_from_slice(&2u32.to_le_bytes());
        o.extend_from_slice(&[0; 4]);
        o.extend_from_slice(&t_ns.to_le_bytes());
        o.extend_from_slice(body);
        o.resize(size.next_multiple_of(4), 0);
        o
    }

    fn header() -> Vec<u8> {
        let mut h = b"LOGG".to_vec();
        h.extend_from_slice(&144u32.to_le_bytes());
        h.resize(40, 0);
        // 2018-08-02 (a Thursday) 17:13:20.500 UTC.
        for v in [2018u16, 8, 4, 2, 17, 13, 20, 500] {
            h.extend_from_slice(&v.to_le_bytes());
        }
        h.resize(144, 0);
        h
    }

    fn container(inner: &[u8], zlib: bool) -> Vec<u8> {
        let payload = if zlib {
            use std::io::Write;
            let mut e = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
            e.write_all(inner).unwrap();
            e.finish().unwrap()
        } else {
            inner.to_vec()
        };
        let mut c = b"LOBJ".to_vec();
        c.extend_from_slice(&16u16.to_le_bytes());
        c.extend_from_slice(&1u16.to_le_bytes());
        c.extend_from_slice(&((32 + payload.len()) as u32).to_le_bytes());
        c.extend_from_slice(&LOG_CONTAINER.to_le_bytes());
        c.extend_from_slice(&(if zlib { 2u16 } else { 0 }).to_le_bytes());
        c.extend_from_slice(&[0; 6]);
        c.extend_from_slice(&(inner.len() as u32).to_le_bytes());
        c.extend_from_slice(&[0; 4]);
        c.extend_from_slice(&payload);
        let padded = c.len() + c.len() % 4;
        c.resize(padded, 0);
        c
    }

    /// (object number, time, interface, id, extended, data) of each frame.
    type Row = (usize, f64, String, u32, bool, Vec<u8>);

    fn read(bytes: &[u8]) -> (Vec<Row>, LogStats) {
        let mut out = Vec::new();
        let stats = for_each_frame(bytes, "t.blf", |f| {
            out.push((f.line, f.time_s, f.iface.to_string(), f.id, f.extended, f.data.to_vec()));
            true
        })
        .unwrap();
        (out, stats)
    }

    #[test]
    fn frames_in_plain_and_compressed_containers_split_across_them() {
        let start = (days_from_civil(2018, 8, 2) * 86_400 + 17 * 3600 + 13 * 60 + 20) as f64 + 0.5;
        assert_eq!(days_from_civil(1970, 1, 1), 0);
        assert_eq!(days_from_civil(2000, 3, 1), 11_017);
        let mut inner = can_object(1_000_000, 1, 0x260, &[1, 2, 3]);
        inner.extend(can_object(2_500_000, 2, 0x18FE_F100 | 0x8000_0000, &[9; 8]));
        inner.extend(object(73, 3_000_000, &[0; 40]));
        for zlib in [false, true] {
            // The second object starts in the first container and ends in the second.
            let cut = inner.len() / 2;
            let mut file = header();
            file.extend(container(&inner[..cut], zlib));
            file.extend(container(&inner[cut..], zlib));
            let (f, s) = read(&file);
            assert_eq!(f.len(), 2, "zlib {zlib}: {s:?}");
            assert_eq!((f[0].0, f[0].2.as_str(), f[0].3, f[0].4, f[0].5.clone()), (1, "1", 0x260, false, vec![1, 2, 3]));
            assert!((f[0].1 - (start + 0.001)).abs() < 1e-6, "{} against {start}", f[0].1);
            assert_eq!((f[1].3, f[1].4, f[1].5.len()), (0x18FE_F100, true, 8));
            assert!((f[1].1 - f[0].1 - 0.0015).abs() < 1e-6);
            assert_eq!((s.non_data, s.skipped_lines, s.notes.len()), (1, 0, 0), "the error frame counted");
        }
    }

    #[test]
    fn damage_is_skipped_and_a_cut_file_keeps_its_frames() {
        let mut inner = can_object(1_000, 1, 0x10, &[1]);
        inner.extend_from_slice(b"garbage!garbage!garbage!");
        inner.extend(can_object(2_000, 1, 0x11, &[2]));
        let mut file = header();
        file.extend(container(&inner, true));
        let (f, s) = read(&file);
        assert_eq!(f.iter().map(|r| r.3).collect::<Vec<_>>(), vec![0x10, 0x11]);
        assert_eq!(s.skipped_lines, 1, "{s:?}");
        let cut = &file[..file.len() - 10];
        let (f, s) = read(cut);
        assert!(f.is_empty() && s.notes.iter().any(|n| n.contains("ends inside an object")), "{s:?}");
        let mut bare = header();
        bare.extend(can_object(5_000, 3, 0x7FF, &[7, 7]));
        let (f, _) = read(&bare);
        assert_eq!((f.len(), f[0].2.as_str()), (1, "3"), "an object outside a container");
        assert!(for_each_frame(b"LOGG\xff\xff\xff\xff", "x.blf", |_| true).is_err());
    }
}
