"""Oblique impacts of a sphere with a flat wall in LAMMPS `fix wall/gran granular`
(Hertz with E and nu, Mindlin's no-slip tangential spring, Coulomb friction, no
damping) on `yplane`, for tests/wall_impacts.rs to set beside riser's: Chung & Ooi
(2011) tests 5 and 6.

Usage: python3 wall_impact.py CASES.json > RESULTS.json, where CASES.json holds
{"diameter", "density", "youngs_modulus", "poisson_ratio", "mu", "dt", "steps", "gap",
"cases": [[vx, vn, wz], ...]}: the sphere a gap above the plane y = 0 moving at
(vx, -vn, 0) and spinning at wz about z; each result is its velocity and spin after
the impact and the time it spent in contact, [vx, vy, vz, wx, wy, wz, t_c].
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


def impact(spec, vx, vn, wz):
    d, rho = spec["diameter"], spec["density"]
    length = 6.0 * d
    r = 0.5 * d
    c = 0.5 * length
    lmp = lammps_instance()
    for line in [
        "units si",
        "atom_style sphere",
        "boundary p f p",
        "comm_modify vel yes",
        "atom_modify map array",
        f"region box block 0 {length!r} 0 {length!r} 0 {length!r}",
        "create_box 1 box",
        f"create_atoms 1 single {c!r} {r + spec['gap']!r} {c!r}",
        f"set type 1 diameter {d!r}",
        f"set type 1 density {rho!r}",
        f"set atom 1 vx {vx!r} vy {-vn!r} vz 0.0",
        f"set atom 1 omega 0 0 {wz!r}",
        "pair_style none",
        f"fix 1 all nve/sphere",
        f"fix 2 all wall/gran granular hertz/material {spec['youngs_modulus']!r} 0.0 "
        f"{spec['poisson_ratio']!r} tangential mindlin NULL 0.0 {spec['mu']!r} "
        "damping viscoelastic yplane 0.0 NULL",
        f"timestep {spec['dt']!r}",
        # The time in contact: the share of the run's steps that end with the centre
        # within a radius of the plane.
        f"variable touching equal \"y[1] < {r!r}\"",
        f"fix 3 all ave/time 1 {spec['steps']} {spec['steps']} v_touching",
        f"run {spec['steps']}",
    ]:
        lmp.command(line)
    # The per-atom arrays as ctypes pointers (no numpy needed): atom 0's row.
    v = lmp.extract_atom("v")
    w = lmp.extract_atom("omega")
    row = [float(v[0][k]) for k in range(3)] + [float(w[0][k]) for k in range(3)]
    row.append(lmp.extract_fix("3", 0, 0) * spec["steps"] * spec["dt"])
    lmp.close()
    return row


def main():
    spec = json.load(open(sys.argv[1]))
    json.dump([impact(spec, *case) for case in spec["cases"]], sys.stdout)


if __name__ == "__main__":
    main()
