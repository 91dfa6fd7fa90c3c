//! `[particles] from`: initial particles read from a file instead of placed at random,
//! so a state from LAMMPS, LIGGGHTS, MFiX or a script starts a riser run.
//!
//! - A LAMMPS data file (`.data`, `.lmp`) of `atom_style sphere`, as LAMMPS's
//!   `write_data` and `riser export` write it: the `xlo xhi` lines give the box, `Atoms`
//!   rows are `id type diameter density x y z [ix iy iz]`, optional `Velocities` rows
//!   `id vx vy vz [wx wy wz]` (absent: at rest). Image flags are ignored (riser's box is
//!   periodic and positions must lie in it) and so are angular velocities (riser's grains
//!   are frictionless and do not spin).
//! - A CSV (`.csv`) with a header naming `id, x, y, z, diameter, density` and optionally
//!   `vx, vy, vz` (units in brackets after a name are allowed and ignored: SI is
//!   assumed), as `riser export --to state.csv` writes it.
//!
//! Ids may be any distinct integers; particles get riser's ids 0..N in the order of the
//! file's ids, each with its own diameter. [`check`] refuses, naming the particle, a set
//! that is not of the scene's one density, diameters out of range or further apart than
//! [`super::sizes::MAX_SIZE_RATIO`], a box that is not the scene's, a particle outside it,
//! and pairs overlapping by more than [`MAX_OVERLAP`] of their mean diameter.

use std::path::Path;

/// The deepest overlap an imported pair may have, in diameters: enough for the contacts of
/// a settled or cohesive state (riser's deepest at 1 m/s is about 0.03 d), not for two
/// particles placed into one another. Contacts start afresh (no history) at import.
pub const MAX_OVERLAP: f64 = 0.05;

/// The particles of a file, in file order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ParticleTable {
    pub ids: Vec<i64>,
    pub position: Vec<[f64; 3]>,
    pub velocity: Vec<[f64; 3]>,
    pub diameter: Vec<f64>,
    pub density: Vec<f64>,
    /// The box's lower corner, and its edges, when the file gives them (LAMMPS).
    pub bounds: Option<([f64; 3], [f64; 3])>,
}

/// Parses `bytes`, the contents of `path`, by the path's extension. Errors name the file
/// and the line.
pub fn parse(path: &Path, bytes: &[u8]) -> Result<ParticleTable, String> {
    let text = std::str::from_utf8(bytes).map_err(|e| format!("{}: not text ({e})", path.display()))?;
    let at = |line: usize, problem: String| format!("{}, line {line}: {problem}", path.display());
    match path.extension().and_then(|e| e.to_str()) {
        Some("data" | "lmp") => read_lammps(text).map_err(|(line, p)| at(line, p)),
        Some("csv") => read_csv(text).map_err(|(line, p)| at(line, p)),
        _ => Err(format!(
            "{}: riser reads particles from a LAMMPS data file (.data, .lmp) or a CSV (.csv), chosen by the extension",
            path.display()
        )),
    }
}

type LineError = (usize, String);

fn number<T: std::str::FromStr>(field: &str, line: usize, what: &str) -> Result<T, LineError> {
    field.parse().map_err(|_| (line, format!("{what} {field:?} is not a number")))
}

/// LAMMPS's section keywords this reader knows; any other section is refused by name.
const SECTIONS: [&str; 3] = ["Atoms", "Velocities", "Masses"];

