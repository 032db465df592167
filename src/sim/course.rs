//! Double lane change course (paper Fig. 1, Table 2; MODEL.md §6).
//!
//! Three cones on the line Y = -a at X1 = 40 m, X1 + b, X1 + 2b. The desired path passes each cone
//! with lateral clearance a, weaving left-right-left with half-cosine transitions:
//! Yd = 0 up to X1, -2a S1((X-X1)/b) to X2, -2a (1 - S1((X-X2)/b)) to X3, 0 after, S1(u) = (1-cos pi u)/2.

use serde::{Deserialize, Serialize};

/// X position of the first cone, m.
pub const FIRST_CONE_X: f64 = 40.0;
/// The course ends this far after the last cone, m.
pub const RUN_OUT: f64 = 50.0;
/// Metric window for simulated runs: X in [X1 - 10 m, X3 + 20 m].
pub const WINDOW_BEFORE: f64 = 10.0;
pub const WINDOW_AFTER: f64 = 20.0;

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Course {
    /// Cone offset a, m (3 m in the paper).
    pub cone_offset: f64,
    /// Cone distance b, m (35 or 55 m).
    pub cone_distance: f64,
}

impl Course {
    pub fn new(cone_offset: f64, cone_distance: f64) -> Self {
        Course { cone_offset, cone_distance }
    }

    /// The paper's course with a = 3 m.
    pub fn paper(cone_distance: f64) -> Self {
        Course::new(3.0, cone_distance)
    }

    /// Cone X positions.
    pub fn cones(&self) -> [f64; 3] {
        let x1 = FIRST_CONE_X;
        [x1, x1 + self.cone_distance, x1 + 2.0 * self.cone_distance]
    }

    /// Cone lateral position (all on Y = -a).
    pub fn cone_y(&self) -> f64 {
        -self.cone_offset
    }

    /// Where the run stops, m.
    pub fn end_x(&self) -> f64 {
        self.cones()[2] + RUN_OUT
    }

    /// The X interval whose samples the metrics use.
    pub fn metric_window(&self) -> (f64, f64) {
        let c = self.cones();
        (c[0] - WINDOW_BEFORE, c[2] + WINDOW_AFTER)
    }

    /// Desired lateral position Yd(X), m.
    #[inline]
    pub fn desired_y(&self, x: f64) -> f64 {
        let [x1, x2, x3] = self.cones();
        let a2 = 2.0 * self.cone_offset;
        let s1 = |u: f64| 0.5 * (1.0 - (std::f64::consts::PI * u).cos());
        if x <= x1 || x >= x3 {
            0.0
        } else if x <= x2 {
            -a2 * s1((x - x1) / self.cone_distance)
        } else {
            -a2 * (1.0 - s1((x - x2) / self.cone_distance))
        }
    }

    /// Yd at `N` points ahead of X, the first `first` metres ahead and then every `dx` metres
    /// (the preview driver's targets, [`PathAhead`]).
    pub fn path_ahead(&self, first: f64, dx: f64) -> PathAhead {
        let (sin_step, cos_step) = (std::f64::consts::PI * dx / self.cone_distance).sin_cos();
        PathAhead { course: *self, first, dx, cos_step, sin_step }
    }

    pub fn validate(&self) -> Result<(), String> {
        if !(self.cone_offset.is_finite() && self.cone_offset > 0.0 && self.cone_offset <= 20.0) {
            return Err(format!("cone offset {} m is outside the range (0, 20] m", self.cone_offset));
        }
        if !(self.cone_distance.is_finite() && self.cone_distance >= 5.0 && self.cone_distance <= 500.0) {
            return Err(format!("cone distance {} m is outside the range [5, 500] m", self.cone_distance));
        }
        Ok(())
    }
}

/// The desired path at evenly spaced points ahead: one sine and cosine per call instead of one
/// cosine per point (the driver asks every 10 ms). On (X1, X3) both half-cosine transitions are
/// Yd = -a (1 - cos u) with u = pi (X - X1) / b (the second is -2a (1 - S1(u - pi)) and
/// cos(u - pi) = -cos u), so neighbouring points are one rotation by pi dx / b apart.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathAhead {
    course: Course,
    first: f64,
    dx: f64,
    cos_step: f64,
    sin_step: f64,
}

impl PathAhead {
    /// Yd(X + first + k dx) for k = 0..N, m.
    #[inline]
    pub fn at<const N: usize>(&self, x: f64) -> [f64; N] {
        let mut out = [0.0; N];
        let [x1, _, x3] = self.course.cones();
        let x0 = x + self.first;
        if N == 0 || x0 + (N - 1) as f64 * self.dx <= x1 || x0 >= x3 {
            return out;
        }
        let (mut s, mut c) = (std::f64::consts::PI * (x0 - x1) / self.course.cone_distance).sin_cos();
        for (k, y) in out.iter_mut().enumerate() {
            let xk = x0 + k as f64 * self.dx;
            if xk > x1 && xk < x3 {
                *y = -self.course.cone_offset * (1.0 - c);
            }
            (c, s) = (c * self.cos_step - s * self.sin_step, s * self.cos_step + c * self.sin_step);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn path_passes_the_cones_with_clearance_a() {
        let c = Course::paper(35.0);
        let [x1, x2, x3] = c.cones();
        assert_eq!(c.desired_y(x1), 0.0); // 3 m left of the first cone (at Y = -3)
        assert!((c.desired_y(x2) + 6.0).abs() < 1e-12); // 3 m right of the second
        assert!(c.desired_y(x3).abs() < 1e-12);
        assert!((c.desired_y(x1 + 17.5) + 3.0).abs() < 1e-12);
        // Continuous everywhere.
        for i in 0..2000 {
            let x = 30.0 + i as f64 * 0.07;
            assert!((c.desired_y(x + 1e-6) - c.desired_y(x)).abs() < 1e-5);
        }
        assert_eq!(c.end_x(), 160.0);
    }

    #[test]
    fn path_ahead_is_the_desired_path_at_its_points() {
        for (b, first, dx) in [(35.0, 0.56, 0.56), (55.0, 2.8, 2.8), (35.0, 1.0, 0.3)] {
            let c = Course::paper(b);
            let ahead = c.path_ahead(first, dx);
            for i in 0..4000 {
                let x = i as f64 * 0.05;
                let got = ahead.at::<6>(x);
                for (k, g) in got.iter().enumerate() {
                    let want = c.desired_y(x + first + k as f64 * dx);
                    assert!((g - want).abs() < 1e-12, "b {b} x {x} point {k}: {g} vs {want}");
                }
            }
        }
    }
}
