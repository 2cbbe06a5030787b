"""Shared physics invariants, run on every vehicle model (one suite, many models).

Each model is wrapped in an adapter (below) that runs it from an initial displacement or
on a road and reports its body-wheel coordinates, its mechanical energy and the power its
dampers dissipate. To add a model (issue 5: interconnected suspensions), write an adapter
and add it to ``MODELS`` (and to ``FULL_CARS`` if it has the 7-DOF body-wheel state).

Invariants (references: Lagrange's equations for a system with Rayleigh dissipation, e.g.
Meirovitch, Elements of Vibration Analysis, 1986, ch. 6; thesis eqs 3.4-3.8, 4.1, 7.5):

1. free vibration, no damping: the mechanical energy is conserved;
2. free vibration, damped: the energy never increases and its loss equals the work done by
   the dampers, ``E(0) - E(t) = int_0^t c_s s_dot^2 dt``;
3. left-right symmetry: mirrored inputs give the mirrored response;
4. the linear models agree with each other (7-DOF on a symmetric road == pitch half car of
   half the vehicle; 7-DOF of a front/rear-symmetric car on a roll road == roll half car)
   and every full-car model agrees with the linear 7-DOF for small motions.
"""

import numpy as np
import pytest

from his.models.car10dof import Car10DOF
from his.models.linear import full_car_7dof, pitch_half_car, roll_half_car
from his.params import load_vehicle, vehicle_from_mapping
from his.sim.car10dof_sim import Car10DOFSim
from his.sim.plant import LinearPlant

SUV = load_vehicle('suv_table3_2')
UNITS = {'m_s': 'kg', 'm_u': 'kg', 'I_xx': 'kg*m^2', 'I_yy': 'kg*m^2', 'l_f': 'm', 'l_r': 'm',
         't': 'm', 'k_s': 'N/m', 'c_s': 'N*s/m', 'k_t': 'N/m', 'k_tr': 'N*m/rad'}
MIRROR_7 = (np.array([0, 1, 2, 4, 3, 6, 5]), np.array([1, 1, -1, 1, 1, 1, 1.0]))


def _half_car(layout, **values):
    params = {k: {'value': (v.tolist() if isinstance(v, np.ndarray) else v), 'unit': UNITS[k]}
              for k, v in values.items()}
    return vehicle_from_mapping({'name': f'half_of_suv_{layout}', 'source': 'test',
                                 'layout': layout, 'parameters': params})


def _undamped(vehicle):
    return vehicle.with_values(c_s=np.zeros(vehicle.n_wheels))


def _bump(wheels, n, height=0.005, width=0.5, t0=0.1, speed=10.0, lag=None):
    """Time road: eq 3.17 bump under ``wheels`` (indices), wheel i delayed by lag[i] s."""
    lag = np.zeros(n) if lag is None else np.asarray(lag)
    mask = np.zeros(n)
    mask[list(wheels)] = 1.0

    def road(t):
        x = speed * (t - t0 - lag)
        inside = (x >= 0) & (x <= width)
        arg = 2 * np.pi * x / width
        z = np.where(inside, 0.5 * height * (1 - np.cos(arg)), 0.0) * mask
        zd = np.where(inside, np.pi * height / width * np.sin(arg) * speed, 0.0) * mask
        return z, zd
    return road


class Run:
    def __init__(self, t, q, energy, power):
        self.t, self.q, self.energy, self.power = t, q, energy, power

    def dissipated(self):
        """Cumulative damper work (J), trapezoidal."""
        p = self.power
        return np.concatenate([[0.0], np.cumsum(0.5 * (p[1:] + p[:-1]) * np.diff(self.t))])


class LinearAdapter:
    """A linear model ``M q'' + C q' + K q = F x_g`` stepped by :class:`LinearPlant`."""

    def __init__(self, build, vehicle, mirror=None, ident=''):
        self.build, self.vehicle, self.mirror, self.ident = build, vehicle, mirror, ident
        self.model = build(vehicle)
        self.n_wheels = self.model.n_wheels

    def with_vehicle(self, vehicle):
        return LinearAdapter(self.build, vehicle, self.mirror, self.ident)

    def run(self, road=None, q0=None, duration=1.0, dt=1e-3):
        m = self.model
        road = road or (lambda t: (np.zeros(m.n_wheels), np.zeros(m.n_wheels)))
        x0 = None if q0 is None else np.concatenate([q0, np.zeros(m.n)])
        p = LinearPlant(m, road, dt, x0)
        steps = int(round(duration / dt))
        samples = [p.sample()] + [p.step() for _ in range(steps)]
        X = np.array([s.X for s in samples])
        zg = np.array([s.z_g for s in samples])
        kin, pot = m.mechanical_energy(X, zg)
        qd = X[:, m.n:]
        power = np.einsum('ni,ij,nj->n', qd, m.C, qd)
        return Run(np.array([s.t for s in samples]), X[:, :m.n], kin + pot, power)

    def q0(self):
        """A free-vibration start: body and wheels displaced by a few mm / mrad."""
        return 0.01 * np.linspace(1.0, 0.3, self.model.n) * np.tile([1, -1], self.model.n)[
            :self.model.n]


