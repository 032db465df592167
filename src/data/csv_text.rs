//! Line and field tokenizer shared by every CSV reader: physical lines (LF/CRLF, BOM dropped),
//! quoted fields on one line, numbers with a decimal point or comma, and the one-sentence
//! descriptions of cells that are not numbers.

use super::recording::DataError;

/// Physical lines without terminators (LF or CRLF); index `i` is line `i + 1`.
/// A leading UTF-8 byte-order mark is dropped.
pub(super) fn split_lines(bytes: &[u8]) -> Vec<&[u8]> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    if bytes.is_empty() {
        return Vec::new();
    }
    let body = bytes.strip_suffix(b"\n").unwrap_or(bytes);
    body.split(|&b| b == b'\n').map(|l| l.strip_suffix(b"\r").unwrap_or(l)).collect()
}

pub(super) fn is_blank(line: &[u8]) -> bool {
    line.iter().all(u8::is_ascii_whitespace)
}

/// The line as text, or an error naming the line if it is not UTF-8.
pub(super) fn line_text<'a>(file: &str, number: usize, line: &'a [u8]) -> Result<&'a str, DataError> {
    std::str::from_utf8(line).map_err(|e| {
        DataError::at_line(file, number, format!("not valid UTF-8 text (byte {} of the line); save the file as UTF-8", e.valid_up_to() + 1))
    })
}

/// Splits one line into trimmed fields. A field may be quoted, with `""`
/// standing for a quote; anything else after a closing quote is an error.
pub(super) fn split_fields(text: &str, delimiter: char) -> Result<Vec<String>, String> {
    let mut fields = Vec::new();
    let mut chars = text.chars().peekable();
    loop {
        while chars.peek().is_some_and(|&c| c != delimiter && c.is_whitespace()) {
            chars.next();
        }
        let mut field = String::new();
        if chars.peek() == Some(&'"') {
            chars.next();
            loop {
                match chars.next() {
                    None => return Err("a quoted field is not closed (quoted fields cannot span lines)".into()),
                    Some('"') if chars.peek() == Some(&'"') => {
                        chars.next();
                        field.push('"');
                    }
                    Some('"') => break,
                    Some(c) => field.push(c),
                }
            }
            while let Some(&c) = chars.peek() {
                if c == delimiter {
                    break;
                }
                if !c.is_whitespace() {
                    return Err(format!("unexpected {c:?} after the closing quote of field {}", fields.len() + 1));
                }
                chars.next();
            }
        } else {
            while let Some(&c) = chars.peek() {
                if c == delimiter {
                    break;
                }
                field.push(c);
                chars.next();
            }
        }
        fields.push(field.trim().to_string());
        if chars.next().is_none() {
            return Ok(fields);
        }
    }
}

/// Why a cell is not a usable number.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum NumberProblem {
    Empty,
    NotANumber,
    NotFinite,
}

/// Parses a trimmed cell. `decimal_comma` accepts "1,5" (only sensible when
/// the delimiter is not a comma, as in European AiM exports).
pub(super) fn parse_number(text: &str, decimal_comma: bool) -> Result<f64, NumberProblem> {
    let text = text.trim();
    if text.is_empty() {
        return Err(NumberProblem::Empty);
    }
    let parsed = if decimal_comma && text.contains(',') && !text.contains('.') {
        text.replacen(',', ".", 1).parse::<f64>()
    } else {
        text.parse::<f64>()
    };
    match parsed {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(NumberProblem::NotFinite),
        Err(_) => Err(NumberProblem::NotANumber),
    }
}

/// A time cell of a logger's table: a number (in the time column's unit), or a clock time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum TimeCell {
    Number(f64),
    /// Seconds since midnight, or since 1970-01-01 when the cell carries its date; in UTC when
    /// the cell gives its zone (`zone_s`: the offset it gave, s east of UTC).
    Clock {
        seconds: f64,
        dated: bool,
        zone_s: Option<i32>,
        /// `23:59:60`: a leap second, the instant after 23:59:59 (the stamps after it run one
        /// second later on a clock that counts it).
        leap: bool,
    },
}

