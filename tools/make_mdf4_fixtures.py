#!/usr/bin/env python3
"""Writes the MDF4 test fixtures of tests/mdf4.rs into tests/fixtures/mdf4/.

Each `NAME.mf4` comes with `NAME.json`: what asammdf (the ASAM MDF reference implementation in
Python, https://github.com/danielhrisca/asammdf) reads from that file, channel by channel, with
invalid samples removed. The Rust reader is tested against these JSON files, so the expected values
never come from the Rust code itself.

Most files are written by asammdf. Two layouts asammdf cannot write (unsorted data groups with
record ids, and channels at arbitrary bit offsets) are written by the small raw writer below; asammdf
then reads them back as the reference, and this script also checks that it reads the values the
writer meant.

Usage: python3 tools/make_mdf4_fixtures.py   (pip install asammdf cantools numpy)
"""

import json
import os
import struct
import sys
from datetime import datetime, timezone

import numpy as np
from asammdf import MDF, Signal

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "..", "tests", "fixtures", "mdf4")
RAV4 = os.path.join(HERE, "..", "..", "shared", "realdata", "comma2k19-rav4")
START = datetime(2024, 5, 17, 9, 30, 0, tzinfo=timezone.utc)


def header(mdf, subject):
    mdf.header.author = "SteerTune fixtures"
    mdf.header.department = "Vehicle dynamics"
    mdf.header.project = "steertune"
    mdf.header.subject = subject
    mdf.header.start_time = START


def reference(path):
    """asammdf's reading of `path`: every non-master numeric channel, invalid samples dropped."""
    out = {"file": os.path.basename(path), "channels": [], "skipped": []}
    with MDF(path) as mdf:
        out["version"] = mdf.version
        for gi, group in enumerate(mdf.groups):
            cg = group.channel_group
            acq = cg.acq_name or f"group {gi}"
            master_index = mdf.masters_db.get(gi)
            for ci, ch in enumerate(group.channels):
                if ci == master_index:
                    continue
                sig = mdf.get(group=gi, index=ci)
                if sig.samples.dtype.kind not in "uif" or sig.samples.ndim != 1:
                    out["skipped"].append({"group": acq, "name": ch.name})
                    continue
                raw = mdf.get(group=gi, index=ci, raw=True)
                integer_raw = raw.samples.dtype.kind in "ui"
                everything = mdf.get(group=gi, index=ci, ignore_invalidation_bits=True)
                values = sig.samples  # asammdf drops the samples its invalidation bits mark
                times = sig.timestamps
                if values.dtype.kind in "ui":
                    values = [int(v) for v in values]
                else:
                    values = [float(v) for v in values]
                out["channels"].append(
                    {
                        "group": acq,
                        "name": ch.name,
                        "unit": sig.unit,
                        "comment": sig.comment,
                        "integer_raw": bool(integer_raw),
                        "invalid": int(len(everything.samples) - len(sig.samples)),
                        "time_s": [float(t) for t in times],
                        "values": values,
                    }
                )
    return out


def save(mdf, name, compression=0):
    path = os.path.join(OUT, name + ".mf4")
    mdf.save(path, overwrite=True, compression=compression)
    return path


def write_reference(path):
    ref = reference(path)
    with open(path[:-4] + ".json", "w") as f:
        json.dump(ref, f, indent=None, separators=(",", ":"))
        f.write("\n")
    return ref


def steering_signals(n, rate):
    """A double-lane-change-like minute: angle, lateral acceleration, raw torque counts, gear."""
    t = np.arange(n) / rate
    angle = 40.0 * np.sin(2 * np.pi * 0.4 * t) * np.exp(-(((t - n / rate / 2) / 3.0) ** 2))
    ay = 0.09 * angle + 0.01 * np.cos(7 * t)
    torque_counts = np.round(250 * np.sin(2 * np.pi * 0.4 * t + 0.3)).astype(np.int16)
    gear = (1 + (t > n / rate / 3) + (t > 2 * n / rate / 3)).astype(np.uint8)
    return t, [
        Signal(angle, t, unit="deg", name="steer_angle", comment="steering-wheel angle, positive left"),
        Signal(ay.astype(np.float32), t, unit="m/s^2", name="lat_acc", comment="lateral acceleration"),
        Signal(torque_counts, t, unit="Nm", name="steer_torque", conversion={"a": 0.01, "b": -0.05}, comment="torsion bar"),
        Signal(gear, t, unit="", name="gear"),
    ]