fn read_lammps(text: &str) -> Result<ParticleTable, LineError> {
    // Line numbers from 1; comments after `#` dropped, except a section's style comment.
    let lines: Vec<(usize, &str, &str)> = text
        .lines()
        .enumerate()
        .skip(1) // the title line
        .map(|(k, l)| {
            let (body, comment) = l.split_once('#').unwrap_or((l, ""));
            (k + 1, body.trim(), comment.trim())
        })
        .collect();
    let mut atoms = None;
    let (mut low, mut edge) = ([f64::NAN; 3], [f64::NAN; 3]);
    let mut k = 0;
    // The header: counts and box bounds, until the first section keyword.
    while k < lines.len() {
        let (line, body, _) = lines[k];
        let words: Vec<&str> = body.split_whitespace().collect();
        if words.first().is_some_and(|w| w.chars().next().is_some_and(char::is_alphabetic)) {
            break;
        }
        match words.as_slice() {
            [] => {}
            [n, "atoms"] => atoms = Some(number::<usize>(n, line, "the atom count")?),
            [lo, hi, axis_lo, axis_hi] if axis_lo.ends_with("lo") && axis_hi.ends_with("hi") => {
                let axis = ["x", "y", "z"]
                    .iter()
                    .position(|a| axis_lo.starts_with(a))
                    .ok_or((line, format!("unknown bounds {body:?}")))?;
                let (lo, hi): (f64, f64) = (number(lo, line, "a box bound")?, number(hi, line, "a box bound")?);
                low[axis] = lo;
                edge[axis] = hi - lo;
            }
            [_, _, _, "xy", "xz", "yz"] => {
                return Err((line, "a triclinic box: riser's box is orthogonal and periodic".into()));
            }
            _ => {} // atom types, bonds and the like: counts riser does not need
        }
        k += 1;
    }
    let n = atoms.ok_or((1, "no `N atoms` line in the header".to_string()))?;
    if edge.iter().any(|e| e.is_nan()) {
        return Err((1, "the header does not give all of `xlo xhi`, `ylo yhi`, `zlo zhi`".into()));
    }
    let mut table = ParticleTable { bounds: Some((low, edge)), ..ParticleTable::default() };
    let mut velocities: Vec<(i64, [f64; 3], usize)> = Vec::new();
    // The sections: a keyword line, a blank line, then one row per atom.
    while k < lines.len() {
        let (line, keyword, style) = lines[k];
        k += 1;
        if keyword.is_empty() {
            continue;
        }
        if !SECTIONS.contains(&keyword) {
            return Err((line, format!("section `{keyword}`: riser reads Atoms, Velocities and Masses only")));
        }
        if keyword == "Atoms" && !style.is_empty() && style != "sphere" {
            return Err((
                line,
                format!("Atoms # {style}: riser reads atom_style sphere (id type diameter density x y z)"),
            ));
        }
        while k < lines.len() && lines[k].1.is_empty() {
            k += 1;
        }
        let rows = if keyword == "Masses" { usize::MAX } else { n };
        let mut taken = 0;
        while k < lines.len() && taken < rows && !lines[k].1.is_empty() {
            let (line, body, _) = lines[k];
            let f: Vec<&str> = body.split_whitespace().collect();
            match keyword {
                "Atoms" => {
                    if !(f.len() == 7 || f.len() == 10) {
                        return Err((
                            line,
                            format!(
                                "{} fields; atom_style sphere rows are id type diameter density x y z [ix iy iz]",
                                f.len()
                            ),
                        ));
                    }
                    table.ids.push(number(f[0], line, "the atom id")?);
                    table.diameter.push(number(f[2], line, "the diameter")?);
                    table.density.push(number(f[3], line, "the density")?);
                    table.position.push([number(f[4], line, "x")?, number(f[5], line, "y")?, number(f[6], line, "z")?]);
                }
                "Velocities" => {
                    if !(f.len() == 4 || f.len() == 7) {
                        return Err((line, format!("{} fields; Velocities rows are id vx vy vz [wx wy wz]", f.len())));
                    }
                    let v = [number(f[1], line, "vx")?, number(f[2], line, "vy")?, number(f[3], line, "vz")?];
                    velocities.push((number(f[0], line, "the atom id")?, v, line));
                }
                _ => {}
            }
            taken += 1;
            k += 1;
        }
        if keyword != "Masses" && taken != n {
            return Err((line, format!("{keyword} holds {taken} rows, the header says {n} atoms")));
        }
    }
    if table.ids.len() != n {
        return Err((1, format!("no Atoms section for the header's {n} atoms")));
    }
    table.velocity = vec![[0.0; 3]; n];
    if !velocities.is_empty() {
        let mut row_of: Vec<(i64, usize)> = table.ids.iter().enumerate().map(|(k, &id)| (id, k)).collect();
        row_of.sort_unstable();
        for (id, v, line) in velocities {
            let k = row_of
                .binary_search_by_key(&id, |r| r.0)
                .map_err(|_| (line, format!("velocity of atom {id}, which Atoms does not have")))?;
            table.velocity[row_of[k].1] = v;
        }
    }
    Ok(table)
}

