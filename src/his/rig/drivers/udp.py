"""``udp`` rig driver: the datagram protocol of docs/rig-udp-protocol.md (his.rig.protocol).

The bridge binds ``local_host:local_port`` and receives sensor frames and heartbeats
there; it sends command frames, heartbeats and E-stops to ``rig_host:rig_port``. The
socket is non-blocking: :meth:`read` drains every datagram that has arrived and returns
every new in-order sensor frame, oldest first. Every dropped datagram is counted by kind in
``drops`` and in the :class:`LinkStats` the watchdog reads.

Every datagram is authenticated (HMAC-SHA256, protocol 3.0) with the key of
``key_file`` (his.rig.auth: required; refused if group/other may read it). Bad or missing
tags are counted in ``LinkStats.auth_errors`` (the watchdog's ``auth_burst``) and by kind
in ``drops`` (``tag``, ``tag_missing``, ``key_id``); datagrams not bound to this bridge's
link epoch are counted ``unbound`` and never published.
"""

import socket
import time
from collections import Counter

from his.errors import ParameterError
from his.rig import protocol as proto
from his.rig.auth import load_key
from his.rig.driver import RigDriver
from his.rig.frames import MODE_ACTIVE, STATUS_ESTOP, STATUS_SAFE
from his.rig.sample_time import SampleClock


