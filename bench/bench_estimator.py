"""Benchmark of the state estimator (issue 15): the MEM on estimated vs true state.

The plant is the 10-DOF car with Magic Formula tyres (``his.scenarios.run.run_scenario``);
its true body-wheel trajectory gives the true channels (deflections, hub and CG vertical
accelerations from the rates' central differences, gyro rates, the planar accelerations)
and the default sensor models (``his.sensors.SensorSet``, seeded) make the measurements.
``his.estimate`` (the same KalmanEstimator the node runs) estimates the state, and the MEM
of the vehicle's 7-DOF model runs on the estimated and on the true state.

Reported per run (``his.estimate.records.compare_mem``, samples with true total energy
above the floor ``--floor`` J): dominant-mode agreement, RMS error of the seven ratios,
per-mode relative energy error; with ``--param-errors`` the same with the estimator's
vehicle off by +-10 % in sprung mass (and inertias), spring and damper rates; on the SUV
the NN (``his.nn.classifier.ModeRatioClassifier``, shipped model, deflections only)
against the MEM's body shares; and the estimator's step time (p50/p99, wall) and CPU time
per step, beside a baseline step (copy of the measurement vector) timed in the same run.

Usage::

    python bench/bench_estimator.py [--quick] [--param-errors] [--json OUT]
"""

import argparse
import json
import os
import platform
import time

import numpy as np

from his.estimate import (
    MEASURED_CHANNELS,
    EstimatorConfig,
    EstimatorModel,
    FilterOptions,
    KalmanEstimator,
)
from his.estimate.offline import estimate_channels, mem_of_series, true_channels
from his.estimate.records import ENERGY_FLOOR_J, compare_mem
from his.mem.modes import MODE_NAMES
from his.params import load_vehicle
from his.scenarios.run import run_scenario
from his.sensors import SensorSet

SCENARIOS = ('brake_steer_iso_c_80kmh', 'brake_steer_80kmh', 'bump_30kmh', 'fishhook_75kmh',
             'slalom_30kmh', 'pothole_shallow_100kmh', 'highway_exit_120kmh',
             'iso8608_A_80kmh', 'iso8608_B_80kmh', 'iso8608_C_80kmh')
QUICK = ('brake_steer_iso_c_80kmh', 'bump_30kmh', 'fishhook_75kmh')
BODY = ('body_bounce', 'body_pitch', 'body_roll')


def vehicles():
    suv = load_vehicle('suv_table3_2')
    loaded = suv.with_values(m_s=suv['m_s'] * 1.25, I_xx=suv['I_xx'] * 1.25,
                             I_yy=suv['I_yy'] * 1.25)
    # the shipped Ford Territory set (Table 7.1) is a roll-plane half car: the other two
    # full-car sets are the SUV loaded (+25 % sprung mass and inertias) and the SUV on
    # stiffer springs and dampers (+40 %), a sports set-up
    stiff = suv.with_values(k_s=np.asarray(suv['k_s'], float) * 1.4,
                            c_s=np.asarray(suv['c_s'], float) * 1.4)
    return {'suv_table3_2': suv, 'suv_table3_2_loaded_+25%': loaded,
            'suv_table3_2_stiff_+40%': stiff}


def perturbed(v, key, factor):
    if key == 'mass':
        return v.with_values(m_s=v['m_s'] * factor, I_xx=v['I_xx'] * factor,
                             I_yy=v['I_yy'] * factor)
    return v.with_values(**{key: np.asarray(v[key], float) * factor})


def measure(run, seed):
    qdd = np.gradient(run.q7_dot, run.t, axis=0)
    sig = true_channels(run.mem_model, run.q7, run.q7_dot, qdd, ax=run.ax, ay=run.ay)
    return SensorSet(seed=seed).measure(sig, 1.0 / run.dt)


def nn_versus_mem(run, meas, vehicle, floor):
    from his.nn.classifier import ModeRatioClassifier
    clf = ModeRatioClassifier(None, vehicle=vehicle)
    s = np.column_stack([meas[f'deflection_{i}'] for i in range(1, 5)])
    body, _ = clf.estimate(s, run.dt)
    e = run.mem.energy[:, [MODE_NAMES.index(m) for m in BODY]]
    tot = e.sum(axis=1)
    keep = tot > floor
    return float(np.mean(np.argmax(body[keep], 1) == np.argmax(e[keep], 1)))


def body_dominant_agreement(est, ref, floor):
    cols = [MODE_NAMES.index(m) for m in BODY]
    keep = ref.energy[:, cols].sum(axis=1) > floor
    return float(np.mean(np.argmax(est.energy[keep][:, cols], 1)
                         == np.argmax(ref.energy[keep][:, cols], 1)))


def one(run, meas, vehicle_est, floor):
    ser = estimate_channels(run.t, meas, vehicle_est, EstimatorConfig(dt_s=run.dt))
    _, res = mem_of_series(ser, run.scenario_vehicle)
    out = compare_mem(res, run.mem, floor)
    out['body_dominant_agreement'] = body_dominant_agreement(res, run.mem, floor)
    out['resets'] = ser.resets
    return out


