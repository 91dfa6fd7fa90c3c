#!/usr/bin/env python3
"""Is <D> linear in W (the paper's Fig. 2a)? A weighted straight line through the size
family (size/family.csv), with W = 30 and 40 d replaced by their seed means
(seeds/w30_seeds.csv, seeds/w40_seeds.csv: the mean of the seeds' <D>, error their spread
over sqrt(n)). Prints slope, chi-squared and residuals over several ranges of W.
Standard library only: python3 results/paper/fit_d.py (from any folder)"""
import csv
import math
import os
import statistics


def read(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def chi2_survival(x, dof):
    """Q(dof/2, x/2), the chance of a chi-squared at least x (series for P)."""
    a, z = dof / 2, x / 2
    term = total = 1 / a
    n = 0
    while term > 1e-15 * total:
        n += 1
        term *= z / (a + n)
        total += term
    return 1 - total * math.exp(-z + a * math.log(z) - math.lgamma(a))


class Line:
    """The weighted least-squares line through (x, y, error) points."""

    def __init__(self, points):
        w = [1 / e**2 for _, _, e in points]
        self.s, self.sx = sum(w), sum(wi * x for wi, (x, _, _) in zip(w, points))
        sy = sum(wi * y for wi, (_, y, _) in zip(w, points))
        self.sxx = sum(wi * x * x for wi, (x, _, _) in zip(w, points))
        sxy = sum(wi * x * y for wi, (x, y, _) in zip(w, points))
        self.det = self.s * self.sxx - self.sx * self.sx
        self.slope = (self.s * sxy - self.sx * sy) / self.det
        self.intercept = (self.sxx * sy - self.sx * sxy) / self.det

    def at(self, x):
        """The line's value at x and its standard error."""
        spread = math.sqrt((self.sxx - 2 * x * self.sx + x * x * self.s) / self.det)
        return self.intercept + self.slope * x, spread


def line(points, label):
    fit = Line(points)
    residuals = [(y - fit.at(x)[0]) / e for x, y, e in points]
    chi2, dof = sum(r * r for r in residuals), len(points) - 2
    print(
        f"{label}: slope {fit.slope:.5f} ± {math.sqrt(fit.s / fit.det):.5f} per d, chi2 {chi2:.1f} "
        f"for {dof} dof, p = {chi2_survival(chi2, dof):.3f}; residuals (errors) "
        + " ".join(f"{r:+.1f}" for r in residuals)
    )


HERE = os.path.dirname(os.path.abspath(__file__))
SEEDS = {30.0: "seeds/w30_seeds.csv", 40.0: "seeds/w40_seeds.csv"}


def seed_values(width):
    """The <D> of each seed at `width` (results/paper/seeds/)."""
    return [float(r["<D>"]) for r in read(os.path.join(HERE, SEEDS[width]))]


def members():
    """(<D>, its error) by W over 1-4 s: size/family.csv, with W = 30 and 40 d as their seed means."""
    by_width = {
        float(r["W [d]"]): (float(r["<D>"]), float(r["<D> stderr"]))
        for r in read(os.path.join(HERE, "size/family.csv"))
    }
    for width in SEEDS:
        d = seed_values(width)
        by_width[width] = (statistics.mean(d), statistics.stdev(d) / math.sqrt(len(d)))
    return by_width


if __name__ == "__main__":
    size = members()
    for width in SEEDS:
        print(f"W = {width:.0f} d: {len(seed_values(width))} seeds, <D> {size[width][0]:.4f} ± {size[width][1]:.4f}")
    points = sorted((w, d, e) for w, (d, e) in size.items())
    line(points, f"{points[0][0]:.0f}-{points[-1][0]:.0f} d")
    line([(w, d, e * (2.6 if w >= 50 else 1)) for w, d, e in points], "the same, errors at W >= 50 d x2.6")
    line([p for p in points if p[0] >= 40], "40 d and up")
    line([p for p in points if p[0] >= 50], "50 d and up")
