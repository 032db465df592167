//! Quantities engineers use, derived from any parameter set (docs/MODEL.md §5.7): the steady
//! state and the yaw mode of the car the model simulates, torsion bar and assist included.
//!
//! With axle cornering stiffnesses Cf, Cr (eq. 8, including the `axle_balance` effect), mass m, yaw
//! inertia Iz, lf, lr, L = lf + lr, forward speed u, road-wheel angle delta, steering ratio
//! i = Larm/Rs (steering-wheel angle per road-wheel angle):
//!
//! - on-centre understeer gradient at the road wheels K = m (lr Cr - lf Cf) / (L Cf Cr), rad per
//!   m/s^2, in steady state delta = L/R + K ay (Gillespie, *Fundamentals of Vehicle Dynamics*,
//!   eq. 6-15, there with the axle loads Wf/Cf - Wr/Cr, the same expression); in deg/g: K g 180/pi;
//! - the steady state at a lateral acceleration ay ([`steady_state`], eqs. 9-23 with every
//!   derivative zero, the tyre law as simulated): the axle forces Ffy = m ay lr/L, Fry = m ay lf/L,
//!   their slips from the tyre law, delta = L ay/u^2 + alpha_f - alpha_r, the rack force
//!   Fr = Talign/Larm (eqs. 21-23, `pneumatic_trail` included), the torsion torque Ts from
//!   Ts + Tassist(Ts) = Rs Fr (the root of `Steering::rigid_torsion`, the assist at its operating
//!   torque and speed), and the steering-wheel angle theta = i delta + Ts/ks (the torsion bar
//!   twists by Ts/ks; the rack does not move at rest);
//! - the steady-state gains are the secants ay/theta and r/theta = ay/(u theta) of that state at
//!   [`TORQUE_GRADIENT_AT_G`] (the on-centre range of lane keeping and of a lane change's start),
//!   so they are what a constant-steer replay of the model gives there; the steering-wheel
//!   understeer is (theta/i - L ay/u^2)/ay (the road-wheel-equivalent gradient of the steering
//!   wheel angle: K plus the torsion bar's twist per g over i), which depends on the speed
//!   through the lift torque;
//! - the characteristic speed is the speed of the largest yaw-rate gain r/theta (for the linear
//!   rigid car sqrt(L/K), Gillespie eq. 6-17), searched up to [`SPEED_SEARCH_KMH`]; the critical
//!   speed (an oversteering car) the speed above which the yaw mode is unstable;
//! - the yaw mode: the eigenvalues of the model linearised about that steady state (vy, r, the
//!   rack and the relaxed slips; numerical Jacobian of `Model::derivatives`), the pair of smallest
//!   magnitude: wn^2 = lambda1 lambda2, 2 zeta wn = -(lambda1 + lambda2). For the rigid linear car
//!   this is s^2 + 2 zeta wn s + wn^2 with 2 zeta wn = (Cf + Cr)/(m u) + (lf^2 Cf + lr^2 Cr)/(Iz u)
//!   and wn^2 = Cf Cr L^2 (1 + K u^2/L) / (m Iz u^2) (Milliken & Milliken, *Race Car Vehicle
//!   Dynamics*, ch. 5); the torsion bar's compliance lowers the front stiffness the car feels;
//! - the static torque gradient is the secant Ts/ay from 0 to `TORQUE_GRADIENT_AT_G` (the driver
//!   torque equals Ts at rest: no friction or inertia), and the overall steering ratio theta/delta.
//!
//! Relaxation, friction and the accelerometer effects do not enter a steady state.

use serde::Serialize;

use super::effects::pneumatic_trail;
use super::params::{Params, G, P};
use super::steering::Steering;
use super::tyre::effective_cornering_stiffness;
use super::vehicle::Vehicle;
use super::{ix, Input, Model, State, NX};