def multi_rate(mdf, seconds):
    n1, n2, n3 = 100 * seconds, 50 * seconds, 10 * seconds
    t1, fast = steering_signals(n1, 100.0)
    mdf.append(fast, acq_name="chassis 100 Hz", comment="fast group")
    t2 = np.arange(n2) / 50.0 + 0.013
    speed_raw = np.round((60 + 10 * np.sin(0.3 * t2)) / 0.01).astype(">u2")
    yaw = (np.round(200 * np.sin(0.7 * t2)) - 100).astype(">i4")
    mdf.append(
        [
            Signal(speed_raw, t2, unit="km/h", name="vehicle_speed", conversion={"a": 0.01, "b": 0.0}, comment="big-endian u16"),
            Signal(yaw, t2, unit="deg/s", name="yaw_rate", conversion={"P1": 0, "P2": 0.5, "P3": 1.0, "P4": 0, "P5": 0, "P6": 2.0}),
            Signal(
                np.arange(n2, dtype=np.int32) % 9,
                t2,
                unit="",
                name="tab_interp",
                conversion={"raw_0": 0, "phys_0": 0.0, "raw_1": 4, "phys_1": 10.0, "raw_2": 8, "phys_2": 12.0, "interpolation": True},
            ),
            Signal(
                np.arange(n2, dtype=np.int32) % 9,
                t2,
                unit="",
                name="tab_nearest",
                conversion={"raw_0": 0, "phys_0": 0.0, "raw_1": 4, "phys_1": 10.0, "raw_2": 8, "phys_2": 12.0},
            ),
            # Float raw values: asammdf's range table for integer raw values only matches at the
            # upper bound (the format includes both bounds for integers), so it cannot be the
            # reference there; src/data/mdf4/conversion.rs tests the integer case itself.
            Signal(
                (np.arange(n2) % 14) * 0.5,
                t2,
                unit="bar",
                name="range_table",
                conversion={"lower_0": 0, "upper_0": 2, "phys_0": 1.5, "lower_1": 3, "upper_1": 4, "phys_1": 3.5, "default": -1.0},
            ),
            Signal(
                np.arange(n2, dtype=np.uint8) % 3,
                t2,
                unit="",
                name="drive_mode",
                conversion={"val_0": 0, "text_0": "eco", "val_1": 1, "text_1": "normal", "val_2": 2, "text_2": "sport", "default_addr": "?"},
            ),
        ],
        acq_name="body 50 Hz",
        comment="slow group",
    )
    t3 = np.arange(n3) / 10.0 + 0.05
    mdf.append(
        [
            Signal(np.arange(n3, dtype=np.uint16), t3, unit="K", name="algebraic", conversion={"formula": "X * 0.5 + sqrt(X) - 2"}),
            Signal(20 + 0.1 * np.arange(n3), t3, unit="degC", name="ambient_temp"),
            Signal(np.arange(n3, dtype=np.int64) * 1000003 - 5, t3, unit="", name="counter64"),
        ],
        acq_name="env 10 Hz",
    )


