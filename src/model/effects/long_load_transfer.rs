//! `long_load_transfer` (MODEL.md §12.1): the longitudinal acceleration moves load between the
//! axles, Ffz = m g lr/L - m ax h/L, Frz = m g lf/L + m ax h/L, and each axle's tyre follows its
//! load: the cornering stiffness as (Fz/Fz0)^n (a declared load sensitivity, [`LOAD_EXPONENT`]) and,
//! with `tyre_saturation`, the peak force in proportion to Fz. The vehicle (`vehicle::Vehicle::forces`)
//! calls [`LoadTransfer::factors`] and [`LoadTransfer::stiffness_factor`], and the tyre law
//! (`tyre::AxleTyre::force_at_load`) scales the stiffness and the peak; the replay takes ax from
//! the longitudinal accelerometer, else from the speed with [`longitudinal_accel`].
//!
//! The outputs see the transfer through n h (the stiffness change n dlambda), so the fitted
//! height is an *effective* one: the true height when the tyre's load sensitivity n
//! (`tyre_load_sensitivity`) is right, n_true h / n otherwise.
//!
//! ax is an input, not a state: the single-track model's forward speed is given (MODEL.md §4), so
//! its derivative is too. The closed loop drives at a constant speed (ax = 0) and the FMU has no
//! ax input (it uses 0), so there the effect is inert.

use super::{EffectDef, Evidence, Signal, Signature, Slot};
use crate::model::param_def::{ParamDecl, G, P};
use crate::signal::butterworth;

const SLOT: usize = Slot::long_load_transfer as usize;

pub const PARAMS: &[ParamDecl] = &[ParamDecl {
    name: "effective_cg_height",
    symbol: "h_eff",
    unit: "m",
    min: 0.0,
    max: 1.5,
    meaning: "Effective height of the centre of gravity for longitudinal load transfer m ax h / L between the axles (0: none): the outputs see n h, so with the tyre's load sensitivity n = tyre_load_sensitivity it is the true height when n is right, n_true h / n otherwise (slicks, downforce, a lagging speed lower it).",
    lateral: true,
    fit_min: None,
    tunable: false,
    search: None,
    alias: Some("cg_height"),
    plausible: Some(|_| (0.2, 0.8, "a car's centre of gravity is 0.25-0.35 m up on a race car, 0.45-0.7 m on a road car or SUV")),
}];

#[allow(non_upper_case_globals)]
impl P {
    pub const EffectiveCgHeight: P = P::of_effect(SLOT, 0);
}

pub const EFFECT: EffectDef = EffectDef {
    name: "long_load_transfer",
    params: &[P::EffectiveCgHeight],
    typical: &[0.55],
    physics: "Ffz = m g lr/L - m ax h/L, Frz = m g lf/L + m ax h/L, ax = the longitudinal accelerometer (else dvx/dt); per axle C = C0 (Fz/Fz0)^n and (with tyre_saturation) peak force in proportion to Fz",
    explanation: "Braking moves load onto the front axle and accelerating onto the rear: braking into a corner the front tyres grip more and the rear less, so the car turns in more sharply (more lateral acceleration and yaw for the same steering); accelerating out of it, less.",
    touches: &[Signal::LatAcc, Signal::Torque],
    calibration: false,
    measure: None,
    signature,
    companions: &[],
    start: None,
    validate: None,
};

/// The load sensitivity n of the paper's nominal tyre and of the data-sheet cars,
/// C = C0 (Fz/Fz0)^n (choice, MODEL.md §12.1): the elasticity (1 - x^2)/(1 + x^2) of Pacejka's
/// C = c1 sin(2 atan(Fz/c2)) at a static load x = 0.42 of the load of greatest stiffness. With
/// n < 1 a transfer lowers the sum Cf + Cr (the axle that gains load gains less stiffness than
/// the other loses), as on real tyres; n = 1 would only move stiffness between the axles. The
/// model reads it from `tyre_load_sensitivity`; the effective height is reported at this n.
pub const LOAD_EXPONENT: f64 = 0.7;

