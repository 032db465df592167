//! Simulation work off the UI thread.
//!
//! Two workers, each with a one-slot mailbox that keeps only the newest request: while a slider
//! is dragged the UI posts a request every frame, and a worker that finishes a job picks up the
//! latest parameters and skips the ones in between, so results never queue up behind the user.
//! - replay worker: open-loop replays of the active car's visible runs (a few ms each);
//! - course worker: closed-loop double lane changes (metric-vs-speed curves, the comparison at
//!   the car's recorded speeds, and the course of the selected run), tens of ms each.
//!
//! Results carry the generation of their request; the UI shows "updating…" while the newest
//! generation is not back, and keeps drawing the previous results meanwhile.

use std::sync::mpsc::{channel, Receiver, Sender};
use std::sync::{Arc, Condvar, Mutex};
use std::time::Instant;

use rayon::prelude::*;

use crate::analysis::evaluate::{evaluate_course, evaluate_grid, CourseResult};
use crate::analysis::tune::{compare, CarRun, Comparison};
use crate::data::Recording;
use crate::metrics::{self, LoopSignals, Metrics};
use crate::model::{Model, Params};
use crate::sim::{self, Course, CourseRun, ReplayInput, ReplayRun, SimConfig};

use super::runs::RunId;

/// Wakes the UI when a result arrives (set to `Context::request_repaint` once a context exists).
pub type Waker = Arc<Mutex<Option<Box<dyn Fn() + Send>>>>;

type SpawnFn = dyn Fn(String, Box<dyn FnOnce() + Send>) -> std::io::Result<()> + Send + Sync;

/// Starts the window's named threads. The operating system can refuse a thread (limits, memory);
/// every caller turns that refusal into the job's error instead of waiting for a result that never
/// comes. Tests pass a spawner that refuses some names.
#[derive(Clone)]
pub struct Spawner(Arc<SpawnFn>);

impl Spawner {
    /// `std::thread::Builder` with the given name.
    pub fn os() -> Spawner {
        Spawner(Arc::new(|name, f| std::thread::Builder::new().name(name).spawn(f).map(drop)))
    }

    pub fn new(f: impl Fn(String, Box<dyn FnOnce() + Send>) -> std::io::Result<()> + Send + Sync + 'static) -> Spawner {
        Spawner(Arc::new(f))
    }

    /// Start `f` on a thread called `name`; Err is one sentence naming the job.
    pub fn spawn(&self, name: &str, what: &str, f: impl FnOnce() + Send + 'static) -> Result<(), String> {
        (self.0)(name.to_string(), Box::new(f)).map_err(|e| format!("cannot start {what}: the system refused a thread ({e})"))
    }
}

impl Default for Spawner {
    fn default() -> Self {
        Spawner::os()
    }
}

impl std::fmt::Debug for Spawner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Spawner")
    }
}

/// What a background job needs to start: the thread spawner and the UI's waker.
#[derive(Clone)]
pub struct Threads {
    pub spawner: Spawner,
    pub waker: Waker,
}

fn wake(w: &Waker) {
    if let Ok(g) = w.lock() {
        if let Some(f) = g.as_ref() {
            f();
        }
    }
}

/// A one-slot mailbox: `post` replaces whatever is waiting.
struct Slot<T> {
    value: Mutex<Option<T>>,
    ready: Condvar,
    /// Set when the window goes away: the worker finishes its job and ends.
    closed: std::sync::atomic::AtomicBool,
}

impl<T> Slot<T> {
    fn new() -> Arc<Self> {
        Arc::new(Slot { value: Mutex::new(None), ready: Condvar::new(), closed: false.into() })
    }

    fn close(&self) {
        self.closed.store(true, std::sync::atomic::Ordering::SeqCst);
        // Take the lock so a worker between its check and its wait cannot miss the wake-up.
        let _g = self.value.lock();
        self.ready.notify_all();
    }
    fn post(&self, v: T) {
        if let Ok(mut g) = self.value.lock() {
            *g = Some(v);
            self.ready.notify_one();
        }
    }
    fn has_waiting(&self) -> bool {
        self.value.lock().map(|g| g.is_some()).unwrap_or(false)
    }

    /// Blocks until a request is waiting; None when closed or the lock is poisoned (the worker
    /// then ends).
    fn take(&self) -> Option<T> {
        let mut g = self.value.lock().ok()?;
        loop {
            if self.closed.load(std::sync::atomic::Ordering::SeqCst) {
                return None;
            }
            if let Some(v) = g.take() {
                return Some(v);
            }
            g = self.ready.wait(g).ok()?;
        }
    }
}

