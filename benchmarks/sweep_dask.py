"""Benchmark: the same 6-point viscometer sweep on 2 Dask workers vs 1.

The six points are the SPH cell (24 particles across 1 mm) at q1 = 10, 12, ..., 20: all
limited by the viscous time step, so each takes the same number of steps
(steps = Fo d²/ν / (0.0625 h²/ν) does not depend on ν) and the ideal
speed-up on 2 workers is 2.  Both runs start from an empty output
directory (no resume) and include the LocalCluster start-up.

Usage::

    python benchmarks/sweep_dask.py            # prints the ratio; target >= 1.7
    python benchmarks/sweep_dask.py --json

The machine's load average is printed beside the ratio: other processes on
the cores make the 2-worker run slower, so rerun if it was disturbed.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from multiscale import sweep  # noqa: E402

Q1 = [10.0, 12.0, 14.0, 16.0, 18.0, 20.0]
TARGET = 1.7


def run(workers: int, resolution: int) -> dict:
    pts = sweep.grid("sph", [("q1", Q1)], fixed={"resolution": resolution})
    with tempfile.TemporaryDirectory(prefix="multiscale-bench-sweep-") as tmp:
        t0 = time.perf_counter()
        s = sweep.execute(pts, tmp, workers=workers, plot=False, log=None)
        wall = time.perf_counter() - t0
    if s.n_failed:
        raise SystemExit(f"benchmark points failed: {s.failed}")
    return {"workers": workers, "wall_time": wall, "point_times": [r["wall_time"] for r in s.ran],
            "sum_point_times": sum(r["wall_time"] for r in s.ran)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="6-point sweep on 2 Dask workers vs 1")
    ap.add_argument("--resolution", type=int, default=24,
                    help="particles across the gap (default 24: ~8 s per point, so the cluster start-up is small)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    load0 = os.getloadavg()
    one = run(1, args.resolution)
    two = run(2, args.resolution)
    load1 = os.getloadavg()
    ratio = one["wall_time"] / two["wall_time"]
    res = {"one_worker": one, "two_workers": two, "speedup": ratio, "target": TARGET,
           "cpu_count": os.cpu_count(), "loadavg_before": load0, "loadavg_after": load1}
    if args.json:
        print(json.dumps(res, indent=2))
    else:
        print(f"6-point sweep (quick cell, {args.resolution} particles across the gap):")
        print(f"  1 worker : {one['wall_time']:6.1f} s  (points {', '.join(f'{t:.1f}' for t in one['point_times'])})")
        print(f"  2 workers: {two['wall_time']:6.1f} s  (points {', '.join(f'{t:.1f}' for t in two['point_times'])})")
        print(f"  speed-up : {ratio:.2f}x (target >= {TARGET}); load average before {load0[0]:.2f}, "
              f"after {load1[0]:.2f} on {os.cpu_count()} cores")
    return 0


if __name__ == "__main__":
    sys.exit(main())
