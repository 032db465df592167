//! The parameters panel: every parameter of `model::PARAMS` and every effect of `model::EFFECTS`
//! (iterating the registry's tables, never a hand-written list), grouped, with unit, bounds, nominal value,
//! change from the loaded preset, reset per parameter and per group, and undo/redo.

use eframe::egui::{self, RichText};

use crate::model::{EffectDef, Group, ParamDef, EFFECTS, PARAMS};

use super::plots;
use super::workbench::Workbench;

/// The base-model groups in panel order; effects come last, one block per effect.
const BASE_GROUPS: [Group; 4] = [Group::Vehicle, Group::Tyre, Group::Steering, Group::Assist];

pub fn ui(ui: &mut egui::Ui, wb: &mut Workbench) {
    ui.horizontal(|ui| {
        ui.heading("Parameters");
        if ui.add_enabled(wb.modified(), egui::Button::new("Reset all")).on_hover_text("Back to the loaded preset").clicked() {
            wb.params = wb.base.preset.params;
        }
    });
    ui.label(RichText::new(format!("Δ % against preset {}; SI units; drag or type", wb.base.preset.name)).weak().small());
    if let Some(e) = &wb.sim.invalid {
        ui.label(RichText::new(e).color(plots::ERROR));
    }
    egui::ScrollArea::vertical().id_salt("params_scroll").show(ui, |ui| {
        egui::CollapsingHeader::new(RichText::new("derived quantities").strong()).id_salt("group_derived").default_open(true).show(
            ui,
            |ui| {
                let d = crate::model::derived::derive(&wb.params, &crate::model::derived::DEFAULT_SPEEDS_KMH);
                for l in d.lines() {
                    ui.label(RichText::new(l).small());
                }
            },
        );
        for g in BASE_GROUPS {
            let defs: Vec<&ParamDef> = PARAMS.iter().filter(|d| d.group == g).collect();
            group_block(ui, wb, g.label(), &defs, true);
        }
        egui::CollapsingHeader::new(RichText::new("effects (MODEL.md §12)").strong()).id_salt("group_effects").default_open(true).show(
            ui,
            |ui| {
                ui.label(RichText::new("Physical effects the paper's model lacks; each is off at 0.").weak().small());
                for e in EFFECTS {
                    effect_block(ui, wb, e);
                }
            },
        );
        // The sensors' zero points a fit finds (yaw_rate_bias, angle_offset, …) are parameters of
        // the car as measured: shown with the rest.
        egui::CollapsingHeader::new(RichText::new("sensor zero points (fitted)").strong())
            .id_salt("group_calibration")
            .default_open(true)
            .show(ui, |ui| {
                for e in crate::model::effects::CALIBRATIONS {
                    let defs: Vec<&ParamDef> = e.params.iter().map(|p| p.def()).collect();
                    param_grid(ui, wb, e.name, &defs);
                }
            });
    });
}

/// A collapsible group with its rows and a group reset.
fn group_block(ui: &mut egui::Ui, wb: &mut Workbench, title: &str, defs: &[&ParamDef], open: bool) {
    let changed = defs.iter().filter(|d| wb.params[d.id] != wb.base.preset.params[d.id]).count();
    let head = if changed > 0 { format!("{title} ({changed} changed)") } else { title.to_string() };
    egui::CollapsingHeader::new(RichText::new(head).strong()).id_salt(("group", title)).default_open(open).show(ui, |ui| {
        if ui.add_enabled(changed > 0, egui::Button::new(format!("reset {title}")).small()).clicked() {
            for d in defs {
                wb.params[d.id] = wb.base.preset.params[d.id];
            }
        }
        param_grid(ui, wb, title, defs);
    });
}

fn effect_block(ui: &mut egui::Ui, wb: &mut Workbench, e: &EffectDef) {
    let on = e.is_on(&wb.params);
    ui.horizontal(|ui| {
        let mut want = on;
        let r = ui.checkbox(&mut want, RichText::new(e.name).strong()).on_hover_text(format!("{}\n\n{}", e.explanation, e.physics));
        if r.changed() {
            if want {
                // Switching on starts at the effect's typical size.
                for (&p, &v) in e.params.iter().zip(e.typical) {
                    wb.params[p] = v;
                }
            } else {
                e.switch_off(&mut wb.params);
            }
        }
        let touched: Vec<&str> = e
            .touches
            .iter()
            .map(|s| match s {
                crate::model::effects::Signal::LatAcc => "ay",
                crate::model::effects::Signal::Torque => "Td",
                crate::model::effects::Signal::Angle => "angle",
            })
            .collect();
        ui.label(RichText::new(format!("touches {}", touched.join(", "))).weak().small());
    });
    if on {
        let defs: Vec<&ParamDef> = e.params.iter().map(|p| p.def()).collect();
        ui.indent(("effect", e.name), |ui| param_grid(ui, wb, e.name, &defs));
    }
}

