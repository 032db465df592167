//! MATLAB MAT-files, level 5 (`save -v6`, `save -v7`, `scipy.io.savemat`; MODEL.md §15.1), where
//! the paper's own workflow keeps its runs.
//!
//! The format (MathWorks, "MAT-File Format", level 5): a 128-byte header (text, then the version
//! 0x0100 and the byte order `IM` little- or `MI` big-endian), then data elements, each a tag
//! (type u32, byte count u32; or, when the upper half of the first word is not zero, a small
//! element of at most four bytes packed into the tag) and its data padded to eight bytes.
//! `miCOMPRESSED` (15) holds a zlib stream of further elements (`-v7`); `miMATRIX` (14) holds an
//! array: its flags (class, complex), dimensions, name and then by class the real part (numeric),
//! the characters (char), the field names and each element's fields (struct, object) or the cells.
//!
//! Which arrays become signals:
//! - in the file, and in every 1×1 struct (to [`MAX_DEPTH`] levels), the real vectors of one
//!   length beside a vector whose name says time (`time`, `t`, `Time_s`, `Zeit`) are signals on
//!   it, named by their variable or field (`run.SteeringWheelAngle_deg`); the mapping step reads
//!   units from the names as it does a CSV's headers, and a time name ending `_ms` or `_us` scales
//!   the time;
//! - a struct with `time` and `values` or `data` (or `signals.values`, Simulink's "structure with
//!   time") is one signal named by the struct, with its `unit` or `units` text;
//! - an N×2 matrix whose first column increases is a signal on that column.
//!
//! Anything else (text, other lengths, complex numbers, sparse matrices, MATLAB objects such as
//! `timeseries`) is listed as left out, with why. A v7.3 file is HDF5, which this reader does not
//! read: the error says to save with `-v7`. Bounds: [`MAX_VALUES`] numbers and [`MAX_INFLATED`]
//! inflated bytes per file, [`MAX_DEPTH`] levels of nesting.

use std::io::Read;

use super::recording::DataError;
use super::schema::{Quantity, Unit};
use super::signals::{Signal, SignalSet};

/// The most numbers one file may hold (8 bytes each in memory).
pub const MAX_VALUES: usize = 64 << 20;
/// The most bytes the compressed variables of one file may inflate to.
pub const MAX_INFLATED: u64 = 1 << 30;
/// The deepest nesting of structs and cells read.
pub const MAX_DEPTH: usize = 12;

const MI_MATRIX: u32 = 14;
const MI_COMPRESSED: u32 = 15;

/// Whether `bytes` are a MAT-file (level 5 or 7.3) by their header text.
pub fn is_mat(bytes: &[u8]) -> bool {
    bytes.len() >= 128 && bytes.starts_with(b"MATLAB ") && bytes[7..].starts_with(b"5.0 MAT-file")
        || bytes.starts_with(b"MATLAB 7.3 MAT-file")
}

/// An array as read.
#[derive(Debug)]
enum Value {
    Numeric {
        dims: Vec<usize>,
        values: Vec<f64>,
    },
    Text(String),
    /// A struct: its field names and, per element, one value per field.
    Struct {
        dims: Vec<usize>,
        names: Vec<String>,
        elements: Vec<Vec<Value>>,
    },
    /// Cells, objects the reader leaves out: what they are.
    Other(&'static str),
}

struct Reader<'s> {
    source: &'s str,
    big_endian: bool,
    values_left: usize,
    inflated: u64,
}

/// One data element: its type, its data and where the next one starts.
struct Element<'b> {
    kind: u32,
    data: &'b [u8],
    next: usize,
}

