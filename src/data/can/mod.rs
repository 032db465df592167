//! Raw CAN logs decoded with a DBC into [`SignalSet`]s: one [`Signal`] per requested DBC signal,
//! sampled at the times of the frames that carry it (nothing is resampled here; the mapping step
//! puts channels onto one time base).
//!
//! What is not decoded is counted and reported: frames of ids the DBC lacks or that no requested
//! signal needs, frames of a requested message on another interface than the one carrying most of
//! them (a car with several buses may reuse ids), frames too short for a signal, frames whose time
//! does not advance for their message, and log lines that are not frames.

pub mod blf;
pub mod dbc;
pub mod logfile;

use std::collections::HashMap;

pub use dbc::{Dbc, RawKind, SignalRef};
pub use logfile::{detect_format, Frame, LogStats};

/// Calls `f` for every data frame of the CAN log `bytes` (candump, ASC, PCAN trace or BLF) until
/// it returns `false`. Fails only when the file is not a CAN log at all.
pub fn for_each_frame(bytes: &[u8], source: &str, f: impl FnMut(&Frame) -> bool) -> Result<LogStats, DataError> {
    if blf::is_blf(bytes) {
        blf::for_each_frame(bytes, source, f)
    } else {
        logfile::for_each_text_frame(bytes, source, f)
    }
}

use super::{DataError, Signal, SignalSet};

/// Counts of one decoding pass, for the report and `--json`.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct CanStats {
    pub frames: usize,
    /// Frames that fed at least one requested signal.
    pub used_frames: usize,
    /// Frames not decoded: ids not in the DBC, not needed, or on another interface.
    pub ignored_frames: usize,
    pub ignored_unknown_id: usize,
    pub ignored_not_needed: usize,
    pub ignored_other_interface: usize,
    pub skipped_lines: usize,
    /// The interface each requested message was taken from.
    pub interfaces: Vec<(String, String)>,
}

/// Per requested signal and interface: the samples collected so far.
#[derive(Default)]
struct Series {
    time_s: Vec<f64>,
    values: Vec<f64>,
    /// Frames whose time did not advance (dropped) and the first such line.
    backwards: usize,
    first_backwards_line: usize,
    /// Frames stamped far ahead of the frames after them (dropped), the first such line, and the
    /// line of the last kept frame.
    ahead: usize,
    first_ahead_line: usize,
    last_line: usize,
}

/// A frame this far ahead of the one before it, followed by frames back before it, is a stray
/// stamp (a clock glitch): it is dropped instead of every frame after it.
const STRAY_AHEAD_S: f64 = 60.0;

