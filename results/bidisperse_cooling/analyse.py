"""Homogeneous cooling of a bidisperse bed (scenes/bidisperse_cooling.toml), read with pandas.

    python3 results/bidisperse_cooling/analyse.py RUN_DIR EXPORT_DIR SOLID_FRACTION RESTITUTION [MONO_RUN MONO_CSV]

RUN_DIR is the run (its timeseries.csv); EXPORT_DIR holds `riser export` CSVs of its
checkpoints (state-<step>.csv); the solid fraction and restitution are the scene's (`riser
check` prints the first). MONO_RUN, optional, is the same scene with one size (the small
one) and MONO_CSV an export of one of its checkpoints (for its particle count). Prints, and writes to summary.txt beside this script:
- the mixture's temperature T = 2 KE / (3 N) [J per particle] against Haff's law
  T0 / (1 + t/tau)^2 (least squares in log T over the whole run);
- each size's own temperature T_i = m_i <|v - u|^2> / 3 over time, and their ratio, beside
  the ratio kinetic theory predicts for the homogeneous cooling state (Garzo & Dufty 1999):
  the one at which both sizes cool at the same rate, for Maxwellian velocities (closed form
  in `cooling_rates`) with the run's sizes, masses and restitution and the contact values
  chi_ij of the pair correlation from Boublik-Mansoori-Carnahan-Starling-Leland.
"""

import glob
import math
import os
import sys

import numpy as np
import pandas as pd


def haff_fit(t, temperature):
    """tau and T0 minimising the squared error of log T against log(T0 / (1 + t/tau)^2)."""
    best = None
    for tau in np.geomspace(1e-4, 10.0, 4000):
        model = -2.0 * np.log1p(t / tau)
        log_t0 = np.mean(np.log(temperature) - model)
        err = np.sum((np.log(temperature) - log_t0 - model) ** 2)
        if best is None or err < best[0]:
            best = (err, tau, math.exp(log_t0))
    err, tau, t0 = best
    return tau, t0, math.sqrt(err / len(t))


def chi_bmcsl(diameters, numbers, phi):
    """Contact values chi_ij of the pair correlation of a hard-sphere mixture (BMCSL)."""
    n = np.asarray(numbers, float)
    d = np.asarray(diameters, float)
    x = n / n.sum()
    xi2 = np.sum(x * d**2) / np.sum(x * d**3)
    chi = np.empty((len(d), len(d)))
    for i in range(len(d)):
        for j in range(len(d)):
            dij = d[i] * d[j] / (d[i] + d[j])
            chi[i, j] = (
                1.0 / (1.0 - phi)
                + 3.0 * phi * dij * xi2 / (1.0 - phi) ** 2
                + 2.0 * (phi * dij * xi2) ** 2 / (1.0 - phi) ** 3
            )
    return chi


def cooling_rates(ratio, diameters, masses, numbers, chi, e, t_small=1.0):
    """zeta_i [1/s] for T_large / T_small = ratio (species 0 large, 1 small), T_small in J,
    `numbers` as number densities [1/m^3].

    Hard-sphere collisions between Maxwellians of temperatures T_i (energy units): after
    v_i' = v_i - mu_ji (1 + e) (g.k) k, with g = v_i - v_j and v_i = G + mu_ji g (G the pair's
    centre-of-mass velocity, whose mean given g is lambda g, lambda = (T_i - T_j) / (M s^2)),
    particle i gains on average (m_i / 2) mu_ji (1 + e) (g.k)^2 (-2 lambda - mu_ji (1 - e)).
    Weighted by the collision rate n_j sigma_ij^2 chi_ij (g.k) over k on the sphere (4 pi),
    with g.k ~ N(0, s^2), s^2 = T_i/m_i + T_j/m_j, E[(g.k)^3; g.k > 0] = s^3 sqrt(2/pi):
    zeta_i = -sum_j rate_ij / (3/2 T_i). One size gives (4 sqrt(pi)/3) n sigma^2 chi (1 - e^2)
    sqrt(T/m), the textbook cooling rate.
    """
    temps = [ratio * t_small, t_small]
    zeta = []
    for i in range(2):
        rate = 0.0
        for j in range(2):
            total = masses[i] + masses[j]
            mu_ji = masses[j] / total
            s2 = temps[i] / masses[i] + temps[j] / masses[j]
            lam = (temps[i] - temps[j]) / (total * s2)
            sigma = 0.5 * (diameters[i] + diameters[j])
            mean_gain = 0.5 * masses[i] * mu_ji * (1.0 + e) * (-2.0 * lam - mu_ji * (1.0 - e))
            rate += numbers[j] * sigma**2 * chi[i, j] * 4.0 * math.pi * s2**1.5 * math.sqrt(2.0 / math.pi) * mean_gain
        zeta.append(-rate / (1.5 * temps[i]))
    return zeta