class Car10Adapter:
    """The nonlinear 10-DOF car; coordinates are its 7-DOF body-wheel state q7."""

    ident = 'car10dof'
    n_wheels = 4
    mirror = MIRROR_7

    def __init__(self, vehicle, speed=0.0, driver=None):
        self.vehicle, self.speed, self.driver = vehicle, speed, driver
        self.car = Car10DOF(vehicle)

    def with_vehicle(self, vehicle):
        return Car10Adapter(vehicle, self.speed, self.driver)

    def run(self, road=None, q0=None, duration=1.0, dt=1e-3, driver=None):
        car = self.car
        road = road or (lambda t: (np.zeros(4), np.zeros(4)))
        x0 = car.initial_state(self.speed)
        if q0 is not None:
            x0[6:13] = q0
        sim = Car10DOFSim(car, road, driver or self.driver, speed=self.speed, dt=dt, x0=x0)
        steps = int(round(duration / dt))
        xs, zg = [sim.x.copy()], [sim.sample().z_g]
        for _ in range(steps):
            s = sim.step()
            xs.append(s.x)
            zg.append(s.z_g)
        x = np.array(xs)
        energy = car.energy(x, np.array(zg))
        return Run(np.arange(steps + 1) * dt, x[:, 6:13], energy, car.damper_power(x)), x

    def q0(self):
        return np.array([0.02, 0.01, -0.01, 0.004, -0.003, 0.002, -0.001])


def _run(adapter, **kw):
    out = adapter.run(**kw)
    return out[0] if isinstance(out, tuple) else out


MODELS = {
    '7dof': LinearAdapter(full_car_7dof, SUV, MIRROR_7, '7dof'),
    'pitch_half_car': LinearAdapter(pitch_half_car, load_vehicle('pitch_half_car_table4_1'),
                                    None, 'pitch_half_car'),
    'roll_half_car': LinearAdapter(roll_half_car, load_vehicle('roll_half_car_table4_1'),
                                   (np.array([0, 1, 3, 2]), np.array([1, -1, 1, 1.0])),
                                   'roll_half_car'),
    'roll_half_car_anti_roll': LinearAdapter(roll_half_car, load_vehicle(
        'ford_territory_table7_1'), (np.array([0, 1, 3, 2]), np.array([1, -1, 1, 1.0])),
        'roll_half_car_k_tr'),
    # I_xz = 0: the 10-DOF energy is then exchanged only with the suspension; with I_xz > 0
    # roll drives yaw, the tyres slip and dissipate too (checked separately below)
    'car10dof': Car10Adapter(SUV.with_values(I_xz=0.0)),
}
FULL_CARS = ('car10dof',)
MIRRORABLE = [k for k, a in MODELS.items() if a.mirror is not None]


@pytest.mark.parametrize('name', MODELS)
def test_energy_conserved_without_damping(name):
    """Undamped: E(t) = E(0) up to the RK4 error, which is O(h^6 omega^6) per second for
    an oscillator (classical RK4 loses ~(h omega)^6 / 72 of the energy per step): tiny at
    h = 1 ms, and 2^6 = 64 times smaller at h = 0.5 ms. A model error would not shrink."""
    a = MODELS[name]
    a = a.with_vehicle(_undamped(a.vehicle))
    drift = []
    for dt in (1e-3, 5e-4):
        run = _run(a, q0=a.q0(), duration=0.5, dt=dt)
        e0 = run.energy[0]
        assert e0 > 1.0                                  # a real excitation (J)
        assert np.all(run.power == 0.0)
        drift.append(np.abs(run.energy - e0).max() / e0)
    assert drift[0] <= 1e-5
    assert drift[1] <= drift[0] / 30


@pytest.mark.parametrize('name', MODELS)
def test_damped_energy_decays_by_the_damper_work(name):
    a = MODELS[name]
    run = _run(a, q0=a.q0(), duration=1.0)
    e0 = run.energy[0]
    assert np.all(np.diff(run.energy) <= 1e-9 * e0)
    assert run.energy[-1] < 0.5 * e0                     # the dampers did something
    balance = e0 - run.energy - run.dissipated()
    assert np.abs(balance).max() <= 5e-4 * e0          # trapezoidal work at h = 1 ms


def test_car10dof_with_product_of_inertia_dissipates_no_less():
    """Default SUV (I_xz = 99 kg m^2): roll-yaw coupling makes the tyres slip; they can
    only take energy out (free vibration at rest, no drive)."""
    a = Car10Adapter(SUV)
    run = _run(a, q0=a.q0(), duration=1.0)
    e0 = run.energy[0]
    assert np.all(np.diff(run.energy) <= 1e-9 * e0)
    assert np.all(e0 - run.energy >= run.dissipated() - 5e-4 * e0)


