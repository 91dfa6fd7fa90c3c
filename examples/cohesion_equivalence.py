#!/usr/bin/env python3
"""Capture speed against a cohesion model's strength, and the square force with the same capture speed.

The paper's group showed the square force to be a surrogate for van der Waals cohesion (Liu
& Hrenya 2018); this puts that claim, and the same question for JKR, to the engine. For two
of the paper's grains (69 um, 2500 kg/m3, Hertz with E = 10 MPa, nu = 0.22, e = 0.97,
dt = 1e-8 s), `riser threshold` bisects the capture speed with

- `vdw`: MFiX's van der Waals (inner cut-off z0 = 0.4 nm, R_eq = 2 R*) for several Hamaker
  constants A, acting in contact only (outer cut-off 0) and across gaps up to 100 nm. In
  contact the MFiX force is the constant A R_eq/(12 z0^2), so the in-contact-only rows
  must agree with the square force of that value to the bisection's tolerance;
- `jkr`: JKR adhesion for several surface energies gamma (pull-off force
  F_po = 3 pi gamma R*), letting go at the neck's end;

then a bisection over `riser threshold --fc` finds the square force F_c whose capture
speed is the same. With `jkr`, a last bisection finds the gamma that captures as the
paper's F_c = 680 nN does.

    python3 examples/cohesion_equivalence.py vdw|jkr [RISER_BINARY] > table.md
"""
import json
import math
import os
import subprocess
import sys
import tempfile

RISER = sys.argv[2] if len(sys.argv) > 2 else os.path.join(os.path.dirname(__file__), "..", "target", "release", "riser")
MATERIAL = """format = 1
[particles]
diameter = "69 um"
density = 2500.0
count = 2
[box]
size = ["8 d", "8 d", "8 d"]
[contact]
model = "hertz"
restitution = 0.97
youngs_modulus = 1.0e7
poisson_ratio = 0.22
[time]
dt = 1.0e-8
duration = 1.0
"""
VDW = """[cohesion]
model = "van_der_waals"
hamaker_constant = {A:e}
inner_cutoff = "0.4 nm"
outer_cutoff = "{reach}"
"""
JKR = """[cohesion]
model = "jkr"
surface_energy = {gamma:e}
"""
R_EFF = 0.25 * 69e-6
TOLERANCE = "1e-5"


def threshold(*args):
    out = subprocess.run([RISER, "threshold", "--json", "--tolerance", TOLERANCE, *args], check=True,
                         capture_output=True, text=True).stdout
    return json.loads(out)["capture_speed_m_s"]


def square_force_with(speed, scene, guess):
    """F_c [N] whose capture speed (same material and dt, scene's restitution) is `speed`,
    bisected in log F_c between guess/5 and 5 guess to 1e-4."""
    lo, hi = guess / 5, 5 * guess
    for _ in range(60):
        mid = (lo * hi) ** 0.5
        if threshold("--scene", scene, "--fc", f"{mid:e}") < speed:
            lo = mid
        else:
            hi = mid
        if hi / lo - 1.0 < 1e-4:
            break
    return (lo * hi) ** 0.5


def scene_file(folder, cohesion):
    path = os.path.join(folder, "scene.toml")
    with open(path, "w") as f:
        f.write(MATERIAL + cohesion)
    return path


def van_der_waals(folder):
    r_eq = 2 * R_EFF  # MFiX's R_eq = 2 R*
    print("| A [J] | F_vdW in contact, A R_eq/(12 z0²) [nN] | reach | v_capture vdW [cm/s] | equivalent F_c [nN] | F_c / F_vdW |")
    print("|---|---|---|---|---|---|")
    for a in [1e-20, 3e-20, 1e-19, 3e-19]:
        contact = a * r_eq / (12 * 0.4e-9 ** 2)
        for reach in ["0 nm", "100 nm"]:
            scene = scene_file(folder, VDW.format(A=a, reach=reach))
            speed = threshold("--scene", scene)
            fc = square_force_with(speed, scene, contact)
            print(f"| {a:.0e} | {contact * 1e9:.1f} | {reach} | {speed * 100:.5f} | {fc * 1e9:.1f} | {fc / contact:.4f} |", flush=True)


def jkr(folder):
    print("| γ [J/m²] | F_po = 3π γ R* [nN] | v_capture JKR [cm/s] | equivalent F_c [nN] | F_c / F_po |")
    print("|---|---|---|---|---|")
    for gamma in [1e-3, 2e-3, 4.2e-3, 1e-2, 2e-2]:
        pull_off = 3 * math.pi * gamma * R_EFF
        scene = scene_file(folder, JKR.format(gamma=gamma))
        speed = threshold("--scene", scene)
        fc = square_force_with(speed, scene, 4 * pull_off)
        print(f"| {gamma:.1e} | {pull_off * 1e9:.1f} | {speed * 100:.5f} | {fc * 1e9:.1f} | {fc / pull_off:.3f} |", flush=True)
    # The surface energy that captures as the paper's square force of 680 nN does.
    target = threshold("--scene", scene, "--fc", "6.8e-7")
    lo, hi = 1e-4, 4.2e-3
    while hi / lo - 1.0 > 1e-4:
        mid = (lo * hi) ** 0.5
        if threshold("--scene", scene_file(folder, JKR.format(gamma=mid))) < target:
            lo = mid
        else:
            hi = mid
    gamma = (lo * hi) ** 0.5
    print(f"\nThe paper's F_c = 680 nN (capture at {target * 100:.5f} cm/s) captures as JKR with "
          f"γ = {gamma:.4e} J/m² (F_po = {3 * math.pi * gamma * R_EFF * 1e9:.1f} nN).")


def main():
    model = sys.argv[1] if len(sys.argv) > 1 else ""
    if model not in ("vdw", "jkr"):
        sys.exit("usage: cohesion_equivalence.py vdw|jkr [RISER_BINARY]")
    with tempfile.TemporaryDirectory() as folder:
        {"vdw": van_der_waals, "jkr": jkr}[model](folder)


if __name__ == "__main__":
    main()
