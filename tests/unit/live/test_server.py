"""his.live.server.LiveServer and his.live.client.FoxgloveClient against each other, in one
process without ROS: advertise with the ros2msg schema, subscribe, message frames with the
exact bytes and log time, read-only parameters, counted bad input, a busy port."""

import socket
import struct
import time

import pytest

from his.errors import HisError
from his.live.client import FoxgloveClient, ros2msg_decoder
from his.live.server import LiveServer

SCHEMA = ('demo_msgs/msg/Value', 'ros2msg', b'float64 x\nstring label\n')


@pytest.fixture()
def server():
    srv = LiveServer('test', port=0, parameters=lambda: {'rate_hz': 50.0, 'topics': ['']},
                     message_backlog_size=16)
    srv.add_ros2_channel('/demo', SCHEMA)
    yield srv
    srv.stop()


def wait_counts(srv, key, n, timeout=5.0):
    end = time.monotonic() + timeout
    while srv.client_counts().get(key, 0) < n and time.monotonic() < end:
        time.sleep(0.02)
    return srv.client_counts().get(key, 0)


def test_relays_bytes_with_schema_and_log_time(server):
    client = FoxgloveClient(server.url)
    assert client.subprotocol in ('foxglove.websocket.v1', 'foxglove.sdk.v1')
    client.subscribe(['/demo'])
    ch = client.channels['/demo']
    assert (ch['encoding'], ch['schemaEncoding'], ch['schemaName'], ch['schema']) == (
        'cdr', 'ros2msg', 'demo_msgs/msg/Value', SCHEMA[2].decode())
    end = time.monotonic() + 5
    while not server.wanted('/demo') and time.monotonic() < end:
        time.sleep(0.02)
    # CDR, little endian (encapsulation 00 01 00 00): x = 2.5, label 'ab' (length 3 with NUL)
    payload = b'\x00\x01\x00\x00' + struct.pack('<dI', 2.5, 3) + b'ab\x00'
    server.log('/demo', payload, 123_456_789)
    client.wait_for(lambda: client.messages, 5, 'message')
    topic, log_time, data, _ = client.messages[0]
    assert (topic, log_time, data) == ('/demo', 123_456_789, payload)
    msg = ros2msg_decoder(ch['schemaName'], ch['schema'])(data)
    assert (msg.x, msg.label) == (2.5, 'ab')
    client.close()


def test_parameters_are_read_only(server):
    client = FoxgloveClient(server.url)
    client.send({'op': 'setParameters', 'id': 's',
                 'parameters': [{'name': 'rate_hz', 'value': 1.0}]})
    client.send({'op': 'getParameters', 'id': 'g', 'parameterNames': []})
    client.wait_for(lambda: len([m for m in client.json_messages
                                 if m.get('op') == 'parameterValues']) >= 2, 5, 'parameters')
    replies = {m['id']: m for m in client.json_messages if m.get('op') == 'parameterValues'}
    assert replies['s']['parameters'] == [{'name': 'rate_hz', 'type': 'float64', 'value': 50.0}]
    assert {p['name'] for p in replies['g']['parameters']} == {'rate_hz', 'topics'}
    assert server.client_counts()['parameter_set_refused'] == 1
    client.close()


def test_bad_input_is_counted_and_answered(server):
    client = FoxgloveClient(server.url)
    client.send({'op': 'subscribe', 'subscriptions': [{'id': 1, 'channelId': 424242}]})
    client.send('{not json')
    client.send(b'\xffbinary junk')
    assert wait_counts(server, 'client_invalid_messages', 3) >= 3
    client.wait_for(lambda: len(client.json_messages) >= 3, 5, 'status replies')
    assert all(m['op'] == 'status' for m in client.json_messages)
    client.ws.socket.shutdown(socket.SHUT_RDWR)      # vanish without a close handshake
    client.ws.socket.close()
    assert wait_counts(server, 'clients_disconnected', 1) == 1
    again = FoxgloveClient(server.url)                 # the server still serves
    again.subscribe(['/demo'])
    again.close()


def test_busy_port_is_a_his_error(server):
    with pytest.raises(HisError, match=f'127.0.0.1:{server.port}'):
        LiveServer('second', port=server.port)


def test_a_refused_subscription_to_an_advertised_channel_is_sent_again(server):
    """foxglove-sdk queues a channel's advertise before the channel enters the client's map
    (ConnectedClient::advertise_channels), so a subscription sent at once can be refused
    with "Unknown channel ID". The client subscribes again on that refusal, at most
    RETRIES times per topic, and never for a channel the server does not advertise."""
    from his.live.client import RETRIES
    client = FoxgloveClient(server.url)
    client.subscribe(['/demo'])
    cid = client.channels['/demo']['id']
    for _ in range(RETRIES + 2):               # the refusal as the server words it
        client.pump(0.05)
        client._retry_unknown({'op': 'status', 'level': 2,
                               'message': f'Unknown channel ID: {cid}'})
    assert client.retried == {'/demo': RETRIES}
    # every id stays the topic's: the server keeps whichever of them it accepted (here the
    # first; it answers the others "already subscribed")
    assert set(client.subscriptions.values()) == {'/demo'}
    assert len(client.subscriptions) == RETRIES + 1
    client._retry_unknown({'op': 'status', 'message': 'Unknown channel ID: 987654'})
    assert client.retried == {'/demo': RETRIES}
    time.sleep(0.2)
    while client.pump(0.05):
        pass
    server.log('/demo', b'\x00\x01\x00\x00' + struct.pack('<d', 1.5) + b'\x01\x00\x00\x00\x00',
               123)
    client.wait_for(lambda: client.messages, 5, 'a message')
    assert client.messages[-1][0] == '/demo'