@pytest.mark.parametrize('name', MIRRORABLE)
def test_left_right_mirror_symmetry(name):
    a = MODELS[name]
    n = a.n_wheels
    left = [i for i in range(n) if i % 2 == 0]          # FL, RL (or L for half cars)
    right = [i + 1 for i in left]
    lag = None if n == 2 else np.array([0.0, 0.0, 0.279, 0.279])
    perm, sign = a.mirror
    kw = dict(duration=0.8)
    if isinstance(a, Car10Adapter):
        a = Car10Adapter(SUV, speed=10.0)
        kw.update(dt=2e-3)
        steer = 0.5

        ra, xa = a.run(road=_bump(left, n, lag=lag), driver=lambda t: (steer * min(t, 1), 0.0),
                       **kw)
        rb, xb = a.run(road=_bump(right, n, lag=lag),
                       driver=lambda t: (-steer * min(t, 1), 0.0), **kw)
        # planar states: X, v_x even; Y, psi, v_y, r odd
        np.testing.assert_allclose(xb[:, [0, 3]], xa[:, [0, 3]], atol=1e-9)
        np.testing.assert_allclose(xb[:, [1, 2, 4, 5]], -xa[:, [1, 2, 4, 5]], atol=1e-9)
        assert np.abs(xa[:, 5]).max() > 0.05             # it did turn (rad/s)
    else:
        ra = _run(a, road=_bump(left, n, lag=lag), **kw)
        rb = _run(a, road=_bump(right, n, lag=lag), **kw)
    np.testing.assert_allclose(rb.q, ra.q[:, perm] * sign, atol=1e-9 * np.abs(ra.q).max())
    assert np.abs(ra.q[:, 2 if n == 4 else 1]).max() > 1e-4   # roll was excited


def test_7dof_symmetric_road_is_pitch_half_car():
    """Left = right road: the 7-DOF's (z_s, theta, z_u front, z_u rear) are those of the
    pitch half car of half the vehicle (eq 4.1 vs eqs 3.4-3.8)."""
    v = SUV
    half = _half_car('pitch_half_car', m_s=v['m_s'] / 2, I_yy=v['I_yy'] / 2, l_f=v['l_f'],
                     l_r=v['l_r'], m_u=v['m_u'][[0, 2]], k_s=v['k_s'][[0, 2]],
                     c_s=v['c_s'][[0, 2]], k_t=v['k_t'][[0, 2]])
    lag = (v['l_f'] + v['l_r']) / 10.0
    full = _run(MODELS['7dof'], road=_bump([0, 1, 2, 3], 4, lag=[0, 0, lag, lag]),
                duration=1.0)
    pitch = _run(LinearAdapter(pitch_half_car, half), road=_bump([0, 1], 2, lag=[0, lag]),
                 duration=1.0)
    np.testing.assert_allclose(full.q[:, [0, 1, 3, 5]], pitch.q,
                               atol=1e-9 * np.abs(pitch.q).max())
    np.testing.assert_allclose(full.q[:, 2], 0.0, atol=1e-15)
    np.testing.assert_allclose(full.energy, 2 * pitch.energy, rtol=1e-9, atol=1e-12)


def test_7dof_front_rear_symmetric_car_is_roll_half_car():
    """A car with identical axles (l_f = l_r, equal corners) on a road that is the same
    front and rear: the 7-DOF's (z_s, phi, z_u FL, z_u FR) are the roll half car's (eq 7.5
    without k_tr) with half the mass and roll inertia."""
    v = SUV.with_values(l_r=SUV['l_f'], t_r=SUV['t_f'], k_s=np.full(4, 43250.0))
    half = _half_car('roll_half_car', m_s=v['m_s'] / 2, I_xx=v['I_xx'] / 2, t=v['t_f'],
                     m_u=v['m_u'][:2], k_s=v['k_s'][:2], c_s=v['c_s'][:2], k_t=v['k_t'][:2])
    full = _run(LinearAdapter(full_car_7dof, v), road=_bump([0, 2], 4), duration=1.0)
    roll = _run(LinearAdapter(roll_half_car, half), road=_bump([0], 2), duration=1.0)
    np.testing.assert_allclose(full.q[:, [0, 2, 3, 4]], roll.q,
                               atol=1e-9 * np.abs(roll.q).max())
    np.testing.assert_allclose(full.q[:, 1], 0.0, atol=1e-12)


@pytest.mark.parametrize('name', FULL_CARS)
def test_full_car_agrees_with_linear_7dof_for_small_motions(name):
    """5 mm bump on both tracks at 10 m/s: q7 within 0.5 % of the linear 7-DOF's peaks."""
    speed = 10.0
    lag = np.array([0.0, 0.0, 0.279, 0.279])
    road = _bump([0, 1, 2, 3], 4, speed=speed, lag=lag)
    a = MODELS[name]
    if isinstance(a, Car10Adapter):
        a = Car10Adapter(SUV, speed=speed)
    run = _run(a, road=road, duration=1.2)
    lin = _run(MODELS['7dof'], road=road, duration=1.2)
    scale = np.abs(lin.q).max(axis=0)
    for i in (0, 1, 3, 4, 5, 6):
        assert np.abs(run.q[:, i] - lin.q[:, i]).max() <= 5e-3 * scale[i], i
    np.testing.assert_allclose(run.energy - run.energy[0] + lin.energy[0], lin.energy,
                               rtol=0, atol=0.01 * lin.energy.max())
