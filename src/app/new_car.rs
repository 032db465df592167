//! The *New car* form: a car from its data sheet (`crate::car`), the same rules as `steertune car`.
//! The built preset becomes the current one; its provenance (what was given, which rule filled the
//! rest) and derived quantities are shown before it is used.

use eframe::egui::{self, RichText};

use super::presets::PresetSource;
use crate::car::{Car, CarSpec, CgSpec, EpsClass, TyreClass, TyreSpec};
use crate::model::derived::{derive, DEFAULT_SPEEDS_KMH};

/// The form's fields (strings where a blank means "use the default").
pub struct NewCarForm {
    pub open: bool,
    pub name: String,
    pub mass_kg: f64,
    pub wheelbase_m: f64,
    /// true: the front axle's load share is given; false: lf.
    pub by_load: bool,
    pub front_load_pct: f64,
    pub cg_to_front_m: f64,
    pub steering_ratio: f64,
    pub yaw_inertia: String,
    pub stiffness: bool,
    pub cf: f64,
    pub cr: f64,
    pub tyre: TyreClass,
    pub eps: EpsClass,
}

impl Default for NewCarForm {
    fn default() -> Self {
        // A 2017 Toyota RAV4 with occupants (openpilot's figures), so the form opens on a real car.
        NewCarForm {
            open: false,
            name: "new-car".into(),
            mass_kg: 1791.6,
            wheelbase_m: 2.65,
            by_load: true,
            front_load_pct: 56.0,
            cg_to_front_m: 1.166,
            steering_ratio: 16.88,
            yaw_inertia: String::new(),
            stiffness: false,
            cf: 100_000.0,
            cr: 110_000.0,
            tyre: crate::car::DEFAULT_TYRE,
            eps: crate::car::DEFAULT_EPS,
        }
    }
}

impl NewCarForm {
    /// The form filled from a preset: its mass, wheelbase, axle loads and steering ratio, and the
    /// tyre and EPS classes its provenance names (a data-sheet preset records them), so *Use this
    /// car* on an unchanged form gives the same car back, not a default one.
    pub fn from_preset(preset: &crate::preset::Preset) -> Self {
        use crate::model::P;
        let p = &preset.params;
        let (lf, lr) = (p[P::CgToFront], p[P::CgToRear]);
        let named = |word: &str| -> Option<String> {
            preset.provenance.get("parameters")?.as_object()?.values().filter_map(|v| v.as_str()).find_map(|t| {
                let at = t.find(word)? + word.len();
                t[at..].split_whitespace().next().map(str::to_string)
            })
        };
        let d = NewCarForm::default();
        NewCarForm {
            open: false,
            name: preset.name.trim_end_matches("-datasheet").to_string(),
            mass_kg: p[P::Mass],
            wheelbase_m: lf + lr,
            by_load: true,
            front_load_pct: 100.0 * lr / (lf + lr),
            cg_to_front_m: lf,
            steering_ratio: p.steering_ratio(),
            yaw_inertia: format!("{}", p[P::YawInertia]),
            tyre: named("tyre class ").and_then(|n| TyreClass::from_name(&n)).unwrap_or(d.tyre),
            eps: named("EPS class ").and_then(|n| EpsClass::from_name(&n)).unwrap_or(d.eps),
            ..d
        }
    }

    /// The data sheet the fields describe, or the sentence saying which field is wrong.
    pub fn spec(&self) -> Result<CarSpec, String> {
        let yaw_inertia = match self.yaw_inertia.trim() {
            "" => None,
            s => Some(s.parse::<f64>().map_err(|_| format!("yaw inertia '{s}' is not a number (leave it empty for the default)"))?),
        };
        Ok(CarSpec {
            name: self.name.trim().to_string(),
            mass_kg: self.mass_kg,
            wheelbase_m: self.wheelbase_m,
            cg: if self.by_load { CgSpec::FrontLoadPct(self.front_load_pct) } else { CgSpec::ToFront(self.cg_to_front_m) },
            steering_ratio: self.steering_ratio,
            yaw_inertia,
            tyre: Some(if self.stiffness { TyreSpec::Stiffness(self.cf, self.cr) } else { TyreSpec::Class(self.tyre) }),
            eps: Some(self.eps),
        })
    }

