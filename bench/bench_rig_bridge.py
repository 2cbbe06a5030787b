#!/usr/bin/env python3
"""Rig bridge cycle at 1 kHz with the UDP driver against the fake rig process.

Three phases, each ``--duration`` s, in the same run:

1. **baseline** — the same fixed-rate scheduler (sleep until the next 1 ms deadline) with
   no work: the machine's own timer jitter;
2. **core** — :class:`his.rig.bridge.RigBridge` with :class:`UdpDriver` (read, watchdog,
   Table 6.2 limiter, write every cycle) against ``python -m his.rig.fake_rig`` sending
   sensor frames at 1 kHz, a sine set-point stream as the command;
3. **node** (skip with ``--no-node``) — ``rig_bridge_node`` at ``rate_hz:=1000`` against
   the fake rig; its jitter and overrun figures are read from its /diagnostics, its CPU
   time from /proc over the measured window: CPU per cycle and per sample (one sensor
   frame in, one SuspensionMeasurement out);
4. **echo** (with the node phase) — the baseline of the node phase: ``bench/echo_node.py``
   (VehicleState in, the same message out; the rclpy + DDS cost of a sample and nothing
   else) fed at the same rate by this process; its CPU per message from /proc.

The CPU time per sample of the node next to the echo node's, measured in the same run,
is the bridge's own cost (read, watchdog, limiter, write, conversion) on this machine,
whatever the load; jitter and overruns depend on the load, so the load average and the
CPU model are printed with the figures.

Jitter = how late a cycle starts after its deadline (µs); an overrun = a cycle more than
one period late (deadlines skipped). Also reported: the cycle's own compute time and the
link counters. Target (PASS/FAIL): p99 jitter below one period (1000 µs) and overruns
below 1 % of the cycles. This is a benchmark, not a test; it exits 0.

Run: ``source env.sh && python bench/bench_rig_bridge.py [--duration 10] [--json]``.
"""

import argparse
import json
import os
import platform
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from benchutil import cpu_s

from his.launch.domain import claim_domain
from his.rig.auth import write_key
from his.rig.bridge import RigBridge
from his.rig.drivers.udp import UdpDriver
from his.rig.fake_rig import free_udp_ports
from his.rig.frames import MODE_ACTIVE, CommandFrame
from his.rig.limits import RigLimits
from his.rig.watchdog import Watchdog

HERE = Path(__file__).resolve().parent
RATE_HZ = 1000.0
TARGET_P99_US = 1e6 / RATE_HZ
TARGET_OVERRUN_FRACTION = 0.01


def set_rate(rate_hz):
    global RATE_HZ, TARGET_P99_US
    RATE_HZ, TARGET_P99_US = float(rate_hz), 1e6 / float(rate_hz)


