//! VTK XML snapshots read back by an independent parser of the appended raw format:
//! the XML's arrays, their types and counts, and values that round-trip exactly in id
//! order; collections read back as written. (tests/clients.rs reads the files of a real
//! run with meshio and VTK itself.)

mod common;

use riser::run::vtk::{
    cell_centred_velocity, read_collection, write_collection, write_gas, write_particles, Entry, XML_DECLARATION,
};
use riser_kernels::gas::poisson::PeriodicGrid;
use riser_kernels::Particles;
use std::path::Path;

/// A VTK XML file with one appended raw block, little-endian, UInt64 block headers.
struct Vtk {
    xml: String,
    block: Vec<u8>,
}

impl Vtk {
    fn open(path: &Path) -> Self {
        let bytes = std::fs::read(path).unwrap();
        let marker = b"<AppendedData encoding=\"raw\">";
        let at = bytes.windows(marker.len()).position(|w| w == marker).expect("an appended block");
        let underscore = at + bytes[at..].iter().position(|&b| b == b'_').unwrap();
        let end = bytes.len() - b"\n  </AppendedData>\n</VTKFile>\n".len();
        assert_eq!(&bytes[end..], b"\n  </AppendedData>\n</VTKFile>\n", "the file closes after its block");
        let xml = String::from_utf8(bytes[..at].to_vec()).expect("ASCII XML");
        assert!(xml.starts_with(XML_DECLARATION), "{xml}");
        Self { xml, block: bytes[underscore + 1..end].to_vec() }
    }

    /// The `DataArray` tag named `name`: (type, components, offset).
    fn tag(&self, name: &str) -> (String, usize, usize) {
        let start = self.xml.find(&format!("Name=\"{name}\"")).unwrap_or_else(|| panic!("no array {name}"));
        let tag_start = self.xml[..start].rfind('<').unwrap();
        let tag = &self.xml[tag_start..tag_start + self.xml[tag_start..].find('>').unwrap()];
        let attribute = |key: &str| {
            tag.find(&format!(" {key}=\"")).map(|i| {
                let v = &tag[i + key.len() + 3..];
                v[..v.find('"').unwrap()].to_string()
            })
        };
        let components = attribute("NumberOfComponents").map_or(1, |c| c.parse().unwrap());
        assert_eq!(attribute("format").as_deref(), Some("appended"), "{tag}");
        (attribute("type").unwrap(), components, attribute("offset").unwrap().parse().unwrap())
    }

    /// The raw bytes of array `name`, checked to be `count` values of `vtk_type`.
    fn bytes(&self, name: &str, vtk_type: &str, count: usize, width: usize) -> &[u8] {
        let (t, components, offset) = self.tag(name);
        assert_eq!(t, vtk_type, "{name}");
        let len = u64::from_le_bytes(self.block[offset..offset + 8].try_into().unwrap()) as usize;
        assert_eq!(len, count * components * width, "{name}: {len} bytes");
        &self.block[offset + 8..offset + 8 + len]
    }