def timing(vehicle, n=5000):
    """Estimator step wall p50/p99 and CPU per step, and the baseline copy step."""
    m = EstimatorModel(vehicle, MEASURED_CHANNELS[:11])
    kf = KalmanEstimator(m, FilterOptions())
    rng = np.random.default_rng(0)
    ys = rng.standard_normal((n, len(m.channels))) * np.sqrt(m.R_diag)
    res = {}
    for label, drop in (('steady', 0.0), ('time_varying_10pct_dropout', 0.1)):
        yy = ys.copy()
        yy[rng.random(yy.shape) < drop] = np.nan
        wall = np.empty(n)
        c0 = time.process_time()
        for k in range(n):
            t0 = time.perf_counter()
            kf.step((k + 1 + res.get('_k', 0)) * 1e-3, yy[k])
            wall[k] = time.perf_counter() - t0
        cpu = (time.process_time() - c0) / n
        res['_k'] = res.get('_k', 0) + n
        res[label] = {'p50_us': float(np.percentile(wall, 50) * 1e6),
                      'p99_us': float(np.percentile(wall, 99) * 1e6),
                      'cpu_per_step_us': float(cpu * 1e6)}
    wall = np.empty(n)
    c0 = time.process_time()
    for k in range(n):
        t0 = time.perf_counter()
        np.array(ys[k], dtype=float)
        wall[k] = time.perf_counter() - t0
    res['baseline_copy'] = {'p50_us': float(np.percentile(wall, 50) * 1e6),
                            'p99_us': float(np.percentile(wall, 99) * 1e6),
                            'cpu_per_step_us': float((time.process_time() - c0) / n * 1e6)}
    res.pop('_k')
    return res


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--quick', action='store_true', help=f'scenarios {QUICK} only')
    ap.add_argument('--param-errors', action='store_true', help='+-10 %% parameter table')
    ap.add_argument('--floor', type=float, default=ENERGY_FLOOR_J, help='energy floor (J)')
    ap.add_argument('--seed', type=int, default=1)
    ap.add_argument('--json', help='write the results here (after every run)')
    ap.add_argument('--scenarios', nargs='+', help='scenario names (default: all of SCENARIOS)')
    ap.add_argument('--vehicles', nargs='+', help='vehicle names of vehicles() (default: all)')
    ap.add_argument('--no-timing', action='store_true', help='skip the step timing')
    ap.add_argument('--param-scenarios', nargs='+', default=list(QUICK),
                    help='scenarios of the parameter-error table (default: QUICK)')
    args = ap.parse_args()
    scen = args.scenarios or (QUICK if args.quick else SCENARIOS)
    out = {'load_average': os.getloadavg(), 'cpu': platform.processor() or platform.machine(),
           'floor_J': args.floor, 'runs': [], 'param_errors': [], 'nn': []}
    try:
        with open('/proc/cpuinfo') as fh:
            out['cpu'] = next(ln.split(':', 1)[1].strip() for ln in fh if 'model name' in ln)
    except (OSError, StopIteration):
        pass
    if not args.no_timing:
        out['timing'] = timing(load_vehicle('suv_table3_2'))
        print('timing', json.dumps(out['timing']), flush=True)
    for vname, veh in vehicles().items():
        if args.vehicles and vname not in args.vehicles:
            continue
        for sc in scen:
            run = run_scenario(sc, vehicle=veh)
            run.scenario_vehicle = veh
            meas = measure(run, args.seed)
            r = one(run, meas, veh, args.floor)
            r.update(vehicle=vname, scenario=sc)
            out['runs'].append(r)
            print(f'{vname:26s} {sc:26s} n={r["compared"]:5d} '
                  f'agree={r.get("dominant_agreement", float("nan")):.4f} '
                  f'body_agree={r["body_dominant_agreement"]:.4f} '
                  f'ratio_rms={r.get("ratio_rms_error", float("nan")):.4f} resets={r["resets"]}',
                  flush=True)
            if vname == 'suv_table3_2':
                a = nn_versus_mem(run, meas, veh, args.floor)
                out['nn'].append({'scenario': sc, 'nn_body_dominant_agreement': a,
                                  'est_body_dominant_agreement': r['body_dominant_agreement']})
                print(f'  NN body-dominant agreement {a:.4f} vs estimator '
                      f'{r["body_dominant_agreement"]:.4f}', flush=True)
                if args.param_errors and sc in args.param_scenarios:
                    for key in ('mass', 'k_s', 'c_s'):
                        for f in (0.9, 1.1):
                            p = one(run, meas, perturbed(veh, key, f), args.floor)
                            p.update(scenario=sc, parameter=key, factor=f)
                            out['param_errors'].append(p)
                            print(f'  {key} x{f}: agree={p.get("dominant_agreement", 0):.4f} '
                                  f'ratio_rms={p.get("ratio_rms_error", 0):.4f}', flush=True)
            if args.json:
                with open(args.json, 'w') as fh:
                    json.dump(out, fh, indent=1)
    out['load_average_end'] = os.getloadavg()
    if args.json:
        with open(args.json, 'w') as fh:
            json.dump(out, fh, indent=1)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
