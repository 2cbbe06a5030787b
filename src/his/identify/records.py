"""Drop records from files, and the checks that catch bad input before identification.

A record is read from a measurement CSV (:mod:`his.sensors.csvfmt`) or a bag with
``his_msgs/msg/SuspensionMeasurement`` on ``/his/suspension_measurement`` (written by
:func:`write_bag` through the same typestore and writer as ``his simulate --out``).
:func:`prepare` checks the channels one wants and returns them on the free-decay
segment; a check that fails raises :class:`DataError` naming the channel, or adds a
warning that marks the result low-confidence.
"""

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from his.bag import BagReader, BagWriter, default_qos
from his.errors import BagError, ParameterError
from his.scenarios.export import typestore as store
from his.sensors.csvfmt import CSV_CHANNELS, read_measurement_csv, write_measurement_csv
from his.sensors.models import G

MEAS_TOPIC = '/his/suspension_measurement'
MEAS_TYPE = 'his_msgs/msg/SuspensionMeasurement'
ACCEL_CHANNELS = ('accel_vertical', 'sill_accel_left', 'sill_accel_right',
                  *(f'hub_accel_{i}' for i in range(1, 5)))
MAX_GAP = 5          # samples: longer runs of invalid samples are an error
MAX_INVALID = 0.01   # fraction of a channel's samples that may be invalid


@dataclass
class DropRecord:
    """One drop test: time, measured channels, true channels and what was done.

    Attributes
    ----------
    t : ndarray (N,)
        Sample times (s).
    channels : dict of str -> ndarray (N,)
        Measured channels (CSV names, SI units), NaN = invalid.
    truth : dict of str -> ndarray (N,)
        The same channels without sensor models (empty for a record read from a file).
    meta : dict
        ``kind``, ``device``, ``his_pressure_bar``, ``vehicle``, ``height_m``, ``free_from_s``
        (start of the free decay), ``seed``, ``dt_s``, ``source``.
    """

    t: np.ndarray
    channels: dict
    truth: dict = field(default_factory=dict, repr=False)
    meta: dict = field(default_factory=dict)

    def to_csv(self, path):
        """Write the measured channels in the CSV format of docs/estimation.md."""
        return write_measurement_csv(path, self.t, self.channels, self.meta)

    def to_bag(self, path, overwrite=False):
        """Write the measured channels as a bag (:func:`write_bag`)."""
        return write_bag(self, path, overwrite=overwrite)



class DataError(ParameterError):
    """A drop record cannot be identified as it is (the message names the channel)."""


def load_record(path):
    """A :class:`DropRecord` from a CSV file or a bag directory."""
    path = Path(path)
    if path.is_dir() or path.suffix == '.mcap':
        return read_bag(path)
    t, ch, meta = read_measurement_csv(path)
    meta = dict(meta)
    for key in ('free_from_s', 'height_m', 'dt_s', 'his_pressure_bar'):
        if meta.get(key) not in (None, ''):
            try:
                meta[key] = float(meta[key])
            except ValueError:
                raise DataError(f'{path}: metadata {key} = {meta[key]!r} is not a '
                                'number') from None
    meta['file'] = str(path)
    return DropRecord(t, ch, {}, meta)


def _typestore():
    return store((MEAS_TYPE,))


def write_bag(record, path, overwrite=False):
    """Write a record's measured channels as SuspensionMeasurement messages.

    The sill accelerometers have no field in the message: they are not written (a bag
    drop record is identified from the message's channels). Returns the message count.
    """
    try:
        store, defs = _typestore()
    except ImportError as exc:
        raise BagError(f'writing a bag offline needs rosbags: {exc}') from None
    T = store.types
    Time, Header, Meas = T['builtin_interfaces/msg/Time'], T['std_msgs/msg/Header'], \
        T[MEAS_TYPE]
    ch, n = record.channels, len(record.t)
    nan = np.full(n, np.nan)

    def col(name):
        return np.asarray(ch.get(name, nan), dtype=float)

    def group(prefix, k):
        return np.column_stack([col(f'{prefix}_{i + 1}') for i in range(k)])

    defl, hub, pres = group('deflection', 4), group('hub_accel', 4), \
        group('circuit_pressure', 2)
    scal = {c: col(c) for c in ('accel_vertical', 'accel_lateral', 'accel_longitudinal',
                                'roll_rate', 'pitch_rate')}
    src = f'sim:{record.meta.get("kind", "drop")}:{record.meta.get("device", "none")}'
    with BagWriter(path, overwrite=overwrite) as writer:
        writer.add_topic(MEAS_TOPIC, MEAS_TYPE, defs[MEAS_TYPE],
                         offered_qos_profiles=[default_qos(depth=1000)])
        for k in range(n):
            ns = int(round(record.t[k] * 1e9))
            header = Header(stamp=Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000),
                            frame_id='base_link')
            vals = {c: float(v[k]) for c, v in scal.items()}
            msg = Meas(
                header=header, source_id=src, sample_index=k,
                deflection=np.nan_to_num(defl[k]), deflection_valid=np.isfinite(defl[k]),
                hub_accel=np.nan_to_num(hub[k]), hub_accel_valid=np.isfinite(hub[k]),
                circuit_pressure=np.nan_to_num(pres[k]),
                circuit_pressure_valid=np.isfinite(pres[k]),
                **{c: (0.0 if np.isnan(v) else v) for c, v in vals.items()},
                **{f'{c}_valid': bool(np.isfinite(v)) for c, v in vals.items()})
            writer.write(MEAS_TOPIC, ns, store.serialize_cdr(msg, MEAS_TYPE))
    return n


