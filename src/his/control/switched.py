"""Multi-mode switched H-infinity state feedback with a common Lyapunov function (Ch 5).

One state-feedback gain per motion-mode (bounce, pitch, roll, articulation) on the 7-DOF
car, ``x = [q; q_dot]`` (14), ``u = K_i x``, all sharing one quadratic Lyapunov function
``V = x^T P x`` so that arbitrary switching and the soft switching ``K = sum eta_i K_i``
(eq 5.1, eta on the simplex) stay stable. Design LMIs (bounded-real lemma with
``Y = P^-1``, ``W_i = K_i Y``), for each mode i::

    [ A Y + Y A^T + B_i W_i + W_i^T B_i^T    B_w      (C_i Y + D_i W_i)^T ]
    [ B_w^T                                 -g_i I    D_wi^T              ]  < 0,  Y > 0
    [ C_i Y + D_i W_i                        D_wi     -g_i I              ]

minimising ``sum g_i`` (g_i bounds the H-infinity norm from road w to z_i).

Architectures
-------------
``full_active``
    Four corner forces (N): ``B_i = B`` for every mode; the modes differ by the weights
    of their performance output. The closed loops of a blend are convex combinations, so
    the mode LMIs certify every blend.
``active_his``
    One servo pressure ``dp`` (Pa) acting in the configured valve pattern:
    ``B_j = M^-1 B_f (a s_j)``. With the valves in configuration j and a blended gain the
    closed loop is ``A + B_j sum eta_i K_i``; we add the stability LMIs
    ``A Y + Y A^T + B_j W_i + W_i^T B_j^T < 0`` for every pair (i, j) and for the passive
    circuit (``A Y + Y A^T < 0``), which certifies every blend in every configuration and
    the valve cross-over ramp (a convex combination of two configurations).

Performance output of mode i (road w = z_g in units of 0.01 m, as W_d of eq 7.20):
``z_i = [w_mode v_i, w_other v_others, s / s_ref, (z_u - z_g) / tyre_ref, u / u_ref]``
with v = (z_s', theta', phi') the body velocities (or accelerations, see
:class:`SwitchedWeights`) and, for articulation, the articulation pattern of the tyre
deflections (the load distribution) instead of a body signal.
"""

import time
from dataclasses import dataclass, field

import numpy as np

from his.errors import HisError, ParameterError
from his.hydraulics.coupling import force_input_matrix
from his.hydraulics.valves import CONFIGURATIONS, sign_pattern

SOLVERS = ('CLARABEL', 'SCS')
#: SCS (first-order) iteration cap: it converges slowly on these SDPs.
SCS_MAX_ITERS = 20000
#: Default input normalisation: 20 bar of servo pressure, or 3 kN per corner.
U_REF = {'active_his': 20e5, 'full_active': 3e3}
ARTICULATION = np.array([1.0, -1.0, -1.0, 1.0]) / 2


@dataclass(frozen=True)
class SwitchedWeights:
    """Performance weights of the Ch 5 design (our choices; the thesis cites [103]).

    Attributes
    ----------
    w_mode : float
        Weight of the mode's own body signal (1/(m/s) or 1/(rad/s) for velocities).
    w_other : float
        Weight of the other body signals.
    s_ref : float
        Suspension deflection normalisation (m).
    tyre_ref : float
        Tyre deflection normalisation (m).
    u_ref : float, optional
        Input normalisation (Pa for active_his, N for full_active); default
        :data:`U_REF` of the architecture.
    road_ref : float
        Road elevation of a unit disturbance (m).
    pole_radius : float or None
        Closed-loop poles of every mode (and so of every blend) are kept in the disc
        ``|s| < pole_radius`` (rad/s): the LMI pole-region constraint. It keeps the loop
        well inside the 427 rad/s servo bandwidth (eq 7.15) that the design model omits,
        and bounds the gains, which the H-infinity objective alone leaves free.
    output : {'velocity', 'acceleration'}
        Body signal of the performance output. Body accelerations have an invariant
        point at the wheel-hop frequency that no suspension force moves, so their
        H-infinity norm cannot be lowered; the body velocities (skyhook-like) peak at the
        body modes, where control acts. The bump study still reports accelerations.
    """

    w_mode: float = 20.0
    w_other: float = 5.0
    s_ref: float = 0.1
    tyre_ref: float = 0.05
    u_ref: float = None
    road_ref: float = 0.01
    output: str = 'velocity'
    pole_radius: float = 100.0