/// Decodes `wanted` from the log `bytes`. `limit_s`: stop after this many seconds of log (for a
/// quick preview of every signal); `None` reads everything.
pub fn decode(
    bytes: &[u8],
    source: &str,
    db: &Dbc,
    wanted: &[SignalRef],
    limit_s: Option<f64>,
) -> Result<(SignalSet, CanStats), DataError> {
    // For each message: the wanted signals it carries (indices into `wanted`).
    let mut per_message: Vec<Vec<usize>> = vec![Vec::new(); db.messages.len()];
    for (k, r) in wanted.iter().enumerate() {
        per_message[r.message].push(k);
    }
    let mut ifaces: Vec<String> = Vec::new();
    // series[wanted index][iface index] and frames_on[message][iface]: plain vectors, since this
    // runs for every frame of a log that may hold millions.
    let mut series: Vec<Vec<Series>> = (0..wanted.len()).map(|_| Vec::new()).collect();
    let mut frames_on: Vec<Vec<usize>> = vec![Vec::new(); db.messages.len()];
    let mut length_mismatch: HashMap<usize, (usize, usize)> = HashMap::new();
    let mut short: HashMap<usize, (usize, usize)> = HashMap::new();
    let mut stats = CanStats::default();
    let mut start: Option<f64> = None;
    let log_stats = for_each_frame(bytes, source, |f| {
        let t0 = *start.get_or_insert(f.time_s);
        if limit_s.is_some_and(|l| f.time_s - t0 > l) {
            return false;
        }
        stats.frames += 1;
        let Some(m) = db.message_by_id(f.id, f.extended) else {
            stats.ignored_unknown_id += 1;
            return true;
        };
        let needed = &per_message[m];
        if needed.is_empty() {
            stats.ignored_not_needed += 1;
            return true;
        }
        let iface = match ifaces.iter().position(|i| i == f.iface) {
            Some(i) => i,
            None => {
                ifaces.push(f.iface.to_string());
                ifaces.len() - 1
            }
        };
        let on = &mut frames_on[m];
        if on.len() <= iface {
            on.resize(iface + 1, 0);
        }
        on[iface] += 1;
        let msg = &db.messages[m];
        if f.data.len() != msg.size {
            let e = length_mismatch.entry(m).or_insert((0, f.data.len()));
            e.0 += 1;
        }
        let switch = msg.multiplexor.and_then(|s| msg.signals[s].raw_bits(f.data));
        let mut used = false;
        for &k in needed {
            let def = db.signal(wanted[k]);
            if def.mux_value.is_some() && def.mux_value != switch {
                continue;
            }
            let Some(v) = def.decode(f.data) else {
                let e = short.entry(m).or_insert((0, f.line));
                e.0 += 1;
                continue;
            };
            let per_iface = &mut series[k];
            if per_iface.len() <= iface {
                per_iface.resize_with(iface + 1, Series::default);
            }
            let s = &mut per_iface[iface];
            if s.time_s.last().is_some_and(|&last| f.time_s <= last) {
                let n = s.time_s.len();
                if n >= 2 && s.time_s[n - 1] - s.time_s[n - 2] > STRAY_AHEAD_S && f.time_s > s.time_s[n - 2] {
                    // The last kept frame jumped ahead and this one is back on time: drop that one.
                    s.time_s.pop();
                    s.values.pop();
                    if s.ahead == 0 {
                        s.first_ahead_line = s.last_line;
                    }
                    s.ahead += 1;
                } else {
                    if s.backwards == 0 {
                        s.first_backwards_line = f.line;
                    }
                    s.backwards += 1;
                    continue;
                }
            }
            s.time_s.push(f.time_s);
            s.values.push(v);
            s.last_line = f.line;
            used = true;
        }
        if used {
            stats.used_frames += 1;
        }
        true
    })?;
    stats.skipped_lines = log_stats.skipped_lines;

    let mut set = SignalSet::new(source);
    let place = log_stats.place();
    if let Some((line, text)) = &log_stats.first_skipped {
        set.warnings.push(format!(
            "{source}: skipped {} {place}{} that are not CAN frames (first: {place} {line}, {text:?}); the rest loaded",
            log_stats.skipped_lines,
            if log_stats.skipped_lines == 1 { "" } else { "s" }
        ));
    }
    set.warnings.extend(log_stats.notes.iter().map(|n| format!("{source}: {n}")));
    // Each message comes from the interface that carried most of its frames.
    let mut chosen: Vec<Option<usize>> = vec![None; db.messages.len()];
    for (m, slot) in chosen.iter_mut().enumerate() {
        let best = frames_on[m].iter().enumerate().filter(|(_, &n)| n > 0).map(|(i, &n)| (n, i)).max();
        if let Some((_, i)) = best {
            *slot = Some(i);
            stats.ignored_other_interface += frames_on[m].iter().enumerate().filter(|&(j, _)| j != i).map(|(_, &n)| n).sum::<usize>();
            stats.interfaces.push((db.messages[m].name.clone(), ifaces[i].clone()));
        }
    }
    if stats.ignored_other_interface > 0 {
        let list: Vec<String> = stats.interfaces.iter().map(|(m, i)| format!("{m} from {i}")).collect();
        set.warnings.push(format!(
            "{source}: {} frames of the requested messages on other interfaces were ignored (took {})",
            stats.ignored_other_interface,
            list.join(", ")
        ));
    }
    for (m, (n, len)) in &length_mismatch {
        let msg = &db.messages[*m];
        set.warnings
            .push(format!("{source}: {n} frames of {} (0x{:X}) have {len} bytes where the DBC says {}", msg.name, msg.id, msg.size));
    }
    for (m, (n, line)) in &short {
        let msg = &db.messages[*m];
        set.warnings.push(format!(
            "{source}: {n} frames of {} (0x{:X}) are too short for some of its signals and were not decoded for them (first: {place} {line})",
            msg.name, msg.id
        ));
    }
    // Signals whose frames were seen but whose time stamps never advanced (a reversed, constant or
    // all-zero time column): when that is every signal with frames, say so instead of leaving the
    // mapping to report a missing channel.
    let mut stuck: Option<(String, usize, usize)> = None;
    let mut any_advancing = false;
    for (k, r) in wanted.iter().enumerate() {
        let Some(s) = chosen[r.message].and_then(|i| series[k].get(i)) else { continue };
        if s.time_s.len() >= 2 {
            any_advancing = true;
        } else if s.backwards > 0 && stuck.is_none() {
            let name = format!("{}.{}", db.messages[r.message].name, db.signal(*r).name);
            stuck = Some((name, s.backwards + s.time_s.len(), s.first_backwards_line));
        }
    }
    if let (Some((name, frames, line)), false) = (stuck, any_advancing) {
        return Err(DataError::in_file(
            source,
            format!(
                "the time stamps never increase: the {frames} frames of {name} repeat or go back in time from {place} {line} on, so the log's time stamps are reversed, constant or zero"
            ),
        ));
    }
    for (k, r) in wanted.iter().enumerate() {
        let def = db.signal(*r);
        let msg = &db.messages[r.message];
        let s = chosen[r.message].and_then(|i| series[k].get_mut(i).map(std::mem::take)).unwrap_or_default();
        if s.ahead > 0 {
            set.warnings.push(format!(
                "{source}: {} frames of {}.{} are stamped more than {STRAY_AHEAD_S} s ahead of the frames after them and were dropped (first: {place} {})",
                s.ahead, msg.name, def.name, s.first_ahead_line
            ));
        }
        if s.backwards > 0 {
            set.warnings.push(format!(
                "{source}: {} frames of {}.{} do not advance in time and were dropped (first: {place} {})",
                s.backwards, msg.name, def.name, s.first_backwards_line
            ));
        }
        set.signals.push(Signal {
            name: def.name.clone(),
            group: msg.name.clone(),
            unit: def.unit.clone(),
            comment: def.comment.clone(),
            time_s: s.time_s,
            values: s.values,
            resolution: matches!(def.kind, RawKind::Signed | RawKind::Unsigned).then_some(def.factor.abs()).filter(|f| *f > 0.0),
        });
    }
    stats.ignored_frames = stats.ignored_unknown_id + stats.ignored_not_needed + stats.ignored_other_interface;
    Ok((set, stats))
}

