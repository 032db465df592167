//! Quantities engineers use, derived from any parameter set (docs/MODEL.md §3-§5): the linear
//! single-track model's steady state and yaw mode, and the static steering torque.
//!
//! With axle cornering stiffnesses Cf, Cr (eq. 8, including the `axle_balance` effect), mass m, yaw
//! inertia Iz, lf, lr, L = lf + lr, forward speed u, road-wheel angle delta, steering ratio
//! i = Larm/Rs (steering-wheel angle per road-wheel angle):
//!
//! - understeer gradient K = m (lr Cr - lf Cf) / (L Cf Cr), rad per m/s^2, in steady state
//!   delta = L/R + K ay (Gillespie, *Fundamentals of Vehicle Dynamics*, eq. 6-15, there with the
//!   axle loads Wf/Cf - Wr/Cr, the same expression); in deg/g: K g 180/pi;
//! - characteristic speed u_ch = sqrt(L/K) for K > 0 (the speed of the largest yaw-rate gain),
//!   critical speed u_crit = sqrt(-L/K) for K < 0 (the car is unstable above it) (Gillespie eqs.
//!   6-17, 6-19);
//! - steady-state gains per steering-wheel angle: r/theta = u / ((L + K u^2) i) and
//!   ay/theta = u^2 / ((L + K u^2) i) (Gillespie eqs. 6-20, 6-22 divided by the ratio);
//! - yaw mode: the two-state model in (vy, r) has the characteristic polynomial
//!   s^2 + 2 zeta wn s + wn^2 with 2 zeta wn = (Cf + Cr)/(m u) + (lf^2 Cf + lr^2 Cr)/(Iz u) and
//!   wn^2 = Cf Cr L^2 / (m Iz u^2) + (lr Cr - lf Cf)/Iz = Cf Cr L^2 (1 + K u^2/L) / (m Iz u^2)
//!   (Milliken & Milliken, *Race Car Vehicle Dynamics*, ch. 5; Mitschke & Wallentowitz); wn^2 <= 0
//!   (above the critical speed) has no oscillatory mode and is reported as none;
//! - static steering torque at a steady lateral acceleration ay (eqs. 16-23 with every derivative
//!   zero): the front force Ffy = m ay lr/L, the wheel angle delta = (L/u^2 + K) ay, the rack force
//!   Fr = (Ffy Ltrail + Llift Ffz sin delta)/Larm, and the torsion torque Ts solves
//!   Ts + Tassist(Ts) = Rs Fr (the same root as the kinematic limit, `Steering::rigid_torsion`);
//!   the driver torque is Ts (no friction or inertia at rest), and the gradient is the secant
//!   Ts/ay from 0 to `TORQUE_GRADIENT_AT_G`;
//! - overall steering ratio at that point: theta = i delta + Ts/ks (the torsion bar twists), so
//!   theta/delta = i + Ts/(ks delta) (larger than i: the compliance of the column).
//!
//! Tyre saturation, relaxation, friction and the accelerometer effects do not enter: these are the
//! linear, steady values the data-sheet quantities of a car are.

use serde::Serialize;

use super::params::{Params, G, P};
use super::steering::Steering;
use super::tyre::{axle_loads, effective_cornering_stiffness};

/// Speeds at which the speed-dependent quantities are reported by default, km/h.
pub const DEFAULT_SPEEDS_KMH: [f64; 3] = [30.0, 60.0, 90.0];

/// Lateral acceleration of the static torque gradient's secant, g (on centre, where lane keeping
/// and the first part of a lane change happen).
pub const TORQUE_GRADIENT_AT_G: f64 = 0.1;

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
    /// Understeer gradient K, road-wheel rad per m/s^2, and deg/g.
    pub understeer_gradient_rad_per_mps2: f64,
    pub understeer_gradient_deg_per_g: f64,
    /// sqrt(L/K) for an understeering car, km/h (None otherwise).
    pub characteristic_speed_kmh: Option<f64>,
    /// sqrt(-L/K) for an oversteering car, km/h (None otherwise).
    pub critical_speed_kmh: Option<f64>,
    /// Iz / (m lf lr) (about 0.8-1.1 for passenger cars; 1 decouples the axles' responses).
    pub dynamic_index: f64,
    pub at_speeds: Vec<AtSpeed>,
}

