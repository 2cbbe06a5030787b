"""A minimal Foxglove WebSocket client, written against the published protocol
(github.com/foxglove/ws-protocol, docs/spec.md), for tests, benches and scripts.

It negotiates the subprotocol (offering ``foxglove.websocket.v1`` and its current name
``foxglove.sdk.v1``), reads ``serverInfo`` and ``advertise``, subscribes by channel id and
parses binary *Message Data* frames: opcode ``0x01``, ``uint32`` subscription id,
``uint64`` log time (ns), payload (little endian). Payloads are decoded with the schema each
channel was advertised with: ``ros2msg`` by rosbags' CDR deserialiser, ``protobuf`` by
:mod:`his.live.protobuf`.
"""

import base64
import json
import re
import struct
import time

from his.errors import HisError
from his.live.protobuf import decoder

SUBPROTOCOLS = ('foxglove.websocket.v1', 'foxglove.sdk.v1')
#: the server's status text for a subscription to a channel it does not know (yet)
UNKNOWN_CHANNEL = re.compile(r'^Unknown channel ID: (\d+)$')
RETRIES = 3
OP_MESSAGE_DATA = 0x01
OP_TIME = 0x02


def ros2msg_decoder(schema_name, schema_text):
    """``payload -> message`` for a ``cdr`` channel, from its ``ros2msg`` schema alone."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    from his.bag.msgdefs import split_definition
    store = get_typestore(Stores.EMPTY)
    types = {}
    for name, body in split_definition(schema_name, schema_text).items():
        types.update(get_types_from_msg(body, name))
    store.register(types)

    def decode(payload):
        return store.deserialize_cdr(bytes(payload), schema_name)
    return decode


class FoxgloveClient:
    """A blocking client of one Foxglove WebSocket server.

    Parameters
    ----------
    url : str
        ``ws://host:port``.
    timeout : float
        Connect timeout (s).
    sock : socket.socket, optional
        An already connected socket to speak over (e.g. one with a small receive buffer).

    Attributes
    ----------
    subprotocol : str
        The one the server selected.
    server_info : dict
    channels : dict
        ``{topic: advertised channel dict}``.
    messages : list
        ``(topic, log_time_ns, payload bytes, receive monotonic s)`` in arrival order.
    json_messages : list
        Every other server message (status, parameterValues, ...), parsed.
    retried : dict
        ``{topic: n}``: subscriptions sent again after the server refused them as an
        unknown channel that it advertises (:meth:`_retry_unknown`).
    """

    def __init__(self, url, timeout=10.0, sock=None):
        from websockets.sync.client import connect
        try:
            self.ws = connect(url, subprotocols=list(SUBPROTOCOLS), proxy=None, max_size=None,
                              open_timeout=timeout, close_timeout=1.0, sock=sock)
            self.ws.__enter__()
        except Exception as exc:  # noqa: BLE001 - websockets and OS errors alike
            raise HisError(f'cannot connect to the Foxglove server at {url}: {exc}') from None
        self.subprotocol = self.ws.subprotocol
        self.server_info = None
        self.channels, self.by_id, self.subscriptions = {}, {}, {}
        self.messages, self.json_messages, self.times = [], [], []
        self.closed = False
        self._next_sub = 1
        self.retried = {}        # topic -> subscriptions sent again after a refusal

    def pump(self, timeout=0.1):
        """Receive and handle one server message; False if none came within ``timeout`` or
        the server closed the connection (then :attr:`closed` is True)."""
        from websockets.exceptions import ConnectionClosed
        if self.closed:
            return False
        try:
            frame = self.ws.recv(timeout=timeout)
        except TimeoutError:
            return False
        except ConnectionClosed:
            self.closed = True
            return False
        if isinstance(frame, str):
            msg = json.loads(frame)
            op = msg.get('op')
            if op == 'serverInfo':
                self.server_info = msg
            elif op == 'advertise':
                for ch in msg['channels']:
                    self.channels[ch['topic']] = ch
                    self.by_id[ch['id']] = ch
            elif op == 'unadvertise':
                for cid in msg['channelIds']:
                    ch = self.by_id.pop(cid, None)
                    if ch is not None:
                        self.channels.pop(ch['topic'], None)
            else:
                self.json_messages.append(msg)
                self._retry_unknown(msg)
            return True
        if frame[0] == OP_MESSAGE_DATA:
            sub, log_time = struct.unpack_from('<IQ', frame, 1)
            self.messages.append((self.subscriptions[sub], log_time, bytes(frame[13:]),
                                  time.monotonic()))
        elif frame[0] == OP_TIME:
            self.times.append(struct.unpack_from('<Q', frame, 1)[0])
        return True

    def wait_for(self, predicate, timeout, what='condition'):
        """Pump until ``predicate()`` holds; HisError naming ``what`` after ``timeout`` s."""
        end = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > end or self.closed:
                raise HisError(f'Foxglove client: no {what} within {timeout} s (channels: '
                               f'{sorted(self.channels)})')
            self.pump(0.05)

    def subscribe(self, topics, timeout=30.0):
        """Subscribe to ``topics`` once they are advertised; returns their subscription ids."""
        self.wait_for(lambda: all(t in self.channels for t in topics), timeout,
                      f'advertisement of {sorted(topics)}')
        subs = []
        for topic in topics:
            sid = self._next_sub
            self._next_sub += 1
            self.subscriptions[sid] = topic
            subs.append({'id': sid, 'channelId': self.channels[topic]['id']})
        self.send({'op': 'subscribe', 'subscriptions': subs})
        return [s['id'] for s in subs]

    def _retry_unknown(self, msg):
        """Subscribe again, once per refusal and at most :data:`RETRIES` times per topic, to a
        topic whose subscription the server refused with "Unknown channel ID" while it
        still advertises the channel. foxglove-sdk 0.30 sends a new channel's advertise
        before the channel is in the client's own channel map, so a client that subscribes
        the moment the advertise arrives can be refused (seen about once in 15 runs, more
        often on a loaded machine); the refusal comes after the map is filled."""
        m = UNKNOWN_CHANNEL.match(str(msg.get('message', ''))) if msg.get('op') == 'status' \
            else None
        if m is None:
            return
        cid = int(m.group(1))
        ch = self.by_id.get(cid)
        if ch is None or self.retried.get(ch['topic'], 0) >= RETRIES:
            return
        self.retried[ch['topic']] = self.retried.get(ch['topic'], 0) + 1
        sid = self._next_sub
        self._next_sub += 1
        self.subscriptions[sid] = ch['topic']
        self.send({'op': 'subscribe', 'subscriptions': [{'id': sid, 'channelId': cid}]})

    def send(self, msg):
        """Send a JSON message (a dict) or raw text/bytes."""
        self.ws.send(json.dumps(msg) if isinstance(msg, dict) else msg)

    def decoder(self, topic):
        """``payload -> message`` for ``topic`` from its advertised schema."""
        ch = self.channels[topic]
        if ch['schemaEncoding'] == 'ros2msg' and ch['encoding'] == 'cdr':
            return ros2msg_decoder(ch['schemaName'], ch['schema'])
        if ch['schemaEncoding'] == 'protobuf' and ch['encoding'] == 'protobuf':

            return decoder(ch['schemaName'], base64.b64decode(ch['schema']))
        raise HisError(f'{topic}: no decoder for {ch["encoding"]}/{ch["schemaEncoding"]}')

    def decoded(self, topic):
        """``[(log_time_ns, message)]`` of ``topic`` received so far."""
        decode = self.decoder(topic)
        return [(t, decode(p)) for top, t, p, _ in self.messages if top == topic]

    def close(self):
        self.ws.close()
