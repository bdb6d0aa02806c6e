#!/usr/bin/env python3
"""The FRI codec against an independent protobuf implementation.

Compiles drivers/kuka_fri/proto/fri.proto with protoc for Debian's
python3-protobuf, then
  1. decodes every command message our encoder writes (random values, both
     framings) with python's parser and compares every field, and compares
     our bytes with python's own serialisation of the same message;
  2. encodes random monitoring messages with python (random subsets of the
     fields, random values, 1.x and 2.x fields) and has our decoder read
     them, comparing every value it reports, bit for bit.
Prints the counts; exits non-zero on any difference.

usage: fri_protobuf_crosscheck.py FRI_WIRE PROTO [N]
"""
import json
import math
import os
import random
import struct
import subprocess
import sys
import tempfile
import zlib


def frame(body, framing):
    if framing == "bare":
        return body
    return struct.pack("<I", len(body)) + body + struct.pack("<I", zlib.crc32(body) & 0xFFFFFFFF)


def unframe(data, framing):
    if framing == "bare":
        return data
    n = struct.unpack("<I", data[:4])[0]
    assert n == len(data) - 8, "length prefix"
    body = data[4:4 + n]
    assert struct.unpack("<I", data[4 + n:])[0] == zlib.crc32(body) & 0xFFFFFFFF, "crc"
    return body


def same(a, b):
    return struct.pack("<d", a) == struct.pack("<d", b)


def main():
    fri_wire, proto = sys.argv[1], sys.argv[2]
    n = int(sys.argv[3]) if len(sys.argv) > 3 else 500
    tmp = tempfile.mkdtemp(prefix="fri-xcheck-")
    subprocess.run(["protoc", "-I", os.path.dirname(proto), "--python_out", tmp, proto], check=True)
    sys.path.insert(0, tmp)
    import fri_pb2  # noqa: E402

    failures = 0
    # 1. our commands, python's parser
    commands = 0
    for framing in ("bare", "crc32"):
        out = subprocess.run([fri_wire, "encode-commands", framing, str(n), "7", tmp], check=True,
                             capture_output=True, text=True).stdout
        for line in out.splitlines():
            want = json.loads(line)
            data = open(want["file"], "rb").read()
            msg = fri_pb2.FRICommandMessage()
            msg.ParseFromString(unframe(data, framing))
            ok = (msg.header.messageIdentifier == 0x34001 and msg.header.sequenceCounter == want["sequence"]
                  and msg.header.reflectedSequenceCounter == want["reflected"])
            if "q" in want:
                vals = list(msg.commandData.jointPosition.value)
                ok = ok and msg.HasField("commandData") and len(vals) == 7 and all(
                    same(a, b) for a, b in zip(vals, want["q"]))
            else:
                ok = ok and not msg.commandData.HasField("jointPosition")
            # Byte for byte what python writes for the same message (unpacked, field order).
            ok = ok and frame(msg.SerializeToString(), framing) == data
            if not ok:
                failures += 1
                if failures <= 5:
                    print("command mismatch:", want["file"])
            commands += 1

    # 2. python's monitoring messages, our decoder
    rng = random.Random(5)
    monitoring = 0
    files = {"bare": [], "crc32": []}
    expected = {}
    for k in range(n):
        framing = "bare" if k % 2 == 0 else "crc32"
        m = fri_pb2.FRIMonitoringMessage()
        m.header.messageIdentifier = 0x245142
        m.header.sequenceCounter = rng.getrandbits(32)
        m.header.reflectedSequenceCounter = rng.getrandbits(32)
        want = {"sequence": m.header.sequenceCounter, "reflected": m.header.reflectedSequenceCounter}
        if rng.random() < 0.9:
            m.connectionInfo.sessionState = rng.randrange(5)
            m.connectionInfo.quality = rng.randrange(4)
            m.connectionInfo.sendPeriod = rng.choice([1, 2, 5, 10])
            m.connectionInfo.receiveMultiplier = rng.randrange(1, 4)
            want.update(session_state=m.connectionInfo.sessionState, quality=m.connectionInfo.quality,
                        send_period=m.connectionInfo.sendPeriod,
                        receive_multiplier=m.connectionInfo.receiveMultiplier)
        if rng.random() < 0.8:
            ri = m.robotInfo
            ri.numberOfJoints = 7
            ri.safetyState = rng.randrange(4)
            ri.driveState.extend(rng.randrange(3) for _ in range(7))
            ri.operationMode = rng.randrange(3)
            ri.controlMode = rng.randrange(4)
            want.update(joints=7, safety=ri.safetyState, operation_mode=ri.operationMode,
                        control_mode=ri.controlMode, drives=list(ri.driveState))
        for name, field in (("measured_q", "measuredJointPosition"), ("measured_torque", "measuredTorque"),
                            ("commanded_q", "commandedJointPosition"), ("commanded_torque", "commandedTorque"),
                            ("external_torque", "externalTorque")):
            if rng.random() < 0.7:
                vals = [rng.uniform(-200, 200) if rng.random() < 0.9 else rng.choice([0.0, -0.0, 1e-300])
                        for _ in range(7)]
                getattr(m.monitorData, field).value.extend(vals)
                want[name] = vals
        if rng.random() < 0.5:
            m.monitorData.timestamp.sec = rng.getrandbits(32)
            m.monitorData.timestamp.nanosec = rng.randrange(10**9)
            want.update(sec=m.monitorData.timestamp.sec, nanosec=m.monitorData.timestamp.nanosec)
        if rng.random() < 0.5:  # 2.x fields the client does not use: must be skipped
            m.monitorData.externalForce.element.extend(rng.uniform(-50, 50) for _ in range(6))
            m.monitorData.measuredCartesianPose.name = "flange"
            m.monitorData.measuredCartesianPose.element.extend(rng.uniform(-1, 1) for _ in range(7))
            t = m.requestedTransformations.add()
            t.name = "tool" * rng.randrange(1, 10)
            t.element.extend(rng.uniform(-1, 1) for _ in range(12))
        if rng.random() < 0.7:
            vals = [rng.uniform(-3, 3) for _ in range(7)]
            m.ipoData.jointPosition.value.extend(vals)
            m.ipoData.clientCommandMode = 1
            m.ipoData.overlayType = 1
            m.ipoData.trackingPerformance = rng.random()
            want.update(ipo_q=vals, tracking=m.ipoData.trackingPerformance)
        path = os.path.join(tmp, "mon-%d.bin" % k)
        with open(path, "wb") as f:
            f.write(frame(m.SerializeToString(), framing))
        files[framing].append(path)
        expected[path] = want
    for framing, paths in files.items():
        out = subprocess.run([fri_wire, "decode-monitoring", framing] + paths, check=True, capture_output=True,
                             text=True).stdout
        for line in out.splitlines():
            got = json.loads(line)
            want = expected[got.pop("file")]
            ok = "error" not in got and set(got) == set(want)
            for key, value in want.items():
                if not ok:
                    break
                if isinstance(value, list) and value and isinstance(value[0], float):
                    ok = len(got[key]) == 7 and all(same(a, b) for a, b in zip(got[key], value))
                elif isinstance(value, float):
                    ok = same(got[key], value)
                else:
                    ok = got[key] == value
            if not ok:
                failures += 1
                if failures <= 5:
                    print("monitoring mismatch:", want, got)
            monitoring += 1
    print("fri python3-protobuf cross-check: %d command messages decoded by python, %d monitoring messages "
          "encoded by python, %d differences" % (commands, monitoring, failures))
    return 1 if failures or commands != 2 * n or monitoring != n else 0


if __name__ == "__main__":
    sys.exit(main())
