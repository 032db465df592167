#!/usr/bin/env python3
"""Independent check of an FMU exported by `steertune export-fmu`, with fmpy (pip install fmpy).

1. fmpy.validation: the modelDescription against the FMI 2.0 schema and fmpy's rules.
2. fmpy.simulate_fmu drives the FMU (co-simulation, 1 ms step) with a recording's steering angle
   and speed (fmpy interpolates the input table linearly), and the torque and lateral acceleration
   are compared with `steertune replay` of the same recording (relative RMS difference).

Usage (see README "FMU export"):
    steertune synth --preset P ... --noise none --out DIR
    steertune replay --preset P DIR/REC.csv --out replay.csv
    steertune export-fmu --preset P --out P.fmu
    python3 tools/fmu_check.py P.fmu DIR/REC.csv replay.csv
Exit code 0 when the FMU validates and both signals agree within 1 %.
"""
import csv
import sys

import numpy as np
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

G = 9.81


def read_recording(path):
    """Canonical SteerTune CSV: '# key: value' lines, then a header; SI or the listed units."""
    with open(path) as f:
        rows = [line for line in f if not line.startswith("#")]
    table = list(csv.DictReader(rows))
    col = lambda name: np.array([float(r[name]) for r in table])
    t = col("time_s")
    speed = col("speed_mps") if "speed_mps" in table[0] else col("speed_kmh") / 3.6
    angle = col("steer_angle_rad") if "steer_angle_rad" in table[0] else np.radians(col("steer_angle_deg"))
    return t, angle, speed


def rel_rms(a, ref):
    return float(np.sqrt(np.sum((a - ref) ** 2) / np.sum(ref ** 2)))


def main(fmu, recording, replay):
    problems = validate_fmu(fmu)
    md = read_model_description(fmu, validate=True)
    print(f"{fmu}: FMI {md.fmiVersion}, {md.modelName}, {len(md.modelVariables)} variables, "
          f"co-simulation {md.coSimulation.modelIdentifier}")
    print(f"fmpy.validation: {len(problems)} problem(s)")
    for p in problems:
        print("  ", p)

    t, angle, speed = read_recording(recording)
    inputs = np.array(list(zip(t - t[0], angle, speed)),
                      dtype=[("time", np.float64), ("steering_wheel_angle", np.float64), ("vehicle_speed", np.float64)])
    res = simulate_fmu(fmu, fmi_type="CoSimulation", start_time=0.0, stop_time=float(t[-1] - t[0]),
                       step_size=1e-3, output_interval=1e-3, input=inputs,
                       output=["steering_wheel_torque", "lateral_acceleration", "road_wheel_angle", "yaw_rate"])

    with open(replay) as f:
        rep = list(csv.DictReader(f))
    rt = np.array([float(r["time_s"]) for r in rep]) - t[0]
    r_torque = np.array([float(r["steer_torque_nm"]) for r in rep])
    r_ay = np.array([float(r["lat_acc_g"]) for r in rep]) * G
    f_torque = np.interp(rt, res["time"], res["steering_wheel_torque"])
    f_ay = np.interp(rt, res["time"], res["lateral_acceleration"])
    e_t, e_a = rel_rms(f_torque, r_torque), rel_rms(f_ay, r_ay)
    print(f"fmpy.simulate_fmu vs steertune replay over {rt[-1]:.1f} s: relative RMS difference "
          f"torque {100 * e_t:.3f} %, lateral acceleration {100 * e_a:.3f} %")
    ok = not problems and e_t < 0.01 and e_a < 0.01
    print("PASS" if ok else "FAIL")
    return 0 if ok else 1


if __name__ == "__main__":
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    sys.exit(main(*sys.argv[1:]))
