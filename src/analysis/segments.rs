//! A drive turned into the runs an analysis uses: each valid event as a run with its own metric
//! window (so metrics vs speed and the tuning comparison work on a drive as on a test-track
//! session), and for fits the whole drive, its valid events or a time range, always split where the
//! car is below the speed floor (the single-track model is singular at standstill, docs/MODEL.md §4).

use serde::Serialize;

use super::events::{find_events, DriveEvents, Event, Thresholds};
use crate::data::schema::{META_CONE_DISTANCE_M, META_TEST_SPEED_KMH, META_WINDOW_END_S, META_WINDOW_START_S};
use crate::data::Recording;
use crate::metrics::{self, Metrics};

/// Straight driving kept before and after an event in its run, s: the metric filter's edge
/// transient dies out within it and the replay starts from the straight-ahead steady state.
pub const EVENT_MARGIN_S: f64 = 2.0;
/// Stretches below the floor shorter than this stay in (speed noise around the floor), s.
pub const MIN_EXCLUDED_S: f64 = 1.0;
/// Moving stretches shorter than this are dropped from a fit, s (too short to replay).
pub const MIN_SEGMENT_S: f64 = 2.0;

/// Samples `[a, b)` of a recording as a new recording (metadata kept, `source` renamed).
/// `rec` cut at every step of its clock longer than `max_gap_s` (a logger that stopped, or the
/// stretches a repaired clock keeps apart, MODEL.md §13.1), each piece named by its span. Pieces
/// of fewer than `min_samples` samples are left out; returns the pieces and how many were.
pub fn split_at_gaps(rec: &Recording, max_gap_s: f64, min_samples: usize) -> (Vec<Recording>, usize) {
    let t = &rec.time_s;
    let cuts: Vec<usize> = (1..t.len()).filter(|&k| t[k] - t[k - 1] > max_gap_s).collect();
    if cuts.is_empty() {
        return (vec![rec.clone()], 0);
    }
    let bounds: Vec<usize> = std::iter::once(0).chain(cuts).chain(std::iter::once(t.len())).collect();
    let (mut pieces, mut dropped) = (Vec::new(), 0);
    for w in bounds.windows(2) {
        let (a, b) = (w[0], w[1]);
        if b - a < min_samples {
            dropped += 1;
            continue;
        }
        pieces.push(slice(rec, a, b, format!("{} [{:.1}-{:.1} s]", rec.source, t[a], t[b - 1])));
    }
    (pieces, dropped)
}

pub fn slice(rec: &Recording, a: usize, b: usize, source: String) -> Recording {
    let cut = |v: &Vec<f64>| v[a..b].to_vec();
    Recording {
        source,
        metadata: rec.metadata.clone(),
        time_s: cut(&rec.time_s),
        speed_mps: cut(&rec.speed_mps),
        steer_angle_rad: cut(&rec.steer_angle_rad),
        lat_acc_mps2: rec.lat_acc_mps2.as_ref().map(cut),
        steer_torque_nm: rec.steer_torque_nm.as_ref().map(cut),
        yaw_rate_radps: rec.yaw_rate_radps.as_ref().map(cut),
        extra: rec.extra.iter().map(|(k, v)| (k.clone(), cut(v))).collect(),
    }
}

/// Index range of the samples with `t0 <= t <= t1`.
fn index_range(t: &[f64], t0: f64, t1: f64) -> (usize, usize) {
    (t.partition_point(|&x| x < t0), t.partition_point(|&x| x <= t1))
}

