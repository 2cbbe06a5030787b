"""Physical parameters from identified modes: the inverse eigenvalue problem (thesis §7.2.5).

The model form is known (the linear models of :mod:`his.models.linear`), the total mass is
known, and the parameters are the least-squares fit (``scipy.optimize.least_squares`` with
bounds, in log-parameters) of the model's natural frequencies and damping ratios to the
identified ones, each residual divided by its uncertainty. Two forms:

- ``full_car``: the 7-DOF car from bounce, roll and pitch drops; free parameters ``m_s``
  (the four ``m_u = (M - m_s) / 4``), ``I_xx``, ``I_yy``, front and rear ``k_s`` and
  ``c_s``, and one ``k_t``;
- ``roll_half_car``: the 4-DOF roll plane of eq 7.5 (Figure 7.1); ``m_s``
  (``m_u = (M - m_s) / 2``), ``I_xx``, ``k_s``, ``c_s``, ``k_t``.

The body rolls in the gravity field: the overturning moment ``m_s g h_s phi`` (the 10-DOF
car's D9, a real car's physics) is subtracted from the roll stiffness of the fitted model
(``h_s`` from the template), so the fitted parameters are the ones the project's vehicle
file means.

Body modes match by name; wheel modes (named by the hubs) match the model's wheel modes of
nearest frequency. Parameters that the modes given cannot determine (a singular value of
the weighted Jacobian below ``1e-3`` of the largest, i.e. condition above 1e3, or a
relative standard error above 50 %) are named, fixed at the template's value with a
warning, and the fit is repeated without them.
"""

import dataclasses
import hashlib

import numpy as np
import yaml

from his.errors import ParameterError
from his.models import build_model
from his.params.schema import LAYOUTS

GRAVITY = 9.80665
FREE = {
    'full_car': ('m_s', 'I_xx', 'I_yy', 'k_s_front', 'k_s_rear', 'c_s_front', 'c_s_rear', 'k_t'),
    'roll_half_car': ('m_s', 'I_xx', 'k_s', 'c_s', 'k_t'),
}
SIGMA_FLOOR = {'frequency': 0.002, 'zeta': 0.005}   # relative, absolute
COND_MAX, REL_SE_MAX = 1e3, 0.5


def param_value(vp, name):
    if name in ('k_s_front', 'c_s_front'):
        return float(vp[name[:3]][0])
    if name in ('k_s_rear', 'c_s_rear'):
        return float(vp[name[:3]][2])
    if name in ('k_s', 'c_s', 'k_t'):
        return float(np.mean(vp[name]))
    return float(vp[name])


def with_parameters(template, values, total_mass):
    """The template with the named parameters replaced (and m_u from the total mass)."""
    vp = template
    n_w = vp.n_wheels
    ch = {}
    for name, v in values.items():
        if name.endswith('_front') or name.endswith('_rear'):
            key = name[:3]
            arr = np.array(ch.get(key, vp[key]), dtype=float)
            if name.endswith('_front'):
                arr[:2] = v
            else:
                arr[2:] = v
            ch[key] = arr
        elif name in ('k_s', 'c_s', 'k_t'):
            ch[name] = np.full(n_w, float(v))
        else:
            ch[name] = float(v)
    if 'm_s' in values:
        m_u = (total_mass - values['m_s']) / n_w
        if m_u <= 0:
            raise ParameterError(f'sprung mass {values["m_s"]:.1f} kg >= total mass '
                                 f'{total_mass:.1f} kg')
        ch['m_u'] = np.full(n_w, m_u)
    return vp.with_values(**ch)


def model_of(vp, gravity=True):
    """Linear model of a parameter set with the body's gravity roll term (see module)."""
    model = build_model(vp)
    if not gravity:
        return model
    h = vp.get('h_s') if vp.layout == 'full_car' else (
        vp.get('h_cg', 0.0) - vp.get('h_rc', 0.0) if vp.get('h_cg') is not None else 0.0)
    if not h:
        return model
    j = list(model.dof_names).index('phi')
    K = model.K.copy()
    K[j, j] -= vp['m_s'] * GRAVITY * h
    return dataclasses.replace(model, K=K)