def _cpu_model():
    try:
        for line in open('/proc/cpuinfo'):
            if line.startswith('model name'):
                return line.split(':', 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or 'unknown CPU'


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
    cpu0 = time.process_time()
    jit, ovr, cost = fixed_rate(duration, work)
    cpu = time.process_time() - cpu0
    st = drv.stats
    extra = {'cpu_per_cycle_us': cpu / max(len(jit), 1) * 1e6, 'frames': frames[0],
             'lost': st.lost, 'crc_errors': st.crc_errors,
             'sequence_errors': st.sequence_errors, 'state': br.state,
             'trips': {k: v for k, v in br.watchdog.trips.items() if v}}
    br.deactivate(time.monotonic_ns())
    rig.send_signal(signal.SIGINT)
    rig.wait(10)
    return summary('core', jit, ovr, cost, extra)


def _ros_env():
    env = dict(os.environ, ROS_DOMAIN_ID=str(claim_domain()),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    os.environ.update({k: env[k] for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE')})
    return env


def echo_phase(duration):
    """bench/echo_node.py fed VehicleState at RATE_HZ: CPU per relayed message."""
    import rclpy

    from his_msgs.msg import VehicleState
    from his_ros import qos
    env = _ros_env()
    echo = subprocess.Popen([sys.executable, str(HERE / 'echo_node.py'), '--ros-args', '-r',
                             '__node:=rig_bench_echo', '-p', 'qos:=sensor',
                             '-p', 'input_topic:=/bench/rig_echo_in',
                             '-p', 'output_topic:=/bench/rig_echo_out'], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rclpy.init()
    node = rclpy.create_node('rig_bench_echo_feed')
    pub = node.create_publisher(VehicleState, '/bench/rig_echo_in', qos.SENSOR)
    got = [0]
    node.create_subscription(VehicleState, '/bench/rig_echo_out',
                             lambda m: got.__setitem__(0, got[0] + 1), qos.SENSOR)
    msg = VehicleState()
    end = time.monotonic() + 20
    while time.monotonic() < end and got[0] < 20:          # discovery, then a warm-up
        pub.publish(msg)
        rclpy.spin_once(node, timeout_sec=0.01)
    n0, c0 = got[0], cpu_s(echo.pid)

    def work(now):
        pub.publish(msg)
        rclpy.spin_once(node, timeout_sec=0.0)
    jit, ovr, _ = fixed_rate(duration, work)
    for _ in range(50):
        rclpy.spin_once(node, timeout_sec=0.01)
    n1, c1 = got[0], cpu_s(echo.pid)
    node.destroy_node()
    rclpy.shutdown()
    echo.send_signal(signal.SIGINT)
    echo.wait(15)
    n = n1 - n0
    return {'phase': 'echo', 'sent': len(jit), 'relayed': n, 'feed_overruns': int(ovr),
            'cpu_s': c1 - c0, 'cpu_per_sample_us': (c1 - c0) / max(n, 1) * 1e6,
            'echo_exit': echo.returncode}


def node_phase(duration):
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    rig_port, local_port = free_udp_ports(2)
    key = _key_file()
    env = _ros_env()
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
    c0 = cpu_s(br.pid), cpu_s(rig.pid)
    end = time.monotonic() + duration
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.1)
    last = dict(diag)          # the last report: up to 1 s before c1 (/diagnostics at 1 Hz)
    c1 = cpu_s(br.pid), cpu_s(rig.pid)
    node.destroy_node()
    rclpy.shutdown()
    for p in (br, rig):
        p.send_signal(signal.SIGINT)
        p.wait(15)
    n0 = int(first.get('published', 0))
    n1 = int(last.get('published', 0))
    ovr = int(last.get('overruns', 0)) - int(first.get('overruns', 0))
    cycles = int(last.get('cycles', 0)) - int(first.get('cycles', 0))
    frac = duration / max(duration - 1.0, 1e-3)        # counters lag the CPU window <= 1 s
    cpu = c1[0] - c0[0]
    row = {'phase': 'node', 'frames_published': n1 - n0, 'overruns': ovr, 'cycles': cycles,
           'cpu_s': cpu, 'rig_cpu_s': c1[1] - c0[1],
           'cpu_per_cycle_us': cpu / max(cycles * frac, 1) * 1e6,
           'cpu_per_sample_us': cpu / max((n1 - n0) * frac, 1) * 1e6,
           'exit': (br.returncode, rig.returncode),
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
    ap.add_argument('--rate-hz', type=float, default=RATE_HZ, help='cycle rate (Hz)')
    ap.add_argument('--json', action='store_true')
    args = ap.parse_args()
    set_rate(args.rate_hz)
    load0 = os.getloadavg()
    rows = [summary('baseline', *fixed_rate(args.duration, lambda now: None))]
    rows.append(core_phase(args.duration))
    if not args.no_node:
        rows.append(node_phase(args.duration))
        rows.append(echo_phase(args.duration))
    load1 = os.getloadavg()
    print(f'rig bridge cycle at {RATE_HZ:.0f} Hz, UDP driver vs fake rig '
          f'({args.duration:.0f} s per phase)\n  CPU {_cpu_model()}, {os.cpu_count()} cores; '
          f'load average at start {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}, at end '
          f'{load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}')
    for r in rows:
        if r['phase'] == 'echo':
            print(f'  echo     CPU {r["cpu_per_sample_us"]:.0f} us per relayed message '
                  f'({r["relayed"]} of {r["sent"]} sent)')
            continue
        cost = (f'  cost p50/p99 {r["cycle_cost_p50_us"]:.0f}/{r["cycle_cost_p99_us"]:.0f} us'
                if 'cycle_cost_p50_us' in r else '')
        print(f'  {r["phase"]:8s} jitter p50 {r["jitter_p50_us"]:7.1f} us  p99 '
              f'{r["jitter_p99_us"]:8.1f} us  overruns {r["overruns"]:5d}{cost}  '
              f'{"PASS" if r["pass"] else "FAIL"}')
        if 'cpu_per_cycle_us' in r:
            per_sample = (f', {r["cpu_per_sample_us"]:.0f} us per sample'
                          if 'cpu_per_sample_us' in r else '')
            print(f'           CPU {r["cpu_per_cycle_us"]:.0f} us per cycle{per_sample}')
        for k in ('frames', 'lost', 'crc_errors', 'sequence_errors', 'state', 'trips',
                  'frames_published', 'cycles', 'safe_reason'):
            if k in r:
                print(f'           {k}: {r[k]}')
    node = next((r for r in rows if r['phase'] == 'node'), None)
    echo = next((r for r in rows if r['phase'] == 'echo'), None)
    if node and echo and echo['relayed']:
        print(f'  node / echo CPU per sample: {node["cpu_per_sample_us"]:.0f} / '
              f'{echo["cpu_per_sample_us"]:.0f} us = '
              f'{node["cpu_per_sample_us"] / echo["cpu_per_sample_us"]:.1f}x')
    if args.json:
        print(json.dumps(rows))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
