//! The paper's figures as [`Figure`]s, built from library results only, so the window, the report
//! and `steertune plot` draw the same data: time series with residuals (Fig. 8), hysteresis loops
//! (Fig. 3/9), metrics vs speed with fits, one car or several side by side (Fig. 4/11), the
//! assist map (Fig. 7, eq. 18) and the course (Fig. 1).

use crate::analysis::evaluate::CourseResult;
use crate::analysis::residual::MISFIT_MARKS;
use crate::analysis::tune::{speed_fits, CarRun, Comparison};
use crate::data::Recording;
use crate::metrics::{self, LoopSignals, Metrics};
use crate::model::steering::Steering;
use crate::model::{Params, G, P};
use crate::signal::robust::{poly_eval, LineFit};
use crate::sim::{Course, CourseRun, ReplayInput, ReplayRun};

use super::{colour, Axes, Corner, Figure, Marker, Quantity, Series};

/// Speeds of the model's closed-loop curves in metrics vs speed, km/h.
pub const CURVE_SPEEDS_KMH: [f64; 11] = [10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0, 45.0, 50.0, 55.0, 60.0];

/// The residual recorded − simulated of a replay, 2 Hz filtered as the RMS errors are, with the
/// indices of its largest misfits (at least 1 s apart).
#[derive(Clone, Debug, PartialEq)]
pub struct FilteredResidual {
    /// g.
    pub lat_acc_g: Vec<f64>,
    /// Nm; None without a torque channel.
    pub torque_nm: Option<Vec<f64>>,
    pub worst_lat_acc: Vec<usize>,
    pub worst_torque: Vec<usize>,
}

impl FilteredResidual {
    pub fn of(rec: &Recording, replay: &ReplayRun) -> Self {
        let t = &rec.time_s;
        let fs = 1.0 / crate::signal::median_step(t).unwrap_or(0.01);
        let filtered = |r: Vec<f64>| crate::signal::lowpass_zero_phase(&r, fs, metrics::METRIC_FILTER_HZ).unwrap_or(r);
        // Empty without an accelerometer: nothing was compared (MODEL.md §15.7).
        let lat_acc_g = filtered(rec.lat_acc_mps2.iter().flatten().zip(&replay.lat_acc).map(|(r, s)| (r - s) / G).collect());
        let torque_nm = rec.steer_torque_nm.as_ref().map(|td| filtered(td.iter().zip(&replay.torque).map(|(r, s)| r - s).collect()));
        let worst = |r: &[f64]| crate::analysis::residual::largest(t, r, MISFIT_MARKS, 1.0);
        FilteredResidual {
            worst_lat_acc: worst(&lat_acc_g),
            worst_torque: torque_nm.as_deref().map(worst).unwrap_or_default(),
            lat_acc_g,
            torque_nm,
        }
    }
}

/// What the time-series figure draws for one run.
pub struct RunTrace<'a> {
    pub rec: &'a Recording,
    /// The open-loop replay on the recording's time grid.
    pub replay: Option<&'a ReplayRun>,
    /// The smoothed angle the model was driven with.
    pub input: Option<&'a ReplayInput>,
    pub residual: Option<&'a FilteredResidual>,
}

impl RunTrace<'_> {
    /// The metric window in use, s (the whole run when the recording names none).
    pub fn window(&self) -> (f64, f64) {
        let t = &self.rec.time_s;
        self.rec.metric_window().unwrap_or((t.first().copied().unwrap_or(0.0), t.last().copied().unwrap_or(0.0)))
    }
}

fn time() -> Quantity {
    Quantity::new("time", "s")
}

fn pick(idx: &[usize], t: &[f64], y: &[f64]) -> (Vec<f64>, Vec<f64>) {
    idx.iter().filter(|&&i| i < y.len() && i < t.len()).map(|&i| (t[i], y[i])).unzip()
}

