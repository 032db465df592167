//! The analysis views' charts as [`Figure`]s, so the window draws and exports them like the
//! paper's figures ([`super::figures`]): the residual by manoeuvre phase and speed (bars, base
//! model against the model with an added effect), the fit's RMS per iteration with the
//! measurement floor, a global sensitivity study's indices per parameter with their bootstrap
//! intervals, and a drive's signals with its manoeuvres.

use crate::analysis::events::EventKind;
use crate::analysis::fit::{Iteration, Rms};
use crate::analysis::gsa::study::Indices;
use crate::analysis::residual::{GroupSummary, ResidualReport};
use crate::analysis::segments::DriveAnalysis;
use crate::data::Recording;
use crate::model::G;

use super::{colour, Axes, Corner, Figure, Quantity, Series};

/// First-order (Sobol) and mu* (Morris) bars.
pub const FIRST_ORDER: super::Rgb = [60, 110, 220];
/// Total-index bars.
pub const TOTAL: super::Rgb = [230, 140, 40];

/// The manoeuvre kinds in the order the drive overview lists them, each with its colour.
pub const MANOEUVRES: [(EventKind, super::Rgb); 5] = [
    (EventKind::DoubleLaneChange, [60, 180, 120]),
    (EventKind::LaneChange, [70, 140, 230]),
    (EventKind::Weave, [180, 120, 220]),
    (EventKind::SteadyTurn, [230, 170, 40]),
    (EventKind::Correction, [150, 150, 150]),
];

/// Span opacity of a manoeuvre valid for the metrics, and of one that is not.
const VALID_OPACITY: f64 = 0.35;
const INVALID_OPACITY: f64 = 0.10;

pub fn manoeuvre_colour(k: EventKind) -> super::Rgb {
    MANOEUVRES.iter().find(|(e, _)| *e == k).map_or(colour::FIT, |(_, c)| *c)
}

/// A drive over time in three panels (speed in km/h, steering angle in degrees, lateral
/// acceleration in g, or the yaw rate when the log has no accelerometer), each manoeuvre of `an`
/// shaded in its kind's colour (faint when it is not valid for the metrics). Panels share x.
pub fn drive_overview(rec: &Recording, an: &DriveAnalysis) -> Figure {
    let mut fig = Figure::new("", "Drive overview");
    fig.shared_x = true;
    let time = || Quantity::new("time", "s");
    // Short axis names as in the time series (the titles say what they are).
    let third: (&str, Quantity, Option<Vec<f64>>, Option<&str>) = match (&rec.lat_acc_mps2, &rec.yaw_rate_radps) {
        (Some(a), _) => ("lateral acceleration", Quantity::new("ay", "g"), Some(a.iter().map(|a| a / G).collect()), None),
        // A log without an accelerometer shows its gyro instead (MODEL.md §15.7).
        (None, Some(r)) => (
            "yaw rate",
            Quantity::new("yaw rate", "deg/s"),
            Some(r.iter().map(|r| r.to_degrees()).collect()),
            Some("no lateral acceleration channel"),
        ),
        (None, None) => ("lateral acceleration", Quantity::new("ay", "g"), None, Some("no lateral acceleration or yaw-rate channel")),
    };
    let panels = [
        ("speed", Quantity::new("speed", "km/h"), Some(rec.speed_mps.iter().map(|v| v * 3.6).collect()), None),
        ("steering angle", Quantity::new("angle", "deg"), Some(rec.steer_angle_rad.iter().map(|a| a.to_degrees()).collect()), None),
        third,
    ];
    for (what, q, y, note) in panels {
        let mut a = Axes::new(format!("{what} over the drive"), time(), q.clone());
        a.note = note.map(str::to_string);
        // The kinds' key on the first panel.
        a.legend = fig.panels.is_empty().then_some(Corner::RightTop);
        for (kind, c) in MANOEUVRES {
            for valid in [true, false] {
                let (starts, ends): (Vec<f64>, Vec<f64>) = an
                    .runs
                    .iter()
                    .filter(|r| r.event.kind == kind && r.usable() == valid)
                    .map(|r| (r.event.start_s, r.event.end_s))
                    .unzip();
                if !starts.is_empty() {
                    let (name, opacity) = if valid { (kind.name(), VALID_OPACITY) } else { ("", INVALID_OPACITY) };
                    a.push(Series::spans(name, starts, ends, c, opacity));
                }
            }
        }
        if let Some(y) = y {
            a.push(Series::line(q.name.clone(), rec.time_s.clone(), y, colour::RECORDED));
        }
        fig.panels.push(a);
    }
    fig
}

