"""When each rig sample was taken, on the bridge's monotonic clock.

The rig stamps every sensor frame on its own clock; the bridge knows when it read the
frame. A bridge cycle that runs late drains several frames at once, so the read time is
not the sample time, and frames stamped with the cycle's clock would all carry the same
stamp (a state estimator then sees a zero step and drops them). :class:`SampleClock`
maps the rig's stamp to the bridge's clock with the smallest offset seen (receive time
minus rig stamp: the fastest frame's one-way delay, the same baseline as the watchdog's
``delayed`` check), so the frames keep the rig's own spacing; no clock synchronisation
is needed, and the mapped time is never later than the frame's receive time. A new link
epoch (the rig restarted, its clock with it) starts a new baseline.
"""


class SampleClock:
    """Rig sample stamps -> bridge monotonic time (ns).

    Attributes
    ----------
    min_offset_ns : int or None
        Smallest ``rx_ns - stamp_ns`` of the current epoch (ns).
    """

    def __init__(self):
        self.min_offset_ns = None
        self._epoch = None

    def sample_ns(self, stamp_ns, rx_ns, epoch=0):
        """The bridge monotonic time (ns) of the sample a frame carries.

        Parameters
        ----------
        stamp_ns : int
            The frame's rig stamp (ns, rig clock); 0 = none.
        rx_ns : int
            When the bridge received it (ns, its monotonic clock); 0 = unknown.
        epoch : hashable
            The link epoch (a change resets the baseline).

        Returns
        -------
        int or None
            ``stamp_ns + min_offset_ns``, the receive time without a rig stamp, None with
            neither.
        """
        if epoch != self._epoch:
            self._epoch, self.min_offset_ns = epoch, None
        if not rx_ns:
            return None
        if not stamp_ns:
            return rx_ns
        offset = rx_ns - stamp_ns
        if self.min_offset_ns is None or offset < self.min_offset_ns:
            self.min_offset_ns = offset
        return stamp_ns + self.min_offset_ns
