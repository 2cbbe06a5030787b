#!/usr/bin/env python3
"""Rig bridge cycle at 1 kHz with the UDP driver against the fake rig process.

Three phases, each ``--duration`` s, in the same run:

1. **baseline** — the same fixed-rate scheduler (sleep until the next 1 ms deadline) with
   no work: the machine's own timer jitter;
2. **core** — :class:`his.rig.bridge.RigBridge` with :class:`UdpDriver` (read, watchdog,
   Table 6.2 limiter, write every cycle) against ``python -m his.rig.fake_rig`` sending
   sensor frames at 1 kHz, a sine set-point stream as the command;
3. **node** (skip with ``--no-node``) — ``rig_bridge_node`` at ``rate_hz:=1000`` against
   the fake rig; its jitter and overrun figures are read from its /diagnostics.

Jitter = how late a cycle starts after its deadline (µs); an overrun = a cycle more than
one period late (deadlines skipped). Also reported: the cycle's own compute time and the
link counters. Target (PASS/FAIL): p99 jitter below one period (1000 µs) and overruns
below 1 % of the cycles. This is a benchmark, not a test; it exits 0.

Run: ``source env.sh && python bench/bench_rig_bridge.py [--duration 10] [--json]``.
"""

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from his.rig.auth import write_key
from his.rig.bridge import RigBridge
from his.rig.drivers.udp import UdpDriver
from his.rig.fake_rig import free_udp_ports
from his.rig.frames import MODE_ACTIVE, CommandFrame
from his.rig.limits import RigLimits
from his.rig.watchdog import Watchdog

RATE_HZ = 1000.0
TARGET_P99_US = 1e6 / RATE_HZ
TARGET_OVERRUN_FRACTION = 0.01


