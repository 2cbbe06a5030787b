"""``his estimate DATA``: the state estimator (issue 15) on a data-logger CSV or a bag, and
the MEM on its estimates.

Prints (or with ``--json`` emits, with per-sample ``q``, ``q_dot`` and the seven mode
``ratio`` values named by ``modes``) a report: channels used, resets, dropped samples and
innovation RMS per channel, mean NIS per degree of freedom, share of samples each mode
dominates. The CSV format is docs/estimation.md's.
"""

import json
from pathlib import Path


def _text(rep):
    lines = [f'vehicle:  {rep["vehicle"]}',
             f'samples:  {rep["samples"]} over {rep["duration_s"]:.3f} s',
             f'channels: {", ".join(rep["channels"])}',
             f'unused:   {", ".join(rep["unused_channels"]) or "none"}',
             f'resets:   {rep["resets"]}',
             f'mean NIS per degree of freedom: {rep["mean_nis_per_dof"]:.3g} (1 = consistent)',
             'channel               dropped   innovation RMS']
    for ch in rep['channels']:
        lines.append(f'  {ch:<20} {rep["dropped"][ch]:7d}   {rep["innovation_rms"][ch]:.4g}')
    lines.append('share of samples dominated (MEM on the estimated state):')
    for name, share in rep['dominant_fraction'].items():
        lines.append(f'  {name:<13} {100 * share:5.1f} %')
    lines.append(f'  {"(none)":<13} {100 * rep["no_dominant_fraction"]:5.1f} %')
    return '\n'.join(lines)


def _estimate(args):
    from his.estimate.records import estimation_report, read_bag_channels, read_csv_channels
    from his.params import load_vehicle
    from his.params.vehicle import DEFAULT_VEHICLE
    path = Path(args.data)
    if path.suffix.lower() == '.csv':
        t, channels = read_csv_channels(path)
    else:
        t, channels, _ = read_bag_channels(path, args.measurement_topic)
    vehicle = load_vehicle(args.params or DEFAULT_VEHICLE)
    rep, _, _ = estimation_report(t, channels, vehicle, per_sample=args.json)
    if args.json:
        rep['samples'] = rep.pop('samples_out')
        print(json.dumps(rep))
    else:
        print(_text(rep))
    return 0


def register(subparsers):
    """Add the ``estimate`` command to the ``his`` parser."""
    parser = subparsers.add_parser(
        'estimate', help='run the state estimator on a measurement CSV or a bag, and the MEM '
        'on its estimates')
    parser.add_argument('data', help='measurement CSV (docs/estimation.md) or bag')
    parser.add_argument('--params', help='vehicle parameter set (default: suv_table3_2)')
    parser.add_argument('--json', action='store_true',
                        help='print JSON with per-sample q, q_dot, ratio and the mode names')
    parser.add_argument('--measurement-topic', default='/his/suspension_measurement',
                        help='SuspensionMeasurement topic of a bag')
    parser.set_defaults(func=_estimate)
