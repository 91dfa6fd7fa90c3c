//! Snapshots for ParaView, VTK's Python readers and meshio: VTK XML files (format 1.0)
//! with their arrays in one appended raw block, little-endian, UInt64 block headers.
//!
//! - [`write_particles`]: an `UnstructuredGrid` (`.vtu`), one vertex cell per particle
//!   at its centre, with point data `id`, `velocity`, `radius`, `agglomerate` and, with
//!   friction, `angular_velocity` [rad/s]. Rows
//!   are in id order, so a file does not depend on how the particles happen to be stored.
//! - [`write_gas`]: an `ImageData` (`.vti`) over the gas grid, with cell data
//!   `gas_fraction`, the interstitial gas `velocity` and the `superficial_velocity` at
//!   cell centres.
//! - [`write_collection`]: a `.pvd` collection naming each file with its simulated time,
//!   so ParaView's time axis is the run's time, not a file index.
//!
//! Every file also holds its simulated time as the field `TimeValue` (ASCII, so it reads
//! back exactly), which is what VTK's readers report as the data set's time.
//!
//! All write a temporary file in the target's directory, sync it and rename it over the
//! target, so a reader (or a crash) only ever sees a whole file, old or new.
//!
//! From a run, with `sim: Simulation` and bonds from the contact history:
//!
//! ```ignore
//! let labels = riser::analysis::agglomerate_labels(sim.particles.len(), bonds);
//! riser::run::vtk::write_particles(&dir.join("particles-42.vtu"), &sim.particles, &labels, time)?;
//! if let Some(g) = &sim.gas {
//!     let v = &g.state.vel;
//!     let cells = [g.grid.nx, g.grid.ny, g.grid.nz];
//!     riser::run::vtk::write_gas(&dir.join("gas-42.vti"), cells, g.grid.dx, &g.state.eps, [&v[0], &v[1], &v[2]], time)?;
//! }
//! ```

use riser_kernels::Particles;
use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::Path;

/// The XML declaration every file this module writes starts with.
pub const XML_DECLARATION: &str = "<?xml version=\"1.0\"?>";

/// VTK's cell type of a single point (`VTK_VERTEX`).
const VTK_VERTEX: u8 = 1;

fn invalid(message: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, message)
}

/// A value type of a VTK XML data array.
trait Element: Copy {
    const VTK_TYPE: &'static str;
    fn put(self, out: &mut Vec<u8>);
}

macro_rules! element {
    ($t:ty, $name:literal) => {
        impl Element for $t {
            const VTK_TYPE: &'static str = $name;
            fn put(self, out: &mut Vec<u8>) {
                out.extend_from_slice(&self.to_le_bytes());
            }
        }
    };
}
element!(f64, "Float64");
element!(u64, "UInt64");
element!(u32, "UInt32");
element!(i64, "Int64");
element!(u8, "UInt8");

/// The appended block of one file: each array is a UInt64 byte count followed by its
/// values; the XML names it by its offset into the block.
#[derive(Default)]
struct Appended {
    block: Vec<u8>,
}

impl Appended {
    /// Appends an array of `components` values per tuple; returns its `DataArray` tag.
    fn array<T: Element>(&mut self, name: &str, components: usize, values: impl IntoIterator<Item = T>) -> String {
        let offset = self.block.len();
        self.block.extend_from_slice(&0u64.to_le_bytes());
        for v in values {
            v.put(&mut self.block);
        }
        let bytes = (self.block.len() - offset - 8) as u64;
        self.block[offset..offset + 8].copy_from_slice(&bytes.to_le_bytes());
        // One component is VTK's default; said explicitly, meshio reads an N x 1 array.
        let components = if components == 1 { String::new() } else { format!(" NumberOfComponents=\"{components}\"") };
        format!(
            "<DataArray type=\"{}\" Name=\"{name}\"{components} format=\"appended\" offset=\"{offset}\"/>",
            T::VTK_TYPE
        )
    }

    /// Writes the file: `open` (the XML up to the data set's end), the block, the close.
    fn write(&self, w: &mut impl Write, xml: &str) -> io::Result<()> {
        w.write_all(xml.as_bytes())?;
        // meshio reads the block as everything between the underscore and the last newline.
        w.write_all(b"  <AppendedData encoding=\"raw\">\n   _")?;
        w.write_all(&self.block)?;
        w.write_all(b"\n  </AppendedData>\n</VTKFile>\n")
    }
}

/// The opening of a VTK XML file of data set `kind`.
fn file_open(kind: &str) -> String {
    format!(
        "{XML_DECLARATION}\n<VTKFile type=\"{kind}\" version=\"1.0\" byte_order=\"LittleEndian\" \
         header_type=\"UInt64\">\n"
    )
}

/// The simulated time as field data; `{:e}` prints the shortest text that reads back to
/// the same double.
fn time_field(time: f64) -> String {
    format!(
        "    <FieldData>\n      <DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" \
         format=\"ascii\">{time:e}</DataArray>\n    </FieldData>\n"
    )
}