/// Fig. 8: lateral acceleration, driver torque, steering angle and speed, recorded against the
/// open-loop replay, then the residuals (raw, and 2 Hz filtered with the largest misfits).
pub fn time_series(r: &RunTrace) -> Figure {
    let rec = r.rec;
    let t = &rec.time_s;
    let (w0, w1) = r.window();
    let window = || Series::vlines(vec![w0, w1], colour::FIT);
    let mut fig = Figure::new("Fig. 8", format!("time series of {}: recorded against the open-loop replay", rec.source));
    fig.caption = "Recorded (blue) and simulated (orange: the recorded angle and speed drive the model); residuals recorded − simulated, raw (pale) and 2 Hz filtered, crosses at the largest misfits; vertical lines: metric window.".into();
    fig.shared_x = true;

    let ay_rec: Vec<f64> = rec.lat_acc_mps2.iter().flatten().map(|a| a / G).collect();
    let mut ay = Axes::new("lateral acceleration", time(), Quantity::new("ay", "g"));
    if rec.lat_acc_mps2.is_some() {
        ay.push(Series::line("recorded", t.clone(), ay_rec.clone(), colour::RECORDED));
    }
    if let Some(s) = r.replay {
        ay.push(Series::line("simulated", s.t.clone(), s.lat_acc.iter().map(|a| a / G).collect(), colour::SIMULATED));
    }
    if let Some(f) = r.residual.filter(|f| !f.worst_lat_acc.is_empty()) {
        let (x, y) = pick(&f.worst_lat_acc, t, &ay_rec);
        ay.push(Series::points("largest misfit", x, y, colour::ERROR, Marker::Cross, false).radius(7.0));
    }
    ay.push(window());
    fig.panels.push(ay);

    // The yaw rate, on which a fit is validated too, wherever the car logged it.
    if let Some(r_rec) = &rec.yaw_rate_radps {
        let mut yr = Axes::new("yaw rate", time(), Quantity::new("yaw rate", "deg/s"));
        yr.legend = None;
        yr.push(Series::line("recorded", t.clone(), r_rec.iter().map(|v| v.to_degrees()).collect(), colour::RECORDED));
        if let Some(s) = r.replay {
            yr.push(Series::line("simulated", s.t.clone(), s.yaw_rate.iter().map(|v| v.to_degrees()).collect(), colour::SIMULATED));
        }
        yr.push(window());
        fig.panels.push(yr);
    }

    let mut td = Axes::new("steering torque", time(), Quantity::new("Td", "Nm"));
    td.legend = None;
    match &rec.steer_torque_nm {
        Some(v) => {
            td.push(Series::line("recorded", t.clone(), v.clone(), colour::RECORDED));
            if let Some(f) = r.residual.filter(|f| !f.worst_torque.is_empty()) {
                let (x, y) = pick(&f.worst_torque, t, v);
                td.push(Series::points("largest misfit", x, y, colour::ERROR, Marker::Cross, false).radius(7.0));
            }
        }
        None => td.note = Some(format!("{}: model only", rec.torque_in_words().unwrap_or("no torque channel"))),
    }
    if let Some(s) = r.replay {
        td.push(Series::line("simulated", s.t.clone(), s.torque.clone(), colour::SIMULATED));
    }
    td.push(window());
    fig.panels.push(td);

    let mut ang = Axes::new("steering wheel angle", time(), Quantity::new("angle", "deg"));
    ang.push(Series::line("recorded", t.clone(), rec.steer_angle_rad.iter().map(|a| a.to_degrees()).collect(), colour::RECORDED));
    if let Some(i) = r.input {
        ang.push(Series::line(
            "model input (smoothed 5 Hz)",
            i.t.clone(),
            i.theta.iter().map(|a| a.to_degrees()).collect(),
            colour::SIMULATED,
        ));
    }
    ang.push(window());
    fig.panels.push(ang);

    let v: Vec<f64> = rec.speed_mps.iter().map(|v| v * 3.6).collect();
    let mut sp = Axes::new("speed", time(), Quantity::new("speed", "km/h"));
    sp.legend = None;
    // A 10 Hz GPS speed is noisy: at least ±5 km/h so the noise does not fill the plot.
    let mean = v.iter().sum::<f64>() / v.len().max(1) as f64;
    sp.include_y = vec![mean - 5.0, mean + 5.0];
    sp.push(Series::line("recorded", t.clone(), v, colour::RECORDED));
    if let Some(i) = r.input {
        sp.push(Series::line("model input", i.t.clone(), i.vx.iter().map(|v| v * 3.6).collect(), colour::SIMULATED));
    }
    sp.push(window());
    fig.panels.push(sp);

    if let Some(s) = r.replay {
        if rec.lat_acc_mps2.is_some() {
            let raw_ay: Vec<f64> = ay_rec.iter().zip(&s.lat_acc).map(|(a, b)| a - b / G).collect();
            fig.panels.push(residual_axes(
                "ay residual",
                "g",
                t,
                raw_ay,
                r.residual.map(|f| (&f.lat_acc_g, &f.worst_lat_acc[..])),
                (w0, w1),
            ));
        } else {
            let mut a = Axes::new("ay residual", time(), Quantity::new("ay residual", "g"));
            a.note = Some("no lateral acceleration channel: the model's is simulated, not compared".into());
            fig.panels.push(a);
        }
        match &rec.steer_torque_nm {
            Some(v) => {
                let raw: Vec<f64> = v.iter().zip(&s.torque).map(|(a, b)| a - b).collect();
                let filt = r.residual.and_then(|f| f.torque_nm.as_ref().map(|y| (y, &f.worst_torque[..])));
                fig.panels.push(residual_axes("Td residual", "Nm", t, raw, filt, (w0, w1)));
            }
            None => {
                let mut a = Axes::new("Td residual", time(), Quantity::new("Td residual", "Nm"));
                a.note = Some(format!("{}: no torque residual", rec.torque_in_words().unwrap_or("no torque channel")));
                fig.panels.push(a);
            }
        }
    }
    fig
}

