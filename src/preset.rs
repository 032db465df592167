//! Parameter presets (MODEL.md §14): JSON files with every parameter by its name in the parameter table (MODEL.md §2), SI units.
//!
//! `{"format": "steertune-preset", "version": 1, "name", "description", "parameters": {name: value},
//! "effects": {effect: {param: value}}, "provenance": {...}}`. Unknown names are errors; missing
//! base parameters take their nominal values and are listed in a warning; an effect left out is off.
//! The five presets of MODEL.md §2 ship in `presets/` and are also compiled into the binary, so a name
//! works from any directory.

use std::path::{Path, PathBuf};

use serde_json::{json, Map, Value};

use crate::data::atomic::atomic_write;
use crate::model::{EffectDef, Params, EFFECTS, P, PARAMS};

pub const FORMAT: &str = "steertune-preset";
pub const VERSION: u64 = 1;

/// The bundled presets, by name.
pub const BUNDLED: &[(&str, &str)] = &[
    ("paper-nominal", include_str!("../presets/paper-nominal.json")),
    ("paper-sim-a", include_str!("../presets/paper-sim-a.json")),
    ("paper-sim-b", include_str!("../presets/paper-sim-b.json")),
    ("paper-x-car", include_str!("../presets/paper-x-car.json")),
    ("peugeot-3008-fit", include_str!("../presets/peugeot-3008-fit.json")),
    ("rav4-2017-datasheet", include_str!("../presets/rav4-2017-datasheet.json")),
];

#[derive(Clone, Debug, PartialEq)]
pub struct Preset {
    pub name: String,
    pub description: String,
    pub params: Params,
    pub provenance: Map<String, Value>,
}

#[derive(Debug, thiserror::Error)]
pub enum PresetError {
    #[error("{file}: {message}")]
    Invalid { file: String, message: String },
    #[error("{file}: cannot read: {source}")]
    Io { file: String, source: std::io::Error },
    #[error("no preset named '{0}' (bundled: {1}); give a preset name or a path to a .json file")]
    NotFound(String, String),
}

/// Is a provenance entry a value the user gave (a data sheet's figure, or a value derived from one
/// alone: "given", "… (given)")? The default fit holds such values (`fit::free_set`).
pub fn is_given(provenance: &str) -> bool {
    let s = provenance.trim();
    s == "given" || s.ends_with("(given)")
}

impl Preset {
    /// The parameters whose provenance says the user gave them (`is_given`); empty for a preset
    /// without provenance.
    pub fn given(&self) -> Vec<P> {
        let Some(per) = self.provenance.get("parameters").and_then(Value::as_object) else { return Vec::new() };
        per.iter().filter(|(_, v)| v.as_str().is_some_and(is_given)).filter_map(|(k, _)| P::from_name(k)).collect()
    }

    pub fn new(name: &str, description: &str, params: Params) -> Self {
        Preset { name: name.into(), description: description.into(), params, provenance: Map::new() }
    }

