"""The measurement CSV format of a data logger (docs/estimation.md, "CSV format").

- a header row, ``time_s`` first;
- then any of the ``SuspensionMeasurement`` channel names, a per-wheel index appended
  with an underscore: ``deflection_1``..``deflection_4``, ``hub_accel_1``..``hub_accel_4``,
  ``accel_vertical``, ``accel_lateral``, ``accel_longitudinal``, ``roll_rate``,
  ``pitch_rate``, ``circuit_pressure_1``, ``circuit_pressure_2``;
- optional ``post_position_1``..``post_position_4`` (and, for drop tests, the sill
  accelerometers ``sill_accel_left``, ``sill_accel_right`` of thesis Figure 7.4);
- SI units, signs as in the messages, and an empty cell for an invalid sample.

Lines starting with ``#`` before the header are comments (``# key: value`` lines are
read back as metadata).
"""

import csv
import math
from pathlib import Path

import numpy as np

from his.errors import ParameterError

MEASUREMENT_CHANNELS = (
    *(f'deflection_{i}' for i in range(1, 5)), *(f'hub_accel_{i}' for i in range(1, 5)),
    'accel_vertical', 'accel_lateral', 'accel_longitudinal', 'roll_rate', 'pitch_rate',
    'circuit_pressure_1', 'circuit_pressure_2')
OPTIONAL_CHANNELS = (*(f'post_position_{i}' for i in range(1, 5)), 'sill_accel_left',
                     'sill_accel_right')
#: Every column a file may hold after ``time_s``, in the order this module writes them.
CSV_CHANNELS = MEASUREMENT_CHANNELS + OPTIONAL_CHANNELS


def write_measurement_csv(path, t, channels, metadata=None):
    """Write channels as a measurement CSV.

    Parameters
    ----------
    path : path-like
    t : ndarray, shape (N,)
        Sample times (s).
    channels : dict of str -> ndarray (N,)
        NaN is written as an empty cell. Channels that are all NaN are left out.
    metadata : dict, optional
        Written as ``# key: value`` comment lines.

    Returns
    -------
    list of str
        The columns written.
    """
    unknown = sorted(set(channels) - set(CSV_CHANNELS))
    if unknown:
        raise ParameterError(f'CSV channel(s) {unknown} unknown; expected {list(CSV_CHANNELS)}')
    cols = [c for c in CSV_CHANNELS if c in channels and not np.all(np.isnan(channels[c]))]
    t = np.asarray(t, dtype=float)
    data = np.column_stack([t] + [np.asarray(channels[c], dtype=float) for c in cols])
    with open(path, 'w', newline='') as fh:
        for key, val in (metadata or {}).items():
            fh.write(f'# {key}: {val}\n')
        w = csv.writer(fh)
        w.writerow(['time_s', *cols])
        for row in data:
            w.writerow(['' if math.isnan(v) else repr(float(v)) for v in row])
    return cols


def _read_lines(path):
    """(metadata, header, header line number, [(line number, cells)]) of a CSV file."""
    meta, rows, header, header_line = {}, [], None, 0
    with open(path, newline='') as fh:
        for lineno, line in enumerate(fh, start=1):
            if header is None and line.startswith('#'):
                key, _, val = line[1:].partition(':')
                if val:
                    meta[key.strip()] = val.strip()
                continue
            if header is None:
                header = next(csv.reader([line]))
                header = [h.strip() for h in header]
                header_line = lineno
                continue
            if line.strip():
                rows.append((lineno, next(csv.reader([line]))))
    return meta, header, header_line, rows


def read_measurement_csv(path):
    """Read a measurement CSV.

    Returns
    -------
    t : ndarray (N,)
    channels : dict of str -> ndarray (N,)
        NaN for empty cells.
    metadata : dict of str -> str

    Raises
    ------
    ParameterError
        Missing file, no ``time_s`` first column, an unknown or duplicate column, a cell
        that is not a number, an empty or non-finite time, or a time that does not
        increase; the message names the column (and row).
    """
    path = Path(path)
    if not path.is_file():
        raise ParameterError(f'measurement CSV {str(path)!r} not found')
    try:
        meta, header, header_line, rows = _read_lines(path)
    except (UnicodeDecodeError, csv.Error) as exc:   # binary or NUL bytes: not a CSV text
        raise ParameterError(f'{path}: not a readable CSV text file: {exc}') from None
    if not header or header[0] != 'time_s':
        raise ParameterError(f'{path}: the first column must be time_s, got '
                             f'{header[0] if header else "no header"!r}')
    cols = header[1:]
    unknown = [c for c in cols if c not in CSV_CHANNELS]
    if unknown:
        raise ParameterError(f'{path}: column(s) {unknown} unknown; expected time_s then any '
                             f'of {list(CSV_CHANNELS)}')
    dup = sorted({c for c in cols if cols.count(c) > 1})
    if dup:
        raise ParameterError(f'{path}: column(s) {dup} appear more than once')
    data = np.full((len(rows), len(header)), np.nan)
    for i, (lineno, row) in enumerate(rows):
        if len(row) != len(header):
            raise ParameterError(f'{path}: line {lineno} has {len(row)} cells, header '
                                 f'(line {header_line}) has {len(header)}')
        for j, cell in enumerate(row):
            cell = cell.strip()
            if cell == '':
                continue
            try:
                data[i, j] = float(cell)
            except ValueError:
                raise ParameterError(f'{path}: line {lineno}, column {header[j]}: {cell!r} is '
                                     'not a number') from None
    t = data[:, 0]
    if len(t) < 2:
        raise ParameterError(f'{path}: needs at least 2 samples, has {len(t)}')
    if not np.all(np.isfinite(t)):
        j = int(np.argmax(~np.isfinite(t)))
        raise ParameterError(f'{path}: column time_s is empty or not finite at line '
                             f'{rows[j][0]}')
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        j = int(bad[0]) + 1
        raise ParameterError(f'{path}: column time_s does not increase at line {rows[j][0]} '
                             f'({t[j - 1]!r} -> {t[j]!r} s)')
    return t, {c: data[:, j + 1] for j, c in enumerate(cols)}, meta
