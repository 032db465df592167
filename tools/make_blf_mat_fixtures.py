#!/usr/bin/env python3
"""Writes the BLF and MAT-file fixtures of tests/log_formats.rs into tests/fixtures/{blf,mat}/.

The files are written by independent implementations of the published formats, never by the Rust
code under test:

- BLF (Vector Binary Logging Format) by python-can's BLFWriter
  (https://github.com/hardbyte/python-can, can/io/blf.py):
  - rav4_4s_plain.blf and rav4_4s_zlib.blf: the first 4 s of the measured RAV4's candump log
    (assets/measured/rav4-2017), its clock moved to the drive's date (2018-08-02 UTC), in
    uncompressed and zlib-compressed log containers;
  - mixed.blf: one of each kind of object the reader meets (a standard and an extended frame, a
    CAN FD frame of 12 bytes, a remote frame, an error frame) and mixed.json: what python-can reads
    back from it, frame by frame.
- MAT-files, level 5, by SciPy's savemat (https://scipy.org, scipy.io.matlab):
  - drive.csv: a 20 s drive at 50 Hz (a linear single-track car, 20 m/s, a 0.4 Hz sine steer),
    the reference the MAT-files must read to;
  - drive_vectors.mat (uncompressed, `-v6`): one variable per channel beside `time`;
  - drive_struct.mat (compressed, `-v7`): a struct `run` whose field names carry the units, time in
    milliseconds, the lateral acceleration in g and the yaw rate in rad/s;
  - drive_signals.mat (compressed): Simulink's "structure with time", one struct per signal with
    `time`, `signals.values` and `units`; the steering angle at 100 Hz, the rest at 50 Hz.

Usage: python3 tools/make_blf_mat_fixtures.py   (pip install python-can scipy numpy)
"""

import json
import math
import os

import can
import numpy as np
from scipy.io import savemat

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..")
RAV4_LOG = os.path.join(ROOT, "assets", "measured", "rav4-2017", "rav4_2018-08-02_seg40.log")
# 2018-08-02 00:00:00 UTC: the candump clock is seconds of that day.
DAY = 1533168000.0


def write_blf():
    out = os.path.join(ROOT, "tests", "fixtures", "blf")
    os.makedirs(out, exist_ok=True)
    messages = []
    t0 = None
    for msg in can.CanutilsLogReader(RAV4_LOG):
        t0 = msg.timestamp if t0 is None else t0
        if msg.timestamp - t0 >= 4.0:
            break
        msg.timestamp += DAY
        messages.append(msg)
    for name, level in [("rav4_4s_plain.blf", 0), ("rav4_4s_zlib.blf", 6)]:
        path = os.path.join(out, name)
        with can.BLFWriter(path, compression_level=level) as w:
            for m in messages:
                w.on_message_received(m)
    t = DAY + 43200.0
    mixed = [
        can.Message(timestamp=t, arbitration_id=0x260, is_extended_id=False, data=[8, 0xFF, 0xFB, 0, 0, 0, 0x18, 0x84], channel=0),
        can.Message(timestamp=t + 0.0015, arbitration_id=0x18FEF100, is_extended_id=True, data=[1, 2], channel=1),
        can.Message(timestamp=t + 0.002, arbitration_id=0x123, is_extended_id=False, is_fd=True, bitrate_switch=True,
                    data=list(range(12)), channel=0),
        can.Message(timestamp=t + 0.003, arbitration_id=0x7FF, is_extended_id=False, is_remote_frame=True, dlc=8, channel=0),
        can.Message(timestamp=t + 0.004, arbitration_id=0, is_error_frame=True, channel=0),
        can.Message(timestamp=t + 0.005, arbitration_id=0x25, is_extended_id=False, data=[0x0F, 0xFE], channel=0),
    ]
    path = os.path.join(out, "mixed.blf")
    with can.BLFWriter(path) as w:
        for m in mixed:
            w.on_message_received(m)
    back = []
    for m in can.BLFReader(path):
        if m.is_error_frame or m.is_remote_frame:
            continue
        back.append({"time_s": m.timestamp, "channel": m.channel + 1, "id": m.arbitration_id,
                     "extended": m.is_extended_id, "data": list(m.data)})
    with open(os.path.join(out, "mixed.json"), "w") as f:
        json.dump({"frames": back, "non_data": 2}, f, indent=1)
        f.write("\n")


def drive(rate_hz, seconds=20.0):
    """A linear single-track car at 20 m/s under a sine steer (steady-state gains, no lag)."""
    u, length, k_us, ratio = 20.0, 2.7, 0.0025, 16.0
    t = np.arange(0.0, seconds, 1.0 / rate_hz)
    delta_sw = math.radians(30.0) * np.sin(2.0 * math.pi * 0.4 * t)
    r = u / (length + k_us * u * u) * delta_sw / ratio
    ay = u * r
    torque = 0.25 * ay
    speed = np.full_like(t, u) + 0.2 * np.sin(2.0 * math.pi * 0.05 * t)
    return t, speed, delta_sw, ay, r, torque


def write_mat():
    out = os.path.join(ROOT, "tests", "fixtures", "mat")
    os.makedirs(out, exist_ok=True)
    t, v, delta, ay, r, tq = drive(50.0)
    with open(os.path.join(out, "drive.csv"), "w") as f:
        f.write("Time [s],Speed [km/h],Steering Angle [deg],Lateral Acceleration [m/s^2],Yaw Rate [deg/s],Steering Torque [Nm]\n")
        for k in range(len(t)):
            row = [t[k], v[k] * 3.6, math.degrees(delta[k]), ay[k], math.degrees(r[k]), tq[k]]
            f.write(",".join(repr(float(x)) for x in row) + "\n")
    savemat(os.path.join(out, "drive_vectors.mat"), {
        "time": t, "speed_kmh": v * 3.6, "steer_angle_deg": np.degrees(delta), "lat_acc_mps2": ay,
        "yaw_rate_degps": np.degrees(r), "steer_torque_Nm": tq, "car": "generated test drive",
    }, do_compression=False, oned_as="column")
    # MODEL.md: 1 g is 9.81 m/s^2 in every conversion.
    savemat(os.path.join(out, "drive_struct.mat"), {"run": {
        "Time_ms": t * 1e3,
        "VehicleSpeed_kph": v * 3.6,
        "SteeringWheelAngle_deg": np.degrees(delta),
        "LateralAcceleration_g": ay / 9.81,
        "YawRate_radps": r,
        "SteeringTorque_Nm": tq,
    }}, do_compression=True, oned_as="column")
    t2, _, delta2, _, _, _ = drive(100.0)

    def signal(time, values, unit):
        return {"time": time, "signals": {"values": values, "dimensions": 1}, "units": unit}

    savemat(os.path.join(out, "drive_signals.mat"), {
        "VehicleSpeed": signal(t, v * 3.6, "km/h"),
        "SteeringWheelAngle": signal(t2, np.degrees(delta2), "deg"),
        "LateralAcceleration": signal(t, ay, "m/s^2"),
        "YawRate": signal(t, np.degrees(r), "deg/s"),
        "SteeringTorque": signal(t, tq, "Nm"),
    }, do_compression=True, oned_as="column")


if __name__ == "__main__":
    write_blf()
    write_mat()
