"""Does a raw CDR payload decode as its message type? A check for any type, without decoding.

A raw subscription (``raw=True``) gets the bytes a peer published, unchecked: a cut payload,
random bytes or a string that is not UTF-8 reach it as they are. :func:`payload_check`
returns a function that raises :class:`ValueError` for a payload that a CDR reader (rclpy,
rosbags) would refuse, so a node that stores or forwards payloads (the recorder) can leave
the corrupt ones out. For the fixed-layout types it is :meth:`his_ros.cdr.Codec.check`
(one Struct call, about 10 us for VehicleState); for any other type (sequences, nested
sequences: CircuitConfig, DiagnosticArray) a walk of the payload by a plan compiled once
per type from the message's field types: each string is length-checked, NUL-terminated and
UTF-8 (rosbags refuses one that is not; rclpy does not), each sequence length fits the
payload. The encoding is the one :mod:`his_ros.cdr` describes (plain CDR, little endian,
alignment relative to the end of the 4-byte encapsulation header).
"""

import importlib
import re
import struct

from his_ros.cdr import CDR_LE, PRIMITIVE_SIZES, codec

_U32 = struct.Struct('<I').unpack_from
_SEQ = re.compile(r'^sequence<([^,>]+)(?:, *\d+)?>$')
_ARR = re.compile(r'^(.+)\[(\d+)\]$')
_BOUNDED_STR = re.compile(r'^w?string(<=\d+)?$')


def _cls(name):
    pkg, _, typ = name.rpartition('/')
    pkg = pkg.split('/')[0]
    return getattr(importlib.import_module(f'{pkg}.msg'), typ)


def _element(kind):
    """('prim', size) | ('str', None) | ('msg', plan) of one element type."""
    if kind in PRIMITIVE_SIZES:
        return ('prim', PRIMITIVE_SIZES[kind])
    if _BOUNDED_STR.match(kind):
        return ('str', None)
    if '/' in kind:
        return ('msg', plan(_cls(kind)))
    raise TypeError(f'field type {kind!r} not supported by his_ros.payload')


def plan(cls):
    """The walk of a payload of ``cls``: a list of ``(count or 'seq', element)``."""
    steps = []
    for kind in cls.get_fields_and_field_types().values():
        m = _SEQ.match(kind)
        a = None if m else _ARR.match(kind)
        if m:
            steps.append(('seq', _element(m.group(1))))
        elif a:
            steps.append((int(a.group(2)), _element(a.group(1))))
        else:
            el = _element(kind)
            if el[0] == 'msg':
                steps.extend(el[1])     # a nested message once: its fields in line
            else:
                steps.append((1, el))
    return steps


def _walk(steps, data, off, n):
    """Offset after the fields of ``steps`` from ``off`` (payload bytes after the header:
    ``n``); ValueError where the payload does not hold them."""
    for count, (what, arg) in steps:
        if count == 'seq':
            off += -off % 4
            if off + 4 > n:
                raise ValueError(f'payload of {n + 4} bytes ends inside a sequence length')
            count = _U32(data, 4 + off)[0]
            off += 4
        if what == 'prim':
            off += -off % min(arg, 8) + arg * count
            if off > n:
                raise ValueError(f'payload of {n + 4} bytes ends inside a field')
        elif what == 'str':
            for _ in range(count):
                off += -off % 4
                if off + 4 > n:
                    raise ValueError(f'payload of {n + 4} bytes ends inside a string')
                m = _U32(data, 4 + off)[0]
                if m < 1 or off + 4 + m > n:
                    raise ValueError(f'string length {m} does not fit the {n + 4}-byte payload')
                raw = data[4 + off + 4:4 + off + 4 + m]
                if raw[-1:] != b'\0':
                    raise ValueError('a string without NUL')
                bytes(raw[:-1]).decode()          # UnicodeDecodeError is a ValueError
                off += 4 + m
        else:
            if count > n:                      # each element takes at least a byte
                raise ValueError(f'sequence of {count} does not fit the {n + 4}-byte payload')
            for _ in range(count):
                off = _walk(arg, data, off, n)
    return off


def payload_check(cls):
    """``check(data)``: raises ValueError unless ``data`` (bytes) is a CDR payload of the
    message class ``cls`` that decodes (module docstring)."""
    try:
        return codec(cls).check
    except TypeError:               # a sequence field: the codec does not support the type
        pass
    steps = plan(cls)
    name = cls.__name__

    def check(data):
        if data[:2] != CDR_LE[:2]:
            raise ValueError(f'{name}: encapsulation {bytes(data[:2]).hex()} is not plain '
                             f'CDR little endian ({CDR_LE[:2].hex()})')
        try:
            _walk(steps, data, 0, len(data) - 4)
        except ValueError as exc:
            raise ValueError(f'{name}: {exc}') from None
    return check
