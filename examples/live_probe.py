#!/usr/bin/env python3
"""A headless viewer of `surfvib run --live`: Foxglove WebSocket protocol.

    surfvib run --live 127.0.0.1:8765 --duration 60
    python3 examples/live_probe.py --port 8765 --seconds 5

Connects with subprotocol foxglove.sdk.v1, takes the server's channel
advertisements, subscribes to every channel (or --topics) and prints each
message it receives as one JSON line: {"topic", "log_time_ns", "message"}
(the message decoded from its JSON payload). Stops after --seconds, or when
the server closes the connection (the run ended).

--stall S subscribes, reads nothing for S seconds (a viewer that stops
reading: the server's queue for it fills and drops its oldest messages),
then reads on. Needs `pip install websockets`.
"""

import argparse
import json
import struct
import sys
import time

from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

SUBPROTOCOL = "foxglove.sdk.v1"
MESSAGE_DATA = 0x01


def open_viewer(port, deadline):
    while True:
        try:
            return connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL], open_timeout=2,
                           max_size=None)
        except OSError:
            if time.monotonic() > deadline:
                sys.exit(f"no live view on 127.0.0.1:{port}")
            time.sleep(0.1)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--port", type=int, default=8765)
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--topics", help="comma-separated topics (default: all)")
    p.add_argument("--stall", type=float, default=0.0, help="read nothing for this long, s")
    a = p.parse_args()
    start = time.monotonic()
    with open_viewer(a.port, start + 10) as ws:
        return view(ws, a, start)


def view(ws, a, start):
    wanted = set(a.topics.split(",")) if a.topics else None
    topics = {}  # subscription id -> topic
    out = sys.stdout
    try:
        while time.monotonic() - start < a.seconds:
            try:
                frame = ws.recv(timeout=0.5)
            except TimeoutError:
                continue
            if isinstance(frame, str):
                msg = json.loads(frame)
                if msg.get("op") == "serverInfo":
                    print(json.dumps({"server": msg.get("name")}), file=out, flush=True)
                if msg.get("op") == "advertise":
                    subs = []
                    for ch in msg["channels"]:
                        if wanted is None or ch["topic"] in wanted:
                            sid = len(topics) + 1
                            topics[sid] = ch["topic"]
                            subs.append({"id": sid, "channelId": ch["id"]})
                            print(json.dumps({"advertised": ch["topic"], "encoding": ch["encoding"],
                                              "schemaName": ch["schemaName"],
                                              "schemaEncoding": ch.get("schemaEncoding")}),
                                  file=out, flush=True)
                    ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                    if a.stall > 0:
                        time.sleep(a.stall)
                continue
            if frame[0] != MESSAGE_DATA:
                continue
            sid, log_time = struct.unpack_from("<IQ", frame, 1)
            message = json.loads(frame[13:])
            print(json.dumps({"topic": topics.get(sid), "log_time_ns": log_time, "message": message}),
                  file=out, flush=True)
    except ConnectionClosed as e:
        print(json.dumps({"closed": str(e)}), file=out, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
