//! A test-only effect (registered under `#[cfg(test)]`): shows that the parameter table, the effect
//! list, the window's effect panel and the diagnosis are built from the registry alone.

use super::evidence::MIN_CORRELATION;
use super::{EffectDef, Evidence, Measured, Signal, Signature, Slot, Truth};
use crate::model::param_def::{P, ParamDecl, Values};

const SLOT: usize = Slot::probe as usize;

pub const PARAMS: &[ParamDecl] = &[ParamDecl {
    name: "probe_torque_per_angle",
    symbol: "kp",
    unit: "Nm/rad",
    min: 0.0,
    max: 10.0,
    meaning: "Test-only: a torque the sensor reads in proportion to the steering angle.",
    lateral: false,
    fit_min: None,
    // Declared here alone: the FMU makes it tunable and the fit searches 0-5 Nm/rad.
    tunable: true,
    search: Some((0.0, 5.0)),
    alias: None,
    plausible: None,
}];

#[allow(non_upper_case_globals)]
impl P {
    pub const ProbeTorquePerAngle: P = P::of_effect(SLOT, 0);
}

pub const EFFECT: EffectDef = EffectDef {
    name: "probe",
    params: &[P::ProbeTorquePerAngle],
    typical: &[1.0],
    physics: "Td_measured = Td + kp theta",
    explanation: "A test-only effect.",
    touches: &[Signal::Torque],
    calibration: false,
    measure: Some(measure),
    signature,
    companions: &[],
    start: None,
    validate: None,
};

fn measure(p: &Values, t: &Truth, m: &mut Measured) {
    m.torque += p[P::ProbeTorquePerAngle] * t.theta;
}

fn signature(f: &Evidence) -> Signature {
    let (k, r) = f.regress_td(&f.angle);
    Signature {
        present: format!("probe signature: {k:.3} Nm/rad (correlation {r:.2})"),
        absent: format!("no probe signature: {k:.3} Nm/rad (correlation {r:.2})"),
        agrees: k > 0.0 && r >= MIN_CORRELATION,
    }
}

#[cfg(test)]
mod tests {
    use std::sync::atomic::AtomicBool;

    use super::*;
    use crate::analysis::diagnose::{diagnose, DiagnoseConfig};
    use crate::analysis::fit::FitData;
    use crate::model::{effects, Input, Model, Params, PARAMS};
    use crate::synth::{generate, SynthConfig};

    #[test]
    fn a_registered_effect_is_in_the_parameter_table_and_the_effect_list() {
        let d = PARAMS.last().expect("rows");
        assert_eq!((d.id, d.name, d.unit), (P::ProbeTorquePerAngle, "probe_torque_per_angle", "Nm/rad"));
        assert_eq!(P::from_name("probe_torque_per_angle"), Some(P::ProbeTorquePerAngle));
        assert!(!P::ProbeTorquePerAngle.is_base());
        assert!(effects::EFFECTS.iter().any(|e| e.name == "probe"));
        let e = EffectDef::by_name("probe").expect("by name");
        assert_eq!(EffectDef::owning(P::ProbeTorquePerAngle).map(|e| e.name), Some("probe"));
        let mut p = Params::nominal();
        assert!(!e.is_on(&p));
        p[P::ProbeTorquePerAngle] = 2.0;
        assert_eq!(effects::active_effects(&p), ["probe"]);
        // Its sensor term reaches the model's outputs without any edit of the model: at a steady
        // angle the measured torque is the model's plus kp theta.
        let u = Input { theta: 0.1, vx: 15.0, ..Input::default() };
        let with = Model::new(&p).unwrap();
        let without = Model::new(&Params::nominal()).unwrap();
        let x = without.equilibrium(&u);
        let gap = with.outputs(&x, &u).torque_measured - without.outputs(&x, &u).torque_measured;
        assert!((gap - 2.0 * 0.1).abs() < 1e-12, "{gap}");
    }

    /// One file and one registry line are enough for the FMU and the fit too: the probe's own
    /// declaration makes it a tunable FMU parameter and bounds its search.
    #[test]
    fn a_registered_effect_is_tunable_in_the_fmu_and_bounded_in_the_fit() {
        use crate::analysis::fit::{fit, search_range, FitConfig};
        use crate::export::interface::{is_tunable, param_of_vr, param_vr};
        use crate::export::model_description::{model_description, DescriptionInfo};
        let info = DescriptionInfo { model_name: "probe", description: "", model_identifier: "steertune_probe", guid: "{0}" };
        let xml = model_description(&info, &Params::nominal().with(P::ProbeTorquePerAngle, 0.5));
        let line = xml.lines().find(|l| l.contains(r#"name="probe_torque_per_angle""#)).expect("the probe is an FMU variable");
        assert!(line.contains(r#"causality="parameter""#) && line.contains(r#"variability="tunable""#), "{line}");
        assert!(line.contains(r#"start="0.5""#) && line.contains(r#"max="10.0""#), "{line}");
        assert!(is_tunable(P::ProbeTorquePerAngle) && param_of_vr(param_vr(P::ProbeTorquePerAngle)) == Some(P::ProbeTorquePerAngle));
        // The fit searches the declared 0-5 Nm/rad, not the admissible 0-10.
        assert_eq!(search_range(P::ProbeTorquePerAngle, &[]), (0.0, 5.0));
        let truth = Params::nominal().with(P::ProbeTorquePerAngle, 1.0);
        let mut cfg = SynthConfig::new(truth, "probe car");
        cfg.speeds_kmh = vec![40.0];
        cfg.cone_distances_m = vec![35.0];
        cfg.start_x_m = 20.0;
        let data = FitData::new(&generate(&cfg).expect("recordings")).expect("prepared");
        let fc = FitConfig { free: vec![P::ProbeTorquePerAngle], ..FitConfig::default() };
        let r = fit(&data, &Params::nominal(), &fc, &mut |_| {}, &AtomicBool::new(false)).expect("fit");
        let f = r.free.iter().find(|f| f.name == "probe_torque_per_angle").expect("fitted");
        assert_eq!(f.bounds, [0.0, 5.0]);
        assert!((f.value - 1.0).abs() < 0.1, "fitted {}", f.value);
    }

    #[test]
    fn the_diagnosis_proposes_a_registered_effect_from_its_signature() {
        let truth = Params::nominal().with(P::ProbeTorquePerAngle, 1.0);
        let mut cfg = SynthConfig::new(truth, "probe car");
        cfg.speeds_kmh = vec![30.0, 50.0];
        cfg.cone_distances_m = vec![35.0];
        cfg.start_x_m = 20.0;
        let data = FitData::new(&generate(&cfg).expect("recordings")).expect("prepared");
        let d = diagnose(&data, &Params::nominal(), &DiagnoseConfig::default(), &mut |_| {}, &AtomicBool::new(false)).expect("diagnosis");
        let c = d.candidate("probe").expect("the probe is a candidate");
        assert_eq!(d.verdict, Some("probe"), "{:?}", d.candidates.iter().map(|c| (c.effect, c.explained_fraction)).collect::<Vec<_>>());
        // The evidence sentence is the probe's own signature (whether it agrees is the data's
        // business: the baseline's trail and lift lever absorb most of a torque in proportion to
        // the angle, so the residual keeps little of it).
        assert!(c.evidence.contains("probe signature"), "{}", c.evidence);
        let k = c.parameters["probe_torque_per_angle"];
        assert!((k - 1.0).abs() < 0.2, "fitted {k}");
    }
}