/// Speeds at which the speed-dependent quantities are reported by default, km/h.
pub const DEFAULT_SPEEDS_KMH: [f64; 3] = [30.0, 60.0, 90.0];

/// Lateral acceleration of the steady-state gains' and the static torque gradient's secants, g
/// (on centre, where lane keeping and the first part of a lane change happen); a car whose grip
/// ends below twice it is read at half its grip.
pub const TORQUE_GRADIENT_AT_G: f64 = 0.1;

/// Highest speed the characteristic and critical speeds are searched to, km/h: beyond it a car
/// is called neutral at the steering wheel.
pub const SPEED_SEARCH_KMH: f64 = 400.0;

/// Below this |understeer gradient| (deg/g) a car is called neutral steer.
pub const NEUTRAL_DEG_PER_G: f64 = 0.01;

/// The quantities that do not depend on speed, and those at chosen speeds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Derived {
    /// Kinematic steering ratio Larm/Rs (steering-wheel angle per road-wheel angle).
    pub steering_ratio: f64,
    pub wheelbase_m: f64,
    /// Share of the static weight on the front axle, %.
    pub front_axle_load_pct: f64,
    /// Axle cornering stiffnesses, N/rad.
    pub cornering_stiffness_front_npr: f64,
    pub cornering_stiffness_rear_npr: f64,
    /// On-centre understeer gradient K at the road wheels, rad per m/s^2, and deg/g.
    pub understeer_gradient_rad_per_mps2: f64,
    pub understeer_gradient_deg_per_g: f64,
    /// Speed of the largest yaw-rate gain per steering-wheel angle, km/h (None: the gain still
    /// rises at `SPEED_SEARCH_KMH`, or the car oversteers).
    pub characteristic_speed_kmh: Option<f64>,
    /// Speed above which the yaw mode is unstable (an oversteering car), km/h (None below
    /// `SPEED_SEARCH_KMH`).
    pub critical_speed_kmh: Option<f64>,
    /// Iz / (m lf lr) (about 0.8-1.1 for passenger cars; 1 decouples the axles' responses).
    pub dynamic_index: f64,
    /// The lateral acceleration the tyres can carry, g: Dpac with `tyre_saturation` (None: the
    /// paper's linear tyre has no limit).
    pub grip_limit_g: Option<f64>,
    pub at_speeds: Vec<AtSpeed>,
}

/// The speed-dependent quantities at one speed, at the steady state of `operating_point_g`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AtSpeed {
    pub speed_kmh: f64,
    /// The steady lateral acceleration the secants are taken at, g.
    pub operating_point_g: f64,
    /// Steady-state yaw rate per steering-wheel angle, 1/s (deg/s per deg), torsion bar included.
    pub yaw_rate_gain_per_s: f64,
    /// Steady-state lateral acceleration per 100 deg of steering-wheel angle, g (the paper's unit).
    pub lat_acc_gain_g_per_100deg: f64,
    /// Understeer gradient of the steering-wheel angle over the steering ratio, deg/g: the
    /// road-wheel gradient plus the torsion bar's twist.
    pub steering_wheel_understeer_deg_per_g: f64,
    /// Undamped natural frequency of the yaw mode, Hz, and its damping ratio (None: no stable
    /// mode, above the critical speed).
    pub yaw_natural_frequency_hz: Option<f64>,
    pub yaw_damping_ratio: Option<f64>,
    /// Static driver torque per lateral acceleration, secant from 0 to the operating point, Nm/g.
    pub torque_gradient_nm_per_g: f64,
    /// Steering-wheel angle per road-wheel angle at that point, with the torsion bar's twist.
    pub overall_steering_ratio: f64,
}

/// On-centre understeer gradient at the road wheels K, rad per m/s^2.
pub fn understeer_gradient(p: &Params) -> f64 {
    let (cf, cr) = effective_cornering_stiffness(p);
    let (lf, lr) = (p[P::CgToFront], p[P::CgToRear]);
    p[P::Mass] * (lr * cr - lf * cf) / (p.wheelbase() * cf * cr)
}

