"""response_metrics against closed forms, and the perturbed vehicle."""

import numpy as np
import pytest

from his.sweep.case import perturbed_vehicle
from his.sweep.metrics import response_metrics


def test_metrics_of_a_sine_and_constant_power():
    dt, n = 1e-3, 2000
    t = np.arange(n) * dt
    q = np.zeros((n, 7))
    q[:, 2] = 0.02 * np.sin(2 * np.pi * 1.0 * t)      # 2 whole periods of roll
    acc = 3.0 * np.sin(2 * np.pi * 2.0 * t)
    fz = np.full((n, 4), 5000.0)
    fz[:, 0] += 400.0 * np.sin(2 * np.pi * t)
    defl = np.zeros((n, 4))
    defl[:, 3] = -0.01
    power = np.where(t < 1.0, 100.0, -50.0)              # W: only the positive work counts
    config = np.r_[np.zeros(500, int), np.full(1500, 3)]
    m = response_metrics(dt, q, acc, fz, defl, power, config)
    # peak = amplitude, RMS = amplitude / sqrt(2) over whole periods
    assert m['roll_peak'] == pytest.approx(0.02, rel=1e-4)
    assert m['roll_rms'] == pytest.approx(0.02 / np.sqrt(2), rel=1e-3)
    assert m['heave_acc_rms'] == pytest.approx(3.0 / np.sqrt(2), rel=1e-3)
    assert m['tyre_load_peak'] == pytest.approx(400.0, rel=1e-4)
    assert m['deflection_peak'] == pytest.approx(0.01)
    assert m['control_energy'] == pytest.approx(100.0 * 1.0, rel=1e-9)   # 100 W for 1 s
    assert m['peak_power'] == 100.0
    assert m['time_passive'] == pytest.approx(0.5) and m['time_roll'] == pytest.approx(1.5)
    assert m['time_bounce'] == 0.0


def test_perturbed_vehicle_scales_the_plant_car_only():
    from his.params import load_vehicle
    v = load_vehicle('suv_table3_2')
    p = perturbed_vehicle(v, {'mass_pct': 20.0, 'stiffness_pct': -10.0})
    assert p['m_s'] == pytest.approx(1.2 * v['m_s'])
    assert p['I_yy'] == pytest.approx(1.2 * v['I_yy'])
    np.testing.assert_allclose(p['k_s'], 0.9 * np.asarray(v['k_s']))
    np.testing.assert_allclose(p['c_s'], v['c_s'])
    assert perturbed_vehicle(v, {}) is v


def test_servo_flow_demand_against_the_pattern_flow():
    from his.sweep.metrics import servo_flow_metrics
    dt, n, a, qmax = 1e-3, 1000, 2e-3, 6e-4
    sd = np.zeros((n, 4))
    sd[:, :2] = 0.1          # front struts extend at 0.1 m/s, rear at rest
    config = np.r_[np.zeros(200, int), np.full(300, 2), np.full(500, 3)]   # passive/pitch/roll
    dp = np.linspace(0, 5e6, n)
    m = servo_flow_metrics(dt, sd, config, a, qmax, dp=dp, pressure=0.5 * dp)
    # pitch (1, 1, -1, -1): q = a (0.1 + 0.1) = 4e-4 m^3/s; roll (1, -1, 1, -1): q = 0;
    # passive: the servo is isolated and asks for nothing
    assert m['flow_demand_peak'] == pytest.approx(4e-4 / qmax)
    assert m['time_flow_saturated'] == 0.0
    assert m['servo_pressure_peak'] == 5e6 and m['command_pressure_peak'] == 2.5e6
    m = servo_flow_metrics(dt, 2 * sd, config, a, qmax)           # 8e-4 > 6e-4 in pitch
    assert m['flow_demand_peak'] == pytest.approx(8e-4 / qmax)
    assert m['time_flow_saturated'] == pytest.approx(300 * dt)
    assert np.isnan(m['servo_pressure_peak'])
    assert servo_flow_metrics(dt, 10 * sd, np.zeros(n, int), a, qmax)['flow_demand_peak'] == 0
    with pytest.raises(ValueError, match='strut_rate'):
        servo_flow_metrics(dt, sd[:, :3], config, a, qmax)