fn check_time(time: f64) -> io::Result<()> {
    if time.is_finite() {
        Ok(())
    } else {
        Err(invalid(format!("snapshot time {time} s: give a finite time")))
    }
}

/// Writes the particles as vertex cells with point data, in id order:
///
/// - `id` (UInt64): the particle's id, so row k holds id k;
/// - `velocity` (Float64, 3 components) [m/s]: the stored velocity (the leapfrog's
///   half-step velocity, as in a checkpoint and in the time series' moments);
/// - `radius` (Float64) [m];
/// - `agglomerate` (UInt32): `labels[id]`, 0 for a singlet (as
///   [`crate::analysis::agglomerate_labels`] numbers them).
///
/// Positions are the wrapped ones, in [0, L) of the periodic box [m]; `time` [s] is the
/// snapshot's simulated time.
///
/// # Errors
/// `InvalidInput` if the ids are not 0..N each once, if `labels` does not have one entry
/// per particle or `time` is not finite; otherwise the I/O error of writing or renaming.
pub fn write_particles(path: &Path, particles: &Particles, labels: &[u32], time: f64) -> io::Result<()> {
    let n = particles.len();
    if labels.len() != n {
        return Err(invalid(format!(
            "agglomerate labels: {} given for {n} particles; give one label per particle id",
            labels.len()
        )));
    }
    check_time(time)?;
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
    let by_id = |column: &[f64]| slot_of_id.iter().map(|&k| column[k]).collect::<Vec<_>>();
    let triples = |c: [&[f64]; 3]| slot_of_id.iter().flat_map(|&k| [c[0][k], c[1][k], c[2][k]]).collect::<Vec<_>>();
    let mut data = Appended::default();
    let id = data.array("id", 1, 0..n as u64);
    let velocity = data.array("velocity", 3, triples([&p.vx, &p.vy, &p.vz]));
    let radius = data.array("radius", 1, by_id(&p.radius));
    let agglomerate = data.array("agglomerate", 1, labels.iter().copied());
    // With friction the grains spin (rad/s, in id order as the rest).
    let spin = if p.spins() {
        format!("\n        {}", data.array("angular_velocity", 3, triples([&p.wx, &p.wy, &p.wz])))
    } else {
        String::new()
    };
    let points = data.array("position", 3, triples([&p.x, &p.y, &p.z]));
    // One single-point cell per particle, so ParaView draws (and glyphs) them.
    let connectivity = data.array("connectivity", 1, 0..n as i64);
    let offsets = data.array("offsets", 1, 1..=n as i64);
    let types = data.array("types", 1, std::iter::repeat_n(VTK_VERTEX, n));
    let xml = format!(
        "{}  <UnstructuredGrid>\n{}    <Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{n}\">\n      \
         <PointData Scalars=\"radius\" Vectors=\"velocity\">\n        {id}\n        {velocity}\n        \
         {radius}\n        {agglomerate}{spin}\n      </PointData>\n      <Points>\n        {points}\n      \
         </Points>\n      <Cells>\n        {connectivity}\n        {offsets}\n        {types}\n      </Cells>\n    \
         </Piece>\n  </UnstructuredGrid>\n",
        file_open("UnstructuredGrid"),
        time_field(time)
    );
    atomic_write(path, |w| data.write(w, &xml))
}

/// Writes the gas on its periodic grid of `cells` = [nx, ny, nz] cubes of edge
/// `cell_size` [m], origin at 0, as cell data (cell c = (k ny + j) nx + i, x fastest,
/// which is VTK's order too):
///
/// - `gas_fraction` (Float64): ε_g per cell, `gas_fraction[c]`;
/// - `velocity` (Float64, 3 components) [m/s]: the interstitial gas velocity at the cell
///   centre, the mean of the cell's two MAC faces per axis ([`cell_centred_velocity`]);
/// - `superficial_velocity` (Float64, 3 components) [m/s]: the mean of ε_f u over the
///   cell's two faces per axis, ε_f the face's mean of its two cells (the flux the gas
///   solver holds), so its mean over the cells is the mean flux U exactly.
///
/// `face_velocity[a][c]` is velocity component a on the face between cell c and its +a
/// neighbour, the layout of `GasState::vel` (kernels/src/gas/flow.rs); `time` [s] is the
/// snapshot's simulated time.
///
/// # Errors
/// `InvalidInput` if a cell count is 0, `cell_size` is not positive and finite, a field
/// does not have nx ny nz values or `time` is not finite; otherwise the I/O error of
/// writing or renaming.
pub fn write_gas(
    path: &Path,
    cells: [usize; 3],
    cell_size: f64,
    gas_fraction: &[f64],
    face_velocity: [&[f64]; 3],
    time: f64,
) -> io::Result<()> {
    if cells.contains(&0) {
        return Err(invalid(format!("gas grid {cells:?}: every axis needs at least 1 cell")));
    }
    if !(cell_size.is_finite() && cell_size > 0.0) {
        return Err(invalid(format!("gas cell size {cell_size} m is invalid: give a positive length")));
    }
    check_time(time)?;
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
    let flux = face_fluxes(cells, gas_fraction, face_velocity);
    let superficial = cell_centred_velocity(cells, [&flux[0], &flux[1], &flux[2]]);
    let interleaved = |c: &[Vec<f64>; 3]| (0..count).flat_map(|k| [c[0][k], c[1][k], c[2][k]]).collect::<Vec<_>>();
    let mut data = Appended::default();
    let eps = data.array("gas_fraction", 1, gas_fraction.iter().copied());
    let velocity = data.array("velocity", 3, interleaved(&velocity));
    let superficial = data.array("superficial_velocity", 3, interleaved(&superficial));
    let [nx, ny, nz] = cells;
    let extent = format!("0 {nx} 0 {ny} 0 {nz}");
    let xml = format!(
        "{}  <ImageData WholeExtent=\"{extent}\" Origin=\"0 0 0\" Spacing=\"{cell_size:e} {cell_size:e} \
         {cell_size:e}\">\n{}    <Piece Extent=\"{extent}\">\n      <CellData Scalars=\"gas_fraction\" \
         Vectors=\"velocity\">\n        {eps}\n        {velocity}\n        {superficial}\n      </CellData>\n    \
         </Piece>\n  </ImageData>\n",
        file_open("ImageData"),
        time_field(time)
    );
    atomic_write(path, |w| data.write(w, &xml))
}