/// The car driving a steady circle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SteadyState {
    /// Steering-wheel angle, road-wheel angle, rad.
    pub theta: f64,
    pub delta: f64,
    /// Torsion-bar torque, N m.
    pub torsion: f64,
    /// Yaw rate, rad/s, and lateral velocity, m/s.
    pub yaw_rate: f64,
    pub vy: f64,
    /// Front and rear slip angles, rad.
    pub alpha_f: f64,
    pub alpha_r: f64,
}

/// The steady state at the lateral acceleration `ay` (m/s^2) and speed `u` (m/s), the tyres as
/// simulated at their static loads; None when the tyres cannot carry it (`tyre_saturation`).
pub fn steady_state(p: &Params, u: f64, ay: f64) -> Option<SteadyState> {
    let veh = Vehicle::new(p);
    let st = Steering::new(p);
    let l = p.wheelbase();
    let (m, lf, lr) = (p[P::Mass], p[P::CgToFront], p[P::CgToRear]);
    let alpha_f = veh.front.slip_for(m * ay * lr / l)?;
    let alpha_r = veh.rear.slip_for(m * ay * lf / l)?;
    let r = ay / u;
    let delta = l * r / u + alpha_f - alpha_r;
    let (ffy, _, ffz) = veh.forces(alpha_f, alpha_r, 0.0);
    let tau = if st.tp != 0.0 { pneumatic_trail::remaining(veh.front_sliding(alpha_f, 0.0)) } else { 1.0 };
    let torsion = st.rigid_torsion(st.rs * st.rack_force(ffy, ffz, delta, tau), u);
    Some(SteadyState {
        theta: st.larm / st.rs * delta + torsion / st.ks,
        delta,
        torsion,
        yaw_rate: r,
        vy: lr * r - u * alpha_r,
        alpha_f,
        alpha_r,
    })
}

/// The operating point of the secants, m/s^2: `TORQUE_GRADIENT_AT_G`, or half the grip limit
/// when that is lower.
fn operating_point(p: &Params) -> f64 {
    let grip = if p[P::Saturation] != 0.0 { p[P::PacejkaD] } else { f64::INFINITY };
    TORQUE_GRADIENT_AT_G.min(0.5 * grip) * G
}

/// Yaw mode at speed u (m/s) about the steady state at `ay` (m/s^2): (natural frequency rad/s,
/// damping ratio) of the model's linearisation, None when it is unstable or cannot be solved.
pub fn yaw_mode_at(p: &Params, u: f64, ay: f64) -> Option<(f64, f64)> {
    if !(u.is_finite() && u > 0.0 && ay.is_finite()) {
        return None;
    }
    let model = Model::new(p).ok()?;
    let ss = steady_state(p, u, ay)?;
    let mut x: State = [0.0; NX];
    x[ix::VY] = ss.vy;
    x[ix::R] = ss.yaw_rate;
    x[ix::XR] = ss.delta * model.steering.larm;
    x[ix::ALPHA_F] = ss.alpha_f;
    x[ix::ALPHA_R] = ss.alpha_r;
    let input = Input { theta: ss.theta, vx: u, ..Input::default() };
    let mut states = vec![ix::VY, ix::R, ix::XR, ix::XR_DOT];
    if p[P::RelaxationLength] > 0.0 {
        states.extend([ix::ALPHA_F, ix::ALPHA_R]);
    }
    let n = states.len();
    let mut jac = nalgebra::DMatrix::zeros(n, n);
    for (j, &sj) in states.iter().enumerate() {
        let h = 1e-6 * (1.0 + x[sj].abs());
        let (mut xp, mut xm) = (x, x);
        xp[sj] += h;
        xm[sj] -= h;
        let (fp, fm) = (model.derivatives(&xp, &input), model.derivatives(&xm, &input));
        for (i, &si) in states.iter().enumerate() {
            jac[(i, j)] = (fp[si] - fm[si]) / (2.0 * h);
        }
    }
    // nalgebra's Schur iteration never ends on a non-finite matrix (a NaN speed): bounded here.
    if jac.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let schur = nalgebra::linalg::Schur::try_new(jac, f64::EPSILON, 10_000)?;
    let mut eig: Vec<nalgebra::Complex<f64>> = schur.complex_eigenvalues().iter().copied().collect();
    eig.sort_by(|a, b| a.norm().total_cmp(&b.norm()));
    let (a, b) = (eig.first()?, eig.get(1)?);
    let wn2 = (a * b).re;
    let two_zeta_wn = -(a + b).re;
    (wn2 > 0.0 && two_zeta_wn > 0.0 && a.re < 0.0 && b.re < 0.0).then(|| (wn2.sqrt(), two_zeta_wn / (2.0 * wn2.sqrt())))
}

