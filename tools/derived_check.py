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