/// The speed-dependent quantities at one speed.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AtSpeed {
    pub speed_kmh: f64,
    /// Steady-state yaw rate per steering-wheel angle, 1/s (deg/s per deg).
    pub yaw_rate_gain_per_s: f64,
    /// Steady-state lateral acceleration per 100 deg of steering-wheel angle, g (the paper's unit).
    pub lat_acc_gain_g_per_100deg: f64,
    /// Undamped natural frequency of the yaw mode, Hz, and its damping ratio (None: no oscillatory
    /// mode, above the critical speed).
    pub yaw_natural_frequency_hz: Option<f64>,
    pub yaw_damping_ratio: Option<f64>,
    /// Static driver torque per lateral acceleration, secant from 0 to `TORQUE_GRADIENT_AT_G`, Nm/g.
    pub torque_gradient_nm_per_g: f64,
    /// Steering-wheel angle per road-wheel angle at that point, with the torsion bar's twist.
    pub overall_steering_ratio: f64,
}

/// Understeer gradient K, rad per m/s^2.
pub fn understeer_gradient(p: &Params) -> f64 {
    let (cf, cr) = effective_cornering_stiffness(p);
    let (lf, lr) = (p[P::CgToFront], p[P::CgToRear]);
    p[P::Mass] * (lr * cr - lf * cf) / (p.wheelbase() * cf * cr)
}

/// Yaw mode at speed u (m/s): (natural frequency rad/s, damping ratio), None without oscillation.
pub fn yaw_mode(p: &Params, u: f64) -> Option<(f64, f64)> {
    let (cf, cr) = effective_cornering_stiffness(p);
    let (m, iz, lf, lr) = (p[P::Mass], p[P::YawInertia], p[P::CgToFront], p[P::CgToRear]);
    let l = lf + lr;
    let wn2 = cf * cr * l * l / (m * iz * u * u) + (lr * cr - lf * cf) / iz;
    if !(wn2 > 0.0 && u > 0.0) {
        return None;
    }
    let wn = wn2.sqrt();
    let two_zeta_wn = (cf + cr) / (m * u) + (lf * lf * cf + lr * lr * cr) / (iz * u);
    Some((wn, two_zeta_wn / (2.0 * wn)))
}

/// Static torsion torque Ts (Nm) and road-wheel angle (rad) at a steady lateral acceleration ay
/// (m/s^2) and speed u (m/s).
pub fn static_steering(p: &Params, u: f64, ay: f64) -> (f64, f64) {
    let (ffz, _) = axle_loads(p);
    let ffy = p[P::Mass] * ay * p[P::CgToRear] / p.wheelbase();
    let delta = (p.wheelbase() / (u * u) + understeer_gradient(p)) * ay;
    let st = Steering::new(p);
    let ts = st.rigid_torsion(st.rs * st.rack_force(ffy, ffz, delta), u);
    (ts, delta)
}

