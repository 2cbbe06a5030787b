"""Versioned file format of the switched state-feedback controller gains.

``his control design`` synthesises one H-infinity state-feedback gain per motion-mode
(thesis Ch 5, eq 5.1: ``u = -K x`` with ``K = sum_i eta_i K_i``) and writes them with
:func:`save_gains`; the controller node reads them with :func:`load_gains` and never
synthesises at start-up.

File layout (format ``his-controller-gains``, version :data:`FORMAT_VERSION`): a NumPy
``.npz`` archive written without pickle, holding

``header``
    UTF-8 JSON (stored as a ``uint8`` array) with ``format``, ``version``,
    ``architecture``, ``modes``, ``state_names``, ``state_units``, ``input_names``,
    ``input_units``, ``gamma`` (mode -> float), ``vehicle`` (name, digest), ``created``
    (utc, by, his version, note), ``info`` (free JSON, e.g. weights, solver, solve time),
    ``shapes`` (array name -> shape) and ``sha256`` (array name -> digest of its bytes).
``K_<mode>``
    ``(m, n)`` float64 gain of each mode in :data:`CONTROL_MODES` present.
``P``
    ``(n, n)`` float64 common Lyapunov matrix (optional: designs without a common
    certificate omit it).
``u_max``
    ``(m,)`` float64 input saturation limits, in the input units (optional).

State names: any name is allowed, but the names of :data:`STATE_VOCABULARY` carry a fixed
unit and meaning (ISO 8855 signs, see ``his_msgs/msg/VehicleState.msg``) that the controller
node knows how to fill from a ``VehicleState``; a file using other names can be loaded
but the node rejects it (:func:`unsupported_states`).

Inputs: ``active_his`` has one input, the servo (load) pressure command ``dp_cmd`` [Pa]
applied over the cylinders in the sign pattern of the active circuit configuration;
``full_active`` has four inputs, the corner actuator forces ``f_act1..4`` [N] (FL, FR, RL,
RR; positive pushes the body up and the wheel down).
"""

import datetime
import hashlib
import io
import json
import os
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import his
from his.errors import ParameterError
from his.params import load_vehicle
from his.params.vehicle import DEFAULT_VEHICLE
from his.yamlio import parse_json

FORMAT_NAME = 'his-controller-gains'
FORMAT_VERSION = 1

#: Controlled motion-modes, in the order used by every length-4 ``eta`` array
#: (``his_msgs/ControllerStatus.eta``) and by the valve configurations.
CONTROL_MODES = ('bounce', 'pitch', 'roll', 'articulation')

ARCHITECTURES = ('active_his', 'full_active')

#: Inputs of each architecture: (names, units).
ARCHITECTURE_INPUTS = {
    'active_his': (('dp_cmd',), ('Pa',)),
    'full_active': (('f_act1', 'f_act2', 'f_act3', 'f_act4'), ('N', 'N', 'N', 'N')),
}

_Q_NAMES = ('z_s', 'theta', 'phi', 'z_u1', 'z_u2', 'z_u3', 'z_u4')
_Q_UNITS = ('m', 'rad', 'rad', 'm', 'm', 'm', 'm')

#: State names with a fixed meaning and unit: the 7-DOF displacements q (thesis eq 3.4,
#: ISO signs: theta nose down, phi left side up), their rates ``<name>_dot``, the road
#: elevations ``z_g1..4`` and rates ``z_g1_dot..``, and the pressure-control-unit states
#: ``dp`` [Pa] (load pressure) and ``dp_dot`` [Pa/s], which the controller node takes from its
#: internal model of the pressure control unit driven by its own commands.
STATE_VOCABULARY = {
    **dict(zip(_Q_NAMES, _Q_UNITS, strict=True)),
    **{f'{n}_dot': f'{u}/s' for n, u in zip(_Q_NAMES, _Q_UNITS, strict=True)},
    **{f'z_g{i}': 'm' for i in range(1, 5)},
    **{f'z_g{i}_dot': 'm/s' for i in range(1, 5)},
    'dp': 'Pa', 'dp_dot': 'Pa/s',
}

#: The state of the Ch 5 full-state design: x = [q; q_dot] (14,).
STATE_Q_QDOT = _Q_NAMES + tuple(f'{n}_dot' for n in _Q_NAMES)

#: Order of the full state vector a node builds (:func:`full_state`), shape (24,).
STATE_LAYOUT = tuple(STATE_VOCABULARY)


class GainsError(ParameterError):
    """A gains file or :class:`ControllerGains` is malformed, corrupt or for another vehicle."""


