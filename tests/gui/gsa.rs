//! The Global sensitivity view driven headless (egui_kittest): a small Sobol study runs off the
//! UI thread with a progress bar, its sorted bars carry the indices and intervals the library
//! computed, the metric can be switched, and a running study can be cancelled.

use crate::common::{harness, settle};
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use steertune::analysis::gsa::study::Indices;
use steertune::app::views::gsa::interval_text;
use steertune::app::{App, AppConfig, View};
use steertune::model::P;

fn gsa_view() -> Harness<'static, App> {
    let mut h = harness(App::new(AppConfig::headless(None)));
    settle(&mut h);
    h.get_by_label(View::GlobalSensitivity.label()).click();
    h.step();
    h
}

#[test]
fn a_sobol_study_runs_in_the_background_and_draws_sorted_indices() {
    let mut h = gsa_view();
    {
        let s = &mut h.state_mut().flows.gsa;
        s.parameters = vec![P::Mass, P::SteeringArm, P::PinionRadius];
        s.samples = 32;
    }
    h.step();
    assert!(h.query_all_by_label_contains("160 runs").next().is_some(), "32 x (3 + 2) runs announced");
    h.get_by_label("Run study").click();
    h.step();
    assert!(h.state().flows.gsa.running(), "the study runs in the background");
    assert!(h.query_by_label("Cancel").is_some(), "the job's progress bar and Cancel are shown while it runs");
    settle(&mut h);
    h.step();
    assert!(h.state().flows.gsa.error.is_none(), "{:?}", h.state().flows.gsa.error);
    let r = h.state().flows.gsa.result.clone().expect("the study finished");
    assert_eq!(r.runs, 160);
    let ss = r.case("steering_sensitivity", 50.0, 35.0).unwrap();
    let Indices::Sobol(x) = &ss.indices else { panic!("Sobol") };
    // The ratio Larm / Rs carries steering sensitivity; mass far less.
    assert!(x.total[1] > 5.0 * x.total[0] && x.total[2] > 5.0 * x.total[0], "{:?}", x.total);
    let shown = interval_text(x.total[1], x.total_ci[1]);
    assert!(h.query_all_by_label(&shown).next().is_some(), "the steering arm's total index {shown} is shown");
    assert!(h.query_all_by_label_contains("first-order indices sum to").next().is_some());
    // The chart exports its bars in the order shown (largest total index first) with intervals.
    let dir = tempfile::tempdir().unwrap();
    let csv = crate::export::exported_csv(&mut h, "Global sensitivity of steering sensitivity", &dir.path().join("gsa.csv"));
    let names: Vec<&str> = r.spec.factors.iter().map(|f| f.parameter.as_str()).collect();
    let mut order: Vec<usize> = (0..names.len()).collect();
    order.sort_by(|&i, &j| x.total[j].total_cmp(&x.total[i]));
    let rows: Vec<Vec<&str>> = csv.lines().skip(1).map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 3, "{csv}");
    for (row, &i) in rows.iter().zip(&order) {
        assert_eq!(row[0], names[i], "{csv}");
        let v: Vec<f64> = row[2..].iter().map(|c| c.parse().unwrap()).collect();
        let want = [x.first_order[i], x.first_order_ci[i][0], x.first_order_ci[i][1], x.total[i], x.total_ci[i][0], x.total_ci[i][1]];
        assert!(v.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-12), "{row:?} against {want:?}");
    }
    // Switching the metric shows the torque gradient's indices.
    h.get_by_label("torque gradient").click();
    h.step();
    h.step();
    let tg = h.state().flows.gsa.result.as_ref().unwrap().case("torque_gradient", 50.0, 35.0).unwrap().clone();
    let Indices::Sobol(x) = &tg.indices else { panic!() };
    assert!(
        h.query_all_by_label(&interval_text(x.first_order[0], x.first_order_ci[0])).next().is_some(),
        "mass's first-order index of the torque gradient"
    );
}

#[test]
fn a_running_study_can_be_cancelled() {
    let mut h = gsa_view();
    h.state_mut().flows.gsa.samples = 4096;
    h.step();
    h.get_by_label("Run study").click();
    h.step();
    h.get_by_label("Cancel").click();
    settle(&mut h);
    let app = h.state();
    assert!(app.flows.gsa.result.is_none());
    assert!(app.flows.gsa.error.as_deref().is_some_and(|e| e.contains("cancelled")), "{:?}", app.flows.gsa.error);
}
