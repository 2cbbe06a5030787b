"""his.rig.sample_time.SampleClock: rig stamps onto the bridge's clock.

Frames sampled every 5 ms by the rig, read by a bridge whose cycles run late and drain
several frames at once: the mapped times keep the rig's 5 ms spacing (not the read
times' bunches), are never after the receive time, follow a delayed frame's sample time,
and start a new baseline with a new link epoch (a restarted rig, a new clock)."""

import numpy as np

from his.rig.sample_time import SampleClock

DT = 5_000_000                 # ns, the rig's sample period
DELAY = 300_000                # ns, the fastest one-way delay


def test_drained_bunches_keep_the_rigs_spacing():
    clock = SampleClock()
    rig_t0, bridge_t0 = 7_000_000_000, 123_000_000_000      # unrelated clocks
    stamps = rig_t0 + DT * np.arange(40)
    arrival = bridge_t0 + DT * np.arange(40) + DELAY
    # the bridge reads in bunches: every 4th cycle it is late and takes 4 frames at once
    read = arrival.copy()
    for k in range(0, 40, 4):
        read[k:k + 4] = arrival[k + 3] + 2_000_000
    mapped = np.array([clock.sample_ns(int(s), int(r)) for s, r in zip(stamps, read, strict=True)])
    # the baseline is the fastest frame seen so far; from the first on-time frame on it
    # is the true delay, and the spacing is the rig's
    assert np.all(np.diff(mapped[4:]) == DT)
    assert np.all(mapped <= read)
    # the last frame of a bunch is the fastest: read 2 ms after it arrived
    assert clock.min_offset_ns == bridge_t0 - rig_t0 + DELAY + 2_000_000


def test_a_delayed_frame_keeps_its_sample_time():
    clock = SampleClock()
    for k in range(10):
        clock.sample_ns(1_000 + k * DT, 50_000 + k * DT + DELAY)
    late = clock.sample_ns(1_000 + 10 * DT, 50_000 + 10 * DT + DELAY + 40_000_000)
    assert late == 50_000 + 10 * DT + DELAY          # when it was taken, not when it came


def test_a_new_epoch_starts_a_new_baseline_and_missing_stamps_fall_back():
    clock = SampleClock()
    clock.sample_ns(10 * DT, 10 * DT + DELAY, epoch=0)
    # the rig restarted: its clock starts again near 0, far behind the old baseline
    assert clock.sample_ns(DT, 20 * DT + DELAY, epoch=1) == 20 * DT + DELAY
    assert clock.sample_ns(0, 555) == 555             # no rig stamp: the receive time
    assert clock.sample_ns(5, 0) is None              # no receive time: unknown
