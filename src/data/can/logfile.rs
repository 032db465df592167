//! Raw CAN log text, read line by line without allocating per frame:
//!
//! - SocketCAN `candump -l`: `(1436509052.249713) can0 123#DEADBEEF` — time in seconds, interface,
//!   id in hex (8 digits = extended), `#`, data bytes in hex; CAN FD frames use `##` and a flags
//!   nibble before the data; `123#R` is a remote frame (no data, skipped and counted).
//! - Vector ASC: a header (`date …`, `base hex|dec  timestamps absolute|relative`), then lines
//!   `   0.004000 1  7E8x  Rx   d 8 02 10 00 00 00 00 00 00 …` — time, channel, id (`x` suffix =
//!   extended), direction, `d` (data) or `r` (remote), length, bytes. Event lines (`Start of
//!   measurement`, `ErrorFrame`, statistics, `Begin/End Triggerblock`) are counted, not frames.
//!
//! A line that is neither a frame nor a known event is skipped; the count and the first such line
//! are reported so nothing is lost silently.

use crate::data::DataError;

/// One frame, borrowed from the reader's buffers.
#[derive(Debug)]
pub struct Frame<'a> {
    /// 1-based line in the file.
    pub line: usize,
    pub time_s: f64,
    pub iface: &'a str,
    pub id: u32,
    pub extended: bool,
    pub data: &'a [u8],
}

/// Which text format a log is in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LogFormat {
    Candump,
    Asc,
    /// PEAK PCAN-View trace, version 1.x or 2.x (`;$FILEVERSION=`).
    Trc,
    /// Vector binary logging format (`can::blf`).
    Blf,
}

/// What a pass over a log saw besides frames.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LogStats {
    pub lines: usize,
    pub frames: usize,
    /// Remote and error frames, ASC events: legitimate lines that carry no data.
    pub non_data: usize,
    /// Lines that are not frames; the first one is kept for the message.
    pub skipped_lines: usize,
    pub first_skipped: Option<(usize, String)>,
    /// A binary log: `lines` count objects and a frame's `line` is its object's number.
    pub binary: bool,
    /// Sentences on what could not be read (a file cut inside an object).
    pub notes: Vec<String>,
}

impl LogStats {
    /// What a frame's `line` counts: "line" or, in a binary log, "object".
    pub fn place(&self) -> &'static str {
        if self.binary {
            "object"
        } else {
            "line"
        }
    }
}

/// The format of a log from its first non-blank lines, or `None` if it is neither.
pub fn detect_format(bytes: &[u8]) -> Option<LogFormat> {
    // Vector BLF's magic; its objects are read by `can::blf`.
    if bytes.starts_with(b"LOGG") {
        return Some(LogFormat::Blf);
    }
    let head = &bytes[..bytes.len().min(4096)];
    let text = String::from_utf8_lossy(head);
    for line in text.lines().map(str::trim).filter(|l| !l.is_empty()).take(20) {
        if line.starts_with('(') && line.contains('#') {
            return Some(LogFormat::Candump);
        }
        let lower = line.to_ascii_lowercase();
        if lower.starts_with(";$fileversion=") {
            return Some(LogFormat::Trc);
        }
        if lower.starts_with("date ") || lower.starts_with("base ") || lower.starts_with("begin triggerblock") {
            return Some(LogFormat::Asc);
        }
    }
    None
}

