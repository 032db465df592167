//! `modelDescription.xml` of the FMI 2.0 co-simulation FMU, written from the variable table
//! (`interface.rs`) and a parameter set (their start values).
//!
//! The FMI 2.0 rules it keeps (checked in `tests/fmu_export.rs`): unique value references and
//! names; inputs `continuous` with a start value; outputs `continuous`, `initial="calculated"`, no
//! start, listed in `<Outputs>` and `<InitialUnknowns>`; parameters `fixed` or `tunable`,
//! `initial="exact"` with a start value; every unit used is declared in `<UnitDefinitions>`.

use std::fmt::Write;

use crate::export::interface::{self as iface, INPUTS, INPUT_START, OUTPUTS, UNITS};
use crate::model::{Params, PARAMS};

/// Log categories the FMU understands (`fmi2SetDebugLogging`).
pub const LOG_CATEGORIES: [(&str, &str); 3] = [
    ("logStatusError", "Errors: wrong calls, bad values, a diverged step."),
    ("logStatusWarning", "Warnings."),
    ("logCalls", "Every FMI call (when debug logging is on)."),
];

/// Default communication step of the description's `<DefaultExperiment>`: a 1 kHz force-feedback loop.
pub const DEFAULT_STEP_S: f64 = 1e-3;

/// What the description says about the FMU besides the variables.
pub struct DescriptionInfo<'a> {
    pub model_name: &'a str,
    pub description: &'a str,
    pub model_identifier: &'a str,
    pub guid: &'a str,
}

/// Escape text for an XML attribute value.
pub fn xml_escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&apos;"),
            c if (c as u32) < 0x20 => o.push(' '),
            c => o.push(c),
        }
    }
    o
}

/// A real number as xs:double (shortest text that reads back to the same value).
fn num(v: f64) -> String {
    format!("{v:?}")
}

/// The whole `modelDescription.xml`.
pub fn model_description(info: &DescriptionInfo, params: &Params) -> String {
    let e = xml_escape;
    let mut x = String::with_capacity(32 * 1024);
    let _ = writeln!(x, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        x,
        r#"<fmiModelDescription fmiVersion="2.0" modelName="{}" guid="{}" description="{}" author="SteerTune" version="{}" generationTool="SteerTune {}" variableNamingConvention="flat" numberOfEventIndicators="0">"#,
        e(info.model_name),
        e(info.guid),
        e(info.description),
        env!("CARGO_PKG_VERSION"),
        env!("CARGO_PKG_VERSION"),
    );
    let _ = writeln!(
        x,
        r#"  <CoSimulation modelIdentifier="{}" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>"#,
        e(info.model_identifier)
    );
    x.push_str("  <UnitDefinitions>\n");
    for u in &UNITS {
        let mut base = String::new();
        for (k, v) in [("kg", u.kg), ("m", u.m), ("s", u.s), ("rad", u.rad)] {
            if v != 0 {
                let _ = write!(base, r#" {k}="{v}""#);
            }
        }
        let _ = writeln!(x, r#"    <Unit name="{}"><BaseUnit{base}/></Unit>"#, e(u.name));
    }
    x.push_str("  </UnitDefinitions>\n  <LogCategories>\n");
    for (name, what) in LOG_CATEGORIES {
        let _ = writeln!(x, r#"    <Category name="{name}" description="{}"/>"#, e(what));
    }
    let _ = writeln!(x, "  </LogCategories>\n  <DefaultExperiment startTime=\"0\" stepSize=\"{}\"/>", num(DEFAULT_STEP_S));
    x.push_str("  <ModelVariables>\n");
    let mut index = 0usize;
    let mut output_indices = Vec::new();
    for (s, start) in INPUTS.iter().zip(INPUT_START) {
        index += 1;
        let _ = writeln!(
            x,
            r#"    <!-- {index} --><ScalarVariable name="{}" valueReference="{}" description="{}" causality="input" variability="continuous"><Real unit="{}" start="{}"/></ScalarVariable>"#,
            s.name,
            s.vr,
            e(s.description),
            s.unit,
            num(start)
        );
    }
    for s in &OUTPUTS {
        index += 1;
        output_indices.push(index);
        let _ = writeln!(
            x,
            r#"    <!-- {index} --><ScalarVariable name="{}" valueReference="{}" description="{}" causality="output" variability="continuous" initial="calculated"><Real unit="{}"/></ScalarVariable>"#,
            s.name,
            s.vr,
            e(s.description),
            s.unit
        );
    }
    for d in PARAMS {
        index += 1;
        let variability = if iface::is_tunable(d.id) { "tunable" } else { "fixed" };
        let unit = iface::param_unit(d).unwrap_or("1");
        let _ = writeln!(
            x,
            r#"    <!-- {index} --><ScalarVariable name="{}" valueReference="{}" description="{}" causality="parameter" variability="{variability}" initial="exact"><Real unit="{unit}" min="{}" max="{}" start="{}"/></ScalarVariable>"#,
            d.name,
            iface::param_vr(d.id),
            e(&iface::param_description(d)),
            num(d.min),
            num(d.max),
            num(params[d.id])
        );
    }
    x.push_str("  </ModelVariables>\n  <ModelStructure>\n    <Outputs>\n");
    for i in &output_indices {
        let _ = writeln!(x, r#"      <Unknown index="{i}"/>"#);
    }
    x.push_str("    </Outputs>\n    <InitialUnknowns>\n");
    for i in &output_indices {
        let _ = writeln!(x, r#"      <Unknown index="{i}"/>"#);
    }
    x.push_str("    </InitialUnknowns>\n  </ModelStructure>\n</fmiModelDescription>\n");
    x
}