/// Short name of a residual group on a category axis.
fn short_group(g: &str) -> String {
    g.replace("peak lateral acceleration", "peak ay").replace("steering ", "")
}

/// RMS of the residual by phase and by speed: one panel for ay (g), one for Td (Nm), each with
/// the base model's bars and, once an effect is added, the bars with it. Phases stand at 0, 1, …,
/// speeds after a one-slot gap. A panel without any value (no torque channel) carries a note.
pub fn residual_by_group(before: &ResidualReport, after: Option<&ResidualReport>) -> Figure {
    let groups: Vec<&GroupSummary> = before.by_phase.iter().chain(&before.by_speed).collect();
    let xs: Vec<f64> = (0..groups.len()).map(|i| i as f64 + if i >= before.by_phase.len() { 1.0 } else { 0.0 }).collect();
    let categories: Vec<(f64, String)> = xs.iter().zip(&groups).map(|(&x, g)| (x, short_group(&g.group))).collect();
    let find = |rep: &ResidualReport, name: &str| rep.by_phase.iter().chain(&rep.by_speed).find(|g| g.group == name).cloned();
    let mut fig = Figure::new("", "Residual RMS by manoeuvre phase and speed");
    fig.caption = "Grey: the base model; orange: with the added effect.".into();
    type Pick = fn(&GroupSummary) -> Option<f64>;
    let panels: [(&str, &str, &str, Pick); 2] = [
        ("ay RMS", "g", "no lateral-acceleration channel", |g| g.lat_acc_rms_g),
        ("Td RMS", "Nm", "no torque channel in Nm", |g| g.torque_rms_nm),
    ];
    for (name, unit, missing, pick) in panels {
        let mut a = Axes::new(format!("{name} by phase and speed"), Quantity::new("group", ""), Quantity::new(name, unit));
        a.categories = categories.clone();
        a.include_y.push(0.0);
        let base: Vec<f64> = groups.iter().map(|g| pick(g).unwrap_or(f64::NAN)).collect();
        let width = if after.is_some() { 0.38 } else { 0.6 };
        let shift = if after.is_some() { -0.2 } else { 0.0 };
        let have = base.iter().any(|v| v.is_finite());
        a.push(Series::bars("base model", xs.clone(), base, colour::FIT, width, shift));
        if let Some(r) = after {
            let with: Vec<f64> = groups.iter().map(|g| find(r, &g.group).and_then(|g| pick(&g)).unwrap_or(f64::NAN)).collect();
            a.push(Series::bars("with the effect", xs.clone(), with, colour::SIMULATED, width, 0.2));
        }
        if !have {
            a.note = Some(format!("{missing}: no {name}"));
        }
        a.legend = Some(Corner::RightTop);
        fig.panels.push(a);
    }
    fig.columns = 1;
    fig
}

/// The filtered RMS of ay and of Td per fit iteration, each with the measurement floor (the RMS
/// of the recorded noise) as a dashed line where known. Panels side by side; one without data is
/// left out.
pub fn fit_iterations(its: &[Iteration], floor: Option<&Rms>) -> Figure {
    let mut fig = Figure::new("", "RMS error per fit iteration");
    let x: Vec<f64> = its.iter().map(|i| i.iteration as f64).collect();
    let ay: Vec<f64> = its.iter().map(|i| i.rms_lat_acc_g).collect();
    let td: Vec<f64> = its.iter().map(|i| i.rms_torque_nm.unwrap_or(f64::NAN)).collect();
    for (name, unit, y, c, fl) in [
        ("ay RMS", "g", ay, colour::RECORDED, floor.and_then(|f| f.lat_acc_g)),
        ("Td RMS", "Nm", td, colour::SIMULATED, floor.and_then(|f| f.torque_nm)),
    ] {
        if !y.iter().any(|v| v.is_finite()) {
            continue;
        }
        let mut a = Axes::new(name, Quantity::new("iteration", ""), Quantity::new(name, unit));
        a.include_y.push(0.0);
        a.push(Series::line(name, x.clone(), y, c));
        if let (Some(v), Some(&x0), Some(&x1)) = (fl.filter(|v| v.is_finite()), x.first(), x.last()) {
            a.push(Series::line("measurement floor", vec![x0, x1], vec![v, v], colour::FIT).dashed());
        }
        fig.panels.push(a);
    }
    fig.columns = fig.panels.len().max(1);
    fig
}

