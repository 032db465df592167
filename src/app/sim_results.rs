//! The model side of what the views draw: the newest replay and closed-loop results with their
//! request generations, and the requests posted to the workers (`jobs.rs`) when the parameters or
//! the runs in play change.

use std::collections::hash_map::DefaultHasher;
use std::collections::HashMap;
use std::hash::{Hash, Hasher};

use crate::analysis::evaluate::CourseResult;
use crate::analysis::tune::{CarRun, Comparison};
use crate::plot::figures::CURVE_SPEEDS_KMH;
use crate::sim::CourseRun;

use crate::model::Params;

use super::jobs::{CourseReply, CourseRequest, Jobs, ReplayJob, ReplayReply, ReplayRequest, RunSim};
use super::runs::{RunId, RunSet};

/// Latest simulation results and their generations.
#[derive(Default)]
pub struct SimResults {
    pub replay_posted: u64,
    pub replay_done: u64,
    pub runs: HashMap<RunId, Result<RunSim, String>>,
    pub replay_ms: f64,
    pub course_posted: u64,
    pub course_done: u64,
    pub curves: Option<Result<Vec<CourseResult>, String>>,
    pub comparison: Option<Result<Comparison, String>>,
    pub course: Option<Result<(CourseResult, CourseRun), String>>,
    pub course_ms: f64,
    /// The parameters cannot be simulated (sentence naming the parameter).
    pub invalid: Option<String>,
    /// Hashes of what the last requests depended on (a new request only when they change).
    replay_key: Option<u64>,
    course_key: Option<u64>,
}

impl SimResults {
    pub fn replay_updating(&self) -> bool {
        self.replay_done < self.replay_posted
    }
    pub fn course_updating(&self) -> bool {
        self.course_done < self.course_posted
    }

    /// Take a replay reply unless a newer one is already in.
    pub(super) fn take_replay(&mut self, r: ReplayReply) {
        if r.gen < self.replay_done {
            return;
        }
        // An early reply (selected run only) is done for what the views draw; the rest follows
        // unless a newer request superseded it.
        if r.complete || r.gen == self.replay_posted {
            self.replay_done = r.gen;
        }
        self.replay_ms = r.elapsed_ms;
        for (id, res) in r.runs {
            self.runs.insert(id, res);
        }
    }

    pub(super) fn take_course(&mut self, r: CourseReply) {
        if r.gen < self.course_done {
            return;
        }
        self.course_done = r.gen;
        self.course_ms = r.elapsed_ms;
        self.curves = Some(r.curves);
        self.comparison = r.comparison;
        self.course = r.course;
    }
}

impl SimResults {
    /// Post simulation requests when what they depend on changed (a hash over parameters and
    /// the runs in play, compared frame to frame). `car` is the active car; closed-loop runs only
    /// when `course_runs` (the views that draw them: they cost tens of ms each).
    pub(super) fn submit(
        &mut self,
        params: &Params,
        runs: &RunSet,
        selected: Option<RunId>,
        car: Option<&str>,
        course_runs: bool,
        workers: &Jobs,
    ) {
        if let Err(e) = params.validate() {
            self.invalid = Some(e.to_string());
            return;
        }
        self.invalid = None;
        let mut jobs: Vec<ReplayJob> = Vec::new();
        let mut h = DefaultHasher::new();
        params.values.iter().for_each(|v| v.to_bits().hash(&mut h));
        for r in &runs.runs {
            let in_play = (!r.hidden && Some(r.car().as_str()) == car) || Some(r.id) == selected;
            if let (true, Ok(input)) = (in_play, &r.input) {
                (r.id, r.trim.map(|(a, b)| (a.to_bits(), b.to_bits()))).hash(&mut h);
                jobs.push(ReplayJob { id: r.id, rec: r.rec.clone(), input: input.clone() });
            }
        }
        // The selected run first: the worker replies with it alone before the others.
        if let Some(i) = jobs.iter().position(|j| Some(j.id) == selected) {
            jobs.swap(0, i);
        }
        selected.hash(&mut h);
        let key = h.finish();
        if self.replay_key != Some(key) {
            self.replay_key = Some(key);
            self.replay_posted += 1;
            workers.post_replay(ReplayRequest { gen: self.replay_posted, params: *params, runs: jobs });
        }
        if !course_runs {
            return;
        }
        let car_runs: Vec<CarRun> = match car {
            Some(c) => runs.visible_of(c).filter_map(|r| r.car_run.clone()).collect(),
            None => Vec::new(),
        };
        let mut bs: Vec<f64> = car_runs.iter().map(|r| r.cone_distance_m).collect();
        bs.sort_by(f64::total_cmp);
        bs.dedup_by(|a, b| (*a - *b).abs() < 0.5);
        if bs.is_empty() {
            bs = vec![35.0, 55.0];
        }
        let course = match selected.and_then(|id| runs.get(id)) {
            Some(r) => Some((
                r.rec.cone_offset_m().unwrap_or(3.0),
                r.cone_distance().unwrap_or(35.0),
                r.metrics.as_ref().map(|m| m.mean_speed_kmh).unwrap_or(50.0).max(5.0),
            )),
            None => Some((3.0, 35.0, 50.0)),
        };
        let mut h = DefaultHasher::new();
        key.hash(&mut h);
        for r in &car_runs {
            (r.source.as_str(), r.metrics.mean_speed_kmh.to_bits(), r.metrics.steering_sensitivity_g_per_100deg.to_bits()).hash(&mut h);
        }
        course.map(|(a, b, v)| (a.to_bits(), b.to_bits(), v.to_bits())).hash(&mut h);
        let ckey = h.finish();
        if self.course_key != Some(ckey) {
            self.course_key = Some(ckey);
            self.course_posted += 1;
            workers.post_course(CourseRequest {
                gen: self.course_posted,
                params: *params,
                car_runs,
                cone_distances: bs,
                speeds_kmh: CURVE_SPEEDS_KMH.to_vec(),
                course,
            });
        }
    }
}