/// Everything, at the given speeds (km/h).
pub fn derive(p: &Params, speeds_kmh: &[f64]) -> Derived {
    let (cf, cr) = effective_cornering_stiffness(p);
    let l = p.wheelbase();
    // Rounding leaves ~1e-19 on an exactly neutral car (the paper's equal stiffness per load).
    let k = Some(understeer_gradient(p)).filter(|k| k.abs() > 1e-12).unwrap_or(0.0);
    let ratio = p.steering_ratio();
    let deg = 180.0 / std::f64::consts::PI;
    let ms = |v: f64| v * 3.6;
    let at_speeds = speeds_kmh
        .iter()
        .map(|&kmh| {
            let u = kmh / 3.6;
            let denom = (l + k * u * u) * ratio;
            let mode = yaw_mode(p, u);
            let ay = TORQUE_GRADIENT_AT_G * G;
            let (ts, delta) = static_steering(p, u, ay);
            AtSpeed {
                speed_kmh: kmh,
                yaw_rate_gain_per_s: u / denom,
                // g per rad of steering-wheel angle, then per 100 deg.
                lat_acc_gain_g_per_100deg: u * u / denom / G * 100.0 / deg,
                yaw_natural_frequency_hz: mode.map(|(wn, _)| wn / (2.0 * std::f64::consts::PI)),
                yaw_damping_ratio: mode.map(|(_, z)| z),
                torque_gradient_nm_per_g: ts / TORQUE_GRADIENT_AT_G,
                overall_steering_ratio: ratio + ts / (p[P::TorsionBarStiffness] * delta),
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
        characteristic_speed_kmh: (k > 0.0).then(|| ms((l / k).sqrt())),
        critical_speed_kmh: (k < 0.0).then(|| ms((-l / k).sqrt())),
        dynamic_index: p[P::YawInertia] / (p[P::Mass] * p[P::CgToFront] * p[P::CgToRear]),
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
                "cornering stiffness front {:.1} kN/rad, rear {:.1} kN/rad; dynamic index Iz/(m lf lr) {:.2}",
                self.cornering_stiffness_front_npr / 1e3,
                self.cornering_stiffness_rear_npr / 1e3,
                self.dynamic_index
            ),
        ];
        let speed = match (self.characteristic_speed_kmh, self.critical_speed_kmh) {
            (Some(c), _) => format!("characteristic speed {c:.0} km/h"),
            (_, Some(c)) => format!("critical speed {c:.0} km/h (oversteer)"),
            _ => "neutral steer".to_string(),
        };
        v.push(format!(
            "understeer gradient {:.2} deg/g ({:.5} rad/(m/s^2)), {speed}",
            self.understeer_gradient_deg_per_g, self.understeer_gradient_rad_per_mps2
        ));
        for a in &self.at_speeds {
            let mode = match (a.yaw_natural_frequency_hz, a.yaw_damping_ratio) {
                (Some(f), Some(z)) => format!("yaw mode {f:.2} Hz, damping {z:.2}"),
                _ => "no oscillatory yaw mode".to_string(),
            };
            v.push(format!(
                "at {:.0} km/h: yaw-rate gain {:.3} 1/s, lat. acc. gain {:.3} g/100deg, {mode}, torque gradient {:.2} Nm/g, overall ratio {:.2}",
                a.speed_kmh, a.yaw_rate_gain_per_s, a.lat_acc_gain_g_per_100deg, a.torque_gradient_nm_per_g, a.overall_steering_ratio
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

    #[test]
    fn matches_the_hand_calculation() {
        // Hand calculation (tools/derived_check.py prints the same to 5 digits):
        // mu(0.1) = 0.770069, Ffz = 1791.6 9.81 1.484/2.65 = 9842.33 N, Frz = 7733.26 N,
        // Cf = 75 793 N/rad, Cr = 1.3 x 59 551 = 77 417 N/rad,
        // K = 1791.6 (1.484 77417 - 1.166 75793)/(2.65 75793 77417) = 0.0030548 rad/(m/s^2)
        //   = 1.7170 deg/g; u_ch = sqrt(2.65/0.0030548) = 29.45 m/s = 106.03 km/h.
        let d = derive(&car(), &[60.0]);
        assert!((d.cornering_stiffness_front_npr - 75_793.0).abs() < 2.0, "{}", d.cornering_stiffness_front_npr);
        assert!((d.cornering_stiffness_rear_npr - 77_417.0).abs() < 2.0, "{}", d.cornering_stiffness_rear_npr);
        assert!((d.understeer_gradient_rad_per_mps2 - 0.0030548).abs() < 2e-7, "{}", d.understeer_gradient_rad_per_mps2);
        assert!((d.understeer_gradient_deg_per_g - 1.7170).abs() < 2e-4, "{}", d.understeer_gradient_deg_per_g);
        assert!((d.characteristic_speed_kmh.unwrap() - 106.03).abs() < 0.05, "{:?}", d.characteristic_speed_kmh);
        assert!(d.critical_speed_kmh.is_none());
        // At 60 km/h = 16.667 m/s: L + K u^2 = 2.65 + 0.84856 = 3.49856;
        // r/theta = 16.667/(3.49856 16.88) = 0.28222 1/s; ay/theta = 277.78/59.056 = 4.7036 m/s^2/rad
        //   = 0.83685 g/100deg.
        let a = &d.at_speeds[0];
        assert!((a.yaw_rate_gain_per_s - 0.28222).abs() < 2e-5, "{}", a.yaw_rate_gain_per_s);
        assert!((a.lat_acc_gain_g_per_100deg - 0.83685).abs() < 1e-4, "{}", a.lat_acc_gain_g_per_100deg);
        // wn^2 = Cf Cr L^2/(m Iz u^2) + (lr Cr - lf Cf)/Iz = 37.05 rad^2/s^2 -> 0.96881 Hz, zeta 0.87843
        // (tools/derived_check.py, also from numpy's eigenvalues of the (vy, r) state matrix).
        assert!((a.yaw_natural_frequency_hz.unwrap() - 0.96881).abs() < 2e-4, "{:?}", a.yaw_natural_frequency_hz);
        assert!((a.yaw_damping_ratio.unwrap() - 0.87843).abs() < 2e-4, "{:?}", a.yaw_damping_ratio);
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
    fn the_paper_tyre_is_neutral() {
        // Equal stiffness per unit load: lf Cf = lr Cr exactly (MODEL.md §12, axle_balance).
        let d = derive(&Params::nominal(), &[]);
        assert_eq!(d.understeer_gradient_rad_per_mps2, 0.0);
        assert!(d.characteristic_speed_kmh.is_none() && d.critical_speed_kmh.is_none());
    }

    #[test]
    fn static_torque_without_assist_is_the_aligning_moment_through_the_pinion() {
        // Tmin far above the torque reached: no assist, Ts = Rs Fr exactly.
        let p = car().with(P::AssistTMin, 40.0).with(P::AssistTMax, 50.0);
        let u = 60.0 / 3.6;
        let ay = 0.1 * G;
        let (ts, delta) = static_steering(&p, u, ay);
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