/// One metric's global sensitivity indices per parameter, in the order given (the view sorts by
/// the total index or mu*): Sobol first-order and total bars, or Morris mu* bars, with whiskers
/// over the bootstrap intervals.
pub fn gsa_indices(metric: &str, parameters: &[&str], order: &[usize], indices: &Indices) -> Figure {
    let mut fig = Figure::new("", format!("Global sensitivity of {}", metric.replace('_', " ")));
    let xs: Vec<f64> = (0..order.len()).map(|k| k as f64).collect();
    let pick = |v: &[f64]| order.iter().map(|&i| v.get(i).copied().unwrap_or(f64::NAN)).collect::<Vec<f64>>();
    let pick_ci = |v: &[[f64; 2]]| order.iter().map(|&i| v.get(i).copied().unwrap_or([f64::NAN; 2])).collect::<Vec<_>>();
    let mut a = match indices {
        Indices::Sobol(x) => {
            let mut a = Axes::new("Sobol indices", Quantity::new("parameter", ""), Quantity::new("index", ""));
            a.push(
                Series::bars("first order", xs.clone(), pick(&x.first_order), FIRST_ORDER, 0.38, -0.2)
                    .with_interval(pick_ci(&x.first_order_ci)),
            );
            a.push(Series::bars("total", xs.clone(), pick(&x.total), TOTAL, 0.38, 0.2).with_interval(pick_ci(&x.total_ci)));
            a.include_y.push(1.0);
            fig.caption = "Whiskers: 95 % bootstrap intervals.".into();
            a
        }
        Indices::Morris(x) => {
            let mut a = Axes::new("Morris screening", Quantity::new("parameter", ""), Quantity::new("mu*", "metric units per range"));
            a.push(Series::bars("mu*", xs.clone(), pick(&x.mu_star), FIRST_ORDER, 0.6, 0.0).with_interval(pick_ci(&x.mu_star_ci)));
            fig.caption = "mu*: mean |elementary effect| over the full range; whiskers: 95 % bootstrap intervals.".into();
            a
        }
    };
    a.include_y.push(0.0);
    a.categories = xs.iter().zip(order).map(|(&x, &i)| (x, parameters.get(i).copied().unwrap_or("?").to_string())).collect();
    fig.panels.push(a);
    fig
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::Kind;

    fn group(name: &str, ay: Option<f64>, td: Option<f64>) -> GroupSummary {
        GroupSummary {
            group: name.into(),
            samples: 10,
            runs: 1,
            lat_acc_rms_g: ay,
            lat_acc_mean_g: ay.map(|v| v / 2.0),
            torque_rms_nm: td,
            torque_mean_nm: None,
        }
    }

    fn rms(ay: Option<f64>) -> Rms {
        Rms { lat_acc_g: ay, torque_nm: None, yaw_rate_dps: None, raw_lat_acc_g: None, raw_torque_nm: None, raw_yaw_rate_dps: None }
    }

    fn report(by_phase: Vec<GroupSummary>, by_speed: Vec<GroupSummary>) -> ResidualReport {
        ResidualReport { rms: rms(None), runs: Vec::new(), by_phase, by_speed, lat_acc: None, torque: None, structured: false }
    }

    #[test]
    fn residual_bars_put_phases_then_speeds_after_a_gap_and_export_named_rows() {
        let before = report(
            vec![group("steering out", Some(0.02), None), group("peak lateral acceleration", Some(0.05), None)],
            vec![group("30 km/h", Some(0.03), None)],
        );
        let mut after = before.clone();
        after.by_phase[1].lat_acc_rms_g = Some(0.01);
        let fig = residual_by_group(&before, Some(&after));
        let ay = &fig.panels[0];
        let xs: Vec<f64> = ay.categories.iter().map(|c| c.0).collect();
        assert_eq!(xs, vec![0.0, 1.0, 3.0], "speeds one slot after the phases");
        assert_eq!(ay.category_at(1.0), Some("peak ay"));
        assert!(matches!(ay.series[1].kind, Kind::Bars { offset, .. } if offset > 0.0));
        // No torque anywhere: the Td panel says so.
        assert!(fig.panels[1].note.as_deref().is_some_and(|n| n.contains("no torque")));
        let csv = ay.visible_csv(f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY);
        let rows: Vec<&str> = csv.lines().collect();
        assert_eq!(rows[0], "category,group,base model: ay RMS (g),with the effect: ay RMS (g)");
        assert_eq!(rows[2], "peak ay,1,0.05,0.01");
        // The bars stand on zero and the chart spans every bar's width.
        let (x0, x1, y0, _) = ay.bounds();
        assert!(y0 < 0.0 + 1e-12 && x0 <= -0.39 && x1 >= 3.39, "{x0} {x1} {y0}");
    }

    #[test]
    fn gsa_bars_follow_the_given_order_with_their_intervals_in_the_csv() {
        let x = crate::analysis::gsa::saltelli::SobolIndices {
            first_order: vec![0.1, 0.6],
            total: vec![0.2, 0.7],
            first_order_ci: vec![[0.05, 0.15], [0.5, 0.7]],
            total_ci: vec![[0.15, 0.25], [0.6, 0.8]],
            first_order_sum: 0.7,
            first_order_sum_ci: [0.6, 0.8],
            rows_used: 10,
            variance: 1.0,
        };
        let fig = gsa_indices("steering_sensitivity", &["a", "b"], &[1, 0], &Indices::Sobol(x));
        let a = &fig.panels[0];
        assert_eq!(a.category_at(0.0), Some("b"));
        let csv = a.visible_csv(f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY);
        let rows: Vec<&str> = csv.lines().collect();
        assert_eq!(rows[0], "category,parameter,first order: index,first order lower: index,first order upper: index,total: index,total lower: index,total upper: index");
        assert_eq!(rows[1], "b,0,0.6,0.5,0.7,0.7,0.6,0.8");
        let svg = crate::plot::svg::render(&fig, &Default::default());
        assert_eq!(svg.matches(r#"class="whiskers""#).count(), 2);
        assert!(svg.contains(">b</text>") && svg.contains(">a</text>"));
    }

    #[test]
    fn fit_iterations_draw_the_floor_and_leave_out_a_missing_signal() {
        let it = |k: usize, ay: f64| Iteration {
            iteration: k,
            step: "joint",
            rms_lat_acc_g: ay,
            rms_torque_nm: None,
            rms_yaw_rate_dps: None,
            cost: 0.0,
            damping: 0.0,
            params: Default::default(),
        };
        let floor = rms(Some(0.004));
        let fig = fit_iterations(&[it(0, 0.03), it(1, 0.01)], Some(&floor));
        assert_eq!(fig.panels.len(), 1, "no torque: one panel");
        let floor_line = &fig.panels[0].series[1];
        assert_eq!((floor_line.x.clone(), floor_line.y.clone()), (vec![0.0, 1.0], vec![0.004, 0.004]));
    }

    #[test]
    fn a_drive_overview_shades_each_manoeuvre_once_per_panel_and_keeps_every_sample() {
        use crate::synth::drive::{generate_drive, DriveConfig};
        let d = generate_drive(&DriveConfig::standard(crate::model::Params::nominal(), "c")).unwrap();
        let an = crate::analysis::segments::analyse(&d.recording, &crate::analysis::events::Thresholds::default()).unwrap();
        assert!(an.runs.len() >= 3, "the standard drive has manoeuvres");
        let fig = drive_overview(&d.recording, &an);
        assert_eq!(fig.panels.len(), 3);
        for a in &fig.panels {
            // Every event is one span of its kind's colour, valid ones named for the legend.
            let spans: Vec<(f64, f64, super::super::Rgb, bool)> = a
                .series
                .iter()
                .filter_map(|s| match &s.kind {
                    Kind::Spans { ends, opacity } => Some(s.x.iter().zip(ends).map(move |(&x0, &x1)| (x0, x1, s.colour, *opacity > 0.2))),
                    _ => None,
                })
                .flatten()
                .collect();
            assert_eq!(spans.len(), an.runs.len(), "{}", a.title);
            for r in &an.runs {
                let e = &r.event;
                assert!(
                    spans.iter().any(|&(x0, x1, c, strong)| x0 == e.start_s
                        && x1 == e.end_s
                        && c == manoeuvre_colour(e.kind)
                        && strong == r.usable()),
                    "event {} in {}",
                    e.index,
                    a.title
                );
            }
            // The signal itself: the whole drive, and the CSV holds every sample (spans carry no data).
            let csv = a.visible_csv(f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY);
            assert_eq!(csv.lines().count() - 1, d.recording.len(), "{}", a.title);
        }
        let speed = fig.panels[0].series.iter().find(|s| s.has_data()).unwrap();
        assert!((speed.y[100] - d.recording.speed_mps[100] * 3.6).abs() < 1e-12, "km/h");
        // The SVG draws the spans as filled rectangles at their opacity.
        let svg = crate::plot::svg::render(&fig, &crate::plot::svg::SvgOptions::default());
        assert!(svg.contains("fill-opacity=\"0.35\""), "valid manoeuvres are drawn");
        // No accelerometer: the yaw rate, said in the panel's note.
        let mut gyro = d.recording.clone();
        gyro.lat_acc_mps2 = None;
        let fig = drive_overview(&gyro, &an);
        assert_eq!(fig.panels[2].y.name, "yaw rate");
        assert!(fig.panels[2].note.as_deref().unwrap().contains("no lateral acceleration"));
    }
}