/// One run to replay.
#[derive(Clone)]
pub struct ReplayJob {
    pub id: RunId,
    pub rec: Arc<Recording>,
    pub input: Arc<ReplayInput>,
}

pub struct ReplayRequest {
    pub gen: u64,
    pub params: Params,
    pub runs: Vec<ReplayJob>,
}

/// The model side of one recorded run.
#[derive(Clone, Debug)]
pub struct RunSim {
    pub replay: ReplayRun,
    pub metrics: Result<Metrics, String>,
    pub loops: Result<LoopSignals, String>,
    pub residual: FilteredResidual,
}

/// The residual recorded - simulated of a replay, 2 Hz filtered, with its largest misfits:
/// computed once here, not in every frame that draws it (the library's, which the report uses too).
pub use crate::plot::figures::FilteredResidual;

pub struct ReplayReply {
    pub gen: u64,
    pub runs: Vec<(RunId, Result<RunSim, String>)>,
    /// False for the early reply with the first run only (the selected one, which the views
    /// draw), so a drag redraws at the speed of one replay, not of all of them.
    pub complete: bool,
    pub elapsed_ms: f64,
}

pub struct CourseRequest {
    pub gen: u64,
    pub params: Params,
    /// The active car's runs usable for the comparison.
    pub car_runs: Vec<CarRun>,
    /// Cone distances and speeds of the simulated metric-vs-speed curves.
    pub cone_distances: Vec<f64>,
    pub speeds_kmh: Vec<f64>,
    /// (a, b, speed km/h) of the course view.
    pub course: Option<(f64, f64, f64)>,
}

pub struct CourseReply {
    pub gen: u64,
    pub curves: Result<Vec<CourseResult>, String>,
    pub comparison: Option<Result<Comparison, String>>,
    pub course: Option<Result<(CourseResult, CourseRun), String>>,
    pub elapsed_ms: f64,
}

pub enum Reply {
    Replay(ReplayReply),
    Course(Box<CourseReply>),
}

pub struct Jobs {
    replay: Arc<Slot<ReplayRequest>>,
    course: Arc<Slot<CourseRequest>>,
    pub replies: Receiver<Reply>,
    pub waker: Waker,
    spawner: Spawner,
    /// Answers requests itself when a worker could not start (the reason, per worker).
    tx: Sender<Reply>,
    replay_down: Option<String>,
    course_down: Option<String>,
}

impl Jobs {
    pub fn start(spawner: Spawner) -> Self {
        let (tx, rx) = channel();
        let tx_self = tx.clone();
        let waker: Waker = Arc::new(Mutex::new(None));
        let replay: Arc<Slot<ReplayRequest>> = Slot::new();
        let course = Slot::new();
        // The workers' parallel loops run in their own pool, one thread short of the machine, so
        // the UI thread always has a core while a drag keeps them busy.
        let threads = std::thread::available_parallelism().map_or(2, |n| n.get()).saturating_sub(1).max(1);
        let pool =
            rayon::ThreadPoolBuilder::new().num_threads(threads).thread_name(|i| format!("steertune-sim-{i}")).build().ok().map(Arc::new);
        let (p1, p2) = (pool.clone(), pool);
        let replay_down = {
            let (slot, tx, waker) = (replay.clone(), tx.clone(), waker.clone());
            spawner
                .spawn("steertune-replay", "the replay worker", move || {
                    while let Some(req) = slot.take() {
                        let t0 = Instant::now();
                        let (first, rest) = req.runs.split_at(req.runs.len().min(1));
                        let early = ReplayReply {
                            gen: req.gen,
                            runs: in_pool(&p1, || replay_all(&req.params, first)),
                            complete: rest.is_empty(),
                            elapsed_ms: t0.elapsed().as_secs_f64() * 1e3,
                        };
                        let complete = early.complete;
                        if tx.send(Reply::Replay(early)).is_err() {
                            return;
                        }
                        wake(&waker);
                        // A newer request makes the other runs' replays stale: skip them.
                        if complete || slot.has_waiting() {
                            continue;
                        }
                        let runs = in_pool(&p1, || replay_all(&req.params, rest));
                        if tx
                            .send(Reply::Replay(ReplayReply {
                                gen: req.gen,
                                runs,
                                complete: true,
                                elapsed_ms: t0.elapsed().as_secs_f64() * 1e3,
                            }))
                            .is_err()
                        {
                            return;
                        }
                        wake(&waker);
                    }
                })
                .err()
        };
        let course_down =
            spawn_worker(&spawner, "steertune-course", "the closed-loop worker", course.clone(), tx, waker.clone(), move |r| {
                Reply::Course(Box::new(in_pool(&p2, || run_course(r))))
            })
            .err();
        Jobs { replay, course, replies: rx, waker, spawner, tx: tx_self, replay_down, course_down }
    }

