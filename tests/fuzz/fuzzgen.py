"""Seeded random and malformed ROS messages for the node fuzz tests (no tests here)."""

import math
import time

from rclpy.serialization import serialize_message

NASTY = (0.0, -0.0, 1e300, -1e300, 1e154, 1e-320, math.nan, math.inf, -math.inf, 5e-3, -0.02)


def value(rng):
    return rng.choice(NASTY) if rng.random() < 0.4 else rng.uniform(-1, 1) * 10 ** rng.randint(
        -3, 2)


def random_message(cls, rng, k):
    msg = cls()
    for name, kind in msg.get_fields_and_field_types().items():
        if name == 'header':
            ns = int(time.time_ns() + rng.choice([0, 0, 0, 3600e9, -3600e9, -10e9]))
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(max(ns, 0), 10**9)
        elif kind == 'double':
            setattr(msg, name, value(rng))
        elif kind.startswith('double['):
            n = len(getattr(msg, name))
            setattr(msg, name, [value(rng) for _ in range(n)])
        elif kind == 'boolean':
            setattr(msg, name, rng.random() < 0.8)
        elif kind.startswith('boolean['):
            n = len(getattr(msg, name))
            setattr(msg, name, [rng.random() < 0.8 for _ in range(n)])
        elif kind == 'uint64':
            setattr(msg, name, k if rng.random() < 0.9 else rng.getrandbits(64))
        elif kind in ('uint8', 'int8'):
            setattr(msg, name, rng.randrange(0, 8))
        elif kind == 'string':
            setattr(msg, name, rng.choice(['', '7dof', 'x' * 300, 'fault']))
    return msg


def payload(cls, rng, k):
    """A message, or raw bytes: random, cut or with flipped bytes."""
    msg = random_message(cls, rng, k)
    r = rng.random()
    if r < 0.6:
        return msg
    raw = bytearray(serialize_message(msg))
    if r < 0.75:
        return bytes(raw[:rng.randrange(4, len(raw))])
    if r < 0.9:
        for _ in range(rng.randrange(1, 6)):
            raw[rng.randrange(len(raw))] = rng.getrandbits(8)
        return bytes(raw)
    return bytes(rng.getrandbits(8) for _ in range(rng.randrange(4, 200)))
