#!/usr/bin/env python3
"""Capture speed against Hamaker constant, and the square force with the same capture speed.

For each Hamaker constant A, `riser threshold` bisects the capture speed of two of the
paper's grains (69 um, 2500 kg/m3, E = 10 MPa, e = 0.97) with MFiX's van der Waals
cohesion (inner cut-off z0 = 0.4 nm, R_eq = 2 R*), acting in contact only (outer cut-off 0) and
across gaps up to 100 nm. Then a bisection over `riser threshold --fc` finds the square
force F_c whose capture speed is the same: the paper's group's claim that the square
force is a surrogate for van der Waals (Liu & Hrenya 2018) put to the engine. In contact
the MFiX force is the constant A R_eq/(12 z0^2), so the first column pair should agree to
the bisection's tolerance; the reach across the gap adds pull on the way in and out.

    python3 examples/vdw_equivalence.py [RISER_BINARY] > docs/vdw_table.md
"""
import json
import os
import subprocess
import sys
import tempfile

RISER = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "target", "release", "riser")
BASE = """format = 1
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
[cohesion]
model = "van_der_waals"
hamaker_constant = {A:e}
inner_cutoff = "0.4 nm"
outer_cutoff = "{reach}"
[time]
dt = 1.0e-8
duration = 1.0
"""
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


def main():
    r_eq = 2 * 0.25 * 69e-6  # MFiX's R_eq = 2 R*
    print("| A [J] | F_vdW in contact, A R_eq/(12 z0²) [nN] | reach | v_capture vdW [cm/s] | equivalent F_c [nN] | F_c / F_vdW |")
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as folder:
        for a in [1e-20, 3e-20, 1e-19, 3e-19]:
            contact = a * r_eq / (12 * 0.4e-9 ** 2)
            for reach in ["0 nm", "100 nm"]:
                scene = os.path.join(folder, "vdw.toml")
                with open(scene, "w") as f:
                    f.write(BASE.format(A=a, reach=reach))
                speed = threshold("--scene", scene)
                fc = square_force_with(speed, scene, contact)
                print(f"| {a:.0e} | {contact * 1e9:.1f} | {reach} | {speed * 100:.5f} | {fc * 1e9:.1f} | {fc / contact:.4f} |", flush=True)


if __name__ == "__main__":
    main()
