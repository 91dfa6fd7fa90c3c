//! `riser export`: a saved state in the formats other tools read, so it leaves riser
//! without Rust. The format follows the target's extension:
//!
//! - `.vtu`: the particles as a VTK XML snapshot ([`super::vtk::write_particles`]);
//! - `.vti`: the gas as a VTK XML image ([`super::vtk::write_gas`]), for a scene with gas;
//! - `.csv`: one row per particle in id order, `id, x [m], y [m], z [m], vx [m/s],
//!   vy [m/s], vz [m/s], diameter [m], density [kg/m3], agglomerate`, and with friction
//!   `wx [rad/s], wy [rad/s], wz [rad/s]`;
//! - `.data` (or `.lmp`): a LAMMPS data file for `units si` and `atom_style sphere`
//!   (`read_data`): Atoms as `id type diameter density x y z`, ids from 1, one atom type,
//!   the periodic box from 0 to L, then Velocities as `id vx vy vz wx wy wz` (the spin
//!   zero without friction).
//!
//! Numbers are printed in the shortest form that reads back to the same double, and
//! velocities are riser's stored ones (the leapfrog's half-step velocity, as in a
//! checkpoint). Every file is written whole or not at all.

use super::vtk;
use crate::sim::Simulation;
use std::io::{self, Write};
use std::path::Path;

/// The formats `riser export` writes, by extension.
pub const EXTENSIONS: &str = ".vtu, .vti, .csv, .data or .lmp";

/// What was written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    VtkParticles,
    VtkGas,
    Csv,
    LammpsData,
}

impl Format {
    /// The format of a target path, by its extension; `None` for any other.
    #[must_use]
    pub fn of(path: &Path) -> Option<Self> {
        match path.extension()?.to_str()? {
            "vtu" => Some(Self::VtkParticles),
            "vti" => Some(Self::VtkGas),
            "csv" => Some(Self::Csv),
            "data" | "lmp" => Some(Self::LammpsData),
            _ => None,
        }
    }
}

/// Storage slots in id order (ids are 0..N each once in a simulation).
fn slots_by_id(sim: &Simulation) -> Vec<usize> {
    let ids = &sim.particles().id;
    let mut slots: Vec<usize> = (0..ids.len()).collect();
    slots.sort_unstable_by_key(|&k| ids[k]);
    slots
}

/// Writes `sim`'s state to `path` in the format its extension names.
///
/// # Errors
/// `InvalidInput` for an extension riser does not write, or `.vti` without gas; otherwise
/// the I/O error of writing.
pub fn export(sim: &Simulation, path: &Path) -> io::Result<Format> {
    let format = Format::of(path).ok_or_else(|| {
        io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("{}: riser exports to {EXTENSIONS} (chosen by the extension)", path.display()),
        )
    })?;
    match format {
        Format::VtkParticles => particles_vtu(sim, path)?,
        Format::VtkGas => {
            if !gas_vti(sim, path)? {
                return Err(io::Error::new(
                    io::ErrorKind::InvalidInput,
                    format!(
                        "{}: this scene has no gas to export; export the particles (.vtu, .csv, .data)",
                        path.display()
                    ),
                ));
            }
        }
        Format::Csv => write_csv(path, sim, &labels(sim))?,
        Format::LammpsData => write_lammps_data(path, sim)?,
    }
    Ok(format)
}

/// Agglomerate labels by id (0 for a singlet), from the bonds of `sim`'s contacts.
fn labels(sim: &Simulation) -> Vec<u32> {
    let bonds = crate::analysis::bonded_contacts(sim.history(), sim.clock().time, sim.scene().diagnostics.bond_time);
    crate::analysis::agglomerate_labels(sim.particles().len(), bonds)
}

/// The particles of `sim` as a VTK XML snapshot ([`vtk::write_particles`]).
pub fn particles_vtu(sim: &Simulation, path: &Path) -> io::Result<()> {
    vtk::write_particles(path, sim.particles(), &labels(sim), sim.clock().time)
}

/// The gas of `sim` as a VTK XML image ([`vtk::write_gas`]); `false` without gas.
pub fn gas_vti(sim: &Simulation, path: &Path) -> io::Result<bool> {
    let Some(g) = sim.gas() else { return Ok(false) };
    let v = &g.state.vel;
    let cells = [g.grid.nx, g.grid.ny, g.grid.nz];
    vtk::write_gas(path, cells, g.grid.dx, &g.state.eps, [&v[0], &v[1], &v[2]], sim.clock().time)?;
    Ok(true)
}

/// The particles as CSV, in id order.
fn write_csv(path: &Path, sim: &Simulation, labels: &[u32]) -> io::Result<()> {
    let p = sim.particles();
    let density = sim.scene().density;
    riser_checkpoints::write_atomically(path, |file| {
        let mut w = csv::Writer::from_writer(file);
        let mut header = vec![
            "id",
            "x [m]",
            "y [m]",
            "z [m]",
            "vx [m/s]",
            "vy [m/s]",
            "vz [m/s]",
            "diameter [m]",
            "density [kg/m3]",
            "agglomerate",
        ];
        if p.spins() {
            header.extend(["wx [rad/s]", "wy [rad/s]", "wz [rad/s]"]);
        }
        w.write_record(&header)?;
        for k in slots_by_id(sim) {
            let id = p.id[k];
            let numbers = [p.x[k], p.y[k], p.z[k], p.vx[k], p.vy[k], p.vz[k], 2.0 * p.radius[k], density];
            let mut record = vec![id.to_string()];
            record.extend(numbers.iter().map(|v| format!("{v:e}")));
            record.push(labels[id as usize].to_string());
            if p.spins() {
                record.extend([p.wx[k], p.wy[k], p.wz[k]].iter().map(|v| format!("{v:e}")));
            }
            w.write_record(&record)?;
        }
        w.flush()
    })?;
    Ok(())
}

/// The state as a LAMMPS data file (`units si`, `atom_style sphere`).
fn write_lammps_data(path: &Path, sim: &Simulation) -> io::Result<()> {
    let (p, scene, clock) = (sim.particles(), sim.scene(), sim.clock());
    let slots = slots_by_id(sim);
    riser_checkpoints::write_atomically(path, |w| {
        writeln!(
            w,
            "LAMMPS data file from riser export: scene {}, step {}, t = {:e} s (units si, atom_style sphere)\n",
            scene.name, clock.step, clock.time
        )?;
        writeln!(w, "{} atoms\n1 atom types\n", p.len())?;
        for (length, axis) in scene.box_size.iter().zip(["x", "y", "z"]) {
            writeln!(w, "0 {length:e} {axis}lo {axis}hi")?;
        }
        writeln!(w, "\nAtoms # sphere\n")?;
        for &k in &slots {
            let (x, y, z) = (p.x[k], p.y[k], p.z[k]);
            writeln!(w, "{} 1 {:e} {:e} {x:e} {y:e} {z:e}", p.id[k] + 1, 2.0 * p.radius[k], scene.density)?;
        }
        writeln!(w, "\nVelocities\n")?;
        for &k in &slots {
            let spin = if p.spins() { [p.wx[k], p.wy[k], p.wz[k]] } else { [0.0; 3] };
            writeln!(
                w,
                "{} {:e} {:e} {:e} {:e} {:e} {:e}",
                p.id[k] + 1,
                p.vx[k],
                p.vy[k],
                p.vz[k],
                spin[0],
                spin[1],
                spin[2]
            )?;
        }
        Ok(())
    })?;
    Ok(())
}