/// Why a cell is no time.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum TimeProblem {
    Number(NumberProblem),
    /// A clock time or date that cannot be (`2018-02-30`, `25:00:00`): the sentence says why.
    Impossible(String),
}

/// Parses a time cell: a number, else `HH:MM:SS[.fff]`, optionally after an ISO date
/// (`YYYY-MM-DD` and `T` or a space) and followed by `Z` or a UTC offset (`+01:00`, `-0500`,
/// `+02`), which is applied: every stamp with a zone is read in UTC (ISO 8601).
pub(super) fn parse_time_cell(text: &str, decimal_comma: bool) -> Result<TimeCell, TimeProblem> {
    match parse_number(text, decimal_comma) {
        Ok(v) => return Ok(TimeCell::Number(v)),
        Err(NumberProblem::NotANumber) => {}
        Err(p) => return Err(TimeProblem::Number(p)),
    }
    match parse_clock(text.trim()) {
        Ok(Some(c)) => Ok(c),
        Ok(None) => Err(TimeProblem::Number(NumberProblem::NotANumber)),
        Err(m) => Err(TimeProblem::Impossible(m)),
    }
}

fn days_in_month(y: i64, m: i64) -> i64 {
    match m {
        4 | 6 | 9 | 11 => 30,
        2 if (y % 4 == 0 && y % 100 != 0) || y % 400 == 0 => 29,
        2 => 28,
        _ => 31,
    }
}

/// A zone suffix: `Z`, `+HH:MM`, `+HHMM` or `+HH` (and `-`); the rest of the text and the offset
/// in seconds east of UTC.
fn split_zone(rest: &str) -> Result<(&str, Option<i32>), String> {
    if let Some(r) = rest.strip_suffix(['Z', 'z']) {
        return Ok((r, Some(0)));
    }
    let Some(i) = rest.rfind(['+', '-']).filter(|&i| i > 0) else { return Ok((rest, None)) };
    let (body, zone) = (&rest[..i], &rest[i + 1..]);
    let sign = if rest.as_bytes()[i] == b'-' { -1 } else { 1 };
    let digits: String = zone.chars().filter(|c| *c != ':').collect();
    let ok = digits.bytes().all(|c| c.is_ascii_digit()) && matches!(digits.len(), 2 | 4);
    if !ok {
        return Err(format!("{zone:?} is not a UTC offset (+HH:MM, +HHMM or +HH)"));
    }
    let (h, m): (i32, i32) = (digits[..2].parse().unwrap_or(99), digits.get(2..).map_or(0, |m| m.parse().unwrap_or(99)));
    if h > 14 || m >= 60 {
        return Err(format!("{}{zone} is not a UTC offset (they run from -12:00 to +14:00)", if sign < 0 { '-' } else { '+' }));
    }
    Ok((body, Some(sign * (h * 3600 + m * 60))))
}

