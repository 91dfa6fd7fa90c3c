"""A riser run read by the tools its users post-process with: pandas for the CSV files,
meshio and VTK's own XML readers for the snapshots, xml.etree for the ParaView
collections. Every value is compared with what riser wrote elsewhere (the time series,
the scene) or with the scene's own constants, given on the command line by
tests/clients.rs. Exits non-zero with a message on the first disagreement.

    python3 read_run.py RUN_DIR --particles N --diameter D --density RHO
        --box LX LY LZ --superficial-velocity U [--exported DIR]

With --exported, DIR holds `riser export` of the run's last checkpoint as state.csv,
state.vtu and state.data: pandas, meshio and LAMMPS (its Python module, where
importable) read them and must agree to the bit and with the last time-series row.
"""

import argparse
import ctypes
import math
import os
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import meshio
import numpy as np
import pandas as pd
import vtk
from vtk.util.numpy_support import vtk_to_numpy


def check(condition, message):
    if not condition:
        sys.exit(f"read_run.py: {message}")


def close(a, b, rel, what):
    check(abs(a - b) <= rel * max(abs(a), abs(b), 1e-300), f"{what}: {a!r} vs {b!r} (relative tolerance {rel})")


def collection(path):
    """The (time, file) entries of a .pvd, in order."""
    root = ET.parse(path).getroot()
    check(root.get("type") == "Collection", f"{path}: not a VTK collection")
    return [(float(d.get("timestep")), d.get("file")) for d in root.iter("DataSet")]


def vtk_read(reader_class, path):
    reader = reader_class()
    reader.SetFileName(str(path))
    reader.Update()
    data = reader.GetOutput()
    check(data is not None, f"{path}: VTK read nothing")
    return data


