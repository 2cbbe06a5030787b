"""Rig watchdog: decides, every bridge cycle, whether the rig must go to the safe state.

Trips (reason keys):

- ``stale``: no valid sensor frame for ``period_s`` (heartbeats may still arrive);
- ``link_lost``: no datagram/frame of any kind for ``period_s``;
- ``delayed``: a sensor frame arrived more than ``period_s`` later than the fastest frame
  of this link (one-way delay above its minimum; no clock synchronisation needed);
- ``crc_burst`` / ``sequence_burst`` / ``auth_burst``: ``burst_count`` CRC (or sequence:
  gap, duplicate, out-of-order; or authentication: bad or missing HMAC tag) errors within
  ``burst_window_s``;
- ``non_finite_command``: a NaN/Inf command was rejected by the limiter;
- ``estop``: an E-stop was engaged (topic, service, or the rig reports one);
- ``driver_error``: the driver raised during read()/write();
- ``peer_restart``: the rig restarted (a new link epoch; its state is new);
- ``rig_fault`` / ``rig_interlock``: the rig reports status bit 3 (fault) or 4
  (interlock open); re-arming is refused while the bit is set;
- ``rig_safe``: for more than ``period_s`` the rig has reported status bit 2 (its own
  safe state) in frames that echo an ACTIVE command of this bridge: it does not follow.
  Frames sent before the rig applied our first ACTIVE command (the backlog a bridge
  finds at start-up, or after a re-arm) never count.

Checked every cycle, so with a cycle period ``dt`` the safe command goes out at most
``period_s + dt`` after the last good frame, i.e. within one watchdog period of the
moment the data became overdue. A trip latches: the bridge stays safe until
:meth:`rearm` succeeds (no active fault, no E-stop), or automatically once the link has
been healthy for ``auto_rearm_s`` (0 = never; the default).
"""

from collections import Counter, deque
from dataclasses import dataclass

from his.errors import ParameterError
from his.rig.frames import STATUS_FAULT, STATUS_INTERLOCK

REASONS = ('stale', 'link_lost', 'delayed', 'crc_burst', 'sequence_burst', 'auth_burst',
           'non_finite_command', 'estop', 'driver_error', 'peer_restart', 'rig_fault',
           'rig_interlock', 'rig_safe')


@dataclass
class LinkStats:
    """Cumulative link counters a driver keeps (monotonic ns clock for times)."""

    last_rx_ns: int = 0            # any datagram/frame
    last_sensor_ns: int = 0        # last valid, in-order sensor frame: when it was sampled
                                   # on this clock (udp: his.rig.sample_time), else read
    sensor_frames: int = 0
    crc_errors: int = 0
    auth_errors: int = 0           # bad / missing HMAC tag, other key (protocol 3.0)
    sequence_errors: int = 0       # gaps + duplicates + out-of-order
    lost: int = 0                  # datagrams missing from sequence gaps
    malformed: int = 0             # bad magic/version/type/length/payload
    last_delay_ns: int = 0         # one-way delay of the last sensor frame above the minimum
    rig_estop: bool = False        # the rig reports its own E-stop
    rig_status: int = 0            # the rig's last status bits (frames.STATUS_*)
    peer_restarts: int = 0         # new link epochs of the rig seen (restarted rig PC)
    rig_safe_since_ns: int = 0     # the rig reports its safe state (bit 2) although it has
    #                                applied an ACTIVE command of ours, since (0 = not)


