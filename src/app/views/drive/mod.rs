//! Drive overview: a long recording (an ordinary drive) with its manoeuvres from
//! `analysis::segments::analyse` as coloured bands over speed, steering angle and lateral
//! acceleration. Clicking a band or a row makes that event the selected run; ticking an event puts
//! its run into the comparisons (metrics vs speed, tuning) and unticking hides it. The plots are
//! `plot::charts::drive_overview`, drawn and exported like every figure; the renderer keeps the
//! min and max of each column on screen (`signal::decimate`), so an hour of driving stays fluid.
//!
//! `state.rs` holds the drive on show and the job analysing the next; this file draws from its `State` and the `Workbench`
//! and returns [`Action`]s, which `state::apply` carries out after the frame's drawing.

mod state;

use eframe::egui::{self, Color32, RichText};
use egui_plot::Plot;

use crate::analysis::events::EventKind;
use crate::plot::charts::{manoeuvre_colour, MANOEUVRES};

use super::super::plots;
use super::super::render;
use super::super::workbench::Workbench;

pub use super::super::runs::{event_of, event_path, event_recording};
pub use state::{apply, follow_selection, use_event, Action, Shown, State};

/// Colour of an event kind, as the overview's spans draw it (`plot::charts::MANOEUVRES`).
fn kind_colour(k: EventKind) -> Color32 {
    let [r, g, b] = manoeuvre_colour(k);
    Color32::from_rgb(r, g, b)
}

/// Whether event `index` of the drive on show is a visible run (ticked into the comparisons).
fn ticked(state: &State, wb: &Workbench, index: usize) -> bool {
    let Some((_, path, _, _)) = &state.shown else { return false };
    wb.runs.by_path(&event_path(path, index)).is_some_and(|r| !r.hidden)
}

pub fn ui(ui: &mut egui::Ui, state: &mut State, wb: &mut Workbench) {
    // Before drawing: the drive on show follows the selected run.
    follow_selection(state, wb);
    let actions = draw(ui, state, wb);
    super::apply_after_drawing(ui, actions, |a| apply(state, wb, a));
}

