"""``his modes``: natural frequencies, damping ratios and shapes of the motion-modes."""

import json

from his.params.vehicle import DEFAULT_VEHICLE


def _modes(args):
    from his.mem.modal import modal_analysis
    from his.models import build_model
    from his.params import load_vehicle
    vehicle = load_vehicle(args.params)
    table = modal_analysis(build_model(vehicle)).table()
    if args.json:
        print(json.dumps({'vehicle': vehicle.name, 'source': vehicle.source,
                          'modes': table}, indent=2))
        return 0
    print(f'{vehicle.name} ({vehicle.source})')
    print(f'{"#":>2} {"mode":<13} {"f_n (Hz)":>9} {"zeta":>6}  shape (largest entry = 1)')
    for row in table:
        shape = ' '.join(f'{dof}={re:+.2f}{im:+.2f}j'
                         for dof, (re, im) in row['mode_shape'].items())
        print(f'{row["index"]:>2} {row["name"]:<13} {row["frequency_hz"]:>9.2f} '
              f'{row["damping_ratio"]:>6.2f}  {shape}')
    return 0


def register(subparsers):
    """Add the ``modes`` command."""
    parser = subparsers.add_parser(
        'modes', help='modal parameters of a vehicle (thesis Table 3.3)',
        description='Eigen-analysis of the linear model of a vehicle parameter set: for each '
                    'motion-mode (labelled from its shape) the undamped natural frequency '
                    '(Hz), damping ratio and mode shape. ISO 8855 signs: pitch positive nose '
                    'down, so theta entries have the opposite sign to the thesis.')
    parser.add_argument('--params', default=DEFAULT_VEHICLE,
                        help='vehicle parameter set: shipped name or YAML file '
                             '(default: suv_table3_2, thesis Table 3.2)')
    parser.add_argument('--json', action='store_true', help='print JSON')
    parser.set_defaults(func=_modes)
