#!/usr/bin/env python3
"""Closed-loop latency across hosts: the lock-step loop on one host vs split over three.

The lock-step stack (stacks/closed_loop_multihost.yaml: plant, mem, valve supervisor,
H-infinity controller, recorder) publishes sample k+1 only after every node acknowledged
sample k, so its wall time per sample is one full closed-loop round trip: plant -> MEM,
controller, recorder -> supervisor -> plant. That period is the figure, measured from the
recorder's receive times of /his/vehicle_state over the run (first to last sample, start-up
excluded), in each phase, all in the same run of this script:

1. ``single``: every node in one network namespace of the bed (loopback), the same
   Fast DDS profile (config/dds/fastdds_multihost.xml, UDPv4) as the split phases;
2. ``3host``: ``his launch --host`` on rig / control / operator, through the bed's switch
   (his.netbed.switch) with perfect links;
3. ``3host_delay5ms``, ``3host_delay50ms_jitter5ms``, ``3host_loss1``, ``3host_loss5``,
   ``3host_loss20``: the same with every link impaired (``--phases`` picks);
4. ``3host_discovery_server``: perfect links, multicast blocked, discovery through the
   Fast DDS discovery server on the control host (his.netbed.split.discovery_server).

Per phase: samples, lost samples (lock-step: must be 0), the period (mean, p50, p99 of the
per-sample intervals, ms), the slowdown against ``single``, and the CPU time of all the
processes of the phase per sample (ms; start-up included, so an upper bound). Prints the
load average and CPU model beside the figures. Needs root (network namespaces); a
benchmark, not a test.

Run: ``source env.sh && python bench/bench_multihost_latency.py [--samples 300] [--json]``
"""

import argparse
import json
import os
import platform
import resource
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from his.netbed.bed import NetBed, available
from his.netbed.split import HOSTS, REPO, SplitRun, arrivals, dds_env, start_discovery_server

STACK = REPO / 'stacks' / 'closed_loop_multihost.yaml'
PHASES = {
    'single': None,
    '3host': {},
    '3host_delay5ms': {'delay_s': 0.005},
    '3host_delay50ms_jitter5ms': {'delay_s': 0.05, 'jitter_s': 0.005},
    '3host_loss1': {'loss': 0.01},
    '3host_loss5': {'loss': 0.05},
    '3host_loss20': {'loss': 0.20},
    '3host_discovery_server': {'multicast': False, 'discovery': 'server'},
}


def cpu_model():
    for line in open('/proc/cpuinfo'):
        if line.startswith('model name'):
            return line.split(':', 1)[1].strip()
    return platform.processor()


def children_cpu_s():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def phase(bed, name, links, samples, logdir):
    bed.reset()
    links = None if links is None else dict(links)
    discovery = links.pop('discovery', 'multicast') if links is not None else 'multicast'
    if links:
        bed.set_all(**links)
    bag = logdir / name / 'bag'
    bag.parent.mkdir(parents=True)
    domain, server, peers = 100 + (os.getpid() + len(name)) % 100, None, ()
    if discovery == 'server':
        server, peers = start_discovery_server(bed, 'control',
                                               logdir / name / 'discovery_server.log')
    env = dds_env(os.environ, domain, discovery, peers)
    # the recorder stamps with the wall clock (its log times are the receive times; in
    # lock-step it acks from the message header, not its clock)
    sets = [f'plant.duration_s={(samples - 1) * 0.001}', f'recorder.bag_path={bag}',
            'plant.lockstep.ack_timeout_s=60.0', 'recorder.use_sim_time=false']
    cpu0, t0 = children_cpu_s(), time.monotonic()
    if links is None:                              # one host: the whole stack in 'rig'
        import subprocess
        argv = [sys.executable, '-m', 'his.cli', 'launch', str(STACK)]
        for s in sets:
            argv += ['--set', s]
        code = subprocess.run(bed.argv('rig', argv), env=env, cwd=REPO, timeout=1200,
                              stdout=open(logdir / name / 'launch.log', 'w'),  # noqa: SIM115
                              stderr=subprocess.STDOUT, check=False).returncode
        codes = {'rig': code}
    else:
        run = SplitRun(bed, STACK, env, sets, logdir / name)
        run.start_all()
        codes, _ = run.finish(1200)
    wall = time.monotonic() - t0
    cpu = children_cpu_s() - cpu0
    if server is not None:
        server.send_signal(2)
        server.wait(10)
    try:
        got = arrivals(bag, '/his/vehicle_state')
    except Exception as exc:  # noqa: BLE001 - a failed phase is reported, not fatal
        got = []
        print(f'{name}: no bag ({exc}); logs in {logdir / name}', flush=True)
    idx = [i for _, i in got]
    t = np.array([x for x, _ in got])
    d = np.diff(t) * 1e3
    stats = bed.stats() if links is not None else {}
    return {'phase': name, 'links': links, 'exit': codes, 'samples': len(idx),
            'lost': samples - len(set(idx)), 'in_order': idx == sorted(idx),
            'period_ms_mean': float(d.mean()) if len(d) else None,
            'period_ms_p50': float(np.percentile(d, 50)) if len(d) else None,
            'period_ms_p99': float(np.percentile(d, 99)) if len(d) else None,
            'wall_s': wall, 'cpu_ms_per_sample': 1e3 * cpu / max(len(idx), 1),
            'frames_lost_by_switch': sum(c.get('lost', 0) for c in stats.values())}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--samples', type=int, default=300)
    ap.add_argument('--phases', default=','.join(PHASES), help='comma-separated, of '
                    f'{list(PHASES)}')
    ap.add_argument('--json', action='store_true')
    args = ap.parse_args(argv)
    ok, why = available()
    if not ok:
        print(f'bench_multihost_latency: skipped: {why}')
        return 0
    names = args.phases.split(',')
    rows = []
    logdir = Path(tempfile.mkdtemp(prefix='his_bench_multihost_'))
    with NetBed(HOSTS, prefix='hb') as bed:
        for name in names:
            rows.append(phase(bed, name, PHASES[name], args.samples, logdir))
            r = rows[-1]
            base = next((x for x in rows if x['phase'] == 'single'), None)
            if base and base['period_ms_mean'] and r['period_ms_mean']:
                r['slowdown'] = r['period_ms_mean'] / base['period_ms_mean']
            if args.json or r['period_ms_mean'] is None:
                print(json.dumps(r), flush=True)
                continue
            print(f'{r["phase"]:28s} samples {r["samples"]:5d} lost {r["lost"]:3d}  period '
                  f'mean {r["period_ms_mean"]:7.2f} p50 {r["period_ms_p50"]:7.2f} p99 '
                  f'{r["period_ms_p99"]:8.2f} ms  x{r.get("slowdown", 1.0):5.2f}  CPU '
                  f'{r["cpu_ms_per_sample"]:6.1f} ms/sample  exit {r["exit"]}  load '
                  f'{os.getloadavg()[0]:.1f}', flush=True)
    print(f'load average {os.getloadavg()}; CPU {cpu_model()} x {os.cpu_count()}; '
          f'switch SCHED_FIFO {bed.switch_priority}; logs {logdir}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
