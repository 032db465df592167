//! A DBC file (Vector's CAN database) reduced to what decoding needs: messages with their ids and
//! lengths, signals with bit layout, sign, scale/offset, unit, multiplexing and comment. Parsing is
//! the `can-dbc` crate's; this file adds name lookup (`SIGNAL` or `MESSAGE.SIGNAL`, with the
//! candidates or the closest names in the error) and bit extraction.
//!
//! Bit layout as the DBC defines it (bits numbered per byte, bit 0 = least significant bit of
//! byte 0):
//! - Intel (`@1`, little endian): the start bit is the least significant bit; the signal runs
//!   upwards through the bytes.
//! - Motorola (`@0`, big endian): the start bit is the most significant bit; the signal runs
//!   towards less significant bits inside a byte, then on into the next byte (the "sawtooth").
//!   In a big-endian bit stream (bit 0 = MSB of byte 0) the MSB sits at
//!   `8 * (start / 8) + 7 - start % 8` and the signal occupies the `size` bits after it.

use std::collections::HashMap;

use can_dbc::{ByteOrder, MultiplexIndicator, SignalExtendedValueType, ValueType};

use crate::data::DataError;

/// How the raw bits are read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RawKind {
    Unsigned,
    Signed,
    Float32,
    Float64,
}

/// One signal of a message.
#[derive(Clone, Debug, PartialEq)]
pub struct SignalDef {
    pub name: String,
    pub start_bit: u32,
    pub size: u32,
    pub little_endian: bool,
    pub kind: RawKind,
    pub factor: f64,
    pub offset: f64,
    pub min: f64,
    pub max: f64,
    pub unit: String,
    pub comment: String,
    /// `Some(k)`: present only in frames whose multiplexor switch reads `k`.
    pub mux_value: Option<u64>,
    /// This signal is the message's multiplexor switch.
    pub is_multiplexor: bool,
}

/// One message (frame layout) of the database.
#[derive(Clone, Debug, PartialEq)]
pub struct MessageDef {
    pub id: u32,
    pub extended: bool,
    pub name: String,
    /// Payload length in bytes as declared.
    pub size: usize,
    pub signals: Vec<SignalDef>,
    /// Index into `signals` of the multiplexor switch, if any.
    pub multiplexor: Option<usize>,
}

/// A parsed DBC.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Dbc {
    pub source: String,
    pub messages: Vec<MessageDef>,
    by_id: HashMap<(u32, bool), usize>,
    /// Standard (11-bit) ids → message index (`u32::MAX`: none): the per-frame lookup without hashing.
    standard: Vec<u32>,
}

/// A signal found by name: indices into [`Dbc::messages`] and the message's signals.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct SignalRef {
    pub message: usize,
    pub signal: usize,
}