def read_bag(path):
    """A DropRecord from the SuspensionMeasurement messages of a bag (invalid -> NaN)."""
    rows, source = [], ''
    with BagReader(path) as reader:
        if MEAS_TOPIC not in reader.topics:
            raise DataError(f'{path}: no {MEAS_TOPIC} topic; it has {sorted(reader.topics)}')
        for _, _, m in reader.decoded([MEAS_TOPIC]):
            stamp = m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
            source = source or str(m.source_id)
            row = {'time_s': stamp}
            for prefix, k in (('deflection', 4), ('hub_accel', 4), ('circuit_pressure', 2)):
                vals, valid = getattr(m, prefix), getattr(m, f'{prefix}_valid')
                for i in range(k):
                    row[f'{prefix}_{i + 1}'] = float(vals[i]) if valid[i] else np.nan
            for c in ('accel_vertical', 'accel_lateral', 'accel_longitudinal', 'roll_rate',
                      'pitch_rate'):
                row[c] = float(getattr(m, c)) if getattr(m, f'{c}_valid') else np.nan
            rows.append(row)
    if len(rows) < 2:
        raise DataError(f'{path}: {len(rows)} SuspensionMeasurement messages; need a record')
    t = np.array([r['time_s'] for r in rows])
    ch = {c: np.array([r[c] for r in rows]) for c in rows[0] if c != 'time_s'}
    ch = {c: v for c, v in ch.items() if not np.all(np.isnan(v))}
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        raise DataError(f'{path}: header stamps (time) do not increase at message '
                        f'{int(bad[0]) + 1}')
    meta = {'file': str(path), 'source_id': source}
    parts = source.split(':')
    if len(parts) == 3 and parts[0] == 'sim':     # written by write_bag: sim:<kind>:<device>
        meta.update(kind=parts[1], device=parts[2])
    return DropRecord(t, ch, {}, meta)


def _fill_gaps(name, y):
    """Interpolate short runs of NaN; a DataError if the channel has too many."""
    bad = np.isnan(y)
    if not bad.any():
        return y, 0
    if bad.mean() > MAX_INVALID:
        raise DataError(f'channel {name}: {100 * bad.mean():.1f} % of the samples are invalid '
                        f'(NaN / empty); at most {100 * MAX_INVALID:.0f} % can be bridged')
    longest, start = _longest_run(bad)
    if longest > MAX_GAP:
        raise DataError(f'channel {name}: a run of {longest} invalid samples (NaN / empty) '
                        f'at sample {start}; at most {MAX_GAP} can be bridged')
    idx = np.arange(len(y))
    out = y.copy()
    out[bad] = np.interp(idx[bad], idx[~bad], y[~bad])
    return out, int(bad.sum())


def _longest_run(mask):
    """(length, start) of the longest run of True in a boolean array."""
    if not mask.any():
        return 0, 0
    edges = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    i = int(np.argmax(ends - starts))
    return int(ends[i] - starts[i]), int(starts[i])


def _clipped(y, min_run=3):
    """The level a signal is clipped at, or None.

    Clipped: it sits at its extreme for ``min_run`` or more samples and arrives there
    steeply (mean slope over the 3 samples before the run above 0.2 x the signal's RMS
    slope). A natural peak that quantisation flattens arrives with a slope near zero.
    """
    d = np.abs(np.diff(y))
    slope_rms = float(np.std(d))
    step = float(np.min(d[d > 0])) if np.any(d > 0) else 0.0
    for extreme in (np.max(y), np.min(y)):
        if extreme == 0 or slope_rms == 0 or abs(extreme - np.median(y)) < 50 * step:
            continue        # a few quantisation steps: a small signal, not a clipped one
        run, start = _longest_run(y == extreme)
        if run >= min_run and start >= 4:
            entry = float(np.mean(np.abs(np.diff(y[start - 4:start + 1]))))
            if entry > 0.2 * slope_rms:
                return float(extreme)
    return None