/// A clock time, `Ok(None)` when the text is none, an error when it is one that cannot be.
fn parse_clock(text: &str) -> Result<Option<TimeCell>, String> {
    let b = text.as_bytes();
    let (days, rest) = if b.len() >= 11 && b[4] == b'-' && b[7] == b'-' && matches!(b[10], b'T' | b't' | b' ') {
        let num =
            |r: std::ops::Range<usize>| text.get(r).filter(|t| t.bytes().all(|c| c.is_ascii_digit())).and_then(|t| t.parse::<i64>().ok());
        let (Some(y), Some(m), Some(d)) = (num(0..4), num(5..7), num(8..10)) else { return Ok(None) };
        if !(1..=12).contains(&m) {
            return Err(format!("{} is not a date: there is no month {m}", &text[..10]));
        }
        if !(1..=days_in_month(y, m)).contains(&d) {
            return Err(format!("{} is not a date: that month has {} days", &text[..10], days_in_month(y, m)));
        }
        (Some(days_from_civil(y, m, d)), &text[11..])
    } else {
        (None, text)
    };
    let (rest, zone_s) = match split_zone(rest) {
        Ok(z) => z,
        // Text that only looks like a zone after something that is no clock is no time at all.
        Err(m) if rest.contains(':') => return Err(m),
        Err(_) => return Ok(None),
    };
    let mut parts = rest.split(':');
    let (Some(h), Some(m), Some(s)) = (parts.next(), parts.next(), parts.next()) else { return Ok(None) };
    if parts.next().is_some() || h.is_empty() || h.len() > 2 || m.len() != 2 || s.len() < 2 {
        return Ok(None);
    }
    let digits = |t: &str| t.bytes().all(|c| c.is_ascii_digit());
    if !digits(h) || !digits(m) || !s.as_bytes()[..2].iter().all(u8::is_ascii_digit) {
        return Ok(None);
    }
    let (Ok(h), Ok(m), Ok(sec)) = (h.parse::<f64>(), m.parse::<f64>(), s.replacen(',', ".", 1).parse::<f64>()) else { return Ok(None) };
    let leap = sec >= 60.0;
    if h >= 24.0 || m >= 60.0 || !(0.0..61.0).contains(&sec) || (leap && !(h == 23.0 && m == 59.0)) {
        return Err(format!("{text:?} is not a time of day"));
    }
    let local = h * 3600.0 + m * 60.0 + sec;
    let utc = local - f64::from(zone_s.unwrap_or(0));
    Ok(Some(match days {
        Some(d) => TimeCell::Clock { seconds: d as f64 * 86400.0 + utc, dated: true, zone_s, leap },
        // A zone may move a dateless time across midnight; a leap second stays past 23:59:59.
        None => TimeCell::Clock {
            seconds: if leap { utc + if utc < 0.0 { 86_400.0 } else { 0.0 } } else { utc.rem_euclid(86_400.0) },
            dated: false,
            zone_s,
            leap,
        },
    }))
}

/// Days from 1970-01-01 to a date of the proleptic Gregorian calendar (H. Hinnant's algorithm);
/// every reader of calendar dates uses it (ISO stamps here, BLF's `SYSTEMTIME`).
pub(crate) fn days_from_civil(y: i64, m: i64, d: i64) -> i64 {
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let doy = (153 * (m + if m > 2 { -3 } else { 9 }) + 2) / 5 + d - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

/// A short quoted excerpt of a cell for messages.
pub(super) fn excerpt(text: &str) -> String {
    const MAX: usize = 40;
    if text.chars().count() > MAX {
        format!("{:?}", format!("{}…", text.chars().take(MAX).collect::<String>()))
    } else {
        format!("{text:?}")
    }
}

pub(super) fn describe_number_problem(text: &str, problem: NumberProblem) -> String {
    match problem {
        NumberProblem::Empty => "the cell is empty; every sample needs a number".into(),
        NumberProblem::NotANumber => format!("{} is not a number", excerpt(text)),
        NumberProblem::NotFinite => format!("{} is not a finite number", excerpt(text)),
    }
}

/// Items listed in one sentence: the first twelve joined by `sep`, then "and N more".
pub(super) fn capped_list<S: AsRef<str>>(items: impl ExactSizeIterator<Item = S>, sep: &str) -> String {
    const SHOWN: usize = 12;
    let n = items.len();
    let mut out = items.take(SHOWN).map(|s| s.as_ref().to_string()).collect::<Vec<_>>().join(sep);
    if n > SHOWN {
        out.push_str(&format!(" and {} more", n - SHOWN));
    }
    out
}

/// "40, 41, 42" style list of line numbers, capped for long runs.
pub(super) fn line_list(lines: &[usize]) -> String {
    const SHOWN: usize = 6;
    let mut out = lines.iter().take(SHOWN).map(usize::to_string).collect::<Vec<_>>().join(", ");
    if lines.len() > SHOWN {
        out.push_str(&format!(" and {} more", lines.len() - SHOWN));
    }
    out
}