#[cfg(test)]
mod tests {
    use super::*;

    const DBC: &str = "VERSION \"\"\n\nBU_: A\n\nBO_ 37 ANGLE: 8 A\n SG_ COARSE : 3|12@0- (1.5,0) [0|0] \"deg\" A\n \
                       SG_ FINE : 39|4@0- (0.1,0) [0|0] \"deg\" A\n\nBO_ 180 SPEED: 8 A\n SG_ SPEED : 47|16@0+ (0.01,0) [0|250] \"km/h\" A\n";

    #[test]
    fn decodes_counts_and_picks_the_busiest_interface() {
        let db = Dbc::parse(DBC, "t.dbc").unwrap();
        let want = [db.resolve("COARSE").unwrap(), db.resolve("SPEED").unwrap()];
        let log = "(1.00) can0 025#0001000000000000\n(1.01) can0 0B4#00000000001D4C00\n(1.02) can1 0B4#0000000000000000\n\
                   (1.03) can0 025#0002000000000000\n(1.03) can0 025#0003000000000000\n(1.04) can0 7FF#00\n(1.05) can0 0B4#0000000000\n";
        let (set, st) = decode(log.as_bytes(), "t.log", &db, &want, None).unwrap();
        assert_eq!(set.signals[0].values, [1.5, 3.0], "the repeated time is dropped");
        assert_eq!(set.signals[0].qualified_name(), "ANGLE.COARSE");
        assert_eq!(set.signals[1].values, [75.0], "0x1D4C * 0.01 km/h");
        assert_eq!(set.signals[1].resolution, Some(0.01));
        assert_eq!((st.frames, st.ignored_unknown_id, st.ignored_other_interface), (7, 1, 1));
        let w = set.warnings.join("\n");
        assert!(w.contains("do not advance in time") && w.contains("line 5"), "{w}");
        assert!(w.contains("too short"), "{w}");
        assert!(w.contains("other interfaces"), "{w}");
    }

    #[test]
    fn a_stray_frame_far_ahead_is_dropped_not_everything_after_it() {
        let db = Dbc::parse(DBC, "t.dbc").unwrap();
        let want = [db.resolve("SPEED").unwrap()];
        let f = |t: f64| format!("({t:.6}) can0 0B4#00000000001D4C00\n");
        let log: String = [1.0, 1.01, 1_000_001.02, 1.03, 1.04, 1.05].iter().map(|&t| f(t)).collect();
        let (set, _) = decode(log.as_bytes(), "t.log", &db, &want, None).unwrap();
        assert_eq!(set.signals[0].time_s, [1.0, 1.01, 1.03, 1.04, 1.05]);
        let w = set.warnings.join("\n");
        assert!(w.contains("ahead") && w.contains("line 3"), "{w}");
        // Stamps that never increase are named as such.
        let zero: String = (0..5).map(|_| f(0.0)).collect();
        let e = decode(zero.as_bytes(), "t.log", &db, &want, None).map(|_| ()).unwrap_err().to_string();
        assert!(e.contains("time stamps never increase"), "{e}");
    }
}
