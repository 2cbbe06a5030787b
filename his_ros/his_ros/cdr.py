"""Raw CDR in and out for the 1 kHz topics: a message as plain attributes, no rclpy objects.

rclpy turns a generated message into its C struct on every publish and back into Python
objects on every take; for VehicleState (numpy array fields with checked setters) that costs
more than the whole MEM step. :class:`Codec` packs and unpacks the CDR payload itself with
one precompiled :class:`struct.Struct` per message type (and per string lengths), so a node
publishes ``bytes`` (``Publisher.publish`` sends them as they are) and reads the payload of
a ``raw=True`` subscription.

The encoding is what rmw_fastrtps writes: a 4-byte encapsulation header (``00 01 00 00``,
plain CDR little endian), then the fields in declaration order, each primitive aligned to its
size (at most 8) relative to the end of that header; a string is a uint32 length that counts
its NUL terminator, the bytes, the NUL; a fixed array is its elements with no length.
Supported field types: the primitives, ``string``, fixed arrays of primitives, nested
messages of those (std_msgs/Header, builtin_interfaces/Time); sequences are not (a type with
one raises :class:`TypeError` when its codec is built). ``tests/unit/ros/test_cdr.py``
checks every codec against rclpy's own ``serialize_message`` / ``deserialize_message``.

A record is a :class:`types.SimpleNamespace` tree with the message's field names
(``rec.header.stamp.sec``), so the node code that reads a message reads a record unchanged;
fixed arrays decode to float64 / uint8 / bool numpy arrays (fresh, writable).
"""

import importlib
import keyword
import re
import struct
from types import SimpleNamespace

import numpy as np

#: primitive type -> (struct code, size in bytes, numpy dtype)
_PRIM = {'double': ('d', 8, np.float64), 'float': ('f', 4, np.float32),
         'int64': ('q', 8, np.int64), 'uint64': ('Q', 8, np.uint64),
         'int32': ('i', 4, np.int32), 'uint32': ('I', 4, np.uint32),
         'int16': ('h', 2, np.int16), 'uint16': ('H', 2, np.uint16),
         'int8': ('b', 1, np.int8), 'uint8': ('B', 1, np.uint8), 'octet': ('B', 1, np.uint8),
         'char': ('B', 1, np.uint8), 'byte': ('B', 1, np.uint8),
         'boolean': ('?', 1, np.bool_)}
#: primitive type -> size in bytes (its CDR alignment is min(size, 8))
PRIMITIVE_SIZES = {kind: v[1] for kind, v in _PRIM.items()}
_ARRAY = re.compile(r'^([a-z0-9]+)\[(\d+)\]$')
#: encapsulation header of plain CDR, little endian (rmw_fastrtps)
CDR_LE = b'\x00\x01\x00\x00'
#: string-length layouts kept per type (a stream has one; a bound against a hostile one)
_MAX_LAYOUTS = 64