    pub fn build(&self) -> Result<Car, String> {
        self.spec()?.build().map_err(|e| e.to_string())
    }
}

fn num(ui: &mut egui::Ui, label: &str, v: &mut f64, speed: f64, unit: &str) {
    ui.label(label);
    ui.add(egui::DragValue::new(v).speed(speed).max_decimals(4));
    ui.label(RichText::new(unit).weak());
    ui.end_row();
}

/// Show the form when it is open; *Use this car* gives the built preset back.
pub fn show(ctx: &egui::Context, form: &mut NewCarForm) -> Option<PresetSource> {
    if !form.open {
        return None;
    }
    let mut open = true;
    let mut built = None;
    egui::Window::new("New car from its data sheet").open(&mut open).resizable(true).default_width(520.0).show(ctx, |ui| {
        let f = &mut *form;
        egui::Grid::new("new_car_grid").num_columns(3).striped(true).show(ui, |ui| {
            ui.label("name");
            ui.text_edit_singleline(&mut f.name);
            ui.end_row();
            num(ui, "mass with occupants", &mut f.mass_kg, 5.0, "kg");
            num(ui, "wheelbase", &mut f.wheelbase_m, 0.005, "m");
            ui.label("centre of gravity");
            ui.horizontal(|ui| {
                ui.radio_value(&mut f.by_load, true, "front axle load");
                ui.radio_value(&mut f.by_load, false, "distance to front axle");
            });
            ui.end_row();
            if f.by_load {
                num(ui, "front axle load", &mut f.front_load_pct, 0.2, "%");
            } else {
                num(ui, "cg to front axle", &mut f.cg_to_front_m, 0.005, "m");
            }
            num(ui, "steering ratio", &mut f.steering_ratio, 0.05, "-");
            ui.label("yaw inertia");
            ui.add(egui::TextEdit::singleline(&mut f.yaw_inertia).hint_text("default: m (0.48 L)^2"));
            ui.label(RichText::new("kg m^2").weak());
            ui.end_row();
            ui.label("tyres");
            ui.horizontal(|ui| {
                ui.radio_value(&mut f.stiffness, false, "typical class");
                ui.radio_value(&mut f.stiffness, true, "axle cornering stiffnesses");
            });
            ui.end_row();
            if f.stiffness {
                num(ui, "front axle", &mut f.cf, 500.0, "N/rad");
                num(ui, "rear axle", &mut f.cr, 500.0, "N/rad");
            } else {
                ui.label("tyre class");
                egui::ComboBox::from_id_salt("tyre_class").selected_text(f.tyre.name()).show_ui(ui, |ui| {
                    for t in TyreClass::ALL {
                        ui.selectable_value(&mut f.tyre, t, t.name());
                    }
                });
                ui.end_row();
            }
            ui.label("EPS type");
            egui::ComboBox::from_id_salt("eps_class").selected_text(f.eps.name()).show_ui(ui, |ui| {
                for e in EpsClass::ALL {
                    ui.selectable_value(&mut f.eps, e, e.name());
                }
            });
            ui.end_row();
        });
        ui.separator();
        match f.build() {
            Err(e) => {
                ui.label(RichText::new(e).color(super::plots::ERROR));
            }
            Ok(car) => {
                egui::CollapsingHeader::new("where every value comes from").default_open(false).show(ui, |ui| {
                    for (p, src) in &car.provenance {
                        ui.label(RichText::new(format!("{} = {:.6}: {src}", p.name(), car.preset.params[*p])).small());
                    }
                });
                for l in derive(&car.preset.params, &DEFAULT_SPEEDS_KMH).lines() {
                    ui.label(RichText::new(l).small());
                }
                if ui.button("Use this car").on_hover_text("It becomes the current preset (save it with Save as…)").clicked() {
                    built = Some(car);
                }
            }
        }
    });
    form.open = open;
    let car = built?;
    form.open = false;
    Some(PresetSource { preset: car.preset, path: None })
}
