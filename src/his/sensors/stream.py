"""The sensor models of :mod:`his.sensors.models`, one sample at a time (for a plant node).

:class:`SensorStream` applies a channel's :class:`~his.sensors.models.SensorSpec` in the
same order as ``SensorSpec.apply`` (bias + drift, white noise, anti-alias Butterworth,
saturation, quantisation, dropout), keeping the filter and drift state between samples.
The random draws come in a different order than the batch version, so the two agree in
distribution, not sample for sample (the batch version stays the reference of the tests).
"""

import numpy as np
from scipy.signal import butter, sosfilt, sosfilt_zi

from his.sensors.models import SensorSet


class SensorStream:
    """One channel's sensor model, streamed.

    Parameters
    ----------
    spec : SensorSpec
    fs : float
        Sample rate (Hz).
    rng : numpy.random.Generator
    """

    def __init__(self, spec, fs, rng):
        self.spec, self.fs, self.rng = spec, float(fs), rng
        self.ideal = spec.is_ideal
        self.offset = spec.bias + spec.bias_std * rng.standard_normal()
        self.noise_std = spec.noise_density * np.sqrt(self.fs / 2)
        self.drift_std = spec.bias_drift / np.sqrt(self.fs)
        self.sos = None
        if spec.antialias_order and spec.bandwidth_hz < 0.5 * self.fs:
            self.sos = butter(int(spec.antialias_order), spec.bandwidth_hz, fs=self.fs,
                              output='sos')
        self.zi = None

    def __call__(self, value):
        """The measured value (NaN = dropped out) of a true value (unit of the channel)."""
        if self.ideal or not np.isfinite(value):
            return float(value)
        s = self.spec
        if self.drift_std:
            self.offset += self.drift_std * self.rng.standard_normal()
        y = value + self.offset
        if self.noise_std:
            y += self.noise_std * self.rng.standard_normal()
        if self.sos is not None:
            if self.zi is None:          # started at rest, as the batch version
                self.zi = sosfilt_zi(self.sos) * y
            out, self.zi = sosfilt(self.sos, [y], zi=self.zi)
            y = out[0]
        y = min(max(y, s.range_min), s.range_max)
        if s.resolution:
            y = round(y / s.resolution) * s.resolution
        if s.dropout_rate and self.rng.random() < s.dropout_rate:
            return float('nan')
        return float(y)


class StreamingSensorSet:
    """A :class:`~his.sensors.models.SensorSet`, streamed channel by channel.

    Parameters
    ----------
    sensors : SensorSet
    fs : float
        Sample rate (Hz).

    Each channel's stream is seeded from the set's seed and the channel name, as in
    ``SensorSet.measure``.
    """

    def __init__(self, sensors, fs):
        if not isinstance(sensors, SensorSet):
            raise TypeError('sensors must be a SensorSet')
        self.sensors, self.fs = sensors, float(fs)
        self.streams = {}

    def _stream(self, name):
        st = self.streams.get(name)
        if st is None:
            tag = sum((i + 1) * ord(c) for i, c in enumerate(name))
            rng = np.random.default_rng([int(self.sensors.seed), tag, 1])
            st = self.streams[name] = SensorStream(self.sensors.spec(name), self.fs, rng)
        return st

    def measure(self, values):
        """``{channel: true value}`` -> ``{channel: measured value}`` (NaN = invalid)."""
        return {name: self._stream(name)(v) for name, v in values.items()}
