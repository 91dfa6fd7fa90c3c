"""Oblique impacts of two equal spheres in LAMMPS `pair granular` (Hertz with E and nu,
Mindlin's no-slip tangential spring, Coulomb friction, no damping), for
tests/friction.rs to set beside riser's: Chung & Ooi (2011) test 5 between spheres.

Usage: python3 oblique_impact.py CASES.json > RESULTS.json, where CASES.json holds
{"diameter", "density", "youngs_modulus", "poisson_ratio", "mu", "dt", "steps",
"gap", "rolling": null or [k_r, gamma_r, mu_r], "cases": [[vn, vt, wz1, wz2], ...]}:
sphere 1 at vx = vn/2, vy = vt/2 spinning at wz1 about z, sphere 2 at the opposite
velocity spinning at wz2; each result is the pair's velocities and spins
after the impact, [[vx, vy, vz, wx, wy, wz] of sphere 1, of sphere 2].
"""
import ctypes
import json
import os
import sys


def lammps_instance():
    # PyPI's wheel links MPICH's libmpi.so.12, which the mpich wheel installs under
    # sys.prefix/lib: load it first so no LD_LIBRARY_PATH is needed.
    libmpi = os.path.join(sys.prefix, "lib", "libmpi.so.12")
    if os.path.exists(libmpi):
        ctypes.CDLL(libmpi, mode=ctypes.RTLD_GLOBAL)
    from lammps import lammps
    return lammps(cmdargs=["-log", "none", "-screen", "none"])


def two_spheres(spec, velocities, pair_coeff):
    """A LAMMPS instance with the spec's two spheres, `gap` apart along x in a periodic
    8 d box, at `velocities` [[vx, vy, wz] of sphere 1, of sphere 2], under `pair_style
    granular` with `pair_coeff`, run for the spec's steps by `fix nve/sphere`."""
    d, rho = spec["diameter"], spec["density"]
    length = 8.0 * d
    r = 0.5 * d
    gap = spec["gap"]
    c = 0.5 * length
    lmp = lammps_instance()
    lines = [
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
    ]
    for atom, (vx, vy, wz) in enumerate(velocities, start=1):
        lines += [f"set atom {atom} vx {vx!r} vy {vy!r}", f"set atom {atom} omega 0 0 {wz!r}"]
    lines += [
        "pair_style granular",
        f"pair_coeff * * {pair_coeff}",
        f"neighbor {0.2 * d!r} bin",
        "fix 1 all nve/sphere",
        f"timestep {spec['dt']!r}",
        f"run {spec['steps']}",
    ]
    for line in lines:
        lmp.command(line)
    return lmp


def impact(spec, vn, vt, wz1, wz2):
    roll = spec.get("rolling")
    rolling = "" if roll is None else f" rolling sds {roll[0]!r} {roll[1]!r} {roll[2]!r}"
    lmp = two_spheres(
        spec,
        [[0.5 * vn, 0.5 * vt, wz1], [-0.5 * vn, -0.5 * vt, wz2]],
        f"hertz/material {spec['youngs_modulus']!r} 0.0 {spec['poisson_ratio']!r} "
        f"tangential mindlin NULL 0.0 {spec['mu']!r} damping viscoelastic{rolling}",
    )
    ids = lmp.numpy.extract_atom("id")
    v = lmp.numpy.extract_atom("v")
    w = lmp.numpy.extract_atom("omega")
    rows = {int(ids[k]): [*map(float, v[k]), *map(float, w[k])] for k in range(2)}
    lmp.close()
    return [rows[1], rows[2]]


def main():
    spec = json.load(open(sys.argv[1]))
    json.dump([impact(spec, *case) for case in spec["cases"]], sys.stdout)


if __name__ == "__main__":
    main()