/// Calls `f` for every data frame of the text log `bytes` until it returns `false` (a BLF file is
/// read by `can::blf`; `can::for_each_frame` chooses). Fails only when the file is not a CAN log.
pub fn for_each_text_frame(bytes: &[u8], source: &str, mut f: impl FnMut(&Frame) -> bool) -> Result<LogStats, DataError> {
    let format = detect_format(bytes).ok_or_else(|| {
        DataError::in_file(
            source,
            "not a CAN log: expected candump -l lines \"(TIME) IFACE ID#DATA\", a Vector ASC header, a PCAN trace's ;$FILEVERSION line or a BLF file",
        )
    })?;
    let mut stats = LogStats::default();
    let mut asc = AscState { hex: true, relative_base: None };
    let mut trc = TrcState::default();
    let mut data = [0u8; 64];
    for (i, raw) in bytes.split(|&b| b == b'\n').enumerate() {
        let line = trim_ascii(raw);
        if line.is_empty() {
            continue;
        }
        stats.lines += 1;
        let outcome = match format {
            LogFormat::Candump => parse_candump(line, &mut data),
            LogFormat::Asc => parse_asc(line, &mut data, &mut asc),
            LogFormat::Trc => parse_trc(line, &mut data, &mut trc),
            // Read by `can::blf`; no line of it is text.
            LogFormat::Blf => Parsed::Bad,
        };
        match outcome {
            Parsed::Frame { time_s, iface, id, extended, len } => {
                stats.frames += 1;
                let iface = std::str::from_utf8(iface).unwrap_or("?");
                if !f(&Frame { line: i + 1, time_s, iface, id, extended, data: &data[..len] }) {
                    break;
                }
            }
            Parsed::NonData => stats.non_data += 1,
            Parsed::Bad => {
                stats.skipped_lines += 1;
                if stats.first_skipped.is_none() {
                    let text = String::from_utf8_lossy(&line[..line.len().min(60)]).into_owned();
                    stats.first_skipped = Some((i + 1, text));
                }
            }
        }
    }
    Ok(stats)
}

enum Parsed<'a> {
    Frame { time_s: f64, iface: &'a [u8], id: u32, extended: bool, len: usize },
    NonData,
    Bad,
}

fn trim_ascii(b: &[u8]) -> &[u8] {
    let start = b.iter().position(|c| !c.is_ascii_whitespace()).unwrap_or(b.len());
    let end = b.iter().rposition(|c| !c.is_ascii_whitespace()).map_or(start, |e| e + 1);
    &b[start..end.max(start)]
}

fn hex_digit(c: u8) -> Option<u8> {
    match c {
        b'0'..=b'9' => Some(c - b'0'),
        b'a'..=b'f' => Some(c - b'a' + 10),
        b'A'..=b'F' => Some(c - b'A' + 10),
        _ => None,
    }
}

fn parse_hex_u32(s: &[u8]) -> Option<u32> {
    if s.is_empty() || s.len() > 8 {
        return None;
    }
    s.iter().try_fold(0u32, |acc, &c| Some((acc << 4) | u32::from(hex_digit(c)?)))
}

fn parse_dec_u32(s: &[u8]) -> Option<u32> {
    if s.is_empty() || s.len() > 10 {
        return None;
    }
    s.iter().try_fold(0u32, |acc, &c| acc.checked_mul(10)?.checked_add(u32::from(c.checked_sub(b'0').filter(|d| *d < 10)?)))
}

fn parse_f64(s: &[u8]) -> Option<f64> {
    std::str::from_utf8(s).ok()?.parse::<f64>().ok().filter(|v| v.is_finite())
}