/// Smallest axle load, as a fraction of its static load: below it the axle is treated as at it
/// (the wheels would be lifting, where the model does not hold anyway).
pub const MIN_LOAD_FRACTION: f64 = 0.05;

/// Cut-off of the zero-phase low-pass the speed goes through before it is differentiated into ax,
/// Hz (choice): a car body pitches at 1-2 Hz, so the axle loads follow ax no faster; it also
/// removes the steps of a 10 Hz GPS speed held by a 100 Hz logger (a step of 0.1 s would read
/// as spikes of ax).
pub const ACCEL_SMOOTHING_HZ: f64 = 2.0;

/// Axle normal loads with the transfer, N: (m g lr - m ax h)/L and (m g lf + m ax h)/L.
pub fn axle_loads(m: f64, lf: f64, lr: f64, h: f64, ax: f64) -> (f64, f64) {
    let l = lf + lr;
    ((m * G * lr - m * ax * h) / l, (m * G * lf + m * ax * h) / l)
}

/// Each axle's load over its static load, as a function of ax, precomputed per parameter set.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoadTransfer {
    /// h / (g lr) and h / (g lf), s^2/m: lambda_f = 1 - ax h/(g lr), lambda_r = 1 + ax h/(g lf).
    front: f64,
    rear: f64,
    /// The tyre's load sensitivity n (`tyre_load_sensitivity`).
    n: f64,
}

impl LoadTransfer {
    /// `None` when the effect is off (h = 0).
    pub fn new(h: f64, lf: f64, lr: f64, n: f64) -> Option<Self> {
        (h != 0.0).then(|| LoadTransfer { front: h / (G * lr), rear: h / (G * lf), n })
    }

    /// The cornering stiffness over its static value at `lambda` times the static load,
    /// lambda^n (the tyre's load sensitivity).
    #[inline]
    pub fn stiffness_factor(&self, lambda: f64) -> f64 {
        lambda.powf(self.n)
    }

    /// (Ffz/Ffz0, Frz/Frz0) at a longitudinal acceleration ax (m/s^2), each at least
    /// [`MIN_LOAD_FRACTION`].
    #[inline]
    pub fn factors(&self, ax: f64) -> (f64, f64) {
        ((1.0 - ax * self.front).max(MIN_LOAD_FRACTION), (1.0 + ax * self.rear).max(MIN_LOAD_FRACTION))
    }
}

/// Longitudinal acceleration from a forward speed sampled at `fs` Hz, m/s^2: the speed through the
/// zero-phase Butterworth low-pass at [`ACCEL_SMOOTHING_HZ`] (MODEL.md §8.1), then central
/// differences (one-sided at the ends). Both the replay's input and the signature use it.
pub fn longitudinal_accel(speed: &[f64], fs: f64) -> Result<Vec<f64>, String> {
    let n = speed.len();
    if n < 2 {
        return Ok(vec![0.0; n]);
    }
    let v = if fs > 2.0 * ACCEL_SMOOTHING_HZ {
        butterworth::lowpass_zero_phase(speed, fs, ACCEL_SMOOTHING_HZ)
            .map_err(|e| format!("cannot smooth the speed at {ACCEL_SMOOTHING_HZ} Hz for the longitudinal acceleration: {e}"))?
    } else {
        speed.to_vec()
    };
    let mut a = vec![0.0; n];
    a[0] = (v[1] - v[0]) * fs;
    a[n - 1] = (v[n - 1] - v[n - 2]) * fs;
    for i in 1..n - 1 {
        a[i] = (v[i + 1] - v[i - 1]) * 0.5 * fs;
    }
    Ok(a)
}

/// Smallest |ax| counted as braking or accelerating in the signature, m/s^2 (0.1 g).
const AX_PHASE_MPS2: f64 = 0.1 * G;

