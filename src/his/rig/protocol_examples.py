"""The worked examples of docs/rig-udp-protocol.md, made by the codec.

    python -m his.rig.protocol_examples            # print the three hex dumps
    python -m his.rig.protocol_examples --write    # rewrite them in the document

The dumps between ``<!-- worked-example:NAME -->`` markers of the document are this
module's output; tests/unit/rig/test_protocol.py checks that they still are, so the
document cannot drift from :mod:`his.rig.protocol`. The examples use
:data:`EXAMPLE_KEY` (bytes 0x00..0x1f), a published key that no installation may use.
"""

import argparse
import re
from pathlib import Path

import numpy as np

from his.rig import protocol as p
from his.rig.auth import LinkKey
from his.rig.frames import CommandFrame, SensorFrame

#: The documented example key: 32 bytes 00 01 .. 1f (public: for the examples only).
EXAMPLE_KEY = LinkKey.from_bytes(bytes(range(32)), '<example key>')
EPOCH = 0x5EED0001          # link epoch of the sender of every example
PEER_EPOCH = 0xB0B0CAFE     # the receiver's epoch, as the sender last heard it
DOC = Path(__file__).resolve().parents[3] / 'docs' / 'rig-udp-protocol.md'


def example_command():
    """The command frame of the first worked example."""
    return CommandFrame(mode=1, valves=np.array([1, 2, 0, 0], dtype=np.uint8),
                        servo_pressure=np.array([2.0e6, 1.5e6]),
                        post_position=np.array([0.01, 0.01, -0.005, -0.005]),
                        post_velocity=np.array([0.1, 0.1, -0.05, -0.05]),
                        lateral_position=np.array([0.002, -0.002]),
                        lateral_velocity=np.zeros(2))


def example_sensor():
    """The sensor frame of the third worked example."""
    vals = np.array([0.001, -0.001, 0.002, -0.002, 0.5, np.nan, np.nan, 1.0, 2.0, 3.0, 4.0,
                     2.0e6, 1.5e6, 0.01, -0.02])
    return SensorFrame(seq=1, stamp_ns=2_000_000_000, values=vals, valid=np.isfinite(vals),
                       status=1, actuator_position=np.array([0.01, 0.01, -0.005, -0.005,
                                                             0.002, -0.002]),
                       cmd_echo=0x01020304)


def examples():
    """name -> datagram (bytes) of the three worked examples."""
    kw = {'key': EXAMPLE_KEY, 'peer_epoch': PEER_EPOCH}
    return {
        'command': p.encode_command(example_command(), 0x01020304, 1_000_000_000, EPOCH, **kw),
        'heartbeat': p.encode_heartbeat(p.Heartbeat(last_rx_seq=41, status=1), 7, 123456789,
                                        EPOCH, **kw),
        'sensor': p.encode_sensor(example_sensor(), EPOCH, **kw),
    }


def hexdump(data):
    """16 bytes a line, ``OFFS  hh hh ...`` (the document's format)."""
    return '\n'.join(f'{i:04x}  ' + ' '.join(f'{b:02x}' for b in data[i:i + 16])
                     for i in range(0, len(data), 16))


def _block(name):
    return re.compile(rf'(<!-- worked-example:{name} -->\s*```\n)(.*?)(```)', re.S)


def doc_dumps(text):
    """name -> the hex dump text of each worked example in the document ``text``."""
    out = {}
    for name in examples():
        m = _block(name).search(text)
        out[name] = m.group(2).strip() if m else None
    return out


def rewrite(text):
    """``text`` with every worked-example block replaced by the codec's dump."""
    for name, data in examples().items():
        text, n = _block(name).subn(lambda m, d=data: m.group(1) + hexdump(d) + '\n'
                                    + m.group(3), text)
        if n != 1:
            raise ValueError(f'worked example {name!r}: {n} marker blocks in the document')
    return text


def main(argv=None):
    ap = argparse.ArgumentParser(prog='python -m his.rig.protocol_examples')
    ap.add_argument('--write', action='store_true', help=f'rewrite the dumps in {DOC.name}')
    args = ap.parse_args(argv)
    if args.write:
        DOC.write_text(rewrite(DOC.read_text()))
        return 0
    for name, data in examples().items():
        print(f'{name} ({len(data)} bytes):\n{hexdump(data)}\n')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
