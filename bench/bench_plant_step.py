#!/usr/bin/env python3
"""CPU per sample of the 1 kHz plant and controller computation, against a baseline tree.

Two workloads, the pure computation of the real-time stack without ROS transport (issue
14; the stack's loop budget is 1.2 cores at 1 kHz for plant + MEM + supervisor +
controller + recorder):

- **plant**: one sample of the plant node with actuation: ``ActuatorModel.set_command`` /
  ``forces(t, strut_rates)``, ``Car10Plant.step``, the VehicleState and
  SuspensionMeasurement fills and their CDR packs (:mod:`his_ros.cdr`), the circuit gauge
  pressures; vehicle suv_table3_2, model 10dof, scenario brake_steer_80kmh, the active
  HIS servo with the flow limit.
- **controller**: one sample of hinf_controller_node's ``on_raw_state`` path without
  rclpy: ``decode_counted`` of a packed VehicleState (recorded from the plant workload),
  the stamp guard (:class:`his_ros.time_guard.StampGuard`), ``SwitchedCommand.inputs_for``
  and ``command`` (lock-step, roll configuration of the supervisor), and the ServoCommand
  pack.

Each workload runs in a child process, once on this tree and once on a **baseline tree**
exported with ``git archive`` (default: the merge base of HEAD with ``main``, the code
before this branch's changes until the branch is merged; after that pass the revision,
e.g. ``--baseline 3447384`` for the tree before issue 14's plant work;
``--baseline none`` skips it), put first on
PYTHONPATH (``src``, ``his_ros``, ``his_plant_node``). Children alternate (current,
baseline, current, ...) so both see the same machine load. Each child builds a fresh
plant / rule per repeat, warms up 100 samples, then times ``--samples`` samples with
``time.process_time`` (CPU, not wall); the figure is the best repeat (least disturbed by
the other processes on the machine), the median is reported too.

Run: ``source env.sh && python bench/bench_plant_step.py [--json]``.
This is a benchmark, not a test: it prints PASS/FAIL against the target and exits 0.
"""

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
TARGET_PLANT_US = 250.0          # us CPU per sample, quiet machine
#: tree parts the workloads import (core, ROS glue, plant node helpers)
TREE_PARTS = ('src', 'his_ros', 'his_plant_node')
PLANT_PARAMS = {'vehicle': 'suv_table3_2', 'model': '10dof', 'scenario': 'brake_steer_80kmh',
                'duration_s': 4.0}
WARMUP = 100


def cpu_model():
    """The CPU model name of /proc/cpuinfo and the number of CPUs."""
    name = platform.processor() or platform.machine()
    try:
        with open('/proc/cpuinfo') as fh:
            name = next(ln.split(':', 1)[1].strip() for ln in fh
                        if ln.startswith('model name'))
    except (OSError, StopIteration):
        pass
    return f'{name} x {os.cpu_count()}'


def load_avg():
    return [round(v, 2) for v in os.getloadavg()]


# -- workloads (child process) ---------------------------------------------------------------
def _plant_setup():
    import numpy as np

    from his.hydraulics.actuator import ActuatorModel
    from his.sim.plants import circuit_gauge_pressures, plant_from_params
    from his_msgs.msg import SuspensionMeasurement, VehicleState
    from his_plant_node import rig_like
    from his_plant_node.messages import (
        fill_circuit_pressures,
        fill_planar_measurement,
        state_filler,
    )
    from his_plant_node.parameters import SPECS
    from his_ros.cdr import codec
    from his_ros.convert import fill_measurement, ns_to_stamp

    p = {s.name: s.default for s in SPECS + rig_like.SPECS}
    p.update(PLANT_PARAMS)
    plant = plant_from_params(p)[0]
    act = ActuatorModel('active_his', 'auto', 0.05, flow_limited=True)
    fill = state_filler(plant)
    sc, mc = codec(VehicleState), codec(SuspensionMeasurement)
    sm, mm = sc.new(), mc.new()
    sensors = rig_like.RigLikeSensors(p)
    zero4 = np.zeros
    payloads = []

    def loop(k0, n, keep=False):
        for k in range(k0, k0 + n):
            t = plant.t
            act.set_command(t, k, True, 1e5, zero4(4))
            f = act.forces(t, plant.strut_rates())
            s = plant.step(f_act=f)
            stamp = ns_to_stamp(round(s.t * 1e9))
            fill(sm, s, 'base_link', stamp)
            b = sc.pack(sm)
            meas = sensors.apply(plant.measurement(s))
            fill_measurement(mm, s, meas, plant.model_id, 'base_link', stamp)
            fill_planar_measurement(mm, meas)
            sensors.mark_invalid(mm)
            fill_circuit_pressures(mm, circuit_gauge_pressures(plant, act))
            mc.pack(mm)
            if keep:
                payloads.append(b)
    return loop, payloads, plant