    fn doubles(&self, name: &str, count: usize) -> Vec<f64> {
        self.bytes(name, "Float64", count, 8).chunks(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect()
    }

    fn u64s(&self, name: &str, count: usize) -> Vec<u64> {
        self.bytes(name, "UInt64", count, 8).chunks(8).map(|c| u64::from_le_bytes(c.try_into().unwrap())).collect()
    }

    fn i64s(&self, name: &str, count: usize) -> Vec<i64> {
        self.bytes(name, "Int64", count, 8).chunks(8).map(|c| i64::from_le_bytes(c.try_into().unwrap())).collect()
    }

    fn u32s(&self, name: &str, count: usize) -> Vec<u32> {
        self.bytes(name, "UInt32", count, 4).chunks(4).map(|c| u32::from_le_bytes(c.try_into().unwrap())).collect()
    }

    /// Every array's offset, in block order: the arrays tile the block exactly.
    fn tiles_block(&self) -> bool {
        let mut offsets: Vec<usize> = self
            .xml
            .match_indices("offset=\"")
            .map(|(i, m)| {
                let v = &self.xml[i + m.len()..];
                v[..v.find('"').unwrap()].parse().unwrap()
            })
            .collect();
        offsets.sort_unstable();
        let mut at = 0;
        for offset in offsets {
            if offset != at {
                return false;
            }
            at += 8 + u64::from_le_bytes(self.block[at..at + 8].try_into().unwrap()) as usize;
        }
        at == self.block.len()
    }

    fn time(&self) -> f64 {
        let start = self.xml.find("Name=\"TimeValue\"").unwrap();
        let value = &self.xml[start + self.xml[start..].find('>').unwrap() + 1..];
        value[..value.find('<').unwrap()].parse().unwrap()
    }
}

/// Particles with id `ids[k]` in slot k and values that identify the id.
fn particles(ids: &[u64]) -> Particles {
    let mut p = Particles::with_capacity(ids.len());
    for &id in ids {
        let f = id as f64;
        // Values with full mantissas, so a lossy conversion anywhere would show.
        p.push(
            id,
            [1e-4 * (1.0 + f / 3.0), 2e-4 / (1.0 + f), 3e-4 + f * 1e-7 / 7.0],
            [0.1 / (f + 3.0), -0.02 * f.sqrt(), f.exp().recip()],
            34.5e-6 * (1.0 + f / 11.0),
            4.3e-10,
        );
    }
    p
}

#[test]
fn particles_round_trip_in_id_order_whatever_the_storage_order() {
    let dir = common::scratch_dir("vtk-particles");
    let stored = [3u64, 0, 4, 2, 1];
    let p = particles(&stored);
    let labels = [0u32, 1, 1, 0, 2];
    let path = dir.join("p.vtu");
    write_particles(&path, &p, &labels, 1.25e-3).unwrap();

    let f = Vtk::open(&path);
    assert!(f.xml.contains("<VTKFile type=\"UnstructuredGrid\""), "{}", f.xml);
    assert!(f.xml.contains("<Piece NumberOfPoints=\"5\" NumberOfCells=\"5\">"), "{}", f.xml);
    assert!(f.tiles_block(), "the arrays do not tile the appended block");
    assert_eq!(f.time(), 1.25e-3);
    let points = f.doubles("position", 5);
    assert_eq!(f.tag("position").1, 3);
    assert_eq!(f.i64s("connectivity", 5), [0, 1, 2, 3, 4]);
    assert_eq!(f.i64s("offsets", 5), [1, 2, 3, 4, 5]);
    assert_eq!(f.bytes("types", "UInt8", 5, 1), [1; 5], "VTK_VERTEX cells");
    assert_eq!(f.u64s("id", 5), [0, 1, 2, 3, 4]);
    let velocity = f.doubles("velocity", 5);
    let radius = f.doubles("radius", 5);
    assert_eq!(f.u32s("agglomerate", 5), labels);

    for id in 0..5 {
        let k = stored.iter().position(|&s| s == id as u64).unwrap();
        assert_eq!(points[3 * id..3 * id + 3], [p.x[k], p.y[k], p.z[k]], "position of id {id}");
        assert_eq!(velocity[3 * id..3 * id + 3], [p.vx[k], p.vy[k], p.vz[k]], "velocity of id {id}");
        assert_eq!(radius[id], p.radius[k], "radius of id {id}");
    }

    // The same particles stored in id order give the same bytes.
    let sorted = dir.join("sorted.vtu");
    write_particles(&sorted, &particles(&[0, 1, 2, 3, 4]), &labels, 1.25e-3).unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), std::fs::read(&sorted).unwrap());
}

#[test]
fn spinning_particles_carry_their_angular_velocity_in_id_order() {
    let dir = common::scratch_dir("vtk-spin");
    let stored = [2u64, 0, 1];
    let mut p = particles(&stored);
    let plain = dir.join("plain.vtu");
    write_particles(&plain, &p, &[0, 0, 0], 0.0).unwrap();
    assert!(!Vtk::open(&plain).xml.contains("angular_velocity"), "frictionless grains have no spin array");
    p.enable_spin();
    for k in 0..3 {
        let f = stored[k] as f64;
        (p.wx[k], p.wy[k], p.wz[k]) = (10.0 * f + 1.0, -3.0 * f, f * f - 0.5);
    }
    let path = dir.join("spin.vtu");
    write_particles(&path, &p, &[0, 0, 0], 0.0).unwrap();
    let f = Vtk::open(&path);
    assert!(f.tiles_block(), "the arrays do not tile the appended block");
    assert_eq!(f.tag("angular_velocity").1, 3);
    let spin = f.doubles("angular_velocity", 3);
    for id in 0..3 {
        let k = stored.iter().position(|&s| s == id as u64).unwrap();
        assert_eq!(spin[3 * id..3 * id + 3], [p.wx[k], p.wy[k], p.wz[k]], "spin of id {id}");
    }
}