class Watchdog:
    """Latched safe-state decision from link statistics and command checks.

    Parameters
    ----------
    period_s : float
        Watchdog period (s): staleness, link and delay timeout.
    burst_count : int
        Errors within ``burst_window_s`` that trip a burst.
    burst_window_s : float
    auto_rearm_s : float
        Re-arm after this long without any fault (s); 0 = only via :meth:`rearm`.
    """

    def __init__(self, period_s=0.05, burst_count=5, burst_window_s=0.1, auto_rearm_s=0.0):
        if not (0 < period_s <= 10):
            raise ParameterError(f'watchdog period_s = {period_s!r} must be in (0, 10] s')
        if not (isinstance(burst_count, int) and burst_count >= 1):
            raise ParameterError(f'watchdog burst_count = {burst_count!r} must be an int >= 1')
        if not burst_window_s > 0:
            raise ParameterError(f'watchdog burst_window_s = {burst_window_s!r} must be > 0 s')
        if not auto_rearm_s >= 0:
            raise ParameterError(f'watchdog auto_rearm_s = {auto_rearm_s!r} must be >= 0 s')
        self.period_ns = int(period_s * 1e9)
        self.burst_count = burst_count
        self.window_ns = int(burst_window_s * 1e9)
        self.auto_rearm_ns = int(auto_rearm_s * 1e9)
        self.tripped = None          # reason key while safe, else None
        self.trip_ns = None
        self.trips = Counter({r: 0 for r in REASONS})
        self.estop = False           # operator E-stop (topic / service), latched
        self.rig_estop = False       # the rig's own E-stop status, as last reported
        self.rig_status = 0          # the rig's status bits, as last reported
        self._start_ns = None
        self._crc_times = deque()
        self._seq_times = deque()
        self._auth_times = deque()
        self._prev = LinkStats()
        self._last_fault_ns = None
        self.message = ''

    def start(self, now_ns):
        """Arm at ``now_ns``: the link then has one period to deliver its first frame."""
        self._start_ns = now_ns
        self._last_fault_ns = None

    def _trip(self, reason, message, now_ns):
        self._last_fault_ns = now_ns
        if self.tripped is None:
            self.tripped, self.trip_ns, self.message = reason, now_ns, message
            self.trips[reason] += 1
            return True
        return False

    def command_rejected(self, now_ns):
        return self._trip('non_finite_command', 'NaN/Inf command rejected', now_ns)

    def driver_failed(self, now_ns, exc):
        return self._trip('driver_error', f'driver error: {exc}', now_ns)

    def set_estop(self, engaged, now_ns, source='topic'):
        """Engage/release the E-stop. Release does not re-arm; call :meth:`rearm`."""
        self.estop = bool(engaged)
        if engaged:
            self._last_fault_ns = now_ns
            return self._trip('estop', f'E-stop engaged ({source})', now_ns)
        return False

    def _burst(self, times, n_new, now_ns):
        for _ in range(min(n_new, self.burst_count)):
            times.append(now_ns)
        while times and now_ns - times[0] > self.window_ns:
            times.popleft()
        return len(times) >= self.burst_count

    def update(self, stats, now_ns, armed_since_ns=None):
        """Check the link; return ``(newly_tripped, reason or None)``.

        ``stats`` is the driver's cumulative :class:`LinkStats`; ``armed_since_ns`` is when
        the bridge began commanding ACTIVE (None while it does not).
        """
        if self._start_ns is None:
            self.start(now_ns)
        new = False
        p = self.period_ns
        base = self._start_ns
        d_crc = stats.crc_errors - self._prev.crc_errors
        d_seq = stats.sequence_errors - self._prev.sequence_errors
        d_auth = stats.auth_errors - self._prev.auth_errors
        d_restart = stats.peer_restarts - self._prev.peer_restarts
        self._prev = LinkStats(**vars(stats))
        if d_restart > 0:
            new |= self._trip('peer_restart', 'the rig restarted (new link epoch)', now_ns)
        if self._burst(self._crc_times, d_crc, now_ns):
            new |= self._trip('crc_burst', f'{self.burst_count} CRC errors within '
                              f'{self.window_ns / 1e6:.0f} ms', now_ns)
        if self._burst(self._seq_times, d_seq, now_ns):
            new |= self._trip('sequence_burst', f'{self.burst_count} sequence errors within '
                              f'{self.window_ns / 1e6:.0f} ms', now_ns)
        if self._burst(self._auth_times, d_auth, now_ns):
            new |= self._trip('auth_burst', f'{self.burst_count} datagrams with a bad or missing '
                              f'authentication tag within {self.window_ns / 1e6:.0f} ms', now_ns)
        if now_ns - max(stats.last_rx_ns, base) > p:
            new |= self._trip('link_lost', f'no datagram for more than {p / 1e6:.0f} ms', now_ns)
        elif now_ns - max(stats.last_sensor_ns, base) > p:
            new |= self._trip('stale', f'no valid sensor frame for more than {p / 1e6:.0f} ms',
                              now_ns)
        if stats.last_delay_ns > p:
            new |= self._trip('delayed', f'sensor frame delayed by '
                              f'{stats.last_delay_ns / 1e6:.1f} ms (> {p / 1e6:.0f} ms)', now_ns)
        self.rig_estop = bool(stats.rig_estop)
        if self.rig_estop:
            new |= self._trip('estop', 'the rig reports an E-stop', now_ns)
        self.rig_status = status = int(stats.rig_status)
        if status & STATUS_FAULT:
            new |= self._trip('rig_fault', 'the rig reports a fault (status bit 3)', now_ns)
        if status & STATUS_INTERLOCK:
            new |= self._trip('rig_interlock', 'the rig reports an open interlock (status '
                              'bit 4)', now_ns)
        since = stats.rig_safe_since_ns
        if (since and armed_since_ns is not None and now_ns - max(since, armed_since_ns) > p):
            new |= self._trip('rig_safe', f'the rig stays in its safe state (status bit 2) '
                              f'{p / 1e6:.0f} ms after the bridge commanded ACTIVE', now_ns)
        if (self.tripped and self.auto_rearm_ns and not self.estop and not self.rig_estop
                and not status & (STATUS_FAULT | STATUS_INTERLOCK)
                and now_ns - (self._last_fault_ns or 0) >= self.auto_rearm_ns):
            self.rearm(now_ns)
        return new, self.tripped

    def healthy(self, now_ns):
        """No fault condition active right now (ignores the latch)."""
        return self._last_fault_ns is None or now_ns - self._last_fault_ns > self.period_ns

    def rearm(self, now_ns):
        """Leave the safe state if no fault is active and the E-stop is released.

        Returns ``(ok, message)``.
        """
        if self.estop:
            return False, 'E-stop still engaged; release it first'
        if self.rig_estop:
            return False, 'the rig still reports an E-stop; reset it at the rig'
        if self.rig_status & STATUS_FAULT:
            return False, 'the rig still reports a fault (status bit 3); clear it at the rig'
        if self.rig_status & STATUS_INTERLOCK:
            return False, 'the rig still reports an open interlock (status bit 4)'
        if not self.healthy(now_ns):
            return False, f'fault still active: {self.message}'
        self.tripped = None
        self.trip_ns = None
        self.message = ''
        self._crc_times.clear()
        self._seq_times.clear()
        self._auth_times.clear()
        return True, 're-armed'
