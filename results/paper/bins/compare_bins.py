#!/usr/bin/env python3
"""Is W = 30 d's low <D> an effect of the heterogeneity bins (docs/reproduction.md, D row)?
Reruns of the size runs with diagnostics.bin = 5 d instead of 10 d (w<W>_l5.toml: the size
run's scene, seed and all, to 2 s) pass through the same states, so D at both bin sides is
compared on the same snapshots over 1-2 s. Reads the size runs' timeseries.csv (10 d bins)
and w<W>_l5_D.csv (5 d bins: time and D, taken from the rerun's timeseries.csv). Errors:
10 blocks of 0.1 s. Then, at each bin side, where does W = 30 d fall against a weighted
line through the wider boxes? Standard library only. Run from results/paper/bins/:
python3 compare_bins.py"""
import csv
import glob
import math
import os
import re
import statistics
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from fit_d import Line  # noqa: E402

START, END, BLOCK = 1.0, 2.0, 0.1


def d_series(path):
    """D by time (rounded to the µs) over START..END."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    d = rows[0].index("D")
    return {round(float(r[0]), 6): float(r[d]) for r in rows[1:] if r[d] and START <= float(r[0]) <= END}


def block_means(series, times):
    """Means of `series` over the BLOCK-long blocks of `times`."""
    blocks = {}
    last = round((END - START) / BLOCK) - 1
    for t in times:
        blocks.setdefault(min(int((t - START) / BLOCK), last), []).append(series[t])
    return [statistics.mean(blocks[k]) for k in sorted(blocks)]


def mean_error(values):
    return statistics.mean(values), statistics.stdev(values) / math.sqrt(len(values))


widths = sorted(int(re.search(r"w(\d+)_l5_D", p).group(1)) for p in glob.glob("w*_l5_D.csv"))
at = {10: {}, 5: {}}
for width in widths:
    coarse = d_series(f"../size/paper_w{width}/timeseries.csv")
    fine = d_series(f"w{width}_l5_D.csv")
    times = sorted(set(coarse) & set(fine))
    b10, b5 = block_means(coarse, times), block_means(fine, times)
    at[10][width], at[5][width] = mean_error(b10), mean_error(b5)
    # Paired: both bin sides see the same states, so the ratio's error is that of the blocks' ratios.
    r, e = mean_error([f / c for f, c in zip(b5, b10)])
    print(
        f"W = {width} d, {len(times)} snapshots over {START}-{END} s: <D> {at[10][width][0]:.4f} ± "
        f"{at[10][width][1]:.4f} at 10 d bins, {at[5][width][0]:.4f} ± {at[5][width][1]:.4f} at 5 d; "
        f"5 d / 10 d {r:.3f} ± {e:.3f}"
    )
wider = [w for w in widths if w > 30]
if 30 in widths and len(wider) >= 2:
    for side in (10, 5):
        expected, spread = Line([(w, *at[side][w]) for w in wider]).at(30)
        d, e = at[side][30]
        print(
            f"{side} d bins: the line through W = {', '.join(map(str, wider))} d gives {expected:.4f} ± {spread:.4f} "
            f"at 30 d; measured {d:.4f} ± {e:.4f}, {d / expected:.2f} of it, "
            f"{(d - expected) / math.hypot(e, spread):+.1f} combined errors"
        )