impl Dbc {
    /// Parses DBC text; errors name the file, line and column.
    pub fn parse(text: &str, source: &str) -> Result<Self, DataError> {
        let raw = can_dbc::Dbc::try_from(text).map_err(|e| parse_error(e, source))?;
        let comment = |id: can_dbc::MessageId, name: &str| raw.signal_comment(id, name).unwrap_or("").to_string();
        let value_type = |id: can_dbc::MessageId, name: &str| raw.extended_value_type_for_signal(id, name).copied();
        let mut messages = Vec::with_capacity(raw.messages.len());
        let mut by_id = HashMap::new();
        for m in &raw.messages {
            let (id, extended) = match m.id {
                can_dbc::MessageId::Standard(id) => (u32::from(id), false),
                can_dbc::MessageId::Extended(id) => (id, true),
            };
            let mut signals = Vec::with_capacity(m.signals.len());
            for s in &m.signals {
                let kind = match (value_type(m.id, &s.name), s.value_type) {
                    (Some(SignalExtendedValueType::IEEEfloat32Bit), _) => RawKind::Float32,
                    (Some(SignalExtendedValueType::IEEEdouble64bit), _) => RawKind::Float64,
                    (_, ValueType::Signed) => RawKind::Signed,
                    (_, ValueType::Unsigned) => RawKind::Unsigned,
                };
                let size = u32::try_from(s.size).unwrap_or(u32::MAX);
                if size == 0 || size > 64 {
                    return Err(DataError::in_file(
                        source,
                        format!("signal {}.{} has {} bits; SteerTune decodes signals of 1 to 64 bits", m.name, s.name, s.size),
                    ));
                }
                let start_bit = u32::try_from(s.start_bit).unwrap_or(u32::MAX);
                let little_endian = s.byte_order == ByteOrder::LittleEndian;
                // Vector's pseudo-message for signals not sent in any frame has no payload.
                if m.name != "VECTOR__INDEPENDENT_SIG_MSG" {
                    let bits = 8 * m.size;
                    // The signal's first bit in the stream of its byte order, then `size` bits on.
                    let first =
                        if little_endian { u64::from(start_bit) } else { 8 * u64::from(start_bit / 8) + 7 - u64::from(start_bit % 8) };
                    if first + u64::from(size) > bits {
                        return Err(DataError::in_file(
                            source,
                            format!(
                                "signal {}.{} (start bit {}, {} bits, {}) does not fit in its {}-byte message",
                                m.name,
                                s.name,
                                start_bit,
                                size,
                                if little_endian { "Intel" } else { "Motorola" },
                                m.size
                            ),
                        ));
                    }
                }
                let (mux_value, is_multiplexor) = match s.multiplexer_indicator {
                    MultiplexIndicator::Plain => (None, false),
                    MultiplexIndicator::Multiplexor => (None, true),
                    MultiplexIndicator::MultiplexedSignal(k) => (Some(k), false),
                    MultiplexIndicator::MultiplexorAndMultiplexedSignal(k) => (Some(k), true),
                };
                signals.push(SignalDef {
                    name: s.name.clone(),
                    start_bit,
                    size,
                    little_endian,
                    kind,
                    factor: s.factor,
                    offset: s.offset,
                    min: numeric(&s.min),
                    max: numeric(&s.max),
                    unit: s.unit.clone(),
                    comment: comment(m.id, &s.name),
                    mux_value,
                    is_multiplexor,
                });
            }
            let multiplexor = signals.iter().position(|s| s.is_multiplexor && s.mux_value.is_none());
            if by_id.insert((id, extended), messages.len()).is_some() {
                return Err(DataError::in_file(source, format!("message id 0x{id:X} is defined twice")));
            }
            messages.push(MessageDef { id, extended, name: m.name.clone(), size: m.size as usize, signals, multiplexor });
        }
        let mut standard = vec![u32::MAX; 2048];
        for (&(id, extended), &m) in &by_id {
            if !extended && id < 2048 {
                standard[id as usize] = m as u32;
            }
        }
        Ok(Self { source: source.to_string(), messages, by_id, standard })
    }

    /// Reads and parses a DBC file (UTF-8, or Windows-1252 as many editors write it).
    pub fn load(path: &std::path::Path) -> Result<Self, DataError> {
        let source = path.display().to_string();
        let bytes = crate::data::bounded::read_bounded(path, crate::data::bounded::MAX_DBC_BYTES, "a DBC file")
            .map_err(|e| DataError::io(&source, "read", e))?;
        // A byte-order mark (Windows editors write one) is no part of the first line.
        let bytes = match bytes.strip_prefix(b"\xEF\xBB\xBF") {
            Some(rest) => rest.to_vec(),
            None => bytes,
        };
        let text = match String::from_utf8(bytes) {
            Ok(t) => t,
            // Windows-1252 bytes above 0x7F appear only in comments; Latin-1 keeps every line.
            Err(e) => e.into_bytes().iter().map(|&b| b as char).collect(),
        };
        Self::parse(&text, &source)
    }

    /// Adds the messages of `other` (a second definition file, such as the one of an assistance
    /// system's messages): an id both define is an error unless both give it the same name, when
    /// the first definition stands.
    pub fn merge(&mut self, other: Dbc) -> Result<(), DataError> {
        for m in other.messages {
            if let Some(&i) = self.by_id.get(&(m.id, m.extended)) {
                if self.messages[i].name != m.name {
                    return Err(DataError::in_file(
                        &other.source,
                        format!("message id 0x{:X} is {} here but {} in {}", m.id, m.name, self.messages[i].name, self.source),
                    ));
                }
                continue;
            }
            self.by_id.insert((m.id, m.extended), self.messages.len());
            if !m.extended && m.id < 2048 {
                self.standard[m.id as usize] = self.messages.len() as u32;
            }
            self.messages.push(m);
        }
        self.source = format!("{} + {}", self.source, other.source);
        Ok(())
    }

    /// The message with this id.
    #[inline]
    pub fn message_by_id(&self, id: u32, extended: bool) -> Option<usize> {
        if !extended {
            return self.standard.get(id as usize).filter(|&&m| m != u32::MAX).map(|&m| m as usize);
        }
        self.by_id.get(&(id, extended)).copied()
    }

    pub fn signal(&self, r: SignalRef) -> &SignalDef {
        &self.messages[r.message].signals[r.signal]
    }

    /// `MESSAGE.SIGNAL`.
    pub fn qualified(&self, r: SignalRef) -> String {
        format!("{}.{}", self.messages[r.message].name, self.signal(r).name)
    }

