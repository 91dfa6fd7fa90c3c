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

from oblique_impact import lammps_instance


def impact(spec, vn):
    d, rho = spec["diameter"], spec["density"]
    length = 8.0 * d
    r = 0.5 * d
    gap = spec["gap"]
    c = 0.5 * length
    lmp = lammps_instance()
    for line in [
        "units si",
        "atom_style sphere",
        "boundary p p p",
        "comm_modify vel yes",
        f"region box block 0 {length!r} 0 {length!r} 0 {length!r}",
        "create_box 1 box",
        f"create_atoms 1 single {c - r - 0.5 * gap!r} {c!r} {c!r}",
        f"create_atoms 1 single {c + r + 0.5 * gap!r} {c!r} {c!r}",
        f"set type 1 diameter {d!r}",
        f"set type 1 density {rho!r}",
        "velocity all set 0 0 0",
        f"set atom 1 vx {0.5 * vn!r}",
        f"set atom 2 vx {-0.5 * vn!r}",
        "pair_style granular",
        f"pair_coeff * * jkr {spec['youngs_modulus']!r} 0.0 {spec['poisson_ratio']!r} {spec['surface_energy']!r} "
        "tangential linear_nohistory 0.0 0.0 damping viscoelastic",
        f"neighbor {0.2 * d!r} bin",
        "fix 1 all nve/sphere",
        f"timestep {spec['dt']!r}",
        f"run {spec['steps']}",
    ]:
        lmp.command(line)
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