fn residual_axes(title: &str, unit: &str, t: &[f64], raw: Vec<f64>, filt: Option<(&Vec<f64>, &[usize])>, (w0, w1): (f64, f64)) -> Axes {
    let mut a = Axes::new(title, time(), Quantity::new(title, unit));
    a.include_y = vec![0.0];
    a.push(Series::line(format!("{title} ({unit})"), t.to_vec(), raw, colour::faded(colour::RESIDUAL, 0.55)).width(1.0));
    if let Some((f, worst)) = filt {
        a.push(Series::line("filtered 2 Hz", t.to_vec(), f.clone(), colour::RESIDUAL).width(2.0));
        let (x, y) = pick(worst, t, f);
        if !x.is_empty() {
            a.push(Series::points("largest misfit", x, y, colour::ERROR, Marker::Cross, false).radius(7.0));
        }
    }
    a.push(Series::vlines(vec![w0, w1], colour::FIT));
    a
}

/// Fig. 3/9: steering angle and driver torque against lateral acceleration over the metric window
/// (2 Hz filtered, as the metrics see them), car and model, with the robust-fit lines whose
/// slopes are the steering sensitivity and the torque gradient (named in the legend).
/// `torque_words`: why the recording has no driver torque in Nm (`Recording::torque_in_words`).
pub fn loops(source: &str, recorded: Option<&LoopSignals>, simulated: Option<&LoopSignals>, torque_words: Option<&str>) -> Figure {
    let mut fig = Figure::new("Fig. 3/9", format!("hysteresis loops of {source}"));
    fig.caption = "Signals 2 Hz zero-phase filtered and cut to the metric window; dashed: the robust fits whose slopes are the steering sensitivity (left) and the torque gradient (right).".into();
    fig.columns = 2;
    let ay = || Quantity::new("ay", "g");
    let mut ang = Axes::new("steering wheel angle vs lateral acceleration", ay(), Quantity::new("angle", "deg"));
    let mut tq = Axes::new("steering torque vs lateral acceleration", ay(), Quantity::new("torque", "Nm"));
    ang.legend = Some(Corner::LeftTop);
    tq.legend = Some(Corner::LeftTop);
    for (name, l, c) in [("recorded", recorded, colour::RECORDED), ("simulated", simulated, colour::SIMULATED)] {
        let Some(l) = l else { continue };
        ang.push(Series::line(name, l.ay_g.clone(), l.theta_deg.clone(), c));
        let f = &l.sensitivity_fit;
        if f.slope.abs() > 1e-12 {
            // The fit is ay = a + s theta: drawn in the loop's axes (ay across, angle up).
            let (lo, hi) = range(&l.ay_g);
            let s = 100.0 * f.slope;
            ang.push(
                Series::line(
                    format!("{name} fit: {s:.3} g/100°"),
                    vec![lo, hi],
                    vec![(lo - f.intercept) / f.slope, (hi - f.intercept) / f.slope],
                    c,
                )
                .dashed()
                .width(2.0),
            );
        }
        if let (Some(td), Some(fit)) = (&l.torque_nm, &l.torque_fit) {
            tq.push(Series::line(name, l.ay_g.clone(), td.clone(), c));
            let (x, y) = fit_line(fit, &l.ay_g);
            tq.push(Series::line(format!("{name} fit: {:.2} Nm/g", fit.slope), x, y, c).dashed().width(2.0));
        }
    }
    if let (Some(r), Some(s)) = (recorded, simulated) {
        misfits(&mut ang, (&r.ay_g, Some(&r.theta_deg)), (&s.ay_g, Some(&s.theta_deg)));
        misfits(&mut tq, (&r.ay_g, r.torque_nm.as_deref()), (&s.ay_g, s.torque_nm.as_deref()));
    }
    if recorded.is_some_and(|l| l.torque_nm.is_none()) {
        // A torque in Nm left out of the window is a system's (who steers, MODEL.md §15.8).
        tq.note = Some(format!("{}: the model's loop only", torque_words.unwrap_or("no driver torque in this run's window")));
    }
    fig.panels.push(ang);
    fig.panels.push(tq);
    fig
}