def series_row(series, time):
    """The time-series row written at `time` (printed to 10 digits)."""
    rows = series.index[np.isclose(series["time [s]"], time, rtol=1e-9, atol=1e-15)]
    check(len(rows) == 1, f"no single time-series row at t = {time} s ({len(rows)} found)")
    return series.loc[rows[0]]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("run", type=Path)
    ap.add_argument("--particles", type=int, required=True)
    ap.add_argument("--diameter", type=float, required=True)
    ap.add_argument("--density", type=float, required=True)
    ap.add_argument("--box", type=float, nargs=3, required=True)
    ap.add_argument("--superficial-velocity", type=float, required=True)
    ap.add_argument("--exported", type=Path)
    ap.add_argument("--tables", type=Path, help="folder with family.csv, analyze.json and tradeoff.csv")
    a = ap.parse_args()
    run, n = a.run, a.particles
    mass = a.density * math.pi * a.diameter**3 / 6.0

    # Every CSV loads with a plain read_csv: one header line, numbers below it.
    series = pd.read_csv(run / "timeseries.csv")
    for column in ["time [s]", "step", "ke_x [J]", "v_y [m/s]", "T_y [m2/s2]", "D", "A", "a"]:
        check(column in series.columns, f"timeseries.csv: no column {column!r} in {list(series.columns)}")
    check(series["step"].is_monotonic_increasing, "timeseries.csv: steps out of order")
    impacts = pd.read_csv(run / "impacts.csv")
    check(list(impacts.columns) == ["v_low [m/s]", "v_high [m/s]", "all", "singlet_singlet", "singlet_doublet"],
          f"impacts.csv: columns {list(impacts.columns)}")
    check(impacts["v_high [m/s]"].iloc[-1] == math.inf, "impacts.csv: the last row is not the overflow")
    check((impacts["all"] >= impacts["singlet_singlet"] + impacts["singlet_doublet"]).all(),
          "impacts.csv: tagged impacts exceed all impacts")
    fluctuations = pd.read_csv(run / "fluctuations.csv")
    check(list(fluctuations.columns) == ["c_low", "c_high", "x", "y", "z"],
          f"fluctuations.csv: columns {list(fluctuations.columns)}")
    check(fluctuations["c_low"].iloc[0] == -math.inf and fluctuations["c_high"].iloc[0] == -8.0,
          "fluctuations.csv: the first row is not the lower tail")
    check(fluctuations["c_low"].iloc[-1] == 8.0 and fluctuations["c_high"].iloc[-1] == math.inf,
          "fluctuations.csv: the last row is not the upper tail")
    for axis in "xyz":
        total = int(fluctuations[axis].sum())
        check(total > 0 and total % n == 0, f"fluctuations.csv: {total} {axis} samples, not a multiple of {n}")

    # Particles: meshio and VTK read the same files, every array, and agree with the series.
    entries = collection(run / "snapshots" / "particles.pvd")
    check(len(entries) >= 2, f"particles.pvd lists {len(entries)} files")
    check(all(t0 < t1 for (t0, _), (t1, _) in zip(entries, entries[1:])), "particles.pvd: times not increasing")
    for time, name in entries:
        path = run / "snapshots" / name
        mesh = meshio.read(path)
        check(mesh.points.shape == (n, 3), f"{name}: meshio points {mesh.points.shape}")
        check(mesh.cells[0].type == "vertex" and len(mesh.cells[0].data) == n, f"{name}: meshio cells")
        for array in ["id", "velocity", "radius", "agglomerate"]:
            check(array in mesh.point_data, f"{name}: meshio finds no {array!r} in {list(mesh.point_data)}")
        check((mesh.point_data["id"] == np.arange(n)).all(), f"{name}: ids are not 0..N in order")
        check(np.all(mesh.point_data["radius"] == a.diameter / 2), f"{name}: radii differ from d/2")
        check((mesh.points >= 0).all() and (mesh.points < np.array(a.box)).all(), f"{name}: a particle outside the box")
        close(float(mesh.field_data["TimeValue"][0]), time, 1e-15, f"{name}: TimeValue against particles.pvd")

        grid = vtk_read(vtk.vtkXMLUnstructuredGridReader, path)
        check(grid.GetNumberOfPoints() == n, f"{name}: VTK reads {grid.GetNumberOfPoints()} points")
        point_data = grid.GetPointData()
        names = [point_data.GetArrayName(k) for k in range(point_data.GetNumberOfArrays())]
        check(sorted(names) == ["agglomerate", "id", "radius", "velocity"], f"{name}: VTK point arrays {names}")
        for array in names:
            check(np.array_equal(vtk_to_numpy(point_data.GetArray(array)), mesh.point_data[array]),
                  f"{name}: VTK and meshio disagree on {array!r}")
        check(np.array_equal(vtk_to_numpy(grid.GetPoints().GetData()), mesh.points), f"{name}: positions differ")

        row = series_row(series, time)
        velocity = mesh.point_data["velocity"]
        for k, axis in enumerate("xyz"):
            mean = velocity[:, k].mean()
            close(mean, row[f"v_{axis} [m/s]"], 1e-8, f"{name}: mean v_{axis} against the time series")
            ke = 0.5 * mass * np.sum(velocity[:, k] ** 2)
            close(ke, row[f"ke_{axis} [J]"], 1e-8, f"{name}: ke_{axis} against the time series")
            close(np.mean((velocity[:, k] - mean) ** 2), row[f"T_{axis} [m2/s2]"], 1e-7,
                  f"{name}: T_{axis} against the time series")
        labels = mesh.point_data["agglomerate"]
        in_agglomerates = np.count_nonzero(labels) / n
        close(in_agglomerates, row["A"], 1e-8, f"{name}: fraction in agglomerates A against the time series")

    # The gas: VTK's image reader, the superficial velocity held, the solid volume deposited.
    gas = collection(run / "snapshots" / "gas.pvd")
    check([t for t, _ in gas] == [t for t, _ in entries], "gas.pvd and particles.pvd list different times")
    box_volume = a.box[0] * a.box[1] * a.box[2]
    solid_fraction = n * math.pi * a.diameter**3 / 6.0 / box_volume
    for time, name in gas:
        image = vtk_read(vtk.vtkXMLImageDataReader, run / "snapshots" / name)
        cells = image.GetNumberOfCells()
        spacing = image.GetSpacing()
        dims = [d - 1 for d in image.GetDimensions()]
        check(all(abs(dims[k] * spacing[k] - a.box[k]) <= 1e-12 * a.box[k] for k in range(3)),
              f"{name}: grid {dims} x {spacing} does not span the box {a.box}")
        cell_data = image.GetCellData()
        eps = vtk_to_numpy(cell_data.GetArray("gas_fraction"))
        check(len(eps) == cells and (eps > 0).all() and (eps <= 1).all(), f"{name}: gas fraction outside (0, 1]")
        close(1.0 - eps.mean(), solid_fraction, 1e-9, f"{name}: deposited solid fraction against N V_p / V")
        superficial = vtk_to_numpy(cell_data.GetArray("superficial_velocity"))
        check(superficial.shape == (cells, 3), f"{name}: superficial velocity shape {superficial.shape}")
        if time > 0:
            close(superficial[:, 1].mean(), a.superficial_velocity, 1e-9, f"{name}: mean flux U")
        velocity = vtk_to_numpy(cell_data.GetArray("velocity"))
        check(velocity.shape == (cells, 3) and np.isfinite(velocity).all(), f"{name}: gas velocity")
        field = image.GetFieldData().GetArray("TimeValue")
        close(field.GetValue(0), time, 1e-15, f"{name}: TimeValue against gas.pvd")
    exported = check_exported(a.exported, series.iloc[-1], n, a.box, mass) if a.exported else ""
    if a.tables:
        check_tables(a.tables)
    print(f"read_run.py: {len(entries)} particle and {len(gas)} gas snapshots of {n} particles, "
          f"{len(series)} rows: meshio, VTK and pandas agree with riser{exported}")


