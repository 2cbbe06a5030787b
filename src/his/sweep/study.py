"""Study files of ``his sweep``: the axes, the metrics, validation and the case list.

A study file (YAML) names the axes of a full-factorial sweep and the metrics::

    name: controller_robustness
    duration_s: 2.0              # s; each case runs min(duration_s, scenario duration)
    vehicles: [suv_table3_2]     # shipped names or paths of identified full_car files
    scenarios: all               # or a list of scenario names / paths
    architectures: all           # passive, anti_roll_bar, passive_his, active_his, full_active
    perturbations:               # the true car against the controller's model, one set each
      - {}                       # nominal
      - {mass_pct: 10}
      - {stiffness_pct: -20, damping_pct: 5}
    seeds: [0]                   # road seed of the scenarios that have one
    metrics: all                 # or a list of METRICS names

Every case is one (vehicle, scenario, architecture, perturbation, seed). A perturbation
changes the *plant's* car only; the MEM and the controller keep the nominal vehicle and its
shipped gains, so a perturbation is an error of the controller's model (thesis Ch 5 designs
the gains for the nominal car). :func:`load_study` checks the whole file before any case
runs and raises :class:`StudyError` naming the bad key or value.
"""

import hashlib
import itertools
import json
from dataclasses import dataclass, field
from pathlib import Path

import his
from his.errors import ParameterError
from his.params import load_vehicle
from his.yamlio import load_yaml

ARCHITECTURES = ('passive', 'anti_roll_bar', 'passive_his', 'active_his', 'full_active')

#: Perturbation key -> (vehicle parameters it scales, lowest and highest allowed %).
#: ``mass_pct`` scales the sprung mass and its inertias together (a uniformly loaded body).
#: ``cg_height_pct`` scales h_s, the CG height above the roll axis.
PERTURBATIONS = {
    'mass_pct': (('m_s', 'I_xx', 'I_yy', 'I_zz', 'I_xz'), -50.0, 100.0),
    'cg_height_pct': (('h_s',), -50.0, 100.0),
    'stiffness_pct': (('k_s',), -50.0, 50.0),
    'damping_pct': (('c_s',), -50.0, 50.0),
    'tyre_stiffness_pct': (('k_t',), -50.0, 50.0),
}

#: Perturbations of the issue that the offline closed loop cannot apply yet (no hook for the
#: servo valve's rated flow or for measurement noise): rejected with this reason.
UNSUPPORTED = {
    'valve_flow_limit_pct': 'the offline closed loop has no rated-flow parameter '
                            '(ActuatorModel takes flow_limited only)',
    'sensor_noise': 'the offline closed loop feeds the MEM and the controller the true state',
}

#: Metric name -> (description, SI unit).
METRICS = {
    'roll_peak': ('peak body roll', 'rad'),
    'roll_rms': ('RMS body roll', 'rad'),
    'pitch_peak': ('peak body pitch', 'rad'),
    'pitch_rms': ('RMS body pitch', 'rad'),
    'heave_acc_peak': ('peak heave acceleration', 'm/s^2'),
    'heave_acc_rms': ('RMS heave acceleration', 'm/s^2'),
    'tyre_load_peak': ('peak tyre dynamic load', 'N'),
    'tyre_load_rms': ('RMS tyre dynamic load', 'N'),
    'deflection_peak': ('peak suspension deflection', 'm'),
    'deflection_rms': ('RMS suspension deflection', 'm'),
    'control_energy': ('control energy (positive actuator work)', 'J'),
    'peak_power': ('peak hydraulic power', 'W'),
    'time_passive': ('time in the passive valve configuration', 's'),
    'time_bounce': ('time in the bounce configuration', 's'),
    'time_pitch': ('time in the pitch configuration', 's'),
    'time_roll': ('time in the roll configuration', 's'),
    'time_articulation': ('time in the articulation configuration', 's'),
    'time_locked': ('time in the locked configuration', 's'),
    'flow_demand_peak': ('peak strut flow demand on the servo valve / its rated flow', '-'),
    'time_flow_saturated': ('time in an active configuration above the rated valve flow',
                            's'),
    'servo_pressure_peak': ('peak servo load pressure', 'Pa'),
    'command_pressure_peak': ('peak commanded servo pressure', 'Pa'),
}

