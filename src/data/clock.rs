//! Clocks as loggers write them (MODEL.md §13.1): a table's time column repaired into one time line,
//! never refused. Each repair is a note naming what was done and how many rows it touched.
//!
//! - A **restart** (a lap or segment column changes and the clock goes back, or without such a
//!   column the clock falls back to within [`RESTART_NEAR_STEPS`] steps of where it began) is
//!   stitched on: the new stretch starts one typical step after the last sample.
//! - A **step back** of at most [`JITTER_STEPS`] steps is a row stamped out of order (a logger
//!   that writes from two buffers): the rows are put in time order.
//! - A longer step back that is not a restart **splits** the recording: the next stretch is
//!   stitched on after a gap of [`SPLIT_GAP_S`], longer than the fit's and the events' gap limits,
//!   so both treat the stretches apart.
//! - **Repeated stamps** (also those the ordering brings together) are merged into one sample, the
//!   mean of their rows.
//! - Irregular sampling is accepted as it is: the replay resamples onto its own grid.

/// A step back of at most this many typical steps is a row out of order.
pub const JITTER_STEPS: f64 = 3.0;
/// Without a lap column a clock that falls back to within this many typical steps of where it
/// began has restarted.
pub const RESTART_NEAR_STEPS: f64 = 10.0;
/// The gap a step back that is not a restart leaves between the stretches it splits, s.
pub const SPLIT_GAP_S: f64 = 10.0;

/// The repaired time line of a table's rows.
#[derive(Clone, Debug, PartialEq)]
pub struct Repaired {
    /// The sample each row belongs to (rows with one stamp share it), in time order.
    pub sample_of_row: Vec<usize>,
    /// Each sample's time, s, strictly increasing.
    pub time_s: Vec<f64>,
    /// What was done, one sentence each (empty when the clock needed nothing).
    pub notes: Vec<String>,
}

/// Repair `raw` (the rows' times in file order, s); `lap`: a lap or segment column's value per row.
/// `line_of(row)` names a row's line in the notes. None when there are rows but no two of them
/// have times in increasing order.
pub fn repair(raw: &[f64], lap: Option<&[f64]>, line_of: &dyn Fn(usize) -> usize) -> Option<Repaired> {
    let n = raw.len();
    if n == 0 {
        return None;
    }
    if n == 1 {
        return Some(Repaired { sample_of_row: vec![0], time_s: raw.to_vec(), notes: Vec::new() });
    }
    let step = typical_step(raw, lap)?;
    let mut adjusted = Vec::with_capacity(n);
    adjusted.push(raw[0]);
    let (mut offset, mut clock_start) = (0.0, raw[0]);
    let (mut restarts, mut splits, mut out_of_order) = (Vec::new(), Vec::new(), 0usize);
    let mut last = raw[0];
    for i in 1..n {
        let d = raw[i] - raw[i - 1];
        let lap_changed = lap.is_some_and(|l| l[i] != l[i - 1]);
        let prev_adj = last;
        if d < 0.0 && lap_changed {
            offset = prev_adj + step - raw[i];
            clock_start = raw[i];
            restarts.push(line_of(i));
        } else if d < 0.0 && -d <= JITTER_STEPS * step {
            out_of_order += 1;
        } else if d < 0.0 && raw[i] <= clock_start + RESTART_NEAR_STEPS * step {
            offset = prev_adj + step - raw[i];
            clock_start = raw[i];
            restarts.push(line_of(i));
        } else if d < 0.0 {
            offset = prev_adj + SPLIT_GAP_S - raw[i];
            clock_start = raw[i];
            splits.push(line_of(i));
        }
        let t = raw[i] + offset;
        adjusted.push(t);
        last = last.max(t);
    }
    // Time order (stable: rows with one stamp keep their file order), then one sample per stamp.
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| adjusted[a].total_cmp(&adjusted[b]));
    let mut sample_of_row = vec![0; n];
    let mut time_s: Vec<f64> = Vec::with_capacity(n);
    let mut merged = 0usize;
    for &r in &order {
        if time_s.last().is_some_and(|&t| adjusted[r] <= t) {
            merged += 1;
        } else {
            time_s.push(adjusted[r]);
        }
        sample_of_row[r] = time_s.len() - 1;
    }
    let mut notes = Vec::new();
    let lines = |v: &[usize]| crate::data::csv_text::capped_list(v.iter().map(|l| l.to_string()), ", ");
    if !restarts.is_empty() {
        let by = if lap.is_some() { "at the lap column's changes" } else { "back to its start" };
        notes.push(format!(
            "the clock restarted {} time(s) {by} (lines {}): stitched into one time line, each restart one typical step ({:.0} ms) after the sample before it",
            restarts.len(),
            lines(&restarts),
            step * 1e3
        ));
    }
    if !splits.is_empty() {
        notes.push(format!(
            "the clock stepped back {} time(s) without restarting (lines {}): the stretches are kept {SPLIT_GAP_S:.0} s apart, so the fit and the events treat them separately",
            splits.len(),
            lines(&splits)
        ));
    }
    if out_of_order > 0 {
        notes.push(format!(
            "{out_of_order} row(s) were stamped before the row above them (by at most {JITTER_STEPS:.0} steps): put in time order"
        ));
    }
    if merged > 0 {
        notes.push(format!("{merged} row(s) repeated a time stamp: merged with it (the mean of their rows)"));
    }
    Some(Repaired { sample_of_row, time_s, notes })
}