    /// Parse a preset; returns it with warnings (missing parameters).
    pub fn parse(text: &str, file: &str) -> Result<(Preset, Vec<String>), PresetError> {
        let bad = |message: String| PresetError::Invalid { file: file.to_string(), message };
        let v: Value =
            serde_json::from_str(text).map_err(|e| bad(format!("line {}, column {}: not valid JSON ({e})", e.line(), e.column())))?;
        let obj = v.as_object().ok_or_else(|| bad("the top level must be a JSON object".into()))?;
        match obj.get("format").and_then(Value::as_str) {
            Some(FORMAT) => {}
            other => return Err(bad(format!("\"format\" must be \"{FORMAT}\" (found {other:?})"))),
        }
        match obj.get("version").and_then(Value::as_u64) {
            Some(VERSION) => {}
            other => return Err(bad(format!("\"version\" must be {VERSION} (found {other:?})"))),
        }
        let mut params = Params::nominal();
        let mut seen = Vec::new();
        let num = |name: &str, v: &Value| v.as_f64().ok_or_else(|| bad(format!("parameter {name} must be a number (found {v})")));
        if let Some(ps) = obj.get("parameters") {
            let ps = ps.as_object().ok_or_else(|| bad("\"parameters\" must be an object".into()))?;
            for (name, v) in ps {
                let p = P::from_name(name).filter(|p| p.is_base()).ok_or_else(|| {
                    let hint = if P::from_name(name).is_some() { " (it is an effect parameter: put it under \"effects\")" } else { "" };
                    bad(format!("unknown parameter '{name}'{hint}"))
                })?;
                params[p] = num(name, v)?;
                seen.push(p);
            }
        }
        if let Some(es) = obj.get("effects") {
            let es = es.as_object().ok_or_else(|| bad("\"effects\" must be an object".into()))?;
            for (ename, ev) in es {
                let e = EffectDef::by_name(ename).ok_or_else(|| {
                    bad(format!("unknown effect '{ename}' (known: {})", EFFECTS.iter().map(|e| e.name).collect::<Vec<_>>().join(", ")))
                })?;
                let ev = ev.as_object().ok_or_else(|| bad(format!("effect '{ename}' must be an object of parameters")))?;
                for (pname, v) in ev {
                    let p = P::from_name(pname).filter(|p| e.params.contains(p)).ok_or_else(|| {
                        bad(format!(
                            "effect '{ename}' has no parameter '{pname}' (it has: {})",
                            e.params.iter().map(|p| p.name()).collect::<Vec<_>>().join(", ")
                        ))
                    })?;
                    let x = num(pname, v)?;
                    if seen.contains(&p) && params[p] != x {
                        return Err(bad(format!("parameter {pname} is given twice with different values ({} and {x})", params[p])));
                    }
                    params[p] = x;
                }
            }
        }
        params.validate().map_err(|e| bad(e.to_string()))?;
        let missing: Vec<&str> =
            PARAMS.iter().filter(|d| d.id.is_base() && !seen.contains(&d.id) && d.id != P::SteeringWheelInertia).map(|d| d.name).collect();
        let mut warnings = Vec::new();
        if !missing.is_empty() {
            warnings.push(format!("{file}: {} parameter(s) not given, nominal values used: {}", missing.len(), missing.join(", ")));
        }
        let str_field = |k: &str| obj.get(k).and_then(Value::as_str).unwrap_or("").to_string();
        let provenance = obj.get("provenance").and_then(Value::as_object).cloned().unwrap_or_default();
        let name = Some(str_field("name")).filter(|s| !s.is_empty()).unwrap_or_else(|| file_stem(file));
        Ok((Preset { name, description: str_field("description"), params, provenance }, warnings))
    }

    pub fn to_json(&self) -> Value {
        let mut ps = Map::new();
        for d in PARAMS.iter().filter(|d| d.id.is_base()) {
            ps.insert(d.name.into(), json!(self.params[d.id]));
        }
        let mut es = Map::new();
        for e in crate::model::effects::all_effects().filter(|e| e.is_on(&self.params)) {
            let m: Map<String, Value> = e.params.iter().map(|&p| (p.name().to_string(), json!(self.params[p]))).collect();
            es.insert(e.name.into(), Value::Object(m));
        }
        // Derived quantities are written for the reader (engineers think in them); reading ignores them.
        let derived = crate::model::derived::derive(&self.params, &crate::model::derived::DEFAULT_SPEEDS_KMH);
        json!({"format": FORMAT, "version": VERSION, "name": self.name, "description": self.description,
               "parameters": ps, "effects": es, "provenance": self.provenance, "derived": derived})
    }

    /// Save atomically (a temporary file renamed over the target).
    pub fn save(&self, path: &Path) -> Result<(), PresetError> {
        let text = serde_json::to_string_pretty(&self.to_json()).expect("JSON of numbers and strings") + "\n";
        atomic_write(path, text.as_bytes()).map_err(|source| PresetError::Io { file: path.display().to_string(), source })
    }

    pub fn load(path: &Path) -> Result<(Preset, Vec<String>), PresetError> {
        let file = path.display().to_string();
        let text = crate::data::bounded::read_bounded_text(path, crate::data::bounded::MAX_JSON_BYTES, "a preset")
            .map_err(|source| PresetError::Io { file: file.clone(), source })?;
        Preset::parse(&text, &file)
    }