def check_tables(folder):
    """`riser analyze --csv` against `riser analyze --json`, and `riser tradeoff`'s table,
    each loaded with a plain read_csv."""
    import json
    family = pd.read_csv(folder / "family.csv")
    report = json.load(open(folder / "analyze.json"))["runs"]
    check(len(family) == len(report) == 1, f"family.csv has {len(family)} rows, analyze.json {len(report)} runs")
    for column, key in [("<A>", "A"), ("<D>", "D"), ("<a>", "a")]:
        close(family[column].iloc[0], report[0][key]["mean"], 1e-9, f"family.csv {column} against analyze --json")
        stderr, want = family[f"{column} stderr"].iloc[0], report[0][key]["stderr"]
        if want is None:  # too few samples for blocks: null in JSON, empty in CSV
            check(math.isnan(stderr), f"family.csv {column} stderr {stderr}, analyze --json null")
        else:
            close(stderr, want, 1e-9, f"family.csv {column} stderr against analyze --json")
    for axis in "xyz":
        shape = report[0]["fluctuation_pdf"][axis]
        for column, key in [("skewness", "skewness"), ("flatness", "flatness"), ("exponent", "exponent")]:
            value = family[f"{column} c_{axis}"].iloc[0]
            want = None if shape is None else shape[key]
            if want is None:  # no fluctuations, or no exponent: null in JSON, empty in CSV
                check(math.isnan(value), f"family.csv {column} c_{axis} {value}, analyze --json null")
            else:
                close(value, want, 1e-9, f"family.csv {column} c_{axis} against analyze --json")
    trade = pd.read_csv(folder / "tradeoff.csv")
    for column in ["knob", "setting", "measure", "value", "relative_cost"]:
        check(column in trade.columns, f"tradeoff.csv: no {column!r} in {list(trade.columns)}")
    check((trade["knob"] == "dt").all() and trade["setting"].nunique() >= 3, "tradeoff.csv: not the dt ladder")


