"""Offline controller design: switched gains to a gains file, roll-plane H-infinity report.

``his control design`` calls :func:`design_gains` and writes the result with
:func:`his.control.gains.save_gains`; nodes only ever load such files.
"""

from pathlib import Path

import numpy as np

from his.control.gains import (
    ARCHITECTURES,
    STATE_Q_QDOT,
    STATE_VOCABULARY,
    ControllerGains,
    save_gains,
)
from his.control.roll_hinf import design_roll_hinf
from his.control.studies import deflection_bounded_design
from his.control.switched import SwitchedWeights, certify, design_switched
from his.errors import ParameterError
from his.hydraulics.pressure_unit import PressureLimits
from his.hydraulics.suspensions import ActiveHIS
from his.models import build_model
from his.params import load_vehicle
from his.params.vehicle import DEFAULT_VEHICLE

DATA_DIR = Path(__file__).resolve().parent.parent / 'data' / 'control'


def default_gains_path(architecture, vehicle_name=DEFAULT_VEHICLE):
    """Shipped gains file of an architecture (``his/data/control``)."""
    return DATA_DIR / f'gains_{architecture}_{vehicle_name}.npz'


#: Whether the deflection-bounded second stage is used by default, per architecture: on for
#: full_active (it keeps every gamma within 0.1 % and makes the Ch 5 bump deflection no
#: larger than passive); off for active_his, where it made the bump heave worse (docs/control.md).
DEFLECTION_BOUND_DEFAULT = {'active_his': False, 'full_active': True}


def design_gains(vehicle, architecture='active_his', solver='CLARABEL', weights=None,
                 deflection_bound=None):
    """Design the four mode gains of ``vehicle`` and wrap them as :class:`ControllerGains`.

    Parameters
    ----------
    vehicle : VehicleParams
        A full-car parameter set.
    architecture : {'active_his', 'full_active'}
    solver : {'CLARABEL', 'SCS'}
    weights : SwitchedWeights, optional
    deflection_bound : bool, optional
        Add the second design stage of
        :func:`his.control.studies.deflection_bounded_design` (least energy-to-peak bound on
        the strut deflections with every gamma within 0.1 % of its optimum); default
        :data:`DEFLECTION_BOUND_DEFAULT` of the architecture.

    Returns
    -------
    gains : ControllerGains
        ``u = -K x`` convention of the gains file (``K_file = -K_design``).
    design : SwitchedDesign
    certificate : dict
        :func:`his.control.switched.certify` result (also stored in ``gains.info``).
    """
    if architecture not in ARCHITECTURES:
        raise ParameterError(f'architecture {architecture!r} unknown; expected one of '
                             f'{ARCHITECTURES}')
    if vehicle.layout != 'full_car':
        raise ParameterError(f'vehicle {vehicle.name!r} has layout {vehicle.layout}; the '
                             'switched design needs a full_car parameter set')
    if deflection_bound is None:
        deflection_bound = DEFLECTION_BOUND_DEFAULT[architecture]
    if deflection_bound:
        gains, info = deflection_bounded_design(vehicle, architecture, solver=solver,
                                                weights=weights)
        gains.created['by'] = 'his control design'
        gains.info.update({'solver': solver, 'solve_time_s': round(info['solve_time'], 4),
                           'deflection_bound': info['bound'],
                           'deflection_bound_stage1': info['bound_opt'],
                           'gamma_stage1': info['gamma_opt']})
        return gains, None, info['certificate']
    model = build_model(vehicle)
    area = ActiveHIS().area
    design = design_switched(model, architecture, area=area, weights=weights, solver=solver)
    cert = certify(design)
    limits = PressureLimits()
    u_max = [limits.dp_max] if architecture == 'active_his' else [limits.dp_max * area] * 4
    w = design.weights
    gains = ControllerGains(
        architecture=architecture, K={m: -k for m, k in design.K.items()},
        state_names=STATE_Q_QDOT, state_units=tuple(STATE_VOCABULARY[s] for s in STATE_Q_QDOT),
        gamma=design.gamma, vehicle_name=vehicle.name, vehicle_digest=vehicle.digest(),
        P=design.P, u_max=np.array(u_max),
        created={'by': 'his control design'},
        info={'method': 'common-Lyapunov H-infinity state feedback (thesis Ch 5), '
                        'his.control.switched', 'solver': design.solver,
              'solve_time_s': round(design.solve_time, 4), 'piston_area_m2': area,
              'weights': {k: v for k, v in w.__dict__.items()},
              'certificate': cert})
    return gains, design, cert


def write_gains(vehicle, architecture, path=None, solver='CLARABEL', deflection_bound=None):
    """Design and save; returns (path, gains, certificate)."""
    gains, _, cert = design_gains(vehicle, architecture, solver=solver,
                                  deflection_bound=deflection_bound)
    path = Path(path) if path else default_gains_path(architecture, vehicle.name)
    save_gains(path, gains)
    return path, gains, cert


def roll_hinf_report(vehicle_name='roll_half_car_table4_1'):
    """γ and independent closed-loop norms of the §7.4.6 design, as a dict."""
    d = design_roll_hinf(build_model(load_vehicle(vehicle_name)), ActiveHIS().area)
    return {'vehicle': vehicle_name, 'gamma': d.gamma, 'norm_sweep': d.norm_sweep,
            'norm_control': d.norm_control, 'controller_order': int(d.K.nstates),
            'p_unit_pa': d.p_unit}


__all__ = ['SwitchedWeights', 'default_gains_path', 'design_gains', 'roll_hinf_report',
           'write_gains']
