//! Frame timing for the status bar and the frame benchmark.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

/// Time spent building each frame (the part the app controls; rendering is the backend's).
#[derive(Default)]
pub struct FrameStats {
    recent: VecDeque<(Instant, f64)>,
    /// Start-to-start intervals of consecutive frames, ms (the frame rate while redrawing
    /// continuously, e.g. during a drag; idle gaps over 100 ms are not frames and are left out).
    intervals: VecDeque<(Instant, f64)>,
    last_start: Option<Instant>,
}

impl FrameStats {
    pub(super) fn start(&mut self, now: Instant) {
        if let Some(prev) = self.last_start {
            let gap = now.duration_since(prev).as_secs_f64() * 1e3;
            if gap < 100.0 {
                self.intervals.push_back((now, gap));
            }
        }
        self.last_start = Some(now);
        while self.intervals.front().is_some_and(|(t, _)| now.duration_since(*t) > Duration::from_secs(2)) {
            self.intervals.pop_front();
        }
    }

    pub(super) fn record(&mut self, ms: f64) {
        let now = Instant::now();
        self.recent.push_back((now, ms));
        while self.recent.front().is_some_and(|(t, _)| now.duration_since(*t) > Duration::from_secs(2)) {
            self.recent.pop_front();
        }
    }

    /// Median frame-to-frame interval over the last two seconds, ms (None when idle).
    pub fn interval(&self) -> Option<f64> {
        let mut v: Vec<f64> = self.intervals.iter().map(|(_, m)| *m).collect();
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied()
    }

    /// Forget the history (benchmarks measure a gesture, not the load before it).
    pub fn clear(&mut self) {
        self.recent.clear();
        self.intervals.clear();
    }

    /// (last, median, max) over the last two seconds, ms.
    pub fn summary(&self) -> (f64, f64, f64) {
        let mut v: Vec<f64> = self.recent.iter().map(|(_, m)| *m).collect();
        if v.is_empty() {
            return (0.0, 0.0, 0.0);
        }
        let last = *v.last().unwrap_or(&0.0);
        v.sort_by(f64::total_cmp);
        (last, v[v.len() / 2], v[v.len() - 1])
    }
}
