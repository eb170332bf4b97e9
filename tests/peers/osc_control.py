"""Sends rigmap's control messages with python-osc, signed as the README describes, for
rigmap's e-stop tests (and as a worked example for users).

    python3 osc_control.py HOST PORT COMMAND [SECRET [STAMP_MS]]

COMMAND is estop or release. With SECRET the message is signed: the stamp (the clock in
milliseconds since the Unix epoch, or STAMP_MS) and the HMAC-SHA256 of "ADDRESS\\nSTAMP" under
the secret, in hexadecimal. Prints the stamp it used.
"""

import hashlib
import hmac
import sys
import time

from pythonosc.osc_message_builder import OscMessageBuilder
from pythonosc.udp_client import UDPClient

host, port, command = sys.argv[1], int(sys.argv[2]), sys.argv[3]
address = "/rigmap/" + command
m = OscMessageBuilder(address=address)
stamp = None
if len(sys.argv) > 4:
    secret = sys.argv[4].encode()
    stamp = int(sys.argv[5]) if len(sys.argv) > 5 else int(time.time() * 1000)
    mac = hmac.new(secret, f"{address}\n{stamp}".encode(), hashlib.sha256).hexdigest()
    m.add_arg(stamp, arg_type="h")
    m.add_arg(mac)
UDPClient(host, port).send(m.build())
print(stamp)