/// `(TIME) IFACE ID#DATA`, `ID##FDATA` (CAN FD), `ID#R` (remote).
fn parse_candump<'a>(line: &'a [u8], data: &mut [u8; 64]) -> Parsed<'a> {
    let Some(rest) = line.strip_prefix(b"(") else { return Parsed::Bad };
    let Some(close) = rest.iter().position(|&c| c == b')') else { return Parsed::Bad };
    let Some(time_s) = parse_f64(&rest[..close]) else { return Parsed::Bad };
    let mut fields = rest[close + 1..].split(|c| c.is_ascii_whitespace()).filter(|f| !f.is_empty());
    let (Some(iface), Some(frame)) = (fields.next(), fields.next()) else { return Parsed::Bad };
    let Some(hash) = frame.iter().position(|&c| c == b'#') else { return Parsed::Bad };
    let id_text = &frame[..hash];
    let Some(id) = parse_hex_u32(id_text) else { return Parsed::Bad };
    let extended = id_text.len() > 3;
    if extended && id & 0x2000_0000 != 0 {
        return Parsed::NonData; // error frame (CAN_ERR_FLAG)
    }
    let mut payload = &frame[hash + 1..];
    if let Some(fd) = payload.strip_prefix(b"#") {
        // CAN FD: one flags nibble, then the data.
        if fd.is_empty() || hex_digit(fd[0]).is_none() {
            return Parsed::Bad;
        }
        payload = &fd[1..];
    } else if payload.first().is_some_and(|c| *c == b'R' || *c == b'r') {
        return Parsed::NonData;
    }
    // Data may carry '.' separators (candump -l does not write them, cansend accepts them).
    let mut len = 0;
    let mut pending: Option<u8> = None;
    for &c in payload {
        if c == b'.' {
            continue;
        }
        let Some(d) = hex_digit(c) else { return Parsed::Bad };
        match pending.take() {
            None => pending = Some(d),
            Some(h) => {
                if len == data.len() {
                    return Parsed::Bad;
                }
                data[len] = (h << 4) | d;
                len += 1;
            }
        }
    }
    if pending.is_some() {
        return Parsed::Bad;
    }
    Parsed::Frame { time_s, iface, id: id & 0x1FFF_FFFF, extended, len }
}

struct AscState {
    hex: bool,
    /// Not used for offsets: ASC times are relative to the measurement start either way; kept to
    /// tell a header line from a frame.
    relative_base: Option<bool>,
}

fn parse_asc<'a>(line: &'a [u8], data: &mut [u8; 64], st: &mut AscState) -> Parsed<'a> {
    let lower_start = |p: &[u8]| line.len() >= p.len() && line[..p.len()].eq_ignore_ascii_case(p);
    if lower_start(b"base ") {
        let text = String::from_utf8_lossy(line).to_ascii_lowercase();
        st.hex = !text.contains("base dec");
        st.relative_base = Some(text.contains("relative"));
        return Parsed::NonData;
    }
    if lower_start(b"date ")
        || lower_start(b"//")
        || lower_start(b"begin triggerblock")
        || lower_start(b"end triggerblock")
        || lower_start(b"internal events")
        || lower_start(b"no internal events")
    {
        return Parsed::NonData;
    }
    let mut fields = line.split(|c| c.is_ascii_whitespace()).filter(|f| !f.is_empty());
    let Some(time_s) = fields.next().and_then(parse_f64) else { return Parsed::Bad };
    let Some(channel) = fields.next() else { return Parsed::Bad };
    if !channel.iter().all(u8::is_ascii_digit) {
        // "Start of measurement", "CANFD …", "ErrorFrame" without a channel, statistics: events.
        return Parsed::NonData;
    }
    let Some(id_field) = fields.next() else { return Parsed::Bad };
    let (id_text, extended) = match id_field.last() {
        Some(b'x') | Some(b'X') => (&id_field[..id_field.len() - 1], true),
        _ => (id_field, false),
    };
    let id = if st.hex { parse_hex_u32(id_text) } else { parse_dec_u32(id_text) };
    let Some(id) = id else {
        // "ErrorFrame", "Statistic:", "SV:" etc. after the channel are events.
        return if id_field.iter().any(u8::is_ascii_lowercase) || id_field.ends_with(b":") { Parsed::NonData } else { Parsed::Bad };
    };
    let Some(_dir) = fields.next() else { return Parsed::Bad };
    match fields.next() {
        Some(b"d") | Some(b"D") => {}
        Some(b"r") | Some(b"R") => return Parsed::NonData,
        _ => return Parsed::Bad,
    }
    let Some(dlc) = fields.next().and_then(parse_hex_u32) else { return Parsed::Bad };
    let len = dlc as usize;
    if len > 8 {
        return Parsed::Bad; // classic CAN lines carry at most 8 bytes; FD lines start with "CANFD"
    }
    for slot in data.iter_mut().take(len) {
        let Some(b) = fields.next() else { return Parsed::Bad };
        if b.len() != 2 {
            return Parsed::Bad;
        }
        match (hex_digit(b[0]), hex_digit(b[1])) {
            (Some(h), Some(l)) => *slot = (h << 4) | l,
            _ => return Parsed::Bad,
        }
    }
    Parsed::Frame { time_s, iface: channel, id, extended, len }
}

