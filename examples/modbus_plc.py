#!/usr/bin/env python3
"""A PLC-style controller over Modbus TCP for surfvib's Modbus device.

    surfvib run --controller modbus --modbus-listen 127.0.0.1:1502 --duration 60
    python3 examples/modbus_plc.py --port 1502

Every --period (default 0.1 s) it reads the input registers (sensor values),
writes the heartbeat, and once a second steps the amplitude up while the
surface RMS stays below --max-rms (m/s2), down when it is above, at a fixed
frequency. It stops when the plant's status says the run is over, or after
--seconds. Register addresses are those `surfvib modbus-map` prints.

--garbage instead writes refused values (NaN, out of range, half a float,
an unknown address, a coil) and prints each exception code it got, then
exits. --stop-heartbeat-after S stops writing the heartbeat after S seconds
(the device then stops commanding and the plant's watchdog trips).
Needs `pip install pymodbus`.
"""

import argparse
import struct
import sys
import time

from pymodbus.client import ModbusTcpClient
from pymodbus.exceptions import ConnectionException

# Input registers (function code 4).
SIM_TIME, HOOK_LOAD, SURFACE_RMS, WOB, APPLIED_AMPLITUDE, STATUS = 0, 2, 6, 8, 16, 20
INPUT_COUNT = 23
FINAL = 8
# Holding registers (function codes 3, 6, 16).
ENABLE, AMPLITUDE, FREQUENCY, HEARTBEAT = 0, 1, 3, 5


def words(x, order):
    hi, lo = struct.unpack(">HH", struct.pack(">f", x))
    return [hi, lo] if order == "big" else [lo, hi]


def value(regs, addr, order):
    a, b = regs[addr], regs[addr + 1]
    hi, lo = (a, b) if order == "big" else (b, a)
    return struct.unpack(">f", struct.pack(">HH", hi, lo))[0]


def connect(port, seconds=10.0):
    deadline = time.monotonic() + seconds
    while True:
        c = ModbusTcpClient("127.0.0.1", port=port, timeout=2)
        if c.connect():
            return c
        if time.monotonic() > deadline:
            sys.exit(f"no Modbus device on 127.0.0.1:{port}")
        time.sleep(0.1)


def garbage(c, port, order):
    # One accepted write (a heartbeat) makes this client the writer.
    if c.write_register(HEARTBEAT, 1).isError():
        sys.exit("the heartbeat write was refused")
    for what, call in [
        ("nan amplitude", lambda: c.write_registers(AMPLITUDE, words(float("nan"), order))),
        ("amplitude 1000 kN", lambda: c.write_registers(AMPLITUDE, words(1000.0, order))),
        ("frequency 0 Hz", lambda: c.write_registers(FREQUENCY, words(0.0, order))),
        ("enable 7", lambda: c.write_register(ENABLE, 7)),
        ("half a float", lambda: c.write_register(AMPLITUDE, 0)),
        ("unknown address", lambda: c.write_register(100, 1)),
        ("read past the end", lambda: c.read_input_registers(INPUT_COUNT - 1, count=2)),
        ("a coil", lambda: c.write_coil(0, True)),
    ]:
        r = call()
        code = getattr(r, "exception_code", None) if r.isError() else None
        print(f"{what}: exception {code}")
    # Several clients may read; only the writer writes.
    other = connect(port)
    r = other.read_input_registers(0, count=INPUT_COUNT)
    print(f"second client read: {'ok' if not r.isError() else r}")
    r = other.write_register(HEARTBEAT, 2)
    print(f"second client write: exception {getattr(r, 'exception_code', None) if r.isError() else None}")
    other.close()


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--port", type=int, default=1502)
    p.add_argument("--word-order", choices=["big", "little"], default="big")
    p.add_argument("--period", type=float, default=0.1, help="s")
    p.add_argument("--seconds", type=float, default=3600.0, help="stop after this, s")
    p.add_argument("--frequency", type=float, default=10.0, help="Hz")
    p.add_argument("--max-rms", type=float, default=6.0, help="surface RMS ceiling, m/s2")
    p.add_argument("--garbage", action="store_true")
    p.add_argument("--stop-heartbeat-after", type=float, help="s")
    a = p.parse_args()
    o = a.word_order
    c = connect(a.port)
    if a.garbage:
        garbage(c, a.port, o)
        return 0
    amplitude, beat, start = 5.0, 0, time.monotonic()
    c.write_registers(ENABLE, [1] + words(amplitude, o) + words(a.frequency, o) + [beat])
    try:
        run(c, a, amplitude, beat, start)
    except (ConnectionException, ConnectionError):
        # The device goes when the run ends; a poll can miss the final status.
        # pymodbus raises its own exception for a closed connection, but a
        # reset one (the device's socket closed mid-request) reaches us as
        # the socket's ConnectionResetError.
        print("the device closed the connection: the run is over")
    c.close()
    return 0


def run(c, a, amplitude, beat, start):
    o = a.word_order
    last_step = start
    while time.monotonic() - start < a.seconds:
        r = c.read_input_registers(0, count=INPUT_COUNT)
        if r.isError():
            sys.exit(f"read failed: {r}")
        regs = r.registers
        if regs[STATUS] & FINAL:
            break
        now = time.monotonic()
        if a.stop_heartbeat_after is None or now - start < a.stop_heartbeat_after:
            beat = (beat + 1) % 65536
            c.write_register(HEARTBEAT, beat)
        if now - last_step >= 1.0:
            last_step = now
            rms = value(regs, SURFACE_RMS, o)
            amplitude = max(0.0, amplitude - 2.5) if rms > a.max_rms else min(50.0, amplitude + 2.5)
            w = c.write_registers(AMPLITUDE, words(amplitude, o))
            if w.isError():
                sys.exit(f"amplitude write refused: {w}")
            print(
                f"t {value(regs, SIM_TIME, o):7.2f} s  WOB {value(regs, WOB, o):8.2f} kN  "
                f"surface RMS {rms:6.3f} m/s2  amplitude {amplitude:5.1f} kN"
            )
        time.sleep(a.period)


if __name__ == "__main__":
    sys.exit(main())