def _message_class(type_name):
    pkg, name = type_name.split('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), name)


def _leaves(cls, path=()):
    """(path, kind, prim, count) of every leaf field of ``cls`` in CDR order."""
    out = []
    for name, kind in cls.get_fields_and_field_types().items():
        p = path + (name,)
        m = _ARRAY.match(kind)
        if kind in _PRIM:
            out.append((p, 'prim', kind, 1))
        elif kind == 'string':
            out.append((p, 'string', None, 0))
        elif m and m.group(1) in _PRIM:
            out.append((p, 'array', m.group(1), int(m.group(2))))
        elif '/' in kind and '[' not in kind and '<' not in kind:
            out.extend(_leaves(_message_class(kind), p))
        else:
            raise TypeError(f'{cls.__name__}.{".".join(p)}: field type {kind!r} not supported '
                            f'by his_ros.cdr (primitives, strings, fixed arrays, nested)')
    return out


def _seq(values):
    """A fixed-array field as a list for ``Struct.pack``: a numpy array through ``tolist``
    (unpacking it element by element builds a numpy scalar per element, 2-3x slower)."""
    return values.tolist() if type(values) is np.ndarray else values


class Codec:
    """Pack / unpack one message type (module docstring).

    Parameters
    ----------
    cls : generated message class (e.g. ``his_msgs.msg.VehicleState``)
    """

    def __init__(self, cls):
        self.cls = cls
        self.leaves = _leaves(cls)
        self.n_strings = sum(1 for lf in self.leaves if lf[1] == 'string')
        self._structs = {}
        self._pack, self._string_lengths = self._generate()
        self._build = self._generate_build()
        self._index_at = self._index_offset()
        # positions of the string bytes in the flat tuple of the payload's Struct
        self._string_slots, i = [], 0
        for _, kind, _, count in self.leaves:
            if kind == 'string':
                self._string_slots.append(i + 1)
            i += 2 if kind == 'string' else count

    # -- layout ---------------------------------------------------------------------------
    def _struct(self, lengths):
        """The Struct of the payload (after the encapsulation header) for string byte
        lengths ``lengths`` (each without the NUL)."""
        st = self._structs.get(lengths)
        if st is not None:
            return st
        fmt, off, i = ['<'], 0, 0
        for _, kind, prim, count in self.leaves:
            if kind == 'string':
                pad = -off % 4
                fmt.append(f'{pad}xI{lengths[i] + 1}s')
                off += pad + 4 + lengths[i] + 1
                i += 1
                continue
            code, size, _ = _PRIM[prim]
            pad = -off % min(size, 8)
            fmt.append(f'{pad}x{count}{code}')
            off += pad + size * count
        if len(self._structs) >= _MAX_LAYOUTS:     # a stream of ever-new string lengths
            self._structs.clear()
        st = self._structs[lengths] = struct.Struct(''.join(fmt))
        return st

    # -- generated code -------------------------------------------------------------------
    def _generate(self):
        """Compile ``pack``, ``unpack`` and ``string_lengths`` for this type: straight-line
        Python (one getattr chain per field, one Struct call), the fastest pure-Python form."""
        args, strs, lines_len = [], [], []
        off, var = 0, None              # payload offset: ``var + off`` once a string is read
        for p, kind, prim, count in self.leaves:
            ref = 'rec.' + '.'.join(p)
            if kind == 'string':
                i = len(strs)
                strs.append(ref)
                args += [f'len(s{i}) + 1', f's{i}']
                at = f'{off}' if var is None else f'{var} + {off}'
                lines_len.append(f'    o = {at}')
                lines_len.append('    o += -o % 4')
                lines_len.append(f'    if o + 4 > n: raise ValueError("{self.cls.__name__}: '
                                 f'payload of %d bytes ends inside a string" % (n + 4))')
                lines_len.append(f'    m{i} = _u32(data, 4 + o)[0]')
                lines_len.append(f'    if m{i} < 1 or o + 4 + m{i} > n: raise ValueError('
                                 f'"{self.cls.__name__}: string length %d does not fit the '
                                 f'%d-byte payload" % (m{i}, n + 4))')
                lines_len.append(f'    o += 4 + m{i}')
                var, off = 'o', 0
                continue
            size = _PRIM[prim][1]
            if var is None:
                off += -off % min(size, 8) + size * count
            else:                       # alignment against a run-time offset
                lines_len.append(f'    o += {off}')
                lines_len.append(f'    o += -o % {min(size, 8)}')
                off = size * count
            args.append(f'*_seq({ref})' if kind == 'array' else ref)
        n = len(strs)
        src = ['def pack(rec):']
        src += [f'    s{i} = {ref}.encode()' for i, ref in enumerate(strs)]
        key = '(' + ''.join(f'len(s{i}), ' for i in range(n)) + ')'
        src += [f'    st = _structs.get({key}) or _struct({key})',
                f'    return _CDR + st.pack({", ".join(args)})',
                'def string_lengths(data):',
                '    n = len(data) - 4']
        src += lines_len
        src.append('    return (' + ''.join(f'm{i} - 1, ' for i in range(n)) + ')')
        ns = {'_structs': self._structs, '_struct': self._struct, '_CDR': CDR_LE, '_seq': _seq,
              '_u32': struct.Struct('<I').unpack_from}
        exec('\n'.join(src), ns)       # noqa: S102 - code built from the message definition
        return ns['pack'], ns['string_lengths']

    # -- records --------------------------------------------------------------------------
    def new(self):
        """A record of the message's defaults (zeros, empty strings, zero arrays)."""
        root = SimpleNamespace()
        for p, kind, prim, count in self.leaves:
            node = root
            for name in p[:-1]:
                if not hasattr(node, name):
                    setattr(node, name, SimpleNamespace())
                node = getattr(node, name)
            if kind == 'string':
                value = ''
            elif kind == 'array':
                value = np.zeros(count, dtype=_PRIM[prim][2])
            else:
                value = False if prim == 'boolean' else (0.0 if prim in ('double', 'float')
                                                         else 0)
            setattr(node, p[-1], value)
        return root

    def pack(self, rec):
        """The CDR payload (bytes, encapsulation header included) of a record or message."""
        return self._pack(rec)

    def unpack(self, data):
        """The record of a CDR payload.

        Raises
        ------
        ValueError
            Wrong encapsulation, a payload too short for the type, a string without its
            NUL or not UTF-8.
        """
        return self._build(self._flat(data, 4))

    def _flat(self, data, head):
        """The Struct's flat tuple of ``data``, whose first ``head`` bytes must be the CDR
        little-endian encapsulation (4: with its options, 2: the representation only)."""
        if data[:head] != CDR_LE[:head]:
            raise ValueError(f'{self.cls.__name__}: encapsulation {bytes(data[:head]).hex()} '
                             f'is not plain CDR little endian ({CDR_LE[:head].hex()})')
        lengths = self._string_lengths(data)
        try:
            return self._struct(lengths).unpack_from(data, 4)
        except struct.error as exc:
            raise ValueError(f'{self.cls.__name__}: {exc} ({len(data)} bytes)') from None

    def check(self, data):
        """Raise what :meth:`unpack` raises for ``data``, without building the record (a
        third of its cost): the payload is one of this type that any CDR reader decodes.
        The encapsulation options (bytes 2-3), which Fast DDS and rosbags ignore, are not
        checked.

        Raises
        ------
        ValueError
            As :meth:`unpack`.
        """
        flat = self._flat(data, 2)
        for i in self._string_slots:
            raw = flat[i]
            if raw[-1:] != b'\0':
                raise ValueError(f'{self.cls.__name__}: a string without NUL')
            raw[:-1].decode()                     # UnicodeDecodeError is a ValueError

    def _generate_build(self):
        """Compile ``build(flat) -> record`` for this type: the flat tuple of the Struct's
        unpack to the SimpleNamespace tree, straight-line (one nested constructor call),
        strings checked for their NUL and decoded in field order."""
        tree, lines, i = {}, [], 0
        for p, kind, prim, count in self.leaves:
            node = tree
            for name in p[:-1]:
                node = node.setdefault(name, {})
            if kind == 'prim':
                node[p[-1]] = f'flat[{i}]'
                i += 1
            elif kind == 'array':
                node[p[-1]] = f'_array(flat[{i}:{i + count}], dtype=_DT_{prim})'
                i += count
            else:
                v = f'_s{len(lines)}'
                lines += [f'    {v} = flat[{i + 1}]',
                          f"    if {v}[-1:] != b'\\0': raise ValueError("
                          f"'{self.cls.__name__}.{'.'.join(p)}: string without NUL')",
                          f'    {v} = {v}[:-1].decode()']
                node[p[-1]] = v
                i += 2

        def expr(node):
            items = [(k, expr(v) if isinstance(v, dict) else v) for k, v in node.items()]
            if any(keyword.iskeyword(k) for k, _ in items):     # not a keyword argument
                return '_NS(**{' + ', '.join(f'{k!r}: {v}' for k, v in items) + '})'
            return '_NS(' + ', '.join(f'{k}={v}' for k, v in items) + ')'
        src = ['def build(flat):'] + lines + [f'    return {expr(tree)}']
        ns = {'_NS': SimpleNamespace, '_array': np.array}
        ns.update({f'_DT_{k}': v[2] for k, v in _PRIM.items()})
        exec('\n'.join(src), ns)       # noqa: S102 - code built from the message definition
        return ns['build']

    def peek_index(self, data):
        """``sample_index`` of a payload without decoding the rest (None if the type has no
        uint64 ``sample_index`` or the payload does not hold it)."""
        if self._index_at is None or data[:4] != CDR_LE:
            return None
        try:
            lengths = self._string_lengths(data)
        except ValueError:
            return None
        off = self._index_at(lengths)
        if len(data) < 4 + off + 8:
            return None
        return _U64(data, 4 + off)[0]

    def _index_offset(self):
        """``lengths -> offset`` of a top-level uint64 ``sample_index``, or None."""
        strings, plan = [], []           # the walk to the field: strings, alignments, sizes
        for p, kind, prim, count in self.leaves:
            if kind == 'string':
                plan.append(('s', len(strings)))
                strings.append(p)
                continue
            size = _PRIM[prim][1]
            plan.append(('a', min(size, 8)))
            if p == ('sample_index',):
                if prim != 'uint64':
                    return None

                def at(lengths, plan=tuple(plan)):
                    off = 0
                    for what, v in plan:
                        if what == 's':
                            off += -off % 4 + 4 + lengths[v] + 1
                        elif what == 'a':
                            off += -off % v
                        else:
                            off += v
                    return off
                return at
            plan.append(('n', size * count))
        return None


_U64 = struct.Struct('<Q').unpack_from


_CODECS = {}


def codec(cls):
    """The (cached) :class:`Codec` of a message class."""
    c = _CODECS.get(cls)
    if c is None:
        c = _CODECS[cls] = Codec(cls)
    return c