TOP_KEYS = {'name', 'description', 'duration_s', 'dt_s', 'vehicles', 'scenarios',
            'architectures', 'perturbations', 'seeds', 'metrics'}


class StudyError(ParameterError):
    """A study file is malformed or names an unknown axis value or metric."""


@dataclass(frozen=True)
class Study:
    """A checked study: the axes and the metrics (module docstring)."""

    name: str
    duration_s: float
    dt_s: float
    vehicles: tuple
    scenarios: tuple
    architectures: tuple
    perturbations: tuple
    seeds: tuple
    metrics: tuple
    origin: str = ''
    description: str = field(default='', repr=False)

    def cases(self):
        """All cases (dicts, JSON-serialisable), perturbation-major.

        The first perturbation (usually the nominal car) over every vehicle, scenario and
        architecture comes first, so a study stopped early holds whole comparisons.
        """
        out = []
        for p, seed, v, s, a in itertools.product(self.perturbations, self.seeds,
                                                  self.vehicles, self.scenarios,
                                                  self.architectures):
            out.append({'vehicle': v, 'scenario': s, 'architecture': a,
                        'perturbation': dict(p), 'seed': int(seed),
                        'duration_s': self.duration_s, 'dt_s': self.dt_s})
        return out


def perturbation_label(p):
    """A short label of a perturbation set: ``nominal`` or ``mass+10,stiffness-20``."""
    if not p:
        return 'nominal'
    return ','.join(f'{k.removesuffix("_pct")}{v:+g}' for k, v in sorted(p.items()))


def case_key(case, code_version):
    """The case's identity: SHA-256 (hex, 24 chars) of the case and the code version."""
    blob = json.dumps({'case': case, 'code': code_version}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:24]


def code_version():
    """SHA-256 (16 hex) of the ``his`` package sources and data: a case's code identity.

    A change of any module or data file of :mod:`his` gives new keys, so a rerun after a code
    change computes the cases again instead of mixing old and new results.
    """
    root = Path(his.__file__).parent
    h = hashlib.sha256()
    for path in sorted(root.rglob('*')):
        if path.is_file() and path.suffix in ('.py', '.yaml', '.npz', '.json', '.c'):
            h.update(str(path.relative_to(root)).encode())
            h.update(path.read_bytes())
    return h.hexdigest()[:16]


def _list(doc, key, allowed, origin):
    val = doc.get(key, 'all')
    if val == 'all':
        return tuple(allowed)
    if isinstance(val, str):
        val = [val]
    if not isinstance(val, list) or not val:
        raise StudyError(f'{origin}: {key} must be "all" or a non-empty list')
    bad = [x for x in val if x not in allowed]
    if bad:
        raise StudyError(f'{origin}: {key} {bad} unknown; expected some of {list(allowed)}')
    return tuple(dict.fromkeys(val))


def _scenarios(doc, origin):
    from his.scenarios import load_scenario
    from his.scenarios.library import list_scenarios
    val = doc.get('scenarios', 'all')
    if val == 'all':
        return tuple(n for n in list_scenarios() if '{' not in n)
    if isinstance(val, str):
        val = [val]
    if not isinstance(val, list) or not val:
        raise StudyError(f'{origin}: scenarios must be "all" or a non-empty list')
    for name in val:
        try:
            load_scenario(name)
        except ParameterError as exc:
            raise StudyError(f'{origin}: scenarios: {exc}') from None
    return tuple(dict.fromkeys(str(n) for n in val))