/// ε_f u on every +a face, ε_f the mean of the face's two cells (wrapping at the seam).
fn face_fluxes(cells: [usize; 3], gas_fraction: &[f64], face_velocity: [&[f64]; 3]) -> [Vec<f64>; 3] {
    let [nx, ny, nz] = cells;
    let stride = [1, nx, nx * ny];
    [0, 1, 2].map(|a| {
        let mut flux = Vec::with_capacity(gas_fraction.len());
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    let c = (k * ny + j) * nx + i;
                    let index = [i, j, k][a];
                    // The +a neighbour, wrapping at the last cell.
                    let above = if index + 1 == cells[a] { c - index * stride[a] } else { c + stride[a] };
                    flux.push(0.5 * (gas_fraction[c] + gas_fraction[above]) * face_velocity[a][c]);
                }
            }
        }
        flux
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

/// One file of a collection: its simulated time [s] and its name, relative to the
/// collection's directory.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    pub time: f64,
    pub file: String,
}

/// Writes a ParaView collection (`.pvd`) of `entries`, in the order given.
///
/// # Errors
/// `InvalidInput` if a time is not finite or a name holds a character XML would need
/// escaped (`<`, `>`, `&`, `"`); otherwise the I/O error of writing or renaming.
pub fn write_collection(path: &Path, entries: &[Entry]) -> io::Result<()> {
    let mut xml = format!("{XML_DECLARATION}\n<VTKFile type=\"Collection\" version=\"0.1\">\n  <Collection>\n");
    for e in entries {
        check_time(e.time)?;
        if e.file.contains(['<', '>', '&', '"']) {
            return Err(invalid(format!("collection entry {:?}: a file name without < > & \"", e.file)));
        }
        xml.push_str(&format!("    <DataSet timestep=\"{:e}\" part=\"0\" file=\"{}\"/>\n", e.time, e.file));
    }
    xml.push_str("  </Collection>\n</VTKFile>\n");
    atomic_write(path, |w| w.write_all(xml.as_bytes()))
}

/// The entries of a collection this module wrote; an absent file is an empty collection.
///
/// # Errors
/// The I/O error of reading, or `InvalidData` for a line that is not one of ours.
pub fn read_collection(path: &Path) -> io::Result<Vec<Entry>> {
    let text = match std::fs::read_to_string(path) {
        Ok(text) => text,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(e),
    };
    let attribute = |line: &str, name: &str| {
        let start = line.find(&format!("{name}=\""))? + name.len() + 2;
        Some(line[start..start + line[start..].find('"')?].to_string())
    };
    let mut entries = Vec::new();
    for (k, line) in text.lines().enumerate().filter(|(_, l)| l.trim_start().starts_with("<DataSet")) {
        let time = attribute(line, "timestep").and_then(|t| t.parse().ok());
        match (time, attribute(line, "file")) {
            (Some(time), Some(file)) => entries.push(Entry { time, file }),
            _ => {
                return Err(io::Error::new(
                    io::ErrorKind::InvalidData,
                    format!("{} line {}: a DataSet without timestep or file: {line}", path.display(), k + 1),
                ))
            }
        }
    }
    Ok(entries)
}

/// Writes `path` whole or not at all (`riser_checkpoints::write_atomically`).
fn atomic_write(path: &Path, body: impl FnOnce(&mut BufWriter<File>) -> io::Result<()>) -> io::Result<()> {
    Ok(riser_checkpoints::write_atomically(path, body)?)
}
