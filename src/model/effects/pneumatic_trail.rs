//! `pneumatic_trail` (MODEL.md §5.1, §12): the part of the steer trail that the tyre's contact
//! patch makes falls with slip, so the aligning torque peaks and the steering goes light before
//! the lateral force reaches its peak, the limit cue a driver feels through the wheel (Pacejka,
//! *Tyre and Vehicle Dynamics*, 3rd ed., §3.2: the brush model's trail, eq. 3.40).
//!
//! Of the total trail Ltrail (eq. 22), tp is pneumatic. It keeps the share
//! tau(theta) = (1 - theta)^3 / (1 - theta + theta^2 / 3) of its value at the brush model's
//! sliding fraction theta = Cf |alpha_f| / (3 Dpac Ffz) (0 at no slip, 1 where the whole patch
//! slides) and is gone beyond full sliding:
//!
//!   Talign = Ffy [Ltrail - tp (1 - tau(theta))] + Tlift
//!
//! On the brush tyre the aligning torque Ffy tp tau then peaks at theta = 1/4, while the force
//! peaks at theta = 1. The model core (`Model::derivatives`) asks the vehicle for theta
//! (`Vehicle::front_sliding`) and the steering takes tau (`Steering::rack_force`).

use super::{EffectDef, Evidence, Signal, Signature, Slot};
use crate::model::param_def::{ParamDecl, P};

const SLOT: usize = Slot::pneumatic_trail as usize;

pub const PARAMS: &[ParamDecl] = &[ParamDecl {
    name: "pneumatic_trail",
    symbol: "tp",
    unit: "m",
    min: 0.0,
    max: 0.2,
    meaning: "Pneumatic part of the steer trail at no slip: it falls to zero as the front tyres slide, so the steering goes light before the car lets go (0: the trail stays constant).",
    lateral: false,
    fit_min: None,
    tunable: true,
    search: Some((0.0, 0.1)),
    alias: None,
    plausible: Some(|_| (0.0, 0.06, "a car tyre's pneumatic trail is 20-50 mm")),
}];

#[allow(non_upper_case_globals)]
impl P {
    pub const PneumaticTrail: P = P::of_effect(SLOT, 0);
}

pub const EFFECT: EffectDef = EffectDef {
    name: "pneumatic_trail",
    params: &[P::PneumaticTrail],
    typical: &[0.03],
    physics: "Talign = Ffy [Ltrail - tp (1 - tau)] + Tlift, tau = (1 - theta)^3/(1 - theta + theta^2/3), theta = Cf |alpha_f|/(3 Dpac Ffz) (0 beyond 1)",
    explanation: "The contact patch's share of the trail shrinks as the front tyres begin to slide: the aligning torque stops rising with the lateral acceleration and the steering goes light before the grip ends.",
    touches: &[Signal::Torque],
    calibration: false,
    measure: None,
    signature,
    companions: &[],
    start: None,
    validate: None,
};

/// The share of the pneumatic trail left at the sliding fraction `theta` (brush model):
/// (1 - theta)^3 / (1 - theta + theta^2/3) for theta < 1, 0 beyond.
#[inline]
pub fn remaining(theta: f64) -> f64 {
    if theta >= 1.0 {
        return 0.0;
    }
    let u = 1.0 - theta;
    u * u * u / (u + theta * theta * (1.0 / 3.0))
}

/// The torque residual regressed on -Td_sim |ay_sim| / max |ay_sim|: the first term of the
/// fall (1 - tau(theta) = 2 theta to first order, theta in proportion to the front force).
fn signature(f: &Evidence) -> Signature {
    let amax = f.ay_sim.iter().flat_map(|v| v.iter()).fold(0.0f64, |m, v| m.max(v.abs())).max(1e-9);
    let xs: Vec<Vec<f64>> = f.td_sim.iter().zip(&f.ay_sim).map(|(t, a)| t.iter().zip(a).map(|(t, a)| -t * a.abs() / amax).collect()).collect();
    let (c, r) = f.regress_td(&xs);
    Signature {
        present: format!(
            "at the peaks the measured torque falls {:.1} % short of the model's, more so the larger the lateral acceleration (correlation {r:.2}): the trail shrinks as the front tyres slide",
            100.0 * c
        ),
        absent: format!("the torque does not fall short of the model's at the peaks ({:+.1} %, correlation {r:.2})", 100.0 * c),
        agrees: c > 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_trail_falls_from_full_to_nothing_and_the_torque_peaks_at_a_quarter() {
        assert_eq!(remaining(0.0), 1.0);
        assert_eq!(remaining(1.0), 0.0);
        assert_eq!(remaining(2.0), 0.0);
        // Hand calculation at theta = 0.5: 0.125 / (0.5 + 0.08333) = 0.21429.
        assert!((remaining(0.5) - 0.214_286).abs() < 1e-6);
        // The brush model's aligning torque 3 theta (1 - theta + theta^2/3) tau(theta) =
        // 3 theta (1 - theta)^3 peaks at theta = 1/4.
        let mz = |t: f64| 3.0 * t * (1.0 - t + t * t / 3.0) * remaining(t);
        let best = (1..1000).map(|i| i as f64 / 1000.0).max_by(|a, b| mz(*a).total_cmp(&mz(*b))).unwrap();
        assert!((best - 0.25).abs() < 1.5e-3, "{best}");
    }
}
