"""Independent hand calculation of the derived quantities (src/model/derived.rs tests).

The RAV4-like test car of derived.rs: m 1791.6 kg, Iz 2950, lf 1.166, lr 1.484, the paper's tyre
(B 6.9, C 1.7, D 0.9 at alpha_ref 0.1), rear stiffness ratio 0.3, Larm 0.1667, Rs = Larm/16.88,
ks 170, trail 0.05, lift 0.05. Prints the numbers the tests assert. Formulas: Gillespie ch. 6,
Milliken ch. 5; the yaw mode also from numpy's eigenvalues of the (vy, r) state matrix.
"""
import math
import numpy as np

g = 9.81
m, iz, lf, lr = 1791.6, 2950.0, 1.166, 1.484
L = lf + lr
mu = 0.9 * math.sin(1.7 * math.atan(6.9 * 0.1))
ffz, frz = m * g * lr / L, m * g * lf / L
cf, cr = mu * ffz / 0.1, 1.3 * mu * frz / 0.1
K = m * (lr * cr - lf * cf) / (L * cf * cr)
print(f"mu {mu:.6f} Ffz {ffz:.2f} Frz {frz:.2f} Cf {cf:.1f} Cr {cr:.1f}")
print(f"K {K:.7f} rad/(m/s2) = {K*g*180/math.pi:.4f} deg/g, vch {math.sqrt(L/K)*3.6:.2f} km/h")
ratio = 0.1667 / (0.1667 / 16.88)
u = 60 / 3.6
den = (L + K * u * u) * ratio
print(f"r/theta {u/den:.5f} 1/s, ay/theta {u*u/den/g*100*math.pi/180:.5f} g/100deg")
A = np.array([[-(cf + cr) / (m * u), -(lf * cf - lr * cr) / (m * u) - u],
              [-(lf * cf - lr * cr) / (iz * u), -(lf**2 * cf + lr**2 * cr) / (iz * u)]])
ev = np.linalg.eigvals(A)
wn = math.sqrt(abs(ev[0] * ev[1]))
zeta = -(ev[0] + ev[1]).real / (2 * wn)
print(f"yaw mode {wn/(2*math.pi):.5f} Hz, zeta {zeta:.5f} (eigenvalues {ev})")
ay = 0.1 * g
ffy = m * ay * lr / L
delta = (L / u**2 + K) * ay
fr = (ffy * 0.05 + 0.05 * ffz * math.sin(delta)) / 0.1667
ts = 0.1667 / 16.88 * fr
print(f"Ffy {ffy:.2f} delta {delta:.6f} Fr {fr:.2f} Ts {ts:.4f} gradient {ts/0.1:.3f} Nm/g overall ratio {ratio + ts/(170*delta):.3f}")

# The compliant car as simulated (MODEL.md §5.7): the torsion bar twists by Ts/ks and the assist
# (Tmin 0.7, Tmax 8, gain 9, smooth step) acts at its operating torque. Ts from
# Ts + 9 map(Ts) = Rs Fr by scipy's brentq; the yaw mode from the quasi-static rack (the rack mode
# is two orders faster): the front force twists the bar, so the car feels the front stiffness
# Cf_eff = Cf / (1 + Cf c), c = Rs^2 Ltrail / (ks Larm^2 (1 + A)) with A the assist's tangent slope,
# and the lift term scales the ratio: 1 + c_l, c_l = Rs^2 Llift Ffz / (ks Larm^2 (1 + A)).
from scipy.optimize import brentq


def tmap(t, tmin=0.7, tmax=8.0):
    x = min(max((abs(t) - tmin) / (tmax - tmin), 0.0), 1.0)
    return math.copysign(tmax * x * x * (3 - 2 * x), t)


def tmap_slope(t, tmin=0.7, tmax=8.0):
    x = (abs(t) - tmin) / (tmax - tmin)
    return 0.0 if x <= 0 or x >= 1 else tmax * 6 * x * (1 - x) / (tmax - tmin)


rs, larm, ks = 0.1667 / 16.88, 0.1667, 170.0
print("compliant car at 0.1 g:")
for kmh in [60.0, 120.0]:
    u = kmh / 3.6
    delta = (L / u**2 + K) * ay
    fr = (ffy * 0.05 + 0.05 * ffz * math.sin(delta)) / larm
    ts = brentq(lambda t: t + 9.0 * tmap(t) - rs * fr, 0.0, rs * fr)
    theta = ratio * delta + ts / ks
    r = ay / u
    sw = (theta / ratio - L * ay / u**2) / ay * g * 180 / math.pi
    A1 = 9.0 * tmap_slope(ts)
    c = rs**2 * 0.05 / (ks * larm**2 * (1 + A1))
    cl = rs**2 * 0.05 * ffz / (ks * larm**2 * (1 + A1))
    cfe = cf / (1 + cf * c / (1 + cl))
    Ae = np.array([[-(cfe + cr) / (m * u), -(lf * cfe - lr * cr) / (m * u) - u],
                   [-(lf * cfe - lr * cr) / (iz * u), -(lf**2 * cfe + lr**2 * cr) / (iz * u)]])
    ev = np.linalg.eigvals(Ae)
    wn = math.sqrt(abs(ev[0] * ev[1]))
    zeta = -(ev[0] + ev[1]).real / (2 * wn)
    print(f"  {kmh:.0f} km/h: Ts {ts:.5f} Nm theta {theta:.6f} rad, r/theta {r/theta:.5f} 1/s, ay/theta {ay/theta/g*100*math.pi/180:.5f} g/100deg,"
          f" steering-wheel understeer {sw:.4f} deg/g, torque gradient {ts/0.1:.4f} Nm/g,"
          f" yaw mode (quasi-static rack) {wn/(2*math.pi):.4f} Hz zeta {zeta:.4f}")

# The data-sheet tyre (src/car.rs `tyre_for`): the reference slip at which a class's peak friction D
# gives its front cornering coefficient, D sin(1.7 atan(6.9 a)) / a = c (scipy's brentq).
for name, c, d in [("paper", 0.9 * math.sin(1.7 * math.atan(0.69)) / 0.1, 0.9), ("touring", 9.5, 1.0), ("suv", 9.0, 0.9), ("performance", 12.0, 1.15)]:
    a = brentq(lambda a: d * math.sin(1.7 * math.atan(6.9 * a)) / a - c, 1e-3, 0.5)
    print(f"tyre class {name}: D {d}, alpha_ref {a:.5f} rad")
