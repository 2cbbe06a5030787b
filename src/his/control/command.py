"""The switched controller's command rule (eq 5.1) as one object: node and offline loop.

:class:`SwitchedCommand` holds the gains, the history of the supervisor's configurations
and of the blend weights eta by sample index, and the controller's model of the pressure
unit; :meth:`SwitchedCommand.command` turns one state sample into the command
``u = scale * sat(-(sum_i eta_i K_i) x)``:

- ``active_his``: eta one-hot on the mode the configuration has set, scaled by its
  ``pressure_scale``; disabled while the configuration is passive / locked / switching or
  older than ``config_timeout_s`` (against the state stamp);
- ``full_active``: eta the mode ratios over the four control modes, masked to the modes with
  a gain and renormalised; disabled when older than ``eta_timeout_s``; with a supervisor
  also scaled by its ``pressure_scale`` and disabled while it is stale or switching.

Lock-step (:meth:`SwitchedCommand.inputs_for`): command k uses state k and the eta /
configuration of sample k-1 (those of sample k are computed in parallel); command 0 has no
sample -1 and is disabled. ``hinf_controller_node`` and the offline closed loop
(:func:`his.sim.closed_loop.closed_loop`) both call this object; the "stack equals offline"
tests therefore check the transport, not two copies of the rule.
"""

from collections import OrderedDict
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from his.control.gains import CONTROL_MODES, GainsError, state_feedback, state_indices
from his.control.supervisor import CONFIGS, control_mode_ratios
from his.hydraulics.actuator import PressureUnitModel
from his.models.state import check_state


@dataclass(frozen=True)
class CommandDefaults:
    """Defaults of the command rule; the node's parameter specs and the offline loop read
    them (``eta_timeout_s``, ``config_timeout_s`` in s; ``output_scale``, a factor on every
    command after saturation)."""

    eta_timeout_s: float = 0.05
    config_timeout_s: float = 0.05
    output_scale: float = 1.0

    def settings(self, **overrides):
        """A settings mapping for :class:`SwitchedCommand` (these defaults, overridden)."""
        out = {'eta_timeout_s': self.eta_timeout_s, 'config_timeout_s': self.config_timeout_s,
               'output_scale': self.output_scale}
        out.update({k: v for k, v in overrides.items() if k in out})
        return out


DEFAULTS = CommandDefaults()


class ConfigInput(NamedTuple):
    """A supervisor configuration as the rule needs it (a CircuitConfig, or offline the
    :class:`his.control.supervisor.SupervisorOutput` of a sample)."""

    t: float              #: stamp (s)
    config: int           #: CircuitConfig index (CONFIGS order)
    switching: bool
    pressure_scale: float


class History:
    """Latest items by sample index (lock-step picks index k-1), plus the newest."""

    def __init__(self, size=64):
        self.by_index = OrderedDict()
        self.size = size
        self.latest = None

    def add(self, index, item):
        self.by_index[index] = item
        while len(self.by_index) > self.size:
            self.by_index.popitem(last=False)
        self.latest = item

    def get(self, index):
        return self.by_index.get(index)


def eta_from_mem(ratio):
    """Blend weights (4,) from the 7 MEM ratios (:func:`control_mode_ratios`), None if the
    ratios are not 7 finite numbers."""
    ratio = np.asarray(ratio, dtype=float)
    if ratio.shape != (7,) or not np.isfinite(ratio).all():
        return None
    return control_mode_ratios(ratio)


def eta_from_nn(bounce, pitch, roll):
    """Blend weights (4,) from the NN's bounce/pitch/roll ratios, renormalised; None if
    they do not sum to a finite positive number."""
    eta = np.array([bounce, pitch, roll, 0.0])
    total = eta.sum()
    return eta / total if np.isfinite(total) and total > 0 else None


