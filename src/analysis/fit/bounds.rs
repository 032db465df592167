//! Where the fit searches: each base parameter within its physical range for road cars (from a
//! small city car to a large SUV or a light truck), not within a box around the start, so a start
//! far from the truth can still reach it; the user may tighten a range (`FitConfig::bounds`).
//! Parameters that are positive by nature are searched on the log scale (z = ln(p/p0)): a step is
//! then a factor, the Jacobian's scale does not depend on the start, and the 95 % interval
//! p exp(+-1.96 sd_z) can never cross zero (docs/MODEL.md §11). The ranges are declared with the
//! parameters (`model::param_def`, an effect's own file), so a new effect is bounded here unchanged.

use crate::model::P;

/// The physical search range of a parameter, declared with it (`ParamDef::search`), else its
/// admissible range.
pub fn physical_range(p: P) -> (f64, f64) {
    let d = p.def();
    d.search.unwrap_or((d.min, d.max))
}

/// Is a base parameter searched on the log scale (its physical range is positive)?
pub fn is_log_scale(p: P) -> bool {
    p.is_base() && physical_range(p).0 > 0.0
}

/// The search range: the user's (within the admissible range) or the physical one.
pub fn search_range(p: P, user: &[(P, f64, f64)]) -> (f64, f64) {
    let d = p.def();
    match user.iter().find(|(q, ..)| *q == p) {
        Some(&(_, lo, hi)) => (lo.max(d.min), hi.min(d.max)),
        None => physical_range(p),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Params, PARAMS};

    #[test]
    fn ranges_lie_inside_the_admissible_range_and_hold_the_paper_s_cars() {
        for d in PARAMS {
            let (lo, hi) = physical_range(d.id);
            assert!(d.min <= lo && lo < hi && hi <= d.max, "{}", d.name);
        }
        for name in ["paper-nominal", "paper-sim-b", "paper-x-car", "peugeot-3008-fit"] {
            let p: Params = crate::preset::Preset::resolve(name).unwrap().0.params;
            for d in PARAMS.iter().filter(|d| d.search.is_some() && d.id.is_base()) {
                let (lo, hi) = physical_range(d.id);
                assert!(p[d.id] >= lo && p[d.id] <= hi, "{name}: {} = {}", d.name, p[d.id]);
            }
        }
    }

    #[test]
    fn positive_quantities_are_log_scaled_signed_ones_not() {
        assert!(is_log_scale(P::YawInertia) && is_log_scale(P::PinionRadius) && is_log_scale(P::AssistGain));
        assert!(!is_log_scale(P::SteerTrail) && !is_log_scale(P::LiftLever) && !is_log_scale(P::FrictionTorque));
    }

    #[test]
    fn a_user_range_tightens_within_the_admissible_range() {
        assert_eq!(search_range(P::Mass, &[(P::Mass, 1700.0, 1900.0)]), (1700.0, 1900.0));
        assert_eq!(search_range(P::Mass, &[(P::Mass, -5.0, 1900.0)]), (P::Mass.def().min, 1900.0));
        assert_eq!(search_range(P::Mass, &[]), (500.0, 5000.0));
    }
}
