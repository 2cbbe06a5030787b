#!/usr/bin/env python3
"""Time to safe state and re-arm time of a rig-link cut, from the bag of the rig host.

Reads a bag with ``/his/suspension_measurement`` and ``/his/rig/applied_command`` (both
stamped by rig_bridge_node, e.g. the bag of tests/integration/multihost/
test_rig_link_partition.py) and prints, for the longest gap of the sensor frames (the
cut): its length, how long after the last frame before it the bridge first commanded
SAFE (and why), and how long after the first frame back it was armed again.

Run: ``source env.sh && python tools/rig_cut_figures.py BAG``
"""

import argparse

import numpy as np

from his.bag import BagReader


def stamp_s(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('bag')
    args = ap.parse_args(argv)
    meas, applied = [], []
    with BagReader(args.bag) as reader:
        for topic, _, msg in reader.decoded(['/his/suspension_measurement',
                                          '/his/rig/applied_command']):
            if topic == '/his/suspension_measurement':
                meas.append(stamp_s(msg))
            else:
                applied.append((stamp_s(msg), msg.bridge_state, msg.safe_reason))
    meas = np.sort(np.asarray(meas))
    if len(meas) < 2 or not applied:
        raise SystemExit(f'{args.bag}: needs sensor frames and applied commands')
    k = int(np.argmax(np.diff(meas)))
    last, back = meas[k], meas[k + 1]
    safe = next((a for a in applied if a[0] > last and a[1] == 'safe'), None)
    armed = next((a for a in applied if a[0] > back and a[1] in ('active', 'holding')), None)
    print(f'longest sensor gap {back - last:.3f} s')
    print('SAFE ' + (f'{1e3 * (safe[0] - last):.1f} ms after the last frame ({safe[2]})'
                     if safe else 'never commanded in the gap'))
    print('armed ' + (f'{armed[0] - back:.3f} s after the first frame back ({armed[1]})'
                      if armed else 'never again'))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