def predicted_ratio(diameters, masses, numbers, chi, e):
    """T_large / T_small at which both sizes cool at the same rate (bisection)."""
    lo, hi = 0.5, 4.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        z_large, z_small = cooling_rates(mid, diameters, masses, numbers, chi, e)
        # A hotter large species cools faster relative to the small one.
        if z_large > z_small:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def monodisperse(run, export, diameter, density, phi, e):
    """The same cooling with one size (the small one): Haff fit against the kinetic-theory
    tau = 2 / zeta, zeta = (4 sqrt(pi) / 3) n sigma^2 chi (1 - e^2) sqrt(T / m), chi of
    Carnahan-Starling: how far the theory sits from a soft-sphere run without sizes."""
    series = pd.read_csv(os.path.join(run, "timeseries.csv"))
    t = series["time [s]"].to_numpy()
    mass = density * math.pi / 6.0 * diameter**3
    number_density = phi / (math.pi / 6.0 * diameter**3)
    ke = series[["ke_x [J]", "ke_y [J]", "ke_z [J]"]].sum(axis=1).to_numpy()
    n = len(pd.read_csv(export))
    temperature = 2.0 * ke / (3.0 * n)
    lines = []
    for start in (0.0, 0.04):
        keep = t >= start
        tau, t0, rms = haff_fit(t[keep] - start, temperature[keep])
        chi = (1.0 - 0.5 * phi) / (1.0 - phi) ** 3
        zeta = 4.0 * math.sqrt(math.pi) / 3.0 * number_density * diameter**2 * chi * (1.0 - e * e) * math.sqrt(t0 / mass)
        lines.append(
            f"one size ({n} grains of {diameter:.3e} m), from t = {start} s: fitted tau {tau:.5f} s (rms of log T "
            f"{rms:.4f}), kinetic theory 2 / zeta {2.0 / zeta:.5f} s"
        )
    return lines


