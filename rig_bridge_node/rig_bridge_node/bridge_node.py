"""rig_bridge_node: a test rig on the stack's topics through a driver plugin.

Every cycle (``rate_hz``): driver.read() -> watchdog -> Table 6.2 limiter -> driver.write().
Publishes ``/his/suspension_measurement`` (SuspensionMeasurement, one per new sensor frame,
stamped with when the rig took the sample: SensorFrame.sample_ns)
and ``/his/rig/applied_command`` (RigCommand, what was sent, with the bridge state);
subscribes ``/his/rig/command`` (RigCommand set-points), ``/his/servo_command``
(ServoCommand) and ``/his/circuit_config`` (CircuitConfig) for servo pressure and valves,
and ``/his/rig/estop`` (std_msgs/Bool). Services ``~/estop`` (std_srvs/SetBool) and
``~/rearm`` (std_srvs/Trigger; refused with the reason). The state machine (waiting,
active, safe, estop, holding) is his.rig.bridge.RigBridge; commands are played as a smooth
curve (his.rig.setpoint, ``setpoint.max_interval_s``). Watchdog trips, clips and link
errors are counted on /diagnostics. See docs/rig-bridge.md.
"""

import time
from collections import deque

import numpy as np
from builtin_interfaces.msg import Time as TimeMsg
from rclpy.duration import Duration
from std_msgs.msg import Bool
from std_srvs.srv import SetBool, Trigger

from his.rig.bridge_config import bridge_from_params
from his.rig.driver import available, load_driver
from his.rig.frames import MODE_ACTIVE, CommandFrame
from his.rig.report import SeqUnwrap, bridge_values, jitter_values
from his_msgs.msg import CircuitConfig, RigCommand, ServoCommand, SuspensionMeasurement
from his_ros import qos
from his_ros.composition import HisNode
from his_ros.diagnostics import NodeDiagnostics
from his_ros.endpoints import publisher, subscription
from his_ros.runner import finish_run, node_main

from .bridge_params import SPECS, declare_checked, declare_driver
from .messages import command_frame, fill_measurement, fill_rig_command, valves_from_circuit_config


