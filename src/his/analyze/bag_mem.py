"""Offline MEM on a recorded bag (``his analyze``): recompute, compare, summarize.

The MEM (thesis eqs 3.9-3.16) is memoryless, so it can be recomputed from the recorded
``VehicleState`` stream alone and compared with the ``ModeEnergy`` the mem_node
published during the run. States are checked as mem_node checks them (wrong array
sizes, NaN/Inf): a bad state is dropped and counted, never used.
"""

from dataclasses import dataclass, field

import numpy as np

from his.bag import BagReader
from his.errors import BagError, ParameterError
from his.mem import MODE_NAMES, NO_DOMINANT_MODE, MemResult
from his.mem.energy import DEFAULT_ALPHA_J, DEFAULT_BETA_J, MotionModeEnergy
from his.models import build_model
from his.models.state import check_state
from his.params import load_vehicle
from his.params.vehicle import DEFAULT_VEHICLE

STATE_TOPIC = '/his/vehicle_state'
ENERGY_TOPIC = '/his/mode_energy'
MEASUREMENT_TOPIC = '/his/suspension_measurement'
DIAGNOSTICS_TOPIC = '/diagnostics'
#: ModeEnergy array fields compared with the recomputation (J, J, J, -).
ARRAY_FIELDS = ('kinetic', 'potential', 'energy', 'ratio')


@dataclass
class States:
    """VehicleState samples of a bag (valid ones only).

    t : (N,) header stamps (s); index : (N,) sample_index; X : (N, 14) ``[q, q_dot]``
    (m, rad, m/s, rad/s); z_g : (N, 4) road under each wheel (m); model_ids : set of str;
    dropped : dict reason -> count.
    """

    t: np.ndarray
    index: np.ndarray
    X: np.ndarray
    z_g: np.ndarray
    model_ids: set = field(default_factory=set)
    dropped: dict = field(default_factory=dict)