/// Mark where the car's loop and the model's differ most at the same instant (the distance in
/// units of each loop's own span, so ay and the other axis weigh alike): crosses on the car's
/// loop joined to the model's point by a red segment. Needs both loops on the same samples (a
/// replay of the run always is).
fn misfits(a: &mut Axes, rec: (&[f64], Option<&[f64]>), sim: (&[f64], Option<&[f64]>)) {
    let ((rx, Some(ry)), (sx, Some(sy))) = (rec, sim) else { return };
    let n = rx.len();
    if n == 0 || sx.len() != n || ry.len() != n || sy.len() != n {
        return;
    }
    let span = |v: &[f64]| {
        let (lo, hi) = range(v);
        (hi - lo).max(1e-9)
    };
    let (kx, ky) = (span(rx), span(ry));
    let d: Vec<f64> = (0..n).map(|i| ((rx[i] - sx[i]) / kx).hypot((ry[i] - sy[i]) / ky)).collect();
    // Samples are one per time step: a gap of 50 keeps the marks on different parts of the loop.
    let idx: Vec<f64> = (0..n).map(|i| i as f64).collect();
    let worst = crate::analysis::residual::largest(&idx, &d, MISFIT_MARKS, 50.0);
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for &i in &worst {
        x.extend([rx[i], sx[i], f64::NAN]);
        y.extend([ry[i], sy[i], f64::NAN]);
    }
    a.push(Series { legend: false, ..Series::line("misfit", x, y, colour::ERROR) });
    let (x, y): (Vec<f64>, Vec<f64>) = worst.iter().map(|&i| (rx[i], ry[i])).unzip();
    a.push(Series::points("largest misfit", x, y, colour::ERROR, Marker::Cross, false).radius(7.0));
}

fn fit_line(f: &LineFit, x: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let (lo, hi) = range(x);
    (vec![lo, hi], vec![f.intercept + f.slope * lo, f.intercept + f.slope * hi])
}

fn range(x: &[f64]) -> (f64, f64) {
    x.iter().filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| (lo.min(v), hi.max(v)))
}

pub use crate::metrics::Metric;

/// The fit over speed of `metric` at cone distance `b` (m, rounded), coefficients in km/h.
pub fn metric_fit(metric: Metric, fits: &crate::analysis::tune::SpeedFits, b: u32) -> Option<Vec<f64>> {
    fits.of(metric)?.get(&b).cloned().flatten()
}

/// One car's runs in a metrics-vs-speed figure.
#[derive(Clone, Debug)]
pub struct CarMetrics {
    pub car: String,
    /// Runs with their metrics (slow ones drawn, not fitted: `CarRun`s only from fit-worthy runs).
    pub points: Vec<(f64, Metrics)>,
    /// The runs the fits over speed use.
    pub runs: Vec<CarRun>,
}

fn same_b(a: f64, b: f64) -> bool {
    (a - b).abs() < 0.5
}

/// Fit curve of `runs` at cone distance `b` over their speed range (41 points).
fn fit_curve(metric: Metric, runs: &[CarRun], b: f64) -> Option<(Vec<f64>, Vec<f64>)> {
    let at_b: Vec<CarRun> = runs.iter().filter(|r| same_b(r.cone_distance_m, b)).cloned().collect();
    let k = metric_fit(metric, &speed_fits(&at_b), b.round() as u32)?;
    let (lo, hi) = range(&at_b.iter().map(|r| r.metrics.mean_speed_kmh).collect::<Vec<_>>());
    (lo < hi).then(|| (0..=40).map(|i| lo + (hi - lo) * i as f64 / 40.0).map(|v| (v, poly_eval(&k, v))).unzip())
}

