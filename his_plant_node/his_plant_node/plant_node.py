"""plant_node: a simulated vehicle on a road, stepped at a fixed rate (default 1 kHz).

``model``: ``7dof`` (the linear plant of thesis eqs 3.4-3.8) or ``10dof`` (the nonlinear
car of Section 3.4 with Magic Formula tyres; VehicleState then carries the planar fields).
``scenario``: a scenario of ``his.scenarios`` (name or YAML path; the same definition that
``his simulate`` runs) gives the road, the driver and the speed; ``''`` or ``unnamed`` uses
the ``road.*`` parameters instead. ``road.type: rig_excitation`` puts the car on a simulated
four-post rig driven by the excitation generator of :mod:`his.rig.excitation`
(``road.rig.*``, the parameters rig_bridge_node has as ``excitation.*``);
``rig_command`` makes the posts follow the RigCommand set-points on
``road.rig_command_topic`` (what rig_bridge_node's ``sim`` driver publishes).

10-DOF only: ``suspension`` adds a :mod:`his.hydraulics` system under the car
(spring-damper only, passive HIS, anti-roll bar; see :mod:`his.sim.plants`), and
``actuation.enabled`` closes the loop of the active HIS: the plant subscribes
``/his/servo_command`` (ServoCommand) and ``/his/circuit_config`` (CircuitConfig) and
applies the servo forces of :class:`his.hydraulics.actuator.ActuatorModel` (eq 7.15 pressure unit,
directional valves with a finite switching time) on top of the suspension system; with
``actuation.flow_limited`` (default) the servo also sees the strut deflection rates of each
sample (its load flow against the valve's rated flow, as the offline studies). In
lock-step it then also waits for command k and configuration k before stepping from
sample k. SuspensionMeasurement.circuit_pressure then carries the simulated circuit gauge
pressures ``p_A = p0_A + dp/2``, ``p_B = p0_B - dp/2`` (p0 = passive HIS accumulator
pressures, 0 without a passive HIS; dp = servo load pressure), marked valid, so the
supervisor's pressure-limit fault sees them.

Publishes ``/his/vehicle_state`` (VehicleState), ``/his/suspension_measurement``
(SuspensionMeasurement), ``/his/run_status`` (RunStatus) and, in lock-step, ``/clock``.

Timing modes:
- ``realtime``: samples follow the wall clock (sensor-data QoS, stamps = the wall clock at
  the start + sample time); the node catches up if it falls behind (no sample is skipped,
  the time base does not drift) and counts each sample published more than
  ``realtime.max_lag_s`` late as an overrun (``overruns``, ``max_lag_s`` on /diagnostics).
  With actuation it measures the loop where it ends: ``servo_loop_p50_us`` / ``_p99_us``
  (a ServoCommand's arrival against the due time of its state sample) and ``mode_path_*``
  (the same for a CircuitConfig) on /diagnostics (his_ros.actuation).
  ``realtime.start`` (default ``auto``: wait for a bounded run, start at once for an
  unbounded one) makes it wait for the same start condition as lock-step: the
  ``lockstep.min_subscribers`` on the state topic and the ``lockstep.wait_topics``, then
  ``lockstep.start_delay_s``, at most ``lockstep.start_timeout_s`` (then exit 1), so a
  recorder or a MEM node that starts after the plant misses nothing.
- ``lockstep``: reliable QoS; after each sample the node waits until every configured
  participant (the MEM node, the recorder, the supervisor, the controller) has published a
  StepAck for it (and, with actuation, the ServoCommand and CircuitConfig of the sample have
  arrived), then advances. Output is deterministic and nothing is lost.
The run ends after ``duration_s`` (then the node exits 0) or on SIGINT.
"""

import time

from rclpy.duration import Duration
from rosgraph_msgs.msg import Clock

from his.errors import ParameterError
from his.hydraulics.actuator import ActuatorModel
from his.sim.plants import circuit_gauge_pressures, plant_from_params
from his_msgs.msg import RigCommand, RunStatus, SuspensionMeasurement, VehicleState
from his_plant_node import rig_like
from his_plant_node.messages import fill_circuit_pressures, fill_planar_measurement, state_filler
from his_plant_node.parameters import SPECS
from his_ros import qos
from his_ros.actuation import ActuationInput
from his_ros.cdr import codec
from his_ros.composition import HisNode
from his_ros.convert import fill_measurement, ns_to_stamp
from his_ros.diagnostics import NodeDiagnostics
from his_ros.lockstep import AckBarrier
from his_ros.params import declare
from his_ros.runner import run

#: Real time: while catching up, serve one callback (command, configuration, set-point) at
#: least this often (s), so a long burst does not overflow the subscription queues.
SERVE_PERIOD_S = 0.005