/// The view from the window's state; what the user asked for comes back as actions.
pub fn draw(ui: &mut egui::Ui, state: &State, wb: &Workbench) -> Vec<Action> {
    let mut out = Vec::new();
    if wb.selected_run().is_none() {
        plots::placeholder(ui, "Select a recording of a drive in the runs panel to find its manoeuvres.", 200.0);
        return out;
    }
    let Some((_, path, rec, res)) = &state.shown else {
        ui.label(RichText::new("finding the manoeuvres…").color(plots::WARN));
        return out;
    };
    let an = match res {
        Ok(a) => a,
        Err(e) => {
            ui.label(RichText::new(format!("cannot find manoeuvres: {e}")).color(plots::ERROR));
            return out;
        }
    };
    let d = &an.drive;
    let valid = an.runs.iter().filter(|r| r.usable()).count();
    ui.horizontal_wrapped(|ui| {
        ui.label(RichText::new(path.display().to_string()).strong());
        ui.label(format!(
            "{:.0} s · {:.0} s at or above {} km/h · {:.0} s standing · {} manoeuvres, {valid} valid for the metrics",
            d.duration_s,
            d.moving_s,
            d.thresholds.min_speed_kmh,
            d.standstill_s,
            d.events.len()
        ));
        if ui.button("Use all valid events").on_hover_text("add every valid event as a run for the comparisons").clicked() {
            for r in an.runs.iter().filter(|r| r.usable()) {
                out.push(Action::UseEvent { index: r.event.index, select: false, visible: true });
            }
        }
    });
    ui.horizontal_wrapped(|ui| {
        for (k, _) in MANOEUVRES {
            ui.label(RichText::new(k.name()).color(kind_colour(k)));
        }
        ui.label(RichText::new("(faint: not valid for the metrics)").weak());
    });

    let (t0, t1) = (rec.time_s.first().copied().unwrap_or(0.0), rec.time_s.last().copied().unwrap_or(1.0));
    let group = egui::Id::unique("drive_x");
    let h = ((ui.available_height() - 260.0) / 3.0).clamp(70.0, 220.0);
    let mut clicked_at = None;
    let fig = crate::plot::charts::drive_overview(rec, an);
    let last = fig.panels.len().saturating_sub(1);
    for (k, a) in fig.panels.iter().enumerate() {
        let what = format!("{}, {}", a.title.trim_end_matches(" over the drive"), a.y.unit);
        ui.label(RichText::new(a.note.as_ref().map_or(what.clone(), |n| format!("{what} ({n})"))).small());
        let plot = Plot::new(("drive", k))
            // The whole drive until the user zooms (the renderer keeps only what is on screen).
            .include_x(t0)
            .include_x(t1)
            .height(h)
            .link_axis(group, [true, false])
            .link_cursor(group, [true, false])
            .show_axes([k == last, true])
            .y_axis_min_width(44.0)
            .allow_double_click_reset(true);
        let (resp, req) = render::show(ui, plot, a, k == last);
        if resp.response.clicked() {
            clicked_at = resp.response.interact_pointer_pos().map(|pos| resp.transform.value_from_position(pos).x);
        }
        if let Some(r) = req {
            out.push(Action::ExportPlot(Box::new(r)));
        }
    }
    if let Some(x) = clicked_at {
        if let Some(r) = an.runs.iter().find(|r| x >= r.event.start_s && x <= r.event.end_s) {
            out.push(Action::UseEvent { index: r.event.index, select: true, visible: r.usable() });
        }
    }

    ui.separator();
    egui::ScrollArea::both().id_salt("drive_events").show(ui, |ui| {
        egui::Grid::new("drive_events_grid").striped(true).show(ui, |ui| {
            for h in ["use", "#", "kind", "start–end, s", "km/h", "speed ±%", "peak ay, g", "SS g/100°", "TG Nm/g", "validity"] {
                ui.label(RichText::new(h).strong());
            }
            ui.end_row();
            for r in &an.runs {
                let e = &r.event;
                let mut on = ticked(state, wb, e.index);
                let enabled = r.usable();
                let tick = egui::Checkbox::new(&mut on, format!("use {}", e.index));
                if ui.add_enabled(enabled, tick).on_hover_text(format!("use event {} in the comparisons", e.index)).changed() {
                    out.push(Action::UseEvent { index: e.index, select: false, visible: on });
                }
                let selected = wb.selected_run().is_some_and(|s| s.path == event_path(path, e.index));
                if ui.selectable_label(selected, format!("event {}", e.index)).clicked() {
                    out.push(Action::UseEvent {
                        index: e.index,
                        select: true,
                        visible: enabled && (on || !ticked_exists(wb, path, e.index)),
                    });
                }
                ui.label(RichText::new(e.kind.name()).color(kind_colour(e.kind)));
                ui.label(format!("{:.1}–{:.1}", e.start_s, e.end_s));
                ui.label(format!("{:.1}", e.mean_speed_kmh));
                ui.label(format!("{:.1}", e.speed_variation_pct));
                ui.label(format!("{:.3}", e.peak_lat_acc_g));
                match &r.metrics {
                    Some(m) => {
                        ui.label(format!("{:.4}", m.steering_sensitivity_g_per_100deg));
                        ui.label(m.torque_gradient_nm_per_g.map_or("–".into(), |g| format!("{g:.2}")));
                        ui.label(RichText::new("valid").color(plots::GOOD));
                    }
                    None => {
                        ui.label("–");
                        ui.label("–");
                        let why = e.invalid_reason().or_else(|| r.metrics_error.clone()).unwrap_or_default();
                        ui.label(RichText::new(why).color(plots::WARN));
                    }
                }
                ui.end_row();
            }
        });
        let o = &d.offsets.driving_straight;
        if let (Some(a), Some(y)) = (o.angle_deg, o.lat_acc_g) {
            let td = o.torque_nm.map_or(String::new(), |t| format!(", torque {t:+.3} Nm"));
            ui.label(format!("sensor readings driving straight: angle {a:+.2}°, ay {y:+.4} g{td} ({} samples)", o.samples));
        }
    });
    out
}

/// Whether event `index` already has a run (ticked or not).
fn ticked_exists(wb: &Workbench, drive: &std::path::Path, index: usize) -> bool {
    wb.runs.by_path(&event_path(drive, index)).is_some()
}