    /// Every signal, in file order.
    pub fn all_signals(&self) -> impl Iterator<Item = SignalRef> + '_ {
        self.messages.iter().enumerate().flat_map(|(m, msg)| (0..msg.signals.len()).map(move |s| SignalRef { message: m, signal: s }))
    }

    /// Finds `SIGNAL` or `MESSAGE.SIGNAL`. A bare name defined in several messages is an error
    /// listing the qualified candidates; an unknown name lists the closest ones.
    pub fn resolve(&self, name: &str) -> Result<SignalRef, String> {
        let name = name.trim();
        let found: Vec<SignalRef> = match name.split_once('.') {
            Some((msg, sig)) => {
                self.all_signals().filter(|&r| self.messages[r.message].name == msg && self.signal(r).name == sig).collect()
            }
            None => self.all_signals().filter(|&r| self.signal(r).name == name).collect(),
        };
        match found.as_slice() {
            [one] => Ok(*one),
            [] => {
                let mut scored: Vec<(usize, String)> = self
                    .all_signals()
                    .map(|r| {
                        let q = self.qualified(r);
                        let d = if name.contains('.') { edit_distance(name, &q) } else { edit_distance(name, &self.signal(r).name) };
                        (d, q)
                    })
                    .collect();
                scored.sort();
                let closest: Vec<String> = scored.into_iter().take(3).map(|(_, q)| q).collect();
                Err(format!("signal {name:?} is not in {}; the closest are {}", self.source, closest.join(", ")))
            }
            many => Err(format!(
                "signal {name:?} is defined in {} messages of {}; write one of {}",
                many.len(),
                self.source,
                many.iter().map(|&r| self.qualified(r)).collect::<Vec<_>>().join(", ")
            )),
        }
    }
}

fn numeric(v: &can_dbc::NumericValue) -> f64 {
    match *v {
        can_dbc::NumericValue::Uint(u) => u as f64,
        can_dbc::NumericValue::Int(i) => i as f64,
        can_dbc::NumericValue::Double(d) => d,
    }
}

fn parse_error(e: can_dbc::DbcError, source: &str) -> DataError {
    if let can_dbc::DbcError::Pest(p) = &e {
        let (line, col) = match p.line_col {
            pest::error::LineColLocation::Pos(lc) | pest::error::LineColLocation::Span(lc, _) => lc,
        };
        let text = p.line().trim();
        return DataError::at_line(source, line, format!("column {col}: the DBC does not parse here ({text:?})"));
    }
    DataError::in_file(source, format!("the DBC does not parse: {e}"))
}