/// A PCAN trace's header as read so far: its version and, from 2.0 on, its column letters.
#[derive(Default)]
struct TrcState {
    /// Major version (1 or 2; 0 before the `$FILEVERSION` line).
    major: u32,
    /// `$COLUMNS=N,O,T,B,I,d,R,L,D` (2.x; 2.0 without the line: N,O,T,I,d,l,D).
    columns: Vec<u8>,
}

/// Two hex digits, one byte.
fn hex_byte(b: &[u8]) -> Option<u8> {
    match b {
        [h, l] => Some((hex_digit(*h)? << 4) | hex_digit(*l)?),
        _ => None,
    }
}

/// Data bytes into `data`: `len` two-digit fields.
fn trc_bytes<'a>(fields: &mut impl Iterator<Item = &'a [u8]>, len: usize, data: &mut [u8; 64]) -> Option<()> {
    if len > data.len() {
        return None;
    }
    for slot in data.iter_mut().take(len) {
        *slot = hex_byte(fields.next()?)?;
    }
    Some(())
}

/// The byte count of a CAN FD length code.
fn fd_len(code: usize) -> usize {
    match code {
        0..=8 => code,
        9 => 12,
        10 => 16,
        11 => 20,
        12 => 24,
        13 => 32,
        14 => 48,
        _ => 64,
    }
}