impl Reader<'_> {
    fn u32(&self, b: &[u8], i: usize) -> Option<u32> {
        let s: [u8; 4] = b.get(i..i + 4)?.try_into().ok()?;
        Some(if self.big_endian { u32::from_be_bytes(s) } else { u32::from_le_bytes(s) })
    }

    fn error(&self, message: impl Into<String>) -> DataError {
        DataError::in_file(self.source, message)
    }

    /// The element at `pos` of `b`, or None at the end.
    fn element<'b>(&self, b: &'b [u8], pos: usize) -> Result<Option<Element<'b>>, String> {
        if pos + 8 > b.len() {
            return Ok(None);
        }
        let first = self.u32(b, pos).unwrap_or(0);
        if first >> 16 != 0 {
            let n = (first >> 16) as usize;
            if n > 4 {
                return Err(format!("a small data element at byte {pos} claims {n} bytes"));
            }
            return Ok(Some(Element { kind: first & 0xFFFF, data: &b[pos + 4..pos + 4 + n], next: pos + 8 }));
        }
        let n = self.u32(b, pos + 4).unwrap_or(0) as usize;
        let end = (pos + 8)
            .checked_add(n)
            .filter(|&e| e <= b.len())
            .ok_or_else(|| format!("a data element at byte {pos} claims {n} bytes, but only {} follow", b.len() - pos - 8))?;
        // Compressed elements are not padded; the others to eight bytes.
        let next = if first == MI_COMPRESSED { end } else { (pos + 8 + n.next_multiple_of(8)).min(b.len()) };
        Ok(Some(Element { kind: first, data: &b[pos + 8..end], next }))
    }

    /// The numbers of a numeric element, as f64.
    fn numbers(&mut self, e: &Element) -> Result<Vec<f64>, String> {
        let size = match e.kind {
            1 | 2 => 1,
            3 | 4 => 2,
            5..=7 => 4,
            9 | 12 | 13 => 8,
            k => return Err(format!("numbers stored as data type {k}, which is not a numeric type")),
        };
        let n = e.data.len() / size;
        if n > self.values_left {
            return Err(format!("it holds more than {} million numbers", MAX_VALUES >> 20));
        }
        self.values_left -= n;
        let be = self.big_endian;
        let get = |c: &[u8]| -> f64 {
            let low = if be {
                c.iter().fold(0u64, |v, &x| v << 8 | u64::from(x))
            } else {
                c.iter().rev().fold(0u64, |v, &x| v << 8 | u64::from(x))
            };
            match e.kind {
                1 => low as u8 as i8 as f64,
                2 => low as u8 as f64,
                3 => low as u16 as i16 as f64,
                4 => low as u16 as f64,
                5 => low as u32 as i32 as f64,
                6 => low as u32 as f64,
                7 => f32::from_bits(low as u32) as f64,
                9 => f64::from_bits(low),
                12 => low as i64 as f64,
                _ => low as f64,
            }
        };
        Ok(e.data.chunks_exact(size).map(get).collect())
    }

    /// An `miMATRIX` element's data: its name and value.
    fn matrix(&mut self, data: &[u8], depth: usize) -> Result<(String, Value), String> {
        if data.is_empty() {
            return Ok((String::new(), Value::Numeric { dims: vec![0, 0], values: Vec::new() }));
        }
        if depth > MAX_DEPTH {
            return Err(format!("its arrays are nested more than {MAX_DEPTH} levels deep"));
        }
        let flags = self.element(data, 0)?.ok_or("an array without its flags")?;
        let flag_word = self.u32(flags.data, 0).unwrap_or(0);
        let (class, complex) = (flag_word & 0xFF, flag_word & 0x800 != 0);
        let dims_e = self.element(data, flags.next)?.ok_or("an array without its dimensions")?;
        let dims: Vec<usize> = dims_e
            .data
            .chunks_exact(4)
            .map(|c| self.u32(c, 0).map(|d| d as i32).filter(|d| *d >= 0).map(|d| d as usize))
            .collect::<Option<_>>()
            .ok_or("an array with a negative dimension")?;
        let count = dims.iter().try_fold(1usize, |a, &d| a.checked_mul(d)).ok_or("an array whose dimensions overflow")?;
        let name_e = self.element(data, dims_e.next)?.ok_or("an array without its name")?;
        let name = String::from_utf8_lossy(name_e.data).trim_end_matches('\0').to_string();
        let mut pos = name_e.next;
        let value = match class {
            6..=15 => {
                let re = self.element(data, pos)?.ok_or_else(|| format!("{name}: its numbers are missing"))?;
                let values = self.numbers(&re).map_err(|e| format!("{name}: {e}"))?;
                if values.len() != count {
                    return Err(format!("{name}: holds {} numbers for its {} size", values.len(), size_text(&dims)));
                }
                if complex {
                    Value::Other("complex numbers")
                } else {
                    Value::Numeric { dims, values }
                }
            }
            4 => {
                let e = self.element(data, pos)?;
                let text = match e {
                    None => String::new(),
                    Some(e) if matches!(e.kind, 3 | 4 | 17) => {
                        let be = self.big_endian;
                        let units: Vec<u16> = e
                            .data
                            .chunks_exact(2)
                            .map(|c| if be { u16::from_be_bytes([c[0], c[1]]) } else { u16::from_le_bytes([c[0], c[1]]) })
                            .collect();
                        String::from_utf16_lossy(&units)
                    }
                    Some(e) => String::from_utf8_lossy(e.data).into_owned(),
                };
                Value::Text(text.trim_end_matches('\0').to_string())
            }
            2 | 3 => {
                if class == 3 {
                    // An object's class name, then its fields as a struct's.
                    pos = self.element(data, pos)?.ok_or_else(|| format!("{name}: an object without its class name"))?.next;
                }
                let len_e = self.element(data, pos)?.ok_or_else(|| format!("{name}: a struct without its field name length"))?;
                let len = self.u32(len_e.data, 0).unwrap_or(0) as usize;
                let names_e = self.element(data, len_e.next)?.ok_or_else(|| format!("{name}: a struct without its field names"))?;
                let names: Vec<String> = if len == 0 {
                    Vec::new()
                } else {
                    names_e.data.chunks(len).map(|c| String::from_utf8_lossy(c).trim_end_matches('\0').to_string()).collect()
                };
                pos = names_e.next;
                let need = count.checked_mul(names.len()).and_then(|n| n.checked_mul(8)).unwrap_or(usize::MAX);
                if need > data.len().saturating_sub(pos) {
                    return Err(format!(
                        "{name}: a struct of {} with {} fields does not fit its {} bytes",
                        size_text(&dims),
                        names.len(),
                        data.len()
                    ));
                }
                // Fieldless elements hold nothing: only a 1×1 struct's (empty) element is kept.
                let kept = if names.is_empty() { count.min(1) } else { count };
                let mut elements = Vec::with_capacity(kept);
                for _ in 0..kept {
                    let mut fields = Vec::with_capacity(names.len());
                    for field in &names {
                        let e = self.element(data, pos)?.ok_or_else(|| format!("{name}.{field}: missing"))?;
                        if e.kind != MI_MATRIX {
                            return Err(format!("{name}.{field}: stored as data type {}, not as an array", e.kind));
                        }
                        fields.push(self.matrix(e.data, depth + 1).map_err(|m| format!("{name}.{m}"))?.1);
                        pos = e.next;
                    }
                    elements.push(fields);
                }
                if class == 3 {
                    Value::Other("a MATLAB object")
                } else {
                    Value::Struct { dims, names, elements }
                }
            }
            1 => Value::Other("a cell array"),
            5 => Value::Other("a sparse matrix"),
            _ => Value::Other("a MATLAB object (timeseries, table, string, …)"),
        };
        Ok((name, value))
    }

    /// The variables of the elements of `b` from `pos` on; a damaged one ends the list with a note.
    fn variables(&mut self, b: &[u8], mut pos: usize, out: &mut Vec<(String, Value)>, notes: &mut Vec<String>) -> Result<(), DataError> {
        loop {
            let e = match self.element(b, pos) {
                Ok(Some(e)) => e,
                Ok(None) => return Ok(()),
                Err(m) => return self.damaged(out, notes, m),
            };
            match e.kind {
                MI_MATRIX => match self.matrix(e.data, 0) {
                    Ok(v) => out.push(v),
                    Err(m) => return self.damaged(out, notes, m),
                },
                MI_COMPRESSED => {
                    let left = MAX_INFLATED.saturating_sub(self.inflated);
                    let mut inflated = Vec::new();
                    let read = flate2::read::ZlibDecoder::new(e.data).take(left + 1).read_to_end(&mut inflated);
                    self.inflated += inflated.len() as u64;
                    if self.inflated > MAX_INFLATED {
                        return Err(self.error(format!("its compressed variables inflate to more than {} GiB", MAX_INFLATED >> 30)));
                    }
                    if read.is_err() && inflated.len() < 8 {
                        return self.damaged(out, notes, format!("a compressed variable at byte {pos} does not inflate"));
                    }
                    self.variables(&inflated, 0, out, notes)?;
                }
                _ => {}
            }
            pos = e.next;
        }
    }

    fn damaged(&self, out: &[(String, Value)], notes: &mut Vec<String>, m: String) -> Result<(), DataError> {
        if out.is_empty() {
            return Err(self.error(format!("not a readable MAT-file: {m}")));
        }
        notes.push(format!("{}: {m}; the {} variable(s) before it loaded", self.source, out.len()));
        Ok(())
    }
}

