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


def wait_matched(node, pubs, procs, ready=lambda: True, timeout=150):
    """Spin ``node`` until every publisher of ``pubs`` ({topic: publisher}) has a
    subscriber and ``ready()`` holds (node start-up on a loaded machine); asserts it, and
    fails at once when a process of ``procs`` (from stackutil.start_node) has exited."""
    import rclpy
    end = time.monotonic() + timeout
    while time.monotonic() < end and not (ready() and all(
            p.get_subscription_count() for p in pubs.values())):
        for proc in procs:
            assert proc.poll() is None, f'{proc.args[0]} exited: {proc.log.read_text()[-3000:]}'
        rclpy.spin_once(node, timeout_sec=0.1)
    assert all(p.get_subscription_count() for p in pubs.values()), \
        {t: p.get_subscription_count() for t, p in pubs.items()}
    assert ready(), 'the node under test never got ready'


def publish_fuzz(node, pubs, inputs, rng, messages, period_s=0.002, make=None):
    """Publish ``messages`` seeded :func:`payload` s, each on a random topic of ``inputs``
    ({topic: message class}), spinning ``node`` ``period_s`` between them; ``make(topic,
    rng, k)`` may return the payload instead (None: use :func:`payload`). Returns the count
    the tester's rmw refused to publish (raw bytes without a valid CDR encapsulation raise
    RCLError in the publisher)."""
    import rclpy
    from rclpy._rclpy_pybind11 import RCLError
    refused = 0
    for k in range(messages):
        topic = rng.choice(list(inputs))
        msg = make(topic, rng, k) if make is not None else None
        try:
            pubs[topic].publish(payload(inputs[topic], rng, k) if msg is None else msg)
        except RCLError:
            refused += 1
        rclpy.spin_once(node, timeout_sec=period_s)
    return refused


def spin_for(node, seconds):
    """Spin ``node`` for ``seconds`` (s)."""
    import rclpy
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