#[test]
fn particle_inputs_are_checked_and_a_failed_write_leaves_the_old_file() {
    let dir = common::scratch_dir("vtk-checks");
    let path = dir.join("p.vtu");
    std::fs::write(&path, "old").unwrap();
    let p = particles(&[0, 1, 2]);
    let e = write_particles(&path, &p, &[0, 0], 0.0).unwrap_err();
    assert_eq!(e.kind(), std::io::ErrorKind::InvalidInput);
    assert!(e.to_string().contains("2 given for 3 particles"), "{e}");
    let e = write_particles(&path, &particles(&[0, 2, 2]), &[0, 0, 0], 0.0).unwrap_err();
    assert!(e.to_string().contains("id 2 appears twice"), "{e}");
    let e = write_particles(&path, &particles(&[0, 1, 5]), &[0, 0, 0], 0.0).unwrap_err();
    assert!(e.to_string().contains("id 5 is outside 0..3"), "{e}");
    let e = write_particles(&path, &p, &[0, 0, 0], f64::NAN).unwrap_err();
    assert!(e.to_string().contains("snapshot time NaN s"), "{e}");
    assert_eq!(std::fs::read_to_string(&path).unwrap(), "old");
    // A directory that does not exist: an error naming the path, nothing written.
    let e = write_particles(&dir.join("missing").join("p.vtu"), &p, &[0, 0, 0], 0.0).unwrap_err();
    assert!(e.to_string().contains("missing"), "{e}");
    // A good write replaces the old file and leaves no temporary behind.
    write_particles(&path, &p, &[0, 0, 0], 0.0).unwrap();
    assert!(std::fs::read(&path).unwrap().starts_with(XML_DECLARATION.as_bytes()));
    let names: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names, ["p.vtu"], "{names:?}");
}

/// A face field with a distinct value per face and axis.
fn faces(cells: [usize; 3], axis: usize) -> Vec<f64> {
    (0..cells[0] * cells[1] * cells[2]).map(|c| (axis as f64 + 1.0) * 0.1 + (c as f64).sqrt() * 1e-2).collect()
}

#[test]
fn gas_file_has_the_grid_and_cell_centred_values() {
    let dir = common::scratch_dir("vtk-gas");
    let cells = [3usize, 4, 2];
    let count = 24;
    let dx = 138e-6;
    let eps: Vec<f64> = (0..count).map(|c| 0.99 - c as f64 * 1e-3 / 3.0).collect();
    let vel = [faces(cells, 0), faces(cells, 1), faces(cells, 2)];
    let path = dir.join("gas.vti");
    write_gas(&path, cells, dx, &eps, [&vel[0], &vel[1], &vel[2]], 0.5).unwrap();

    let f = Vtk::open(&path);
    assert!(f.xml.contains("<VTKFile type=\"ImageData\""), "{}", f.xml);
    let spacing = format!("Spacing=\"{dx:e} {dx:e} {dx:e}\"");
    assert!(
        f.xml.contains(&format!("<ImageData WholeExtent=\"0 3 0 4 0 2\" Origin=\"0 0 0\" {spacing}>")),
        "{}",
        f.xml
    );
    assert!(f.xml.contains("<Piece Extent=\"0 3 0 4 0 2\">"), "{}", f.xml);
    assert!(f.tiles_block());
    assert_eq!(f.time(), 0.5);
    assert_eq!(f.doubles("gas_fraction", count), eps);
    let v = f.doubles("velocity", count);
    let superficial = f.doubles("superficial_velocity", count);

    // The superficial velocity is the mean of ε_f u over each cell's two faces, so its
    // mean over the cells is the mean face flux (what the solver holds at U).
    let [nx, ny, nz] = cells;
    let above = |c: usize, a: usize| {
        let (i, j, k) = (c % nx, (c / nx) % ny, c / (nx * ny));
        match a {
            0 => (k * ny + j) * nx + (i + 1) % nx,
            1 => (k * ny + (j + 1) % ny) * nx + i,
            _ => (((k + 1) % nz) * ny + j) * nx + i,
        }
    };
    for a in 0..3 {
        let faces: f64 = (0..count).map(|c| 0.5 * (eps[c] + eps[above(c, a)]) * vel[a][c]).sum::<f64>() / count as f64;
        let cells: f64 = (0..count).map(|c| superficial[3 * c + a]).sum::<f64>() / count as f64;
        assert!((cells / faces - 1.0).abs() < 1e-14, "axis {a}: {cells} vs {faces}");
    }
    // Cell (1, 2, 1) = 19: its −x face is that of cell 18.
    let flux = |c: usize, a: usize| 0.5 * (eps[c] + eps[above(c, a)]) * vel[a][c];
    assert_eq!(superficial[3 * 19], 0.5 * (flux(18, 0) + flux(19, 0)));

    // The same cell velocity the coupling uses.
    let grid = PeriodicGrid { nx: 3, ny: 4, nz: 2, dx };
    for c in 0..count {
        let want = riser_kernels::coupling::cell_velocity(&grid, &vel, c);
        assert_eq!(v[3 * c..3 * c + 3], want, "cell {c}");
    }
    // By hand: cell (0, 0, 0) averages its +x face with the +x face of (2, 0, 0) across
    // the periodic seam, and likewise in y (cell (0, 3, 0) = 9) and z (cell (0, 0, 1) = 12).
    assert_eq!(v[0], 0.5 * (vel[0][2] + vel[0][0]));
    assert_eq!(v[1], 0.5 * (vel[1][9] + vel[1][0]));
    assert_eq!(v[2], 0.5 * (vel[2][12] + vel[2][0]));
    // Cell (1, 2, 1) = 19 has all its −a neighbours inside the grid.
    assert_eq!(
        v[3 * 19..3 * 19 + 3],
        [0.5 * (vel[0][18] + vel[0][19]), 0.5 * (vel[1][16] + vel[1][19]), 0.5 * (vel[2][7] + vel[2][19])]
    );
}