fn size_text(dims: &[usize]) -> String {
    dims.iter().map(|d| d.to_string()).collect::<Vec<_>>().join("×")
}

/// The length of a vector (at most one dimension above 1), if it is one.
fn vector_len(dims: &[usize]) -> Option<usize> {
    let big: Vec<usize> = dims.iter().copied().filter(|&d| d != 1).collect();
    match big.as_slice() {
        [] => Some(1),
        [n] => Some(*n),
        _ => None,
    }
}

/// Builds signals from the arrays of one container (the file, or a 1×1 struct at `path`).
fn collect(path: &str, fields: &[(&str, &Value)], depth: usize, set: &mut SignalSet) {
    let qualified = |name: &str| if path.is_empty() { name.to_string() } else { format!("{path}.{name}") };
    let vectors: Vec<(&str, &[f64])> = fields
        .iter()
        .filter_map(|(n, v)| match v {
            Value::Numeric { dims, values } if vector_len(dims).is_some_and(|l| l >= 2) => Some((*n, values.as_slice())),
            _ => None,
        })
        .collect();
    let names: Vec<String> = vectors.iter().map(|(n, _)| n.to_string()).collect();
    let time = super::logger_csv::find_time_column(&names).map(|i| vectors[i]);
    let source = set.source.clone();
    let on_time = |set: &mut SignalSet, t: &[f64], t_name: &str| -> Option<super::clock::Repaired> {
        let unit = super::logger_csv::unit_from_time_name(t_name);
        let scale = if unit.is_empty() { Some(Unit::Second) } else { Unit::parse(Quantity::Time, &unit) };
        let raw: Vec<f64> = t.iter().map(|&v| scale.map_or(v, |u| u.to_si(v))).collect();
        if raw.iter().any(|v| !v.is_finite()) {
            set.unusable.push((qualified(t_name), "the time holds a value that is not finite".into()));
            return None;
        }
        let clock = super::clock::repair(&raw, None, &|r| r + 1);
        match &clock {
            Some(c) => set.warnings.extend(c.notes.iter().map(|n| format!("{source}: {} (time; line = sample): {n}", qualified(t_name)))),
            None => set.unusable.push((qualified(t_name), "the time never moves forward".into())),
        }
        clock
    };
    let clock = time.and_then(|(t_name, t)| on_time(set, t, t_name).map(|c| (t_name, t.len(), c)));
    for (name, value) in fields {
        let full = qualified(name);
        match value {
            Value::Numeric { dims, values } => {
                if clock.as_ref().is_some_and(|(t, _, _)| t == name) {
                    continue;
                }
                match (vector_len(dims), &clock) {
                    (Some(n), Some((_, len, c))) if n == *len => {
                        let rows: Vec<usize> = (0..n).collect();
                        let (time_s, values) = super::logger_csv::on_samples(c, &rows, values);
                        set.signals.push(Signal { name: name.to_string(), group: path.to_string(), time_s, values, ..Signal::default() });
                    }
                    (Some(n), _) if n < 2 => {}
                    (Some(n), Some((t, len, _))) => set.unusable.push((full, format!("{n} samples where its time {t} has {len}"))),
                    (Some(_), None) => set.unusable.push((full, "no time vector beside it (a variable named time, t or Time_s)".into())),
                    (None, _) if dims.len() == 2 && dims[1] == 2 && dims[0] > 2 => {
                        // [t, value]: column-major, the times first.
                        let (t, v) = values.split_at(dims[0]);
                        if let Some(c) = on_time(set, t, name) {
                            let rows: Vec<usize> = (0..t.len()).collect();
                            let (time_s, values) = super::logger_csv::on_samples(&c, &rows, v);
                            set.signals.push(Signal {
                                name: name.to_string(),
                                group: path.to_string(),
                                time_s,
                                values,
                                ..Signal::default()
                            });
                        }
                    }
                    (None, _) => set.unusable.push((full, format!("a {} matrix; save each signal as its own vector", size_text(dims)))),
                }
            }
            Value::Struct { dims, names, elements } if vector_len(dims) == Some(1) && elements.len() == 1 => {
                let inner: Vec<(&str, &Value)> = names.iter().map(String::as_str).zip(elements[0].iter()).collect();
                if let Some(signal) = structure_with_time(name, path, &inner) {
                    set.signals.push(signal);
                } else if depth < MAX_DEPTH {
                    collect(&full, &inner, depth + 1, set);
                }
            }
            Value::Struct { dims, .. } => {
                set.unusable.push((full, format!("a struct array of {}; save one run per struct", size_text(dims))))
            }
            Value::Text(_) => {}
            Value::Other(what) => set.unusable.push((full, format!("{what}, which is not read"))),
        }
    }
}

