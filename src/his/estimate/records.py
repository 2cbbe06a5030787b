"""Recorded measurements for the estimator: a data-logger CSV or a bag's
SuspensionMeasurement, as channels of the CSV format (:mod:`his.sensors.csvfmt`), and the
report of an offline estimation run.
"""

import numpy as np

from his.bag import BagReader
from his.errors import BagError, ParameterError
from his.estimate.offline import check_static_level, estimate_channels, mem_of_series
from his.mem.energy import MemResult
from his.mem.modes import MODE_NAMES, NO_DOMINANT_MODE
from his.sensors.csvfmt import read_measurement_csv

MEASUREMENT_TOPIC = '/his/suspension_measurement'
#: SuspensionMeasurement field -> (CSV channel names, validity field)
_FIELDS = {
    'deflection': ([f'deflection_{i}' for i in range(1, 5)], 'deflection_valid'),
    'hub_accel': ([f'hub_accel_{i}' for i in range(1, 5)], 'hub_accel_valid'),
    'accel_vertical': (['accel_vertical'], 'accel_vertical_valid'),
    'accel_lateral': (['accel_lateral'], 'accel_lateral_valid'),
    'accel_longitudinal': (['accel_longitudinal'], 'accel_longitudinal_valid'),
    'roll_rate': (['roll_rate'], 'roll_rate_valid'),
    'pitch_rate': (['pitch_rate'], 'pitch_rate_valid'),
    'circuit_pressure': (['circuit_pressure_1', 'circuit_pressure_2'],
                         'circuit_pressure_valid'),
}


def read_csv_channels(path):
    """A measurement CSV, checked for the estimator: ``(t, channels)``.

    Raises
    ------
    ParameterError
        The errors of :func:`his.sensors.csvfmt.read_measurement_csv` (unknown column,
        non-monotonic time, ...) and a static acceleration level that reads as g or as
        specific force (:func:`his.estimate.offline.check_static_level`), naming the column.
    """
    t, channels, _ = read_measurement_csv(path)
    check_static_level(t, channels)
    return t, channels


def measurement_fields_to_channels(fields):
    """One SuspensionMeasurement's fields (a mapping or an object with the message's
    attribute names) as ``{channel: value}``, NaN where the flag is false."""
    get = fields.get if isinstance(fields, dict) else lambda k: getattr(fields, k)
    out = {}
    for field, (names, flag) in _FIELDS.items():
        vals = np.atleast_1d(np.asarray(get(field), dtype=float))
        ok = np.atleast_1d(np.asarray(get(flag), dtype=bool))
        if vals.shape != (len(names),) or ok.shape != (len(names),):
            raise ParameterError(f'SuspensionMeasurement field {field} has {vals.size} values '
                                 f'(flags {ok.size}); expected {len(names)}')
        for name, v, good in zip(names, vals, ok, strict=True):
            out[name] = float(v) if good else np.nan
    return out


def read_bag_channels(path, topic=MEASUREMENT_TOPIC):
    """The SuspensionMeasurement samples of a bag as ``(t, channels, sample_index)``.

    Samples whose stamp does not increase are dropped (counted in the returned
    ``channels['_dropped_stamps']``, an int).
    """
    reader = BagReader(path)
    if topic not in reader.topics:
        raise BagError(f'{reader.path}: no topic {topic}; it has {sorted(reader.topics)}')
    rows, t, index, dropped = [], [], [], 0
    for _, _, msg in reader.decoded(topics=[topic]):
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        if t and stamp <= t[-1]:
            dropped += 1
            continue
        try:
            rows.append(measurement_fields_to_channels(msg))
        except ParameterError:
            dropped += 1
            continue
        t.append(stamp)
        index.append(int(msg.sample_index))
    if len(t) < 2:
        raise BagError(f'{reader.path}: {topic} holds fewer than 2 usable samples')
    channels = {k: np.array([r[k] for r in rows]) for k in rows[0]}
    channels['_dropped_stamps'] = dropped
    return np.array(t), channels, np.array(index, dtype=int)


