#!/usr/bin/env python3
"""Writes the golden protocol vectors in this folder.

Independent of the C++ code: every packet is laid out with Python's struct module
straight from the field tables in ../shared/spec/servosila.md ('<' = little-endian,
no padding). The C++ tests (test/unit/protocol_test.cpp) build the same packets from
the same formulas and compare bytes and decoded fields. Run from anywhere:
    python3 test/data/make_golden.py
"""
import os
import struct

HERE = os.path.dirname(os.path.abspath(__file__))

CONTROL = struct.Struct('<B16h16Bd')           # 1 + 32 + 16 + 8 = 57
MOTOR = struct.Struct('<BBBIhhHIhhBH')         # 24
TELEMETRY_HEAD = struct.Struct('<BQB')         # 10
assert CONTROL.size == 57 and MOTOR.size == 24 and TELEMETRY_HEAD.size == 10


def motor(i):
    """Motor slot i of the 'full' telemetry vector: a distinct value in every field."""
    return MOTOR.pack(
        i + 1,                                   # device id
        0x10 + i,                                # state
        0x20 + i,                                # mode
        (0x01020304 * (i + 1)) & 0xFFFFFFFF,     # position
        -1000 * (i + 1),                         # speed
        100 * i - 300,                           # amps
        0x8000 | i,                              # status bits
        0xF0000000 + i,                          # position command
        32767 - i,                               # speed command
        -32768 + i,                              # amps command
        i % 2,                                   # fault detected
        0xFF00 + i)                              # faults counter


def telemetry(count, frame_type=2, tick=0x0102030405060708):
    body = b''.join(motor(i) for i in range(10))
    return TELEMETRY_HEAD.pack(frame_type, tick, count) + body + bytes(25)


def write(name, data):
    with open(os.path.join(HERE, name), 'wb') as f:
        f.write(data)
    print('%-32s %3d bytes' % (name, len(data)))


# Drive forward at 0.3 m/s with the default mapping: AXIS[1] = -round(0.3 * 72021.73913).
write('control_forward_0.3.bin',
      CONTROL.pack(1, 0, -round(0.3 * 72021.73913), *([0] * 14), *([0] * 16), 0.0))
# Turn left at 0.5 rad/s: AXIS[0] = -round(0.5 * 24000) = -12000.
write('control_left_0.5.bin', CONTROL.pack(1, -12000, 0, *([0] * 14), *([0] * 16), 0.0))
# Every field distinct: axis i = (i - 8) * 4095, button i = i % 3, double 1.5.
write('control_all_fields.bin',
      CONTROL.pack(7, *[(i - 8) * 4095 for i in range(16)], *[i % 3 for i in range(16)], 1.5))
write('telemetry_full.bin', telemetry(10))
write('telemetry_three_motors.bin', telemetry(3))
