"""Sends skeletons over OSC with python-osc, as OSCeleton, NI mate or KinectV2-OSC would, for
rigmap's OSC input tests.

    python3 osc_send.py PORT SCENARIO [ARGS]

Scenarios:
  users      OSCeleton bundles for users 1 and 2, then user 1 lost mid-stream
  nimate     NI mate basic messages ending in /NI_mate_sync
  flood N S  N OSCeleton bundles a second for S seconds; the torso's x carries a counter
  arm S A... OSCeleton bundles in millimetres (-xr), 30 a second, user 1 standing in a T-pose
             with the left arm raised by A degrees, for S seconds per angle given
"""

import math
import sys
import time

from pythonosc.osc_bundle_builder import IMMEDIATELY, OscBundleBuilder
from pythonosc.osc_message_builder import OscMessageBuilder
from pythonosc.udp_client import UDPClient

JOINTS = ["head", "neck", "torso", "l_shoulder", "l_elbow", "l_hand", "r_shoulder", "r_elbow",
          "r_hand", "l_hip", "l_knee", "l_foot", "r_hip", "r_knee", "r_foot"]


def message(addr, *args):
    m = OscMessageBuilder(address=addr)
    for a in args:
        m.add_arg(a)
    return m.build()


def frame(user, x, y=0.4, z=1.5):
    b = OscBundleBuilder(IMMEDIATELY)
    for k, j in enumerate(JOINTS):
        b.add_content(message("/joint", j, user, float(x), float(y + 0.01 * k), float(z)))
    return b.build()


# NiTE's T-pose in performer space (metres: +x the performer's left, +y up, +z facing).
T_POSE = {"head": (0, 1.65, 0), "neck": (0, 1.45, 0), "torso": (0, 1.15, 0),
          "l_shoulder": (0.18, 1.42, 0), "l_elbow": (0.46, 1.42, 0), "l_hand": (0.74, 1.42, 0),
          "r_shoulder": (-0.18, 1.42, 0), "r_elbow": (-0.46, 1.42, 0), "r_hand": (-0.74, 1.42, 0),
          "l_hip": (0.10, 0.92, 0), "l_knee": (0.10, 0.50, 0), "l_foot": (0.10, 0.08, 0),
          "r_hip": (-0.10, 0.92, 0), "r_knee": (-0.10, 0.50, 0), "r_foot": (-0.10, 0.08, 0)}


def arm_frame(user, angle_deg):
    """The T-pose, the left arm raised by angle_deg, as OSCeleton's real-world millimetres:
    the sensor looks at the performer from 2.5 m, so its X is the performer's right."""
    joints = dict(T_POSE)
    a = math.radians(angle_deg)
    sx, sy, sz = joints["l_shoulder"]
    joints["l_elbow"] = (sx + 0.28 * math.cos(a), sy + 0.28 * math.sin(a), sz)
    joints["l_hand"] = (sx + 0.56 * math.cos(a), sy + 0.56 * math.sin(a), sz)
    b = OscBundleBuilder(IMMEDIATELY)
    for j in JOINTS:
        x, y, z = joints[j]
        b.add_content(message("/joint", j, user, -1000.0 * x, 1000.0 * y - 1000.0, 2500.0 - 1000.0 * z))
    return b.build()


def main():
    port, scenario = int(sys.argv[1]), sys.argv[2]
    c = UDPClient("127.0.0.1", port)
    if scenario == "users":
        c.send(message("/new_user", 1))
        c.send(message("/new_skel", 1))
        for k in range(20):
            c.send(frame(1, 0.30 + 0.001 * k))
            c.send(frame(2, 0.70))
            time.sleep(0.01)
        c.send(message("/lost_user", 1))
        for k in range(20):
            c.send(frame(2, 0.70 + 0.001 * k))
            time.sleep(0.01)
    elif scenario == "nimate":
        for k in range(10):
            c.send(message("/Left_Hand", 0.4, 1.2 + 0.01 * k, 2.0))
            c.send(message("/Right_Hand", -0.4, 1.2, 2.0))
            c.send(message("/Head", 0.0, 1.7, 2.0))
            c.send(message("/NI_mate_sync"))
            time.sleep(0.01)
    elif scenario == "arm":
        seconds = float(sys.argv[3])
        c.send(message("/new_user", 1))
        c.send(message("/new_skel", 1))
        for angle in sys.argv[4:]:
            end = time.time() + seconds
            while time.time() < end:
                c.send(arm_frame(1, float(angle)))
                time.sleep(1 / 30)
            print(f"sent {angle}", flush=True)
    elif scenario == "flood":
        rate, seconds = int(sys.argv[3]), float(sys.argv[4])
        # Bundles for 1000 counter values are built once, then sent round.
        frames = [frame(1, 0.5, z=1.0 + k / 1000.0).dgram for k in range(1000)]
        n = int(rate * seconds)
        start = time.perf_counter()
        for k in range(n):
            c._sock.sendto(frames[k % 1000], ("127.0.0.1", port))
            if k % 100 == 0:
                ahead = k / rate - (time.perf_counter() - start)
                if ahead > 0:
                    time.sleep(ahead)
        took = time.perf_counter() - start
        # The last frame sent, again, once the flood has drained: what the reader must end on
        # (a flood this size overflows the socket buffer now and then, which UDP allows).
        for _ in range(3):
            time.sleep(0.05)
            c._sock.sendto(frames[(n - 1) % 1000], ("127.0.0.1", port))
        print(f"sent {n} in {took:.3f} s, last {(n - 1) % 1000}", flush=True)
    else:
        sys.exit(f"unknown scenario {scenario}")


main()
