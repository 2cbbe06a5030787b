#!/usr/bin/env python3
"""What-if of docs/robustness.md: the valves go passive while the strut motion asks the
servo valve for more than a fraction of its rated flow (an experiment, not shipped).

The offline closed loop of ``his sweep`` (``his.sweep.case.simulate_case``) is run with the
valve supervisor's output passed through a gate: when the configuration it commands has a
pattern flow ``|a pattern . s_dot|`` (the strut rates of the previous sample, what the
plant's actuator was last given) above ``--fraction`` x the rated flow, the configuration
handed to the controller and the valves is ``passive`` until the demand has stayed below
the limit for ``--hold`` s. The valves still take their switching time, so the servo is not
isolated at once. The supervisor itself (src/his/control/supervisor.py) is unchanged: this
only measures whether such a gate would remove the harm.

Run: ``source env.sh && python studies/flow_gate_experiment.py SCENARIO [--duration 2]``;
prints the metrics of passive, active_his and the gated active_his.
"""

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('scenario')
    ap.add_argument('--duration', type=float, default=2.0)
    ap.add_argument('--fraction', type=float, default=0.8)
    ap.add_argument('--hold', type=float, default=0.1, help='s below the limit to re-engage')
    args = ap.parse_args()
    import his.hydraulics.actuator as actuator
    import his.sim.closed_loop as cl
    from his.hydraulics.pressure_unit import PressureLimits
    from his.hydraulics.valves import sign_pattern
    from his.sweep.case import base_configs, case_metrics, simulate_case
    qmax = args.fraction * PressureLimits().flow_max
    last = {'s_dot': np.zeros(4), 'below_since': None, 'gated': 0}
    orig_forces = actuator.ActuatorModel.forces

    def forces(self, t, s_dot=None):
        if s_dot is not None:
            last['s_dot'] = np.asarray(s_dot, float)
        return orig_forces(self, t, s_dot)

    class GatedSupervisor(cl.ValveSupervisor):
        def update(self, t):
            out = super().update(t)
            if out.config not in ('bounce', 'pitch', 'roll', 'articulation'):
                last['below_since'] = None
                return out
            demand = abs(float(actuator.DEFAULT_AREA_M2 * sign_pattern(out.config)
                               @ last['s_dot']))
            if demand > qmax:
                last['below_since'] = None
            elif last['below_since'] is None:
                last['below_since'] = t
            if last['below_since'] is None or t - last['below_since'] < args.hold:
                last['gated'] += 1
                return dataclasses.replace(out, config='passive', pressure_scale=0.0)
            return out

    cfgs = base_configs(REPO)
    rows = {}
    for label, arch, gate in (('passive', 'passive', False), ('active_his', 'active_his', False),
                              ('active_his + flow gate', 'active_his', True)):
        actuator.ActuatorModel.forces = forces if gate else orig_forces
        cl.ValveSupervisor = GatedSupervisor if gate else GatedSupervisor.__mro__[1]
        last.update(gated=0, below_since=None)
        case = {'architecture': arch, 'scenario': args.scenario, 'seed': 0,
                'duration_s': args.duration, 'vehicle': 'suv_table3_2', 'perturbation': {},
                'dt_s': 0.001}
        run, vp = simulate_case(case, cfgs.get(arch, cfgs['active_his']))
        m = case_metrics(run, vp, 0.001)
        rows[label] = {k: m[k] for k in ('roll_peak', 'pitch_peak', 'heave_acc_peak',
                                         'tyre_load_peak', 'control_energy',
                                         'flow_demand_peak', 'time_flow_saturated',
                                         'servo_pressure_peak')}
        rows[label]['gated_samples'] = last['gated'] if gate else 0
    base = rows['passive']
    for label, r in rows.items():
        ch = {k: 100 * (r[k] / base[k] - 1) if base[k] else float('nan')
              for k in ('roll_peak', 'pitch_peak', 'heave_acc_peak', 'tyre_load_peak')}
        print(f'{label:<24}', '  '.join(f'{k} {v:+.1f} %' for k, v in ch.items()),
              f"  energy {r['control_energy']:.0f} J  dp_peak {r['servo_pressure_peak'] / 1e5:.1f}"
              f" bar  saturated {r['time_flow_saturated']:.3f} s  gated {r['gated_samples']}")
    json.dump(rows, sys.stderr, default=float)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