    /// Why a worker is not running (each reason once), for the status bar.
    pub fn down(&self) -> Vec<String> {
        self.replay_down.iter().chain(&self.course_down).cloned().collect()
    }

    /// What the guided flows' tasks start with.
    pub fn threads(&self) -> Threads {
        Threads { spawner: self.spawner.clone(), waker: self.waker.clone() }
    }

    /// Post a request; without a worker it is answered at once with the reason as every run's
    /// error, so the window never waits for it.
    pub fn post_replay(&self, r: ReplayRequest) {
        match &self.replay_down {
            None => self.replay.post(r),
            Some(e) => {
                let runs = r.runs.iter().map(|j| (j.id, Err(e.clone()))).collect();
                let _ = self.tx.send(Reply::Replay(ReplayReply { gen: r.gen, runs, complete: true, elapsed_ms: 0.0 }));
            }
        }
    }

    pub fn post_course(&self, r: CourseRequest) {
        match &self.course_down {
            None => self.course.post(r),
            Some(e) => {
                let reply = CourseReply {
                    gen: r.gen,
                    curves: Err(e.clone()),
                    comparison: (!r.car_runs.is_empty()).then(|| Err(e.clone())),
                    course: r.course.map(|_| Err(e.clone())),
                    elapsed_ms: 0.0,
                };
                let _ = self.tx.send(Reply::Course(Box::new(reply)));
            }
        }
    }
}

impl Drop for Jobs {
    fn drop(&mut self) {
        self.replay.close();
        self.course.close();
    }
}

fn spawn_worker<T: Send + 'static>(
    spawner: &Spawner,
    name: &str,
    what: &str,
    slot: Arc<Slot<T>>,
    tx: Sender<Reply>,
    waker: Waker,
    work: impl Fn(T) -> Reply + Send + 'static,
) -> Result<(), String> {
    spawner.spawn(name, what, move || {
        while let Some(req) = slot.take() {
            if tx.send(work(req)).is_err() {
                return; // the window is gone
            }
            wake(&waker);
        }
    })
}

fn in_pool<R: Send>(pool: &Option<Arc<rayon::ThreadPool>>, f: impl FnOnce() -> R + Send) -> R {
    match pool {
        Some(p) => p.install(f),
        None => f(),
    }
}

/// Run `f`, turning a panic (a library bug, never user data) into a sentence, so one bad
/// simulation cannot leave the window "updating…" forever.
pub fn guarded<R>(what: &str, f: impl FnOnce() -> Result<R, String>) -> Result<R, String> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).unwrap_or_else(|p| {
        let msg = p.downcast_ref::<String>().cloned().or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string())).unwrap_or_default();
        Err(format!("internal error in {what} ({msg}); please report it with the file and parameters used"))
    })
}

fn replay_all(params: &Params, jobs: &[ReplayJob]) -> Vec<(RunId, Result<RunSim, String>)> {
    let model = Model::new(params).map_err(|e| e.to_string());
    jobs.par_iter()
        .map(|job| {
            let out = guarded("the replay", || {
                let m = model.as_ref().map_err(Clone::clone)?;
                let replay = sim::replay(m, &job.input).map_err(|e| format!("{}: {e}", job.rec.source))?;
                let metrics = metrics::of_replay(&job.rec, &replay).map_err(|e| e.to_string());
                let loops = metrics::loops_of_replay(&job.rec, &replay).map_err(|e| e.to_string());
                let residual = FilteredResidual::of(&job.rec, &replay);
                Ok(RunSim { replay, metrics, loops, residual })
            });
            (job.id, out)
        })
        .collect()
}

