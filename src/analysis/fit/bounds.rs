//! Where the fit searches: each base parameter within its physical range for road cars (from a
//! small city car to a large SUV or a light truck), not within a box around the start, so a start
//! far from the truth can still reach it; the user may tighten a range (`FitConfig::bounds`).
//! Parameters that are positive by nature are searched on the log scale (z = ln(p/p0)): a step is
//! then a factor, the Jacobian's scale does not depend on the start, and the 95 % interval
//! p exp(+-1.96 sd_z) can never cross zero (docs/MODEL.md §11).

use crate::model::P;

/// Physical search range per base parameter, SI units, with the reason in a word.
pub const PHYSICAL_RANGES: &[(P, f64, f64)] = &[
    // City car to light truck, with occupants.
    (P::Mass, 500.0, 5000.0),
    // Iz = m k^2 with k from 0.8 to 2.5 m (k/L 0.35-0.6 over wheelbases 2.2-4 m).
    (P::YawInertia, 300.0, 20_000.0),
    (P::CgToFront, 0.4, 3.0),
    (P::CgToRear, 0.4, 3.0),
    (P::PacejkaB, 2.0, 30.0),
    (P::PacejkaC, 1.0, 2.5),
    // With the paper's B, C at 0.1 rad: 1.7 to 25 /rad per unit load (worn winter tyre to slick).
    (P::PacejkaD, 0.2, 3.0),
    (P::AssistTMin, 0.01, 6.0),
    (P::AssistTMax, 1.0, 40.0),
    (P::AssistGain, 0.05, 60.0),
    // Steering ratios 8-40 with the paper's 0.1667 m steering arm.
    (P::PinionRadius, 0.004, 0.021),
    (P::TorsionBarStiffness, 30.0, 10_000.0),
    (P::TorsionBarDamping, 1e-3, 5.0),
    (P::RackDamping, 1e-3, 1e5),
    (P::RackMass, 2.0, 500.0),
    (P::SteeringArm, 0.05, 0.5),
    (P::SteerTrail, -0.05, 0.2),
    (P::LiftLever, -0.2, 0.2),
];

/// The physical range of a parameter: the table above, else its declared admissible range.
pub fn physical_range(p: P) -> (f64, f64) {
    PHYSICAL_RANGES.iter().find(|(q, ..)| *q == p).map(|&(_, lo, hi)| (lo, hi)).unwrap_or((p.def().min, p.def().max))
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
        for &(p, lo, hi) in PHYSICAL_RANGES {
            let d = p.def();
            assert!(d.min <= lo && lo < hi && hi <= d.max, "{}", d.name);
            assert!(p.is_base(), "{}", d.name);
        }
        for name in ["paper-nominal", "paper-sim-b", "paper-x-car", "peugeot-3008-fit"] {
            let p: Params = crate::preset::Preset::resolve(name).unwrap().0.params;
            for d in PARAMS.iter().filter(|d| PHYSICAL_RANGES.iter().any(|(q, ..)| *q == d.id)) {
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
