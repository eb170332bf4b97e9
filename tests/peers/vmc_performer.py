"""A VMC performer written from the protocol's specification (https://protocol.vmc.info),
sending with python-osc, for rigmap's VMC input tests.

    python3 vmc_performer.py PORT SECONDS ANGLE_DEG

Sends, 60 times a second for SECONDS, one bundle per frame as VMC performers do (Root/Pos, a
Bone/Pos for each bone, OK, T): a normalised humanoid (every bone's rest rotation the identity)
in the T-pose, in Unity's frame (metres, +Y up, facing +Z, its left toward -X), with the left
upper arm raised ANGLE_DEG above the horizontal (a turn about +Z by -ANGLE_DEG, which carries
the arm's -X toward +Y), the root 1 m to the avatar's right (+X). Bone positions are the
humanoid's localPosition offsets.
"""

import math
import sys
import time

from pythonosc.osc_bundle_builder import IMMEDIATELY, OscBundleBuilder
from pythonosc.osc_message_builder import OscMessageBuilder
from pythonosc.udp_client import UDPClient

# (bone, localPosition in its parent) for a 1.75 m avatar.
BONES = [
    ("Hips", (0.0, 0.95, 0.0)), ("Spine", (0.0, 0.10, 0.0)), ("Chest", (0.0, 0.14, 0.0)),
    ("Neck", (0.0, 0.25, 0.0)), ("Head", (0.0, 0.09, 0.0)),
    ("LeftShoulder", (-0.03, 0.21, 0.0)), ("LeftUpperArm", (-0.14, 0.01, 0.0)),
    ("LeftLowerArm", (-0.29, 0.0, 0.0)), ("LeftHand", (-0.26, 0.0, 0.0)),
    ("RightShoulder", (0.03, 0.21, 0.0)), ("RightUpperArm", (0.14, 0.01, 0.0)),
    ("RightLowerArm", (0.29, 0.0, 0.0)), ("RightHand", (0.26, 0.0, 0.0)),
    ("LeftUpperLeg", (-0.09, -0.02, 0.0)), ("LeftLowerLeg", (0.0, -0.42, 0.0)),
    ("LeftFoot", (0.0, -0.43, 0.0)), ("LeftToes", (0.0, -0.06, 0.13)),
    ("RightUpperLeg", (0.09, -0.02, 0.0)), ("RightLowerLeg", (0.0, -0.42, 0.0)),
    ("RightFoot", (0.0, -0.43, 0.0)), ("RightToes", (0.0, -0.06, 0.13)),
]


def message(addr, *args):
    m = OscMessageBuilder(address=addr)
    for a in args:
        m.add_arg(a)
    return m.build()


def main():
    port, seconds, angle = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3])
    c = UDPClient("127.0.0.1", port)
    half = math.radians(-angle) / 2
    raised = (0.0, 0.0, math.sin(half), math.cos(half))
    start = time.time()
    while time.time() < start + seconds:
        b = OscBundleBuilder(IMMEDIATELY)
        b.add_content(message("/VMC/Ext/Root/Pos", "root", 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0))
        for name, (x, y, z) in BONES:
            q = raised if name == "LeftUpperArm" else (0.0, 0.0, 0.0, 1.0)
            b.add_content(message("/VMC/Ext/Bone/Pos", name, x, y, z, *q))
        b.add_content(message("/VMC/Ext/OK", 1, 3, 0, 1))
        b.add_content(message("/VMC/Ext/T", float(time.time() - start)))
        c.send(b.build())
        time.sleep(1 / 60)
    print("sent", flush=True)


if __name__ == "__main__":
    main()