/// Cone distances present, in order.
fn cone_distances(cars: &[CarMetrics], curves: &[CourseResult]) -> Vec<f64> {
    let mut bs: Vec<f64> = cars
        .iter()
        .flat_map(|c| c.points.iter().map(|p| p.0))
        .filter(|b| b.is_finite())
        .chain(curves.iter().map(|c| c.cone_distance_m))
        .collect();
    bs.sort_by(f64::total_cmp);
    bs.dedup_by(|a, b| same_b(*a, *b));
    bs
}

/// Fig. 4/11: the three metrics against mean speed. One car: colours per cone distance, recorded
/// markers (filled b = 35 m, hollow otherwise), dashed fits of the recorded runs, the model's
/// closed-loop curves (solid) and the model at the car's own speeds (crosses). Several cars: one
/// colour per car, fits solid at b = 35 m and dashed otherwise, markers as for one car, the
/// model's curves grey.
pub fn metrics_vs_speed(cars: &[CarMetrics], curves: &[CourseResult], comparison: Option<&Comparison>) -> Vec<Axes> {
    let bs = cone_distances(cars, curves);
    let several = cars.len() > 1;
    Metric::PAPER
        .iter()
        .map(|&metric| {
            let mut a = Axes::new(metric.title(), Quantity::new("mean speed", "km/h"), Quantity::new(metric.title(), metric.unit()));
            a.include_y = vec![0.0];
            a.legend = if metric == Metric::Sensitivity { Some(Corner::LeftTop) } else { None };
            for (ci, car) in cars.iter().enumerate() {
                // Several cars: one legend entry per car (an empty key series), not one per series.
                if several {
                    a.push(Series::line(car.car.clone(), Vec::new(), Vec::new(), colour::car(ci)).width(2.0));
                }
                for &b in &bs {
                    let c = if several { colour::car(ci) } else { colour::cone(b) };
                    let who = if several { format!("{}, b = {b} m", car.car) } else { format!("b = {b} m") };
                    let (x, y): (Vec<f64>, Vec<f64>) =
                        car.points.iter().filter(|p| same_b(p.0, b)).filter_map(|(_, m)| Some((m.mean_speed_kmh, metric.of(m)?))).unzip();
                    if !x.is_empty() {
                        let s = Series::points(format!("recorded, {who}"), x, y, c, Marker::Circle, same_b(b, 35.0));
                        a.push(Series { legend: !several, ..s });
                    }
                    if let Some((x, y)) = fit_curve(metric, &car.runs, b) {
                        let s = Series::line(format!("fit of recorded, {who}"), x, y, c);
                        let s = if several && same_b(b, 35.0) { s.width(2.0) } else { s.dashed() };
                        a.push(Series { legend: !several, ..s });
                    }
                }
            }
            for &b in &bs {
                let (x, y): (Vec<f64>, Vec<f64>) = curves
                    .iter()
                    .filter(|r| same_b(r.cone_distance_m, b))
                    .filter_map(|r| Some((r.speed_kmh, metric.of(&r.metrics)?)))
                    .unzip();
                if x.len() > 1 {
                    let c = if several { colour::FIT } else { colour::cone(b) };
                    let s = Series::line(format!("model, b = {b} m"), x, y, c).width(2.0);
                    a.push(if several && !same_b(b, 35.0) { s.dashed() } else { s });
                }
            }
            if let Some(cmp) = comparison.filter(|_| !several) {
                let (x, y): (Vec<f64>, Vec<f64>) =
                    cmp.runs.iter().filter_map(|r| Some((r.run.metrics.mean_speed_kmh, metric.of(&r.simulated.metrics)?))).unzip();
                a.push(Series::points("model at recorded speeds", x, y, colour::SIMULATED, Marker::Cross, false).radius(5.0));
            }
            a
        })
        .collect()
}

/// [`metrics_vs_speed`] as a figure.
pub fn metrics_vs_speed_figure(cars: &[CarMetrics], curves: &[CourseResult], comparison: Option<&Comparison>) -> Figure {
    let names: Vec<&str> = cars.iter().map(|c| c.car.as_str()).collect();
    let mut fig = Figure::new("Fig. 4/11", format!("metrics vs speed: {}", names.join(", ")));
    fig.caption = if cars.len() > 1 {
        "One colour per car: markers its runs (filled b = 35 m, hollow b = 55 m), lines its robust fits over speed (solid b = 35 m, dashed b = 55 m); grey: the model."
    } else {
        "Markers: recorded runs (filled b = 35 m, hollow b = 55 m); dashed: robust fits of the recorded runs; solid: the model's closed-loop curves; crosses: the model at the car's own speeds (what the RMS errors compare)."
    }
    .into();
    fig.shared_x = true;
    fig.panels = metrics_vs_speed(cars, curves, comparison);
    fig
}

