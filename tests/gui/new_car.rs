//! The *New car* form: from the Presets menu, a data sheet becomes the current preset, and the
//! parameters panel shows the derived quantities of whatever is current.

use crate::common::{empty_app, harness};
use egui_kittest::kittest::Queryable;

use steertune::model::derived::derive;
use steertune::model::P;

#[test]
fn a_data_sheet_becomes_the_current_car_with_its_derived_quantities() {
    let mut h = harness(empty_app());
    for _ in 0..3 {
        h.step();
    }
    // The paper's car is neutral steer: the panel says so.
    assert!(h.query_all_by_label_contains("neutral steer").next().is_some());
    h.get_by_label("Presets").click();
    for _ in 0..2 {
        h.step();
    }
    h.get_by_label("New car from its data sheet…").click();
    for _ in 0..3 {
        h.step();
    }
    // The form opens on the RAV4's figures; its derived quantities are shown before use.
    assert!(h.query_all_by_label_contains("where every value comes from").next().is_some());
    h.get_by_label("Use this car").click();
    for _ in 0..3 {
        h.step();
    }
    let p = h.state().params;
    assert_eq!(p[P::Mass], 1791.6);
    assert!((p.steering_ratio() - 16.88).abs() < 1e-9);
    // The panel now shows this car's understeer gradient, as the library derives it.
    let k = derive(&p, &[]).understeer_gradient_deg_per_g;
    let text = format!("understeer gradient {k:.2} deg/g");
    assert!(h.query_all_by_label_contains(&text).next().is_some(), "{text} not shown");
    assert!(h.query_all_by_label_contains("neutral steer").next().is_none());
}
