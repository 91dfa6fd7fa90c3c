//! VTK snapshots read back by an independent parser of the legacy binary format:
//! headers, counts, and values that round-trip exactly in id order.

mod common;

use riser::run::vtk::{cell_centred_velocity, write_gas, write_particles, HEADER};
use riser_kernels::gas::poisson::PeriodicGrid;
use riser_kernels::Particles;
use std::path::Path;

/// A reader of legacy VTK: ASCII keyword lines, big-endian binary blocks, each block
/// followed by a newline.
struct Reader {
    bytes: Vec<u8>,
    at: usize,
}

impl Reader {
    fn open(path: &Path) -> Self {
        Self { bytes: std::fs::read(path).unwrap(), at: 0 }
    }

    fn line(&mut self) -> String {
        let end = self.bytes[self.at..].iter().position(|&b| b == b'\n').expect("a line") + self.at;
        let line = String::from_utf8(self.bytes[self.at..end].to_vec()).expect("an ASCII line");
        self.at = end + 1;
        line
    }

    fn take(&mut self, n: usize) -> &[u8] {
        let s = &self.bytes[self.at..self.at + n];
        self.at += n;
        s
    }

    fn doubles(&mut self, n: usize) -> Vec<f64> {
        let v = (0..n).map(|_| f64::from_be_bytes(self.take(8).try_into().unwrap())).collect();
        assert_eq!(self.take(1), b"\n", "a binary block ends with a newline");
        v
    }

    fn ints(&mut self, n: usize) -> Vec<u32> {
        let v = (0..n).map(|_| u32::from_be_bytes(self.take(4).try_into().unwrap())).collect();
        assert_eq!(self.take(1), b"\n", "a binary block ends with a newline");
        v
    }

    fn at_end(&self) -> bool {
        self.at == self.bytes.len()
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
    let path = dir.join("p.vtk");
    write_particles(&path, &p, &labels).unwrap();

    let mut r = Reader::open(&path);
    assert_eq!(r.line(), HEADER);
    assert!(r.line().starts_with("riser particles"));
    assert_eq!(r.line(), "BINARY");
    assert_eq!(r.line(), "DATASET POLYDATA");
    assert_eq!(r.line(), "POINTS 5 double");
    let points = r.doubles(15);
    assert_eq!(r.line(), "VERTICES 5 10");
    assert_eq!(r.ints(10), [1, 0, 1, 1, 1, 2, 1, 3, 1, 4]);
    assert_eq!(r.line(), "POINT_DATA 5");
    assert_eq!(r.line(), "SCALARS id unsigned_int 1");
    assert_eq!(r.line(), "LOOKUP_TABLE default");
    assert_eq!(r.ints(5), [0, 1, 2, 3, 4]);
    assert_eq!(r.line(), "VECTORS velocity double");
    let velocity = r.doubles(15);
    assert_eq!(r.line(), "SCALARS radius double 1");
    assert_eq!(r.line(), "LOOKUP_TABLE default");
    let radius = r.doubles(5);
    assert_eq!(r.line(), "SCALARS agglomerate unsigned_int 1");
    assert_eq!(r.line(), "LOOKUP_TABLE default");
    assert_eq!(r.ints(5), labels);
    assert!(r.at_end());

    for id in 0..5 {
        let k = stored.iter().position(|&s| s == id as u64).unwrap();
        assert_eq!(points[3 * id..3 * id + 3], [p.x[k], p.y[k], p.z[k]], "position of id {id}");
        assert_eq!(velocity[3 * id..3 * id + 3], [p.vx[k], p.vy[k], p.vz[k]], "velocity of id {id}");
        assert_eq!(radius[id], p.radius[k], "radius of id {id}");
    }

    // The same particles stored in id order give the same bytes.
    let sorted = dir.join("sorted.vtk");
    write_particles(&sorted, &particles(&[0, 1, 2, 3, 4]), &labels).unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), std::fs::read(&sorted).unwrap());
}

#[test]
fn particle_inputs_are_checked_and_a_failed_write_leaves_the_old_file() {
    let dir = common::scratch_dir("vtk-checks");
    let path = dir.join("p.vtk");
    std::fs::write(&path, "old").unwrap();
    let p = particles(&[0, 1, 2]);
    let e = write_particles(&path, &p, &[0, 0]).unwrap_err();
    assert_eq!(e.kind(), std::io::ErrorKind::InvalidInput);
    assert!(e.to_string().contains("2 given for 3 particles"), "{e}");
    let e = write_particles(&path, &particles(&[0, 2, 2]), &[0, 0, 0]).unwrap_err();
    assert!(e.to_string().contains("id 2 appears twice"), "{e}");
    let e = write_particles(&path, &particles(&[0, 1, 5]), &[0, 0, 0]).unwrap_err();
    assert!(e.to_string().contains("id 5 is outside 0..3"), "{e}");
    assert_eq!(std::fs::read_to_string(&path).unwrap(), "old");
    // A directory that does not exist: an error naming the path, nothing written.
    let e = write_particles(&dir.join("missing").join("p.vtk"), &p, &[0, 0, 0]).unwrap_err();
    assert!(e.to_string().contains("missing"), "{e}");
    // A good write replaces the old file and leaves no temporary behind.
    write_particles(&path, &p, &[0, 0, 0]).unwrap();
    assert!(std::fs::read(&path).unwrap().starts_with(HEADER.as_bytes()));
    let names: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names, ["p.vtk"], "{names:?}");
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
    let path = dir.join("gas.vtk");
    write_gas(&path, cells, dx, &eps, [&vel[0], &vel[1], &vel[2]]).unwrap();

    let mut r = Reader::open(&path);
    assert_eq!(r.line(), HEADER);
    assert!(r.line().starts_with("riser gas"));
    assert_eq!(r.line(), "BINARY");
    assert_eq!(r.line(), "DATASET STRUCTURED_POINTS");
    assert_eq!(r.line(), "DIMENSIONS 4 5 3");
    assert_eq!(r.line(), "ORIGIN 0 0 0");
    let spacing: Vec<f64> = r.line().split_whitespace().skip(1).map(|s| s.parse().unwrap()).collect();
    assert_eq!(spacing, [dx; 3]);
    assert_eq!(r.line(), "CELL_DATA 24");
    assert_eq!(r.line(), "SCALARS gas_fraction double 1");
    assert_eq!(r.line(), "LOOKUP_TABLE default");
    assert_eq!(r.doubles(count), eps);
    assert_eq!(r.line(), "VECTORS velocity double");
    let v = r.doubles(3 * count);
    assert!(r.at_end());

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
    let path = dir.join("gas.vtk");
    let f = vec![1.0; 6];
    let short = vec![1.0; 5];
    let e = write_gas(&path, [1, 2, 3], 1e-4, &f, [&f, &short, &f]).unwrap_err();
    assert!(e.to_string().contains("y face velocity: 5 values for a 1x2x3 grid"), "{e}");
    let e = write_gas(&path, [0, 2, 3], 1e-4, &f, [&f, &f, &f]).unwrap_err();
    assert!(e.to_string().contains("at least 1 cell"), "{e}");
    let e = write_gas(&path, [1, 2, 3], -1.0, &f, [&f, &f, &f]).unwrap_err();
    assert!(e.to_string().contains("cell size -1"), "{e}");
    assert!(!path.exists());
}