/// Yaw mode at speed u (m/s) at the operating point of the secants.
pub fn yaw_mode(p: &Params, u: f64) -> Option<(f64, f64)> {
    yaw_mode_at(p, u, operating_point(p))
}

/// Static torsion torque Ts (Nm) and road-wheel angle (rad) at a steady lateral acceleration ay
/// (m/s^2) and speed u (m/s); None beyond the tyres' grip.
pub fn static_steering(p: &Params, u: f64, ay: f64) -> Option<(f64, f64)> {
    steady_state(p, u, ay).map(|s| (s.torsion, s.delta))
}

/// Steady-state yaw rate per steering-wheel angle at speed u (m/s), 1/s, at the operating point.
fn yaw_rate_gain(p: &Params, u: f64, ay: f64) -> f64 {
    steady_state(p, u, ay).map_or(f64::NAN, |s| s.yaw_rate / s.theta)
}

/// The speed of the largest yaw-rate gain, m/s, by golden-section search over 5 m/s ..
/// `SPEED_SEARCH_KMH` (the gain of an understeering car has one maximum); None when the largest
/// is at the upper end.
fn characteristic_speed(p: &Params, ay: f64) -> Option<f64> {
    let g = |u: f64| yaw_rate_gain(p, u, ay);
    let top = SPEED_SEARCH_KMH / 3.6;
    let phi = 0.5 * (5f64.sqrt() - 1.0);
    let (mut a, mut b) = (5.0, top);
    let (mut c, mut d) = (b - phi * (b - a), a + phi * (b - a));
    let (mut gc, mut gd) = (g(c), g(d));
    for _ in 0..80 {
        if gc > gd {
            b = d;
            d = c;
            gd = gc;
            c = b - phi * (b - a);
            gc = g(c);
        } else {
            a = c;
            c = d;
            gc = gd;
            d = a + phi * (b - a);
            gd = g(d);
        }
    }
    let u = 0.5 * (a + b);
    (u < 0.99 * top && g(u) > g(top)).then_some(u)
}

