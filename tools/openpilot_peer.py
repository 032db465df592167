"""The peer: openpilot's stock single-track model of the 2017 Toyota RAV4, replayed on the second
half of the measured minute, and its 2 Hz filtered RMS errors (the same measure `steertune fit
--validate` reports). Re-implemented from the public equations of opendbc's `vehicle_model.py`
(the dynamic bicycle model of Guiggiani's *The Science of Vehicle Dynamics*: states lateral speed v
and yaw rate r, input the steering-wheel angle over the steer ratio) and the car's published
parameters (openpilot's `toyota/interface.py` and `car/__init__.py`): wheelbase 2.65 m, steer ratio
16.88, centre of gravity 44 % of the wheelbase behind the front axle, mass 3650 lb + 136 kg of
occupants and cargo, tyre stiffness factor 0.5533 on the Civic reference (192150 / 202500 N/rad at
1326 + 136 kg, wheelbase 2.70, CG at 40 %), yaw inertia 2500 kg m^2 scaled by mass and wheelbase^2.
No learned offsets (stock): openpilot's online estimator is not part of the published model.

Usage: steertune import assets/measured/rav4-2017/rav4_2018-08-02_seg40.log \
           --dbc assets/measured/rav4-2017/toyota_2017.dbc --invert lat_acc --out /tmp/rav4.csv
       python3 tools/openpilot_peer.py /tmp/rav4.csv > tests/data/rav4_openpilot_peer.json

The input is fed as SteerTune's replay feeds its own model: the recorded angle smoothed by a
zero-phase 2nd-order Butterworth at 5 Hz, the state at the first validation sample the model's
steady state for that angle and speed. Needs numpy and scipy.
"""
import json
import math
import sys

import numpy as np
from scipy.signal import butter, filtfilt

G = 9.81
LB = 0.453592
STD_CARGO = 136.0
CIVIC_M, CIVIC_L = 1326.0 + STD_CARGO, 2.70
CIVIC_AF = CIVIC_L * 0.4
CIVIC_AR = CIVIC_L - CIVIC_AF


def rav4():
    m = 3650.0 * LB + STD_CARGO
    l = 2.65
    af = 0.44 * l
    ar = l - af
    tsf = 0.5533
    cf = 192150 * tsf * m / CIVIC_M * (ar / l) / (CIVIC_AR / CIVIC_L)
    cr = 202500 * tsf * m / CIVIC_M * (af / l) / (CIVIC_AF / CIVIC_L)
    j = 2500 * m * l**2 / (CIVIC_M * CIVIC_L**2)
    return dict(m=m, l=l, aF=af, aR=ar, cF=cf, cR=cr, j=j, sR=16.88)


def matrices(u, p):
    a = np.array([
        [-(p["cF"] + p["cR"]) / (p["m"] * u), -(p["cF"] * p["aF"] - p["cR"] * p["aR"]) / (p["m"] * u) - u],
        [-(p["cF"] * p["aF"] - p["cR"] * p["aR"]) / (p["j"] * u), -(p["cF"] * p["aF"]**2 + p["cR"] * p["aR"]**2) / (p["j"] * u)],
    ])
    b = np.array([p["cF"] / p["m"] / p["sR"], p["cF"] * p["aF"] / p["j"] / p["sR"]])
    return a, b


def read(path):
    cols, rows = None, []
    for line in open(path):
        if line.startswith("#"):
            continue
        if cols is None:
            cols = line.strip().split(",")
            continue
        rows.append([float(v) for v in line.strip().split(",")])
    d = np.array(rows)
    return {c: d[:, i] for i, c in enumerate(cols)}


def replay(rec, k0, k1, p, fs):
    """The stock model over samples k0..k1 (from its steady state at k0): ay (m/s^2), r (rad/s)."""
    t = rec["time_s"][k0:k1]
    b5, a5 = butter(2, 5.0 / (fs / 2))
    sa = filtfilt(b5, a5, np.radians(rec["steer_angle_deg"][k0:k1]))
    u = rec["speed_kmh"][k0:k1] / 3.6
    a, bb = matrices(u[0], p)
    x = -np.linalg.solve(a, bb * sa[0])
    ay = np.zeros(len(t))
    r = np.zeros(len(t))
    for k in range(len(t)):
        a, bb = matrices(u[k], p)
        f = lambda s: a @ s + bb * sa[k]
        xd = f(x)
        ay[k] = xd[0] + u[k] * x[1]
        r[k] = x[1]
        if k + 1 < len(t):
            # RK4 with the input held over the step (the samples are ~11 ms apart).
            h = t[k + 1] - t[k]
            k1_ = f(x); k2 = f(x + h / 2 * k1_); k3 = f(x + h / 2 * k2); k4 = f(x + h * k3)
            x = x + h / 6 * (k1_ + 2 * k2 + 2 * k3 + k4)
    return ay, r


def main(path, holdout_pct=50.0):
    rec = read(path)
    t = rec["time_s"]
    n = len(t)
    cut = t[-1] - (t[-1] - t[0]) * holdout_pct / 100.0
    k0 = int(np.searchsorted(t, cut, side="left"))
    p = rav4()
    fs = 1.0 / np.median(np.diff(t))
    ay_all = rec["lat_acc_g"] * G if "lat_acc_g" in rec else rec["lat_acc_mps2"]
    r_all = np.radians(rec["yaw_rate_dps"])
    b2, a2 = butter(2, 2.0 / (fs / 2))
    rms = lambda e: float(np.sqrt(np.mean(filtfilt(b2, a2, e, padtype="odd", padlen=6) ** 2)))
    raw = lambda e: float(np.sqrt(np.mean(e**2)))
    ay_v, r_v = replay(rec, k0, n, p, fs)
    ea, er = ay_all[k0:] - ay_v, r_all[k0:] - r_v
    # A kinder peer: the stock model plus constant sensor offsets taken from the first half (its
    # mean residuals), the calibration SteerTune fits.
    ay_t, r_t = replay(rec, 0, k0, p, fs)
    oa, orr = float(np.mean(ay_all[:k0] - ay_t)), float(np.mean(r_all[:k0] - r_t))
    out = {
        "source": "tools/openpilot_peer.py on the RAV4 minute (steertune import --invert lat_acc), last %g %%" % holdout_pct,
        "params": {k: round(v, 4) for k, v in p.items()},
        "understeer_gradient_deg_per_g": p["m"] * (p["aR"] * p["cR"] - p["aF"] * p["cF"]) / (p["l"] * p["cF"] * p["cR"]) * G * 180 / math.pi,
        "validation_samples": n - k0,
        "validation_rms_lat_acc_g": rms(ea) / G,
        "validation_rms_yaw_rate_dps": math.degrees(rms(er)),
        "validation_raw_rms_lat_acc_g": raw(ea) / G,
        "validation_raw_rms_yaw_rate_dps": math.degrees(raw(er)),
        "with_first_half_offsets": {
            "lat_acc_offset_mps2": oa,
            "yaw_rate_bias_dps": math.degrees(orr),
            "validation_rms_lat_acc_g": rms(ea - oa) / G,
            "validation_rms_yaw_rate_dps": math.degrees(rms(er - orr)),
        },
    }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main(sys.argv[1], float(sys.argv[2]) if len(sys.argv) > 2 else 50.0)