fn read_csv(text: &str) -> Result<ParticleTable, LineError> {
    let mut reader = csv::ReaderBuilder::new().comment(Some(b'#')).from_reader(text.as_bytes());
    let error = |e: csv::Error| (e.position().map_or(1, |p| p.line() as usize), e.to_string());
    let header: Vec<String> =
        reader.headers().map_err(error)?.iter().map(|h| crate::run::series::bare_name(h.trim()).to_owned()).collect();
    let column = |name: &str| header.iter().position(|h| h == name);
    let required = |name: &str| {
        column(name).ok_or((
            1,
            format!("no `{name}` column (the header is {header:?}); riser needs id, x, y, z, diameter, density"),
        ))
    };
    let [id, x, y, z, d, rho] = ["id", "x", "y", "z", "diameter", "density"].map(required);
    let (id, x, y, z, d, rho) = (id?, x?, y?, z?, d?, rho?);
    let v = [column("vx"), column("vy"), column("vz")];
    let mut table = ParticleTable::default();
    for record in reader.records() {
        let record = record.map_err(error)?;
        let line = record.position().map_or(0, |p| p.line() as usize);
        let get = |c: usize, what: &str| number::<f64>(record[c].trim(), line, what);
        table.ids.push(number(record[id].trim(), line, "the id")?);
        table.position.push([get(x, "x")?, get(y, "y")?, get(z, "z")?]);
        let mut velocity = [0.0; 3];
        for (a, c) in v.iter().enumerate() {
            if let Some(c) = *c {
                velocity[a] = get(c, ["vx", "vy", "vz"][a])?;
            }
        }
        table.velocity.push(velocity);
        table.diameter.push(get(d, "the diameter")?);
        table.density.push(get(rho, "the density")?);
    }
    Ok(table)
}

