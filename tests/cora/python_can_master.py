#!/usr/bin/env python3
"""An SLCAN master dfc did not write: python-can's `slcan` interface talks to the
simulated PowerCube modules that `dfc cora simulate --can slcan:pty` serves.

Usage: python_can_master.py /dev/pts/N

Scans module ids 1..31 (GetExtended DefVersion), resets and homes the robot's
modules, polls CubeState until HOME_OK, steps module 3 to 0.5 rad in 100 ms with
the protocol notes' frame 0x0E3 [0B 06 00 00 00 3F 64 00], reads ActPos, halts
with the broadcast 0x100 [02] and checks HALTED. Exits non-zero on any mismatch.
"""
import struct
import sys
import time

import can

GET, PUT, ACK = 0x0C0, 0x0E0, 0x0A0
DEF_VERSION, CUBE_STATE, ACT_POS = 0x1D, 0x27, 0x3C
HOME_OK, HALTED = 0x2, 0x4
ROBOT = [3, 4, 5, 6, 15, 21, 7, 8]


def send(bus, ident, data):
    bus.send(can.Message(arbitration_id=ident, data=bytes(data), is_extended_id=False))


def replies(bus, seconds):
    end = time.time() + seconds
    while time.time() < end:
        m = bus.recv(timeout=0.05)
        if m is not None:
            yield m


def ask(bus, module, code, par=None, timeout=1.0):
    data = [code] if par is None else [code, par]
    send(bus, (GET if code == 0x0A else PUT) + module, data)
    for m in replies(bus, timeout):
        if m.arbitration_id == ACK + module and m.data[0] == code and (par is None or m.data[1] == par):
            return bytes(m.data)
    raise SystemExit(f"no reply from module {module} to {data}")


def main():
    path = sys.argv[1]
    bus = can.Bus(interface="slcan", channel=path, bitrate=1_000_000, sleep_after_open=0)
    try:
        t0 = time.time()
        for module in range(1, 32):
            send(bus, GET + module, [0x0A, DEF_VERSION])
        found = {}
        for m in replies(bus, 0.5):
            if ACK < m.arbitration_id <= ACK + 31 and m.data[:2] == bytes([0x0A, DEF_VERSION]):
                found[m.arbitration_id - ACK] = struct.unpack("<H", bytes(m.data[2:4]))[0]
        print(f"found modules {sorted(found)} (firmware {sorted(set(hex(v) for v in found.values()))})")
        assert sorted(found) == sorted(ROBOT), found
        for module in ROBOT:
            ask(bus, module, 0x00)  # reset
            ask(bus, module, 0x01)  # home
        deadline = time.time() + 10
        while True:
            states = {m: struct.unpack("<I", ask(bus, m, 0x0A, CUBE_STATE)[2:6])[0] for m in ROBOT}
            if all(s & HOME_OK for s in states.values()):
                break
            if time.time() > deadline:
                raise SystemExit(f"not homed: {states}")
            time.sleep(0.1)
        print(f"all homed after {time.time() - t0:.2f} s")
        send(bus, 0x0E3, [0x0B, 0x06, 0x00, 0x00, 0x00, 0x3F, 0x64, 0x00])
        ack = None
        for m in replies(bus, 1.0):
            if m.arbitration_id == 0x0A3:
                ack = bytes(m.data)
                break
        assert ack is not None and ack[:2] == bytes([0x0B, 0x06]), ack
        print(f"step acknowledged: 0x0A3 [{ack.hex(' ').upper()}]")
        # 0.5 rad in 100 ms would need 200 rad/s^2: at MaxAcc 10 rad/s^2 the module's
        # ramp takes 2 sqrt(0.5 / 10) = 0.45 s.
        time.sleep(0.7)
        pos = struct.unpack("<f", ask(bus, 3, 0x0A, ACT_POS)[2:6])[0]
        print(f"module 3 at {pos:.4f} rad")
        assert abs(pos - 0.5) < 0.01, pos
        send(bus, 0x100, [0x02])
        time.sleep(0.05)
        state = struct.unpack("<I", ask(bus, 3, 0x0A, CUBE_STATE)[2:6])[0]
        assert state & HALTED, hex(state)
        print(f"after the broadcast halt: CubeState 0x{state:X} (HALTED)")
        print("python-can master: all checks passed")
    finally:
        bus.shutdown()


if __name__ == "__main__":
    main()
