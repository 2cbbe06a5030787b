"""The two-plane mode-ratio classifier (thesis Figure 4.2): 4 deflections -> body ratios.

Corner deflections ``s = [FL, FR, RL, RR]`` (m) become the plane inputs of the half cars:
pitch ``[front, rear] = [(FL + FR) / 2, (RL + RR) / 2]``, roll
``[left, right] = [(FL + RL) / 2, (FR + RR) / 2]``. With a channel missing, its axle (side)
partner stands in for the average (see :class:`StreamingEstimator`).
"""

import math

import numpy as np

from his.errors import DimensionError, ParameterError
from his.nn import infer_kernel, interpret
from his.nn.features import inputs_from_sigmas, make_rate_filter
from his.nn.modelfile import PLANES, load_model

#: Plane signal = PLANE_MAPS[plane] @ s_corners.
PLANE_MAPS = {'pitch': np.array([[0.5, 0.5, 0.0, 0.0], [0.0, 0.0, 0.5, 0.5]]),
              'roll': np.array([[0.5, 0.0, 0.5, 0.0], [0.0, 0.5, 0.0, 0.5]])}
#: Corner pairs averaged into each plane channel.
PLANE_PAIRS = {'pitch': ((0, 1), (2, 3)), 'roll': ((0, 2), (1, 3))}


class ModeRatioClassifier:
    """Loaded networks + feature constants; batch inference.

    Parameters
    ----------
    path : str or Path, optional
        Model file (default: the shipped one).
    vehicle : VehicleParams, optional
        Checked against the model's vehicle digest.
    method : str
        Interpretation, ``'segment'``, ``'floor'`` or ``'thesis'`` (:mod:`his.nn.interpret`);
        None (default): the model file's ``interpretation`` (``'floor'`` if it has none).
    combination : str
        ``'energy'`` (:func:`interpret.combine_energy`) or ``'thesis'``
        (:func:`interpret.combine`).
    """

    def __init__(self, path=None, vehicle=None, method=None, combination='energy'):
        self.meta, self.planes = load_model(path, vehicle)
        if method is None:
            method = self.meta.get('interpretation', 'floor')
        interpret.probabilities(np.zeros((1, 11)), method)   # validates method
        if combination not in interpret.COMBINATIONS:
            raise ParameterError(f'combination {combination!r} must be one of '
                                 f'{interpret.COMBINATIONS}')
        self.method, self.combination = method, combination
        self.rate_tau = float(self.meta.get('rate_tau_s', 5e-3))
        #: Rate estimator spec (docs/nn.md "Rates"); files without it use the 5 ms low-pass.
        self.rate_spec = self.meta.get('rate_filter') or {'kind': 'lowpass1',
                                                          'tau': self.rate_tau}
        #: Deflection derivatives the features use: 1 (s, s_dot) or 2 (also s_ddot, from
        #: the same Savitzky-Golay fit; docs/nn.md "Second derivative").
        self.derivatives = self.planes[PLANES[0]][1].shape[1] // 2 - 1
        make_rate_filter(self.rate_spec, accel=self.derivatives == 2)   # validates the spec

    def rate_filter(self, n=2):
        """A fresh rate estimator of this model (n channels; with ``accel`` if needed)."""
        return make_rate_filter(self.rate_spec, n, accel=self.derivatives == 2)

    def plane_inputs(self, plane, z):
        """Inputs x (N, 3) and feature total (N,) of a plane from z = [s, s_dot] (N, 4),
        or ``[s, s_dot, s_ddot]`` (N, 6) for second-derivative models."""
        _, A, B = self.planes[plane]
        pot = np.einsum('ni,kij,nj->nk', z, A, z)
        kin = np.einsum('ni,kij,nj->nk', z, B, z)
        return inputs_from_sigmas(np.stack([pot, kin], axis=2))

    def plane_ratio(self, plane, s, s_dot, with_energy=False, s_ddot=None):
        """Expected plane ratio (N,) and class probabilities (N, 11) from plane signals (N, 2).

        With ``with_energy`` also the total feature energy S (N,) (J). ``s_ddot`` (N, 2)
        (m/s^2): required by second-derivative models, ignored by the others.
        """
        parts = [s, s_dot]
        if self.derivatives == 2:
            if s_ddot is None:
                raise ParameterError('this model needs the second derivatives s_ddot')
            parts.append(s_ddot)
        x, tot = self.plane_inputs(plane, np.hstack(parts))
        p = interpret.probabilities(self.planes[plane][0].forward(x), self.method)
        if with_energy:
            return interpret.expected_ratio(p), p, tot
        return interpret.expected_ratio(p), p

    def combine(self, a, sp, b, sr):
        """Body ratios (N, 3) of plane ratios a, b and plane energies sp, sr (J)."""
        if self.combination == 'thesis':
            return interpret.combine(a, b)
        return interpret.combine_energy(a, sp, b, sr)

    def estimate(self, deflection, dt):
        """Body ratios of a uniformly sampled record.

        Parameters
        ----------
        deflection : ndarray, shape (N, 4)
            Corner deflections FL, FR, RL, RR (m).
        dt : float
            Sample period (s).

        Returns
        -------
        ratios : ndarray, shape (N, 3)
            bounce, pitch, roll.
        plane : dict
            plane -> (ratio (N,), probabilities (N, 11)).
        """
        s4 = np.asarray(deflection, dtype=float)
        if s4.ndim != 2 or s4.shape[1] != 4:
            raise DimensionError(f'deflections must have shape (N, 4), got {s4.shape}')
        out = {}
        for plane in PLANES:
            s = s4 @ PLANE_MAPS[plane].T
            f = self.rate_filter()
            sdd = f.filter_accel(s, dt) if self.derivatives == 2 else None
            out[plane] = self.plane_ratio(plane, s, f.filter(s, dt), with_energy=True,
                                          s_ddot=sdd)
        body = self.combine(out['pitch'][0], out['pitch'][2], out['roll'][0], out['roll'][2])
        return body, {k: v[:2] for k, v in out.items()}


