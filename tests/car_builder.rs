#![allow(clippy::type_complexity)] // expected tables spelled out as tuples
//! The data-sheet car builder's rules (`steertune::car`) and the `steertune car` command.

use std::process::Command;

use steertune::car::{CarSpec, CgSpec, EpsClass, TyreClass, TyreSpec, GYRATION_RATIO};
use steertune::model::tyre::effective_cornering_stiffness;
use steertune::model::{Params, G, P, PARAMS};
use steertune::preset::Preset;

fn spec() -> CarSpec {
    CarSpec {
        name: "test car".into(),
        mass_kg: 1500.0,
        wheelbase_m: 2.7,
        cg: CgSpec::FrontLoadPct(60.0),
        steering_ratio: 15.0,
        yaw_inertia: None,
        tyre: None,
        eps: None,
    }
}

#[test]
fn every_rule_fills_its_parameter() {
    let car = spec().build().unwrap();
    let p = car.preset.params;
    // Front axle carries 60 %: lr = 0.6 L, lf = 0.4 L (eqs. 6-7).
    assert!((p[P::CgToRear] - 1.62).abs() < 1e-12 && (p[P::CgToFront] - 1.08).abs() < 1e-12);
    assert!((p.steering_ratio() - 15.0).abs() < 1e-12);
    assert_eq!(p[P::SteeringArm], Params::nominal()[P::SteeringArm]);
    // Iz = m (0.48 L)^2 = 1500 1.2960^2 = 2519.4.
    assert!((p[P::YawInertia] - 1500.0 * (GYRATION_RATIO * 2.7f64).powi(2)).abs() < 1e-9);
    assert!((p[P::YawInertia] - 2519.42).abs() < 0.01);
    // Default tyre class "touring": 9.5 and 12.5 N/rad per N of axle load.
    let (cf, cr) = effective_cornering_stiffness(&p);
    let (ffz, frz) = (1500.0 * G * 0.6, 1500.0 * G * 0.4);
    assert!((cf / ffz - 9.5).abs() < 1e-9 && (cr / frz - 12.5).abs() < 1e-9, "{} {}", cf / ffz, cr / frz);
    // Default EPS class "pinion" is the paper's map.
    let nominal = Params::nominal();
    for q in [P::AssistTMin, P::AssistTMax, P::AssistGain, P::RackMass] {
        assert_eq!(p[q], nominal[q], "{}", q.name());
    }
    // Provenance: given values say so, every other base parameter names its rule.
    let prov = |q: P| car.provenance.iter().find(|(r, _)| *r == q).map(|(_, s)| s.clone()).unwrap_or_else(|| panic!("{}", q.name()));
    assert_eq!(prov(P::Mass), "given");
    assert!(prov(P::YawInertia).contains("radius of gyration 0.48"));
    assert!(prov(P::PacejkaD).contains("tyre class touring"), "{}", prov(P::PacejkaD));
    assert!(prov(P::CorneringSlipRef).contains("default tyre class touring"), "{}", prov(P::CorneringSlipRef));
    // The touring class's peak friction (1.0) and the slip at which its Magic Formula's secant is
    // 9.5 /rad: 1.0 sin(1.7 atan(6.9 a)) / a = 9.5 at a = 0.07893 (tools/derived_check.py).
    assert!((p[P::PacejkaD] - 1.0).abs() < 1e-12);
    assert!((p[P::CorneringSlipRef] - 0.07893).abs() < 1e-5, "{}", p[P::CorneringSlipRef]);
    assert!(prov(P::AssistGain).contains("default EPS class pinion"));
    assert!(prov(P::CgToFront).contains("60 %"));
    for d in PARAMS.iter().filter(|d| d.id.is_base()) {
        prov(d.id);
    }
    let json = car.preset.to_json();
    assert_eq!(json["provenance"]["parameters"]["mass"], "given");
}

