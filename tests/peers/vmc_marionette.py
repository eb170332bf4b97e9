"""A VMC marionette written from the protocol's specification (https://protocol.vmc.info,
Performer → Marionette), decoding with python-osc, for rigmap's VMC output tests.

    python3 vmc_marionette.py PORT SECONDS [--until-stdin-closes]

Binds 127.0.0.1:PORT, prints "ready", listens for SECONDS (or, with --until-stdin-closes, until
its standard input closes, for at most SECONDS), then prints one JSON object:
{"datagrams": n, "max_bytes": b, "errors": [...], "bones": {name: [px, py, pz, qx, qy, qz, qw]},
 "root": [...], "ok": [args], "ok_seen": [[args], ...], "times": [t, ...], "frames": n,
 "world": {name: [x, y, z]}}: the last of each, and every distinct OK.
`errors` lists every departure from the specification seen: an address it does not define, a
message whose type tags differ from its definition (",sfffffff" for Root/Pos and Bone/Pos,
",i", ",iii" or ",iiii" for OK, ",f" for T), a bone name that is not one of Unity's
HumanBodyBones, a datagram over 1500 bytes, a quaternion that is not of unit length. `world`
holds each bone's head by forward kinematics in Unity's frame (localPosition and localRotation
down the humanoid hierarchy from the root), as a marionette would pose its avatar.
"""

import json
import math
import select
import socket
import sys
import time

from pythonosc.osc_bundle import OscBundle
from pythonosc.osc_message import OscMessage

from osc_recv import types_of

HUMAN_BODY_BONES = [
    "Hips", "LeftUpperLeg", "RightUpperLeg", "LeftLowerLeg", "RightLowerLeg", "LeftFoot",
    "RightFoot", "Spine", "Chest", "Neck", "Head", "LeftShoulder", "RightShoulder",
    "LeftUpperArm", "RightUpperArm", "LeftLowerArm", "RightLowerArm", "LeftHand", "RightHand",
    "LeftToes", "RightToes", "LeftEye", "RightEye", "Jaw", "UpperChest",
] + [f"{side}{finger}{part}" for side in ("Left", "Right")
     for finger in ("Thumb", "Index", "Middle", "Ring", "Little")
     for part in ("Proximal", "Intermediate", "Distal")]

# Unity's humanoid hierarchy, each bone's parent (the nearest one a rig has is used).
PARENT = {
    "Spine": ["Hips"], "Chest": ["Spine"], "UpperChest": ["Chest"],
    "Neck": ["UpperChest", "Chest", "Spine"], "Head": ["Neck"],
    "LeftUpperLeg": ["Hips"], "RightUpperLeg": ["Hips"],
    "LeftLowerLeg": ["LeftUpperLeg"], "RightLowerLeg": ["RightUpperLeg"],
    "LeftFoot": ["LeftLowerLeg"], "RightFoot": ["RightLowerLeg"],
    "LeftToes": ["LeftFoot"], "RightToes": ["RightFoot"],
}
for side in ("Left", "Right"):
    PARENT[f"{side}Shoulder"] = ["UpperChest", "Chest", "Spine"]
    PARENT[f"{side}UpperArm"] = [f"{side}Shoulder", "UpperChest", "Chest", "Spine"]
    PARENT[f"{side}LowerArm"] = [f"{side}UpperArm"]
    PARENT[f"{side}Hand"] = [f"{side}LowerArm"]

TYPES = {"/VMC/Ext/Root/Pos": {"sfffffff", "sfffffffffffff"},
         "/VMC/Ext/Bone/Pos": {"sfffffff"},
         "/VMC/Ext/OK": {"i", "iii", "iiii"},
         "/VMC/Ext/T": {"f"}}


def qmul(a, b):
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz)


def qrot(q, v):
    x, y, z, w = qmul(qmul(q, (v[0], v[1], v[2], 0.0)), (-q[0], -q[1], -q[2], q[3]))
    return (x, y, z)


def messages(data, errors):
    if OscBundle.dgram_is_bundle(data):
        for c in OscBundle(data):
            if isinstance(c, OscBundle):
                yield from messages(c.dgram, errors)
            else:
                yield c
    else:
        yield OscMessage(data)


def main():
    port, seconds = int(sys.argv[1]), float(sys.argv[2])
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", port))
    print("ready", flush=True)
    out = {"datagrams": 0, "max_bytes": 0, "errors": [], "bones": {}, "root": None, "ok": None, "ok_seen": [],
           "times": [], "frames": 0}
    until_closed = "--until-stdin-closes" in sys.argv[3:]
    end = time.time() + seconds
    while time.time() < end:
        watched = [s, sys.stdin] if until_closed else [s]
        ready, _, _ = select.select(watched, [], [], 0.1)
        if sys.stdin in ready:
            if not sys.stdin.readline():
                break
            continue
        if s not in ready:
            continue
        data = s.recv(65536)
        out["datagrams"] += 1
        out["max_bytes"] = max(out["max_bytes"], len(data))
        if len(data) > 1500:
            out["errors"].append(f"a datagram of {len(data)} bytes")
        for m in messages(data, out["errors"]):
            t = types_of(m.dgram)
            if m.address not in TYPES:
                out["errors"].append(f"unknown address {m.address}")
                continue
            if t not in TYPES[m.address]:
                out["errors"].append(f"{m.address} with types {t}")
                continue
            p = list(m.params)
            if m.address in ("/VMC/Ext/Bone/Pos", "/VMC/Ext/Root/Pos"):
                q = p[4:8]
                if abs(math.sqrt(sum(c * c for c in q)) - 1) > 1e-3:
                    out["errors"].append(f"{p[0]}: a quaternion of length {q}")
                if m.address == "/VMC/Ext/Root/Pos":
                    if p[0] != "root":
                        out["errors"].append(f"Root/Pos named {p[0]}")
                    out["root"] = p[1:8]
                elif p[0] not in HUMAN_BODY_BONES:
                    out["errors"].append(f"not a HumanBodyBones name: {p[0]}")
                else:
                    out["bones"][p[0]] = p[1:8]
            elif m.address == "/VMC/Ext/OK":
                out["ok"] = p
                if p not in out["ok_seen"]:
                    out["ok_seen"].append(p)
            elif m.address == "/VMC/Ext/T":
                out["times"].append(p[0])
                out["frames"] += 1
    world = {}
    rot = {}
    if out["root"] and "Hips" in out["bones"]:
        r = out["root"]
        order = ["Hips"] + [b for b in PARENT if b in out["bones"]]
        for b in order:
            if b not in out["bones"]:
                continue
            lp, lq = out["bones"][b][:3], out["bones"][b][3:7]
            if b == "Hips":
                pp, pq = r[:3], r[3:7]
            else:
                parent = next((c for c in PARENT[b] if c in world), None)
                if parent is None:
                    continue
                pp, pq = world[parent], rot[parent]
            off = qrot(pq, lp)
            world[b] = [pp[k] + off[k] for k in range(3)]
            rot[b] = qmul(pq, lq)
    out["world"] = world
    out["times"] = out["times"][-5:]
    print(json.dumps(out), flush=True)


if __name__ == "__main__":
    main()
