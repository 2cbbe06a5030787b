"""The node plants (his.sim.plants): built from plant_node's parameters, one interface.

Reference: the plant_node parameter contract (his_plant_node/parameters.py: duration < 0 is
the scenario's, 5 s without one; 0 unbounded) and the published circuit pressures
``p0 + (+dp/2, -dp/2)`` of docs/closed-loop-demo.md.
"""

import numpy as np
import pytest

from his.errors import ParameterError
from his.hydraulics.actuator import ActuatorModel
from his.sim.plants import (
    PLANT_DEFAULTS,
    Car10Plant,
    Linear7Plant,
    circuit_gauge_pressures,
    plant_from_params,
)

ROAD = {'road.type': 'flat', 'road.height_m': 0.1, 'road.width_m': 0.2,
        'road.speed_mps': 20 / 3.6, 'road.start_m': 1.0, 'road.track': 'both',
        'road.amplitude_m': [0.0] * 4, 'road.frequency_hz': 1.0, 'road.phase_rad': [0.0] * 4,
        'road.noise_std_m': 0.0, 'road.seed': 0}


def params(**kw):
    p = {'vehicle': 'suv_table3_2', 'model': '7dof', 'scenario': 'unnamed',
         'initial.mode': '', 'initial.amplitude': 0.01, **PLANT_DEFAULTS, **ROAD}
    p.update(kw)
    return p


def test_duration_rules_and_models():
    plant, what, vehicle, scenario, n = plant_from_params(params())
    assert isinstance(plant, Linear7Plant) and scenario is None and what == 'road flat'
    assert n == 5001                                        # 5 s at 1 ms without a scenario
    assert plant_from_params(params(duration_s=0.0))[4] is None            # unbounded
    assert plant_from_params(params(duration_s=0.25, dt_s=0.0005))[4] == 501
    car = plant_from_params(params(model='10dof', duration_s=0.1))[0]
    assert isinstance(car, Car10Plant) and car.model_id == '10dof'


@pytest.mark.parametrize('bad, match', [
    ({'vehicle': 'pitch_half_car_table4_1'}, 'full_car'),
    ({'road.amplitude_m': [0.0, 0.0]}, '4 values'),
    ({'suspension': 'passive_his'}, 'needs model 10dof'),
])
def test_bad_parameters_name_the_problem(bad, match):
    with pytest.raises(ParameterError, match=match):
        plant_from_params(params(**bad))


def test_circuit_gauge_pressures():
    plant = plant_from_params(params(model='10dof', duration_s=0.1))[0]
    assert circuit_gauge_pressures(plant) is None             # no passive HIS, no servo
    act = ActuatorModel('active_his', 'ideal')
    act.dp = 2e5
    np.testing.assert_array_equal(circuit_gauge_pressures(plant, act), [1e5, -1e5])
    his = plant_from_params(params(model='10dof', duration_s=0.1,
                                   suspension='passive_his'))[0]
    p0 = his.circuit_pressures()
    np.testing.assert_allclose(circuit_gauge_pressures(his, act), p0 + [1e5, -1e5], rtol=0)
    np.testing.assert_allclose(p0, PLANT_DEFAULTS['his_working_pressure_pa'], rtol=0.05)
