"""Scenarios as data: one YAML file per scenario in ``his/data/scenarios``.

A scenario file holds (SI units, units in the key names)::

    name: bump_20kmh
    description: ...
    source: thesis Section 3.6.2, Figure 3.3
    vehicle: suv_table3_2          # parameter set (his.params)
    speed_kmh: 20.0                # initial speed
    duration_s: 3.0
    dt_s: 0.001                    # default step
    road: {type: bump, height_m: 0.1, width_m: 0.2, start_m: 0.5, track: both}
    driver: null                   # or {type: fishhook | slalom | sine_steer | brake_steer, ...}
                                   # fishhook amplitude_deg: nhtsa = 6.5 delta_0.3g of the car
    mem: {alpha_J: 20.0, beta_J: 1000.0}
    analysis: {...}                # optional settings of the reproduction studies

``road`` is the mapping of :func:`his.road.road_from_config` (``speed_mps`` is filled in
from the scenario speed; an ISO 8608 road's ``length_m`` defaults to the distance the car
covers plus 20 m). ``driver`` is the mapping of :func:`his.manoeuvre.driver_from_config`.

Parametrised families are template files with a ``template`` block::

    template:
      pattern: 'iso8608_{road_class}_{speed_kmh}kmh'
      parameters: {road_class: '[A-H]', speed_kmh: '[0-9]+(?:\\.[0-9]+)?'}

and ``'${road_class}'`` / ``'${speed_kmh}'`` placeholders in the body; a value that is a
number is substituted as a float. The same file feeds ``his simulate``, the plant node
(``scenario:`` parameter) and the reproduction studies.
"""

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from his.errors import ParameterError
from his.manoeuvre import driver_from_config
from his.manoeuvre.calibrate import nhtsa_fishhook_amplitude
from his.models import build_model
from his.models.car10dof import Car10DOF
from his.params import VehicleParams, load_vehicle
from his.params.vehicle import DEFAULT_VEHICLE
from his.road import road_from_config
from his.yamlio import load_yaml, number

DATA_DIR = Path(__file__).resolve().parent.parent / 'data' / 'scenarios'
TOP_KEYS = {'name', 'description', 'source', 'vehicle', 'speed_kmh', 'duration_s', 'dt_s',
            'road', 'driver', 'mem', 'analysis', 'template'}
MODELS = ('10dof', '7dof')


@dataclass(frozen=True)
class Scenario:
    """A checked scenario definition.

    Attributes
    ----------
    name, description, source : str
    vehicle : str
        Vehicle parameter set name or path.
    speed : float
        Initial speed (m/s).
    duration : float
        Simulated time (s).
    dt : float
        Default step (s).
    road : dict
        Road mapping (``his.road.road_from_config``), speed filled in.
    driver : dict or None
        Driver mapping (``his.manoeuvre.driver_from_config``).
    mem : dict
        ``alpha_J``, ``beta_J`` of the MEM.
    analysis : dict
        Free settings read by the reproduction studies.
    """

    name: str
    description: str
    source: str
    vehicle: str
    speed: float
    duration: float
    dt: float
    road: dict = field(repr=False)
    driver: dict | None = field(repr=False)
    mem: dict = field(repr=False)
    analysis: dict = field(default_factory=dict, repr=False)

    @property
    def speed_kmh(self):
        return self.speed * 3.6

    def road_config(self, duration=None):
        """The road mapping with the speed and an ISO road's length filled in."""
        cfg = dict(self.road)
        cfg['speed_mps'] = self.speed
        if cfg.get('type') == 'iso8608' and 'length_m' not in cfg:
            cfg['length_m'] = self.speed * (duration or self.duration) + 20.0
        return cfg

    def build(self, vehicle=None, dt=None, model='10dof', duration=None):
        """The objects a simulation needs.

        Parameters
        ----------
        vehicle : VehicleParams or str, optional
            Default: the scenario's vehicle.
        dt : float, optional
            Step (s); default the scenario's.
        model : {'10dof', '7dof'}
            '10dof' gives a :class:`his.models.car10dof.Car10DOF`; '7dof' the linear
            7-DOF model (no driver allowed: it has no planar motion).
        duration : float, optional
            Simulated time (s); default the scenario's.

        Returns
        -------
        car, road, driver, speed (m/s), duration (s)
        """
        if model not in MODELS:
            raise ParameterError(f'scenario model {model!r} unknown; expected one of {MODELS}')
        vp = vehicle if isinstance(vehicle, VehicleParams) else load_vehicle(
            vehicle or self.vehicle)
        if vp.layout != 'full_car':
            raise ParameterError(f'scenario {self.name}: vehicle {vp.name!r} has layout '
                                 f'{vp.layout}; scenarios need a full_car parameter set')
        dt = self.dt if dt is None else float(dt)
        duration = self.duration if duration is None else float(duration)
        if not (np.isfinite(duration) and duration > 0):
            raise ParameterError(f'scenario duration_s = {duration!r} must be > 0 s')
        linear = build_model(vp)
        road = road_from_config(self.road_config(duration), linear, dt)
        if model == '7dof':
            if self.driver is not None and self.driver.get('type', 'none') != 'none':
                raise ParameterError(
                    f'scenario {self.name} has a {self.driver["type"]} driver: it needs '
                    f"model '10dof' (the 7-DOF model has no steering or braking)")
            return linear, road, None, self.speed, duration
        car = Car10DOF(vp)
        ratio = getattr(car, 'steering_ratio', None)
        driver_cfg = self.driver
        if driver_cfg is not None and driver_cfg.get('amplitude_deg') == 'nhtsa':
            driver_cfg = {**driver_cfg,
                          'amplitude_deg': float(np.degrees(nhtsa_fishhook_amplitude(car)))}
        driver = driver_from_config(driver_cfg, speed=self.speed,
                                    wheelbase=float(vp['l_f'] + vp['l_r']),
                                    steering_ratio=ratio)
        return car, road, driver, self.speed, duration


