//! The parameter picker of the studies (the sensitivity sweep and the global study): a checkbox
//! per Table 5 parameter, the picked ones kept in Table 5's order so tables and bars read as the
//! paper's, with the count picked and one-click all / none.

use eframe::egui::{self, RichText};

use crate::model::{P, TABLE5};

use super::plots;

/// Put `p` in `list` or take it out, keeping Table 5's order.
pub fn set(list: &mut Vec<P>, p: P, on: bool) {
    list.retain(|&q| q != p);
    if on {
        list.push(p);
        list.sort_by_key(|q| TABLE5.iter().position(|t| t == q));
    }
}

/// The label in front of the checkboxes: "parameters (k of n)".
pub fn heading(list: &[P]) -> String {
    format!("parameters ({} of {}):", list.len(), TABLE5.len())
}

/// Draw the picker; true when the list changed.
pub fn ui(ui: &mut egui::Ui, list: &mut Vec<P>) -> bool {
    let before = list.clone();
    ui.horizontal_wrapped(|ui| {
        ui.label(heading(list));
        for &p in TABLE5.iter() {
            let mut on = list.contains(&p);
            if ui.checkbox(&mut on, p.name()).changed() {
                set(list, p, on);
            }
        }
        if ui.small_button("all").on_hover_text("every Table 5 parameter").clicked() {
            *list = TABLE5.to_vec();
        }
        if ui.small_button("none").clicked() {
            list.clear();
        }
        if list.is_empty() {
            ui.label(RichText::new("pick at least one parameter").color(plots::WARN));
        }
    });
    *list != before
}
