"""Receives DMX over Ethernet with maintained third-party decoders, for rigmap's DMX output
tests: sACN (E1.31) through the `sacn` package's packet parser, Art-Net through stupidArtnet's
receiving server.

    python3 dmx_recv.py sacn|artnet PORT SECONDS UNIVERSE

Binds 127.0.0.1:PORT (artnet: every address, as stupidArtnet does), prints "ready", listens for
SECONDS from the first packet (so a sender slow to start on a loaded machine still fills the
window; at most FIRST_WAIT seconds are waited for that first packet), then prints one JSON
object: {"packets": [{"t": seconds, "universe": u, "data": [the first 32 slots], ...}]}, with, for sACN, each packet's "sequence", "priority", "source",
"terminated", "start_code" and "cid"; for Art-Net, what stupidArtnet passes its listener for
UNIVERSE (a Port-Address), in order (it drops out-of-sequence packets itself).
"""

import json
import socket
import sys
import time

FIRST_WAIT = 30.0


def sacn_packets(port, seconds):
    from sacn.messages.data_packet import DataPacket
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", port))
    s.settimeout(0.1)
    print("ready", flush=True)
    start = None
    ready = time.time()
    packets = []
    while time.time() < (start + seconds if start else ready + FIRST_WAIT):
        try:
            data = s.recv(2048)
        except socket.timeout:
            continue
        if start is None:
            start = time.time()
        p = DataPacket.make_data_packet(list(data))
        packets.append({"t": time.time() - start, "universe": p.universe,
                        "data": list(p.dmxData[:32]), "sequence": p.sequence,
                        "priority": p.priority, "source": p.sourceName,
                        "terminated": p.option_StreamTerminated,
                        "start_code": p.dmxStartCode, "cid": list(p.cid), "bytes": len(data)})
    return packets


def artnet_packets(port, seconds, universe):
    from stupidArtnet import StupidArtnetServer
    packets = []
    start = []

    def got(data):
        if not start:
            start.append(time.time())
        packets.append({"t": time.time() - start[0], "universe": universe,
                        "data": list(data[:32]), "slots": len(data)})

    server = StupidArtnetServer(port=port)
    server.register_listener(universe=universe, is_simplified=True, callback_function=got)
    time.sleep(0.2)
    print("ready", flush=True)
    ready = time.time()
    while not start and time.time() < ready + FIRST_WAIT:
        time.sleep(0.05)
    if start:
        time.sleep(max(0.0, start[0] + seconds - time.time()))
    server.close()
    return packets


def main():
    proto, port = sys.argv[1], int(sys.argv[2])
    seconds, universe = float(sys.argv[3]), int(sys.argv[4])
    if proto == "sacn":
        packets = sacn_packets(port, seconds)
    else:
        packets = artnet_packets(port, seconds, universe)
    print(json.dumps({"packets": packets}), flush=True)


if __name__ == "__main__":
    main()