def _as_matrix(value, what, shape=None):
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise GainsError(f'{what} is not numeric') from None
    if arr.ndim != 2 or (shape is not None and arr.shape != shape):
        raise GainsError(f'{what} has shape {arr.shape}; expected {shape or "(rows, cols)"}')
    if not np.all(np.isfinite(arr)):
        raise GainsError(f'{what} contains NaN or inf')
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class ControllerGains:
    """Per-mode state-feedback gains of the switched controller ``u = -(sum eta_i K_i) x``.

    Parameters
    ----------
    architecture : {'active_his', 'full_active'}
    K : dict
        Mode name (subset of :data:`CONTROL_MODES`, at least one) -> gain ``(m, n)``, in input
        units per state unit.
    state_names, state_units : tuple of str, length n
        The state the gains act on (see :data:`STATE_VOCABULARY`).
    gamma : dict
        Mode name -> achieved H-infinity bound gamma (> 0, finite) for each mode in ``K``.
    vehicle_name, vehicle_digest : str
        The vehicle the design was made for (:meth:`his.params.VehicleParams.digest`).
    P : ndarray, shape (n, n), optional
        Common Lyapunov matrix (symmetric positive definite) certifying every mode and blend.
    u_max : ndarray, shape (m,), optional
        Saturation limit of each input (> 0), in the input units.
    input_names, input_units : tuple of str, optional
        Default: :data:`ARCHITECTURE_INPUTS` of the architecture; must match it.
    created : dict, optional
        Creation info (``utc``, ``by``, ``his_version``, ``note``); filled in by
        :func:`save_gains` when missing.
    info : dict, optional
        Free JSON-serialisable design information (weights, solver, solve time, ...).

    Raises
    ------
    GainsError
        On an unknown architecture or mode, wrong shapes, NaN/inf, a non-positive gamma, or a
        P that is not symmetric positive definite.
    """

    architecture: str
    K: dict
    state_names: tuple
    state_units: tuple
    gamma: dict
    vehicle_name: str
    vehicle_digest: str
    P: np.ndarray = None
    u_max: np.ndarray = None
    input_names: tuple = None
    input_units: tuple = None
    created: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)

    def __post_init__(self):
        set_ = object.__setattr__
        if self.architecture not in ARCHITECTURES:
            raise GainsError(
                f'architecture {self.architecture!r} unknown; expected one of {ARCHITECTURES}')
        names, units = ARCHITECTURE_INPUTS[self.architecture]
        for attr, default in (('input_names', names), ('input_units', units)):
            value = tuple(getattr(self, attr) or default)
            if value != default:
                raise GainsError(
                    f'{attr} {value} do not match architecture {self.architecture!r}; '
                    f'expected {default}')
            set_(self, attr, value)
        state_names = tuple(str(s) for s in self.state_names)
        state_units = tuple(str(s) for s in self.state_units)
        n, m = len(state_names), len(names)
        if n == 0 or len(set(state_names)) != n:
            raise GainsError(f'state_names {state_names} must be non-empty and unique')
        if len(state_units) != n:
            raise GainsError(
                f'state_units has {len(state_units)} entries; expected {n} (one per state)')
        for name, unit in zip(state_names, state_units, strict=True):
            if name in STATE_VOCABULARY and STATE_VOCABULARY[name] != unit:
                raise GainsError(
                    f'state {name!r} has unit {unit!r}; expected {STATE_VOCABULARY[name]!r}')
        set_(self, 'state_names', state_names)
        set_(self, 'state_units', state_units)
        if not isinstance(self.K, dict) or not self.K:
            raise GainsError(f'K must be a non-empty dict mode -> (m, n) with modes in '
                             f'{CONTROL_MODES}')
        unknown = set(self.K) - set(CONTROL_MODES)
        if unknown:
            raise GainsError(f'unknown mode(s) {sorted(unknown)} in K; expected {CONTROL_MODES}')
        K = {mode: _as_matrix(self.K[mode], f'K[{mode!r}]', (m, n))
             for mode in CONTROL_MODES if mode in self.K}
        set_(self, 'K', K)
        if not isinstance(self.gamma, dict) or set(self.gamma) != set(K):
            got = sorted(self.gamma) if isinstance(self.gamma, dict) else self.gamma
            raise GainsError(f'gamma must give one value per mode of K {list(K)}; got {got}')
        gamma = {}
        for mode in K:
            g = float(self.gamma[mode])
            if not np.isfinite(g) or g <= 0:
                raise GainsError(f'gamma[{mode!r}] = {g!r}; expected a finite value > 0')
            gamma[mode] = g
        set_(self, 'gamma', gamma)
        if self.P is not None:
            P = _as_matrix(self.P, 'P', (n, n))
            scale = max(1.0, float(np.max(np.abs(P))))
            if np.max(np.abs(P - P.T)) > 1e-9 * scale:
                raise GainsError('P is not symmetric')
            if np.min(np.linalg.eigvalsh(P)) <= 0:
                raise GainsError('P is not positive definite (common Lyapunov certificate)')
            set_(self, 'P', P)
        if self.u_max is not None:
            u_max = np.array(self.u_max, dtype=float).reshape(-1)
            if u_max.shape != (m,) or not np.all(np.isfinite(u_max)) or np.any(u_max <= 0):
                raise GainsError(f'u_max = {self.u_max!r}; expected {m} finite values > 0')
            u_max.setflags(write=False)
            set_(self, 'u_max', u_max)
        if not isinstance(self.vehicle_digest, str) or len(self.vehicle_digest) != 64:
            raise GainsError(f'vehicle_digest {self.vehicle_digest!r} is not a SHA-256 hex digest')
        stack = np.zeros((len(CONTROL_MODES), m, n))
        for i, mode in enumerate(CONTROL_MODES):
            if mode in K:
                stack[i] = K[mode]
        stack.setflags(write=False)
        set_(self, '_stack', stack)          # (4, m, n), zeros for modes without a gain
        set_(self, 'created', dict(self.created or {}))
        set_(self, 'info', dict(self.info or {}))

    @property
    def n_states(self):
        return len(self.state_names)

    @property
    def n_inputs(self):
        return len(self.input_names)

    @property
    def modes(self):
        """Modes with a gain, in :data:`CONTROL_MODES` order."""
        return tuple(self.K)

    def eta_vector(self, eta):
        """Blend weights as a (4,) array in :data:`CONTROL_MODES` order.

        ``eta`` is a dict mode -> weight or a length-4 sequence. Weights must be finite,
        >= 0, and zero for modes without a gain; they are used as given (not normalised).
        """
        if isinstance(eta, dict):
            unknown = set(eta) - set(CONTROL_MODES)
            if unknown:
                raise GainsError(f'unknown mode(s) {sorted(unknown)} in eta')
            vec = np.array([float(eta.get(mode, 0.0)) for mode in CONTROL_MODES])
        else:
            vec = np.asarray(eta, dtype=float).reshape(-1)
            if vec.shape != (len(CONTROL_MODES),):
                raise GainsError(f'eta has shape {vec.shape}; expected (4,) in order '
                                 f'{CONTROL_MODES}')
        if not np.all(np.isfinite(vec)) or np.any(vec < 0):
            raise GainsError(f'eta = {vec.tolist()}; expected finite weights >= 0')
        for mode, w in zip(CONTROL_MODES, vec, strict=True):
            if w > 0 and mode not in self.K:
                raise GainsError(f'eta gives weight {w:g} to mode {mode!r}, which has no gain')
        return vec

    def blend(self, eta):
        """Blended gain ``K = sum_i eta_i K_i`` (eq 5.1), shape (m, n)."""
        key = (tuple(sorted(eta.items())) if isinstance(eta, dict)
               else tuple(np.asarray(eta, dtype=float).reshape(-1).tolist()))
        cached = self.__dict__.get('_blend_cache')
        if cached is not None and cached[0] == key:
            return cached[1]
        K = np.tensordot(self.eta_vector(eta), self._stack, axes=1)
        K.setflags(write=False)
        object.__setattr__(self, '_blend_cache', (key, K))   # the last blend (eta held)
        return K