@dataclass
class SwitchedDesign:
    """Result of :func:`design_switched`.

    Attributes
    ----------
    architecture : str
    K : dict
        mode -> ``(m, 14)`` gain, ``u = K x`` (note the sign: gains files store ``-K``).
    P : ndarray, shape (14, 14)
    gamma : dict
        mode -> bound g_i.
    A, B : ndarray
        Plant matrices; ``B[mode]`` the input matrix of each configuration.
    solver : str
    solve_time : float
        Wall time of the SDP solve (s).
    """

    architecture: str
    K: dict
    P: np.ndarray
    gamma: dict
    A: np.ndarray
    B: dict
    Bw: np.ndarray
    solver: str
    solve_time: float
    u_scale: float
    weights: SwitchedWeights = field(default_factory=SwitchedWeights)


def plant_matrices(model, architecture, area):
    """A (14, 14), mode -> B (14, m), B_w (14, 4) per metre of road, of the 7-DOF car."""
    if model.name != '7dof':
        raise ParameterError(f'the switched design needs the 7-DOF model, got {model.name!r}')
    A, Bw = model.state_space()
    n = model.n
    Bf = np.zeros((2 * n, 4))
    Bf[n:] = np.linalg.solve(model.M, force_input_matrix(model))
    if architecture == 'full_active':
        B = {mode: Bf.copy() for mode in CONFIGURATIONS}
    elif architecture == 'active_his':
        B = {mode: Bf @ (area * sign_pattern(mode))[:, None] for mode in CONFIGURATIONS}
    else:
        raise ParameterError(f'architecture {architecture!r} unknown; expected active_his or '
                             'full_active')
    return A, B, Bw


def performance_output(model, mode, A, Bu, Bw, w):
    """(C, D, Dw) of mode ``mode``'s performance output for ``x' = A x + Bu u + Bw z_g``."""
    n = model.n
    acc_rows = {'bounce': 0, 'pitch': 1, 'roll': 2}
    if w.output == 'acceleration':
        C_acc, D_acc, Dw_acc = A[n:n + 3], Bu[n:n + 3], Bw[n:n + 3]
    else:                                   # body velocities: x[n:n+3]
        C_acc = np.eye(2 * n)[n:n + 3]
        D_acc, Dw_acc = np.zeros((3, Bu.shape[1])), np.zeros((3, 4))
    rows_c, rows_d, rows_w = [], [], []
    for name, r in acc_rows.items():
        g = w.w_mode if name == mode else w.w_other
        rows_c.append(g * C_acc[r])
        rows_d.append(g * D_acc[r])
        rows_w.append(g * Dw_acc[r])
    nb = model.n_body
    Cs = np.zeros((4, 2 * n))
    Cs[:, :nb] = model.L.T
    Cs[:, nb:n] = -np.eye(4)
    Ct = np.zeros((4, 2 * n))
    Ct[:, nb:n] = np.eye(4)
    Dwt = -np.eye(4)
    if mode == 'articulation':
        rows_c.append(w.w_mode * ARTICULATION @ Ct / w.tyre_ref)
        rows_d.append(np.zeros(Bu.shape[1]))
        rows_w.append(w.w_mode * ARTICULATION @ Dwt / w.tyre_ref)
    C = np.vstack(rows_c + [Cs / w.s_ref, Ct / w.tyre_ref, np.zeros((Bu.shape[1], 2 * n))])
    D = np.vstack(rows_d + [np.zeros((8, Bu.shape[1])), np.eye(Bu.shape[1]) / w.u_ref])
    Dw = np.vstack(rows_w + [np.zeros((4, 4)), Dwt / w.tyre_ref, np.zeros((Bu.shape[1], 4))])
    return C, D, Dw * w.road_ref