class RigBridgeNode(HisNode):
    """Rig bridge node."""

    def __init__(self, stop):
        super().__init__('rig_bridge')
        self.stop = stop
        self.p = p = declare_checked(self, SPECS, strict=False)   # the driver's come next
        self.diag = NodeDiagnostics(self, hardware_id=f'rig:{p["driver"]}')
        cls = load_driver(p['driver'])
        dcfg = declare_driver(self, cls)
        self.driver = cls()
        self.driver.on_configure(dcfg, {'node': self})
        if not cls.tested:
            self.diag.set_value('driver_untested', 'true')
            self.get_logger().warning(f'driver {cls.name!r} is UNTESTED against hardware')
        self.dt = 1.0 / p['rate_hz']
        self.bridge, mass, wd, warn = bridge_from_params(self.driver, p)
        if warn:
            self.diag.count('clip_excitation_scaled', warn=warn)
        self.servo = {'pressure': None, 'valves': np.zeros(4, dtype=np.uint8)}
        self.meas_pub = publisher(self, SuspensionMeasurement, p['measurement_topic'],
                                  qos.PROFILES[p['qos']])
        self.applied_pub = self.create_publisher(RigCommand, p['applied_topic'],
                                                 qos.PROFILES[p['qos']])
        subscription(self, RigCommand, p['command_topic'], self.on_command, 10)
        # the valve and servo inputs are latest-value inputs of the cycle: with qos sensor
        # (a real-time stack, whose controller and supervisor write best effort) a
        # best-effort reader, which matches best-effort and reliable writers alike; a
        # reliable one would match no best-effort writer, and no command would arrive
        inputs = qos.SENSOR if p['qos'] == 'sensor' else 10
        if p['servo_topic']:
            subscription(self, ServoCommand, p['servo_topic'], self.on_servo, inputs)
        if p['config_topic']:
            subscription(self, CircuitConfig, p['config_topic'], self.on_config, inputs)
        subscription(self, Bool, '/his/rig/estop', self.on_estop_topic, 10)
        self.create_service(SetBool, '~/estop', self.on_estop_srv)
        self.create_service(Trigger, '~/rearm', self.on_rearm_srv)
        self.meas, self.applied = SuspensionMeasurement(), RigCommand()
        self.index_of = SeqUnwrap()       # frame seq (32 bit) -> sample_index
        self.jitter_us = deque(maxlen=20000)   # cycle lateness (us), the latest cycles
        self.next_ns = None
        self.k = 0
        self.last_stamp_ns = 0          # ns, the last measurement stamp (node clock)
        self.in_error = False
        self.diag.set_value('driver', cls.name)
        self.diag.set_value('drivers_available', ','.join(sorted(available())))
        self.diag.before_publish.append(self._report)   # fresh with every publication
        self.bridge.activate(time.monotonic_ns())
        self.get_logger().info(f'rig bridge: driver {cls.name}, {p["rate_hz"]} Hz, mass '
                               f'{mass:.0f} kg, watchdog {wd["period_s"] * 1e3:.0f} ms')

    # -- inputs ---------------------------------------------------------------------
    def on_command(self, msg):
        rx = time.monotonic_ns()
        cmd = command_frame(msg)
        if cmd is None:
            return self.diag.count('dropped_wrong_size', warn='RigCommand with wrong array sizes')
        self._servo_into(cmd)
        self.diag.count('commands_received')
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        self.bridge.set_command(cmd, rx, stamp)   # a NaN: counted, safe state next cycle

    def _servo_into(self, cmd):
        dp = self.servo['pressure']
        base = self.p['servo.base_pressure_pa']
        dp = 0.0 if dp is None else dp
        cmd.servo_pressure = np.array([base + dp / 2, base - dp / 2])
        cmd.valves = self.servo['valves'].copy()

    def on_servo(self, msg):
        if msg.architecture != ServoCommand.ACTIVE_HIS:
            return self.diag.count('dropped_unsupported_servo', warn=(
                'ServoCommand architecture FULL_ACTIVE has no actuator on this rig; ignored'))
        self.servo['pressure'] = float(msg.pressure) if msg.enabled else 0.0
        self._refresh()

    def on_config(self, msg):
        self.servo['valves'] = valves_from_circuit_config(msg)
        self._refresh()

    def _refresh(self):
        cur = CommandFrame(mode=MODE_ACTIVE)
        self._servo_into(cur)
        if not np.isfinite(cur.servo_pressure).all():
            return self.diag.count('dropped_non_finite_servo', warn='non-finite servo '
                                   'pressure ignored')
        self.bridge.set_hydraulics(cur.servo_pressure, cur.valves)

    def _estop(self, engaged, source):
        ok, msg = self.bridge.estop(engaged, time.monotonic_ns())
        self.diag.count('estop_engaged' if engaged else 'estop_released',
                        warn=f'{msg} ({source})' if engaged else None)
        return ok, msg

    def on_estop_topic(self, msg):
        self._estop(bool(msg.data), 'topic /his/rig/estop')

    def on_estop_srv(self, req, resp):
        resp.success, resp.message = self._estop(bool(req.data), 'service')
        return resp

    def on_rearm_srv(self, req, resp):
        resp.success, resp.message = self.bridge.rearm(time.monotonic_ns())
        if resp.success and self.in_error:
            self.diag.set_error('')
            self.in_error = False
        self.diag.count('rearm_ok' if resp.success else 'rearm_refused',
                        warn=None if resp.success else f're-arm refused: {resp.message}')
        return resp

    # -- the cycle ------------------------------------------------------------------
    def spin_step(self, executor):
        dt_ns = int(self.dt * 1e9)
        if self.next_ns is None:
            self.next_ns = time.monotonic_ns() + dt_ns
        while True:
            remaining = self.next_ns - time.monotonic_ns()
            if remaining <= 0 or self.stop:
                break
            executor.spin_once(timeout_sec=min(remaining * 1e-9, 0.05))
        now = time.monotonic_ns()
        late = now - self.next_ns
        self.jitter_us.append(late / 1e3)
        if late > dt_ns:
            skipped = late // dt_ns
            self.diag.count('overruns', warn=f'cycle {late / 1e6:.2f} ms late')
            self.next_ns += skipped * dt_ns
        scheduled = self.next_ns              # this cycle's deadline on the dt grid
        self.next_ns += dt_ns
        self._cycle(now, scheduled)

    def _cycle(self, now, scheduled=None):
        res = self.bridge.cycle(now, scheduled)
        for key, message in res.events:
            self.diag.count(key, warn=message)
        if res.new_trip:
            self.diag.set_error(f'safe state: {self.bridge.watchdog.message}')
            self.in_error = True
        elif res.state in ('active', 'holding') and self.in_error:
            self.diag.set_error('')       # re-armed (service or auto_rearm_s)
            self.in_error = False
        clock_now, mono_now = self.get_clock().now(), time.monotonic_ns()
        for frame in res.frames:
            self.meas_pub.publish(fill_measurement(self.meas, frame, self.index_of(frame.seq),
                                                   self.p['source_id'], self.p['frame_id'],
                                                   self._sample_stamp(frame, clock_now,
                                                                      mono_now)))
            self.diag.count('published')
        self.k += 1
        if self.k % self.p['applied_every'] == 0 or res.new_trip:
            # stamped with the time the command is for: the cycle's scheduled time, mapped
            # to the ROS clock with two adjacent reads (not `now`, read before the cycle's
            # work: that put the cycle's own run time, up to ms on a busy machine, into
            # the stamp)
            late = (Duration(nanoseconds=max(mono_now - scheduled, 0)) if scheduled
                    else Duration())
            self.applied_pub.publish(fill_rig_command(
                self.applied, res.command, res.state, self.bridge.reason, self.k,
                (clock_now - late).to_msg()))

    def _sample_stamp(self, frame, clock_now, mono_now):
        """The measurement's stamp: when the rig took the sample (``frame.sample_ns``, the
        driver's mapping of the rig's stamp, his.rig.sample_time; else its receive time),
        on the node's clock, strictly after the previous one. A late cycle drains several
        frames; stamped with the cycle's clock they would all carry one time."""
        t = frame.sample_ns or frame.rx_ns
        back = max(mono_now - t, 0) if t else 0
        ns = max(clock_now.nanoseconds - back, self.last_stamp_ns + 1)
        self.last_stamp_ns = ns
        return TimeMsg(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    def _report(self):
        """Bridge, link and cycle-jitter values (:mod:`his.rig.report`) on /diagnostics."""
        values = bridge_values(self.bridge, self.driver, self.k)
        values.update(jitter_values(self.jitter_us))
        for key, value in values.items():
            self.diag.set_value(key, value)

    def finish(self, executor):
        """Brake within the limits and send the safe hold (one command per cycle, the
        velocity never steps), close the link, publish the final diagnostics."""
        sent = self.bridge.deactivate(time.monotonic_ns(), wait=time.sleep)
        self.diag.set_value('shutdown_commands', len(sent))
        finish_run(self, executor, 0.2, lambda: f'rig bridge stopped after {self.k} cycles '
                   f'(state {self.bridge.state})')


#: The class his_ros.container builds (the node can share a process with others).
NODE = RigBridgeNode
main = node_main(NODE, __name__)
