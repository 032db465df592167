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

    pub fn validate(&self) -> Result<(), String> {
        if !(self.cone_offset.is_finite() && self.cone_offset > 0.0 && self.cone_offset <= 20.0) {
            return Err(format!("cone offset {} m must be in (0, 20] m", self.cone_offset));
        }
        if !(self.cone_distance.is_finite() && self.cone_distance >= 5.0 && self.cone_distance <= 500.0) {
            return Err(format!("cone distance {} m must be in [5, 500] m", self.cone_distance));
        }
        Ok(())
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
}