class UdpDriver(RigDriver):
    """UDP link to a rig PC (LabVIEW side: docs/rig-udp-protocol.md)."""

    name = 'udp'
    defaults = {
        'rig_host': '127.0.0.1',        # where the rig PC listens for commands
        'rig_port': 47001,
        'local_host': '127.0.0.1',      # where the bridge listens for sensor frames
        'local_port': 47002,
        'heartbeat_period_s': 0.02,     # s
        'recv_buffer_bytes': 1 << 20,
        'key_file': '',                 # rig-link key (his.rig.auth); required
    }

    def on_configure(self, config, context=None):
        super().on_configure(config, context)
        c = self.config
        for key in ('rig_port', 'local_port'):
            if not (isinstance(c[key], int) and 0 <= c[key] <= 65535):
                raise ParameterError(f'udp driver: {key} = {c[key]!r} must be a port 0..65535')
        if not 0.001 <= float(c['heartbeat_period_s']) <= 10:
            raise ParameterError(f'udp driver: heartbeat_period_s = {c["heartbeat_period_s"]!r} '
                                 f'must be in [0.001, 10] s')
        try:
            self.rig_addr = (socket.gethostbyname(c['rig_host']), int(c['rig_port']))
            socket.gethostbyname(c['local_host'])
        except OSError as exc:
            raise ParameterError(f'udp driver: cannot resolve rig_host/local_host: {exc}') from exc
        if not c['key_file']:
            raise ParameterError('udp driver: key_file is required: protocol 3.0 authenticates '
                                 'every datagram; make a key with `python -m his.rig.auth '
                                 'keygen PATH` (mode 0600) and give the same file to the rig')
        self.key = load_key(c['key_file'])      # AuthError (a ConfigError) if not usable
        self.sock = None
        self.seq = {proto.TYPE_COMMAND: 0, proto.TYPE_HEARTBEAT: 0, proto.TYPE_ESTOP: 0}
        self.epoch = proto.new_epoch()        # this bridge run's link epoch
        self.peer = proto.PeerLink((proto.TYPE_SENSOR, proto.TYPE_HEARTBEAT), self.epoch)
        self.drops = Counter()
        self.sample_clock = SampleClock()   # rig stamps -> this clock (delay baseline)
        self.last_sensor_rx_seq = 0
        self.next_heartbeat = 0
        self.armed_seq = None             # first ACTIVE command frame since a SAFE one
        self.last_auth_error = ''

    def on_activate(self, now_ns):
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, int(self.config['recv_buffer_bytes']))
        try:
            sock.bind((self.config['local_host'], int(self.config['local_port'])))
        except OSError as exc:
            sock.close()
            raise ParameterError(f'udp driver: cannot bind {self.config["local_host"]}:'
                                 f'{self.config["local_port"]}: {exc}') from exc
        sock.setblocking(False)
        self.sock = sock
        self.local_port = sock.getsockname()[1]

    def _send(self, msg_type, build, now_ns):
        seq = self.seq[msg_type]
        self.seq[msg_type] = (seq + 1) % proto.SEQ_MOD
        try:
            self.sock.sendto(build(seq, self.epoch, self.key, self.peer.peer_epoch()),
                             self.rig_addr)
            return True
        except OSError as exc:         # e.g. ECONNREFUSED echoed from an earlier send
            self.drops[f'send_{exc.__class__.__name__}'] += 1
            return False

    def read(self, now_ns):
        frames = []
        st = self.stats
        while True:
            try:
                data = self.sock.recv(proto.MAX_DATAGRAM)
            except (BlockingIOError, InterruptedError):
                break
            except OSError as exc:     # ICMP errors surface here on Linux
                self.drops[f'recv_{exc.__class__.__name__}'] += 1
                break
            rx = time.monotonic_ns()
            try:
                dg = proto.decode(data, self.key)
            except proto.ProtocolError as exc:
                self.drops[exc.kind] += 1
                if exc.kind == 'crc':
                    st.crc_errors += 1
                elif exc.kind in proto.AUTH_KINDS:
                    st.auth_errors += 1
                    self.last_auth_error = str(exc)
                else:
                    st.malformed += 1
                continue
            if dg.msg_type not in self.peer.types:
                self.drops[f'unexpected_{proto.TYPE_NAMES[dg.msg_type]}'] += 1
                continue
            ok, event = self.peer.accept(dg)
            if event in ('stale_epoch', 'unbound'):
                self.drops[event] += 1
                continue
            if event == 'restart':           # the rig restarted: a new link, new baselines
                st.peer_restarts = self.peer.restarts
                self.sample_clock = SampleClock()
                st.last_delay_ns = 0
            if dg.msg_type == proto.TYPE_SENSOR:
                if event not in ('ok', 'restart'):
                    st.sequence_errors += 1
                    self.drops[f'sequence_{event}'] += 0 if ok else 1
                st.lost = self.peer.seq[proto.TYPE_SENSOR].lost
                st.last_rx_ns = rx
                if not ok:
                    continue
                frame = dg.body
                frame.rx_ns = rx
                # when the rig took it, on this clock (<= rx): a frame read by a late cycle
                # is as fresh as its sample, not as its reading; the delay above the
                # fastest frame's is the ``delayed`` check's
                sampled = frame.sample_ns = self.sample_clock.sample_ns(dg.stamp_ns, rx)
                st.last_delay_ns = rx - sampled
                st.last_sensor_ns = sampled
                st.sensor_frames += 1
                st.rig_status = int(frame.status)
                st.rig_estop = bool(frame.status & STATUS_ESTOP)
                if frame.status & STATUS_SAFE and self._echoes_active(frame.cmd_echo):
                    st.rig_safe_since_ns = st.rig_safe_since_ns or rx
                else:
                    st.rig_safe_since_ns = 0
                self.last_sensor_rx_seq = dg.seq
                frames.append(frame)
            else:                            # heartbeat
                if not ok:
                    st.sequence_errors += 1
                    self.drops[f'heartbeat_{event}'] += 1
                    continue
                st.last_rx_ns = rx
                st.rig_status = int(dg.body.status)
                st.rig_estop = bool(dg.body.status & STATUS_ESTOP)
        return frames

    def _echoes_active(self, echo):
        """The rig has applied one of our ACTIVE command frames (this arming)."""
        a = self.armed_seq
        return (a is not None and echo != proto.NO_COMMAND
                and (echo - a) % proto.SEQ_MOD < proto.SEQ_MOD // 2)

    def write(self, cmd, now_ns):
        if cmd.mode != MODE_ACTIVE:
            self.armed_seq = None
        elif self.armed_seq is None:
            self.armed_seq = self.seq[proto.TYPE_COMMAND]
        self._send(proto.TYPE_COMMAND,
                   lambda s, e, k, pe: proto.encode_command(cmd, s, now_ns, e, key=k,
                                                            peer_epoch=pe), now_ns)
        if now_ns >= self.next_heartbeat:
            self.next_heartbeat = now_ns + int(float(self.config['heartbeat_period_s']) * 1e9)
            hb = proto.Heartbeat(last_rx_seq=self.last_sensor_rx_seq)
            self._send(proto.TYPE_HEARTBEAT,
                       lambda s, e, k, pe: proto.encode_heartbeat(hb, s, now_ns, e, key=k,
                                                                  peer_epoch=pe), now_ns)

    def estop(self, engaged, now_ns):
        es = proto.EStop(engage=engaged, reason=1)
        for _ in range(3):             # redundancy against a single lost datagram
            self._send(proto.TYPE_ESTOP,
                       lambda s, e, k, pe: proto.encode_estop(es, s, now_ns, e, key=k,
                                                              peer_epoch=pe), now_ns)

    def on_deactivate(self, now_ns):
        if self.sock is not None:
            self.sock.close()
            self.sock = None

    def reset_link(self):
        """Forget sequence history and the delay baseline (after a re-arm)."""
        self.peer.reset()
        self.sample_clock = SampleClock()
        self.stats.last_delay_ns = 0