def lammps_instance():
    """A LAMMPS instance from its Python module, or None where it cannot start. PyPI's
    wheel links MPICH's libmpi.so.12, which the mpich wheel installs under
    sys.prefix/lib: load it first so no LD_LIBRARY_PATH is needed."""
    libmpi = os.path.join(sys.prefix, "lib", "libmpi.so.12")
    try:
        if os.path.exists(libmpi):
            ctypes.CDLL(libmpi, mode=ctypes.RTLD_GLOBAL)
        from lammps import lammps
        return lammps(cmdargs=["-log", "none", "-screen", "none"])
    except (ImportError, OSError) as e:
        print(f"read_run.py: LAMMPS does not start here: {e}", file=sys.stderr)
        return None


def check_exported(folder, last_row, n, box, mass):
    """`riser export` of the last checkpoint: CSV, VTU and the LAMMPS data file agree."""
    table = pd.read_csv(folder / "state.csv")
    check(len(table) == n and (table["id"] == np.arange(n)).all(), "state.csv: ids are not 0..N")
    position = table[["x [m]", "y [m]", "z [m]"]].to_numpy()
    velocity = table[["vx [m/s]", "vy [m/s]", "vz [m/s]"]].to_numpy()
    mesh = meshio.read(folder / "state.vtu")
    check(np.array_equal(mesh.points, position), "state.vtu and state.csv: positions differ")
    check(np.array_equal(mesh.point_data["velocity"], velocity), "state.vtu and state.csv: velocities differ")
    check(np.array_equal(mesh.point_data["agglomerate"], table["agglomerate"].to_numpy()), "agglomerate labels differ")
    close(float(mesh.field_data["TimeValue"][0]), last_row["time [s]"], 1e-9, "state.vtu: time against the last row")
    for k, axis in enumerate("xyz"):
        close(0.5 * mass * np.sum(velocity[:, k] ** 2), last_row[f"ke_{axis} [J]"], 1e-8, f"state.csv: ke_{axis}")
    lmp = lammps_instance()
    if lmp is None:
        check(os.environ.get("RISER_CLIENTS") != "required", "RISER_CLIENTS=required but LAMMPS does not start")
        return "; LAMMPS not installed (pip install lammps mpich), its check skipped"
    lmp.commands_string(f"units si\natom_style sphere\nboundary p p p\nread_data {folder / 'state.data'}\nrun 0\n")
    check(lmp.get_natoms() == n, f"LAMMPS reads {lmp.get_natoms()} atoms")
    low, high = lmp.extract_box()[:2]
    check(low == [0.0, 0.0, 0.0] and list(high) == list(box), f"LAMMPS box {low} {high}, not {box}")
    order = np.argsort(lmp.numpy.extract_atom("id"))
    check((lmp.numpy.extract_atom("id")[order] == np.arange(1, n + 1)).all(), "LAMMPS ids are not 1..N")
    check(np.array_equal(lmp.numpy.extract_atom("x")[order], position), "LAMMPS positions differ from riser's")
    check(np.array_equal(lmp.numpy.extract_atom("v")[order], velocity), "LAMMPS velocities differ from riser's")
    check(np.array_equal(2 * lmp.numpy.extract_atom("radius")[order], table["diameter [m]"].to_numpy()),
          "LAMMPS diameters differ")
    close(float(lmp.numpy.extract_atom("rmass")[0]), mass, 1e-15, "LAMMPS mass from diameter and density")
    ke = sum(last_row[f"ke_{axis} [J]"] for axis in "xyz")
    close(lmp.get_thermo("ke"), ke, 1e-8, "LAMMPS's kinetic energy against the time series")
    version = lmp.version()
    lmp.close()
    return f"; LAMMPS {version} reads riser's data file to the bit"


if __name__ == "__main__":
    main()
