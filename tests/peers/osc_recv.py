"""Receives OSC with python-osc and prints what it decoded, for rigmap's OSC output tests.

    python3 osc_recv.py PORT SECONDS

Binds 127.0.0.1:PORT, prints "ready", then one JSON line per datagram for SECONDS:
{"size": bytes, "bundle": true|false, "messages": [{"time": t, "address": a, "types": "ffff",
"args": [...]}]}. `time` is the bundle's time tag in Unix seconds (None for a lone message),
`types` the message's OSC type tags as sent.
"""

import json
import socket
import sys
import time

from pythonosc.osc_bundle import OscBundle
from pythonosc.osc_message import OscMessage


def types_of(dgram):
    """The type tag string of a message datagram (after the address)."""
    end = dgram.index(b"\0")
    start = (end + 4) & ~3
    tags = dgram[start:dgram.index(b"\0", start)].decode()
    return tags[1:]


def main():
    port, seconds = int(sys.argv[1]), float(sys.argv[2])
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", port))
    s.settimeout(0.1)
    print("ready", flush=True)
    end = time.time() + seconds
    while time.time() < end:
        try:
            data = s.recv(65536)
        except socket.timeout:
            continue
        bundle = OscBundle.dgram_is_bundle(data)
        if bundle:
            b = OscBundle(data)
            time_tag, contents = b.timestamp, list(b)
        else:
            time_tag, contents = None, [OscMessage(data)]
        messages = [{"time": time_tag, "address": m.address, "types": types_of(m.dgram),
                     "args": list(m.params)} for m in contents]
        print(json.dumps({"size": len(data), "bundle": bundle, "messages": messages}),
              flush=True)


if __name__ == "__main__":
    main()