/// The table's particles in id order (riser's ids 0..N), checked against the scene's
/// material and box; the error names the file's particle and what would be valid.
pub fn check(table: &ParticleTable, density: f64, box_size: [f64; 3]) -> Result<Vec<usize>, String> {
    let n = table.ids.len();
    if n == 0 {
        return Err("the file holds no particle".into());
    }
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_unstable_by_key(|&k| table.ids[k]);
    if let Some(w) = order.windows(2).find(|w| table.ids[w[0]] == table.ids[w[1]]) {
        return Err(format!("particle id {} appears twice; give each particle its own id", table.ids[w[0]]));
    }
    let same = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs();
    for k in 0..n {
        let id = table.ids[k];
        let (lo, hi) = super::validate::DIAMETER_RANGE;
        if !(table.diameter[k] >= lo && table.diameter[k] <= hi) {
            return Err(format!(
                "particle {id} has diameter {:e} m; a diameter must lie in [{lo:e}, {hi:e}] m",
                table.diameter[k]
            ));
        }
        if !same(table.density[k], density) {
            return Err(format!(
                "particle {id} has density {:e} kg/m^3, the scene's particles.density is {density:e}: riser's models take \
                 one material; give every particle the scene's density",
                table.density[k]
            ));
        }
        let all_finite = table.position[k].iter().chain(&table.velocity[k]).all(|v| v.is_finite());
        if !all_finite {
            return Err(format!("particle {id} has a position or velocity that is not finite"));
        }
    }
    let low = match table.bounds {
        Some((low, edge)) => {
            for a in 0..3 {
                if !same(edge[a], box_size[a]) {
                    return Err(format!(
                        "the file's box is {:e} m along {}, the scene's box.size {:e} m: give the scene the file's box",
                        edge[a],
                        ["x", "y", "z"][a],
                        box_size[a]
                    ));
                }
            }
            low
        }
        None => [0.0; 3],
    };
    for k in 0..n {
        for a in 0..3 {
            let x = table.position[k][a] - low[a];
            if !(0.0..box_size[a]).contains(&x) {
                return Err(format!(
                    "particle {} lies outside the box: {} = {:e} m, the box spans [{:e}, {:e}) m (wrap positions into \
                     the periodic box)",
                    table.ids[k],
                    ["x", "y", "z"][a],
                    table.position[k][a],
                    low[a],
                    low[a] + box_size[a]
                ));
            }
        }
    }
    let smallest = table.diameter.iter().copied().fold(f64::INFINITY, f64::min);
    let largest = table.diameter.iter().copied().fold(0.0, f64::max);
    if largest > smallest * super::sizes::MAX_SIZE_RATIO {
        return Err(format!(
            "the diameters range from {smallest:e} to {largest:e} m; the largest may be at most {} times the smallest \
             (the neighbour search covers cells sized for the largest pair)",
            super::sizes::MAX_SIZE_RATIO
        ));
    }
    deepest_overlap(table, low, largest, box_size)?;
    Ok(order)
}

/// Refuses the first pair (in cell order) overlapping deeper than [`MAX_OVERLAP`] of the
/// pair's mean diameter: a cell list of cells at least the `largest` diameter wide, with
/// the periodic minimum image.
fn deepest_overlap(table: &ParticleTable, low: [f64; 3], largest: f64, box_size: [f64; 3]) -> Result<(), String> {
    let cells = box_size.map(|l| ((l / largest).floor() as usize).max(1));
    let cell_of = |p: [f64; 3]| -> [usize; 3] {
        std::array::from_fn(|a| ((((p[a] - low[a]) / box_size[a]) * cells[a] as f64) as usize).min(cells[a] - 1))
    };
    let index = |c: [usize; 3]| (c[2] * cells[1] + c[1]) * cells[0] + c[0];
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); cells.iter().product()];
    for (k, &p) in table.position.iter().enumerate() {
        members[index(cell_of(p))].push(k);
    }
    for (k, &p) in table.position.iter().enumerate() {
        let c = cell_of(p);
        let mut near: Vec<usize> = Vec::with_capacity(27);
        for dz in -1i64..=1 {
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    let wrap = |a: usize, d: i64| ((c[a] as i64 + d).rem_euclid(cells[a] as i64)) as usize;
                    near.push(index([wrap(0, dx), wrap(1, dy), wrap(2, dz)]));
                }
            }
        }
        near.sort_unstable();
        near.dedup();
        for cell in near {
            for &j in members[cell].iter().filter(|&&j| j > k) {
                let q = table.position[j];
                let r2: f64 = (0..3)
                    .map(|a| {
                        let d = p[a] - q[a];
                        let d = d - box_size[a] * (d / box_size[a]).round();
                        d * d
                    })
                    .sum();
                let contact = 0.5 * (table.diameter[k] + table.diameter[j]);
                let limit = contact * (1.0 - MAX_OVERLAP);
                if r2 < limit * limit {
                    return Err(format!(
                        "particles {} and {} overlap by {:.3} of their mean diameter, more than {MAX_OVERLAP}: move them apart",
                        table.ids[k],
                        table.ids[j],
                        1.0 - r2.sqrt() / contact
                    ));
                }
            }
        }
    }
    Ok(())
}
