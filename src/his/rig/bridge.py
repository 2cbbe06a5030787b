"""One rig bridge cycle, independent of ROS: read -> watchdog -> state -> limit -> write.

:class:`RigBridge` owns a driver, the :class:`CommandLimiter`, the :class:`Watchdog`
and the :class:`SetpointStream`. The node (rig_bridge_node) calls :meth:`cycle` at a
fixed rate and only converts messages; the benchmark and the tests call it without ROS.

The states and their transitions are the table of :mod:`his.rig.states` (waiting,
active, safe, estop, holding). Every command written, in every state and across every
transition, comes out of :meth:`CommandLimiter.track`, so the commanded position,
velocity and acceleration never leave the Table 6.2 limits: a stop or a hold is a
limited ramp, never a step.
"""

from dataclasses import dataclass, field

import numpy as np

from his.rig.frames import (
    MODE_ACTIVE,
    N_CIRCUITS,
    N_VALVES,
    CommandFrame,
    safe_command,
)
from his.rig.limits import CommandLimiter
from his.rig.setpoint import SetpointStream
from his.rig.states import ARMED, next_state


@dataclass
class CycleResult:
    """What one cycle did."""

    frames: list = field(default_factory=list)   # SensorFrames read this cycle, oldest first
    frame: object = None                     # the newest of them, or None
    command: CommandFrame = None             # the command written
    events: list = field(default_factory=list)   # (counter key, message) to diagnose
    new_trip: str = ''                       # watchdog reason if it tripped this cycle
    state: str = 'waiting'


