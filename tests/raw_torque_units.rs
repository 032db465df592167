//! A torque channel in raw counts (no unit in the DBC, as the RAV4's) is never shown in Nm: the
//! residual report, its largest misfits, the diagnosis view's traces and signatures all leave it
//! out until a scale is fitted, and the metrics say the torque gradient is unavailable.

use std::sync::atomic::AtomicBool;

use steertune::analysis::diagnose::{diagnose, DiagnoseConfig};
use steertune::analysis::fit::FitData;
use steertune::analysis::gap::{DiagnosisGap, Traces};
use steertune::analysis::residual::{self, Channel};
use steertune::data::signal_map::RAW_TORQUE;
use steertune::model::Params;
use steertune::synth::{generate, SynthConfig};

/// The nominal car's runs with the torque moved to the raw channel at 37 counts per Nm.
fn counted() -> Vec<steertune::data::Recording> {
    let mut cfg = SynthConfig::new(Params::nominal(), "raw-torque");
    cfg.speeds_kmh = vec![50.0, 70.0];
    let mut recs = generate(&cfg).unwrap();
    for r in &mut recs {
        let td = r.steer_torque_nm.take().unwrap();
        r.extra.push((RAW_TORQUE.to_string(), td.iter().map(|t| 37.0 * t).collect()));
    }
    recs
}

#[test]
fn raw_counts_are_never_a_torque_in_nm() {
    let recs = counted();
    let data = FitData::new(&recs).unwrap();
    assert!(data.runs.iter().all(|r| r.torque.is_some() && !r.torque_unit_known));

    // The residual report and its misfits: no torque residual in Nm.
    let rep = residual::analyse(&data, &Params::nominal()).unwrap();
    assert!(rep.runs.iter().all(|r| r.torque_nm.is_none()));
    assert!(rep.largest_misfits(3).iter().all(|m| m.channel != Channel::Torque));
    assert_eq!(rep.rms.torque_nm, None);

    // What the diagnosis view draws on its "Td (Nm)" axes.
    for run in &data.runs {
        assert!(Traces::recorded(run).torque_nm.is_none());
    }
    let d = diagnose(&data, &Params::nominal(), &DiagnoseConfig::default(), &mut |_| {}, &AtomicBool::new(false)).unwrap();
    let gap = DiagnosisGap::of(&data, &d).unwrap();
    assert!(gap.recorded.iter().chain(&gap.base).all(|t| t.torque_nm.is_none()));
    assert!(gap.gaps.iter().all(|g| g.torque_nm.is_none()));
    assert!(gap.signatures.iter().flatten().all(|s| s.torque_nm.is_none()));

    // The paper's torque gradient needs Nm.
    let m = steertune::metrics::of_recording(&recs[0]).unwrap();
    assert!(m.torque_gradient_nm_per_g.is_none(), "{m:?}");
}
