"""``his demo-report BAG``: per-mode peak energy, dominant-mode sequence, vehicle extremes.

Printing only; the summary is :func:`his.analyze.run_summary.run_summary`.
"""

import json

import numpy as np

from his.analyze.run_summary import run_summary
from his.mem import MODE_NAMES


def _report(args):
    out, (t0, t1) = run_summary(args.bag, args.topic, args.min_run_s, args.min_energy_j)
    vehicle = out.get('vehicle')
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(f'{args.bag}: {out["samples"]} ModeEnergy samples, {t0:.3f}-{t1:.3f} s'
          + ('  (TRUNCATED recording)' if out['truncated'] else ''))
    print('Peak energy per mode (J):')
    for name in MODE_NAMES:
        print(f'  {name:<13} {out["peak_energy_J"][name]:10.1f}  at t = '
              f'{out["peak_time_s"][name]:.3f} s')
    print(f'  {"total":<13} {out["peak_total_energy_J"]:10.1f}')
    print(f'Dominant-mode sequence (runs >= {args.min_run_s} s, E >= {args.min_energy_j} J):')
    print('  ' + ' -> '.join(d['mode'] for d in out['dominant_sequence']))
    for d in out['dominant_sequence']:
        print(f'    {d["mode"]:<13} {d["start_s"]:.3f}-{d["end_s"]:.3f} s')
    if vehicle is not None:
        print('Vehicle (10-DOF planar states):')
        print(f'  speed {vehicle["initial_speed_mps"]:.2f} -> {vehicle["final_speed_mps"]:.2f} '
              f'm/s, max |a_y| {vehicle["max_abs_lateral_accel_mps2"]:.2f} m/s^2, max |roll| '
              f'{np.degrees(vehicle["max_abs_roll_rad"]):.2f} deg, max |pitch| '
              f'{np.degrees(vehicle["max_abs_pitch_rad"]):.2f} deg')
        print(f'  least tyre load {vehicle["min_tyre_normal_load_N"]:.0f} N, '
              f'{vehicle["lift_off_samples"]} samples with a wheel lifted')
    return 0


def register(subparsers):
    """Add the ``demo-report`` command."""
    parser = subparsers.add_parser(
        'demo-report', help='peak mode energies and dominant-mode sequence read from a bag',
        description="Read the ModeEnergy messages of a recorded run and print each mode's "
                    'peak energy and the sequence of dominating modes.')
    parser.add_argument('bag', help='bag directory')
    parser.add_argument('--topic', default='/his/mode_energy')
    parser.add_argument('--min-run-s', type=float, default=0.02,
                        help='ignore dominance runs shorter than this (s)')
    parser.add_argument('--min-energy-j', type=float, default=1.0,
                        help='ignore samples whose total energy is below this (J)')
    parser.add_argument('--json', action='store_true')
    parser.set_defaults(func=_report)
