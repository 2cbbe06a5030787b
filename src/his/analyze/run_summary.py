"""Summary of a recorded run: per-mode peak energy, dominant-mode sequence, vehicle extremes.

The analysis behind ``his demo-report BAG`` (:mod:`his.cli.demo_report` prints it) and the
Chapter 3 reproduction (:mod:`his.reproduce.chapter3`).
"""


import numpy as np

from his.errors import BagError
from his.mem import MODE_NAMES


def dominant_sequence(t, dominant, total, *, min_run_s=0.02, min_energy_j=1.0):
    """Collapse a dominant-mode series into its sequence of dominating modes.

    Samples whose total energy is below ``min_energy_j`` are ignored; runs shorter than
    ``min_run_s`` are dropped (they are switching chatter), and neighbouring runs of the
    same mode are merged.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Sample times (s).
    dominant : ndarray, shape (N,)
        Dominant-mode index per sample.
    total : ndarray, shape (N,)
        Total energy per sample (J).

    Returns
    -------
    list of (int, float, float)
        (mode index, start time s, end time s) per run.
    """
    runs = []
    for k in np.flatnonzero(total >= min_energy_j):
        if runs and runs[-1][0] == dominant[k] and k == runs[-1][3] + 1:
            runs[-1][2], runs[-1][3] = t[k], k
        else:
            runs.append([int(dominant[k]), t[k], t[k], k])
    seq = []
    for mode, t0, t1, _ in runs:
        if t1 - t0 < min_run_s:
            continue
        if seq and seq[-1][0] == mode:
            seq[-1] = (mode, seq[-1][1], float(t1))
        else:
            seq.append((mode, float(t0), float(t1)))
    return seq


def read_mode_energy(path, topic='/his/mode_energy'):
    """Arrays of the ModeEnergy messages of a bag: t (s), energy (N,7), total, dominant."""
    from his.bag import BagReader
    reader = BagReader(path)
    if topic not in reader.topics:
        raise BagError(f'{path}: no topic {topic}; it has {sorted(reader.topics)}')
    rows = [(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9, msg.energy,
             msg.total_energy, msg.dominant_mode)
            for _, _, msg in reader.decoded(topics=[topic])]
    if not rows:
        raise BagError(f'{path}: topic {topic} holds no messages')
    t, energy, total, dom = zip(*rows, strict=True)
    return (np.array(t), np.array(energy), np.array(total), np.array(dom), reader.truncated)


def read_vehicle_summary(path, topic='/his/vehicle_state'):
    """Extremes of the planar VehicleState fields of a bag (10-DOF runs), or None.

    Returns
    -------
    dict or None
        Speeds (m/s), peak |a_y| (m/s^2), |yaw rate| (rad/s), |roll| and |pitch| (rad),
        the least tyre normal load (N) and the number of samples with a wheel lifted; None
        when the bag has no VehicleState with planar data.
    """
    from his.bag import BagReader
    reader = BagReader(path)
    if topic not in reader.topics:
        return None
    rows = [(m.v_x, m.a_y, m.yaw_rate, m.q[2], m.q[1], min(m.tyre_normal_load))
            for _, _, m in reader.decoded(topics=[topic]) if m.has_planar]
    if not rows:
        return None
    a = np.array(rows)
    return {
        'initial_speed_mps': float(a[0, 0]), 'final_speed_mps': float(a[-1, 0]),
        'max_abs_lateral_accel_mps2': float(np.abs(a[:, 1]).max()),
        'max_abs_yaw_rate_rad_s': float(np.abs(a[:, 2]).max()),
        'max_abs_roll_rad': float(np.abs(a[:, 3]).max()),
        'max_abs_pitch_rad': float(np.abs(a[:, 4]).max()),
        'min_tyre_normal_load_N': float(a[:, 5].min()),
        'lift_off_samples': int(np.sum(a[:, 5] <= 0.0)),
    }


def run_summary(bag, topic='/his/mode_energy', min_run_s=0.02, min_energy_j=1.0):
    """The summary of one bag as a dict (SI units).

    Keys: ``bag``, ``samples``, ``truncated``, ``peak_energy_J`` and ``peak_time_s`` (mode ->
    J, s), ``peak_total_energy_J``, ``dominant_sequence`` (list of ``{mode, start_s,
    end_s}``; runs shorter than ``min_run_s`` s or below ``min_energy_j`` J total ignored),
    ``t`` (the first and last stamp, s) and, with 10-DOF planar states, ``vehicle``
    (:func:`read_vehicle_summary`).
    """
    t, energy, total, dom, truncated = read_mode_energy(bag, topic)
    peak = energy.max(axis=0)
    seq = dominant_sequence(t, dom, total, min_run_s=min_run_s, min_energy_j=min_energy_j)
    out = {
        'bag': str(bag), 'samples': int(len(t)), 'truncated': bool(truncated),
        'peak_energy_J': {MODE_NAMES[i]: float(peak[i]) for i in range(len(MODE_NAMES))},
        'peak_time_s': {MODE_NAMES[i]: float(t[np.argmax(energy[:, i])])
                        for i in range(len(MODE_NAMES))},
        'peak_total_energy_J': float(total.max()),
        'dominant_sequence': [{'mode': MODE_NAMES[m], 'start_s': a, 'end_s': b}
                              for m, a, b in seq],
    }
    vehicle = read_vehicle_summary(bag)
    if vehicle is not None:
        out['vehicle'] = vehicle
    return out, (float(t[0]), float(t[-1]))