def _controller_setup(payloads):
    from his.control.command import DEFAULTS, ConfigInput, SwitchedCommand
    from his.control.gains import load_gains, shipped_gains_path
    from his.control.supervisor import CONFIGS
    from his_msgs.msg import ServoCommand, VehicleState
    from his_ros.cdr import codec
    from his_ros.convert import decode_counted, stamp_ns
    from his_ros.time_guard import StampGuard

    class Diag:                       # NodeDiagnostics' counting, without a node
        def __init__(self):
            self.counts = {}

        def count(self, key, warn=None):
            self.counts[key] = self.counts.get(key, 0) + 1

    gains = load_gains(shipped_gains_path('active_his', 'suv_table3_2'),
                       vehicle='suv_table3_2', architecture='active_his')
    rule = SwitchedCommand(gains, True, DEFAULTS.settings())
    diag = Diag()
    guard = StampGuard(diag, 'VehicleState')
    cc = codec(ServoCommand)
    cmd = cc.new()
    roll = CONFIGS.index('roll')
    state_codec = codec(VehicleState)
    first = state_codec.unpack(payloads[0])
    t0 = stamp_ns(first.header.stamp) * 1e-9 - 1e-3
    i0 = first.sample_index - 1

    def loop(j0, n):
        for j in range(j0, j0 + n):
            data = payloads[j]
            # the supervisor's configuration of sample k-1 (arrives before state k)
            rule.add_config(i0 + j, ConfigInput(t0 + j * 1e-3, roll, False, 1.0))
            msg = decode_counted(diag, data, VehicleState, fast=True)
            ns = stamp_ns(msg.header.stamp)
            if not guard.accept(ns, msg.sample_index):
                continue
            cfg, eta, ready = rule.inputs_for(msg.sample_index, True)
            u, sat, name, fault, eta = rule.command(
                ns, msg.q, msg.q_dot, msg.z_g, msg.z_g_dot, cfg, eta,
                step_ns=guard.continuous_ns(ns))
            cmd.header = msg.header
            cmd.sample_index = msg.sample_index
            cmd.pressure = 0.0 if u is None else float(u[0])
            cmd.force = [0.0] * 4
            cmd.config = int(cfg.config) if cfg is not None else 0
            cmd.enabled, cmd.saturated = u is not None, bool(sat)
            cc.pack(cmd)
    return loop, diag


def worker(samples, repeats):
    """Figures of this process's tree: us CPU per sample of each repeat."""
    import his
    import his_ros
    out = {'his': his.__file__, 'his_ros': his_ros.__file__, 'plant_us': [],
           'controller_us': []}
    payloads = None
    for _ in range(repeats):
        loop, kept, plant = _plant_setup()
        loop(0, WARMUP, keep=payloads is None)
        c0 = time.process_time()
        loop(WARMUP, samples, keep=payloads is None)
        out['plant_us'].append((time.process_time() - c0) / samples * 1e6)
        if payloads is None:
            payloads = kept
            out['fused_plant_step'] = bool(getattr(plant.sim, 'fused', False))
    for _ in range(repeats):
        loop, diag = _controller_setup(payloads)
        loop(0, WARMUP)
        c0 = time.process_time()
        loop(WARMUP, samples)
        out['controller_us'].append((time.process_time() - c0) / samples * 1e6)
        out['controller_counts'] = diag.counts
    return out


# -- parent ------------------------------------------------------------------------------------
def export_tree(rev, dest):
    """``git archive`` of the TREE_PARTS of ``rev`` into ``dest``; returns the full hash."""
    full = subprocess.run(['git', '-C', str(REPO), 'rev-parse', rev], check=True,
                          capture_output=True, text=True).stdout.strip()
    tar = Path(dest) / 'tree.tar'
    subprocess.run(['git', '-C', str(REPO), 'archive', '-o', str(tar), full, *TREE_PARTS],
                   check=True)
    with tarfile.open(tar) as tf:
        tf.extractall(dest, filter='data')
    tar.unlink()
    return full