    /// A preset by bundled name, by name in `./presets/`, or by path.
    pub fn resolve(name_or_path: &str) -> Result<(Preset, Vec<String>), PresetError> {
        let path = PathBuf::from(name_or_path);
        if path.extension().is_some_and(|e| e == "json") || path.components().count() > 1 {
            return Preset::load(&path);
        }
        let local = Path::new("presets").join(format!("{name_or_path}.json"));
        if local.is_file() {
            return Preset::load(&local);
        }
        match BUNDLED.iter().find(|(n, _)| *n == name_or_path) {
            Some((n, text)) => Preset::parse(text, &format!("bundled preset {n}")),
            None if path.is_file() => Preset::load(&path),
            None => Err(PresetError::NotFound(name_or_path.into(), BUNDLED.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", "))),
        }
    }

    /// Flat table (parameter, symbol, value, unit) for porting to another simulator, as the paper's
    /// Table 7 X-Car column.
    pub fn flat_table_csv(&self) -> String {
        let mut s = String::from("parameter,symbol,value,unit,meaning\n");
        for d in PARAMS.iter().filter(|d| d.id.is_base() || self.params[d.id] != 0.0) {
            s.push_str(&format!("{},{},{},{},\"{}\"\n", d.name, d.symbol, self.params[d.id], d.unit, d.meaning.replace('"', "'")));
        }
        // The quantities engineers compare a simulator with, derived (docs/MODEL.md §4).
        let dq = crate::model::derived::derive(&self.params, &[60.0]);
        let at = &dq.at_speeds[0];
        for (name, v, unit, what) in [
            ("derived_steering_ratio", dq.steering_ratio, "-", "steering-wheel angle per road-wheel angle (Larm/Rs)"),
            ("derived_understeer_gradient", dq.understeer_gradient_deg_per_g, "deg/g", "understeer gradient (road-wheel angle)"),
            ("derived_cornering_stiffness_front", dq.cornering_stiffness_front_npr, "N/rad", "front axle cornering stiffness"),
            ("derived_cornering_stiffness_rear", dq.cornering_stiffness_rear_npr, "N/rad", "rear axle cornering stiffness"),
            ("derived_yaw_rate_gain_60kmh", at.yaw_rate_gain_per_s, "1/s", "steady-state yaw rate per steering-wheel angle at 60 km/h"),
            ("derived_yaw_frequency_60kmh", at.yaw_natural_frequency_hz.unwrap_or(f64::NAN), "Hz", "yaw natural frequency at 60 km/h"),
            ("derived_yaw_damping_60kmh", at.yaw_damping_ratio.unwrap_or(f64::NAN), "-", "yaw damping ratio at 60 km/h"),
        ] {
            s.push_str(&format!("{name},,{v},{unit},\"{what} (derived, not a model input)\"\n"));
        }
        // What was done, so the table says where its numbers came from.
        if !self.description.is_empty() {
            s.push_str(&format!("provenance,,,,\"{}\"\n", self.description.replace('"', "'")));
        }
        s
    }
}

/// Parameter changes of `params` from `base`, by name, as a preset's provenance records them:
/// percent ("+5.0 %"), or "a -> b unit" for a base of zero.
pub fn changes_from(params: &Params, base: &Params) -> Map<String, Value> {
    PARAMS
        .iter()
        .filter(|d| params[d.id] != base[d.id])
        .map(|d| {
            let (b, v) = (base[d.id], params[d.id]);
            let change = if b != 0.0 { json!(format!("{:+.1} %", 100.0 * (v - b) / b)) } else { json!(format!("{b} -> {v} {}", d.unit)) };
            (d.name.to_string(), change)
        })
        .collect()
}

fn file_stem(file: &str) -> String {
    Path::new(file).file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| file.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn changes_from_names_only_changed_parameters_in_percent_or_from_zero() {
        let base = Params::nominal();
        let mut p = base;
        p[P::Mass] = 1.05 * base[P::Mass]; // 1300 kg -> 1365 kg: +5 %
        p[P::FrictionTorque] = 0.3; // from the nominal 0
        let c = changes_from(&p, &base);
        assert_eq!(c.len(), 2, "{c:?}");
        assert_eq!(c["mass"], "+5.0 %");
        assert_eq!(c["friction_torque"], "0 -> 0.3 Nm");
        assert!(changes_from(&base, &base).is_empty());
    }
}
