"""``his simulate SCENARIO``: run a scenario offline (10-DOF car + MEM), optionally to a bag."""

import json

import numpy as np

#: What the vehicle extremes of the text output mean (the JSON keys carry the units).
VEHICLE_NOTES = {
    'min_rcf': 'rollover critical factor RCF = 1 - |LTR|, LTR the lateral load transfer '
               'ratio (left minus right tyre load over the static total): 1 level, 0 all '
               'load on one side, < 0 the inner wheels lift',
    'lift_off_samples': 'samples with at least one wheel off the ground',
}


def summary(run):
    """Peak energies, dominant-mode sequence and vehicle extremes of a run (plain dict)."""
    from his.analyze.run_summary import dominant_sequence
    from his.mem import MODE_NAMES
    mem, t = run.mem, run.t
    seq = dominant_sequence(t, mem.dominant, mem.total)
    out = {
        'scenario': run.scenario.name, 'description': run.scenario.description,
        'source': run.scenario.source, 'model': run.model, 'dt_s': run.dt,
        'samples': int(len(t)), 'duration_s': float(t[-1]),
        'peak_energy_J': {m: float(mem.energy[:, i].max()) for i, m in enumerate(MODE_NAMES)},
        'peak_time_s': {m: float(t[np.argmax(mem.energy[:, i])])
                        for i, m in enumerate(MODE_NAMES)},
        'peak_total_energy_J': float(mem.total.max()),
        'dominant_sequence': [{'mode': MODE_NAMES[m], 'start_s': a, 'end_s': b}
                              for m, a, b in seq],
    }
    if run.model == '10dof':
        out['vehicle'] = {
            'final_speed_mps': float(run.vx[-1]),
            'max_abs_lateral_accel_mps2': float(np.abs(run.ay).max()),
            'max_abs_yaw_rate_rad_s': float(np.abs(run.yaw_rate).max()),
            'max_abs_roll_rad': float(np.abs(run.q7[:, 2]).max()),
            'max_abs_pitch_rad': float(np.abs(run.q7[:, 1]).max()),
            'min_rcf': float(run.rcf.min()),
            'lift_off_samples': int(np.any(run.lift_off, axis=1).sum()),
        }
    return out


def _simulate(args):
    from his.scenarios import list_scenarios, run_scenario
    if args.list:
        for name in list_scenarios():
            print(name)
        return 0
    if args.scenario is None:
        from his.errors import ParameterError
        raise ParameterError('give a SCENARIO (his simulate --list shows them)')
    run = run_scenario(args.scenario, dt=args.dt, model=args.model, duration=args.duration,
                       vehicle=args.vehicle)
    out = summary(run)
    if args.out:
        from his.scenarios.export import write_run_bag
        out['bag'] = str(args.out)
        out['bag_messages'] = write_run_bag(run, args.out, overwrite=args.overwrite)
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(f'{out["scenario"]}: {out["description"]} ({out["source"]})')
    print(f'  {out["model"]}, dt {out["dt_s"]} s, {out["samples"]} samples, '
          f'{out["duration_s"]:.3f} s')
    print('  peak energy per mode (J):')
    for name, e in out['peak_energy_J'].items():
        print(f'    {name:<13} {e:10.1f}  at t = {out["peak_time_s"][name]:.3f} s')
    print('  dominant-mode sequence: '
          + ' -> '.join(d['mode'] for d in out['dominant_sequence']))
    for key, val in out.get('vehicle', {}).items():
        note = f'  ({VEHICLE_NOTES[key]})' if key in VEHICLE_NOTES else ''
        print(f'  {key}: {val:.4g}{note}')
    if args.out:
        print(f'  wrote {out["bag_messages"]} messages to {args.out}')
    return 0


def register(subparsers):
    """Add the ``simulate`` command."""
    parser = subparsers.add_parser(
        'simulate', help='run a scenario offline (10-DOF car + MEM), optionally to a bag',
        description='Simulate a scenario of his/data/scenarios (or a YAML path) offline with '
                    'the 10-DOF car (or the linear 7-DOF model) and the MEM; print peak '
                    'energies and the dominant-mode sequence, and optionally write a bag '
                    'shaped like a stack recording.')
    parser.add_argument('scenario', nargs='?', help='scenario name or YAML path')
    parser.add_argument('--list', action='store_true', help='list the scenarios and exit')
    parser.add_argument('--out', metavar='BAG', help='write the run to this bag directory')
    parser.add_argument('--overwrite', action='store_true', help='replace an existing bag')
    parser.add_argument('--model', choices=('10dof', '7dof'), default='10dof')
    parser.add_argument('--dt', type=float, default=None, help='step (s); default the '
                        "scenario's (1 ms)")
    parser.add_argument('--duration', type=float, default=None, help='simulated time (s)')
    parser.add_argument('--vehicle', default=None, help='vehicle parameter set or YAML path')
    parser.add_argument('--json', action='store_true')
    parser.set_defaults(func=_simulate)