def estimation_report(t, channels, vehicle, config=None, options=None, per_sample=False):
    """Run the estimator and the MEM on its estimates; a JSON-ready report.

    Returns
    -------
    report : dict
        ``vehicle``, ``samples``, ``duration_s``, ``channels`` (used), ``unused_channels``,
        ``resets``, ``dropped`` (per channel), ``innovation_rms`` (per channel),
        ``mean_nis_per_dof``, ``dominant_fraction`` (mode -> share of samples) and with
        ``per_sample`` a list ``samples_out`` of ``{t, q, q_dot, ratio, dominant}`` and
        ``modes`` (the names of the seven ratios, in order).
    series : EstimateSeries
    mem_result : MemResult
    """
    chans = {k: v for k, v in channels.items() if not k.startswith('_')}
    series = estimate_channels(t, chans, vehicle, config, options)
    _, res = mem_of_series(series, vehicle)
    dof = np.maximum(series.dof, 1)
    dom = res.dominant
    report = {
        'vehicle': vehicle.name, 'samples': int(len(t)),
        'duration_s': float(t[-1] - t[0]),
        'channels': list(series.channels),
        'unused_channels': sorted(set(chans) - set(series.channels)
                                  - {'accel_lateral', 'accel_longitudinal'}),
        'resets': series.resets,
        'dropped': dict(zip(series.channels, map(int, series.dropped), strict=True)),
        'innovation_rms': dict(zip(series.channels, map(float, series.innovation_rms),
                                   strict=True)),
        'mean_nis_per_dof': float(np.nanmean(series.nis / dof)),
        'modes': list(MODE_NAMES),
        'dominant_fraction': {name: float(np.mean(dom == i))
                              for i, name in enumerate(MODE_NAMES)},
        'no_dominant_fraction': float(np.mean(dom == NO_DOMINANT_MODE)),
    }
    if per_sample:
        report['samples_out'] = [
            {'t': float(t[k]), 'q': series.q[k].tolist(), 'q_dot': series.q_dot[k].tolist(),
             'ratio': res.ratio[k].tolist(),
             'dominant': MODE_NAMES[dom[k]] if dom[k] != NO_DOMINANT_MODE else None}
            for k in range(len(t))]
    return report, series, res


#: Total energy (J) below which a sample is left out of the estimate-vs-truth comparison:
#: at rest the ratios are sensor noise (the bench states the same floor).
ENERGY_FLOOR_J = 1.0
#: RMS true energy (J) below which a mode counts as not excited (no relative error).
UNEXCITED_J = 1e-3


def compare_mem(est_result, ref_result, floor=ENERGY_FLOOR_J):
    """MEM on estimated vs reference (true) states of the same samples.

    Parameters
    ----------
    est_result, ref_result : MemResult
        Of equal length, sample for sample.
    floor : float
        Reference total energy (J) a sample needs to be compared.

    Returns
    -------
    dict
        ``compared``, ``energy_floor_J``, ``dominant_agreement`` (share of the compared
        samples with the same dominant mode), ``ratio_rms_error`` (over the seven ratios
        and the compared samples), ``energy_rel_error`` (per mode: RMS energy error over
        the RMS reference energy; None for a mode the reference leaves unexcited, RMS
        energy below :data:`UNEXCITED_J`).
    """
    keep = ref_result.total > floor
    n = int(keep.sum())
    if not n:
        return {'compared': 0, 'energy_floor_J': floor}
    de = est_result.energy[keep] - ref_result.energy[keep]
    ref_rms = np.sqrt(np.mean(ref_result.energy[keep] ** 2, axis=0))
    with np.errstate(invalid='ignore', divide='ignore'):
        rel = np.sqrt(np.mean(de ** 2, axis=0)) / ref_rms
    return {
        'compared': n, 'energy_floor_J': floor,
        'dominant_agreement': float(np.mean(est_result.dominant[keep]
                                            == ref_result.dominant[keep])),
        'ratio_rms_error': float(np.sqrt(np.mean((est_result.ratio[keep]
                                                  - ref_result.ratio[keep]) ** 2))),
        'energy_rel_error': {m: (float(r) if np.isfinite(r) and ref > UNEXCITED_J else None)
                             for m, r, ref in zip(MODE_NAMES, rel, ref_rms, strict=True)},
    }


def estimate_bag(path, vehicle, topic=MEASUREMENT_TOPIC, mem_data=None):
    """``his analyze --estimate``: the estimator on a bag's measurements, the MEM on its
    estimates and, when ``mem_data`` (of :func:`his.analyze.bag_mem.analyze_mem`) holds
    the recorded states, the comparison with the MEM on them (matched by sample index)."""
    t, channels, index = read_bag_channels(path, topic)
    report, series, res = estimation_report(t, channels, vehicle)
    report['dropped_stamps'] = channels['_dropped_stamps']
    if mem_data is not None:
        pos = {int(k): i for i, k in enumerate(mem_data['states'].index)}
        pairs = [(j, pos[int(k)]) for j, k in enumerate(index) if int(k) in pos]
        if pairs:
            e, r = (np.array(p) for p in zip(*pairs, strict=True))
            report['versus_recorded_state'] = compare_mem(_take(res, e),
                                                          _take(mem_data['result'], r))
    return report


def _take(result, rows):
    return MemResult(**{f: getattr(result, f)[rows] for f in MemResult.__dataclass_fields__})