class RigBridge:
    """Driver + limiter + watchdog + set-point stream, and the state machine.

    Parameters
    ----------
    driver : his.rig.driver.RigDriver
        Configured (``on_configure`` done), not yet active.
    limits : RigLimits
    watchdog : Watchdog
    dt : float
        Cycle period (s).
    vehicle_mass_kg : float
    safe_pressure_pa : float
        Servo pressure set-point of the safe state (Pa gauge).
    excitation : callable, optional
        ``exc(t) -> (x (6,), v (6,))``; when given it replaces the actuator set-points of
        the incoming commands from the moment the bridge becomes active (not after a
        re-arm: the bridge then holds).
    max_interval_s : float
        :class:`SetpointStream` knot interval limit (s).
    """

    def __init__(self, driver, limits, watchdog, dt, vehicle_mass_kg, safe_pressure_pa=0.0,
                 excitation=None, max_interval_s=0.25):
        self.driver, self.limits, self.watchdog, self.dt = driver, limits, watchdog, dt
        self.limiter = CommandLimiter(limits, dt, vehicle_mass_kg)
        self.stream = SetpointStream(dt, max(max_interval_s, 2 * dt))
        self.safe_pressure = float(safe_pressure_pa)
        self.excitation = excitation
        self.state = 'waiting'
        self.reason = ''                 # why the bridge is safe / in E-stop
        self.desired = None              # newest valid command (mode, servo, valves)
        self.latest_invalid = False      # the newest command was NaN/Inf
        self.hydraulics = None           # (servo pressure (2,), valves (4,)) override
        self.last_frame = None
        self.hold = None                 # hold target (6,) of active-without-command/holding
        self.active_since_ns = None
        self.armed_since_ns = None
        self.rearm_ns = None
        self.commands = 0                # commands received (valid or not)
        self._pending = []               # commands given without a receive time
        self._events = []
        self._exc_on = excitation is not None
        self.cycles = 0

    # -- lifecycle ------------------------------------------------------------------
    def activate(self, now_ns):
        self.driver.on_activate(now_ns)

    def deactivate(self, now_ns, wait=None, hold_cycles=3):
        """Stop within the limits, send the safe hold, then close the driver.

        The commanded velocity never steps: from the last command the limiter brakes at
        the acceleration limit (:meth:`CommandLimiter.track` towards where braking ends;
        at 0.4 m/s and 2000 kg 3 cycles of 2 ms), one SAFE command per cycle, then holds
        that position with zero velocity for ``hold_cycles`` cycles.

        Parameters
        ----------
        now_ns : int
            Monotonic time of the first shutdown command (ns); the next ones are stamped
            one cycle apart.
        wait : callable, optional
            ``wait(dt_s)`` between two commands, so the rig gets them a cycle apart (the
            node passes ``time.sleep``); None = write them back to back.
        hold_cycles : int

        Returns
        -------
        list of CommandFrame
            The commands written (the ramp, then the hold).
        """
        lim = self.limiter
        stop = np.full(6, np.nan)                # track(NaN) = brake to where braking ends
        n_max = int(np.ceil(self.limits.velocity_mps / (lim.a_max.min() * self.dt))) + 2
        steps = []
        for _ in range(n_max):
            if not np.any(lim.v):
                break
            x, v, _ = lim.track(stop, None, count=False)
            steps.append((x.copy(), v.copy()))
        steps += [(lim.x.copy(), np.zeros(6))] * hold_cycles
        sent = []
        for k, (x, v) in enumerate(steps):
            cmd = safe_command(x, self.safe_pressure)
            cmd.post_velocity, cmd.lateral_velocity = v[:4].copy(), v[4:].copy()
            try:
                self.driver.write(cmd, now_ns + k * int(self.dt * 1e9))
            except Exception:  # noqa: BLE001 - shutting down regardless
                break
            sent.append(cmd)
            if wait is not None and k + 1 < len(steps):
                wait(self.dt)
        self.driver.on_deactivate(now_ns)
        return sent

    # -- inputs ---------------------------------------------------------------------
    def set_command(self, cmd, rx_ns=None, stamp_ns=0):
        """A new requested command (from the command topic), received at ``rx_ns``.

        ``stamp_ns`` is the sender's stamp (0 = none); without ``rx_ns`` the command is
        taken as received at the next cycle. A NaN/Inf command is counted, trips the
        safe state at the next cycle and blocks :meth:`rearm` until a valid one arrives.
        """
        self.commands += 1
        if not cmd.is_finite():
            self.latest_invalid = True
            self.limiter.counts['rejected_non_finite'] += 1
            self._events.append(('rejected_non_finite',
                                 'command with NaN/Inf set-point rejected'))
            return
        self.latest_invalid = False
        if rx_ns is None:
            self._pending.append((cmd, stamp_ns))
        else:
            self._accept(cmd, rx_ns, stamp_ns)

    def _accept(self, cmd, rx_ns, stamp_ns):
        self.desired = cmd
        self.desired_rx_ns = rx_ns
        if cmd.mode != MODE_ACTIVE:
            self.stream.reset()
            return
        ev = self.stream.push(rx_ns, stamp_ns, cmd.position, cmd.velocity)
        if ev == 'out_of_order':
            self._events.append(('setpoint_out_of_order', 'set-point not newer than the '
                                 'previous one dropped'))
        elif ev == 'late':
            self._events.append(('setpoint_late', 'set-point arrived after the curve needed '
                                 'it: joined from the extrapolation'))

    def set_hydraulics(self, servo_pressure, valves):
        """Servo pressure set-points (2,) and valve positions (4,) for ACTIVE commands."""
        self.hydraulics = (np.asarray(servo_pressure, dtype=float).reshape(N_CIRCUITS),
                           np.asarray(valves, dtype=np.uint8).reshape(N_VALVES))

    # -- transitions ----------------------------------------------------------------
    def _go(self, event, now_ns):
        new = next_state(self.state, event)
        if new != self.state:
            if new in ARMED and self.state not in ARMED:
                self.armed_since_ns = now_ns
            elif new not in ARMED:
                self.armed_since_ns = None
            self.state = new
        return new

    def _measured(self):
        """The last measured actuator positions (6,), limiter position where unknown."""
        if self.last_frame is None:
            return self.limiter.x.copy()
        p = np.asarray(self.last_frame.actuator_position, dtype=float)
        return np.where(np.isfinite(p), p, self.limiter.x)

    def estop(self, engaged, now_ns):
        """Engage or release the E-stop; returns (ok, message)."""
        events = self._events
        self.watchdog.set_estop(engaged, now_ns, 'bridge')
        try:
            self.driver.estop(engaged, now_ns)
        except Exception as exc:  # noqa: BLE001 - the safe commands still go out
            events.append(('driver_errors', f'driver E-stop failed: {exc}'))
        if engaged:
            if self.state != 'estop':
                self.reason = 'estop'
                events.append(('watchdog_estop', 'E-stop engaged'))
            self._go('estop', now_ns)
            return True, 'E-stop engaged'
        if self.state == 'estop' and not self.watchdog.rig_estop:
            self._go('estop_released', now_ns)
        return True, 'E-stop released (re-arm to continue)'

    def rearm(self, now_ns):
        """Leave the safe state if nothing forbids it; returns (ok, message).

        Refused while an E-stop is engaged, a fault is active (watchdog) or the newest
        command is NaN/Inf. On success the bridge holds the measured actuator position
        (``holding``) until a valid command received after the re-arm.
        """
        wd = self.watchdog
        if self.state in ARMED:
            return True, f'already armed ({self.state})'
        if self.state == 'waiting':
            return False, 'no sensor frame from the rig yet (waiting)'
        if wd.estop or wd.rig_estop:
            return wd.rearm(now_ns)
        if self.latest_invalid:
            return False, ('the newest command is NaN/Inf: send a valid command (or none) '
                           'before re-arming')
        if self.state == 'estop':
            self._go('estop_released', now_ns)
        ok, msg = wd.rearm(now_ns)
        if not ok:
            return ok, msg
        reset = getattr(self.driver, 'reset_link', None)
        if reset is not None:
            reset()
        self.stream.reset()
        self._pending.clear()
        self.hold = self._measured()
        self.rearm_ns = now_ns
        self._rearm_count = self.commands
        self._exc_on = False
        self.reason = ''
        self._go('rearm', now_ns)
        return True, 're-armed: holding the measured position until a new command'

    def _trip(self, res, reason, message, now_ns):
        if self.state in ARMED:
            self.reason = reason
            res.events.append((f'watchdog_{reason}', f'safe state: {message}'))
            self._go('trip', now_ns)

    # -- the cycle ------------------------------------------------------------------
    def _reference(self, now_ns):
        """Reference (x, v) of the active state: excitation, command stream or hold."""
        if self._exc_on:
            x, v = self.excitation(max(now_ns - self.active_since_ns, 0) * 1e-9)
            return np.asarray(x, dtype=float), np.asarray(v, dtype=float)
        ref = self.stream.sample(now_ns)
        if ref is None:
            return self.hold, None
        return ref

    def _hydraulic_fields(self, cmd):
        if self.hydraulics is not None:
            cmd.servo_pressure = self.hydraulics[0].copy()
            cmd.valves = self.hydraulics[1].copy()
        elif self.desired is not None:
            cmd.servo_pressure = np.array(self.desired.servo_pressure, dtype=float)
            cmd.valves = np.array(self.desired.valves, dtype=np.uint8)

    def _command(self, res, now_ns):
        lim = self.limiter
        if self.state == 'waiting':
            return safe_command(lim.x, self.safe_pressure)
        if self.state == 'active' and not (self.desired is not None
                                           and self.desired.mode != MODE_ACTIVE
                                           and not self._exc_on):
            x_ref, v_ref = self._reference(now_ns)
            out = CommandFrame(mode=MODE_ACTIVE)
            self._hydraulic_fields(out)
            out.post_position, out.lateral_position = x_ref[:4], x_ref[4:]
            if v_ref is not None:
                out.post_velocity, out.lateral_velocity = v_ref[:4], v_ref[4:]
            cmd, events = lim.apply(out)
            res.events.extend(events)
            return cmd
        if self.state == 'holding':
            x, v, _ = lim.track(self.hold, None, count=False)
            cmd = safe_command(x, self.safe_pressure)
            cmd.mode = MODE_ACTIVE
        else:     # safe, estop, or a SAFE-mode request: stop, then hold where the rig is
            target = self._measured() if self.state != 'active' else np.full(6, np.nan)
            x, v, _ = lim.track(target, None, count=False)
            cmd = safe_command(x, self.safe_pressure)
        cmd.post_velocity, cmd.lateral_velocity = v[:4].copy(), v[4:].copy()
        return cmd

    def cycle(self, now_ns, ref_ns=None):
        """Run one read/write cycle at time ``now_ns`` (monotonic ns).

        ``ref_ns`` is the cycle's scheduled time (its deadline on the ``dt`` grid, <=
        ``now_ns``; default ``now_ns``): the set-point curve and the excitation are
        sampled there, so the limiter, which takes one step of ``dt`` per cycle, sees
        steps of exactly ``dt`` of the curve. Sampled at the wake-up time instead, a
        scheduling jitter ``d`` would command the velocity ``v (1 + d / dt)`` and an
        acceleration ``v (d_k - d_k-1) / dt^2`` (0.1 ms of jitter at 500 Hz on a 5 mm,
        0.5 Hz sine: 8 times its own ``A w^2``). The watchdog and the link use ``now_ns``.
        """
        ref_ns = now_ns if ref_ns is None else ref_ns
        self.cycles += 1
        res = CycleResult()
        res.events, self._events = self._events, []
        wd = self.watchdog
        for cmd, stamp in self._pending:
            self._accept(cmd, now_ns, stamp)
        self._pending = []
        try:
            res.frames = list(self.driver.read(now_ns) or ())
            res.frame = res.frames[-1] if res.frames else None
        except Exception as exc:  # noqa: BLE001 - a driver failure is a watchdog trip
            res.events.append(('driver_errors', f'driver read failed: {exc}'))
            if wd.driver_failed(now_ns, exc):
                res.new_trip = 'driver_error'
        if res.frame is not None:
            self.last_frame = res.frame
            if self.state == 'waiting' or (self.state == 'estop' and self.active_since_ns
                                           is None):
                self.limiter.reset(self._measured())
                self.hold = self.limiter.x.copy()
                wd.start(now_ns)
                self.active_since_ns = now_ns
                self._go('first_frame', now_ns)
        if self.active_since_ns is not None:
            new, reason = wd.update(self.driver.stats, now_ns, self.armed_since_ns)
            if new:
                res.new_trip = reason
        if wd.estop or wd.rig_estop:
            if self.state != 'estop':
                self.reason = 'estop'
                res.events.append(('watchdog_estop', f'E-stop: {wd.message or "engaged"}'))
            self._go('estop', now_ns)
        elif self.state == 'estop':
            self._go('estop_released', now_ns)
        if wd.tripped and self.state in ARMED:
            self._trip(res, wd.tripped, wd.message, now_ns)
        elif self.latest_invalid and self.state in ARMED:
            wd.command_rejected(now_ns)
            res.new_trip = res.new_trip or 'non_finite_command'
            self._trip(res, 'non_finite_command', 'NaN/Inf command rejected', now_ns)
        elif (not wd.tripped and self.state == 'safe' and wd.auto_rearm_ns
              and wd.healthy(now_ns)):
            self.rearm(now_ns)
        if (self.state == 'holding' and self.commands > self._rearm_count
                and self.desired is not None and self.desired_rx_ns > self.rearm_ns
                and self.desired.mode == MODE_ACTIVE and len(self.stream)):
            self._go('new_command', now_ns)
        cmd = self._command(res, ref_ns)
        try:
            self.driver.write(cmd, now_ns)
        except Exception as exc:  # noqa: BLE001
            res.events.append(('driver_errors', f'driver write failed: {exc}'))
            if wd.driver_failed(now_ns, exc):
                res.new_trip = res.new_trip or 'driver_error'
                self._trip(res, 'driver_error', wd.message, now_ns)
        res.command, res.state = cmd, self.state
        return res