fn param_grid(ui: &mut egui::Ui, wb: &mut Workbench, id: &str, defs: &[&ParamDef]) {
    egui::Grid::new(("params", id)).num_columns(6).striped(true).spacing([6.0, 3.0]).show(ui, |ui| {
        for d in defs {
            param_row(ui, wb, d);
            ui.end_row();
        }
    });
}

/// name | value (drag) | unit | Δ% or nominal | bounds | reset
fn param_row(ui: &mut egui::Ui, wb: &mut Workbench, d: &ParamDef) {
    let base = wb.base.preset.params[d.id];
    let label = ui.label(d.name).on_hover_text(format!(
        "{} ({}): {}\nbounds [{}, {}] {}, nominal {}",
        d.name, d.symbol, d.meaning, d.min, d.max, d.unit, d.nominal
    ));
    let v = &mut wb.params[d.id];
    // Drag speed: 0.2 % of the value's magnitude per pixel, so every parameter moves at a
    // similar relative rate whatever its unit.
    let scale = if base != 0.0 { base.abs() } else { (d.max - d.min).abs() * 0.05 };
    let speed = (scale * 0.002).max(1e-6);
    ui.add(egui::DragValue::new(v).range(d.min..=d.max).speed(speed).max_decimals(decimals(scale)).update_while_editing(false))
        .labelled_by(label.id);
    ui.label(RichText::new(d.unit).weak());
    let cur = wb.params[d.id];
    // Unchanged: the current car's start (its preset), which Δ % is taken against; the paper's
    // nominal car is in the hover text.
    let delta = if cur == base {
        RichText::new(format!("preset {}", short(base))).weak().small()
    } else if base != 0.0 {
        RichText::new(format!("{:+.1} %", 100.0 * (cur - base) / base)).color(plots::WARN)
    } else {
        RichText::new(format!("was {}", short(base))).color(plots::WARN)
    };
    ui.label(delta).on_hover_text(format!("preset value {base}, nominal (MODEL.md §2) {}", d.nominal));
    ui.label(RichText::new(format!("[{}, {}]", short(d.min), short(d.max))).weak().small())
        .on_hover_text("admissible range (MODEL.md §2); the value is clamped to it");
    if ui
        .add_enabled(cur != base, egui::Button::new("reset").small())
        .on_hover_text(format!("reset {} to the preset's {base}", d.name))
        .clicked()
    {
        wb.params[d.id] = base;
    }
}

/// Enough decimals for ~4 significant digits.
fn decimals(scale: f64) -> usize {
    if scale <= 0.0 {
        return 4;
    }
    (3.0 - scale.log10().floor()).clamp(0.0, 6.0) as usize
}

/// Compact number: 1300, 0.011, 5e4.
fn short(v: f64) -> String {
    if v != 0.0 && (v.abs() >= 1e4 || v.abs() < 1e-3) {
        let s = format!("{v:e}");
        return s;
    }
    let s = format!("{v:.4}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

#[cfg(test)]
mod tests {
    use egui_kittest::kittest::Queryable;
    use egui_kittest::Harness;

    use crate::app::{App, AppConfig};
    use crate::model::P;

    /// The effect panel lists the registry's effects: the test-only `probe` appears, and switching
    /// it on sets its parameter to its typical size and shows its row.
    #[test]
    fn the_effect_panel_lists_a_registered_effect() {
        let mut h = Harness::builder()
            .with_size(eframe::egui::vec2(1500.0, 2300.0))
            .build_ui_state(|ui, app: &mut App| app.show(ui), App::new(AppConfig::headless(None)));
        for _ in 0..3 {
            h.step();
        }
        h.get_by_label("probe").click();
        for _ in 0..3 {
            h.step();
        }
        assert_eq!(h.state().params[P::ProbeTorquePerAngle], 1.0);
        assert!(h.query_by_label("probe_torque_per_angle").is_some());
    }
}