class PlantNode(HisNode):
    """Simulated vehicle plant (7-DOF linear or 10-DOF nonlinear)."""

    def __init__(self, stop):
        super().__init__('plant_node')
        self.stop = stop
        self.p = p = declare(self, SPECS + rig_like.SPECS)
        self.sensors = rig_like.RigLikeSensors(p)   # rig-like mode: sensor models, truth apart
        self.plant, what, vehicle, scenario, self.n_samples = plant_from_params(p)
        road_type = p['road.type']
        self.lockstep = p['timing'] == 'lockstep'
        start = p['realtime.start']
        if start == 'auto':
            start = 'wait' if self.n_samples is not None else 'immediate'
        # lock-step always waits; real time waits unless 'immediate'
        self.wait_start = self.lockstep or start == 'wait'
        self.diag = NodeDiagnostics(self)
        self.diag.set_value('vehicle', vehicle.name)
        self.diag.set_value('model', p['model'])
        self.diag.set_value('scenario', p['scenario'])
        self.diag.set_value('suspension', p['suspension'])
        self.act = None
        if p['actuation.enabled']:
            if p['model'] != '10dof':
                raise ParameterError('actuation.enabled needs model 10dof')
            self.act = ActuationInput(self, ActuatorModel(
                p['actuation.architecture'], p['actuation.hydraulics'], p['actuation.timeout_s'],
                flow_limited=p['actuation.flow_limited']),
                self.diag, 'lockstep' if self.lockstep else 'sensor')
            self.diag.set_value('actuation', p['actuation.architecture'])
        self.road = getattr(self.plant, 'sim', self.plant).road
        if road_type == 'rig_command' and scenario is None:
            self.create_subscription(
                RigCommand, p['road.rig_command_topic'], self.on_rig_command, 10,
                event_callbacks=qos.mismatch_callbacks(self, self.diag,
                                                       p['road.rig_command_topic'],
                                                       'subscription'))
        profile = qos.PROFILES['lockstep' if self.lockstep else 'sensor']

        def pub(msg_type, topic, profile):
            return self.create_publisher(msg_type, topic, profile, event_callbacks=(
                qos.mismatch_callbacks(self, self.diag, topic, 'publisher')))
        self.state_pub = pub(VehicleState, rig_like.state_topic(p), profile)
        self.meas_pub = pub(SuspensionMeasurement, p['measurement_topic'], profile)
        self.status_pub = pub(RunStatus, '/his/run_status', qos.STATUS)
        self.clock_pub = pub(Clock, '/clock', 10) if self.lockstep else None
        self.barrier = AckBarrier(self, p['lockstep.participants'], diagnostics=self.diag)
        self.fill_state = state_filler(self.plant)
        # raw CDR out (his_ros.cdr): records filled in place, packed once per sample
        self.state_codec, self.meas_codec = codec(VehicleState), codec(SuspensionMeasurement)
        self.state_msg, self.meas_msg = self.state_codec.new(), self.meas_codec.new()
        self.started = None
        self.max_lag = 0.0
        if not self.lockstep:
            self.diag.count('overruns', 0)   # present (0) from the start
        self.t_base_ns = 0
        self.exit_code = 0
        self.created = time.monotonic()
        self._status(RunStatus.STARTING)
        self.get_logger().info(
            f'{vehicle.name} {p["model"]}, {what}, {p["timing"]}, dt {p["dt_s"]} s, '
            f'{self.n_samples or "unbounded"} samples')

    # -- helpers --------------------------------------------------------------------
    def on_rig_command(self, msg):
        try:
            self.road.set(msg.post_position, msg.post_velocity)
        except ParameterError as exc:
            self.diag.count('dropped_rig_command', warn=f'dropped a RigCommand: {exc}')

    def _f_act(self):
        """Servo forces (4,) [N] for the step from the current sample, or None (no actuation)."""
        if self.act is None:
            return None
        rates = getattr(self.plant, 'strut_rates', None)
        f = self.act.forces((self.t_base_ns + round(self.plant.t * 1e9)) * 1e-9,
                            None if rates is None else rates())
        for key, n in self.act.model.counts.items():   # stale/disabled/rejected commands
            self.diag.set_value(f'actuation_{key}', n)
        return f

    def _status(self, state):
        msg = RunStatus(source_node=self.get_fully_qualified_name(), scenario=self.p['scenario'],
                        state=state, last_sample_index=max(self.plant.index, 0),
                        sim_time=self.plant.t)
        msg.header.stamp = self.get_clock().now().to_msg()
        self.status_pub.publish(msg)

    def _publish(self, sample):
        stamp = ns_to_stamp(self.t_base_ns + round(sample.t * 1e9))
        if self.clock_pub is not None:
            self.clock_pub.publish(Clock(clock=stamp))
        self.fill_state(self.state_msg, sample, self.p['frame_id'], stamp)
        self.state_pub.publish(self.state_codec.pack(self.state_msg))
        meas = self.sensors.apply(self.plant.measurement(sample))
        fill_measurement(self.meas_msg, sample, meas, self.plant.model_id, self.p['frame_id'],
                         stamp)
        fill_planar_measurement(self.meas_msg, meas)
        self.sensors.mark_invalid(self.meas_msg)
        self._fill_pressures(self.meas_msg)
        self.meas_pub.publish(self.meas_codec.pack(self.meas_msg))
        self.diag.count('published')
        self.diag.set_value('sim_time_s', f'{sample.t:.3f}')

    def _fill_pressures(self, msg):
        """Circuit gauge pressures (module docstring), valid with a passive HIS or actuation."""
        p = circuit_gauge_pressures(self.plant, None if self.act is None else self.act.model)
        if p is not None:
            fill_circuit_pressures(msg, p)

    def _done(self):
        return self.n_samples is not None and self.plant.index + 1 >= self.n_samples

    # -- the loop -------------------------------------------------------------------
    def spin_step(self, executor):
        if self.started is None:
            return self._wait_for_start(executor)
        if self.lockstep:
            self._lockstep_step(executor)
        else:
            self._realtime_step(executor)

    def _wait_for_start(self, executor):
        executor.spin_once(timeout_sec=0.02)
        if self.wait_start:
            need = self.p['lockstep.min_subscribers']
            have = self.state_pub.get_subscription_count()
            unmatched = [t for t in self.p['lockstep.wait_topics'] if t and not (
                self.count_publishers(t) and self.count_subscribers(t))]
            # every participant's StepAck publisher matched: no early ack is lost
            if self.lockstep and not self.barrier.publishers_matched()[0]:
                unmatched.append('/his/step_ack')
            if have < need or unmatched:
                if time.monotonic() - self.created > self.p['lockstep.start_timeout_s']:
                    self.diag.set_error(f'only {have} of {need} subscribers on '
                                        f'{self.p["state_topic"]}, topics without publisher '
                                        f'or subscriber {unmatched}, after start timeout')
                    self.exit_code = 1
                    self.stop.request('start timeout')
                return
            # let the matched readers finish discovery of our other topics (and the MEM ->
            # recorder pair of /his/mode_energy, whose match the plant cannot observe)
            time.sleep(self.p['lockstep.start_delay_s'])
            self.diag.set_value('start_wait_s', f'{time.monotonic() - self.created:.3f}')
        if not self.lockstep:
            self.t_base_ns = self.get_clock().now().nanoseconds
            if self.act is not None:     # the loop's latencies from the first sample on
                self.act.latency = True
        self.started = time.monotonic()
        self._status(RunStatus.RUNNING)
        self._publish(self.plant.sample())
        if self.lockstep:
            self._await_step(executor, 0)

    def _lockstep_step(self, executor):
        if self._done():
            return self.stop.request('finished')
        sample = self.plant.step(f_act=self._f_act())
        self._publish(sample)
        self._await_step(executor, sample.index)

    def _await_step(self, executor, index):
        if not self.barrier.await_step(
                executor, index, self.p['lockstep.ack_timeout_s'], self.stop, self.diag,
                None if self.act is None else self.act.missing_for(index)):
            self.exit_code = 1

    def _realtime_step(self, executor):
        """Publish every sample that is due by the wall clock (never skipping one: the time
        base does not drift); a sample published more than ``realtime.max_lag_s`` after its
        due time is an overrun (counted, WARN), the largest lag is ``max_lag_s``. A stop
        request ends a catch-up burst at once (SIGINT is honoured however far behind)."""
        dt, max_lag = self.plant.dt, self.p['realtime.max_lag_s']
        due = int((time.monotonic() - self.started) / dt)
        served = time.monotonic()
        while self.plant.index < due and not self._done() and not self.stop:
            self._publish(self.plant.step(f_act=self._f_act()))
            now = time.monotonic()
            if now - served > SERVE_PERIOD_S:   # a long burst still reads its inputs
                executor.spin_once(timeout_sec=0)
                served = now = time.monotonic()
            lag = now - self.started - self.plant.index * dt
            if lag > self.max_lag:
                self.max_lag = lag
                self.diag.set_value('max_lag_s', f'{lag:.4f}')
            if lag > max_lag:
                self.diag.count('overruns', warn=f'real-time plant {lag * 1e3:.1f} ms behind '
                                f'the clock at sample {self.plant.index}')
        if self._done():
            return self.stop.request('finished')
        executor.spin_once(timeout_sec=max(0.0, self.plant.dt / 2))

    def finish(self, executor):
        """Publish the final run status and let readers collect what is in flight."""
        finished = self.stop.reason == 'finished'
        self._status(RunStatus.FINISHED if finished else RunStatus.ABORTED)
        for pub in (self.state_pub, self.meas_pub, self.status_pub):
            pub.wait_for_all_acked(Duration(seconds=1))
        self.diag.publish()
        end = time.monotonic() + 0.2
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        self.get_logger().info(f'run {"finished" if finished else "stopped"} after '
                               f'{self.plant.index + 1} samples ({self.plant.t:.3f} s)')


#: The class his_ros.container builds (the node can share a process with others).
NODE = PlantNode


def main(args=None):
    raise SystemExit(run(PlantNode, args))


if __name__ == '__main__':
    main()
