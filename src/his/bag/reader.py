"""Reading of rosbag2 bags with MCAP storage, including recordings that were killed.

:class:`BagReader` opens a bag directory (``metadata.yaml`` + one ``.mcap``)
or a single ``.mcap`` file. Topics, counts and QoS come from the storage file
itself (its summary or, for a truncated file, a sequential scan), so a missing
or provisional ``metadata.yaml`` does not matter. Messages are decoded with
``rosbags`` from the definitions embedded in the file.

Damaged chunks (flipped bytes) are skipped and listed in :attr:`BagReader.damaged` with
the time range they covered; every intact chunk is read. A ``metadata.yaml`` that is not
text, not YAML, or has fields of the wrong type is a :class:`~his.errors.BagError` naming
the field.
"""

from pathlib import Path
from typing import NamedTuple

import yaml

from his.bag.metadata import PROVISIONAL_KEY, parse_qos, read_metadata
from his.bag.msgdefs import normalize_msgtype, split_definition
from his.bag.storage import index_storage, iter_messages, verify_storage
from his.errors import BagError


class TopicInfo(NamedTuple):
    """One topic of a bag.

    Attributes
    ----------
    msgtype : str
        ``pkg/msg/Name``.
    count : int
        Messages in the storage file.
    qos : list of dict
        Offered QoS profiles as recorded.
    serialization_format : str
        ``cdr``.
    msgdef : str
        Embedded ``ros2msg`` definition ('' if the file has none).
    type_hash : str
        RIHS01 type hash from the channel metadata ('' if absent).
    qos_yaml : str
        ``qos`` as the YAML string stored in the channel metadata.
    """

    msgtype: str
    count: int
    qos: list
    serialization_format: str
    msgdef: str
    type_hash: str
    qos_yaml: str


#: metadata.yaml fields the reader uses, with the type each must have
_METADATA_TYPES = {'relative_file_paths': (list, 'a list of file names'),
                   'message_count': (int, 'an integer'),
                   'custom_data': (dict, 'a mapping'),
                   'ros_distro': (str, 'a string')}


def _checked_metadata(bag_dir):
    """``read_metadata`` with every failure a BagError naming the file and the field."""
    path = bag_dir / 'metadata.yaml'
    fix = f'`his bag reindex {bag_dir}` rewrites it from the storage file'
    if path.is_file():                 # the YAML checks first, for one-line messages
        try:
            yaml.safe_load(path.read_bytes().decode('utf-8'))
        except UnicodeDecodeError as exc:
            raise BagError(f'{path}: not a text file ({exc.reason} at byte {exc.start}); '
                           f'{fix}') from None
        except yaml.YAMLError as exc:
            mark = getattr(exc, 'problem_mark', None)
            where = f' at line {mark.line + 1}, column {mark.column + 1}' if mark else ''
            problem = getattr(exc, 'problem', None) or type(exc).__name__
            raise BagError(f'{path}: not valid YAML{where}: {problem}; {fix}') from None
        except OSError as exc:
            raise BagError(f'{path}: cannot be read: {exc}') from None
    try:
        metadata = read_metadata(bag_dir)
    except (OSError, ValueError) as exc:
        raise BagError(f'{path}: cannot be read: {exc}') from None
    if metadata is None:
        return None
    for key, (kind, what) in _METADATA_TYPES.items():
        value = metadata.get(key)
        if value is None:
            continue
        if not isinstance(value, kind) or isinstance(value, bool) or (
                key == 'relative_file_paths' and not all(isinstance(f, str) for f in value)):
            raise BagError(f'{path}: {key} is {value!r}; expected {what} (`his bag reindex '
                           f'{bag_dir}` rewrites metadata.yaml from the storage file)')
    return metadata


def _storage_of_dir(bag_dir, metadata):
    if metadata is not None:
        files = metadata.get('relative_file_paths') or []
        if len(files) > 1:
            raise BagError(
                f'{bag_dir}: split bags ({len(files)} storage files) are not supported; '
                f'expected one file')
        if files:
            candidate = bag_dir / files[0]
            if candidate.is_file():
                return candidate
    found = sorted(bag_dir.glob('*.mcap'))
    if len(found) != 1:
        listed = metadata.get('relative_file_paths') if metadata else None
        raise BagError(
            f'{bag_dir}: expected exactly one .mcap storage file (metadata lists {listed}), '
            f'found {[p.name for p in found]}')
    return found[0]