def model_modes(model):
    """(name, omega_n, zeta, channel shape) of the model's modes, names as
    :mod:`his.mem.modal`; the shape maps the measurement channels a mode shape can be
    compared on (``accel_vertical``, ``roll_rate``, ``pitch_rate``, ``hub_accel_i``) to
    their complex amplitudes."""
    from his.mem.modal import modal_analysis
    ma = modal_analysis(model)
    dofs = list(model.dof_names)
    rows = []
    for col, lab in enumerate(ma.labels):
        from his.mem.modes import MODE_NAMES
        lam = ma.eigenvalues[col]
        phi = ma.shapes[:, col]
        shape = {'accel_vertical': lam ** 2 * phi[dofs.index('z_s')]}
        if 'phi' in dofs:
            shape['roll_rate'] = lam * phi[dofs.index('phi')]
        if 'theta' in dofs:
            shape['pitch_rate'] = lam * phi[dofs.index('theta')]
        for i in range(model.n_wheels):
            shape[f'hub_accel_{i + 1}'] = lam ** 2 * phi[model.n_body + i]
        rows.append((MODE_NAMES[lab], abs(lam), -lam.real / abs(lam), shape))
    return rows


SHAPE_CHANNELS = ('accel_vertical', 'roll_rate', 'pitch_rate')
SHAPE_SIGMA = 0.05     # relative uncertainty of an identified shape ratio


def _shape_residuals(target, model_shape):
    """Residuals of the body-channel shape ratios (to the target's largest channel)."""
    ts = target.get('shape') or {}
    chans = [c for c in SHAPE_CHANNELS if c in ts and c in model_shape]
    if len(chans) < 2:
        return []
    tv = {c: complex(*ts[c]) for c in chans}
    ref = max(chans, key=lambda c: abs(tv[c]) / _unit(c))
    out = []
    for c in chans:
        if c == ref or abs(tv[ref]) == 0 or abs(model_shape[ref]) == 0:
            continue
        r_id, r_m = tv[c] / tv[ref], model_shape[c] / model_shape[ref]
        # relative uncertainty, with a floor at 5 % of a ratio of comparable motions
        scale = SHAPE_SIGMA * max(abs(r_id), abs(r_m), 0.05 * _unit(c) / _unit(ref))
        out += [(r_m.real - r_id.real) / scale, (r_m.imag - r_id.imag) / scale]
    return out


def _unit(channel):
    """Rough size of a channel per metre of corner motion at a body mode (~1.4 Hz, lever
    ~0.6 m): 77 m/s^2 of acceleration against 15 rad/s of rate, relative."""
    return 1.0 if channel == 'accel_vertical' else 0.2


HUB_CHANNELS = tuple(f'hub_accel_{i}' for i in range(1, 5))
#: Relative frequency difference that costs as much as a wholly different hub shape when
#: wheel modes are paired (:func:`_match`).
WHEEL_FREQUENCY_SCALE = 0.05


def _mac(a, b):
    """Modal assurance criterion |a^H b|^2 / (|a|^2 |b|^2) of two complex shapes, in [0, 1]."""
    den = np.vdot(a, a).real * np.vdot(b, b).real
    return float(abs(np.vdot(a, b)) ** 2 / den) if den > 0 else 0.0


def _wheel_cost(target, row):
    """Pairing cost of an identified wheel mode and a model mode: 1 - MAC of the four hub
    accelerations (when the target has them) plus the log frequency ratio over
    :data:`WHEEL_FREQUENCY_SCALE`. The wheel modes of a car lie within a few per cent
    (13-15 Hz), so pairing them by frequency alone is arbitrary; the hub pattern (hop or
    tramp, front or rear) tells them apart."""
    cost = abs(np.log(row[1] / (2 * np.pi * target['frequency_hz']))) / WHEEL_FREQUENCY_SCALE
    ts = target.get('shape') or {}
    if all(c in ts for c in HUB_CHANNELS) and all(c in row[3] for c in HUB_CHANNELS):
        a = np.array([complex(*ts[c]) for c in HUB_CHANNELS])
        b = np.array([row[3][c] for c in HUB_CHANNELS])
        cost += 1.0 - _mac(a, b)
    return cost


