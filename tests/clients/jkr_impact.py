"""Head-on impacts of two equal spheres in LAMMPS `pair granular` with JKR adhesion
(`jkr E 0 nu gamma`, no damping), for tests/jkr.rs to set beside riser's: rebound or
capture against the neck's hysteresis speed.

Usage: python3 jkr_impact.py CASES.json > RESULTS.json, where CASES.json holds
{"diameter", "density", "youngs_modulus", "poisson_ratio", "surface_energy", "dt",
"steps", "gap", "cases": [vn, ...]}: sphere 1 at vx = vn/2, sphere 2 at -vn/2, `gap`
apart; each result is [v_x of sphere 2 - v_x of sphere 1 after `steps`, centre distance
minus the diameter at the end].
"""
import json
import sys

from oblique_impact import two_spheres


def impact(spec, vn):
    lmp = two_spheres(
        spec,
        [[0.5 * vn, 0.0, 0.0], [-0.5 * vn, 0.0, 0.0]],
        f"jkr {spec['youngs_modulus']!r} 0.0 {spec['poisson_ratio']!r} {spec['surface_energy']!r} "
        "tangential linear_nohistory 0.0 0.0 damping viscoelastic",
    )
    d = spec["diameter"]
    ids = lmp.numpy.extract_atom("id")
    x = lmp.numpy.extract_atom("x")
    v = lmp.numpy.extract_atom("v")
    rows = {int(ids[k]): (float(x[k][0]), float(v[k][0])) for k in range(2)}
    lmp.close()
    return [rows[2][1] - rows[1][1], rows[2][0] - rows[1][0] - d]


def main():
    spec = json.load(open(sys.argv[1]))
    json.dump([impact(spec, vn) for vn in spec["cases"]], sys.stdout)


if __name__ == "__main__":
    main()