def shipped_gains_path(architecture, vehicle=DEFAULT_VEHICLE):
    """Shipped gains file of an architecture and a vehicle (name or YAML path; its stem)
    in ``his/data/control``: ``gains_<architecture>_<vehicle>.npz``."""
    return (Path(his.__file__).parent / 'data' / 'control'
            / f'gains_{architecture}_{Path(str(vehicle)).stem}.npz')


def full_state(q, q_dot, z_g=None, z_g_dot=None, dp=0.0, dp_dot=0.0):
    """Full state (24,) in :data:`STATE_LAYOUT` order.

    Parameters
    ----------
    q, q_dot : array_like, shape (7,)
        7-DOF displacements [m, rad, rad, m x4] and rates (ISO signs).
    z_g, z_g_dot : array_like, shape (4,), optional
        Road elevations (m) and rates (m/s); zeros when None.
    dp, dp_dot : float
        Load pressure (Pa) and its rate (Pa/s) of the pressure control unit.
    """
    zeros = np.zeros(4)
    return np.concatenate([np.asarray(q, float).reshape(7), np.asarray(q_dot, float).reshape(7),
                           zeros if z_g is None else np.asarray(z_g, float).reshape(4),
                           zeros if z_g_dot is None else np.asarray(z_g_dot, float).reshape(4),
                           [float(dp), float(dp_dot)]])