def fixed_rate(duration, work):
    """Run ``work(now_ns)`` at RATE_HZ; return (jitter_us array, overruns, work_us array)."""
    dt = int(1e9 / RATE_HZ)
    jit, cost, overruns = [], [], 0
    t_next = time.monotonic_ns() + dt
    end = t_next + int(duration * 1e9)
    while t_next < end:
        rem = t_next - time.monotonic_ns()
        if rem > 0:
            time.sleep(rem * 1e-9)
        now = time.monotonic_ns()
        late = now - t_next
        jit.append(late / 1e3)
        if late > dt:
            overruns += 1
            t_next += (late // dt) * dt
        t_next += dt
        work(now)
        cost.append((time.monotonic_ns() - now) / 1e3)
    return np.asarray(jit), overruns, np.asarray(cost)


def summary(name, jit, overruns, cost=None, extra=None):
    n = len(jit)
    row = {'phase': name, 'cycles': n, 'jitter_p50_us': float(np.percentile(jit, 50)),
           'jitter_p99_us': float(np.percentile(jit, 99)), 'jitter_max_us': float(jit.max()),
           'overruns': int(overruns)}
    if cost is not None and len(cost):
        row['cycle_cost_p50_us'] = float(np.percentile(cost, 50))
        row['cycle_cost_p99_us'] = float(np.percentile(cost, 99))
    row.update(extra or {})
    row['pass'] = bool(row['jitter_p99_us'] < TARGET_P99_US
                       and overruns < TARGET_OVERRUN_FRACTION * max(n, 1))
    return row


def _key_file():
    """A fresh rig-link key (protocol 3.0 authenticates every datagram), mode 0600."""
    path = Path(tempfile.mkdtemp(prefix='his_bench_key_')) / 'rig.key'
    write_key(path)
    return str(path)


def core_phase(duration):
    rig_port, local_port = free_udp_ports(2)
    key = _key_file()
    rig = subprocess.Popen([sys.executable, '-m', 'his.rig.fake_rig', '--listen',
                            f'127.0.0.1:{rig_port}', '--send-to', f'127.0.0.1:{local_port}',
                            '--rate-hz', str(RATE_HZ), '--duration', str(duration + 5),
                            '--key-file', key])
    drv = UdpDriver()
    drv.on_configure({'rig_port': rig_port, 'local_port': local_port, 'key_file': key})
    br = RigBridge(drv, RigLimits(), Watchdog(period_s=0.05), 1 / RATE_HZ, 2000.0)
    br.activate(time.monotonic_ns())
    cmd = CommandFrame(mode=MODE_ACTIVE)
    frames = [0]
    t0 = time.monotonic()
    while br.state == 'waiting' and time.monotonic() - t0 < 10:      # wait for the rig
        br.cycle(time.monotonic_ns())
        time.sleep(0.001)

    def work(now):
        t = (now * 1e-9) - t0
        cmd.post_position = np.full(4, 0.005 * np.sin(2 * np.pi * 2.0 * t))
        br.set_command(cmd)
        frames[0] += len(br.cycle(now).frames)
    jit, ovr, cost = fixed_rate(duration, work)
    st = drv.stats
    extra = {'frames': frames[0], 'lost': st.lost, 'crc_errors': st.crc_errors,
             'sequence_errors': st.sequence_errors, 'state': br.state,
             'trips': {k: v for k, v in br.watchdog.trips.items() if v}}
    br.deactivate(time.monotonic_ns())
    rig.send_signal(signal.SIGINT)
    rig.wait(10)
    return summary('core', jit, ovr, cost, extra)


def node_phase(duration):
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    rig_port, local_port = free_udp_ports(2)
    key = _key_file()
    env = dict(os.environ, ROS_DOMAIN_ID=str(100 + os.getpid() % 100),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    os.environ.update({k: env[k] for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE')})
    br = subprocess.Popen(['rig_bridge_node', '--ros-args', '-r', '__node:=rig_bench',
                           '-p', 'driver:=udp', '-p', f'rate_hz:={RATE_HZ}',
                           '-p', f'udp.rig_port:={rig_port}',
                           '-p', f'udp.local_port:={local_port}',
                           '-p', 'qos:=sensor', '-p', 'applied_every:=10',
                           '-p', f'udp.key_file:={key}'], env=env,
                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rig = subprocess.Popen([sys.executable, '-m', 'his.rig.fake_rig', '--listen',
                            f'127.0.0.1:{rig_port}', '--send-to', f'127.0.0.1:{local_port}',
                            '--rate-hz', str(RATE_HZ), '--key-file', key], env=env)
    rclpy.init()
    node = rclpy.create_node('rig_bench_probe')
    diag = {}

    def on_diag(arr):
        for s in arr.status:
            if s.name == '/rig_bench':
                diag.clear()
                diag.update({kv.key: kv.value for kv in s.values})
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 10)
    end = time.monotonic() + 20
    while time.monotonic() < end and diag.get('state') != 'active':
        rclpy.spin_once(node, timeout_sec=0.1)
    first = dict(diag)
    end = time.monotonic() + duration
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.1)
    last = dict(diag)
    node.destroy_node()
    rclpy.shutdown()
    for p in (br, rig):
        p.send_signal(signal.SIGINT)
        p.wait(15)
    n0 = int(first.get('published', 0))
    n1 = int(last.get('published', 0))
    ovr = int(last.get('overruns', 0)) - int(first.get('overruns', 0))
    row = {'phase': 'node', 'frames_published': n1 - n0, 'overruns': ovr,
           'jitter_p50_us': float(last.get('jitter_p50_us', 'nan')),
           'jitter_p99_us': float(last.get('jitter_p99_us', 'nan')),
           'state': last.get('state'), 'safe_reason': last.get('safe_reason'),
           'trips': {k[5:]: v for k, v in last.items() if k.startswith('trip_') and v != '0'},
           'link_lost': last.get('link_lost'),
           'note': 'jitter percentiles over the last <= 20000 cycles of the node'}
    row['pass'] = bool(row['jitter_p99_us'] < TARGET_P99_US
                       and ovr < TARGET_OVERRUN_FRACTION * duration * RATE_HZ)
    return row


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--duration', type=float, default=10.0, help='seconds per phase')
    ap.add_argument('--no-node', action='store_true', help='skip the rig_bridge_node phase')
    ap.add_argument('--json', action='store_true')
    args = ap.parse_args()
    rows = [summary('baseline', *fixed_rate(args.duration, lambda now: None))]
    rows.append(core_phase(args.duration))
    if not args.no_node:
        rows.append(node_phase(args.duration))
    print(f'rig bridge cycle at {RATE_HZ:.0f} Hz, UDP driver vs fake rig '
          f'({args.duration:.0f} s per phase; load {os.getloadavg()[0]:.1f})')
    for r in rows:
        cost = (f'  cost p50/p99 {r["cycle_cost_p50_us"]:.0f}/{r["cycle_cost_p99_us"]:.0f} us'
                if 'cycle_cost_p50_us' in r else '')
        print(f'  {r["phase"]:8s} jitter p50 {r["jitter_p50_us"]:7.1f} us  p99 '
              f'{r["jitter_p99_us"]:8.1f} us  overruns {r["overruns"]:5d}{cost}  '
              f'{"PASS" if r["pass"] else "FAIL"}')
        for k in ('frames', 'lost', 'crc_errors', 'sequence_errors', 'state', 'trips',
                  'frames_published', 'safe_reason'):
            if k in r:
                print(f'           {k}: {r[k]}')
    if args.json:
        print(json.dumps(rows))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