/// The run of one event: the event plus up to [`EVENT_MARGIN_S`] each side (not into a neighbouring
/// event, not below the speed floor), its metric window the event, its test speed the event's
/// mean speed, and a cone distance estimated from the steering peaks when the drive has none.
pub fn event_recording(rec: &Recording, drive: &DriveEvents, ev: &Event) -> Recording {
    let prev_end = drive.events.iter().rev().find(|e| e.end_s < ev.start_s).map_or(f64::MIN, |e| e.end_s);
    let next_start = drive.events.iter().find(|e| e.start_s > ev.end_s).map_or(f64::MAX, |e| e.start_s);
    let floor = drive.thresholds.min_speed_kmh / 3.6;
    let (mut a, mut b) = index_range(&rec.time_s, (ev.start_s - EVENT_MARGIN_S).max(prev_end), (ev.end_s + EVENT_MARGIN_S).min(next_start));
    let (ea, eb) = index_range(&rec.time_s, ev.start_s, ev.end_s);
    // Keep the margin above the floor (a slow event keeps its own samples).
    while a < ea && rec.speed_mps[a] < floor {
        a += 1;
    }
    while b > eb && rec.speed_mps[b - 1] < floor {
        b -= 1;
    }
    let mut out = slice(rec, a, b, format!("{}#event{}", rec.source, ev.index));
    out.set_meta(META_WINDOW_START_S, ev.start_s);
    out.set_meta(META_WINDOW_END_S, ev.end_s);
    out.set_meta(META_TEST_SPEED_KMH, (ev.mean_speed_kmh * 10.0).round() / 10.0);
    out.set_meta("event_kind", ev.kind.name());
    out.set_meta("event_index", ev.index);
    out.set_meta("event_of", &rec.source);
    if rec.cone_distance_m().is_none() {
        if let Some(b) = ev.cone_distance_estimate_m {
            // Good to about 2 m (tests/events.rs); courses are laid out in steps of 5 m, and runs
            // of one course must share one value to be compared together.
            out.set_meta(META_CONE_DISTANCE_M, (b / 5.0).round() * 5.0);
            out.set_meta("cone_distance_estimated", "true");
        }
    }
    out
}

/// One event with its run and metrics (None when invalid, or when the metrics fail: the reason is
/// then in `metrics_error`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EventRun {
    pub event: Event,
    #[serde(skip)]
    pub recording: Recording,
    pub metrics: Option<Metrics>,
    pub metrics_error: Option<String>,
}

impl EventRun {
    /// A valid event whose metrics could be computed, or that has none to compute because the car
    /// had no accelerometer (MODEL.md §15.7): either is a run to fit.
    pub fn usable(&self) -> bool {
        self.event.valid && (self.metrics.is_some() || self.recording.lat_acc_mps2.is_none())
    }
}

/// The events of a drive with their runs and per-event metrics.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DriveAnalysis {
    pub drive: DriveEvents,
    pub runs: Vec<EventRun>,
}

impl DriveAnalysis {
    /// The runs of the valid events whose metrics could be computed, or that have no metrics to
    /// compute because the car had no accelerometer (MODEL.md §15.7): those are fitted all the same.
    pub fn valid_recordings(&self) -> Vec<Recording> {
        self.runs.iter().filter(|r| r.usable()).map(|r| r.recording.clone()).collect()
    }
}

/// Events, their runs and the paper's metrics of each valid one.
pub fn analyse(rec: &Recording, th: &Thresholds) -> Result<DriveAnalysis, String> {
    let drive = find_events(rec, th)?;
    let runs = drive
        .events
        .iter()
        .map(|ev| {
            let recording = event_recording(rec, &drive, ev);
            let (metrics, metrics_error) = if ev.valid {
                match metrics::of_recording(&recording) {
                    Ok(m) => (Some(m), None),
                    Err(e) => (None, Some(e.to_string())),
                }
            } else {
                (None, None)
            };
            EventRun { event: ev.clone(), recording, metrics, metrics_error }
        })
        .collect();
    Ok(DriveAnalysis { drive, runs })
}

/// Which part of the recordings a fit, diagnosis or tuning uses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Selection {
    Whole,
    ValidEvents,
    TimeRange(f64, f64),
}

/// The runs an analysis should use and what was left out, in one sentence per input.
#[derive(Clone, Debug, PartialEq)]
pub struct Segmented {
    pub recordings: Vec<Recording>,
    pub notes: Vec<String>,
}

