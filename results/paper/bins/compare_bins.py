#!/usr/bin/env python3
"""Is W = 30 d's low <D> an effect of the heterogeneity bins (docs/reproduction.md, D row)?
Reruns of the size runs (W = 30, 40, 50, 60 d) with diagnostics.bin = 5 d instead of 10 d (w<W>_l5.toml: the size
run's scene, seed and all, to 2 s) pass through the same states, so D at both bin sides is
compared on the same snapshots over 1-2 s. Reads the size runs' timeseries.csv (10 d bins)
and w<W>_l5_D.csv (5 d bins: time and D, taken from the rerun's timeseries.csv). Errors:
10 blocks of 0.1 s. Then, at each bin side, where does W = 30 d fall against a weighted
line through the wider boxes, and how far does correcting its 1-4 s seed mean for the bins
move it (fit_d.py's line)? Standard library only:
python3 results/paper/bins/compare_bins.py (from any folder)"""
import csv
import glob
import math
import os
import re
import statistics
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, ".."))
from fit_d import Line, members  # noqa: E402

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


widths = sorted(int(re.search(r"w(\d+)_l5_D", p).group(1)) for p in glob.glob(os.path.join(HERE, "w*_l5_D.csv")))
at = {10: {}, 5: {}}
ratio = {}
for width in widths:
    coarse = d_series(os.path.join(HERE, f"../size/paper_w{width}/timeseries.csv"))
    fine = d_series(os.path.join(HERE, f"w{width}_l5_D.csv"))
    times = sorted(set(coarse) & set(fine))
    b10, b5 = block_means(coarse, times), block_means(fine, times)
    at[10][width], at[5][width] = mean_error(b10), mean_error(b5)
    # Paired: both bin sides see the same states, so the ratio's error is that of the blocks' ratios.
    ratio[width] = r, e = mean_error([f / c for f, c in zip(b5, b10)])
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
# If the wide boxes' bins scale D by a common ratio, how would W = 30 d's D read at 10 d bins
# had its bins scaled it alike? Its 1-4 s seed mean so corrected, against the 40-110 d line.
wide = [w for w in widths if w >= 50]
if 30 in widths and wide:
    weights = [1 / ratio[w][1] ** 2 for w in wide]
    common = sum(wt * ratio[w][0] for wt, w in zip(weights, wide)) / sum(weights)
    common_error = 1 / math.sqrt(sum(weights))
    r30, e30 = ratio[30]
    scale, scale_error = r30 / common, r30 / common * math.hypot(e30 / r30, common_error / common)
    print(
        f"5 d / 10 d at W >= 50 d: {common:.3f} ± {common_error:.3f}; at 30 d {r30:.3f} ± {e30:.3f}, "
        f"{(r30 - common) / math.hypot(e30, common_error):+.1f} combined errors above; so 10 d bins read "
        f"W = 30 d's D {1 / scale:.2f} times what bins scaling it as the wider boxes' would"
    )
    size = members()
    d, e = size[30.0]
    corrected, corrected_error = d * scale, d * scale * math.hypot(e / d, scale_error / scale)
    expected, spread = Line([(w, *size[w]) for w in sorted(size) if w >= 40]).at(30)
    print(
        f"1-4 s: W = 30 d's seed mean {d:.4f} ± {e:.4f}, so corrected {corrected:.4f} ± {corrected_error:.4f}; "
        f"the 40-110 d line gives {expected:.4f} ± {spread:.4f} at 30 d "
        f"({(corrected - expected) / math.hypot(corrected_error, spread):+.1f} combined errors; uncorrected "
        f"{(d - expected) / math.hypot(e, spread):+.1f})"
    )