/// Fig. 7, eq. 18: assist torque against torsion-bar torque for `current`, beside `base` (dashed)
/// when it differs; one curve per speed when the assist depends on speed.
pub fn assist_map(current: &Params, base: Option<(&str, &Params)>) -> Figure {
    const SPEEDS_KMH: [f64; 2] = [25.0, 50.0];
    let curve = |p: &Params, vx: f64, ts_max: f64| -> (Vec<f64>, Vec<f64>) {
        let s = Steering::new(p);
        (0..=400).map(|i| -ts_max + 2.0 * ts_max * i as f64 / 400.0).map(|ts| (ts, s.assist(ts, vx))).unzip()
    };
    let bp = base.map(|b| b.1);
    let speed_dependent = current[P::AssistSpeedFactor] != 0.0 || bp.is_some_and(|b| b[P::AssistSpeedFactor] != 0.0);
    let ts_max = 1.25 * current[P::AssistTMax].max(bp.map_or(0.0, |b| b[P::AssistTMax]));
    let mut fig = Figure::new("Fig. 7", "power-assist map");
    fig.caption = format!(
        "Assist torque of eq. 18: zero below Tmin = {} Nm, saturating at Tmax = {} Nm (vertical lines), gain {}.",
        current[P::AssistTMin],
        current[P::AssistTMax],
        current[P::AssistGain]
    );
    let mut a = Axes::new("assist torque", Quantity::new("torsion-bar torque Ts", "Nm"), Quantity::new("assist torque", "Nm"));
    a.legend = Some(Corner::LeftTop);
    let speeds: Vec<f64> = if speed_dependent { SPEEDS_KMH.to_vec() } else { vec![0.0] };
    for v in speeds {
        let tag = if speed_dependent { format!(" at {v} km/h") } else { String::new() };
        let (x, y) = curve(current, v / 3.6, ts_max);
        a.push(Series::line(format!("current{tag}"), x, y, colour::SIMULATED).width(2.0));
        if let Some((name, b)) = base.filter(|b| b.1 != current) {
            let (x, y) = curve(b, v / 3.6, ts_max);
            a.push(Series::line(format!("{name}{tag}"), x, y, colour::FIT).dashed());
        }
    }
    let (t0, t1) = (current[P::AssistTMin], current[P::AssistTMax]);
    a.push(Series::vlines(vec![-t1, -t0, t0, t1], colour::FIT));
    fig.panels.push(a);
    fig
}

/// Fig. 1: cones, the desired path and the model's closed-loop path, with the metric window.
pub fn course(course: &Course, run: Option<(&CourseResult, &CourseRun)>) -> Figure {
    let mut fig = Figure::new("Fig. 1", format!("double lane change, a = {} m, b = {} m", course.cone_offset, course.cone_distance));
    fig.caption = match run {
        Some((r, _)) => format!(
            "Closed loop at {:.1} km/h with the preview driver: max path error {:.2} m, max steering rate {:.0} deg/s; vertical lines: metric window.",
            r.speed_kmh, r.max_path_error_m, r.max_steer_rate_dps
        ),
        None => "Desired path and cones; vertical lines: metric window.".into(),
    };
    let mut a = Axes::new("course", Quantity::new("X", "m"), Quantity::new("Y", "m"));
    a.include_y = vec![1.5, -2.0 * course.cone_offset - 1.5];
    let end = course.end_x();
    let (dx, dy): (Vec<f64>, Vec<f64>) = (0..=400).map(|i| end * i as f64 / 400.0).map(|x| (x, course.desired_y(x))).unzip();
    let cones = course.cones();
    a.push(Series::points("cones", cones.to_vec(), vec![course.cone_y(); 3], colour::WARN, Marker::Triangle, true).radius(7.0));
    a.push(Series::line("desired path", dx, dy, colour::FIT).dashed());
    if let Some((_, run)) = run {
        a.push(Series::line("simulated path (closed loop)", run.x.clone(), run.y.clone(), colour::SIMULATED).width(2.0));
    }
    let (w0, w1) = course.metric_window();
    a.push(Series::vlines(vec![w0, w1], colour::FIT));
    fig.panels.push(a);
    fig
}
