#!/usr/bin/env python3
"""Is W = 30 d's low <D> an effect of the heterogeneity bins (docs/reproduction.md, D row)?
Reruns of W = 30 and 40 d with diagnostics.bin = 5 d instead of 10 d (w30_l5.toml,
w40_l5.toml: the size runs' scenes, seed and all, to 2 s) pass through the same states, so
D at both bin sides is compared snapshot by snapshot over 1-2 s. Reads the size runs'
timeseries.csv (10 d) and w<W>_l5_D.csv (5 d: time and D of the rerun, extracted from its
timeseries.csv). Errors: blocks of 0.1 s. Standard library only.
Run from results/paper/bins/: python3 compare_bins.py"""
import csv
import math
import statistics

START, END, BLOCK = 1.0, 2.0, 0.1


def d_series(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    t, d = rows[0].index(next(h for h in rows[0] if h.startswith("time"))), rows[0].index("D")
    return {round(float(r[t]), 6): float(r[d]) for r in rows[1:] if r[d] and START <= float(r[t]) <= END}


def block_means(series, times):
    """Means of `series` over the BLOCK-long blocks of `times`."""
    blocks = {}
    last = round((END - START) / BLOCK) - 1
    for t in times:
        blocks.setdefault(min(int((t - START) / BLOCK), last), []).append(series[t])
    return [statistics.mean(blocks[k]) for k in sorted(blocks)]


def mean_error(values):
    return statistics.mean(values), statistics.stdev(values) / math.sqrt(len(values))


ratio = {}
for width in (30, 40):
    coarse = d_series(f"../size/paper_w{width}/timeseries.csv")
    fine = d_series(f"w{width}_l5_D.csv")
    times = sorted(set(coarse) & set(fine))
    b10, b5 = block_means(coarse, times), block_means(fine, times)
    (d10, e10), (d5, e5) = mean_error(b10), mean_error(b5)
    # Paired: both bin sides see the same states, so the ratio's error is that of the blocks' ratios.
    ratio[width] = mean_error([f / c for f, c in zip(b5, b10)])
    print(
        f"W = {width} d, {len(times)} snapshots over {START}-{END} s: <D> at 10 d bins {d10:.4f} ± {e10:.4f}, "
        f"at 5 d bins {d5:.4f} ± {e5:.4f}; ratio 5 d / 10 d {ratio[width][0]:.3f} ± {ratio[width][1]:.3f}"
    )
(r30, e30), (r40, e40) = ratio[30], ratio[40]
print(f"ratio at 30 d over ratio at 40 d: {r30 / r40:.3f} ± {r30 / r40 * math.hypot(e30 / r30, e40 / r40):.3f}")