def state_indices(gains):
    """Indices (n,) of the gains' states in the :func:`full_state` vector.

    Raises
    ------
    GainsError
        When a state is not in :data:`STATE_VOCABULARY`.
    """
    bad = unsupported_states(gains)
    if bad:
        raise GainsError(f'gains act on state(s) {list(bad)} that a node cannot build from a '
                         f'VehicleState; supported: {list(STATE_LAYOUT)}')
    return np.array([STATE_LAYOUT.index(s) for s in gains.state_names], dtype=int)


def state_feedback(gains, x, eta, scale=1.0):
    """Saturated switched state feedback ``u = scale * sat(-(sum_i eta_i K_i) x)`` (eq 5.1).

    Parameters
    ----------
    gains : ControllerGains
    x : array_like, shape (n,)
        State in ``gains.state_names`` order and units.
    eta : dict or array_like (4,)
        Blend weights (:meth:`ControllerGains.eta_vector`).
    scale : float
        Factor in [0, 1] applied after saturation (the supervisor's pressure ramp).

    Returns
    -------
    u : ndarray, shape (m,)
        Command in ``gains.input_units``; ``|u| <= u_max`` when the file has limits.
    saturated : bool
        True when an input was clipped.
    """
    x = np.asarray(x, dtype=float).reshape(-1)
    if x.shape != (gains.n_states,):
        raise GainsError(f'state has shape {x.shape}; expected ({gains.n_states},) = '
                         f'{gains.state_names}')
    if not 0.0 <= scale <= 1.0:          # NaN compares False (a numpy call cost more)
        raise GainsError(f'scale = {scale!r}; expected a value in [0, 1]')
    u = -(gains.blend(eta) @ x)
    saturated = False
    if gains.u_max is not None:          # np.clip, NaN kept, without its dispatch
        clipped = np.minimum(np.maximum(u, -gains.u_max), gains.u_max)
        saturated = bool((clipped != u).any())
        u = clipped
    return scale * u, saturated


def unsupported_states(gains):
    """State names of ``gains`` outside :data:`STATE_VOCABULARY` (empty tuple = all known)."""
    return tuple(s for s in gains.state_names if s not in STATE_VOCABULARY)


def _sha(arr):
    return hashlib.sha256(np.ascontiguousarray(arr, dtype='<f8').tobytes()).hexdigest()


def save_gains(path, gains):
    """Write ``gains`` to ``path`` (``.npz`` layout of the module docstring), atomically.

    Missing creation info (``utc``, ``his_version``) is filled in. Returns the path.
    """
    if not isinstance(gains, ControllerGains):
        raise GainsError(f'save_gains expects a ControllerGains, got {type(gains).__name__}')
    path = Path(path)
    arrays = {f'K_{mode}': np.asarray(k, dtype='<f8') for mode, k in gains.K.items()}
    if gains.P is not None:
        arrays['P'] = np.asarray(gains.P, dtype='<f8')
    if gains.u_max is not None:
        arrays['u_max'] = np.asarray(gains.u_max, dtype='<f8')
    created = {'utc': datetime.datetime.now(datetime.timezone.utc).isoformat(timespec='seconds'),
               'his_version': his.__version__, 'by': '', 'note': ''}
    created.update(gains.created)
    header = {
        'format': FORMAT_NAME, 'version': FORMAT_VERSION,
        'architecture': gains.architecture, 'modes': list(gains.K),
        'state_names': list(gains.state_names), 'state_units': list(gains.state_units),
        'input_names': list(gains.input_names), 'input_units': list(gains.input_units),
        'gamma': gains.gamma,
        'vehicle': {'name': gains.vehicle_name, 'digest': gains.vehicle_digest},
        'created': created, 'info': gains.info,
        'shapes': {k: list(a.shape) for k, a in arrays.items()},
        'sha256': {k: _sha(a) for k, a in arrays.items()},
    }
    try:
        blob = json.dumps(header, sort_keys=True, allow_nan=False).encode()
    except (TypeError, ValueError) as exc:
        raise GainsError(f'gains created/info are not JSON-serialisable: {exc}') from None
    buf = io.BytesIO()
    np.savez(buf, header=np.frombuffer(blob, dtype=np.uint8), **arrays)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f'.{path.name}.tmp{os.getpid()}')
    tmp.write_bytes(buf.getvalue())
    os.replace(tmp, path)
    return path


