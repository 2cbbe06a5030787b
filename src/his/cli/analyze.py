"""``his analyze BAG``: the MEM recomputed offline from a bag, the NN on its measurements.

Prints (or with ``--json`` emits) a report: samples, dropped states, the vehicle used
and where its name came from, peak energy per mode, the share of samples each mode
dominates and, when the bag holds ModeEnergy, the largest difference between the
recomputed and the recorded values. Figures go to ``--out`` (default: a directory
``<bag>_analysis`` beside the bag).
"""

import json
from pathlib import Path


def _default_out(bag):
    bag = Path(bag).resolve()
    return bag.parent / f'{bag.stem if bag.is_file() else bag.name}_analysis'


def _text(report):
    mem = report['mem']
    lines = [f'bag:      {mem["bag"]}' + ('  (TRUNCATED: ' + mem['truncation_reason'] + ')'
                                          if mem['truncated'] else ''),
             f'vehicle:  {mem["vehicle"]} (from {mem["vehicle_source"]}), alpha '
             f'{mem["alpha_J"]:g} J, beta {mem["beta_J"]:g} J, method {mem["method"]}',
             f'samples:  {mem["samples"]} over {mem["duration_s"]:.3f} s, '
             f'{mem["sample_gaps"]} gaps, dropped {mem["dropped_states"] or "none"}',
             f'peak total energy: {mem["peak_total_energy_J"]:.6g} J',
             'peak energy per mode (J) / share of samples dominated:']
    for name, value in mem['peak_energy_J'].items():
        share = mem['dominant_fraction'].get(name, 0.0)
        lines.append(f'  {name:<13} {value:12.6g}   {100 * share:5.1f} %')
    rec = mem['recorded_mode_energy']
    if rec is None:
        lines.append('recorded ModeEnergy: none in the bag (nothing to compare)')
    else:
        lines.append(f'recorded ModeEnergy: {rec["matched"]} samples matched, '
                     f'{rec["unmatched_recorded"]} without a state')
        for name, value in rec.get('max_abs_diff', {}).items():
            lines.append(f'  max |recomputed - recorded| {name:<12} {value:.3g}')
        if 'dominant_mismatches' in rec:
            lines.append(f'  dominant-mode mismatches {rec["dominant_mismatches"]}, '
                         f'energy-class mismatches {rec["energy_class_mismatches"]}')
    nn = report['nn']
    if nn.get('available'):
        lines.append(f'NN on {nn["topic"]}: {nn["samples"]} samples, mean body ratios '
                     + ', '.join(f'{k} {v:.3f}' for k, v in nn['mean_ratio'].items()))
        vs = nn.get('versus_mem')
        if vs and vs.get('compared'):
            lines.append(f'  vs MEM body shares ({vs["compared"]} samples with body energy '
                         f'>= {vs["min_body_energy_J"]:g} J): mean |diff| '
                         + ', '.join(f'{k} {v:.3f}' for k, v in vs['mean_abs_diff'].items())
                         + f'; same dominant body mode {100 * vs["dominant_agreement"]:.1f} %')
    else:
        lines.append(f'NN: not run: {nn["reason"]}')
    est = report.get('estimate')
    if est is not None:
        lines.append(f'estimator on {est["samples"]} measurements: resets {est["resets"]}, '
                     f'mean NIS per dof {est["mean_nis_per_dof"]:.3g}; dominated '
                     + ', '.join(f'{k} {100 * v:.1f} %'
                                 for k, v in est['dominant_fraction'].items() if v))
        vs = est.get('versus_recorded_state')
        if vs and vs.get('compared'):
            lines.append(f'  vs MEM on the recorded state ({vs["compared"]} samples above '
                         f'{vs["energy_floor_J"]:g} J): same dominant mode '
                         f'{100 * vs["dominant_agreement"]:.1f} %, ratio RMS error '
                         f'{vs["ratio_rms_error"]:.4f}')
    for path in report['figures']:
        lines.append(f'figure:   {path}')
    return '\n'.join(lines)


def _analyze(args):
    from his.analyze.analysis_figures import write_figures
    from his.analyze.bag_mem import analyze_mem
    from his.analyze.bag_nn import analyze_nn
    from his.params import load_vehicle
    mem_report, mem_data = analyze_mem(
        args.bag, vehicle=args.vehicle, alpha=args.alpha, beta=args.beta,
        state_topic=args.state_topic, energy_topic=args.energy_topic, method=args.method)
    nn_report, nn_data = analyze_nn(args.bag, load_vehicle(mem_report['vehicle']),
                                    args.measurement_topic, mem_data, args.nn_model)
    figures = []
    if not args.no_plots:
        figures = write_figures(args.out or _default_out(args.bag), mem_data, nn_data)
    report = {'mem': mem_report, 'nn': nn_report, 'figures': figures}
    if args.estimate:
        from his.estimate.records import estimate_bag
        report['estimate'] = estimate_bag(args.bag, load_vehicle(mem_report['vehicle']),
                                          args.measurement_topic, mem_data)
    print(json.dumps(report, indent=2) if args.json else _text(report))
    return 0


def register(subparsers):
    """Add the ``analyze`` command to the ``his`` parser."""
    parser = subparsers.add_parser(
        'analyze', help='recompute the MEM offline from a bag (and run the NN) with plots')
    parser.add_argument('bag', help='bag directory or .mcap file')
    parser.add_argument('--out', help='directory for the figures (default: <bag>_analysis)')
    parser.add_argument('--json', action='store_true', help='print the report as JSON')
    parser.add_argument('--vehicle', help='vehicle parameter set (default: as the run '
                        'reported on /diagnostics, else the model_id, else suv_table3_2)')
    parser.add_argument('--alpha', type=float, help='alpha threshold (J; default: recorded)')
    parser.add_argument('--beta', type=float, help='beta threshold (J; default: recorded)')
    parser.add_argument('--nn-model', help='NN model file (default: the shipped one)')
    parser.add_argument('--state-topic', default='/his/vehicle_state')
    parser.add_argument('--energy-topic', default='/his/mode_energy')
    parser.add_argument('--measurement-topic', default='/his/suspension_measurement')
    parser.add_argument('--method', choices=('node', 'batch'), default='node',
                        help='node: one sample at a time as mem_node computes (diff 0 on a '
                        'stack recording; default); batch: vectorized as his simulate '
                        'computes (diff 0 on a his simulate bag). The two differ by '
                        'rounding only (~2e-12 J)')
    parser.add_argument('--no-plots', action='store_true', help='write no figures')
    parser.add_argument('--estimate', action='store_true',
                        help='also run the state estimator on the measurements and the MEM '
                        'on its estimates, compared with the MEM on the recorded state')
    parser.set_defaults(func=_analyze)