def _two_class_probs(g0, g1, u0, u1):
    """Class probabilities (2, 11) of the segment reading (:func:`interpret.probabilities`
    ``'segment'``): 1 - u on class g and u on g + 1, per plane."""
    p = np.zeros((2, 11))
    p[0, g0], p[1, g1] = 1.0 - u0, 1.0 - u1
    p[0, g0 + 1] += u0
    p[1, g1 + 1] += u1
    return p


class StreamingEstimator:
    """Sample-by-sample inference with validity flags (the node's core).

    A plane channel is the average of its two corners; with one corner invalid the other
    stands in (lower confidence); with both invalid the plane holds its last ratio and
    probabilities. Channel changes re-base the rate filter so no derivative spike follows.
    The arithmetic is that of :meth:`ModeRatioClassifier.estimate`, unrolled for one sample
    and batched over the two planes (index 0 pitch, 1 roll).
    """

    def __init__(self, clf):
        self.clf = clf
        self.tau = clf.rate_tau
        self.floor = clf.method == 'floor'
        self.segment = clf.method == 'segment'
        self.energy_combination = clf.combination == 'energy'
        self._maps = np.vstack([PLANE_MAPS[p] for p in PLANES])            # (4, 4)
        from scipy.linalg import block_diag
        nets = [clf.planes[p][0] for p in PLANES]
        # both planes in one 2-D product each (block-diagonal), hidden layer in tanh(v/2) form
        self._w1 = block_diag(*[0.5 * n.w_hidden for n in nets])          # (2p, 6)
        self._b1 = 0.5 * np.concatenate([n.b_hidden for n in nets])
        self._w2 = block_diag(*[n.w_out for n in nets])                   # (22, 2p)
        self._b2 = np.concatenate([n.b_out for n in nets])
        self._k = k = clf.planes[PLANES[0]][1].shape[1]      # z = [s, s_dot(, s_ddot)]
        self.second = k == 6
        ab = [np.concatenate([clf.planes[p][1], clf.planes[p][2]]).reshape(4 * k, k)
              for p in PLANES]
        self._ab = block_diag(*ab)                                          # (8k, 2k)
        # the same _infer in C when a compiler is available (his.nn.infer_kernel)
        self._kernel = infer_kernel.make(self._ab, self._w1, self._b1, self._w2, self._b2, k)
        self.acc = np.zeros((2, 2))
        self._classes = interpret.RATIO_CLASSES
        self._class_list = [float(v) for v in self._classes]
        self.prev = np.zeros((2, 2))
        self.has_prev = np.zeros(2, bool)
        self.rate = np.zeros((2, 2))
        # the 5 ms low-pass is unrolled inline (version-1 files); others use the objects
        self.lowpass = clf.rate_spec.get('kind') == 'lowpass1'
        self.filters = [clf.rate_filter(2) for _ in PLANES]
        self.used = [None, None]
        self.have = np.zeros(2, bool)              # a ratio exists for the plane
        self.ratios = np.zeros(2)
        self.probs = np.full((2, 11), 1.0 / 11)
        self.energies = np.zeros(2)
        self.t_prev = None
        self._fast_ready = False
        self._all_used = np.array([4.0, 4.0])
        self._all_ok4, self._all_ok2 = np.ones(4, bool), np.ones(2, bool)
        # the whole fast-path step in C (his.nn.infer_kernel.step2) when available; it works
        # on the arrays above in place, which the Python paths therefore never rebind
        self._classes_c = np.ascontiguousarray(self._classes, dtype=float)
        self._fused = infer_kernel.make_fused(self)

    @property
    def ratio(self):
        return {p: (float(self.ratios[i]) if self.have[i] else None)
                for i, p in enumerate(PLANES)}

    @property
    def prob(self):
        return {p: self.probs[i].copy() for i, p in enumerate(PLANES)}

    def _signals(self, s4, ok4):
        """Plane signals (2, 2), channels used per plane, plane ok (2,), corners used (2,)."""
        if ok4.all():
            return (self._maps @ s4).reshape(2, 2), ['all', 'all'], np.ones(2, bool), \
                np.array([4.0, 4.0])
        sig, used, ok, n_used = np.zeros((2, 2)), [], np.zeros(2, bool), np.zeros(2)
        for i, plane in enumerate(PLANES):
            u = []
            for j, pair in enumerate(PLANE_PAIRS[plane]):
                good = [c for c in pair if ok4[c]]
                u.append(tuple(good))
                n_used[i] += len(good)
                if good:
                    sig[i, j] = s4[good].mean()
            used.append(tuple(u))
            ok[i] = all(u)
        return sig, used, ok, n_used

    def step(self, t, deflection, valid):
        """One sample: time t (s), deflections (4,) (m), valid (4,) bool.

        Returns
        -------
        dict with ``bounce``, ``pitch``, ``roll``, plane ratios/probabilities, ``confidence``
        in [0, 1] (the smaller over the planes of: the fraction of the 4 channels used times
        ``1 - 2 std``, std the spread of the class distribution about its expected ratio; 0 for
        a plane without channels), ``used`` (4,) bool, ``energy`` (J) and ``planes_ok``
        (plane -> bool).
        """
        if self._fast_ready:
            s = deflection.tolist() if isinstance(deflection, np.ndarray) else list(deflection)
            if all(valid) and all(map(math.isfinite, s)):
                return self._step_fast(t, s)
        if self._fused is not None and self._fused.owns:
            self._fused.unload()                   # the filters' state back to Python
        s4 = np.asarray(deflection, dtype=float)
        ok4 = np.asarray(valid, dtype=bool) & np.isfinite(s4)
        dt = None if self.t_prev is None else t - self.t_prev
        self.t_prev = t
        sig, used, ok, n_used = self._signals(s4, ok4)
        all_ok = (used[0] == 'all' and self.used[0] == 'all' and self.used[1] == 'all'
                  and self.has_prev.all())
        if not self.lowpass:
            self._rates_generic(sig, used, ok, dt)
        elif all_ok:                               # common case: no masks
            if dt is not None and dt > 0:
                a = dt / (self.tau + dt)
                self.rate += a * ((sig - self.prev) / dt - self.rate)
            self.prev[:] = sig
        else:
            for i in range(2):
                if not ok[i]:                      # hold the ratio, forget the filter
                    self.has_prev[i], self.used[i] = False, None
                    self.rate[i] = 0.0
                elif self.used[i] is not None and used[i] != self.used[i]:
                    self.prev[i] = sig[i]          # re-base: no derivative spike
                if ok[i]:
                    self.used[i] = used[i]
            live = ok & self.has_prev
            if dt is not None and dt > 0 and live.any():
                a = dt / (self.tau + dt)
                self.rate[live] += a * ((sig[live] - self.prev[live]) / dt - self.rate[live])
            self.prev[ok] = sig[ok]
            self.has_prev |= ok
        self._fast_ready = (self.used[0] == 'all' and self.used[1] == 'all'
                            and bool(self.has_prev.all()))
        conf = 0.0
        if all_ok:
            conf, tot = self._infer(sig, n_used, None)
            energy = float(tot.sum())
        elif ok.any():
            conf, tot = self._infer(sig, n_used, ok)
            energy = float(tot[ok].sum())
        else:
            energy = 0.0
        return self._result(ok4, ok, conf, energy)

    def _step_fast(self, t, s):
        """All four channels valid and finite, filter running: no masks, no copies."""
        dt = t - self.t_prev
        s0, s1, s2, s3 = s
        fused = self._fused
        if fused is not None:                      # the lines below, and _infer, in C
            if not fused.owns:
                fused.load()
            if fused.run(s0, s1, s2, s3, dt):
                self.t_prev = t
                c = fused.res.copy()
                v = c.tolist()
                return {'bounce': v[0], 'pitch': v[1], 'roll': v[2], 'pitch_plane': v[3],
                        'roll_plane': v[4], 'pitch_prob': c[7:18], 'roll_prob': c[18:29],
                        'confidence': v[5], 'used': self._all_ok4, 'all_used': True,
                        'energy': v[6], 'planes_ok': {'pitch': True, 'roll': True}}
            fused.unload()                         # outside step2: the Python lines
        self.t_prev = t
        sig = np.array([[s0 + s1, s2 + s3], [s0 + s2, s1 + s3]]) * 0.5   # PLANE_MAPS
        if not self.lowpass:
            f0, f1 = self.filters
            rate = self.rate
            rate[0], rate[1] = f0.step(sig[0], dt), f1.step(sig[1], dt)
            if self.second:
                self.acc[0], self.acc[1] = f0.accel, f1.accel
        elif dt > 0:
            a = dt / (self.tau + dt)
            self.rate += a * ((sig - self.prev) / dt - self.rate)
        self.prev[:] = sig
        conf, tot = self._infer(sig, self._all_used, None)
        return self._result(self._all_ok4, self._all_ok2, conf, float(tot.sum()))

    def _rates_generic(self, sig, used, ok, dt):
        """Rate estimator objects (non-low-pass models): same channel logic as the inline one."""
        for i in range(2):
            f = self.filters[i]
            if not ok[i]:                          # hold the ratio, forget the filter
                self.has_prev[i], self.used[i] = False, None
                f.reset()
                self.rate[i] = 0.0
                self.acc[i] = 0.0
                continue
            if self.used[i] is not None and used[i] != self.used[i]:
                f.rebase(sig[i])                   # re-base: no derivative spike
            self.used[i] = used[i]
            self.rate[i] = f.step(sig[i], dt if dt is not None else 0.0)
            if self.second:
                self.acc[i] = f.accel
            self.prev[i] = sig[i]
            self.has_prev[i] = True

    def _infer(self, sig, n_used, ok):
        """Networks and eqs 4.11-4.12 for both planes; stores the planes in ``ok`` (None: all).

        Written with ufuncs and Python scalars: every numpy call on these tiny arrays costs
        about a microsecond, so the count of calls is the cost.
        """
        add = np.add.reduce
        kern, seg = self._kernel, None
        if kern is not None:                       # his.nn.infer_kernel: the lines below in C
            z = kern.z
            z[:, 0:2], z[:, 2:4] = sig, self.rate
            if self.second:
                z[:, 4:6] = self.acc
            kern.run()
            t0, t1, g0, g1, u0, u1 = kern.out[22:28].tolist()
            seg = (int(g0), int(g1)), (u0, u1)
            if not self.segment:
                y = kern.out[:22].reshape(2, 11).copy()
        else:
            z = np.concatenate([sig, self.rate, self.acc] if self.second
                               else [sig, self.rate], axis=1)                  # (2, k)
            q = add((self._ab @ z.ravel()).reshape(2, 4, self._k) * z[:, None, :], axis=2)
            (pb0, po0, kb0, ko0), (pb1, po1, kb1, ko1) = q.tolist()   # J; b bounce, o other
            t0, t1 = pb0 + po0 + kb0 + ko0, pb1 + po1 + kb1 + ko1
            i0 = 1.0 / t0 if t0 > 0 else 0.0
            i1 = 1.0 / t1 if t1 > 0 else 0.0
            x = np.array([(po0 + ko0 - pb0 - kb0) * i0, (kb0 - pb0) * i0, (ko0 - po0) * i0,
                          (po1 + ko1 - pb1 - kb1) * i1, (kb1 - pb1) * i1, (ko1 - po1) * i1])
            h = np.tanh(self._w1 @ x + self._b1)
            y = (self._w2 @ h + self._b2).reshape(2, 11)
            np.minimum(y, 1.0, out=y)
            np.maximum(y, -1.0, out=y)
        if self.segment:                 # two nonzero classes: expected ratio and spread
            (g0, g1), (u0, u1) = seg if seg is not None else self._segment(y)
            p = _two_class_probs(g0, g1, u0, u1)
            c = self._class_list
            r0, r1 = (1.0 - u0) * c[g0] + u0 * c[g0 + 1], (1.0 - u1) * c[g1] + u1 * c[g1 + 1]
            s0 = (1.0 - u0) * (c[g0] - r0) ** 2 + u0 * (c[g0 + 1] - r0) ** 2
            s1 = (1.0 - u1) * (c[g1] - r1) ** 2 + u1 * (c[g1 + 1] - r1) ** 2
            ratio = np.array([r0, r1])
        else:
            p = self._eq_4_12_probs(y)
            ratio = p @ self._classes
            dev = self._classes - ratio[:, None]
            s0, s1 = add(p * dev * dev, axis=1).tolist()
        n0, n1 = n_used.tolist()
        sharp = np.array([max(0.0, 1.0 - 2.0 * math.sqrt(s0)) * n0 / 4.0,
                          max(0.0, 1.0 - 2.0 * math.sqrt(s1)) * n1 / 4.0])
        tot = np.array([t0, t1])
        if ok is None:
            self.probs[:], self.ratios[:], self.energies[:] = p, ratio, tot   # in place
            self.have[:] = True
            return float(min(sharp[0], sharp[1])), tot
        self.probs[ok], self.ratios[ok], self.energies[ok] = p[ok], ratio[ok], tot[ok]
        self.have |= ok
        return (float(sharp.min()) if ok.all() else 0.0), tot

    @staticmethod
    def _segment(y):
        """:func:`interpret.segment_projection` inlined for the two planes' outputs y (2, 11):
        (segment index per plane, position t per plane), as Python scalars."""
        add = np.add.reduce
        base = add(y * y, axis=1) + 2.0 * add(y, axis=1) + 11.0
        lo = y[:, :-1]
        traw = (y[:, 1:] - lo + 2.0) * 0.25
        t = np.minimum(np.maximum(traw, 0.0), 1.0)
        d2 = base[:, None] - 4.0 * lo - 16.0 * t * traw + 8.0 * t * t
        g0, g1 = d2.argmin(axis=1).tolist()
        return (g0, g1), (float(t[0, g0]), float(t[1, g1]))

    def _eq_4_12_probs(self, y):
        """Eqs 4.11-4.12 (``'floor'`` / ``'thesis'``) for the two planes (2, 11)."""
        add = np.add.reduce
        # eq 4.11 with |y - d_i|^2 = |y|^2 + 11 + 2 sum y - 4 y_i (bipolar codes)
        d2 = (add(y * y, axis=1) + 2.0 * add(y, axis=1) + 11.0)[:, None] - 4.0 * y
        np.maximum(d2, 0.0, out=d2)
        r = 1.0 - np.sqrt(d2) * (1.0 / (2.0 * np.sqrt(2.0)))
        np.maximum(r, 0.0, out=r)
        if self.floor:
            r -= interpret.R_FLOOR
            np.maximum(r, 0.0, out=r)
        rs = add(r, axis=1)
        if (rs > 0).all():
            return r / rs[:, None]
        return np.where(rs[:, None] > 0, r / np.where(rs > 0, rs, 1.0)[:, None], 1.0 / 11)

    def _result(self, ok4, ok, conf, energy):
        a, b = float(self.ratios[0]), float(self.ratios[1])
        if not self.have.any():
            body = (1.0 / 3.0,) * 3
        elif self.energy_combination:              # interpret.combine_energy, scalar form
            sp, sr = max(float(self.energies[0]), 0.0), max(float(self.energies[1]), 0.0)
            e = ((1.0 - a) * sp, a * sp, b * sr)
            et = e[0] + e[1] + e[2]
            body = tuple(v / et for v in e) if et > 0 else (1.0 / 3.0,) * 3
        else:
            body = tuple(interpret.combine(a, b))
        return {'bounce': float(body[0]), 'pitch': float(body[1]), 'roll': float(body[2]),
                'pitch_plane': a, 'roll_plane': b,
                'pitch_prob': self.probs[0].copy(), 'roll_prob': self.probs[1].copy(),
                'confidence': min(max(conf, 0.0), 1.0), 'used': ok4,
                'all_used': bool(ok4.all()), 'energy': energy,
                'planes_ok': {p: bool(ok[i]) for i, p in enumerate(PLANES)}}