/// A struct `{time, values|data|signals.values, unit?}` as one signal named `name`.
fn structure_with_time(name: &str, path: &str, fields: &[(&str, &Value)]) -> Option<Signal> {
    let field = |key: &str| fields.iter().find(|(n, _)| n.eq_ignore_ascii_case(key)).map(|(_, v)| *v);
    let Value::Numeric { dims, values: t } = field("time")? else { return None };
    let n = vector_len(dims)?;
    let values = match field("values").or_else(|| field("data")) {
        Some(v) => v,
        None => match field("signals")? {
            Value::Struct { names, elements, .. } if elements.len() == 1 => {
                let k = names.iter().position(|f| f == "values")?;
                &elements[0][k]
            }
            _ => return None,
        },
    };
    let Value::Numeric { dims: vd, values } = values else { return None };
    if vector_len(vd) != Some(n) || n < 2 || t.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let unit = match field("unit").or_else(|| field("units")) {
        Some(Value::Text(u)) => u.trim().to_string(),
        _ => String::new(),
    };
    let clock = super::clock::repair(t, None, &|r| r + 1)?;
    let rows: Vec<usize> = (0..n).collect();
    let (time_s, values) = super::logger_csv::on_samples(&clock, &rows, values);
    Some(Signal { name: name.to_string(), group: path.to_string(), unit, time_s, values, ..Signal::default() })
}