def asammdf_fixtures():
    mdf = MDF(version="4.10")
    header(mdf, "uncompressed sorted, one group")
    _, sigs = steering_signals(500, 100.0)
    mdf.append(sigs, acq_name="steering", comment="one group")
    write_reference(save(mdf, "sorted"))

    for name, version, comp, seconds in [
        ("multi_rate", "4.10", 0, 4),
        ("deflate", "4.10", 1, 30),
        ("transposed", "4.11", 2, 30),
        ("v420", "4.20", 2, 4),
    ]:
        mdf = MDF(version=version)
        header(mdf, f"{name}: three groups at 100, 50 and 10 Hz")
        multi_rate(mdf, seconds)
        write_reference(save(mdf, name, comp))

    # Small write fragments: each group's data in many blocks under a DL list (with an HL header
    # when compressed).
    for name, comp in [("fragmented", 0), ("fragmented_dz", 1)]:
        mdf = MDF(version="4.10")
        mdf.configure(write_fragment_size=2048)
        header(mdf, f"{name}: data lists")
        multi_rate(mdf, 4)
        write_reference(save(mdf, name, comp))

    # Invalidation bits: every 7th angle sample and samples 10..19 of the counts marked invalid.
    mdf = MDF(version="4.10")
    header(mdf, "invalidation bits")
    n = 200
    t = np.arange(n) / 100.0
    inv_a = np.zeros(n, dtype=bool)
    inv_a[::7] = True
    inv_b = np.zeros(n, dtype=bool)
    inv_b[10:20] = True
    mdf.append(
        [
            Signal(np.sin(t), t, unit="deg", name="angle_with_gaps", invalidation_bits=inv_a),
            Signal(np.arange(n, dtype=np.int16) - 50, t, unit="Nm", name="counts_with_gaps", conversion={"a": 0.1, "b": 0.0}, invalidation_bits=inv_b),
            Signal(np.cos(t), t, unit="", name="always_valid"),
        ],
        acq_name="with invalidation",
    )
    write_reference(save(mdf, "invalidation"))


class RawWriter:
    """Just enough of MDF 4.10 to write unsorted groups and bit-packed channels (blocks are written
    children first, so every link points backwards; the HD block sits at 64 as the format needs)."""

    def __init__(self):
        self.buf = bytearray(64 + 104)  # ID, then room for HD

    def block(self, tag, links, data):
        while len(self.buf) % 8:
            self.buf.append(0)
        at = len(self.buf)
        data = bytes(data)
        self.buf += b"##" + tag + b"\0" * 4 + struct.pack("<QQ", 24 + 8 * len(links) + len(data), len(links))
        self.buf += struct.pack(f"<{len(links)}Q", *links) + data
        return at

    def text(self, s):
        if not s:
            return 0
        raw = s.encode() + b"\0"
        return self.block(b"TX", [], raw + b"\0" * (-len(raw) % 8))

    def linear(self, offset, factor, unit=""):
        return self.block(b"CC", [0, self.text(unit), 0, 0], struct.pack("<BBHHHdd", 1, 0, 0, 0, 2, 0, 0) + struct.pack("<2d", offset, factor))

    def channels(self, specs):
        """specs: (name, cn_type, data_type, byte_off, bit_off, bits, unit, cc, flags, inval_pos); returns first CN."""
        nxt = 0
        for name, cn_type, dtype, byte_off, bit_off, bits, unit, cc, flags, inval in reversed(specs):
            sync = 1 if cn_type == 2 else 0
            data = struct.pack("<BBBBIIIIBBH6d", cn_type, sync, dtype, bit_off, byte_off, bits, flags, inval, 0, 0, 0, 0, 0, 0, 0, 0, 0)
            nxt = self.block(b"CN", [nxt, 0, self.text(name), 0, cc, 0, self.text(unit), 0], data)
        return nxt

    def group(self, nxt, first_cn, acq, record_id, cycles, data_bytes, inval_bytes):
        return self.block(b"CG", [nxt, first_cn, self.text(acq), 0, 0, 0], struct.pack("<QQHH4xII", record_id, cycles, 0, 0, data_bytes, inval_bytes))

    def finish(self, path, first_dg):
        ident = b"MDF     " + b"4.10    " + b"rawpy   " + b"\0" * 4 + struct.pack("<H", 410) + b"\0" * 34
        self.buf[0:64] = ident
        ns = int(START.timestamp() * 1e9)
        hd = b"##HD" + b"\0" * 4 + struct.pack("<QQ", 104, 6) + struct.pack("<6Q", first_dg, 0, 0, 0, 0, 0)
        hd += struct.pack("<QhhBBBBdd", ns, 0, 0, 0, 0, 0, 0, 0.0, 0.0)
        self.buf[64:168] = hd
        with open(path, "wb") as f:
            f.write(self.buf)


F64, F32, U_LE, U_BE, I_LE, I_BE = 4, 4, 0, 1, 2, 3