def _match(model_rows, targets):
    """Pairs (target, model row) by name for body modes, by hub shape and frequency for
    wheel modes (:func:`_wheel_cost`, an optimal assignment)."""
    from scipy.optimize import linear_sum_assignment
    pairs = []
    body = {r[0]: r for r in model_rows if r[0].startswith('body_')}
    wheel_rows = [r for r in model_rows if not r[0].startswith('body_')]
    wheel_targets = []
    for t in targets:
        if t['name'] in body:
            pairs.append((t, body[t['name']]))
        elif t['name'].startswith('wheel'):
            wheel_targets.append(t)
    if wheel_targets and wheel_rows:
        cost = np.array([[_wheel_cost(t, r) for r in wheel_rows] for t in wheel_targets])
        for i, j in zip(*linear_sum_assignment(cost), strict=True):
            pairs.append((wheel_targets[i], wheel_rows[j]))
    return pairs


#: Scales of the distance between two estimates of one body mode from different drops
#: (relative frequency, absolute damping ratio); two estimates are the same mode when
#: their scaled distance is at most 1 (:func:`merge_modes`).
SAME_MODE = {'frequency': 0.02, 'zeta': 0.05}


def _mode_distance(a, b):
    """Scaled distance of two (f_n [Hz], zeta) estimates (:data:`SAME_MODE`)."""
    df = (a[0] - b[0]) / (SAME_MODE['frequency'] * max(a[0], b[0]))
    dz = (a[2] - b[2]) / SAME_MODE['zeta']
    return float(np.hypot(df, dz))


def merge_modes(modal_results, device='none', report=None):
    """Combine the modes of several modal results (inverse-variance mean per mode).

    Only records with the given anti-roll device are used. The body modes are properties
    of the car, the same poles in every drop; only their shape label can differ, because a
    drop that hardly excites a mode gives it a poor shape (a roll drop of a car whose bounce
    and pitch are coupled and 10 % apart can swap their names). So the body-mode estimates
    are associated across drops by their poles, not by their names: taken in the order of
    the share of the response they carry, the best-excited estimate of each name starts a
    mode, and every other estimate joins the mode whose pole is nearest within
    :data:`SAME_MODE` (whatever its name) and holds no estimate of the same record (two
    poles of one record are two modes), or starts a mode of its own name if that name is
    not taken, or is left out (named in ``report``) when it matches no mode. Wheel modes
    (13-15 Hz, close together) are merged by name.

    Parameters
    ----------
    modal_results : list of dict
        :func:`his.identify.analysis.identify_modal` results (JSON form).
    device : str
    report : list, optional
        Receives one line per estimate that was renamed or left out.

    Returns
    -------
    list of dict
        Targets ``{name, frequency_hz, sigma_f, damping_ratio, sigma_zeta, shape}``.
    """
    report = report if report is not None else []
    rows = []
    for src, res in enumerate(modal_results):
        devs = {str(r.get('device', 'none')) or 'none' for r in res.get('records', [])}
        if devs and devs != {device}:
            continue
        for m in res['modes']:
            if m.get('low_confidence') and m.get('n_estimates', 1) < 2:
                continue
            name = m['name'].split('_2')[0] if m['name'].endswith('_2') else m['name']
            sf = m.get('frequency_hz_uncertainty')
            sz = m.get('damping_ratio_uncertainty')
            sf = max(sf if sf is not None and np.isfinite(sf) else 0.0,
                     SIGMA_FLOOR['frequency'] * m['frequency_hz'])
            sz = max(sz if sz is not None and np.isfinite(sz) else 0.0, SIGMA_FLOOR['zeta'])
            rows.append((name, (m['frequency_hz'], sf, m['damping_ratio'], sz, m.get('shape'),
                                m.get('share', 0.0), src)))
    by = {}
    body = sorted((r for r in rows if r[0].startswith('body_')), key=lambda r: -r[1][5])
    for name, row in body:
        # two poles of one record are two modes: never merged, however close
        near = [(d, n) for n, est in by.items() if all(e[6] != row[6] for e in est)
                and (d := _mode_distance(est[0], row)) <= 1.0]
        if near:
            target = min(near)[1]
            if target != name:
                report.append(f'{name} at {row[0]:.3f} Hz (zeta {row[2]:.3f}) is the pole of '
                              f'{target}: merged with it')
            by[target].append(row)
        elif name not in by:
            by[name] = [row]
        else:
            report.append(f'{name} at {row[0]:.3f} Hz (zeta {row[2]:.3f}) matches no pole '
                          f'of the better-excited estimates; left out')
    for name, row in rows:
        if not name.startswith('body_'):
            by.setdefault(name, []).append(row)
    out = []
    for name, rs in by.items():
        f, sf, z, sz = (np.array([r[i] for r in rs]) for i in range(4))
        wf, wz = 1 / sf ** 2, 1 / sz ** 2
        shape = max(rs, key=lambda r: r[5])[4]
        out.append({'name': name, 'frequency_hz': float(np.sum(wf * f) / wf.sum()),
                    'sigma_f': float(1 / np.sqrt(wf.sum())),
                    'damping_ratio': float(np.sum(wz * z) / wz.sum()),
                    'sigma_zeta': float(1 / np.sqrt(wz.sum())), 'shape': shape})
    return out