def _vehicle_digest(vehicle):
    if vehicle is None:
        return None, None
    if isinstance(vehicle, (str, os.PathLike)):
        vehicle = load_vehicle(vehicle)
    return vehicle.name, vehicle.digest()


def load_gains(path, vehicle=None, architecture=None):
    """Read and validate a gains file written by :func:`save_gains`.

    Parameters
    ----------
    path : str or Path
    vehicle : VehicleParams or str, optional
        When given (object, name or path), the file's vehicle digest must match it.
    architecture : str, optional
        When given, the file's architecture must equal it.

    Returns
    -------
    ControllerGains

    Raises
    ------
    GainsError
        Missing, truncated or corrupt file, unknown format or version, array checksum or
        shape mismatch, NaN, another vehicle or architecture.
    """
    path = Path(path)
    if not path.is_file():
        raise GainsError(f'gains file {str(path)!r} not found (write one with `his control '
                         f'design`)')
    try:
        with np.load(path, allow_pickle=False) as npz:
            data = {k: npz[k] for k in npz.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error, KeyError) as exc:
        raise GainsError(f'{path}: not a readable gains file (truncated or corrupt?): '
                         f'{exc}') from None
    if 'header' not in data:
        raise GainsError(f'{path}: no header; not a {FORMAT_NAME} file')
    try:
        blob = data.pop('header').astype(np.uint8).tobytes()
    except (ValueError, TypeError) as exc:       # not a byte array
        raise GainsError(f'{path}: corrupt header: {exc}') from None
    header = parse_json(blob, f'{path}: corrupt header', GainsError)
    fmt = header.get('format') if isinstance(header, dict) else None
    if fmt != FORMAT_NAME:
        raise GainsError(f'{path}: format {fmt!r}; expected {FORMAT_NAME!r}')
    if header.get('version') != FORMAT_VERSION:
        raise GainsError(f'{path}: format version {header.get("version")!r} not supported; '
                         f'expected {FORMAT_VERSION}')
    try:
        shapes, sums = header['shapes'], header['sha256']
        for key in set(shapes) | set(data):
            if key not in data or key not in shapes:
                raise GainsError(f'{path}: array {key!r} listed in the header but missing, or '
                                 f'present but not listed (corrupt file)')
            if list(data[key].shape) != list(shapes[key]):
                raise GainsError(f'{path}: array {key!r} has shape {data[key].shape}; header '
                                 f'says {tuple(shapes[key])}')
            if _sha(data[key]) != sums.get(key):
                raise GainsError(f'{path}: array {key!r} fails its checksum (corrupt file)')
        modes = list(header['modes'])
        if sorted(f'K_{m}' for m in modes) != sorted(k for k in data if k.startswith('K_')):
            raise GainsError(f'{path}: modes {modes} do not match the K_* arrays')
        gains = ControllerGains(
            architecture=header['architecture'],
            K={m: data[f'K_{m}'] for m in modes},
            state_names=tuple(header['state_names']), state_units=tuple(header['state_units']),
            input_names=tuple(header['input_names']), input_units=tuple(header['input_units']),
            gamma=dict(header['gamma']), P=data.get('P'), u_max=data.get('u_max'),
            vehicle_name=header['vehicle']['name'], vehicle_digest=header['vehicle']['digest'],
            created=header.get('created', {}), info=header.get('info', {}))
    except GainsError as exc:
        if str(exc).startswith(str(path)):
            raise
        raise GainsError(f'{path}: {exc}') from None
    except (KeyError, TypeError, AttributeError) as exc:
        raise GainsError(f'{path}: header is missing or has a malformed field {exc}') from None
    if architecture is not None and gains.architecture != architecture:
        raise GainsError(f'{path}: gains are for architecture {gains.architecture!r}; expected '
                         f'{architecture!r}')
    name, digest = _vehicle_digest(vehicle)
    if digest is not None and digest != gains.vehicle_digest:
        raise GainsError(
            f'{path}: gains were designed for vehicle {gains.vehicle_name!r} (digest '
            f'{gains.vehicle_digest[:12]}...), not for {name!r} (digest {digest[:12]}...); '
            f'rerun `his control design` for this vehicle')
    return gains
