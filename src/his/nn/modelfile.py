"""The versioned model file of the mode-ratio networks (``.npz``, no pickle).

Contents: ``meta`` (a JSON string: format name, version, the digests of the two half-car
parameter sets and of the full car the model is for, the feature kind, the rate-filter time
constant, training settings and the SHA-256 of every array) and, per plane
(``pitch``/``roll``), the network weights (:class:`PlaneNetwork`) and the feature
constants ``A``, ``B`` (2 x 4 x 4) of :class:`his.nn.features.PlaneFeatures`.

:func:`load_model` refuses, with :class:`ModelFileError`: a file that is not a readable
``.npz`` (corrupt or truncated), another format or version, arrays whose checksum does not
match, and a model made for another vehicle than the one passed.
"""

import hashlib
import json
import zipfile
import zlib
from pathlib import Path

import numpy as np

from his.errors import ConfigError
from his.nn.network import PlaneNetwork
from his.yamlio import parse_json

FORMAT = 'his-nn-mode-ratio'
VERSION = 1
PLANES = ('pitch', 'roll')
DEFAULT_MODEL = Path(__file__).resolve().parent.parent / 'data' / 'nn' / 'mode_ratio_suv.npz'


class ModelFileError(ConfigError):
    """A mode-ratio model file is unreadable, of another version, or for another vehicle."""


def _checksum(arrays):
    h = hashlib.sha256()
    for k in sorted(arrays):
        a = np.ascontiguousarray(arrays[k], dtype=float)
        h.update(k.encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def write_npz(path, meta, arrays):
    """Write ``arrays`` (name -> float array) and the JSON ``meta`` as one ``.npz`` file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, 'wb') as fh:
        np.savez_compressed(fh, meta=np.array(json.dumps(meta, sort_keys=True)), **arrays)
    return path


def read_npz(path, what, fmt, version, checksum, vehicle=None, retrain='retrain it'):
    """Read a model ``.npz`` written by :func:`write_npz` and check its header.

    Parameters
    ----------
    path : Path
    what : str
        The kind of file, for the messages (``'model file'``, ``'full-car model'``).
    fmt, version : str, int
        The ``format`` and ``version`` the meta must carry.
    checksum : callable
        ``arrays -> hex digest``; must equal the meta's ``sha256``.
    vehicle : VehicleParams, optional
        The set the model must have been trained for (its digest must match).
    retrain : str
        How to make a matching file, appended to the version and vehicle messages.

    Returns
    -------
    meta : dict
    arrays : dict
        name -> array.

    Raises
    ------
    ModelFileError
    """
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
        meta = str(data.pop('meta'))
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
        raise ModelFileError(f'{what} {path} is corrupt or truncated: {exc}') from None
    meta = parse_json(meta, f'{what} {path}: meta', ModelFileError)
    if not isinstance(meta, dict) or meta.get('format') != fmt:
        raise ModelFileError(f'{path} is not a {fmt} model file')
    if meta.get('version') != version:
        raise ModelFileError(f'{path}: {what} version {meta.get("version")!r} is not '
                             f'supported (expected {version}); {retrain}')
    if meta.get('sha256') != checksum(data):
        raise ModelFileError(f'{path}: array checksum mismatch (the file is corrupt)')
    if vehicle is not None and meta.get('vehicle_digest') != vehicle.digest():
        raise ModelFileError(
            f'{path} was trained for vehicle {meta.get("vehicle")!r} '
            f'(digest {str(meta.get("vehicle_digest"))[:12]}), not for {vehicle.name!r} '
            f'(digest {vehicle.digest()[:12]}); {retrain}')
    return meta, data


def save_model(path, meta, planes):
    """Write a model file.

    Parameters
    ----------
    path : str or Path
    meta : dict
        JSON-serialisable; must hold ``vehicle_digest`` and ``plane_digests``.
    planes : dict
        plane name -> ``(PlaneNetwork, A (2, 4, 4), B (2, 4, 4))``.
    """
    arrays = {}
    for name in PLANES:
        net, A, B = planes[name]
        arrays.update(net.arrays(f'{name}.'))
        arrays[f'{name}.A'], arrays[f'{name}.B'] = np.asarray(A, float), np.asarray(B, float)
    meta = dict(meta, format=FORMAT, version=VERSION, sha256=_checksum(arrays))
    return write_npz(path, meta, arrays)


def load_model(path=None, vehicle=None):
    """Read and check a model file.

    Parameters
    ----------
    path : str or Path, optional
        Default: the shipped model (``his/data/nn/mode_ratio_suv.npz``).
    vehicle : VehicleParams, optional
        Full-car set the model must have been trained for (its digest must match).

    Returns
    -------
    meta : dict
    planes : dict
        plane name -> ``(PlaneNetwork, A, B)``.

    Raises
    ------
    ModelFileError
    """
    path = Path(DEFAULT_MODEL if path is None else path)
    if not path.is_file():
        raise ModelFileError(f'model file {path} does not exist (train one with `his nn train`)')
    meta, data = read_npz(path, 'model file', FORMAT, VERSION, _checksum, vehicle,
                          'retrain with `his nn train --params ...`')
    try:
        planes = {}
        for name in PLANES:
            net = PlaneNetwork.from_arrays(data, f'{name}.')
            A, B = data[f'{name}.A'], data[f'{name}.B']
            if A.shape not in ((2, 4, 4), (2, 6, 6)) or B.shape != A.shape \
                    or A.shape[1] // 2 - 1 != meta.get('derivatives', 1) \
                    or net.w_out.shape[0] != 11 \
                    or net.w_hidden.shape[0] != net.w_out.shape[1]:
                raise ModelFileError(f'{path}: plane {name!r} arrays have inconsistent shapes')
            planes[name] = (net, A, B)
    except KeyError as exc:
        raise ModelFileError(f'{path}: missing array {exc}') from None
    return meta, planes