/// The lowest speed at which the yaw mode is unstable, m/s, by bisection (None: stable up to
/// `SPEED_SEARCH_KMH`).
fn critical_speed(p: &Params, ay: f64) -> Option<f64> {
    let stable = |u: f64| yaw_mode_at(p, u, ay).is_some();
    let (mut lo, mut hi) = (5.0, SPEED_SEARCH_KMH / 3.6);
    if stable(hi) || !stable(lo) {
        return None;
    }
    for _ in 0..50 {
        let mid = 0.5 * (lo + hi);
        if stable(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(0.5 * (lo + hi))
}

/// Everything, at the given speeds (km/h).
pub fn derive(p: &Params, speeds_kmh: &[f64]) -> Derived {
    let (cf, cr) = effective_cornering_stiffness(p);
    let l = p.wheelbase();
    // Rounding leaves ~1e-19 on an exactly neutral car (the paper's equal stiffness per load).
    let k = Some(understeer_gradient(p)).filter(|k| k.abs() > 1e-12).unwrap_or(0.0);
    let ratio = p.steering_ratio();
    let deg = 180.0 / std::f64::consts::PI;
    let ay = operating_point(p);
    let critical = critical_speed(p, ay);
    let at_speeds = speeds_kmh
        .iter()
        .map(|&kmh| {
            let u = kmh / 3.6;
            let mode = yaw_mode_at(p, u, ay);
            let nan = SteadyState {
                theta: f64::NAN,
                delta: f64::NAN,
                torsion: f64::NAN,
                yaw_rate: f64::NAN,
                vy: 0.0,
                alpha_f: 0.0,
                alpha_r: 0.0,
            };
            let s = steady_state(p, u, ay).unwrap_or(nan);
            AtSpeed {
                speed_kmh: kmh,
                operating_point_g: ay / G,
                yaw_rate_gain_per_s: s.yaw_rate / s.theta,
                // g per rad of steering-wheel angle, then per 100 deg.
                lat_acc_gain_g_per_100deg: ay / s.theta / G * 100.0 / deg,
                steering_wheel_understeer_deg_per_g: (s.theta / ratio - l * ay / (u * u)) / ay * G * deg,
                yaw_natural_frequency_hz: mode.map(|(wn, _)| wn / (2.0 * std::f64::consts::PI)),
                yaw_damping_ratio: mode.map(|(_, z)| z),
                torque_gradient_nm_per_g: s.torsion / (ay / G),
                overall_steering_ratio: s.theta / s.delta,
            }
        })
        .collect();
    Derived {
        steering_ratio: ratio,
        wheelbase_m: l,
        front_axle_load_pct: 100.0 * p[P::CgToRear] / l,
        cornering_stiffness_front_npr: cf,
        cornering_stiffness_rear_npr: cr,
        understeer_gradient_rad_per_mps2: k,
        understeer_gradient_deg_per_g: k * G * deg,
        characteristic_speed_kmh: if critical.is_some() { None } else { characteristic_speed(p, ay).map(|u| u * 3.6) },
        critical_speed_kmh: critical.map(|u| u * 3.6),
        dynamic_index: p[P::YawInertia] / (p[P::Mass] * p[P::CgToFront] * p[P::CgToRear]),
        grip_limit_g: (p[P::Saturation] != 0.0).then_some(p[P::PacejkaD]),
        at_speeds,
    }
}

impl Derived {
    /// Plain-text lines for the CLI and reports.
    pub fn lines(&self) -> Vec<String> {
        let mut v = vec![
            format!(
                "steering ratio {:.2} (Larm/Rs), wheelbase {:.3} m, front axle load {:.1} %",
                self.steering_ratio, self.wheelbase_m, self.front_axle_load_pct
            ),
            format!(
                "cornering stiffness front {:.1} kN/rad, rear {:.1} kN/rad; dynamic index Iz/(m lf lr) {:.2}; {}",
                self.cornering_stiffness_front_npr / 1e3,
                self.cornering_stiffness_rear_npr / 1e3,
                self.dynamic_index,
                self.grip_limit_g.map_or("linear tyre (no grip limit)".to_string(), |g| format!("grip limit {g:.2} g"))
            ),
        ];
        let wheels = if self.understeer_gradient_deg_per_g.abs() < NEUTRAL_DEG_PER_G {
            "neutral steer at the road wheels".to_string()
        } else if self.understeer_gradient_deg_per_g > 0.0 {
            "understeer at the road wheels".to_string()
        } else {
            "oversteer at the road wheels".to_string()
        };
        let speed = match (self.characteristic_speed_kmh, self.critical_speed_kmh) {
            (_, Some(c)) => format!("critical speed {c:.0} km/h (oversteer)"),
            (Some(c), _) => format!("characteristic speed {c:.0} km/h"),
            _ => format!("no characteristic speed below {SPEED_SEARCH_KMH:.0} km/h"),
        };
        v.push(format!(
            "understeer gradient {:.2} deg/g ({:.5} rad/(m/s^2)) on centre, {wheels}; at the steering wheel {speed}",
            self.understeer_gradient_deg_per_g, self.understeer_gradient_rad_per_mps2
        ));
        for a in &self.at_speeds {
            let mode = match (a.yaw_natural_frequency_hz, a.yaw_damping_ratio) {
                (Some(f), Some(z)) => format!("yaw mode {f:.2} Hz, damping {z:.2}"),
                _ => "no stable yaw mode".to_string(),
            };
            v.push(format!(
                "at {:.0} km/h and {:.2} g: yaw-rate gain {:.3} 1/s, lat. acc. gain {:.3} g/100deg, steering-wheel understeer {:+.2} deg/g, {mode}, torque gradient {:.2} Nm/g, overall ratio {:.2}",
                a.speed_kmh,
                a.operating_point_g,
                a.yaw_rate_gain_per_s,
                a.lat_acc_gain_g_per_100deg,
                a.steering_wheel_understeer_deg_per_g,
                a.torque_gradient_nm_per_g,
                a.overall_steering_ratio
            ));
        }
        v
    }
}
#[cfg(test)]
mod tests {
    use super::*;

    /// A RAV4-like car: m 1791.6, L 2.65, lf 0.44 L, the paper's tyre (D 0.9) with 30 % more rear
    /// stiffness per load, ratio 16.88 (Rs = 0.1667 / 16.88).
    fn car() -> Params {
        Params::nominal()
            .with(P::Mass, 1791.6)
            .with(P::YawInertia, 2950.0)
            .with(P::CgToFront, 1.166)
            .with(P::CgToRear, 1.484)
            .with(P::RearStiffnessRatio, 0.3)
            .with(P::PinionRadius, 0.1667 / 16.88)
    }

    /// The same car with a torsion bar so stiff that it does not twist: the rigid single-track
    /// car of the textbooks.
    fn rigid() -> Params {
        car().with(P::TorsionBarStiffness, 1e7)
    }

    #[test]
    fn the_rigid_car_matches_the_hand_calculation() {
        // Hand calculation (tools/derived_check.py prints the same to 5 digits):
        // mu(0.1) = 0.770069, Ffz = 1791.6 9.81 1.484/2.65 = 9842.33 N, Frz = 7733.26 N,
        // Cf = 75 793 N/rad, Cr = 1.3 x 59 551 = 77 417 N/rad,
        // K = 1791.6 (1.484 77417 - 1.166 75793)/(2.65 75793 77417) = 0.0030548 rad/(m/s^2)
        //   = 1.7170 deg/g; u_ch = sqrt(2.65/0.0030548) = 29.45 m/s = 106.03 km/h.
        let d = derive(&rigid(), &[60.0]);
        assert!((d.cornering_stiffness_front_npr - 75_793.0).abs() < 2.0, "{}", d.cornering_stiffness_front_npr);
        assert!((d.cornering_stiffness_rear_npr - 77_417.0).abs() < 2.0, "{}", d.cornering_stiffness_rear_npr);
        assert!((d.understeer_gradient_rad_per_mps2 - 0.0030548).abs() < 2e-7, "{}", d.understeer_gradient_rad_per_mps2);
        assert!((d.understeer_gradient_deg_per_g - 1.7170).abs() < 2e-4, "{}", d.understeer_gradient_deg_per_g);
        // The lift torque still twists a 1e7 Nm/rad bar by a few microradians: 0.1 km/h.
        assert!((d.characteristic_speed_kmh.unwrap() - 106.03).abs() < 0.2, "{:?}", d.characteristic_speed_kmh);
        assert!(d.critical_speed_kmh.is_none());
        // At 60 km/h = 16.667 m/s: L + K u^2 = 2.65 + 0.84856 = 3.49856;
        // r/theta = 16.667/(3.49856 16.88) = 0.28222 1/s; ay/theta = 277.78/59.056 = 4.7036 m/s^2/rad
        //   = 0.83685 g/100deg.
        let a = &d.at_speeds[0];
        assert!((a.yaw_rate_gain_per_s - 0.28222).abs() < 2e-5, "{}", a.yaw_rate_gain_per_s);
        assert!((a.lat_acc_gain_g_per_100deg - 0.83685).abs() < 1e-4, "{}", a.lat_acc_gain_g_per_100deg);
        assert!((a.steering_wheel_understeer_deg_per_g - 1.7170).abs() < 1e-3, "{}", a.steering_wheel_understeer_deg_per_g);
        // wn^2 = Cf Cr L^2/(m Iz u^2) + (lr Cr - lf Cf)/Iz = 37.05 rad^2/s^2 -> 0.96881 Hz, zeta 0.87843
        // (tools/derived_check.py, also from numpy's eigenvalues of the (vy, r) state matrix).
        assert!((a.yaw_natural_frequency_hz.unwrap() - 0.96881).abs() < 2e-4, "{:?}", a.yaw_natural_frequency_hz);
        assert!((a.yaw_damping_ratio.unwrap() - 0.87843).abs() < 2e-4, "{:?}", a.yaw_damping_ratio);
    }

    #[test]
    fn the_compliant_car_matches_the_independent_calculation() {
        // tools/derived_check.py, "compliant car at 0.1 g": Ts from scipy's root of
        // Ts + 9 map(Ts) = Rs Fr, theta = i delta + Ts/ks; the yaw mode from the quasi-static rack
        // (the front stiffness the car feels through the twisting bar), which the model's full
        // linearisation must meet within the rack's own dynamics (0.5 %).
        let d = derive(&car(), &[60.0, 120.0]);
        for (a, (r_gain, ay_gain, sw, tg, f, z)) in d
            .at_speeds
            .iter()
            .zip([(0.27148, 0.80500, 1.9971, 14.0268, 0.9691, 0.8734), (0.29991, 1.77858, 1.9903, 13.6878, 0.6426, 0.6584)])
        {
            let rel = |x: f64, y: f64| (x / y - 1.0).abs();
            assert!(rel(a.yaw_rate_gain_per_s, r_gain) < 1e-4, "{} km/h: {}", a.speed_kmh, a.yaw_rate_gain_per_s);
            assert!(rel(a.lat_acc_gain_g_per_100deg, ay_gain) < 1e-4, "{}", a.lat_acc_gain_g_per_100deg);
            assert!((a.steering_wheel_understeer_deg_per_g - sw).abs() < 2e-3, "{}", a.steering_wheel_understeer_deg_per_g);
            assert!(rel(a.torque_gradient_nm_per_g, tg) < 1e-4, "{}", a.torque_gradient_nm_per_g);
            assert!(rel(a.yaw_natural_frequency_hz.unwrap(), f) < 5e-3, "{:?}", a.yaw_natural_frequency_hz);
            assert!(rel(a.yaw_damping_ratio.unwrap(), z) < 5e-3, "{:?}", a.yaw_damping_ratio);
        }
        // The twist adds steering-wheel understeer: 2.0 against 1.72 deg/g at the road wheels, so
        // the characteristic speed is lower than the rigid car's 106 km/h.
        assert!(d.characteristic_speed_kmh.unwrap() < 100.0, "{:?}", d.characteristic_speed_kmh);
    }

    #[test]
    fn the_yaw_rate_gain_peaks_at_the_characteristic_speed() {
        let p = car();
        let vch = derive(&p, &[]).characteristic_speed_kmh.unwrap();
        let g = |v: f64| derive(&p, &[v]).at_speeds[0].yaw_rate_gain_per_s;
        assert!(g(vch) > g(0.9 * vch) && g(vch) > g(1.1 * vch));
    }

    #[test]
    fn oversteer_has_a_critical_speed_and_no_yaw_mode_above_it() {
        let p = car().with(P::RearStiffnessRatio, -0.3);
        let d = derive(&p, &[]);
        let vcrit = d.critical_speed_kmh.expect("oversteer");
        assert!(d.characteristic_speed_kmh.is_none() && d.understeer_gradient_deg_per_g < 0.0);
        assert!(yaw_mode(&p, 0.9 * vcrit / 3.6).is_some());
        assert!(yaw_mode(&p, 1.1 * vcrit / 3.6).is_none());
    }

    #[test]
    fn the_paper_tyre_is_neutral_at_the_road_wheels_only() {
        // Equal stiffness per unit load: lf Cf = lr Cr exactly (MODEL.md §12, axle_balance).
        let d = derive(&Params::nominal(), &[60.0]);
        assert_eq!(d.understeer_gradient_rad_per_mps2, 0.0);
        assert!(d.lines()[2].contains("neutral steer at the road wheels"), "{}", d.lines()[2]);
        // The torsion bar twists with the aligning torque: the steering wheel understeers (issue
        // 35: 0.25-0.3 deg/g), so there is a characteristic speed, and no critical one.
        let sw = d.at_speeds[0].steering_wheel_understeer_deg_per_g;
        assert!((0.1..0.6).contains(&sw), "{sw}");
        assert!(d.characteristic_speed_kmh.is_some() && d.critical_speed_kmh.is_none());
    }

    #[test]
    fn a_nearly_neutral_rigid_car_has_no_characteristic_speed_to_print() {
        // k = 1e-6 with a rigid bar: sqrt(L/K) would be thousands of km/h (issue 35: "17320 km/h").
        let p = Params::nominal().with(P::RearStiffnessRatio, 1e-6).with(P::TorsionBarStiffness, 1e7).with(P::LiftLever, 0.0);
        let d = derive(&p, &[]);
        assert!(d.characteristic_speed_kmh.is_none(), "{:?}", d.characteristic_speed_kmh);
        assert!(d.lines()[2].contains("no characteristic speed below 400 km/h"), "{}", d.lines()[2]);
    }

    #[test]
    fn static_torque_without_assist_is_the_aligning_moment_through_the_pinion() {
        // Tmin far above the torque reached: no assist, Ts = Rs Fr exactly.
        let p = car().with(P::AssistTMin, 40.0).with(P::AssistTMax, 50.0);
        let u = 60.0 / 3.6;
        let ay = 0.1 * G;
        let (ts, delta) = static_steering(&p, u, ay).expect("the linear tyre carries any ay");
        // Ffy = 1791.6 0.981 1.484/2.65 = 984.23 N; delta = (2.65/277.78 + 0.0030548) 0.981 = 0.012355 rad;
        // Fr = (984.23 0.05 + 0.05 9842.33 sin 0.012355)/0.1667 = 331.68 N; Ts = Rs Fr = 3.2756 Nm.
        assert!((delta - 0.012355).abs() < 2e-6, "{delta}");
        assert!((ts - 3.2756).abs() < 1e-3, "{ts}");
        let a = &derive(&p, &[60.0]).at_speeds[0];
        assert!((a.torque_gradient_nm_per_g - 32.756).abs() < 0.01);
        // theta/delta = 16.88 + 3.2756/(170 0.012355) = 18.439.
        assert!((a.overall_steering_ratio - 18.439).abs() < 0.01, "{}", a.overall_steering_ratio);
        // With assist the driver torque is lower.
        let b = &derive(&car().with(P::AssistTMin, 0.2), &[60.0]).at_speeds[0];
        assert!(b.torque_gradient_nm_per_g < 0.8 * a.torque_gradient_nm_per_g);
    }
}