class SwitchedCommand:
    """Command rule of the switched H-infinity controller (module docstring).

    Parameters
    ----------
    gains : his.control.gains.ControllerGains
    use_supervisor : bool
        Scale by (and wait for) the supervisor's configuration; always on for active_his.
    settings : mapping, optional
        ``eta_timeout_s``, ``config_timeout_s`` (input ages against the state stamp beyond
        which the command is disabled, s) and ``output_scale`` (factor on every command
        after saturation, [0, 1]); read at every command, so the node passes its live
        parameter dict (run-time tunable). Default :meth:`CommandDefaults.settings`.
    history : int
        Samples of configurations / etas kept for the lock-step pick.

    Raises
    ------
    GainsError
        When the gains use the pressure states dp/dp_dot with the full_active architecture.
    """

    def __init__(self, gains, use_supervisor=True, settings=None, history=64):
        self.gains = gains
        self.index = state_indices(gains)
        n = len(self.index)
        # the gains' states as a slice of full_state when they are its first n entries
        self._take = (slice(0, n) if np.array_equal(self.index, np.arange(n))
                      else self.index)
        self.active_his = gains.architecture == 'active_his'
        self.use_supervisor = self.active_his or bool(use_supervisor)
        self.settings = DEFAULTS.settings() if settings is None else settings
        self.has_gain = np.array([m in gains.K for m in CONTROL_MODES])
        self.pcu = None
        if {'dp', 'dp_dot'} & set(gains.state_names):
            if not self.active_his:
                raise GainsError('gains use the pressure states dp/dp_dot, which only the '
                                 'active_his architecture has')
            self.pcu = PressureUnitModel()
        self.configs, self.etas = History(history), History(history)
        self.u_prev = np.zeros(gains.n_inputs)
        self.t_prev = None
        self.cfg_used = self.eta_item_used = None   # inputs behind the last command

    # -- inputs ---------------------------------------------------------------------------
    def add_config(self, sample_index, cfg):
        """Hold the :class:`ConfigInput` of sample ``sample_index``."""
        self.configs.add(sample_index, cfg)

    def add_eta(self, sample_index, t, eta):
        """Hold the blend weights eta (4,) of sample ``sample_index`` stamped ``t`` (s)."""
        self.etas.add(sample_index, (t, eta))

    def inputs_for(self, sample_index, lockstep):
        """``(cfg, eta_item, ready)`` for the state of ``sample_index``.

        Real time: the newest inputs, always ready. Lock-step: those of sample k-1 (none
        for sample 0, ready); ``ready`` False while one that is needed has not arrived.
        """
        if not lockstep:
            return self.configs.latest, self.etas.latest, True
        if sample_index == 0:          # lock-step: no sample -1, so command 0 is disabled
            return None, None, True
        k = sample_index - 1
        cfg = self.configs.get(k) if self.use_supervisor else None
        eta = self.etas.get(k) if not self.active_his else None
        ready = (cfg is not None or not self.use_supervisor) and (
            eta is not None or self.active_his)
        return cfg, eta, ready

    def latest(self):
        """``(cfg, eta_item)``: the newest inputs (lock-step fallback after a timeout)."""
        return self.configs.latest, self.etas.latest

    # -- the rule -------------------------------------------------------------------------
    def command(self, t_ns, q, q_dot, z_g, z_g_dot, cfg, eta_item, step_ns=None):
        """The command for one state sample.

        Parameters
        ----------
        t_ns : int
            State stamp (ns); integer so the pressure-unit step does not jitter.
        step_ns : int, optional
            The same instant on a clock without the producer's jumps (the node's
            :class:`his_ros.time_guard.StampGuard`), for the pressure-unit step; default
            ``t_ns``.
        q, q_dot : array_like (7,); z_g, z_g_dot : array_like (4,)
            The state sample (checked here: :func:`his.models.state.check_state`).
        cfg : ConfigInput or None
        eta_item : (t [s], eta (4,)) or None

        Returns
        -------
        u : ndarray (n_inputs,) or None
            None = disabled (zero command).
        saturated : bool
        name : str
            Active controller: a mode, 'blend' or 'none'.
        fault : str
            '' or why; ``'dropped_wrong_size'`` for a malformed sample.
        eta : ndarray (4,) or None
            The blend weights used.

        The configuration and eta the command used (None where a fault ignored them) are
        left in ``cfg_used`` / ``eta_item_used`` for the controller's status.
        """
        arrays = check_state(q, q_dot, z_g, z_g_dot)
        if arrays[0] is None:
            # 'non-finite state sample' / 'out-of-range state sample' (his.ranges)
            fault = 'dropped_wrong_size' if arrays[1] == 'wrong_size' else \
                f'{arrays[1].replace("_", "-")} state sample'
            return self._out(None, False, 'none', fault, None)
        q, qd, zg, zgd = arrays
        t = t_ns * 1e-9
        dp = dp_dot = 0.0
        step_ns = t_ns if step_ns is None else step_ns
        if self.pcu is not None:               # step from integer ns: epoch float seconds
            self.pcu.advance(0.0 if self.t_prev is None else (step_ns - self.t_prev) * 1e-9,
                             self.u_prev[0])   # would jitter dt by ~0.24 us
            dp, dp_dot = self.pcu.states(self.u_prev[0])
        self.t_prev = step_ns
        # full_state(q, qd, zg, zgd, dp, dp_dot)[self.index], of the arrays check_state
        # has checked (float, shapes (7,), (7,), (4,), (4,)): no second check
        x = np.concatenate((q, qd, zg, zgd, (float(dp), float(dp_dot))))[self._take]
        scale, eta, name, why = 1.0, np.zeros(len(CONTROL_MODES)), 'none', ''
        config = None
        if self.use_supervisor:
            if cfg is None or t - cfg.t > self.settings['config_timeout_s']:
                why = 'no recent CircuitConfig'
            elif cfg.switching:
                why = 'directional valves switching'
            else:
                scale = float(cfg.pressure_scale)
                config = CONFIGS[cfg.config] if 0 <= cfg.config < len(CONFIGS) else None
        if self.active_his:
            if not why and config in CONTROL_MODES:
                if config not in self.gains.K:
                    fault = f'configuration {config!r} has no gain in the gains file'
                    return self._out(None, False, 'none', fault, None, cfg)
                eta[CONTROL_MODES.index(config)] = 1.0
                name = config
            elif not why:
                why = f'circuit {config}'
        elif not why:
            if eta_item is None or t - eta_item[0] > self.settings['eta_timeout_s']:
                why = 'no recent eta'
            else:
                eta = eta_item[1] * self.has_gain
                eta = eta / eta.sum() if eta.sum() > 0 else eta
                name = 'blend'
        if why or not 0 <= scale <= 1:          # NaN compares False: not finite
            fault = '' if why else f'invalid pressure_scale {scale!r}'
            return self._out(None, False, name if not why else 'none', fault, eta, cfg,
                             eta_item)
        u, sat = state_feedback(self.gains, x, eta, scale * self.settings['output_scale'])
        if not np.isfinite(u).all():
            return self._out(None, False, 'none', 'non-finite command', None, cfg)
        return self._out(u, sat, name, '', eta, cfg, eta_item)

    def _out(self, u, sat, name, fault, eta, cfg=None, eta_item=None):
        self.cfg_used, self.eta_item_used = cfg, eta_item
        self.u_prev = np.zeros(self.gains.n_inputs) if u is None else u
        return u, sat, name, fault, eta
