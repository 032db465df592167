//! One closed-loop double lane change, reduced to what tables and plots need: the steering metrics
//! and the driver-model checks of MODEL.md §7.

use rayon::prelude::*;
use serde::Serialize;

use crate::metrics::{self, Metrics};
use crate::model::Params;
use crate::sim::{simulate_course, Course, CourseRun, SimConfig};

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CourseResult {
    pub speed_kmh: f64,
    pub cone_distance_m: f64,
    pub cone_offset_m: f64,
    pub metrics: Metrics,
    /// max |Y - Yd| over the course, m (MODEL.md §7 requires <= 0.6 m).
    pub max_path_error_m: f64,
    /// max steering wheel rate, deg/s (MODEL.md §7 requires < 800 deg/s).
    pub max_steer_rate_dps: f64,
}

/// Simulate and reduce one run. Errors are sentences (a diverged run names its time).
pub fn evaluate_course(params: &Params, course: &Course, speed_kmh: f64, cfg: &SimConfig) -> Result<(CourseResult, CourseRun), String> {
    let run = simulate_course(params, course, speed_kmh / 3.6, cfg).map_err(|e| e.to_string())?;
    let m = metrics::of_course_run(&run).map_err(|e| e.to_string())?;
    Ok((
        CourseResult {
            speed_kmh,
            cone_distance_m: course.cone_distance,
            cone_offset_m: course.cone_offset,
            metrics: m,
            max_path_error_m: run.max_path_error(),
            max_steer_rate_dps: run.max_steer_rate().to_degrees(),
        },
        run,
    ))
}

/// The grid speeds x cone distances, in parallel; results in grid order (cone distance major).
pub fn evaluate_grid(
    params: &Params,
    cone_offset: f64,
    cone_distances: &[f64],
    speeds_kmh: &[f64],
    cfg: &SimConfig,
) -> Result<Vec<CourseResult>, String> {
    let jobs: Vec<(f64, f64)> = cone_distances.iter().flat_map(|&b| speeds_kmh.iter().map(move |&v| (b, v))).collect();
    jobs.par_iter().map(|&(b, v)| evaluate_course(params, &Course::new(cone_offset, b), v, cfg).map(|(r, _)| r)).collect()
}