def main():
    run, exports, phi, e = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4])
    series = pd.read_csv(os.path.join(run, "timeseries.csv"))
    states = sorted(glob.glob(os.path.join(exports, "state-*.csv")), key=lambda p: int(os.path.basename(p)[6:-4]))
    first = pd.read_csv(states[0])
    n = len(first)
    t = series["time [s]"].to_numpy()
    ke = series[["ke_x [J]", "ke_y [J]", "ke_z [J]"]].sum(axis=1).to_numpy()
    mix = 2.0 * ke / (3.0 * n)
    keep = t > 0.0
    tau, t0, rms = haff_fit(t[keep], mix[keep])
    lines = [
        f"particles {n}, mixture T(0) = {mix[0]:.4e} J, T(end) = {mix[-1]:.4e} J at t = {t[-1]:.3f} s",
        f"Haff fit over 0-{t[-1]:.2f} s: tau = {tau:.5f} s, T0 = {t0:.4e} J, rms of log T {rms:.4f}",
    ]
    # Once the sizes have shared out their energy (the start gives both the same velocity
    # variance, so T_large / T_small = 8 at t = 0): T(t) = T(t1) / (1 + (t - t1)/tau1)^2.
    late = t >= 0.04
    tau1, t1, rms1 = haff_fit(t[late] - 0.04, mix[late])
    rows = []
    for path in states:
        s = pd.read_csv(path)
        s["mass"] = s["density [kg/m3]"] * math.pi / 6.0 * s["diameter [m]"] ** 3
        v = s[["vx [m/s]", "vy [m/s]", "vz [m/s]"]].to_numpy()
        m = s["mass"].to_numpy()
        u = (m[:, None] * v).sum(axis=0) / m.sum()
        s["energy"] = 0.5 * m * ((v - u) ** 2).sum(axis=1)
        groups = s.groupby("diameter [m]")["energy"].mean() * 2.0 / 3.0
        step = int(os.path.basename(path)[6:-4])
        rows.append((step, groups.index.to_numpy(), groups.to_numpy(), s["diameter [m]"].value_counts()))
    diameters = sorted(rows[0][1], reverse=True)
    counts = rows[0][3]
    numbers = [counts[d] for d in diameters]
    density = first["density [kg/m3]"].iloc[0]
    masses = [density * math.pi / 6.0 * d**3 for d in diameters]
    chi = chi_bmcsl(diameters, numbers, phi)
    gamma = predicted_ratio(diameters, masses, numbers, chi, e)
    lines.append(
        f"sizes {diameters[0]:.3e} m x {numbers[0]} and {diameters[1]:.3e} m x {numbers[1]}; "
        f"chi_LL {chi[0,0]:.3f}, chi_LS {chi[0,1]:.3f}, chi_SS {chi[1,1]:.3f} at phi {phi}"
    )
    lines.append(f"kinetic theory (HCS, Maxwellian): T_large / T_small = {gamma:.3f}")
    # Haff's tau = 2 / zeta at the fitted T0, the mixture's T = x_L T_L + x_S T_S.
    volume = sum(c * math.pi / 6.0 * d**3 for c, d in zip(numbers, diameters)) / phi
    density_numbers = [c / volume for c in numbers]
    x_large = numbers[0] / sum(numbers)
    t_small = t0 / (x_large * gamma + 1.0 - x_large)
    zeta = cooling_rates(gamma, diameters, masses, density_numbers, chi, e, t_small)
    lines.append(
        f"kinetic theory Haff tau = 2 / zeta(T0) = {2.0 / zeta[0]:.5f} s (zeta large {zeta[0]:.3f}, small "
        f"{zeta[1]:.3f} 1/s); fitted {tau:.5f} s"
    )
    t_small1 = t1 / (x_large * gamma + 1.0 - x_large)
    zeta1 = cooling_rates(gamma, diameters, masses, density_numbers, chi, e, t_small1)
    lines.append(
        f"from t = 0.04 s on: fitted tau {tau1:.5f} s (T(0.04 s) {t1:.4e} J, rms of log T {rms1:.4f}), "
        f"kinetic theory 2 / zeta {2.0 / zeta1[0]:.5f} s"
    )
    lines.append("step, t [s], T_large [J], T_small [J], T_large / T_small")
    dt = 1e-7
    for step, ds, temps, _ in rows:
        by = dict(zip(ds, temps))
        tl, ts = by[diameters[0]], by[diameters[1]]
        lines.append(f"{step}, {step * dt:.3f}, {tl:.4e}, {ts:.4e}, {tl / ts:.3f}")
    if len(sys.argv) > 6:
        lines += monodisperse(sys.argv[5], sys.argv[6], diameters[1], density, phi, e)
    text = "\n".join(lines) + "\n"
    print(text, end="")
    with open(os.path.join(os.path.dirname(os.path.abspath(__file__)), "summary.txt"), "w") as f:
        f.write(text)


if __name__ == "__main__":
    main()