def _residuals(template, names, x, x0, total_mass, targets, extra=None):
    values = dict(zip(names, np.exp(x) * x0, strict=True))
    vp = with_parameters(template, values, total_mass)
    model = model_of(vp)
    if extra is not None:
        model = extra(model, vp)
    pairs = _match(model_modes(model), targets)
    res = []
    for t, r in pairs:
        res.append((r[1] / (2 * np.pi) - t['frequency_hz']) / t['sigma_f'])
        res.append((r[2] - t['damping_ratio']) / t['sigma_zeta'])
        if t['name'].startswith('body_'):
            res += _shape_residuals(t, r[3])
    return np.array(res), pairs


def fit(template, targets, total_mass, free=None, extra=None, bound_factor=3.0):
    """Least-squares fit of the named parameters to target modes.

    Parameters
    ----------
    template : VehicleParams
        Model form (layout), geometry and the values of the parameters not fitted.
    targets : list of dict
        From :func:`merge_modes`.
    total_mass : float
        Sprung plus unsprung mass (kg) of the model (the half car's for the roll plane).
    free : sequence of str, optional
        Default :data:`FREE` of the layout.
    extra : callable, optional
        ``extra(model, vp) -> model`` adds stiffness/damping (anti-roll device).

    Returns
    -------
    dict
        ``vehicle`` (VehicleParams), ``values``, ``standard_errors``, ``undetermined``,
        ``warnings``, ``residuals`` (per matched mode), ``cost``.
    """
    from scipy.optimize import least_squares
    if not (np.isfinite(total_mass) and total_mass > 0):
        raise ParameterError(f'total mass {total_mass!r} kg must be > 0')
    names = list(free or FREE[template.layout])
    warnings, undetermined = [], []
    m_u_total = float(np.sum(template['m_u']))
    x0 = {n: param_value(template, n) for n in names}
    if 'm_s' in x0:
        x0['m_s'] = float(np.clip(total_mass - m_u_total, 0.5 * total_mass, 0.99 * total_mass))
    for _ in range(len(names)):
        if not names:
            break
        x0v = np.array([x0[n] for n in names])
        lo, hi = -np.log(bound_factor), np.log(bound_factor)
        if 'm_s' in names:
            hi_ms = np.log(0.995 * total_mass / x0['m_s'])
        sol = least_squares(
            lambda x, x0v=x0v: _residuals(template, names, x, x0v, total_mass, targets,
                                           extra)[0],
            np.zeros(len(names)), bounds=(
                np.full(len(names), lo),
                np.array([min(hi, hi_ms) if n == 'm_s' else hi for n in names])),
            x_scale=1.0, diff_step=1e-4)
        J = sol.jac
        sv = np.linalg.svd(J, compute_uv=False) if J.size else np.zeros(0)
        n_res = J.shape[0]
        rank_def = len(names) > n_res or (len(sv) and sv[-1] < sv[0] / COND_MAX)
        JTJ = J.T @ J
        try:
            cov = np.linalg.pinv(JTJ)
        except np.linalg.LinAlgError:
            cov = np.full((len(names), len(names)), np.inf)
        dof = max(n_res - len(names), 1)
        s2 = max(2 * sol.cost / dof, 1.0)
        rel_se = np.sqrt(np.maximum(np.diag(cov) * s2, 0.0))
        worst = int(np.argmax(rel_se))
        if rank_def or rel_se[worst] > REL_SE_MAX:
            if rank_def and len(sv):
                V = np.linalg.svd(J)[2]
                worst = int(np.argmax(np.abs(V[-1])))
            bad = names[worst]
            undetermined.append(bad)
            warnings.append(
                f'parameter {bad} is not determined by the modes given (Jacobian condition '
                f'{sv[0] / max(sv[-1], 1e-300):.3g}, relative standard error '
                f'{rel_se[worst]:.2g}); left at the template value {x0[bad]:.6g}')
            names.pop(worst)
            x0.pop(bad)
            continue
        break
    x = sol.x if names else np.zeros(0)
    values = {n: float(np.exp(xi) * x0[n]) for n, xi in zip(names, x, strict=True)}
    se = {n: float(values[n] * r) for n, r in zip(names, rel_se, strict=True)}
    vp = with_parameters(template, values, total_mass) if values else template
    res, pairs = _residuals(template, names, x, np.array([x0[n] for n in names]), total_mass,
                            targets, extra) if names else (np.zeros(0), [])
    matched = {t['name'] for t, _ in pairs}
    for t in targets:
        if t['name'] not in matched:
            warnings.append(f'mode {t["name"]} has no counterpart in the {template.layout} '
                            'model; not used')
    rows = [{'mode': t['name'], 'model_mode': r[0], 'identified_hz': t['frequency_hz'],
             'model_hz': r[1] / (2 * np.pi), 'identified_zeta': t['damping_ratio'],
             'model_zeta': r[2]} for t, r in pairs]
    return {'vehicle': vp, 'values': values, 'standard_errors': se,
            'undetermined': undetermined, 'warnings': warnings, 'residuals': rows,
            'cost': float(np.sum(res ** 2) / 2)}