/// Levenshtein distance on bytes (names are ASCII); small inputs only.
fn edit_distance(a: &str, b: &str) -> usize {
    let (a, b) = (a.to_ascii_uppercase().into_bytes(), b.to_ascii_uppercase().into_bytes());
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0; b.len() + 1];
    for i in 1..=a.len() {
        cur[0] = i;
        for j in 1..=b.len() {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            cur[j] = (prev[j] + 1).min(cur[j - 1] + 1).min(prev[j - 1] + cost);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
}

impl SignalDef {
    /// The raw bits of this signal in `data`, or `None` when the payload is too short.
    #[inline]
    pub fn raw_bits(&self, data: &[u8]) -> Option<u64> {
        let (start, size) = (self.start_bit as usize, self.size as usize);
        let mask: u128 = if size == 64 { u64::MAX as u128 } else { (1u128 << size) - 1 };
        if self.little_endian {
            let (first, last) = (start / 8, (start + size - 1) / 8);
            let bytes = data.get(first..=last)?;
            let acc = bytes.iter().rev().fold(0u128, |acc, &b| (acc << 8) | u128::from(b));
            Some(((acc >> (start % 8)) & mask) as u64)
        } else {
            let msb = 8 * (start / 8) + 7 - start % 8;
            let lsb = msb + size - 1;
            let (first, last) = (msb / 8, lsb / 8);
            let bytes = data.get(first..=last)?;
            let acc = bytes.iter().fold(0u128, |acc, &b| (acc << 8) | u128::from(b));
            let shift = (last + 1) * 8 - 1 - lsb;
            Some(((acc >> shift) & mask) as u64)
        }
    }

    /// The raw value as a number before scaling (sign-extended or reinterpreted as float).
    #[inline]
    pub fn raw_value(&self, bits: u64) -> f64 {
        match self.kind {
            RawKind::Unsigned => bits as f64,
            RawKind::Signed => {
                let shift = 64 - self.size;
                (((bits << shift) as i64) >> shift) as f64
            }
            RawKind::Float32 => f64::from(f32::from_bits(bits as u32)),
            RawKind::Float64 => f64::from_bits(bits),
        }
    }

    /// The physical value (raw × factor + offset), or `None` when the payload is too short.
    #[inline]
    pub fn decode(&self, data: &[u8]) -> Option<f64> {
        self.raw_bits(data).map(|b| self.raw_value(b) * self.factor + self.offset)
    }

    /// The bytes the signal needs.
    pub fn bytes_needed(&self) -> usize {
        let (start, size) = (self.start_bit as usize, self.size as usize);
        if self.little_endian {
            (start + size - 1) / 8 + 1
        } else {
            (8 * (start / 8) + 7 - start % 8 + size - 1) / 8 + 1
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DBC: &str = r#"VERSION ""

BU_: A

BO_ 100 INTEL: 8 A
 SG_ U12 : 4|12@1+ (0.5,-10) [0|0] "km/h" A
 SG_ S8 : 16|8@1- (1,0) [0|0] "" A

BO_ 101 MOTO: 8 A
 SG_ M16 : 7|16@0+ (1,0) [0|0] "deg" A
 SG_ M12S : 3|12@0- (1.5,0) [0|0] "deg" A
 SG_ M4S : 39|4@0- (0.1,0) [0|0] "deg" A

BO_ 102 MUX: 8 A
 SG_ SW M : 0|8@1+ (1,0) [0|0] "" A
 SG_ A0 m0 : 8|8@1+ (1,0) [0|0] "" A
 SG_ A1 m1 : 8|8@1+ (2,0) [0|0] "" A

BO_ 103 MOTO2: 8 A
 SG_ M16 : 23|16@0+ (1,0) [0|0] "deg" A
"#;

    fn dbc() -> Dbc {
        Dbc::parse(DBC, "t.dbc").unwrap()
    }

    fn sig(d: &Dbc, name: &str) -> SignalDef {
        d.signal(d.resolve(name).unwrap()).clone()
    }

    #[test]
    fn intel_bits_and_sign() {
        let d = dbc();
        // U12 = bits 4..16: low nibble of byte 0 is not part of it; byte0 high nibble = low bits.
        let data = [0xA5, 0x3C, 0xFE, 0, 0, 0, 0, 0];
        let raw = ((0x3C_u64 << 8) | 0xA5) >> 4; // 0x3CA
        assert_eq!(sig(&d, "U12").raw_bits(&data), Some(raw));
        assert_eq!(sig(&d, "U12").decode(&data), Some(raw as f64 * 0.5 - 10.0));
        assert_eq!(sig(&d, "S8").decode(&data), Some(-2.0));
    }

    #[test]
    fn motorola_bits_across_bytes_and_sign() {
        let d = dbc();
        let data = [0x12, 0x34, 0, 0, 0xF0, 0, 0, 0];
        // M16 starts at bit 7 (MSB of byte 0): a big-endian u16 in bytes 0-1.
        assert_eq!(sig(&d, "MOTO.M16").decode(&data), Some(0x1234 as f64));
        // M12S starts at bit 3 of byte 0 and runs 12 bits: bits 3..0 of byte 0 then byte 1.
        let raw = ((0x12_u64 & 0x0F) << 8) | 0x34; // 0x234, positive
        assert_eq!(sig(&d, "M12S").decode(&data), Some(raw as f64 * 1.5));
        let neg = [0x0F, 0xFF, 0, 0, 0, 0, 0, 0];
        assert_eq!(sig(&d, "M12S").decode(&neg), Some(-1.5));
        // M4S: bits 7..4 of byte 4 = 0xF = -1 as a signed nibble.
        assert!((sig(&d, "M4S").decode(&data).unwrap() + 0.1).abs() < 1e-12);
        assert_eq!(sig(&d, "M4S").bytes_needed(), 5);
        assert_eq!(sig(&d, "MOTO2.M16").decode(&[0, 0, 0xAB, 0xCD, 0, 0, 0, 0]), Some(0xABCD as f64));
        assert_eq!(sig(&d, "MOTO2.M16").decode(&[0, 0, 0xAB]), None, "short payload");
    }

    #[test]
    fn names_resolve_or_say_why() {
        let d = dbc();
        let e = d.resolve("M16").unwrap_err();
        assert!(e.contains("MOTO.M16") && e.contains("MOTO2.M16"), "{e}");
        let e = d.resolve("U13").unwrap_err();
        assert!(e.contains("closest are INTEL.U12"), "{e}");
        assert!(d.resolve("MUX.A1").is_ok());
        let mux = &d.messages[d.message_by_id(102, false).unwrap()];
        assert_eq!(mux.multiplexor, Some(0));
        assert_eq!(mux.signals[2].mux_value, Some(1));
    }

    #[test]
    fn parse_errors_name_line_and_column() {
        let bad = "VERSION \"\"\n\nBU_: A\n\nBO_ 100 X: 8 A\n SG_ broken : 4|@1+ (1,0) [0|0] \"\" A\n";
        let e = Dbc::parse(bad, "bad.dbc").unwrap_err().to_string();
        assert!(e.starts_with("bad.dbc: line "), "{e}");
        assert!(e.contains("column"), "{e}");
    }
}