def _num(value, key, origin, lo, hi):
    v = number(value, f'{origin}: {key}', ParameterError, finite=False)
    if not (np.isfinite(v) and lo <= v <= hi):
        raise ParameterError(f'{origin}: {key} = {value!r} must be in [{lo}, {hi}]')
    return v


#: key endings that name a unit: the value is a number (or a symbolic word such as 'nhtsa')
_UNIT_SUFFIXES = ('_m', '_s', '_mps', '_hz', '_deg', '_rad', '_kmh', '_g', '_m3', '_deg_s')


def _no_disguised_numbers(section, where):
    """Refuse ``true`` and quoted numbers (``'1.1'``) under keys that name a unit."""
    for key, value in section.items():
        if isinstance(value, dict):
            _no_disguised_numbers(value, f'{where}.{key}')
            continue
        if not (isinstance(key, str) and key.endswith(_UNIT_SUFFIXES) or key == 'seed'):
            continue
        for item in value if isinstance(value, list) else [value]:
            if isinstance(item, bool) or (isinstance(item, str) and _is_number_text(item)):
                number(item, f'{where}.{key}', ParameterError)   # raises, naming the key


def _is_number_text(text):
    try:
        float(text)
    except ValueError:
        return False
    return True


def scenario_from_mapping(doc, origin='<mapping>'):
    """Check a parsed scenario document and return a :class:`Scenario`."""
    if not isinstance(doc, dict):
        raise ParameterError(f'{origin}: a scenario must be a mapping')
    unknown = sorted(set(doc) - TOP_KEYS)
    if unknown:
        raise ParameterError(f'{origin}: unknown key(s) {unknown}; expected {sorted(TOP_KEYS)}')
    for key in ('name', 'speed_kmh', 'duration_s', 'road'):
        if key not in doc:
            raise ParameterError(f'{origin}: missing key {key!r}')
    road = doc['road']
    if not isinstance(road, dict) or 'type' not in road:
        raise ParameterError(f'{origin}: road must be a mapping with a type')
    driver = doc.get('driver')
    if driver is not None and (not isinstance(driver, dict) or 'type' not in driver):
        raise ParameterError(f'{origin}: driver must be null or a mapping with a type')
    _no_disguised_numbers(road, f'{origin}: road')
    if driver is not None:
        _no_disguised_numbers(driver, f'{origin}: driver')
    mem = dict(doc.get('mem') or {})
    if set(mem) - {'alpha_J', 'beta_J'}:
        raise ParameterError(f'{origin}: mem takes alpha_J and beta_J, got {sorted(mem)}')
    return Scenario(
        name=str(doc['name']), description=str(doc.get('description', '')),
        source=str(doc.get('source', '')), vehicle=str(doc.get('vehicle', DEFAULT_VEHICLE)),
        speed=_num(doc['speed_kmh'], 'speed_kmh', origin, 0.1, 250.0) / 3.6,
        duration=_num(doc['duration_s'], 'duration_s', origin, 1e-3, 3600.0),
        dt=_num(doc.get('dt_s', 1e-3), 'dt_s', origin, 1e-5, 0.01),
        road=dict(road), driver=None if driver is None else dict(driver),
        mem={'alpha_J': _num(mem.get('alpha_J', 20.0), 'mem.alpha_J', origin, 1e-9, 1e12),
             'beta_J': _num(mem.get('beta_J', 1000.0), 'mem.beta_J', origin, 1e-9, 1e12)},
        analysis=dict(doc.get('analysis') or {}))