def unsorted_fixture(id_size):
    """One data group holding three channel groups whose records interleave in time order, each
    record prefixed by its group's record id of `id_size` bytes; group 3 has an invalidation byte."""
    w = RawWriter()
    fmt = {1: "<B", 2: "<H", 4: "<I", 8: "<Q"}[id_size]
    t1 = np.arange(120) / 100.0
    v1 = (np.round(300 * np.sin(5 * t1))).astype("<i2")
    t2 = np.arange(37) / 30.0 + 0.004
    v2 = np.cos(3 * t2).astype("<f4")
    v2be = (np.arange(37) * 1000 + 7).astype(">u2")
    t3 = np.arange(25) / 20.0 + 0.001
    v3 = (np.arange(25) * 3).astype("<u1")
    inval3 = (np.arange(25) % 4 == 1).astype(np.uint8)  # bit 0 of the invalidation byte

    cn1 = w.channels([("t_fast", 2, F64, 0, 0, 64, "s", 0, 0, 0), ("torque_counts", 0, I_LE, 8, 0, 16, "Nm", w.linear(0.5, 0.02), 0, 0)])
    cn2 = w.channels([("t_slow", 2, F64, 0, 0, 64, "s", 0, 0, 0), ("cos_wave", 0, F32, 8, 0, 32, "", 0, 0, 0), ("be_counter", 0, U_BE, 12, 0, 16, "", 0, 0, 0)])
    cn3 = w.channels([("t_flag", 2, F64, 0, 0, 64, "s", 0, 0, 0), ("flagged", 0, U_LE, 8, 0, 8, "bar", 0, 2, 0)])
    cg3 = w.group(0, cn3, "flags 20 Hz", 3, len(t3), 9, 1)
    cg2 = w.group(cg3, cn2, "slow 30 Hz", 2, len(t2), 14, 0)
    cg1 = w.group(cg2, cn1, "fast 100 Hz", 1, len(t1), 10, 0)
    records = []
    for t, v in zip(t1, v1):
        records.append((t, 1, struct.pack(fmt, 1) + struct.pack("<d", t) + v.tobytes()))
    for t, v, b in zip(t2, v2, v2be):
        records.append((t, 2, struct.pack(fmt, 2) + struct.pack("<d", t) + v.tobytes() + struct.pack(">H", int(b))))
    for t, v, i in zip(t3, v3, inval3):
        records.append((t, 3, struct.pack(fmt, 3) + struct.pack("<d", t) + v.tobytes() + bytes([i])))
    records.sort(key=lambda r: (r[0], r[1]))
    dt = w.block(b"DT", [], b"".join(r[2] for r in records))
    dg = w.block(b"DG", [0, cg1, dt, 0], struct.pack("<B7x", id_size))
    path = os.path.join(OUT, f"unsorted_id{id_size}.mf4")
    w.finish(path, dg)
    ref = write_reference(path)
    got = {c["name"]: c for c in ref["channels"]}
    assert np.allclose(got["torque_counts"]["values"], 0.5 + 0.02 * v1, rtol=0, atol=1e-12), "asammdf disagrees with the raw writer"
    assert np.array_equal(np.array(got["cos_wave"]["values"], dtype=np.float32), v2)
    assert got["be_counter"]["values"] == [int(x) for x in v2be]
    assert got["flagged"]["values"] == [int(x) for x, i in zip(v3, inval3) if not i], got["flagged"]


