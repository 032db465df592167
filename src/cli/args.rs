//! Arguments shared by the commands that build a model: the preset / `--effect` / `--set` group
//! (`ModelArgs`), the one `--effect` grammar, and the model they give (`preset::Preset::resolve`
//! plus the overrides).

use clap::Args;

use crate::analysis::fit::DEFAULT_FREE;
use crate::model::{EffectDef, Params, EFFECTS, P};
use crate::preset::Preset;

/// Parameter and effect overrides shared by every command that builds a model.
#[derive(Args, Debug, Clone, Default)]
pub struct ModelArgs {
    /// Preset name (see `steertune presets`) or path to a preset .json.
    #[arg(long, default_value = "paper-nominal")]
    pub preset: String,
    /// Switch an effect on: NAME:PARAM=VALUE (or NAME=VALUE for a one-parameter effect; `fit` and
    /// `diagnose` also take NAME alone, at its typical size, and `diagnose` counts it as part of
    /// the baseline, not a candidate). Repeatable.
    #[arg(long = "effect", value_name = "NAME[:PARAM=VALUE]")]
    pub effects: Vec<String>,
    /// Override any parameter: PARAM=VALUE (SI units). Repeatable.
    #[arg(long = "set", value_name = "PARAM=VALUE")]
    pub sets: Vec<String>,
}

/// One `--effect` value.
#[derive(Debug)]
pub enum EffectSpec {
    /// `NAME:PARAM=VALUE`, or `NAME=VALUE` for a one-parameter effect.
    Value(P, f64),
    /// `NAME` alone (fit and diagnose): the effect at its typical size.
    Typical(&'static EffectDef),
}

/// The one `--effect` grammar: `NAME:PARAM=VALUE`, `NAME=VALUE` (one-parameter effects) and, when
/// `name_only`, a bare `NAME`. Without `name_only` a value without `=` is refused.
pub fn parse_effect(spec: &str, name_only: bool) -> Result<EffectSpec, String> {
    let ctx = format!("--effect {spec}");
    let known = || EFFECTS.iter().map(|e| e.name).collect::<Vec<_>>().join(", ");
    let Some((lhs, value)) = spec.split_once('=') else {
        if !name_only {
            return Err(format!("{ctx}: expected NAME:PARAM=VALUE"));
        }
        let name = spec.trim();
        return EffectDef::by_name(name)
            .map(EffectSpec::Typical)
            .ok_or_else(|| format!("--effect {name}: unknown effect (known: {})", known()));
    };
    let (ename, pname) = match lhs.split_once(':') {
        Some((e, q)) => (e.trim(), Some(q.trim())),
        None => (lhs.trim(), None),
    };
    let e = EffectDef::by_name(ename).ok_or_else(|| format!("{ctx}: unknown effect '{ename}' (known: {})", known()))?;
    let id = match pname {
        Some(q) => *e.params.iter().find(|p| p.name() == q).ok_or_else(|| {
            format!(
                "{ctx}: effect {ename} has no parameter '{q}' (it has: {})",
                e.params.iter().map(|p| p.name()).collect::<Vec<_>>().join(", ")
            )
        })?,
        None if e.params.len() == 1 => e.params[0],
        None => return Err(format!("{ctx}: effect {ename} has several parameters; name one as {ename}:PARAM=VALUE")),
    };
    Ok(EffectSpec::Value(id, parse_number(value, &ctx)?))
}

/// Resolve a preset and apply `--effect` and `--set` overrides; warnings go to stderr.
pub fn build_params(a: &ModelArgs) -> Result<(Preset, Params), String> {
    resolve(a, false)
}

/// As [`build_params`], and `--effect NAME` switches an effect that is still off on at its typical
/// size (after `--set`): the start of `fit` and `diagnose`.
pub fn start_params(a: &ModelArgs) -> Result<(Preset, Params), String> {
    resolve(a, true)
}

fn resolve(a: &ModelArgs, name_only: bool) -> Result<(Preset, Params), String> {
    let (preset, warnings) = Preset::resolve(&a.preset).map_err(|e| e.to_string())?;
    for w in warnings {
        eprintln!("warning: {w}");
    }
    let mut p = preset.params;
    // Values, then --set, then bare names: the order their errors are reported in.
    let (values, names): (Vec<&String>, Vec<&String>) = a.effects.iter().partition(|s| !name_only || s.contains('='));
    for spec in values {
        if let EffectSpec::Value(id, v) = parse_effect(spec, name_only)? {
            p[id] = v;
        }
    }
    for spec in &a.sets {
        let (name, value) = spec.split_once('=').ok_or_else(|| format!("--set {spec}: expected PARAM=VALUE"))?;
        let id = P::from_name(name.trim()).ok_or_else(|| format!("--set {spec}: unknown parameter '{}'", name.trim()))?;
        p[id] = parse_number(value, &format!("--set {spec}"))?;
    }
    p.validate().map_err(|e| e.to_string())?;
    if names.is_empty() {
        return Ok((preset, p));
    }
    for spec in names {
        if let EffectSpec::Typical(e) = parse_effect(spec, true)? {
            if !e.is_on(&p) {
                for (&q, &t) in e.params.iter().zip(e.typical) {
                    p[q] = t;
                }
            }
        }
    }
    p.validate().map_err(|e| e.to_string())?;
    Ok((preset, p))
}

fn parse_number(s: &str, ctx: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(format!("{ctx}: '{}' is not a finite number", s.trim())),
    }
}

/// `--free` of fit and diagnose: parameter names, or the default free set when none is given.
pub fn free_set(names: &[String]) -> Result<Vec<P>, String> {
    if names.is_empty() {
        return Ok(DEFAULT_FREE.to_vec());
    }
    names
        .iter()
        .map(|n| {
            let n = n.trim();
            P::from_name(n).ok_or_else(|| format!("--free: unknown parameter '{n}' (see the parameter names of MODEL.md §2 and §12)"))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_effect_grammar() {
        assert!(
            matches!(parse_effect("column_friction:friction_torque=0.5", false), Ok(EffectSpec::Value(P::FrictionTorque, v)) if v == 0.5)
        );
        assert!(matches!(parse_effect("column_friction=0.5", false), Ok(EffectSpec::Value(P::FrictionTorque, _))));
        assert_eq!(parse_effect("column_friction", false).unwrap_err(), "--effect column_friction: expected NAME:PARAM=VALUE");
        assert!(matches!(parse_effect(" column_friction ", true), Ok(EffectSpec::Typical(e)) if e.name == "column_friction"));
        assert!(parse_effect("warp_drive", true).unwrap_err().starts_with("--effect warp_drive: unknown effect (known: "));
        assert!(parse_effect("column_friction:friction_torque=nan", true).unwrap_err().ends_with("'nan' is not a finite number"));
    }
}