def resolve_baseline(spec):
    if spec == 'none':
        return None
    if spec == 'merge-base':
        r = subprocess.run(['git', '-C', str(REPO), 'merge-base', 'HEAD', 'main'],
                           capture_output=True, text=True)
        return r.stdout.strip() or None
    return spec


def run_child(tree, samples, repeats, env_extra=None):
    env = dict(os.environ)
    if tree is not None:
        parts = [str(Path(tree) / p) for p in TREE_PARTS]
        env['PYTHONPATH'] = os.pathsep.join(parts + [env.get('PYTHONPATH', '')])
    env.update(env_extra or {})
    r = subprocess.run([sys.executable, __file__, '--worker', '--samples', str(samples),
                        '--repeats', str(repeats)], env=env, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f'bench child failed ({r.returncode}):\n{r.stderr[-3000:]}')
    return json.loads(r.stdout.strip().splitlines()[-1])


def summary(values):
    return {'best': min(values), 'median': statistics.median(values), 'n': len(values)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--samples', type=int, default=1000, help='timed samples per repeat')
    ap.add_argument('--repeats', type=int, default=3, help='repeats per child process')
    ap.add_argument('--rounds', type=int, default=3,
                    help='child processes per tree, alternating current and baseline')
    ap.add_argument('--baseline', default='merge-base',
                    help="git revision of the baseline tree, 'merge-base' (of HEAD and main) "
                         "or 'none'")
    ap.add_argument('--target', type=float, default=TARGET_PLANT_US,
                    help='target plant us CPU per sample')
    ap.add_argument('--json', action='store_true', help='also print one JSON line of figures')
    ap.add_argument('--worker', action='store_true', help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.worker:
        print(json.dumps(worker(a.samples, a.repeats)))
        return 0

    base = resolve_baseline(a.baseline)
    res = {'bench': 'plant_step', 'cpu_model': cpu_model(), 'load_avg_start': load_avg(),
           'python': platform.python_version(), 'samples': a.samples,
           'baseline_rev': base}
    print(f'# plant/controller computation per sample: {res["cpu_model"]}; load average '
          f'{res["load_avg_start"]}; python {res["python"]}')
    print(f'# {a.rounds} rounds x {a.repeats} repeats x {a.samples} samples (CPU time, '
          f'process_time); baseline: {base or "none"}')
    runs = {'current': [], 'baseline': []}
    with tempfile.TemporaryDirectory(prefix='bench_plant_step_') as tmp:
        if base is not None:
            res['baseline_rev'] = export_tree(base, tmp)
        for _ in range(a.rounds):
            runs['current'].append(run_child(None, a.samples, a.repeats))
            if base is not None:
                runs['baseline'].append(run_child(tmp, a.samples, a.repeats))
    res['load_avg_end'] = load_avg()
    for name, rs in runs.items():
        if not rs:
            continue
        res[name] = {'plant_us': summary([v for r in rs for v in r['plant_us']]),
                     'controller_us': summary([v for r in rs for v in r['controller_us']]),
                     'his': rs[0]['his'], 'fused_plant_step': rs[0].get('fused_plant_step'),
                     'controller_counts': rs[0].get('controller_counts')}
    print(f'{"tree":10s} {"plant best":>11s} {"median":>8s} {"ctrl best":>10s} '
          f'{"median":>8s}  (us CPU / sample)')
    for name in ('current', 'baseline'):
        if name in res:
            r = res[name]
            print(f'{name:10s} {r["plant_us"]["best"]:11.1f} {r["plant_us"]["median"]:8.1f} '
                  f'{r["controller_us"]["best"]:10.1f} {r["controller_us"]["median"]:8.1f}'
                  f'  ({r["his"]})')
    cur = res['current']['plant_us']['best']
    if 'baseline' in res:
        b = res['baseline']
        res['plant_speedup'] = b['plant_us']['best'] / cur
        res['controller_speedup'] = (b['controller_us']['best']
                                     / res['current']['controller_us']['best'])
        print(f'speed-up (best): plant x{res["plant_speedup"]:.2f}, controller '
              f'x{res["controller_speedup"]:.2f}')
    res['pass'] = cur <= a.target
    print(f'{"PASS" if res["pass"] else "FAIL"}: plant {cur:.1f} us CPU / sample (best '
          f'repeat) vs target {a.target:.0f} us; load average at the end '
          f'{res["load_avg_end"]}')
    if a.json:
        print(json.dumps(res))
    return 0


if __name__ == '__main__':
    sys.exit(main())
