//! One closed-loop double lane change, reduced to what tables and plots need: the steering metrics
//! and the driver-model checks of MODEL.md §7.

use rayon::prelude::*;
use serde::Serialize;

use crate::metrics::{self, Metrics};
use crate::model::Params;
use crate::sim::{simulate_course, simulate_course_pair, Course, CourseRun, SimConfig};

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
    reduce(course, speed_kmh, run)
}

/// Two runs as [`evaluate_course`] gives each, simulated side by side on one thread
/// (`sim::simulate_course_pair`): what a sweep or a study does with its runs, two per task.
pub fn evaluate_pair(runs: [(&Params, &Course, f64); 2], cfg: &SimConfig) -> [Result<CourseResult, String>; 2] {
    let [(pa, ca, va), (pb, cb, vb)] = runs;
    let [a, b] = simulate_course_pair([(pa, ca, va / 3.6), (pb, cb, vb / 3.6)], cfg);
    let one = |r: Result<CourseRun, crate::sim::SimError>, c: &Course, v: f64| {
        r.map_err(|e| e.to_string()).and_then(|run| reduce(c, v, run)).map(|(r, _)| r)
    };
    [one(a, ca, va), one(b, cb, vb)]
}

/// `f` over `jobs` on the rayon pool, two jobs per call (one when the count is odd), pairing jobs
/// of equal `key`: two runs of one course and speed last equally long, so [`evaluate_pair`]'s
/// steps overlap from start to end. `f` returns one result per job it was given, in that order;
/// the results come back in the order of `jobs`.
pub fn pairwise<J: Sync, R: Send, K: PartialOrd>(jobs: &[J], key: impl Fn(&J) -> K, f: impl Fn(&[&J]) -> Vec<R> + Sync) -> Vec<R> {
    let mut order: Vec<usize> = (0..jobs.len()).collect();
    order.sort_by(|&a, &b| key(&jobs[a]).partial_cmp(&key(&jobs[b])).unwrap_or(std::cmp::Ordering::Equal));
    let done: Vec<(usize, R)> = order
        .par_chunks(2)
        .flat_map_iter(|ix| {
            let js: Vec<&J> = ix.iter().map(|&i| &jobs[i]).collect();
            let rs = f(&js);
            assert_eq!(rs.len(), ix.len(), "one result per job");
            ix.iter().copied().zip(rs).collect::<Vec<_>>()
        })
        .collect();
    let mut out: Vec<Option<R>> = (0..jobs.len()).map(|_| None).collect();
    for (i, r) in done {
        out[i] = Some(r);
    }
    out.into_iter().map(|r| r.expect("every job ran")).collect()
}

/// [`evaluate_pair`] for one or two runs.
pub fn evaluate_some(runs: &[(Params, Course, f64)], cfg: &SimConfig) -> Vec<Result<CourseResult, String>> {
    match runs {
        [a, b] => evaluate_pair([(&a.0, &a.1, a.2), (&b.0, &b.1, b.2)], cfg).to_vec(),
        _ => runs.iter().map(|(p, c, v)| evaluate_course(p, c, *v, cfg).map(|(r, _)| r)).collect(),
    }
}

fn reduce(course: &Course, speed_kmh: f64, run: CourseRun) -> Result<(CourseResult, CourseRun), String> {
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
    // Paired by speed: the two cone distances of one speed run side by side.
    pairwise(
        &jobs,
        |&(_, v)| v,
        |pair| {
            let runs: Vec<(Params, Course, f64)> = pair.iter().map(|&&(b, v)| (*params, Course::new(cone_offset, b), v)).collect();
            evaluate_some(&runs, cfg)
        },
    )
    .into_iter()
    .collect()
}

#[cfg(test)]
mod tests {
    use super::pairwise;

    /// Results in job order whatever the pairing, each job once, pairs of equal keys where possible.
    #[test]
    fn pairwise_keeps_the_job_order() {
        let jobs: Vec<(u32, u32)> = (0..7).map(|i| (i, (6 - i) / 2)).collect();
        let pairs = std::sync::Mutex::new(Vec::new());
        let out = pairwise(
            &jobs,
            |&(_, k)| k,
            |js| {
                pairs.lock().unwrap().push(js.iter().map(|j| j.1).collect::<Vec<_>>());
                js.iter().map(|j| j.0 * 10).collect()
            },
        );
        assert_eq!(out, (0..7).map(|i| i * 10).collect::<Vec<_>>());
        let pairs = pairs.into_inner().unwrap();
        assert_eq!(pairs.iter().map(Vec::len).sum::<usize>(), 7);
        // Keys 3,2,2,1,1,0,0 sorted: (0,0) (1,1) (2,2) (3): three pairs of equal keys.
        assert_eq!(pairs.iter().filter(|p| p.len() == 2 && p[0] == p[1]).count(), 3);
    }
}
