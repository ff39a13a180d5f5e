"""
Where a node process's Python time goes, from ``bench_companion.py --py-spy DIR``.

Run: ``python benchmarks/profile_summary.py DIR [DIR ...]``. Prints, for every
py-spy ``raw`` file (collapsed stacks, one ``frames count`` line each), the share of
the samples per callback of ours (the outermost ``*Node.<method>`` frame of
``dmp_otsa_ros/nodes``) and, inside each callback, per kind of work: rclpy's
``Publisher.publish``, the take of a message, ``ros/convert.py`` (and ``cdr.py``),
``core/``, ``mavlink/``, pymavlink, filterpy, numpy, other rclpy, the rest of ours.
A sample with no callback of ours is the executor's (rclpy waiting, taking and
dispatching) or the start-up. Only threads running Python are sampled: the DDS
threads' C++ time is not in the files (the process CPU of bench_companion is).
"""

from __future__ import annotations

import argparse
import collections
import os
import re

_CALLBACK = re.compile(r'^(\w+Node\.\w+) \(dmp_otsa_ros/nodes/')
KINDS = (                                # (kind, test on one frame), first match from the root
    ('publish', lambda f: f.startswith('Publisher.publish ')),
    ('take', lambda f: 'take_message' in f or f.startswith('PolledSubscription.take ')
     or '_take_subscription' in f),
    ('convert', lambda f: '/ros/convert.py' in f or '/ros/cdr.py' in f),
    ('core', lambda f: 'dmp_otsa_ros/core/' in f),
    ('mavlink', lambda f: 'dmp_otsa_ros/mavlink/' in f),
    ('pymavlink', lambda f: 'pymavlink' in f),
    ('filterpy', lambda f: 'filterpy' in f),
    ('numpy', lambda f: 'numpy' in f),
    ('rclpy', lambda f: 'rclpy/' in f),
)


def summarise(path: str):
    """Return (total samples, {callback: count}, {callback: {kind: count}})."""
    total = 0
    per_callback = collections.Counter()
    per_kind = collections.defaultdict(collections.Counter)
    with open(path) as f:
        for line in f:
            stack, _, count = line.rstrip('\n').rpartition(' ')
            if not stack:
                continue
            n = int(count)
            total += n
            frames = stack.split(';')
            callback, below = None, []
            for i, frame in enumerate(frames):
                m = _CALLBACK.match(frame)
                if m:
                    callback, below = m.group(1), frames[i + 1:]
                    break
            if callback is None:
                per_callback['(executor, no callback of ours)'] += n
                continue
            per_callback[callback] += n
            kind = next((k for frame in below for k, test in KINDS if test(frame)), 'own')
            per_kind[callback][kind] += n
    return total, per_callback, per_kind


def main(argv=None) -> int:
    """Print the summary of every raw py-spy file in the given directories."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('dirs', nargs='+')
    args = parser.parse_args(argv)
    for directory in args.dirs:
        for name in sorted(os.listdir(directory)):
            if not name.endswith('.txt'):
                continue
            total, per_callback, per_kind = summarise(os.path.join(directory, name))
            if not total:
                continue
            print(f'\n{name}: {total} samples')
            for callback, n in per_callback.most_common():
                kinds = ', '.join(f'{k} {100 * c / total:.0f} %'
                                  for k, c in per_kind[callback].most_common())
                more = f'  ({kinds})' if kinds else ''
                print(f'  {100 * n / total:5.1f} %  {callback}{more}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