/// The ay residual regressed on -ax ay_sim / g (the first-order change of the lateral response
/// when load moves forward), and the ay residual per simulated ay while braking against while
/// accelerating (beyond 0.1 g): braking raises the response, accelerating lowers it.
fn signature(f: &Evidence) -> Signature {
    let ax: Vec<Vec<f64>> = f
        .speed
        .iter()
        .zip(&f.dt)
        .map(|(v, &h)| {
            let mps: Vec<f64> = v.iter().map(|x| x / 3.6).collect();
            longitudinal_accel(&mps, 1.0 / h).unwrap_or_else(|_| vec![0.0; mps.len()])
        })
        .collect();
    let xs: Vec<Vec<f64>> = ax.iter().zip(&f.ay_sim).map(|(a, y)| a.iter().zip(y).map(|(a, y)| -a * y / G).collect()).collect();
    let (c, r) = f.regress_ay(&xs);
    // Gain of the ay residual on ay_sim over the braking and the accelerating samples.
    let phase = |braking: bool| {
        let (mut sxy, mut sxx) = (0.0, 0.0);
        for ((a, y), r) in ax.iter().zip(&f.ay_sim).zip(&f.ay_res) {
            for ((&a, &y), &r) in a.iter().zip(y).zip(r) {
                if (braking && a <= -AX_PHASE_MPS2) || (!braking && a >= AX_PHASE_MPS2) {
                    sxy += y * r;
                    sxx += y * y;
                }
            }
        }
        (sxx > 0.0).then(|| sxy / sxx)
    };
    let (brake, accel) = (phase(true), phase(false));
    let pct = |g: Option<f64>| g.map_or("no such samples".to_string(), |g| format!("{:+.1} %", 100.0 * g));
    let trend = format!("braking {}, accelerating {} against the model", pct(brake), pct(accel));
    let agrees = c > 0.0 && matches!((brake, accel), (Some(b), Some(a)) if b > a);
    Signature {
        present: format!(
            "the measured lateral acceleration follows -ax ay ({:+.1} % per g of braking, correlation {r:.2}; {trend}): braking moves load onto the front axle and the car turns in more",
            100.0 * c
        ),
        absent: format!(
            "the lateral-acceleration residual does not rise with braking ({:+.1} % per g, correlation {r:.2}; {trend})",
            100.0 * c
        ),
        agrees,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axle_loads_match_a_hand_calculation() {
        // m = 1300 kg, lf = 1.04 m, lr = 1.56 m (L = 2.6 m), h = 0.55 m, braking at 0.5 g:
        // static 1300 * 9.81 * 1.56 / 2.6 = 7651.8 N front, 1300 * 9.81 * 1.04 / 2.6 = 5101.2 N rear;
        // transfer 1300 * 4.905 * 0.55 / 2.6 = 1348.9 N forward.
        let ax = -0.5 * G;
        let (f, r) = axle_loads(1300.0, 1.04, 1.56, 0.55, ax);
        assert!((f - (7651.8 + 1348.9)).abs() < 0.2, "{f}");
        assert!((r - (5101.2 - 1348.9)).abs() < 0.2, "{r}");
        // The weight is carried in full.
        assert!((f + r - 1300.0 * G).abs() < 1e-9);
        // The load factors are the same loads over the static ones.
        let lt = LoadTransfer::new(0.55, 1.04, 1.56, LOAD_EXPONENT).expect("on");
        let (lf, lr) = lt.factors(ax);
        assert!((lf - 9000.7 / 7651.8).abs() < 1e-4 && (lr - 3752.3 / 5101.2).abs() < 1e-4, "{lf} {lr}");
        assert!(LoadTransfer::new(0.0, 1.04, 1.56, LOAD_EXPONENT).is_none());
        // Accelerating the other way; a huge deceleration leaves the rear at its floor.
        let (lf, lr) = lt.factors(0.3 * G);
        assert!(lf < 1.0 && lr > 1.0);
        assert_eq!(lt.factors(-5.0 * G).1, MIN_LOAD_FRACTION);
    }

    #[test]
    fn the_axle_follows_its_load_as_declared() {
        use crate::model::params::Params;
        use crate::model::tyre::AxleTyre;
        let lt = LoadTransfer::new(0.55, 1.04, 1.56, LOAD_EXPONENT).expect("on");
        // Linear tyre: C = C0 lambda^0.7; 1.2^0.7 = exp(0.7 ln 1.2) = exp(0.12763) = 1.13613.
        let lin = AxleTyre::new(50_000.0, 7_000.0, &Params::nominal());
        let s = lt.stiffness_factor(1.2);
        assert!((lin.force_at_load(0.02, 1.2, s) / (50_000.0 * 0.02) - 1.13613).abs() < 1e-4);
        // At the static load the loaded law is the static one.
        for kappa in [0.0, 0.5, 1.0] {
            let t = AxleTyre::new(50_000.0, 7_000.0, &Params::nominal().with(P::Saturation, kappa));
            for alpha in [-0.2, -0.01, 0.003, 0.05, 0.3] {
                assert!((t.force_at_load(alpha, 1.0, 1.0) - t.force(alpha)).abs() <= 1e-12 * t.force(alpha).abs(), "{kappa} {alpha}");
            }
        }
        // With saturation the on-centre slope is C0 lambda^n and the peak D Fz lambda, in
        // proportion to the load (0.9 x 7000 N x 1.3).
        let t = AxleTyre::new(50_000.0, 7_000.0, &Params::nominal().with(P::Saturation, 1.0));
        let lam = 1.3;
        let s = lt.stiffness_factor(lam);
        let a = 1e-6;
        assert!((t.force_at_load(a, lam, s) / (50_000.0 * a) / lam.powf(0.7) - 1.0).abs() < 1e-6);
        let peak = (1..20_000).map(|i| t.force_at_load(i as f64 * 5e-5, lam, s)).fold(0.0f64, f64::max);
        assert!((peak / (0.9 * 7_000.0 * lam) - 1.0).abs() < 1e-6, "{peak}");
        // A transfer lowers the sum of the static stiffnesses Cf + Cr (n < 1): 7651.8 N and
        // 5101.2 N front and rear, 1348.9 N moved forward.
        let (f0, r0): (f64, f64) = (7651.8, 5101.2);
        let sum = f0 * lt.stiffness_factor(1.0 + 1348.9 / f0) + r0 * lt.stiffness_factor(1.0 - 1348.9 / r0);
        assert!(sum < f0 + r0);
    }

    #[test]
    fn the_longitudinal_acceleration_is_the_smoothed_speed_s_slope() {
        // A speed falling at 5 m/s^2 for 2 s between two constant stretches, at 100 Hz: in the middle
        // of the ramp ax = -5 (the filter leaves a straight line as it is), far from it 0.
        let fs = 100.0;
        let v: Vec<f64> = (0..600)
            .map(|k| {
                let t = k as f64 / fs;
                20.0 - 5.0 * (t - 2.0).clamp(0.0, 2.0)
            })
            .collect();
        let a = longitudinal_accel(&v, fs).expect("ax");
        assert!((a[300] + 5.0).abs() < 0.01, "{}", a[300]);
        assert!(a[50].abs() < 0.01 && a[550].abs() < 0.01, "{} {}", a[50], a[550]);
        // The same speed held in 0.1 s steps (a 10 Hz GPS): ax stays within 0.3 m/s^2 of the ramp's
        // mid-ramp.
        let held: Vec<f64> = (0..600).map(|k| v[k - k % 10]).collect();
        let ah = longitudinal_accel(&held, fs).expect("ax");
        assert!((250..350).all(|k| (ah[k] + 5.0).abs() < 0.3), "{:?}", &ah[250..350]);
    }
}