@dataclass
class SwitchedLMIs:
    """The cvxpy variables and constraints of the common-Lyapunov design (one place, so a
    further design stage adds to exactly the LMIs :func:`design_switched` solves).

    ``Y = P^-1`` (n, n), ``W[mode] = K_mode Y`` (m, n) with inputs in units of ``u_scale``,
    ``g[mode]`` the H-infinity bound squared of each mode; ``A``, ``B`` (per mode), ``Bw``
    the unscaled plant matrices of :func:`plant_matrices`.
    """

    Y: object
    W: dict
    g: dict
    constraints: list
    A: np.ndarray
    B: dict
    Bw: np.ndarray
    u_scale: float


def switched_lmis(model, architecture, area, weights, eps=1e-6):
    """Build the LMIs of :func:`design_switched` (``weights.u_ref`` already resolved).

    Per mode the bounded-real LMI with the common ``Y`` and, with ``pole_radius``, the pole
    disc; for ``active_his`` also the passive-stability LMI and the cross-configuration LMIs
    (gain of mode i under the sign pattern of mode j), which keep a mismatched valve state
    stable.
    """
    import cvxpy as cp
    w = weights
    A, B, Bw = plant_matrices(model, architecture, area)
    u_scale = w.u_ref                       # solve with inputs in units of u_ref
    Bs = {k: v * u_scale for k, v in B.items()}
    Bws = Bw * w.road_ref
    nx, m = A.shape[0], next(iter(Bs.values())).shape[1]
    wn = dict(w.__dict__)
    wn['u_ref'] = 1.0
    w_scaled = SwitchedWeights(**wn)
    Y = cp.Variable((nx, nx), symmetric=True)
    W = {mode: cp.Variable((m, nx)) for mode in CONFIGURATIONS}
    g = {mode: cp.Variable(nonneg=True) for mode in CONFIGURATIONS}
    cons = [Y >> eps * np.eye(nx)]
    for mode in CONFIGURATIONS:
        C, D, Dw = performance_output(model, mode, A, Bs[mode], Bw, w_scaled)
        nz = C.shape[0]
        top = A @ Y + Y @ A.T + Bs[mode] @ W[mode] + W[mode].T @ Bs[mode].T
        czd = C @ Y + D @ W[mode]
        lmi = cp.bmat([[top, Bws, czd.T],
                       [Bws.T, -g[mode] * np.eye(4), Dw.T],
                       [czd, Dw, -g[mode] * np.eye(nz)]])
        cons.append(0.5 * (lmi + lmi.T) << -eps * np.eye(nx + 4 + nz))
        if w.pole_radius is not None:       # closed-loop poles in |s| < r (convex in A_cl)
            acl_y = A @ Y + Bs[mode] @ W[mode]
            disc = cp.bmat([[-w.pole_radius * Y, acl_y], [acl_y.T, -w.pole_radius * Y]])
            cons.append(0.5 * (disc + disc.T) << -eps * np.eye(2 * nx))
    if architecture == 'active_his':
        cons.append(A @ Y + Y @ A.T << -eps * np.eye(nx))
        for i in CONFIGURATIONS:
            for j in CONFIGURATIONS:
                if i != j:
                    cross = A @ Y + Y @ A.T + Bs[j] @ W[i] + W[i].T @ Bs[j].T
                    cons.append(0.5 * (cross + cross.T) << -eps * np.eye(nx))
    return SwitchedLMIs(Y=Y, W=W, g=g, constraints=cons, A=A, B=B, Bw=Bw, u_scale=u_scale)


