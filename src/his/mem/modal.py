"""Modal analysis of a linear vehicle model and labelling of its modes from their shapes.

The eigendecomposition of the state matrix A (eq 3.8) gives n pairs of complex
conjugate eigenvalues lambda_i and eigenvectors ``[phi_i; lambda_i phi_i]``
(thesis Section 3.5). Each mode is labelled from its shape, never from the
eigenvalue order:

1. Body dominance: the motion of the sprung mass over the corners, ``|L^T phi_m|``,
   against the wheel motion ``|phi_u|``. The n_body modes with the largest share of
   corner motion are the body modes; the others are wheel modes.
2. Pattern: the corner motion (body modes) or the wheel motion (wheel modes) is compared
   with the sign patterns bounce (all in phase), pitch (front against rear), roll (left
   against right) and articulation (diagonals in phase) by the phase-invariant squared
   cosine ``|p^T v|^2 / (|p|^2 |v|^2)``. The labels are the assignment of patterns to modes
   that maximises the total similarity (Hungarian method), so each label is used once.
"""

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from his.errors import ModeLabelError
from his.mem.modes import MODE_NAMES, mode_index, mode_of

_BODY_PATTERN_OF_DOF = {'z_s': 'bounce', 'theta': 'pitch', 'phi': 'roll'}


@dataclass(frozen=True, eq=False)
class ModalAnalysis:
    """Modes of a :class:`~his.models.LinearVehicleModel`.

    Attributes
    ----------
    model : LinearVehicleModel
    eigenvalues : ndarray, shape (n,), complex
        lambda_i with positive imaginary part (rad/s), one per mode, in eigen-solver order.
    shapes : ndarray, shape (n, n), complex
        Column i is the displacement part phi_i of the eigenvector, scaled so that its
        largest-magnitude entry is 1 (real).
    labels : tuple of int
        Motion-mode index (``MODE_NAMES``) of each column.
    body_share : ndarray, shape (n,)
        Share of corner motion that is body motion, in [0, 1].
    similarity : ndarray, shape (n,)
        Squared cosine between each mode's motion and its pattern, in [0, 1].
    """

    model: object
    eigenvalues: np.ndarray
    shapes: np.ndarray
    labels: tuple
    body_share: np.ndarray
    similarity: np.ndarray

    @property
    def natural_frequency_hz(self):
        """Undamped natural frequencies ``|lambda| / 2 pi`` (Hz), shape (n,)."""
        return np.abs(self.eigenvalues) / (2 * np.pi)

    @property
    def damped_frequency_hz(self):
        return np.abs(self.eigenvalues.imag) / (2 * np.pi)

    @property
    def damping_ratio(self):
        """``-Re(lambda) / |lambda|`` (-), shape (n,)."""
        return -self.eigenvalues.real / np.abs(self.eigenvalues)

    @property
    def names(self):
        return tuple(MODE_NAMES[i] for i in self.labels)

    def column_of(self, name):
        """Column of the mode called ``name``, or None if the model lacks that mode."""
        idx = mode_index(name)
        return self.labels.index(idx) if idx in self.labels else None

    def eigenvectors(self):
        """State-space eigenvectors ``[phi_i; lambda_i phi_i]``, shape (2n, n), complex."""
        return np.vstack([self.shapes, self.shapes * self.eigenvalues])

    def table(self):
        """One dict per mode, in ModeEnergy index order (the rows of ``his modes``)."""
        rows = []
        for col in sorted(range(len(self.labels)), key=lambda c: self.labels[c]):
            shape = self.shapes[:, col]
            rows.append({
                'index': int(self.labels[col]),
                'name': MODE_NAMES[self.labels[col]],
                'frequency_hz': float(self.natural_frequency_hz[col]),
                'damped_frequency_hz': float(self.damped_frequency_hz[col]),
                'damping_ratio': float(self.damping_ratio[col]),
                'body_share': float(self.body_share[col]),
                'pattern_similarity': float(self.similarity[col]),
                'mode_shape': {dof: [float(v.real), float(v.imag)]
                               for dof, v in zip(self.model.dof_names, shape, strict=True)},
            })
        return rows


def _patterns(model, group):
    """Candidate sign patterns over the corners for one mode group."""
    sx = np.sign(np.round(model.wheel_x, 9))
    sy = np.sign(np.round(model.wheel_y, 9))
    if group == 'body':
        names = [_BODY_PATTERN_OF_DOF[d] for d in model.body_dofs]
    else:
        names = ['bounce']
        if np.ptp(sx) > 0:
            names.append('pitch')
        if np.ptp(sy) > 0:
            names.append('roll')
        if np.ptp(sx) > 0 and np.ptp(sy) > 0:
            names.append('articulation')
    vec = {'bounce': np.ones_like(sx), 'pitch': sx, 'roll': sy, 'articulation': sx * sy}
    return names, np.array([vec[n] for n in names])


def _similarity(patterns, motion):
    """Squared cosines, shape (n_patterns, n_modes), of real patterns with complex motions."""
    num = np.abs(patterns @ motion) ** 2
    den = np.sum(patterns ** 2, axis=1)[:, None] * np.sum(np.abs(motion) ** 2, axis=0)[None, :]
    return num / np.where(den > 0, den, 1.0)


def _assign(group, names, score, cols):
    rows, picked = linear_sum_assignment(-score)
    out = {}
    for r, c in zip(rows, picked, strict=True):
        out[cols[c]] = (mode_index(mode_of(group, names[r])), score[r, c])
    return out


def modal_analysis(model):
    """Eigen-analysis and shape-based labelling of a linear vehicle model.

    Parameters
    ----------
    model : LinearVehicleModel

    Returns
    -------
    ModalAnalysis

    Raises
    ------
    ModeLabelError
        If a mode is not oscillatory (overdamped), since the MEM needs n conjugate pairs.
    """
    A, _ = model.state_space()
    lam, vec = np.linalg.eig(A)
    n = model.n
    upper = lam.imag > 1e-9 * np.abs(lam)
    if upper.sum() != n:
        raise ModeLabelError(
            f'{model.params.name}: {n - upper.sum()} of {n} modes are overdamped (real '
            f'eigenvalues); the MEM needs {n} oscillatory modes, check the damping c_s')
    lam, vec = lam[upper], vec[:, upper]
    phi = vec[:n]
    peak = phi[np.argmax(np.abs(phi), axis=0), np.arange(n)]
    phi = phi / peak
    corner = model.L.T @ phi[:model.n_body]
    wheel = phi[model.n_body:]
    cn, wn = np.linalg.norm(corner, axis=0), np.linalg.norm(wheel, axis=0)
    body_share = cn / (cn + wn)
    order = np.argsort(-body_share, kind='stable')
    body_cols, wheel_cols = order[:model.n_body], order[model.n_body:]

    labels = {}
    for group, cols, motion in (('body', body_cols, corner), ('wheel', wheel_cols, wheel)):
        names, pats = _patterns(model, group)
        if len(names) != len(cols):
            raise ModeLabelError(f'{model.params.name}: {len(cols)} {group} modes but '
                                 f'{len(names)} patterns {names}')
        labels.update(_assign(group, names, _similarity(pats, motion[:, cols]), list(cols)))
    label_list = tuple(labels[c][0] for c in range(n))
    sim = np.array([labels[c][1] for c in range(n)])
    return ModalAnalysis(model=model, eigenvalues=lam, shapes=phi, labels=label_list,
                         body_share=body_share, similarity=sim)
