//! Snapshots for ParaView: legacy VTK files (format version 3.0), binary big-endian as
//! the legacy format requires.
//!
//! - [`write_particles`]: POLYDATA, one vertex per particle at its centre, with point
//!   data `id`, `velocity`, `radius` and `agglomerate`. Rows are in id order, so a file
//!   does not depend on how the particles happen to be stored.
//! - [`write_gas`]: STRUCTURED_POINTS over the gas grid, with cell data `gas_fraction`
//!   and the gas `velocity` at cell centres.
//!
//! Both write a temporary file in the target's directory, sync it and rename it over
//! the target, so a reader (or a crash) only ever sees a whole file, old or new.
//!
//! From a run, with `sim: Simulation` and bonds from the contact history:
//!
//! ```ignore
//! let labels = riser::analysis::agglomerate_labels(sim.particles.len(), bonds);
//! riser::run::vtk::write_particles(&dir.join("particles_000042.vtk"), &sim.particles, &labels)?;
//! if let Some(g) = &sim.gas {
//!     let v = &g.state.vel;
//!     let cells = [g.grid.nx, g.grid.ny, g.grid.nz];
//!     riser::run::vtk::write_gas(&dir.join("gas_000042.vtk"), cells, g.grid.dx, &g.state.eps, [&v[0], &v[1], &v[2]])?;
//! }
//! ```

use riser_kernels::Particles;
use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::Path;

/// The first line of every legacy VTK file this writes.
pub const HEADER: &str = "# vtk DataFile Version 3.0";

/// Most particles one file can hold: the vertex list's size, 2 N, is a VTK `int`.
pub const MAX_PARTICLES: usize = (i32::MAX / 2) as usize;

fn invalid(message: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, message)
}

/// Writes the particles as vertices with point data, in id order:
///
/// - `id` (unsigned_int): the particle's id, so row k holds id k;
/// - `velocity` (double vectors) [m/s]: the stored velocity (the leapfrog's half-step
///   velocity, as in a checkpoint);
/// - `radius` (double) [m];
/// - `agglomerate` (unsigned_int): `labels[id]`, 0 for a singlet (as
///   [`crate::analysis::agglomerate_labels`] numbers them).
///
/// Positions are the wrapped ones, in [0, L) of the periodic box [m].
///
/// # Errors
/// `InvalidInput` if the ids are not 0..N each once, if there are more than
/// [`MAX_PARTICLES`], or if `labels` does not have one entry per particle; otherwise the
/// I/O error of writing or renaming.
pub fn write_particles(path: &Path, particles: &Particles, labels: &[u32]) -> io::Result<()> {
    let n = particles.len();
    if labels.len() != n {
        return Err(invalid(format!(
            "agglomerate labels: {} given for {n} particles; give one label per particle id",
            labels.len()
        )));
    }
    // The vertex list holds 2 N signed 32-bit integers.
    if n > MAX_PARTICLES {
        return Err(invalid(format!("{n} particles: a legacy VTK vertex list holds at most {MAX_PARTICLES}")));
    }
    // slot_of_id[id] = storage slot; every id 0..N must appear exactly once.
    let mut slot_of_id = vec![usize::MAX; n];
    for (slot, &id) in particles.id.iter().enumerate() {
        match usize::try_from(id).ok().filter(|&i| i < n) {
            Some(i) if slot_of_id[i] == usize::MAX => slot_of_id[i] = slot,
            Some(_) => return Err(invalid(format!("particle id {id} appears twice; ids must be 0..{n} each once"))),
            None => return Err(invalid(format!("particle id {id} is outside 0..{n}; ids must be 0..{n} each once"))),
        }
    }
    let p = particles;
    atomic_write(path, |w| {
        writeln!(w, "{HEADER}")?;
        writeln!(w, "riser particles: {n} spheres, SI units")?;
        writeln!(w, "BINARY")?;
        writeln!(w, "DATASET POLYDATA")?;
        writeln!(w, "POINTS {n} double")?;
        for &k in &slot_of_id {
            doubles(w, &[p.x[k], p.y[k], p.z[k]])?;
        }
        writeln!(w)?;
        // One single-point cell per particle, so ParaView draws (and glyphs) them.
        writeln!(w, "VERTICES {n} {}", 2 * n)?;
        for id in 0..n as u32 {
            unsigned(w, &[1, id])?;
        }
        writeln!(w)?;
        writeln!(w, "POINT_DATA {n}")?;
        writeln!(w, "SCALARS id unsigned_int 1")?;
        writeln!(w, "LOOKUP_TABLE default")?;
        for id in 0..n as u32 {
            unsigned(w, &[id])?;
        }
        writeln!(w)?;
        writeln!(w, "VECTORS velocity double")?;
        for &k in &slot_of_id {
            doubles(w, &[p.vx[k], p.vy[k], p.vz[k]])?;
        }
        writeln!(w)?;
        writeln!(w, "SCALARS radius double 1")?;
        writeln!(w, "LOOKUP_TABLE default")?;
        for &k in &slot_of_id {
            doubles(w, &[p.radius[k]])?;
        }
        writeln!(w)?;
        writeln!(w, "SCALARS agglomerate unsigned_int 1")?;
        writeln!(w, "LOOKUP_TABLE default")?;
        unsigned(w, labels)?;
        writeln!(w)
    })
}