def design_switched(model, architecture='active_his', area=1.718e-3, weights=None,
                    solver='CLARABEL', eps=1e-6, fallback=True):
    """Solve the common-Lyapunov LMIs with cvxpy.

    Parameters
    ----------
    model : LinearVehicleModel
        7-DOF car.
    architecture : {'active_his', 'full_active'}
    area : float
        Effective piston area a (m^2) of the active HIS.
    weights : SwitchedWeights, optional
    solver : {'CLARABEL', 'SCS'}
    eps : float
        Strictness margin of the LMIs.
    fallback : bool
        Try the other solver of :data:`SOLVERS` if ``solver`` fails; the result records
        the solver used. Always check :func:`certify` (an inaccurate SCS solution fails it).

    Returns
    -------
    SwitchedDesign

    Raises
    ------
    HisError
        If every solver tried fails or reports the LMIs infeasible.
    """
    import cvxpy as cp
    if solver not in SOLVERS:
        raise ParameterError(f'LMI solver {solver!r} unknown; expected one of {SOLVERS}')
    w = weights or SwitchedWeights()
    if w.u_ref is None:
        w = SwitchedWeights(**{**w.__dict__, 'u_ref': U_REF.get(architecture, 1.0)})
    lm = switched_lmis(model, architecture, area, w, eps)
    A, B, Bw, u_scale = lm.A, lm.B, lm.Bw, lm.u_scale
    Y, W, g, cons = lm.Y, lm.W, lm.g, lm.constraints
    prob = cp.Problem(cp.Minimize(sum(g.values())), cons)
    t0 = time.perf_counter()
    tried = [solver] + ([s for s in SOLVERS if s != solver] if fallback else [])
    errors = []
    for name in tried:
        try:
            opts = {'max_iters': SCS_MAX_ITERS} if name == 'SCS' else {}
            prob.solve(solver=getattr(cp, name), **opts)
        except cp.error.SolverError as exc:
            errors.append(f'{name}: {exc}')
            continue
        if prob.status in ('optimal', 'optimal_inaccurate') and Y.value is not None:
            solver = name
            break
        errors.append(f'{name}: status {prob.status}')
    else:
        raise HisError('switched H-infinity LMIs not solved: ' + '; '.join(errors))
    elapsed = time.perf_counter() - t0
    Yv = 0.5 * (Y.value + Y.value.T)
    P = np.linalg.inv(Yv)
    P = 0.5 * (P + P.T)
    K = {mode: (W[mode].value @ P) * u_scale for mode in CONFIGURATIONS}
    return SwitchedDesign(architecture=architecture, K=K, P=P,
                          gamma={mode: float(g[mode].value) for mode in CONFIGURATIONS},
                          A=A, B=B, Bw=Bw, solver=solver, solve_time=elapsed,
                          u_scale=u_scale, weights=w)


def simplex_grid(n_modes=4, steps=4):
    """Blend weights eta on the simplex with spacing 1/steps, shape (N, n_modes)."""
    pts = []

    def rec(prefix, left):
        if len(prefix) == n_modes - 1:
            pts.append(prefix + [left])
            return
        for k in range(left + 1):
            rec(prefix + [k], left - k)
    rec([], steps)
    return np.array(pts, float) / steps


def certify(design, steps=4):
    """Check the common Lyapunov certificate numerically.

    For every configuration j the valves can be in (all four for active_his, the common
    B for full_active) and every blend eta of :func:`simplex_grid`: P > 0 and
    ``A_cl^T P + P A_cl < 0`` with ``A_cl = A + B_j sum eta_i K_i``.

    Returns
    -------
    dict
        ``min_eig_P`` (> 0 required), ``max_eig_lyap`` (largest eigenvalue of the Lyapunov
        matrix over all cases, < 0 required; scaled by ||P||), ``n_cases`` and ``ok``.
    """
    P = design.P
    min_p = float(np.min(np.linalg.eigvalsh(P)))
    scale = float(np.max(np.linalg.eigvalsh(P)))
    configs = CONFIGURATIONS if design.architecture == 'active_his' else CONFIGURATIONS[:1]
    worst, n = -np.inf, 0
    for eta in simplex_grid(len(CONFIGURATIONS), steps):
        Kb = sum(e * design.K[mode] for e, mode in zip(eta, CONFIGURATIONS, strict=True))
        for j in configs:
            Acl = design.A + design.B[j] @ Kb
            L = Acl.T @ P + P @ Acl
            worst = max(worst, float(np.max(np.linalg.eigvalsh(0.5 * (L + L.T)))) / scale)
            n += 1
    return {'min_eig_P': min_p, 'max_eig_lyap': worst, 'n_cases': n,
            'ok': bool(min_p > 0 and worst < 0)}