#[test]
fn a_uniform_gas_velocity_stays_uniform_at_cell_centres() {
    let cells = [5usize, 1, 3];
    let u = [0.013, 0.43 / 0.99, -2.5e-3];
    let faces = u.map(|c| vec![c; 15]);
    let centred = cell_centred_velocity(cells, [&faces[0], &faces[1], &faces[2]]);
    for a in 0..3 {
        assert!(centred[a].iter().all(|&v| v == u[a]), "axis {a}: {:?}", centred[a]);
    }
}

#[test]
fn gas_inputs_are_checked() {
    let dir = common::scratch_dir("vtk-gas-checks");
    let path = dir.join("gas.vti");
    let f = vec![1.0; 6];
    let short = vec![1.0; 5];
    let e = write_gas(&path, [1, 2, 3], 1e-4, &f, [&f, &short, &f], 0.0).unwrap_err();
    assert!(e.to_string().contains("y face velocity: 5 values for a 1x2x3 grid"), "{e}");
    let e = write_gas(&path, [0, 2, 3], 1e-4, &f, [&f, &f, &f], 0.0).unwrap_err();
    assert!(e.to_string().contains("at least 1 cell"), "{e}");
    let e = write_gas(&path, [1, 2, 3], -1.0, &f, [&f, &f, &f], 0.0).unwrap_err();
    assert!(e.to_string().contains("cell size -1"), "{e}");
    assert!(!path.exists());
}

#[test]
fn collections_read_back_as_written_and_refuse_what_xml_would_mangle() {
    let dir = common::scratch_dir("vtk-collection");
    let path = dir.join("particles.pvd");
    assert_eq!(read_collection(&path).unwrap(), [], "an absent collection is empty");
    // Times that print long: each must read back to the same double.
    let entries: Vec<Entry> = [0.0, 2.0000000000000402e-4, 1.0 / 3.0, 4.0]
        .iter()
        .enumerate()
        .map(|(k, &time)| Entry { time, file: format!("particles-{k:012}.vtu") })
        .collect();
    write_collection(&path, &entries).unwrap();
    assert_eq!(read_collection(&path).unwrap(), entries);
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.starts_with(XML_DECLARATION) && text.contains("<VTKFile type=\"Collection\""), "{text}");
    let bad = [Entry { time: 0.0, file: "a&b.vtu".into() }];
    assert!(write_collection(&path, &bad).unwrap_err().to_string().contains("a&b.vtu"));
    let bad = [Entry { time: f64::INFINITY, file: "a.vtu".into() }];
    assert!(write_collection(&path, &bad).unwrap_err().to_string().contains("snapshot time inf"));
    assert_eq!(read_collection(&path).unwrap(), entries, "a refused write left the old file");
}