/// Split a recording into its stretches at or above the speed floor, each at least
/// [`MIN_SEGMENT_S`] long; returns them and the seconds left out.
pub fn moving_segments(rec: &Recording, min_speed_kmh: f64) -> (Vec<Recording>, f64) {
    let floor = min_speed_kmh / 3.6;
    let n = rec.len();
    // Below the floor for less than MIN_EXCLUDED_S is speed noise on a run at the floor, not a stop.
    let mut below: Vec<bool> = rec.speed_mps.iter().map(|&v| v < floor).collect();
    let mut k = 0;
    while k < n {
        if !below[k] {
            k += 1;
            continue;
        }
        let a = k;
        while k < n && below[k] {
            k += 1;
        }
        if rec.time_s[k - 1] - rec.time_s[a] < MIN_EXCLUDED_S {
            below[a..k].iter_mut().for_each(|b| *b = false);
        }
    }
    let mut out = Vec::new();
    let mut kept = 0.0;
    let mut k = 0;
    while k < n {
        if below[k] {
            k += 1;
            continue;
        }
        let a = k;
        while k < n && !below[k] {
            k += 1;
        }
        let len = rec.time_s[k - 1] - rec.time_s[a];
        if len >= MIN_SEGMENT_S {
            kept += len;
            let name = if a == 0 && k == n {
                rec.source.clone()
            } else {
                format!("{} [{:.1}-{:.1} s]", rec.source, rec.time_s[a], rec.time_s[k - 1])
            };
            let mut s = slice(rec, a, k, name);
            if let Some((w0, w1)) = rec.metric_window() {
                // A window outside the piece would refuse the piece's metrics; clip or drop it.
                let (c0, c1) = (w0.max(s.time_s[0]), w1.min(s.time_s[s.len() - 1]));
                if c0 < c1 {
                    s.set_meta(META_WINDOW_START_S, c0);
                    s.set_meta(META_WINDOW_END_S, c1);
                } else {
                    s.remove_meta(META_WINDOW_START_S);
                    s.remove_meta(META_WINDOW_END_S);
                }
            }
            out.push(s);
        }
    }
    let total = if n > 1 { rec.time_s[n - 1] - rec.time_s[0] } else { 0.0 };
    (out, (total - kept).max(0.0))
}

/// The runs of `sel` from each recording, split below the speed floor, with a note per input
/// saying what was excluded (none when nothing was).
pub fn select(recs: &[Recording], sel: Selection, th: &Thresholds) -> Result<Segmented, String> {
    let mut out = Segmented { recordings: Vec::new(), notes: Vec::new() };
    for rec in recs {
        match sel {
            Selection::ValidEvents => {
                let an = analyse(rec, th)?;
                let valid = an.valid_recordings();
                out.notes.push(format!(
                    "{}: {} of {} manoeuvre(s) valid for the analysis ({:.1} s of {:.1} s); the rest of the drive is excluded",
                    rec.source,
                    valid.len(),
                    an.drive.events.len(),
                    valid.iter().map(|r| r.time_s[r.len() - 1] - r.time_s[0]).sum::<f64>(),
                    an.drive.duration_s
                ));
                out.recordings.extend(valid);
            }
            Selection::Whole | Selection::TimeRange(..) => {
                let cropped;
                let base = if let Selection::TimeRange(t0, t1) = sel {
                    let (a, b) = index_range(&rec.time_s, t0, t1);
                    if b < a + 2 {
                        return Err(format!(
                            "{}: the time range {t0}-{t1} s holds no samples (the recording spans {:.2}-{:.2} s)",
                            rec.source,
                            rec.time_s[0],
                            rec.time_s[rec.len() - 1]
                        ));
                    }
                    cropped = slice(rec, a, b, rec.source.clone());
                    &cropped
                } else {
                    rec
                };
                let (segs, excluded) = moving_segments(base, th.min_speed_kmh);
                if excluded > 0.05 || segs.len() != 1 {
                    out.notes.push(format!(
                        "{}: {:.1} s below {} km/h (standstill or too slow for the single-track model) excluded from the cost; {} moving stretch(es) used",
                        rec.source,
                        excluded,
                        th.min_speed_kmh,
                        segs.len()
                    ));
                }
                out.recordings.extend(segs);
            }
        }
    }
    if out.recordings.is_empty() {
        return Err(format!("no usable run left: {}", out.notes.join("; ")));
    }
    Ok(out)
}
