"""Linear body-wheel vehicle models as M, C, K and as state space.

All three models are a rigid sprung mass on corner springs and dampers, each corner
over an unsprung mass on a tyre spring (thesis eqs 3.4-3.8, 4.1 and 7.5). They are
built by one function from the corner geometry, so they share conventions:

- ISO 8855 vehicle axes: x forward, y left, z up.
- Roll phi: right-hand about +x, positive = left side up.
- Pitch theta: right-hand about +y, positive = nose down. The thesis (eq 3.4) uses
  nose-up positive pitch; theta_thesis = -theta. Energies and frequencies do not depend
  on this choice; the theta entries of the mode shapes change sign.
- The sprung-mass displacement over corner i is ``z_s - x_i theta + y_i phi`` with the
  corner at (x_i, y_i) from the CG. For the full car this is eq 3.4 (with the pitch sign
  above), *not* the L matrix printed in eq 3.5, which contradicts eq 3.4 (its second row
  reads ``l_f l_f -l_r l_r`` and its columns mix the wheel orders); see docs/mem.md.
- Generalised coordinates: the body DOFs first (``z_s``, then ``theta`` and/or ``phi``),
  then the wheels' vertical displacements ``z_u1..``. Full-car wheel order: FL, FR, RL, RR.
  The thesis orders the half-car coordinates ``[theta, z_s, z_u1, z_u2]``; we keep z_s
  first for all models.
"""

from dataclasses import dataclass

import numpy as np

from his.errors import DimensionError, ParameterError
from his.params.vehicle import VehicleParams

MODEL_OF_LAYOUT = {'full_car': '7dof', 'pitch_half_car': 'pitch_half_car',
                   'roll_half_car': 'roll_half_car'}


@dataclass(frozen=True, eq=False)
class LinearVehicleModel:
    """``M q'' + C q' + K q = F_road x_g`` for a body on n_w corners.

    Attributes
    ----------
    name : str
        ``'7dof'``, ``'pitch_half_car'`` or ``'roll_half_car'``.
    params : VehicleParams
    body_dofs : tuple of str
        Body coordinates, a subset of ``('z_s', 'theta', 'phi')`` in that order.
    wheel_x, wheel_y : ndarray, shape (n_w,)
        Corner positions relative to the CG (m), x forward, y left.
    L : ndarray, shape (n_b, n_w)
        Corner map: corner displacements ``x_s = L.T @ x_m`` (eq 3.5 with the geometry of 3.4).
    M, C, K : ndarray, shape (n, n)
        Mass (kg, kg m^2), damping (N s/m ...) and stiffness (N/m ...) matrices, eq 3.6.
    F_road : ndarray, shape (n, n_w)
        Generalised force per metre of road elevation under each wheel (N/m): ``[0; K_t]``.
    K_s, C_s, K_t, M_u : ndarray, shape (n_w, n_w)
        Diagonal corner matrices of eq 3.6.
    K_extra : ndarray, shape (n, n)
        Stiffness beyond the corner springs, already included in K (the anti-roll
        torsional spring of the roll-plane car); zero otherwise.
    """

    name: str
    params: VehicleParams
    body_dofs: tuple
    wheel_x: np.ndarray
    wheel_y: np.ndarray
    L: np.ndarray
    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    F_road: np.ndarray
    K_s: np.ndarray
    C_s: np.ndarray
    K_t: np.ndarray
    M_u: np.ndarray
    K_extra: np.ndarray

    @property
    def n_body(self):
        return len(self.body_dofs)

    @property
    def n_wheels(self):
        return len(self.wheel_x)

    @property
    def n(self):
        """Number of degrees of freedom."""
        return self.n_body + self.n_wheels

    @property
    def dof_names(self):
        return tuple(self.body_dofs) + tuple(f'z_u{i + 1}' for i in range(self.n_wheels))

    def state_space(self):
        """State-space form ``X' = A X + B x_g`` of eq 3.8, with ``X = [q, q']``.

        Returns
        -------
        A : ndarray, shape (2n, 2n)
        B : ndarray, shape (2n, n_w)
            Input matrix of the road elevations (``M^-1 F_road`` in the lower block).
        """
        n = self.n
        minv = np.linalg.inv(self.M)
        a = np.zeros((2 * n, 2 * n))
        a[:n, n:] = np.eye(n)
        a[n:, :n] = -minv @ self.K
        a[n:, n:] = -minv @ self.C
        b = np.zeros((2 * n, self.n_wheels))
        b[n:] = minv @ self.F_road
        return a, b

    def static_road_response(self):
        """Static displacement per metre of road elevation, ``K^-1 F_road``, shape (n, n_w).

        For a road that is a rigid-body motion of the ground (a plane) the response is the
        same rigid motion of the whole car, with every spring unstretched.
        """
        return np.linalg.solve(self.K, self.F_road)

    def corner_deflection(self, q):
        """Suspension deflections ``L.T x_m - x_u`` (m), positive = extension.

        Parameters
        ----------
        q : array_like, shape (..., n)

        Returns
        -------
        ndarray, shape (..., n_w)
        """
        q = np.asarray(q, dtype=float)
        if q.shape[-1] != self.n:
            raise DimensionError(f'q must have {self.n} coordinates {self.dof_names}, '
                                 f'got shape {q.shape}')
        return q[..., :self.n_body] @ self.L - q[..., self.n_body:]

    def mechanical_energy(self, X, x_g=None):
        """Kinetic and spring energy of states, ``(0.5 q'^T M q', potential)`` (J).

        The potential energy is that of the suspension and tyre springs,
        ``0.5 sum k_s (L^T x_m - x_u)^2 + 0.5 sum k_t (x_u - x_g)^2`` plus that of
        ``K_extra`` (anti-roll spring).

        Parameters
        ----------
        X : array_like, shape (N, 2n) or (2n,)
        x_g : array_like, shape (N, n_w) or (n_w,), optional

        Returns
        -------
        kinetic, potential : ndarray, shape (N,) or ()
        """
        X = np.asarray(X, dtype=float)
        n = self.n
        q, qd = X[..., :n], X[..., n:]
        xg = np.zeros(X.shape[:-1] + (self.n_wheels,)) if x_g is None else np.asarray(x_g, float)
        kin = 0.5 * np.einsum('...i,ij,...j->...', qd, self.M, qd)
        s = self.corner_deflection(q)
        tyre = q[..., self.n_body:] - xg
        pot = 0.5 * (s ** 2 @ np.diag(self.K_s) + tyre ** 2 @ np.diag(self.K_t))
        pot = pot + 0.5 * np.einsum('...i,ij,...j->...', q, self.K_extra, q)
        return kin, pot