class BagReader:
    """Read a rosbag2 bag (MCAP storage).

    Parameters
    ----------
    path : path-like
        Bag directory or a single ``.mcap`` file.

    Attributes
    ----------
    path : pathlib.Path
        As given.
    storage_path : pathlib.Path
        The ``.mcap`` file.
    metadata : dict or None
        The ``rosbag2_bagfile_information`` of ``metadata.yaml`` (None if missing).
    metadata_status : str
        ``ok``, ``missing``, ``provisional`` (written at open, never finalized) or
        ``stale`` (its message count differs from the storage file's).
    truncated : bool
        The storage file ends without footer or inside a record (killed recording), or
        holds damaged chunks (:attr:`damaged`).
    truncation_reason : str
        Why ``truncated`` is set ('' otherwise).
    topics : dict of str to TopicInfo

    Parameters
    ----------
    ignore_metadata : bool
        Do not read ``metadata.yaml`` (``his bag reindex`` rebuilds it).

    Raises
    ------
    BagError
        If the path does not exist, holds no single storage file, the file is not
        MCAP or has a corrupt header, or ``metadata.yaml`` is unreadable or malformed.
        Truncation and damaged chunks are not errors.
    """

    def __init__(self, path, ignore_metadata=False):
        self.path = Path(path)
        if self.path.is_dir():
            self.metadata = None if ignore_metadata else _checked_metadata(self.path)
            self.storage_path = _storage_of_dir(self.path, self.metadata)
        elif self.path.is_file():
            self.metadata = None
            self.storage_path = self.path
        else:
            raise BagError(f'bag {self.path} does not exist')
        self._index = index_storage(self.storage_path)
        self.topics = self._topics()
        self.metadata_status = self._metadata_status()
        self._typestore = None

    # -- summary ------------------------------------------------------------------------

    def _topics(self):
        index = self._index
        topics = {}
        for cid in sorted(index.channels):
            channel = index.channels[cid]
            schema = index.schemas.get(channel.schema_id)
            msgtype = normalize_msgtype(schema.name) if schema else ''
            # a damaged definition (not UTF-8) keeps its intact text, U+FFFD for the bad
            # bytes: listing still works, and a damaged field fails in typestore() (BagError)
            msgdef = schema.data.decode('utf-8', errors='replace') if schema else ''
            qos_yaml = channel.metadata.get('offered_qos_profiles', '')
            try:
                qos = parse_qos(qos_yaml)
            except BagError:
                qos = []
            prev = topics.get(channel.topic)
            count = index.counts.get(cid, 0) + (prev.count if prev else 0)
            topics[channel.topic] = TopicInfo(
                msgtype, count, qos, channel.message_encoding, msgdef,
                channel.metadata.get('topic_type_hash', ''), qos_yaml)
        return topics

    def _metadata_status(self):
        if self.metadata is None:
            return 'missing'
        if (self.metadata.get('custom_data') or {}).get(PROVISIONAL_KEY):
            return 'provisional'
        if self.metadata.get('message_count') != self.message_count:
            return 'stale'
        return 'ok'

    @property
    def damaged(self):
        """Damaged chunks found so far (:class:`his.bag.storage.DamagedBlock`, file order):
        at open (scan of a file without summary), while reading, or by :meth:`verify`."""
        return list(self._index.damaged)

    def verify(self):
        """Read every chunk once; returns :attr:`damaged`."""
        verify_storage(self.storage_path, self._index)
        return self.damaged

    @property
    def damage_note(self):
        """The damaged chunks as one line ('' if none were found)."""
        if not self._index.damaged:
            return ''
        parts = []
        for d in self._index.damaged:
            span = ('time unknown' if d.start_ns is None or d.end_ns is None else
                    f'{d.start_ns * 1e-9:.6f}-{d.end_ns * 1e-9:.6f} s')
            lost = f', {d.messages} messages' if d.messages is not None else ''
            parts.append(f'byte {d.offset} ({span}{lost}): {d.reason}')
        n = len(parts)
        return (f'{n} damaged chunk{"s" if n > 1 else ""} skipped, the intact ones read: '
                + '; '.join(parts))

    @property
    def truncated(self):
        """The storage file is truncated or holds damaged chunks."""
        return self._index.truncated or bool(self._index.damaged)

    @property
    def truncation_reason(self):
        return '; '.join(n for n in (self._index.truncation_reason, self.damage_note) if n)

    @property
    def message_count(self):
        """Messages in the storage file."""
        return self._index.message_count

    @property
    def start_ns(self):
        """Log time of the first message, ns (None for an empty bag)."""
        return self._index.start_ns

    @property
    def end_ns(self):
        """Log time of the last message, ns (None for an empty bag)."""
        return self._index.end_ns

    @property
    def duration_ns(self):
        """``end_ns - start_ns``, ns (0 for an empty bag)."""
        return 0 if self.start_ns is None else self.end_ns - self.start_ns

    @property
    def has_summary(self):
        """The storage file has a usable MCAP summary section."""
        return self._index.has_summary

    @property
    def profile(self):
        """MCAP header profile (``ros2``)."""
        return self._index.header.profile

    @property
    def library(self):
        """MCAP header library string (the writer)."""
        return self._index.header.library

    # -- messages -----------------------------------------------------------------------

    def messages(self, topics=None, start_ns=None, stop_ns=None):
        """Yield the raw messages in log-time order.

        Parameters
        ----------
        topics : iterable of str, optional
            Only these topics (default: all).
        start_ns, stop_ns : int, optional
            Half-open log-time window ``[start_ns, stop_ns)``, ns.

        Yields
        ------
        tuple
            ``(topic, msgtype, timestamp_ns, raw_bytes)``; ``raw_bytes`` is the serialized
            (CDR) message.
        """
        channels = self._index.channels
        wanted = None
        if topics is not None:
            names = {topics} if isinstance(topics, str) else set(topics)
            wanted = {cid for cid, ch in channels.items() if ch.topic in names}
        for m in iter_messages(self.storage_path, self._index, wanted, start_ns, stop_ns):
            channel = channels.get(m.channel_id)
            if channel is None:
                raise BagError(
                    f'{self.storage_path}: message on channel {m.channel_id} that was never '
                    f'defined')
            yield channel.topic, self.topics[channel.topic].msgtype, m.log_time, m.data

    def typestore(self):
        """Return a rosbags typestore holding every type defined in the file.

        Raises
        ------
        BagError
            If rosbags is not installed or a definition cannot be parsed.
        """
        if self._typestore is not None:
            return self._typestore
        try:
            from rosbags.typesys import Stores, get_types_from_msg, get_typestore
        except ImportError as exc:
            raise BagError(f'decoding needs the rosbags package: {exc}') from None
        store = get_typestore(Stores.EMPTY)
        types = {}
        for info in self.topics.values():
            if not info.msgdef:
                continue
            for name, text in split_definition(info.msgtype, info.msgdef).items():
                if name in types:
                    continue
                try:
                    types.update(get_types_from_msg(text, name))
                except Exception as exc:  # rosbags raises its own parse errors
                    raise BagError(f'definition of {name} cannot be parsed: {exc}') from None
        store.register(types)
        self._typestore = store
        return store

    def decoded(self, topics=None, start_ns=None, stop_ns=None):
        """Yield the messages deserialized from the definitions embedded in the file.

        Parameters are those of :meth:`messages`.

        Yields
        ------
        tuple
            ``(topic, timestamp_ns, msg)``; ``msg`` is a rosbags message object.
        """
        store = self.typestore()
        for topic, msgtype, timestamp_ns, raw in self.messages(topics, start_ns, stop_ns):
            try:
                msg = store.deserialize_cdr(raw, msgtype)
            except Exception as exc:  # rosbags raises several types for bad data
                raise BagError(
                    f'{topic} at {timestamp_ns} ns: cannot deserialize {msgtype}: {exc}') from None
            yield topic, timestamp_ns, msg

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        return False