/// The median of the forward steps within a lap, s; None when the time never moves forward.
fn typical_step(raw: &[f64], lap: Option<&[f64]>) -> Option<f64> {
    let mut steps: Vec<f64> = (1..raw.len())
        .filter(|&i| lap.is_none_or(|l| l[i] == l[i - 1]))
        .map(|i| raw[i] - raw[i - 1])
        .filter(|d| *d > 0.0 && d.is_finite())
        .collect();
    if steps.is_empty() {
        return None;
    }
    let mid = steps.len() / 2;
    steps.select_nth_unstable_by(mid, f64::total_cmp);
    Some(steps[mid])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(i: usize) -> usize {
        i + 2
    }

    #[test]
    fn an_ordered_clock_is_left_alone() {
        let r = repair(&[0.0, 0.01, 0.02, 0.03], None, &line).unwrap();
        assert_eq!(r.time_s, vec![0.0, 0.01, 0.02, 0.03]);
        assert_eq!(r.sample_of_row, vec![0, 1, 2, 3]);
        assert!(r.notes.is_empty());
    }

    #[test]
    fn lap_restarts_are_stitched_and_repeats_merged() {
        // Two laps, the clock back to 0 at the second; row 2 repeats row 1's stamp.
        let raw = [0.0, 0.02, 0.02, 0.04, 0.06, 0.0, 0.02, 0.04];
        let lap = [1.0, 1.0, 1.0, 1.0, 1.0, 2.0, 2.0, 2.0];
        let r = repair(&raw, Some(&lap), &line).unwrap();
        assert_eq!(r.sample_of_row, vec![0, 1, 1, 2, 3, 4, 5, 6]);
        let want = [0.0, 0.02, 0.04, 0.06, 0.08, 0.10, 0.12];
        assert!(r.time_s.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-12), "{:?}", r.time_s);
        assert_eq!(r.notes.len(), 2, "{:?}", r.notes);
        assert!(r.notes[0].contains("restarted 1 time") && r.notes[0].contains("lines 7"), "{}", r.notes[0]);
    }

    #[test]
    fn a_row_out_of_order_is_sorted_a_restart_without_laps_stitched_and_a_far_step_back_splits() {
        // Rows 0-19 at 0.1 s, row 3 stamped 1.5 steps early; at row 20 the clock restarts at 0 and
        // runs 20 rows; at row 40 it steps back to 1.2 s (far from its start, 12 steps back).
        let mut raw: Vec<f64> = (0..20).map(|i| 0.1 * i as f64).collect();
        raw[3] = 0.15;
        raw.extend((0..20).map(|i| 0.1 * i as f64));
        raw.extend((0..5).map(|i| 1.2 + 0.1 * i as f64));
        let r = repair(&raw, None, &line).unwrap();
        assert!(r.time_s.windows(2).all(|w| w[1] > w[0]));
        assert_eq!(r.time_s.len(), raw.len());
        assert!(r.sample_of_row[3] < r.sample_of_row[2], "row 3 goes before row 2");
        // The restart continues one step after 1.9 s; the split leaves SPLIT_GAP_S after 3.9 s.
        assert!((r.time_s[r.sample_of_row[20]] - 2.0).abs() < 1e-9, "{}", r.time_s[r.sample_of_row[20]]);
        assert!((r.time_s[r.sample_of_row[40]] - (3.9 + SPLIT_GAP_S)).abs() < 1e-9, "{}", r.time_s[r.sample_of_row[40]]);
        assert_eq!(r.notes.len(), 3, "{:?}", r.notes);
        assert!(r.notes[0].contains("lines 22") && r.notes[1].contains("lines 42"), "{:?}", r.notes);
    }

    proptest::proptest! {
        /// Whatever a clock column holds (restarts, repeats, steps back, laps that change or not),
        /// the repair gives a strictly increasing time line every row belongs to, or says there is
        /// none; it never panics.
        #[test]
        fn any_clock_repairs_to_a_time_line(
            raw in proptest::collection::vec(-5i32..50, 0..200),
            laps in proptest::collection::vec(0u8..3, 0..200),
            scale in 1e-3f64..10.0,
        ) {
            let raw: Vec<f64> = raw.iter().map(|&x| x as f64 * scale).collect();
            let lap: Option<Vec<f64>> = (laps.len() >= raw.len()).then(|| laps[..raw.len()].iter().map(|&l| l as f64).collect());
            if let Some(r) = repair(&raw, lap.as_deref(), &line) {
                proptest::prop_assert!(r.time_s.windows(2).all(|w| w[1] > w[0]));
                proptest::prop_assert_eq!(r.sample_of_row.len(), raw.len());
                proptest::prop_assert!(r.sample_of_row.iter().all(|&k| k < r.time_s.len()));
                proptest::prop_assert!(r.time_s.iter().all(|t| t.is_finite()));
            }
        }
    }

    #[test]
    fn a_clock_that_never_moves_has_no_time_line() {
        assert!(repair(&[1.0, 1.0, 1.0], None, &line).is_none());
        assert!(repair(&[], None, &line).is_none());
        assert_eq!(repair(&[2.0], None, &line).unwrap().time_s, vec![2.0]);
    }
}