/// Every signal of a MAT-file (see the module header).
pub fn mat_signals(bytes: &[u8], source: &str) -> Result<SignalSet, DataError> {
    if bytes.starts_with(b"MATLAB 7.3 MAT-file") {
        return Err(DataError::in_file(
            source,
            "a MAT-file of version 7.3 is an HDF5 file, which is not read; save it with save(FILE, '-v7') (or -v6) and open that",
        ));
    }
    if !is_mat(bytes) {
        return Err(DataError::in_file(source, "not a MAT-file: it lacks the 128-byte MATLAB 5.0 header"));
    }
    let big_endian = match &bytes[126..128] {
        b"IM" => false,
        b"MI" => true,
        other => {
            return Err(DataError::in_file(
                source,
                format!("not a readable MAT-file: its byte-order mark is {:?}, not IM or MI", String::from_utf8_lossy(other)),
            ))
        }
    };
    let mut reader = Reader { source, big_endian, values_left: MAX_VALUES, inflated: 0 };
    let mut vars = Vec::new();
    let mut set = SignalSet::new(source);
    reader.variables(bytes, 128, &mut vars, &mut set.warnings)?;
    let fields: Vec<(&str, &Value)> = vars.iter().map(|(n, v)| (n.as_str(), v)).collect();
    collect("", &fields, 0, &mut set);
    if set.signals.is_empty() {
        let left: Vec<String> = set.unusable.iter().map(|(n, why)| format!("{n}: {why}")).collect();
        return Err(DataError::in_file(
            source,
            if left.is_empty() {
                "the MAT-file holds no vector beside a time vector (a variable named time, t or Time_s)".to_string()
            } else {
                format!("the MAT-file holds no signal on a time vector ({})", super::csv_text::capped_list(left.into_iter(), "; "))
            },
        ));
    }
    Ok(set)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A little-endian level-5 file of `elements`.
    fn file(elements: &[Vec<u8>]) -> Vec<u8> {
        let mut b = b"MATLAB 5.0 MAT-file, written by tests".to_vec();
        b.resize(116, b' ');
        b.extend_from_slice(&[0; 8]);
        b.extend_from_slice(&0x0100u16.to_le_bytes());
        b.extend_from_slice(b"IM");
        for e in elements {
            b.extend_from_slice(e);
        }
        b
    }

    fn tag(kind: u32, data: &[u8]) -> Vec<u8> {
        let mut e = kind.to_le_bytes().to_vec();
        e.extend_from_slice(&(data.len() as u32).to_le_bytes());
        e.extend_from_slice(data);
        e.resize(8 + data.len().next_multiple_of(8), 0);
        e
    }

    fn double_column(name: &str, values: &[f64]) -> Vec<u8> {
        let mut m = tag(6, &[6, 0, 0, 0, 0, 0, 0, 0]);
        m.extend(tag(5, &[(values.len() as i32).to_le_bytes(), 1i32.to_le_bytes()].concat()));
        m.extend(tag(1, name.as_bytes()));
        m.extend(tag(9, &values.iter().flat_map(|v| v.to_le_bytes()).collect::<Vec<_>>()));
        tag(MI_MATRIX, &m)
    }

    #[test]
    fn vectors_beside_a_time_vector_are_signals() {
        let b = file(&[
            double_column("Time_ms", &[0.0, 10.0, 20.0]),
            double_column("Speed_kph", &[50.0, 51.0, 52.0]),
            double_column("x", &[1.0, 2.0]),
        ]);
        let set = mat_signals(&b, "run.mat").unwrap();
        assert_eq!(set.signals.len(), 1);
        let s = &set.signals[0];
        assert_eq!((s.name.as_str(), s.values.clone()), ("Speed_kph", vec![50.0, 51.0, 52.0]));
        assert!(s.time_s.iter().zip([0.0, 0.01, 0.02]).all(|(a, b)| (a - b).abs() < 1e-12), "ms scaled: {:?}", s.time_s);
        assert!(set.unusable.iter().any(|(n, why)| n == "x" && why.contains("2 samples")), "{:?}", set.unusable);
    }

    #[test]
    fn damage_and_other_versions_are_one_sentence() {
        let good = file(&[double_column("t", &[0.0, 1.0]), double_column("v", &[1.0, 2.0])]);
        let mut cut = good.clone();
        cut.truncate(good.len() - 12);
        let set = mat_signals(&cut, "r.mat");
        assert!(set.is_err() || set.unwrap().warnings.iter().any(|w| w.contains("claims")));
        let mut v73 = b"MATLAB 7.3 MAT-file, Platform: GLNXA64".to_vec();
        v73.resize(512, 0);
        assert!(mat_signals(&v73, "r.mat").unwrap_err().to_string().contains("-v7"));
        assert!(mat_signals(&file(&[]), "r.mat").unwrap_err().to_string().contains("no vector beside a time vector"));
        let mut huge = file(&[]);
        huge.extend(tag(MI_MATRIX, &[]));
        huge.extend_from_slice(&MI_MATRIX.to_le_bytes());
        huge.extend_from_slice(&u32::MAX.to_le_bytes());
        let e = mat_signals(&huge, "r.mat").unwrap_err().to_string();
        assert!(e.starts_with("r.mat: not a readable MAT-file") || e.contains("holds no"), "{e}");
    }
}