def _stamp_s(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def read_states(reader, topic=STATE_TOPIC):
    """Read the VehicleState samples of a bag, dropping unusable ones.

    Parameters
    ----------
    reader : his.bag.BagReader
    topic : str

    Returns
    -------
    States

    Raises
    ------
    BagError
        If the topic is missing, holds no usable sample, or a message does not decode.
    """
    if topic not in reader.topics:
        raise BagError(f'{reader.path}: no topic {topic}; it has {sorted(reader.topics)}')
    t, index, X, zg, ids, dropped = [], [], [], [], set(), {}
    for _, _, msg in reader.decoded(topics=[topic]):
        ids.add(str(msg.model_id))
        arrays = check_state(msg.q, msg.q_dot, msg.z_g, msg.z_g_dot)
        if arrays[0] is None:
            dropped[arrays[1]] = dropped.get(arrays[1], 0) + 1
            continue
        q, qd, g, _ = arrays
        t.append(_stamp_s(msg))
        index.append(int(msg.sample_index))
        X.append(np.r_[q, qd])
        zg.append(g)
    if not t:
        raise BagError(f'{reader.path}: topic {topic} holds no usable VehicleState '
                       f'(dropped: {dropped or "none, the topic is empty"})')
    return States(np.array(t), np.array(index), np.array(X), np.array(zg), ids, dropped)


def read_mode_energy(reader, topic=ENERGY_TOPIC):
    """Recorded ModeEnergy by sample_index: dict of arrays (``index``, ``t``, the
    :data:`ARRAY_FIELDS` (N, 7), ``total_energy``, ``dominant_mode``, ``energy_class``,
    ``alpha``, ``beta``), or None if the bag has no such topic or it is empty."""
    if topic not in reader.topics:
        return None
    rows = [msg for _, _, msg in reader.decoded(topics=[topic])]
    if not rows:
        return None
    out = {'index': np.array([int(m.sample_index) for m in rows]),
           't': np.array([_stamp_s(m) for m in rows])}
    for name in ARRAY_FIELDS:
        out[name] = np.array([np.asarray(getattr(m, name), dtype=float) for m in rows])
    for name in ('total_energy', 'alpha', 'beta'):
        out[name] = np.array([float(getattr(m, name)) for m in rows])
    for name in ('dominant_mode', 'energy_class'):
        out[name] = np.array([int(getattr(m, name)) for m in rows])
    return out


def recorded_vehicle(reader):
    """The vehicle name that the run's nodes reported on /diagnostics ('vehicle' value),
    preferring the MEM node's; None if the bag does not tell."""
    if DIAGNOSTICS_TOPIC not in reader.topics:
        return None
    found = {}
    try:
        for _, _, msg in reader.decoded(topics=[DIAGNOSTICS_TOPIC]):
            for status in msg.status:
                for kv in status.values:
                    if kv.key == 'vehicle' and kv.value:
                        found.setdefault(status.name, kv.value)
    except BagError:
        return None
    for name, value in found.items():
        if 'mem' in name:
            return value
    return next(iter(found.values()), None)


def choose_vehicle(reader, states, vehicle=None):
    """Pick the vehicle parameter set: ``vehicle`` if given, else the one the run's nodes
    reported on /diagnostics, else the model_id if it names a shipped set, else the default.

    Returns
    -------
    tuple
        ``(VehicleParams, source)``; source says where the name came from.

    Raises
    ------
    ParameterError
        If an explicitly given ``vehicle`` cannot be loaded.
    """
    if vehicle:
        return load_vehicle(vehicle), 'option'
    name = recorded_vehicle(reader)
    if name:
        try:
            return load_vehicle(name), 'diagnostics'
        except ParameterError:
            pass
    for model_id in sorted(states.model_ids):
        try:
            return load_vehicle(model_id), 'model_id'
        except (ParameterError, OSError):
            continue
    return load_vehicle(DEFAULT_VEHICLE), 'default'


def compare(result, states, recorded):
    """Compare a recomputed MemResult with the recorded ModeEnergy, matched by sample_index.

    Returns
    -------
    dict
        ``matched`` (count), ``unmatched_recorded`` (recorded samples without a valid
        state), ``max_abs_diff`` (per field, J or -), ``dominant_mismatches``,
        ``energy_class_mismatches``.
    """
    pos = {int(k): i for i, k in enumerate(states.index)}
    rec_rows, new_rows = [], []
    for j, k in enumerate(recorded['index']):
        i = pos.get(int(k))
        if i is not None:
            rec_rows.append(j)
            new_rows.append(i)
    rec_rows, new_rows = np.array(rec_rows, dtype=int), np.array(new_rows, dtype=int)
    out = {'matched': int(len(rec_rows)),
           'unmatched_recorded': int(len(recorded['index']) - len(rec_rows))}
    if not len(rec_rows):
        return out
    diffs = {}
    for name in ARRAY_FIELDS:
        diffs[name] = float(np.max(np.abs(getattr(result, name)[new_rows]
                                          - recorded[name][rec_rows])))
    diffs['total_energy'] = float(np.max(np.abs(result.total[new_rows]
                                                - recorded['total_energy'][rec_rows])))
    out['max_abs_diff'] = diffs
    out['dominant_mismatches'] = int(np.sum(result.dominant[new_rows].astype(int)
                                            != recorded['dominant_mode'][rec_rows]))
    out['energy_class_mismatches'] = int(np.sum(result.energy_class[new_rows].astype(int)
                                                != recorded['energy_class'][rec_rows]))
    return out


#: How the MEM is recomputed: ``node`` one sample at a time as mem_node does
#: (``MotionModeEnergy.compute_one``; bitwise equal to a stack recording), ``batch``
#: vectorized (``compute``, as ``his simulate`` computes: bitwise equal to its bags). The
#: two differ by rounding only (~1e-15 relative).
METHODS = ('node', 'batch')


def recompute(mem, X, z_g, method='node'):
    """The MEM of N states as a MemResult, by ``method`` (see :data:`METHODS`)."""
    if method == 'batch':
        return mem.compute(X, z_g)
    if method != 'node':
        raise ParameterError(f'method={method!r}: expected one of {METHODS}')
    rows = [mem.compute_one(X[k], z_g[k]) for k in range(len(X))]
    return MemResult(
        kinetic=np.array([r.kinetic for r in rows]),
        potential=np.array([r.potential for r in rows]),
        energy=np.array([r.energy for r in rows]), ratio=np.array([r.ratio for r in rows]),
        total=np.array([r.total for r in rows], dtype=float),
        dominant=np.array([r.dominant for r in rows], dtype=np.uint8),
        energy_class=np.array([r.energy_class for r in rows], dtype=np.uint8),
        mode_class=np.array([r.mode_class for r in rows], dtype=np.uint8))


def analyze_mem(path, *, vehicle=None, alpha=None, beta=None, state_topic=STATE_TOPIC,
                energy_topic=ENERGY_TOPIC, method='node'):
    """Recompute the MEM of a bag and compare it with the recorded ModeEnergy.

    Parameters
    ----------
    path : path-like
        Bag directory or .mcap file.
    vehicle : str, optional
        Vehicle parameter set (see :func:`choose_vehicle`).
    alpha, beta : float, optional
        Table 3.1 thresholds (J); default: those recorded in ModeEnergy, else
        ``DEFAULT_ALPHA_J``/``DEFAULT_BETA_J``.
    method : {'node', 'batch'}
        See :data:`METHODS`.

    Returns
    -------
    tuple
        ``(report, data)``: ``report`` is a JSON-able dict; ``data`` holds the arrays for
        the figures (``states``, ``result`` MemResult, ``recorded`` or None).
    """
    reader = BagReader(path)
    states = read_states(reader, state_topic)
    recorded = read_mode_energy(reader, energy_topic)
    params, source = choose_vehicle(reader, states, vehicle)
    if alpha is None:
        alpha = float(recorded['alpha'][0]) if recorded is not None else DEFAULT_ALPHA_J
    if beta is None:
        beta = float(recorded['beta'][0]) if recorded is not None else DEFAULT_BETA_J
    mem = MotionModeEnergy(build_model(params), alpha=alpha, beta=beta)
    result = recompute(mem, states.X, states.z_g, method)
    peak = {name: float(result.energy[:, i].max()) for i, name in enumerate(MODE_NAMES)}
    dominant = result.dominant[result.dominant != NO_DOMINANT_MODE]
    counts = np.bincount(dominant, minlength=len(MODE_NAMES)) if len(dominant) else None
    report = {
        'bag': str(reader.path),
        'truncated': bool(reader.truncated),
        'truncation_reason': reader.truncation_reason,
        'vehicle': params.name, 'vehicle_source': source,
        'alpha_J': alpha, 'beta_J': beta, 'method': method,
        'model_ids': sorted(states.model_ids),
        'samples': int(len(states.t)),
        'dropped_states': states.dropped,
        'sample_gaps': int(np.sum(np.diff(states.index) != 1)),
        'duration_s': float(states.t[-1] - states.t[0]),
        'peak_energy_J': peak,
        'peak_total_energy_J': float(result.total.max()),
        'dominant_fraction': ({name: float(counts[i] / len(result.total))
                               for i, name in enumerate(MODE_NAMES)}
                              if counts is not None else {}),
        'recorded_mode_energy': (compare(result, states, recorded) if recorded is not None
                                 else None),
    }
    return report, {'states': states, 'result': result, 'recorded': recorded}