fn run_course(r: CourseRequest) -> CourseReply {
    let t0 = Instant::now();
    let cfg = SimConfig::default();
    let curves = guarded("the metric curves", || evaluate_grid(&r.params, 3.0, &r.cone_distances, &r.speeds_kmh, &cfg));
    let comparison = (!r.car_runs.is_empty()).then(|| guarded("the comparison", || compare(&r.params, &r.car_runs, &cfg)));
    let course = r.course.map(|(a, b, v)| guarded("the course run", || evaluate_course(&r.params, &Course::new(a, b), v, &cfg)));
    CourseReply { gen: r.gen, curves, comparison, course, elapsed_ms: t0.elapsed().as_secs_f64() * 1e3 }
}

/// A one-off background job of a guided flow (sensitivity sweep, tuning step): its own thread and
/// a pool one thread short of the machine (like the workers above, so the UI keeps a core), a
/// done/total counter for the progress bar and a cancel flag the job checks.
pub struct Task<T> {
    rx: Receiver<Result<T, String>>,
    pub done: Arc<std::sync::atomic::AtomicUsize>,
    pub total: Arc<std::sync::atomic::AtomicUsize>,
    pub cancel: Arc<std::sync::atomic::AtomicBool>,
}

/// What a task's work sees: where to report progress and whether it was cancelled.
pub struct TaskCtx {
    pub done: Arc<std::sync::atomic::AtomicUsize>,
    pub total: Arc<std::sync::atomic::AtomicUsize>,
    pub cancel: Arc<std::sync::atomic::AtomicBool>,
    waker: Waker,
}

impl TaskCtx {
    /// Redraw the window (progress kept outside the counters changed).
    pub fn wake(&self) {
        wake(&self.waker);
    }

    pub fn progress(&self, done: usize, total: usize) {
        use std::sync::atomic::Ordering::Relaxed;
        self.total.store(total, Relaxed);
        // Workers finish out of order: keep the largest count seen.
        self.done.fetch_max(done, Relaxed);
        wake(&self.waker);
    }
}

impl<T: Send + 'static> Task<T> {
    /// Start `work` on its own thread. When no thread can be started the task is finished at
    /// once with that sentence as its error, so its view leaves the busy state and says why.
    pub fn spawn(name: &str, threads: Threads, work: impl FnOnce(&TaskCtx) -> Result<T, String> + Send + 'static) -> Self {
        let (tx, rx) = channel();
        let ctx = TaskCtx { done: Default::default(), total: Default::default(), cancel: Default::default(), waker: threads.waker };
        let task = Task { rx, done: ctx.done.clone(), total: ctx.total.clone(), cancel: ctx.cancel.clone() };
        let what = name.to_string();
        let on_error = tx.clone();
        let spawned = threads.spawner.spawn(&format!("steertune-{name}"), &format!("the {name}"), move || {
            let threads = std::thread::available_parallelism().map_or(2, |n| n.get()).saturating_sub(1).max(1);
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().ok().map(Arc::new);
            let out = in_pool(&pool, || guarded(&what, || work(&ctx)));
            let _ = tx.send(out);
            wake(&ctx.waker);
        });
        if let Err(e) = spawned {
            let _ = on_error.send(Err(e));
        }
        task
    }

    /// The result once the job has finished (an error sentence if its thread died).
    pub fn poll(&self) -> Option<Result<T, String>> {
        match self.rx.try_recv() {
            Ok(r) => Some(r),
            Err(std::sync::mpsc::TryRecvError::Empty) => None,
            Err(std::sync::mpsc::TryRecvError::Disconnected) => Some(Err("the background job ended without a result".into())),
        }
    }

    /// (done, total) so far.
    pub fn progress(&self) -> (usize, usize) {
        use std::sync::atomic::Ordering::Relaxed;
        (self.done.load(Relaxed), self.total.load(Relaxed))
    }

    pub fn request_cancel(&self) {
        self.cancel.store(true, std::sync::atomic::Ordering::Relaxed);
    }

    pub fn cancelling(&self) -> bool {
        self.cancel.load(std::sync::atomic::Ordering::Relaxed)
    }
}

/// Threads for the flows' unit tests, which apply actions to a state without a window.
#[cfg(test)]
pub mod test_threads {
    use super::{Spawner, Threads};

    /// Accepts every job and never runs it: the task stays running (its cancel flag can be read).
    pub fn idle() -> Threads {
        Threads { spawner: Spawner::new(|_, _job| Ok(())), waker: Default::default() }
    }

    /// Refuses every thread, as a system at its limit does.
    pub fn refusing() -> Threads {
        Threads { spawner: Spawner::new(|_, _job| Err(std::io::Error::other("test refusal"))), waker: Default::default() }
    }
}