def _read(path):
    return load_yaml(path, ParameterError, 'scenario file')


def _templates():
    out = []
    for path in sorted(DATA_DIR.glob('*.yaml')):
        doc = _read(path)
        if isinstance(doc, dict) and 'template' in doc:
            out.append((path, doc))
    return out


def _template_regex(tpl):
    pattern, params = tpl['pattern'], tpl['parameters']
    regex, pos = '', 0
    for m in re.finditer(r'\{(\w+)\}', pattern):
        regex += re.escape(pattern[pos:m.start()]) + f'(?P<{m.group(1)}>{params[m.group(1)]})'
        pos = m.end()
    return re.compile(regex + re.escape(pattern[pos:]) + '$')


def _substitute(node, values):
    if isinstance(node, dict):
        return {k: _substitute(v, values) for k, v in node.items()}
    if isinstance(node, list):
        return [_substitute(v, values) for v in node]
    if isinstance(node, str):
        m = re.fullmatch(r'\$\{(\w+)\}', node)
        if m:
            return values[m.group(1)]
        return re.sub(r'\$\{(\w+)\}', lambda mm: str(values[mm.group(1)]), node)
    return node


def _expand(doc, values):
    typed = {}
    for key, val in values.items():
        try:
            typed[key] = float(val)
        except ValueError:
            typed[key] = val
    body = {k: v for k, v in doc.items() if k != 'template'}
    return _substitute(body, typed)


def list_scenarios():
    """Names of the shipped scenarios; template families appear as their pattern.

    Returns
    -------
    list of str
        e.g. ``['brake_steer_120kmh', ..., 'iso8608_{road_class}_{speed_kmh}kmh', ...]``.
    """
    names = []
    for path in sorted(DATA_DIR.glob('*.yaml')):
        doc = _read(path)
        names.append(doc['template']['pattern'] if 'template' in doc else path.stem)
    return sorted(names)


def load_scenario(name_or_path):
    """Load a scenario by shipped name (fixed or of a template family) or by YAML path.

    Raises
    ------
    ParameterError
        Unknown name, malformed file or an out-of-range value (the message names it).
    """
    if isinstance(name_or_path, Scenario):
        return name_or_path
    text = str(name_or_path)
    path = Path(text)
    if path.suffix in ('.yaml', '.yml') or path.is_file():
        if not path.is_file():
            raise ParameterError(f'scenario file {text!r} not found')
        doc = _read(path)
        if isinstance(doc, dict) and 'template' in doc:
            raise ParameterError(f'{path} is a template; load it by a name like '
                                 f'{doc["template"]["pattern"]!r}')
        return scenario_from_mapping(doc, origin=str(path))
    fixed = DATA_DIR / f'{text}.yaml'
    if fixed.is_file():
        doc = _read(fixed)
        if 'template' not in doc:
            return scenario_from_mapping(doc, origin=str(fixed))
    for tpath, doc in _templates():
        m = _template_regex(doc['template']).match(text)
        if m:
            body = _expand(doc, m.groupdict())
            body['name'] = text
            return scenario_from_mapping(body, origin=f'{tpath} ({text})')
    raise ParameterError(f'scenario {text!r} unknown; expected a YAML path or one of '
                         f'{list_scenarios()}')