#[test]
fn given_stiffnesses_inertia_and_classes_are_used_exactly() {
    let mut s = spec();
    s.cg = CgSpec::ToFront(1.2);
    s.yaw_inertia = Some(2600.0);
    s.tyre = Some(TyreSpec::Stiffness(95_000.0, 110_000.0));
    s.eps = Some(EpsClass::Rack);
    let car = s.build().unwrap();
    let p = car.preset.params;
    assert_eq!((p[P::CgToFront], p[P::YawInertia]), (1.2, 2600.0));
    assert!((p[P::CgToRear] - 1.5).abs() < 1e-12);
    let (cf, cr) = effective_cornering_stiffness(&p);
    assert!((cf - 95_000.0).abs() < 1e-6 && (cr - 110_000.0).abs() < 1e-6, "{cf} {cr}");
    assert_eq!((p[P::AssistTMin], p[P::AssistGain], p[P::RackMass]), (1.0, 12.0, 60.0));
    // Given, or derived from given figures alone (the ratio, the wheelbase's split, the stiffnesses).
    let mut given = car.given();
    given.sort();
    let mut want =
        vec![P::CgToFront, P::CgToRear, P::Mass, P::PinionRadius, P::YawInertia, P::PacejkaD, P::CorneringSlipRef, P::RearStiffnessRatio];
    want.sort();
    assert_eq!(given, want);
    // The paper's tyre class is the paper's tyre: neutral steer, nominal D.
    let mut s = spec();
    s.tyre = Some(TyreSpec::Class(TyreClass::Paper));
    let p = s.build().unwrap().preset.params;
    assert!((p[P::PacejkaD] - 0.9).abs() < 1e-12 && p[P::RearStiffnessRatio].abs() < 1e-12);
    assert!((p[P::CorneringSlipRef] - 0.1).abs() < 1e-9, "{}", p[P::CorneringSlipRef]);
}

#[test]
fn implausible_figures_are_refused_by_name() {
    let cases: [(fn(&mut CarSpec), &str); 4] = [
        (|s| s.mass_kg = -5.0, "--mass"),
        (|s| s.cg = CgSpec::FrontLoadPct(120.0), "--front-axle-load-pct"),
        (|s| s.tyre = Some(TyreSpec::Stiffness(1.0, 100_000.0)), "--cornering-stiffness-front"),
        (|s| s.yaw_inertia = Some(1.0), "--yaw-inertia"),
    ];
    for (f, name) in cases {
        let mut s = spec();
        f(&mut s);
        let e = s.build().unwrap_err().to_string();
        assert!(e.contains(name), "{e}");
    }
}

#[test]
fn the_command_writes_a_preset_that_loads_back_with_its_derived_quantities() {
    let dir = std::env::temp_dir().join(format!("steertune-car-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("rav4.json");
    let run = Command::new(env!("CARGO_BIN_EXE_steertune"))
        .args([
            "car",
            "--name",
            "rav4",
            "--mass",
            "1791.6",
            "--wheelbase",
            "2.65",
            "--front-axle-load-pct",
            "56",
            "--steering-ratio",
            "16.88",
        ])
        .args(["--tyre", "suv", "--eps", "rack", "--json", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let v: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let k = v["derived"]["understeer_gradient_deg_per_g"].as_f64().unwrap();
    assert!(k > 0.5 && k < 5.0, "{k}");
    assert_eq!(v["derived"]["at_speeds"].as_array().unwrap().len(), 3);
    let (p, _) = Preset::load(&out).unwrap();
    assert!((p.params.steering_ratio() - 16.88).abs() < 1e-9);
    let bundled = Preset::resolve("rav4-2017-datasheet").unwrap().0;
    assert_eq!(p.params, bundled.params);
    let bad = Command::new(env!("CARGO_BIN_EXE_steertune"))
        .args([
            "car",
            "--name",
            "x",
            "--mass",
            "1500",
            "--wheelbase",
            "2.6",
            "--cg-to-front",
            "1.1",
            "--steering-ratio",
            "15",
            "--tyre",
            "slick",
        ])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--tyre slick: unknown tyre class"));
    let _ = std::fs::remove_dir_all(&dir);
}