def file_hash(path):
    return hashlib.sha256(open(path, 'rb').read()).hexdigest()


def vehicle_yaml(vp, result, inputs, method, total_mass):
    """The identified vehicle in the project's file format, provenance in comments.

    The loader reads ``name``, ``source``, ``layout`` and ``parameters``; the provenance
    (input hashes, method, residuals, standard errors, warnings) is in the comments and in
    each fitted parameter's description.
    """

    fields = LAYOUTS[vp.layout][1]
    lines = [f'# Identified from drop tests by his identify physical ({method}).',
             f'# total mass {total_mass:g} kg (given).', '# inputs (sha256):']
    lines += [f'#   {p}: {h}' for p, h in inputs]
    lines.append('# fit residuals (identified vs model):')
    for r in result['residuals']:
        lines.append(f'#   {r["mode"]} ({r["model_mode"]}): f {r["identified_hz"]:.4f} vs '
                     f'{r["model_hz"]:.4f} Hz, zeta {r["identified_zeta"]:.4f} vs '
                     f'{r["model_zeta"]:.4f}')
    lines.append('# standard errors:')
    for n, v in result['values'].items():
        lines.append(f'#   {n} = {v:.6g} +- {result["standard_errors"][n]:.3g}')
    for w in result['warnings']:
        lines.append(f'# WARNING: {w}')
    fitted = {n.split('_front')[0].split('_rear')[0] for n in result['values']}
    if 'm_s' in fitted:
        fitted.add('m_u')
    params = {}
    for key, value in vp.values.items():
        val = value.tolist() if isinstance(value, np.ndarray) else float(value)
        desc = 'identified (drop tests)' if key in fitted else 'from the template'
        if key in fitted:
            ses = [f'{n} +- {s:.3g}' for n, s in result['standard_errors'].items()
                   if n.startswith(key)]
            if ses:
                desc += '; standard error ' + ', '.join(ses)
        params[key] = {'value': val, 'unit': fields[key].unit, 'description': desc}
    doc = {'name': vp.name, 'source': vp.source, 'layout': vp.layout, 'parameters': params}
    return '\n'.join(lines) + '\n' + yaml.safe_dump(doc, sort_keys=False, width=99)