/// Writes the gas on its periodic grid of `cells` = [nx, ny, nz] cubes of edge
/// `cell_size` [m], origin at 0, as cell data (cell c = (k ny + j) nx + i, x fastest,
/// which is VTK's order too):
///
/// - `gas_fraction` (double): ε_g per cell, `gas_fraction[c]`;
/// - `velocity` (double vectors) [m/s]: the interstitial gas velocity at the cell
///   centre, the mean of the cell's two MAC faces per axis ([`cell_centred_velocity`]).
///
/// `face_velocity[a][c]` is velocity component a on the face between cell c and its +a
/// neighbour, the layout of `GasState::vel` (kernels/src/gas/flow.rs).
///
/// # Errors
/// `InvalidInput` if a cell count is 0, `cell_size` is not positive and finite, or a
/// field does not have nx ny nz values; otherwise the I/O error of writing or renaming.
pub fn write_gas(
    path: &Path,
    cells: [usize; 3],
    cell_size: f64,
    gas_fraction: &[f64],
    face_velocity: [&[f64]; 3],
) -> io::Result<()> {
    if cells.contains(&0) {
        return Err(invalid(format!("gas grid {cells:?}: every axis needs at least 1 cell")));
    }
    if !(cell_size.is_finite() && cell_size > 0.0) {
        return Err(invalid(format!("gas cell size {cell_size} m is invalid: give a positive length")));
    }
    let count = cells[0] * cells[1] * cells[2];
    let fields = [
        ("gas_fraction", gas_fraction),
        ("x face velocity", face_velocity[0]),
        ("y face velocity", face_velocity[1]),
        ("z face velocity", face_velocity[2]),
    ];
    for (name, field) in fields {
        if field.len() != count {
            return Err(invalid(format!(
                "gas {name}: {} values for a {}x{}x{} grid; give one per cell ({count})",
                field.len(),
                cells[0],
                cells[1],
                cells[2]
            )));
        }
    }
    let velocity = cell_centred_velocity(cells, face_velocity);
    let [nx, ny, nz] = cells;
    atomic_write(path, |w| {
        writeln!(w, "{HEADER}")?;
        writeln!(w, "riser gas: {nx}x{ny}x{nz} cells, SI units, velocity interstitial at cell centres")?;
        writeln!(w, "BINARY")?;
        writeln!(w, "DATASET STRUCTURED_POINTS")?;
        // Points are the cell corners: one more than the cells along each axis.
        writeln!(w, "DIMENSIONS {} {} {}", nx + 1, ny + 1, nz + 1)?;
        writeln!(w, "ORIGIN 0 0 0")?;
        writeln!(w, "SPACING {cell_size:e} {cell_size:e} {cell_size:e}")?;
        writeln!(w, "CELL_DATA {count}")?;
        writeln!(w, "SCALARS gas_fraction double 1")?;
        writeln!(w, "LOOKUP_TABLE default")?;
        doubles(w, gas_fraction)?;
        writeln!(w)?;
        writeln!(w, "VECTORS velocity double")?;
        let [vx, vy, vz] = &velocity;
        for ((x, y), z) in vx.iter().zip(vy).zip(vz) {
            doubles(w, &[*x, *y, *z])?;
        }
        writeln!(w)
    })
}

/// Gas velocity at cell centres from MAC face velocities on a periodic grid: component
/// a of cell c is the mean of the faces c and c − e_a (the cell's +a and −a faces), the
/// −a face of the first cell along a being the +a face of the last. This is the cell
/// velocity the coupling interpolates to particles (`riser_kernels::coupling::cell_velocity`).
///
/// # Panics
/// If a face array does not have nx ny nz values.
#[must_use]
pub fn cell_centred_velocity(cells: [usize; 3], face_velocity: [&[f64]; 3]) -> [Vec<f64>; 3] {
    let [nx, ny, nz] = cells;
    let count = nx * ny * nz;
    let stride = [1, nx, nx * ny];
    [0, 1, 2].map(|a| {
        let faces = face_velocity[a];
        assert_eq!(faces.len(), count, "face velocity {a}: {} values for {count} cells", faces.len());
        let mut centred = Vec::with_capacity(count);
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    let c = (k * ny + j) * nx + i;
                    let index = [i, j, k][a];
                    // The −a neighbour, wrapping at the first cell.
                    let below = if index == 0 { c + (cells[a] - 1) * stride[a] } else { c - stride[a] };
                    centred.push(0.5 * (faces[below] + faces[c]));
                }
            }
        }
        centred
    })
}

fn doubles(w: &mut impl Write, values: &[f64]) -> io::Result<()> {
    for v in values {
        w.write_all(&v.to_be_bytes())?;
    }
    Ok(())
}

fn unsigned(w: &mut impl Write, values: &[u32]) -> io::Result<()> {
    for v in values {
        w.write_all(&v.to_be_bytes())?;
    }
    Ok(())
}

/// Writes `path` whole or not at all (`riser_checkpoints::write_atomically`).
fn atomic_write(path: &Path, body: impl FnOnce(&mut BufWriter<File>) -> io::Result<()>) -> io::Result<()> {
    Ok(riser_checkpoints::write_atomically(path, body)?)
}