def _assemble(name, params, body_dofs, inertia, wheel_x, wheel_y, extra_stiffness=None):
    rows = {'z_s': np.ones_like(wheel_x), 'theta': -wheel_x, 'phi': wheel_y}
    L = np.array([rows[d] for d in body_dofs])
    n_b, n_w = L.shape
    n = n_b + n_w
    K_s, C_s = np.diag(params['k_s']), np.diag(params['c_s'])
    K_t, M_u = np.diag(params['k_t']), np.diag(params['m_u'])
    M = np.zeros((n, n))
    M[:n_b, :n_b] = np.diag(inertia)
    M[n_b:, n_b:] = M_u

    def coupling(Ks, Kt):
        mat = np.zeros((n, n))
        mat[:n_b, :n_b] = L @ Ks @ L.T
        mat[:n_b, n_b:] = -L @ Ks
        mat[n_b:, :n_b] = -Ks @ L.T
        mat[n_b:, n_b:] = Ks + Kt
        return mat

    K = coupling(K_s, K_t)
    C = coupling(C_s, np.zeros_like(C_s))
    K_extra = np.zeros((n, n)) if extra_stiffness is None else extra_stiffness
    K = K + K_extra
    F_road = np.zeros((n, n_w))
    F_road[n_b:] = K_t
    return LinearVehicleModel(name=name, params=params, body_dofs=tuple(body_dofs),
                              wheel_x=wheel_x, wheel_y=wheel_y, L=L, M=M, C=C, K=K,
                              F_road=F_road, K_s=K_s, C_s=C_s, K_t=K_t, M_u=M_u,
                              K_extra=K_extra)


def full_car_7dof(params):
    """7-DOF linear full car (thesis eqs 3.4-3.8). Wheels FL, FR, RL, RR."""
    lf, lr, tf, tr = params['l_f'], params['l_r'], params['t_f'], params['t_r']
    x = np.array([lf, lf, -lr, -lr])
    y = np.array([tf, -tf, tr, -tr])
    return _assemble('7dof', params, ('z_s', 'theta', 'phi'),
                     [params['m_s'], params['I_yy'], params['I_xx']], x, y)


def pitch_half_car(params):
    """4-DOF pitch-plane half car (thesis eq 4.1). Wheels front, rear."""
    x = np.array([params['l_f'], -params['l_r']])
    return _assemble('pitch_half_car', params, ('z_s', 'theta'),
                     [params['m_s'], params['I_yy']], x, np.zeros(2))


def roll_half_car(params):
    """4-DOF roll-plane half car (thesis eq 7.5), with the optional anti-roll k_tr (N m/rad).

    Wheels left, right. The anti-roll system is a torsional spring between the body and
    the axle: its moment is ``k_tr (phi - (z_u1 - z_u2) / 2t)``, so a rigidly banked car
    on a banked road leaves it unstretched like every other spring. Eq 7.5 prints
    ``2 l^2 k_s - k_u`` and attaches k_u to the ground; an anti-roll system adds stiffness
    relative to the wheels, hence the form used here.
    """
    t = params['t']
    lever = np.array([0.0, 1.0, -0.5 / t, 0.5 / t])   # phi - (z_u1 - z_u2) / 2t
    extra = params.get('k_tr', 0.0) * np.outer(lever, lever)
    return _assemble('roll_half_car', params, ('z_s', 'phi'),
                     [params['m_s'], params['I_xx']], np.zeros(2), np.array([t, -t]), extra)


_BUILDERS = {'full_car': full_car_7dof, 'pitch_half_car': pitch_half_car,
             'roll_half_car': roll_half_car}


def build_model(params):
    """The linear model of a parameter set's layout.

    Parameters
    ----------
    params : VehicleParams

    Returns
    -------
    LinearVehicleModel
    """
    if not isinstance(params, VehicleParams):
        raise ParameterError(f'build_model expects VehicleParams, got {type(params).__name__}')
    return _BUILDERS[params.layout](params)