def check_units(record, t0):
    """Accelerations must be kinematic m/s^2: 0 at rest. A static level near 1 (g) or
    near 9.81 (specific force in m/s^2) is a unit error, named per channel.

    The static level is the median before the drop (``t < t0``) or, without that, of the
    last 20 % of the record.
    """
    t = record.t
    for name in ACCEL_CHANNELS:
        y = record.channels.get(name)
        if y is None or np.all(np.isnan(y)):
            continue
        rest = y[t < t0 - 0.02] if np.sum(t < t0 - 0.02) >= 20 else y[int(0.8 * len(y)):]
        level = float(np.nanmedian(rest))
        if abs(level - G) < 0.5 or abs(level + G) < 0.5:
            raise DataError(f'channel {name}: static level {level:.3f} reads like specific '
                            'force in m/s^2 (gravity not removed); expected kinematic '
                            'acceleration, 0 at rest')
        if abs(abs(level) - 1.0) < 0.1:
            raise DataError(f'channel {name}: static level {level:.3f} reads like specific '
                            'force in g; expected kinematic acceleration in m/s^2, 0 at rest')


def check_g_scale(record, seg, half_track):
    """Roll acceleration from the sills against the derivative of the roll gyro: a ratio
    near 1/g means the sill accelerometers were logged in g (named)."""
    ch = record.channels
    if not all(c in ch for c in ('sill_accel_left', 'sill_accel_right', 'roll_rate')):
        return
    t = record.t[seg]
    dphi = np.gradient(np.nan_to_num(ch['roll_rate'][seg]), t)
    sill = np.nan_to_num(ch['sill_accel_left'][seg] - ch['sill_accel_right'][seg]) / \
        (2 * half_track)
    if np.std(dphi) < 1e-3:
        return
    ratio = float(np.dot(sill, dphi) / np.dot(dphi, dphi))
    if abs(ratio * G - 1.0) < 0.3:
        raise DataError(f'channels sill_accel_left/right: roll acceleration from the sills is '
                        f'{ratio:.3f} x the derivative of roll_rate (1/g = {1 / G:.3f}): '
                        'the sills look logged in g; expected m/s^2')


def free_decay_start(record, channels):
    """Start (s) of the free decay: the record's ``free_from_s`` metadata or, without it,
    50 ms after the largest absolute value of the first channel."""
    ff = record.meta.get('free_from_s')
    if ff not in (None, ''):
        return float(ff)
    y = np.abs(np.nan_to_num(record.channels[channels[0]]))
    return float(record.t[int(np.argmax(y))] + 0.05)


def prepare(record, channels, min_decay_s=1.0):
    """Check a record and return its channels on the free decay.

    Parameters
    ----------
    record : DropRecord
    channels : sequence of str
        Channels to use; each must be present (a DataError names a missing one).
    min_decay_s : float
        Shortest usable free decay (s).

    Returns
    -------
    t : ndarray (M,)
    Y : ndarray (M, n_channels)
        The channels from the start of the free decay, invalid samples bridged.
    info : dict
        ``t0``, ``fs``, ``warnings`` (list of str; any makes the result low-confidence),
        ``bridged`` (channel -> samples interpolated).
    """
    t = np.asarray(record.t, dtype=float)
    if t.ndim != 1 or len(t) < 10:
        raise DataError(f'time has {len(t)} samples; a drop record needs many more')
    if not np.all(np.isfinite(t)):
        raise DataError('column time_s has non-finite values')
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        raise DataError(f'column time_s does not increase at sample {int(bad[0]) + 1} '
                        f'({t[bad[0]]!r} -> {t[bad[0] + 1]!r} s)')
    dt = np.diff(t)
    if np.max(np.abs(dt - np.median(dt))) > 0.01 * np.median(dt):
        raise DataError(f'column time_s is not uniformly sampled (steps {dt.min():.3g} to '
                        f'{dt.max():.3g} s); resample the record first')
    fs = 1.0 / float(np.median(dt))
    missing = [c for c in channels if c not in record.channels
               or np.all(np.isnan(record.channels[c]))]
    if missing:
        have = sorted(c for c, v in record.channels.items() if not np.all(np.isnan(v)))
        raise DataError(f'channel(s) {missing} missing from the record; it has {have}')
    unknown = [c for c in channels if c not in CSV_CHANNELS]
    if unknown:
        raise DataError(f'channel(s) {unknown} unknown')
    t0 = free_decay_start(record, list(channels))
    check_units(record, t0)
    seg = t >= t0
    warnings, bridged, cols = [], {}, []
    for c in channels:
        y, n_fixed = _fill_gaps(c, np.asarray(record.channels[c], dtype=float))
        if n_fixed:
            bridged[c] = n_fixed
            warnings.append(f'channel {c}: {n_fixed} invalid samples interpolated')
        clip = _clipped(y[seg])
        if clip is not None:
            raise DataError(f'channel {c}: clipped / saturated at {clip:.4g} (the signal stays '
                            'at its extreme for several samples); the sensor range is too '
                            'small for this drop')
        cols.append(y[seg])
    if t[-1] - t0 < min_decay_s:
        raise DataError(f'record too short: {t[-1] - t0:.2f} s of free decay after '
                        f't = {t0:.2f} s; need at least {min_decay_s:.1f} s')
    return t[seg], np.column_stack(cols), {'t0': t0, 'fs': fs, 'warnings': warnings,
                                           'bridged': bridged}