def bitfield_fixture():
    """Integer channels at odd bit offsets and counts, little- and big-endian, signed and not, in one
    sorted group with a 16-byte payload of random bits: asammdf's decoding is the reference."""
    w = RawWriter()
    rng = np.random.default_rng(7)
    n = 64
    t = np.arange(n) / 50.0
    payload = rng.integers(0, 256, size=(n, 16), dtype=np.uint8)
    specs = [
        ("t", 2, F64, 0, 0, 64, "s", 0, 0, 0),
        ("u12_at_4", 0, U_LE, 8, 4, 12, "", 0, 0, 0),
        ("i10_at_3", 0, I_LE, 10, 3, 10, "", 0, 0, 0),
        ("u1_flag", 0, U_LE, 11, 7, 1, "", 0, 0, 0),
        ("u5_scaled", 0, U_LE, 12, 2, 5, "m", w.linear(-1.0, 0.25), 0, 0),
        ("be_u16", 0, U_BE, 13, 0, 16, "", 0, 0, 0),
        ("be_i24", 0, I_BE, 15, 0, 24, "", 0, 0, 0),
        ("be_u12_at_4", 0, U_BE, 18, 4, 12, "", 0, 0, 0),
        ("u64", 0, U_LE, 16, 0, 64, "", 0, 0, 0),
        ("i32_at_1", 0, I_LE, 19, 1, 31, "", 0, 0, 0),
    ]
    cn = w.channels(specs)
    cg = w.group(0, cn, "bit fields", 0, n, 24, 0)
    rec = b"".join(struct.pack("<d", tt) + p.tobytes() for tt, p in zip(t, payload))
    dt = w.block(b"DT", [], rec)
    dg = w.block(b"DG", [0, cg, dt, 0], struct.pack("<B7x", 0))
    path = os.path.join(OUT, "bitfields.mf4")
    w.finish(path, dg)
    ref = write_reference(path)
    got = {c["name"]: c["values"] for c in ref["channels"]}
    for k in range(n):  # the little-endian ones by hand, as a check on the writer
        rec = int.from_bytes(payload[k].tobytes(), "little")
        assert got["u12_at_4"][k] == (rec >> 4) & 0xFFF
        raw = (rec >> (2 * 8 + 3)) & 0x3FF
        assert got["i10_at_3"][k] == (raw - 1024 if raw & 0x200 else raw)
        assert got["u1_flag"][k] == (rec >> (3 * 8 + 7)) & 1


def rav4_fixture():
    """The measured RAV4 minute decoded with cantools into CANedge-like decoded channels: one
    group per CAN message, raw integer values with the DBC's linear conversion, deflate-compressed."""
    import cantools

    db = cantools.database.load_file(os.path.join(RAV4, "toyota_2017.dbc"), strict=False)
    wanted = {
        "STEER_ANGLE_SENSOR": ["STEER_ANGLE", "STEER_FRACTION"],
        "KINEMATICS": ["ACCEL_Y", "YAW_RATE"],
        "SPEED": ["SPEED"],
        "STEER_TORQUE_SENSOR": ["STEER_TORQUE_DRIVER", "STEER_TORQUE_EPS"],
    }
    frames = {m: ([], []) for m in wanted}
    ids = {db.get_message_by_name(m).frame_id: m for m in wanted}
    with open(os.path.join(RAV4, "rav4_2018-08-02_seg40.log")) as f:
        for line in f:
            ts, iface, frame = line.split()
            if iface != "can0":
                continue
            can_id, data = frame.split("#")
            name = ids.get(int(can_id, 16))
            if name:
                frames[name][0].append(float(ts[1:-1]))
                frames[name][1].append(bytes.fromhex(data))
    mdf = MDF(version="4.10")
    header(mdf, "comma2k19 RAV4 minute, decoded with cantools (MIT, see LICENSE-comma2k19)")
    for msg_name, signals in wanted.items():
        msg = db.get_message_by_name(msg_name)
        times, datas = frames[msg_name]
        t = np.array(times) - 46408.0
        sigs = []
        for sname in signals:
            s = msg.get_signal_by_name(sname)
            raw = [msg.decode(d, decode_choices=False, scaling=False, allow_truncated=True)[sname] for d in datas]
            dtype = np.int32 if s.is_signed else np.uint32
            conv = None if (s.scale, s.offset) == (1, 0) else {"a": float(s.scale), "b": float(s.offset)}
            sigs.append(Signal(np.array(raw, dtype=dtype), t, unit=s.unit or "", name=sname, conversion=conv, comment=s.comment or ""))
        mdf.append(sigs, acq_name=msg_name, comment=f"CAN id 0x{msg.frame_id:X}")
    write_reference(save(mdf, "rav4_decoded", compression=1))


def main():
    os.makedirs(OUT, exist_ok=True)
    asammdf_fixtures()
    for k in (1, 2, 4, 8):
        unsorted_fixture(k)
    bitfield_fixture()
    if os.path.isdir(RAV4):
        rav4_fixture()
    else:
        print(f"skipping the RAV4 fixture: {RAV4} not found", file=sys.stderr)
    for f in sorted(os.listdir(OUT)):
        print(f, os.path.getsize(os.path.join(OUT, f)))


if __name__ == "__main__":
    main()