def _vehicles(doc, origin):
    val = doc.get('vehicles', ['suv_table3_2'])
    if isinstance(val, str):
        val = [val]
    if not isinstance(val, list) or not val:
        raise StudyError(f'{origin}: vehicles must be a non-empty list')
    for name in val:
        try:
            v = load_vehicle(name)
        except ParameterError as exc:
            raise StudyError(f'{origin}: vehicles: {exc}') from None
        if v.layout != 'full_car':
            raise StudyError(f'{origin}: vehicle {name!r} has layout {v.layout!r}; the 10-DOF '
                             'closed loop needs a full_car set')
    return tuple(dict.fromkeys(str(n) for n in val))


def _perturbations(doc, origin):
    val = doc.get('perturbations', [{}])
    if not isinstance(val, list) or not val:
        raise StudyError(f'{origin}: perturbations must be a non-empty list of mappings')
    out = []
    for i, p in enumerate(val):
        p = {} if p is None else p
        if not isinstance(p, dict):
            raise StudyError(f'{origin}: perturbations[{i}] must be a mapping, got {p!r}')
        for key, x in p.items():
            if key in UNSUPPORTED:
                raise StudyError(f'{origin}: perturbations[{i}].{key} is not supported: '
                                 f'{UNSUPPORTED[key]}')
            if key not in PERTURBATIONS:
                raise StudyError(f'{origin}: perturbations[{i}].{key} unknown; expected one '
                                 f'of {sorted(PERTURBATIONS)}')
            _, lo, hi = PERTURBATIONS[key]
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not lo <= x <= hi:
                raise StudyError(f'{origin}: perturbations[{i}].{key} = {x!r} % out of the '
                                 f'physical range [{lo:g}, {hi:g}] %')
        norm = {k: float(x) for k, x in sorted(p.items()) if x != 0}
        if norm not in out:
            out.append(norm)
    return tuple(out)


def _number(doc, key, default, lo, hi, origin):
    x = doc.get(key, default)
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not lo <= x <= hi:
        raise StudyError(f'{origin}: {key} = {x!r} out of range [{lo:g}, {hi:g}]')
    return float(x)


def study_from_mapping(doc, origin='<mapping>'):
    """Check a parsed study document; returns a :class:`Study` (raises StudyError)."""
    if not isinstance(doc, dict):
        raise StudyError(f'{origin}: a study file is a mapping (keys {sorted(TOP_KEYS)})')
    unknown = set(doc) - TOP_KEYS
    if unknown:
        raise StudyError(f'{origin}: unknown key(s) {sorted(unknown)}; expected some of '
                         f'{sorted(TOP_KEYS)}')
    seeds = doc.get('seeds', [0])
    seeds = [seeds] if isinstance(seeds, int) and not isinstance(seeds, bool) else seeds
    if not isinstance(seeds, list) or not seeds or any(
            isinstance(s, bool) or not isinstance(s, int) or s < 0 for s in seeds):
        raise StudyError(f'{origin}: seeds must be a non-empty list of integers >= 0')
    return Study(
        name=str(doc.get('name', Path(origin).stem)),
        description=str(doc.get('description', '')),
        duration_s=_number(doc, 'duration_s', 2.0, 0.01, 600.0, origin),
        dt_s=_number(doc, 'dt_s', 0.001, 1e-4, 0.01, origin),
        vehicles=_vehicles(doc, origin), scenarios=_scenarios(doc, origin),
        architectures=_list(doc, 'architectures', ARCHITECTURES, origin),
        perturbations=_perturbations(doc, origin), seeds=tuple(dict.fromkeys(seeds)),
        metrics=_list(doc, 'metrics', tuple(METRICS), origin), origin=origin)


def load_study(path):
    """Load and check a study file (YAML); raises :class:`StudyError` before any case runs."""
    path = Path(path)
    if not path.is_file():
        raise StudyError(f'study file {str(path)!r} not found')
    doc = load_yaml(path, StudyError, 'study file')   # strict: his.yamlio
    return study_from_mapping(doc, origin=str(path))