/// A PCAN-View trace line. 1.x: `N) OFFSET_MS [BUS] [Rx|Tx] ID [-] DLC BYTES…` (1.0 without the
/// direction; `Warng`/`Error` lines and `RTR` frames carry no data); 2.x: the fields its
/// `$COLUMNS` line names (N number, O offset ms, T type, B bus, I id, d direction, R reserved,
/// L length code, l length, D bytes), type `DT`/`FD`/`FB`/`FE`/`BI` a data frame, `RR` remote,
/// `ST`/`EC`/`ER`/`EV` no data. Times are offsets from the trace's start.
fn parse_trc<'a>(line: &'a [u8], data: &mut [u8; 64], st: &mut TrcState) -> Parsed<'a> {
    if let Some(comment) = line.strip_prefix(b";") {
        let text = String::from_utf8_lossy(comment).trim().to_ascii_uppercase();
        if let Some(v) = text.strip_prefix("$FILEVERSION=") {
            st.major = v.split('.').next().and_then(|m| m.trim().parse().ok()).unwrap_or(1);
            if st.major >= 2 && st.columns.is_empty() {
                st.columns = b"NOTIdlD".to_vec();
            }
        } else if text.starts_with("$COLUMNS=") {
            // Column letters keep their case: `L` the length code, `l` the byte count.
            let raw = String::from_utf8_lossy(comment);
            let at = raw.find('=').map_or(0, |i| i + 1);
            st.columns = raw[at..].split(',').filter_map(|f| f.trim().bytes().next()).collect();
        }
        return Parsed::NonData;
    }
    let mut fields = line.split(|c| c.is_ascii_whitespace()).filter(|f| !f.is_empty());
    if st.major >= 2 {
        let (mut time_ms, mut len): (Option<f64>, Option<usize>) = (None, None);
        let mut id: Option<(u32, bool)> = None;
        let (mut kind, mut iface): (&[u8], &[u8]) = (b"DT", b"1");
        for &c in &st.columns {
            if c == b'D' {
                break;
            }
            let Some(f) = fields.next() else { return Parsed::Bad };
            match c {
                b'O' => time_ms = parse_f64(f),
                b'T' => kind = f,
                b'B' => iface = f,
                b'I' => id = parse_hex_u32(f).map(|v| (v, f.len() > 4)),
                b'L' if len.is_none() => len = parse_dec_u32(f).map(|v| fd_len(v as usize)),
                b'l' => len = parse_dec_u32(f).map(|v| v as usize),
                _ => {}
            }
        }
        match kind {
            b"DT" | b"FD" | b"FB" | b"FE" | b"BI" => {}
            b"RR" | b"ST" | b"EC" | b"ER" | b"EV" => return Parsed::NonData,
            _ => return Parsed::Bad,
        }
        let (Some(t), Some((id, extended)), Some(len)) = (time_ms, id, len) else { return Parsed::Bad };
        if trc_bytes(&mut fields, len, data).is_none() {
            return Parsed::Bad;
        }
        return Parsed::Frame { time_s: t / 1e3, iface, id, extended, len };
    }
    // 1.x: "N)" first.
    let Some(n) = fields.next() else { return Parsed::Bad };
    if !n.ends_with(b")") {
        return Parsed::Bad;
    }
    let Some(t) = fields.next().and_then(parse_f64) else { return Parsed::Bad };
    let mut next = fields.next();
    let mut iface: &[u8] = b"1";
    // 1.2+: a bus number before the direction.
    if let Some(b) = next.filter(|b| b.iter().all(u8::is_ascii_digit) && b.len() <= 2) {
        iface = b;
        next = fields.next();
    }
    match next {
        Some(b"Rx") | Some(b"Tx") => next = fields.next(),
        Some(b"Warng") | Some(b"Error") => return Parsed::NonData,
        _ => {}
    }
    let Some(id_text) = next else { return Parsed::Bad };
    let Some(id) = parse_hex_u32(id_text) else { return Parsed::Bad };
    let mut dlc_field = fields.next();
    if dlc_field == Some(b"-") {
        dlc_field = fields.next();
    }
    let Some(len) = dlc_field.and_then(parse_dec_u32).map(|v| v as usize) else { return Parsed::Bad };
    let mut rest = fields.peekable();
    if rest.peek().is_some_and(|f| f.eq_ignore_ascii_case(b"RTR")) {
        return Parsed::NonData;
    }
    if len > 8 || trc_bytes(&mut rest, len, data).is_none() {
        return Parsed::Bad;
    }
    Parsed::Frame { time_s: t / 1e3, iface, id, extended: id_text.len() > 4, len }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// (line, time, interface, id, extended, data) of every frame.
    type Row = (usize, f64, String, u32, bool, Vec<u8>);

    fn frames(text: &str) -> (Vec<Row>, LogStats) {
        let mut out = Vec::new();
        let stats = for_each_text_frame(text.as_bytes(), "t.log", |f| {
            out.push((f.line, f.time_s, f.iface.to_string(), f.id, f.extended, f.data.to_vec()));
            true
        })
        .unwrap();
        (out, stats)
    }

    #[test]
    fn candump_lines() {
        let (f, s) = frames(
            "(46408.584930) can0 260#08FFFB0000001884\n(46408.5850) can1 1ABCDEF0#0102\n(1.0) can0 123#R\n\
             garbage line\n(2.0) can0 7FF##1AABB\n(3.0) can0 12#ABC\n",
        );
        assert_eq!(f.len(), 3);
        assert_eq!(f[0], (1, 46408.58493, "can0".into(), 0x260, false, vec![0x08, 0xFF, 0xFB, 0, 0, 0, 0x18, 0x84]));
        assert_eq!((f[1].3, f[1].4), (0x1ABC_DEF0, true));
        assert_eq!(f[2].5, vec![0xAA, 0xBB], "CAN FD data after the flags nibble");
        assert_eq!((s.non_data, s.skipped_lines), (1, 2));
        assert_eq!(s.first_skipped.as_ref().unwrap().0, 4);
    }

    #[test]
    fn asc_lines() {
        let text = "date Mon Jan 1 00:00:00.000 am 2018\nbase hex  timestamps absolute\ninternal events logged\n\
                    Begin Triggerblock Mon Jan 1 00:00:00.000 am 2018\n   0.000000 Start of measurement\n\
                    \x20  0.004000 1  7E8             Rx   d 8 02 10 00 00 00 00 00 AB  Length = 0 BitCount = 0 ID = 2024\n\
                    \x20  0.010000 2  18FEF100x       Rx   d 2 01 02\n   0.020000 1  ErrorFrame\n   0.030000 1 123 Rx r 8\n\
                    End TriggerBlock\n";
        let (f, s) = frames(text);
        assert_eq!(f.len(), 2);
        assert_eq!(f[0], (6, 0.004, "1".into(), 0x7E8, false, vec![2, 0x10, 0, 0, 0, 0, 0, 0xAB]));
        assert_eq!((f[1].2.as_str(), f[1].3, f[1].4), ("2", 0x18FE_F100, true));
        assert_eq!(s.skipped_lines, 0, "{s:?}");
        let dec = text.replace("base hex", "base dec").replace("7E8 ", "2024");
        let (f, _) = frames(&dec);
        assert_eq!(f[0].3, 2024);
    }

    #[test]
    fn pcan_traces_1_1_and_2_1() {
        let v11 = ";$FILEVERSION=1.1\n;$STARTTIME=44123.5\n;   Message Number\n;---+--   ----+----  --+--  ----+---  +  -+ -- --\n\
                   \x20    1)      1841.0  Rx         0260  8  08 FF FB 00 00 00 18 84\n     2)      1842.5  Rx     18FEF100  2  01 02\n\
                   \x20    3)      1843.0  Warng  FFFFFFFF  4  00 00 00 08  BUSHEAVY\n     4)      1844.0  Rx         0123  8  RTR\n";
        let (f, s) = frames(v11);
        assert_eq!(f.len(), 2, "{s:?}");
        assert_eq!(f[0], (5, 1.841, "1".into(), 0x260, false, vec![0x08, 0xFF, 0xFB, 0, 0, 0, 0x18, 0x84]));
        assert_eq!((f[1].3, f[1].4, f[1].5.clone()), (0x18FE_F100, true, vec![1, 2]));
        // Four header comments, the warning and the remote frame.
        assert_eq!((s.non_data, s.skipped_lines), (6, 0));
        let v21 = ";$FILEVERSION=2.1\n;$STARTTIME=44123.5\n;$COLUMNS=N,O,T,B,I,d,R,L,D\n;\n\
                   \x20     1      1841.000 DT 1 0260 Rx - 8    08 FF FB 00 00 00 18 84\n      2      1842.500 FD 2 18FEF100 Rx - 9    01 02 03 04 05 06 07 08 09 0A 0B 0C\n\
                   \x20     3      1843.000 ER 1 - Rx - 5    00 00 08 00 00\n";
        let (f, s) = frames(v21);
        assert_eq!(f.len(), 2, "{s:?}");
        assert_eq!(f[0], (5, 1.841, "1".into(), 0x260, false, vec![0x08, 0xFF, 0xFB, 0, 0, 0, 0x18, 0x84]));
        assert_eq!((f[1].2.as_str(), f[1].3, f[1].4, f[1].5.len()), ("2", 0x18FE_F100, true, 12), "an FD length code 9 is 12 bytes");
        // Four header comments and the error frame.
        assert_eq!((s.non_data, s.skipped_lines), (5, 0));
    }

    #[test]
    fn not_a_log() {
        let e = for_each_text_frame(b"time,speed\n1,2\n", "x.csv", |_| true).unwrap_err().to_string();
        assert!(e.starts_with("x.csv: not a CAN log"), "{e}");
    }
}
