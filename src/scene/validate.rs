//! Validation of a parsed scene file, one function per section, in the order the file's
//! sections are checked (the first invalid value is the one reported). Every error
//! names the field, the value and what would be valid; lengths given in particle
//! diameters are converted to metres here, once.

use super::raw;
use super::{
    invalid, CheckpointPolicy, CohesionSpec, DiagnosticsSpec, FluidLimits, GasSpec, InitialParticles, NormalLawSpec,
    Number, Scene, SceneError, TimeStepRule, DEFAULT_AVERAGE_FROM, DEFAULT_BIN_DIAMETERS, DEFAULT_BOND_TIME,
    DEFAULT_FLUID_DT, DEFAULT_PRESSURE_MAX_ITERATIONS, DEFAULT_SKIN_DIAMETERS, DEFAULT_V_B_CRIT, FLUID_CFL,
    MAX_IMPORT_OVERLAP, SCENE_FORMAT, STANDARD_GRAVITY,
};
use riser_kernels::contact::{Friction, Separation, VanDerWaals};

fn positive(field: &'static str, v: f64, what: &str) -> Result<f64, SceneError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(invalid(field, Number(v), format!("must be a positive, finite {what}")))
    }
}

/// `v` if it lies in the physically meaningful range [`lo`, `hi`] (in `unit`), else an
/// error naming the field and the range.
fn within(field: &'static str, v: f64, lo: f64, hi: f64, unit: &str) -> Result<f64, SceneError> {
    if v >= lo && v <= hi {
        Ok(v)
    } else {
        let range = if lo == 0.0 {
            format!("must be >= 0 {unit} and at most {hi:e} {unit}")
        } else if lo > 0.0 {
            format!("must be positive, in [{lo:e}, {hi:e}] {unit}")
        } else {
            format!("must be finite, in [{lo:e}, {hi:e}] {unit}")
        };
        Err(invalid(field, Number(v), range))
    }
}

/// Ranges of the physical parameters: wide enough for any granular material, gas and box
/// riser can simulate, narrow enough that every derived number (masses, stiffnesses,
/// collision times, step counts) stays finite and non-zero in f64.
pub const DIAMETER_RANGE: (f64, f64) = (1e-9, 1.0);
pub const PARTICLE_DENSITY_RANGE: (f64, f64) = (1.0, 1e5);
pub const YOUNGS_MODULUS_RANGE: (f64, f64) = (1e3, 1e13);
pub const GRAVITY_RANGE: f64 = 1e4;
pub const GAS_DENSITY_RANGE: (f64, f64) = (1e-6, 1e4);
pub const GAS_VISCOSITY_RANGE: (f64, f64) = (1e-7, 1e3);
/// Largest speed (granular sqrt(T), superficial gas, reference) [m/s].
pub const SPEED_LIMIT: f64 = 1e3;
/// Most particles a scene may ask for before the memory check, so that every count
/// derived from it fits in usize arithmetic.
pub const MAX_PARTICLES: f64 = 1e12;
/// Most bins of the heterogeneity index (one u64 counter each, 80 MB).
pub const MAX_HETEROGENEITY_BINS: f64 = 1e7;
/// Most gas cells (several f64 fields each); the memory check bounds them further.
pub const MAX_GAS_CELLS: f64 = 1e10;
/// Most DEM steps a run may take (a u64 step counter with room to spare).
pub const MAX_STEPS: f64 = 1e15;

/// A scene name is a plain file-name component (it names `runs/<name>`): not empty, not
/// `.` or `..`, no path separator, no control character, at most 255 bytes.
pub(super) fn name(name: &str) -> Result<(), SceneError> {
    let plain = !name.is_empty()
        && name.len() <= 255
        && name != "."
        && name != ".."
        && !name.contains(['/', '\\'])
        && !name.chars().any(char::is_control);
    if plain {
        Ok(())
    } else {
        Err(invalid(
            "name",
            format!("{name:?}"),
            "must be a plain file-name component (it names the run directory runs/<name>): not empty, \
             not \".\" or \"..\", no '/' or '\\', no control characters, at most 255 bytes",
        ))
    }
}

/// The validated scene of a parsed file.
pub(super) fn scene(raw: raw::SceneFile, folder: Option<&std::path::Path>) -> Result<Scene, SceneError> {
    if raw.format != SCENE_FORMAT {
        return Err(invalid("format", raw.format, format!("this riser reads scene format {SCENE_FORMAT}")));
    }
    if let Some(n) = &raw.name {
        name(n)?;
    }
    let p = particles(&raw.particles, &raw.domain, folder)?;
    let (restitution, normal_law) = contact(&raw.contact, p.density * p.particle_volume)?;
    let cohesion = cohesion(raw.cohesion.as_ref(), p.density * p.particle_volume, p.diameter, normal_law)?;
    let friction = friction(raw.friction.as_ref(), restitution, normal_law)?;
    let gravity = gravity(raw.gravity.as_ref())?;
    let t = &raw.time;
    if !(t.duration.is_finite() && t.duration >= 0.0) {
        return Err(invalid("time.duration", Number(t.duration), "must be a finite time >= 0 s"));
    }
    let diameter = p.diameter;
    let mut scene = Scene {
        name: raw.name.clone().unwrap_or_default(),
        seed: raw.seed,
        diameter,
        density: p.density,
        particle_count: p.count,
        initial: p.initial,
        sizes: p.sizes,
        granular_temperature: raw.particles.granular_temperature,
        box_size: p.box_size,
        restitution,
        normal_law,
        cohesion,
        friction,
        walled: [false; 3],
        lining: None,
        gravity,
        dt: 0.0,
        dt_rule: TimeStepRule::Absolute,
        duration: t.duration,
        skin: 0.0,
        multirate: false,
        output_interval: 0.0,
        snapshot_interval: None,
        diagnostics: DiagnosticsSpec {
            bond_time: DEFAULT_BOND_TIME,
            bin: DEFAULT_BIN_DIAMETERS * diameter,
            average_from: DEFAULT_AVERAGE_FROM,
            v_a_crit: None,
            v_b_crit: DEFAULT_V_B_CRIT,
        },
        checkpoint: CheckpointPolicy::default(),
        gas: None,
        pressure_max_iterations: DEFAULT_PRESSURE_MAX_ITERATIONS,
    };
    // However the law was given, a 1 m/s collision must take a finite, non-zero time.
    let tc = scene.collision_time(1.0);
    if !(tc.is_finite() && tc > 0.0) {
        let field = match normal_law {
            NormalLawSpec::Hertz { .. } => "contact.youngs_modulus",
            NormalLawSpec::Linear { .. } => "contact.stiffness",
        };
        return Err(invalid(
            field,
            format!("(collision time {tc:e} s at 1 m/s)"),
            "must give a finite, non-zero collision time",
        ));
    }
    time(t, &mut scene)?;
    let steps = scene.duration / scene.dt;
    if steps > MAX_STEPS {
        return Err(invalid(
            "time.duration",
            Number(scene.duration),
            format!("is {steps:.3e} steps of {:e} s; at most {MAX_STEPS:e} steps", scene.dt),
        ));
    }
    neighbours(&raw.neighbours, &raw.domain, &mut scene)?;
    output(&raw.output, &mut scene)?;
    let mut spec = scene.diagnostics;
    diagnostics(&raw.diagnostics, &mut spec, &scene)?;
    scene.diagnostics = spec;
    scene.checkpoint = checkpoint(&raw.checkpoint)?;
    if let Some(g) = &raw.gas {
        gas(g, &mut scene)?;
    }
    // Multi-rate stepping is exact to round-off (kernels::multirate); without gas it
    // makes one step() an interval of DEM steps, so there it is asked for.
    scene.multirate = t.multirate.unwrap_or(scene.gas.is_some());
    if let Some(w) = &raw.walls {
        walls(w, &mut scene)?;
    }
    Ok(scene)
}

/// `[walls]`: which axes are closed, on a scene that can have them.
fn walls(w: &raw::Walls, scene: &mut Scene) -> Result<(), SceneError> {
    if w.axes.is_empty() {
        return Err(invalid("walls.axes", "[]", "must name at least one of \"x\", \"y\", \"z\" (or drop [walls])"));
    }
    let mut walled = [false; 3];
    for name in &w.axes {
        let axis = match name.as_str() {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            _ => return Err(invalid("walls.axes", format!("{name:?}"), "each must be \"x\", \"y\" or \"z\"")),
        };
        if walled[axis] {
            return Err(invalid("walls.axes", format!("{name:?}"), "names an axis twice: give each at most once"));
        }
        walled[axis] = true;
    }
    if scene.gas.is_some() {
        return Err(invalid(
            "walls",
            format!("{:?}", w.axes),
            "cannot be combined with [gas] yet (the gas solver has no wall boundaries): remove [walls] or [gas]",
        ));
    }
    if scene.multirate {
        return Err(invalid(
            "time.multirate",
            "true",
            "cannot be combined with [walls] yet (free flight does not see the walls): set time.multirate = false",
        ));
    }
    // [neighbours] already holds every edge above twice the neighbour cutoff, so no real
    // pair's separation across a walled axis wraps (the pair list drops those that would).
    if let Some(initial) = &scene.initial {
        for (id, p) in initial.position.iter().enumerate() {
            let r = 0.5 * scene.sizes.as_ref().map_or(scene.diameter, |s| s.diameters[id]);
            if let Some(axis) = (0..3).find(|&a| walled[a] && !(p[a] >= r && p[a] <= scene.box_size[a] - r)) {
                return Err(invalid(
                    "particles.from",
                    format!("(particle {id} at {} = {:e} m)", ["x", "y", "z"][axis], p[axis]),
                    format!(
                        "every centre must lie at least its radius ({r:e} m) inside the walls of axis {}",
                        ["x", "y", "z"][axis]
                    ),
                ));
            }
        }
    }
    scene.walled = walled;
    if let Some(g) = &w.grains {
        scene.lining = Some(wall_grains(g, scene)?);
    }
    Ok(())
}

/// `[walls.grains]`: the lattice, tiling the walled planes exactly.
fn wall_grains(g: &raw::WallGrains, scene: &Scene) -> Result<riser_kernels::wall::GrainLayer, SceneError> {
    let axes: Vec<usize> = (0..3).filter(|&a| scene.walled[a]).collect();
    let [axis] = axes[..] else {
        return Err(invalid(
            "walls.grains",
            format!("({} walled axes)", axes.len()),
            "lines the walls of one axis: give walls.axes a single axis",
        ));
    };
    let hexagonal = match g.lattice.as_str() {
        "square" => false,
        "hexagonal" => true,
        other => {
            return Err(invalid("walls.grains.lattice", format!("{other:?}"), "must be \"square\" or \"hexagonal\""))
        }
    };
    let d = scene.diameter;
    let length = |field: &'static str, l: &raw::Length| -> Result<f64, SceneError> {
        let v = l.to_metres(field, Some(d))?;
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(invalid(field, l, "must be a positive length"))
        }
    };
    let spacing = length("walls.grains.spacing", &g.spacing)?;
    let diameter = length("walls.grains.diameter", &g.diameter)?;
    let plane = riser_kernels::wall::in_plane_axes(axis);
    let names = ["x", "y", "z"];
    let pitch = [spacing, if hexagonal { spacing * 3f64.sqrt() / 2.0 } else { spacing }];
    let mut counts = [0usize; 2];
    for k in 0..2 {
        let edge = scene.box_size[plane[k]];
        let n = (edge / pitch[k]).round();
        let what = if k == 1 && hexagonal { "row pitch (sqrt(3)/2 of the spacing)" } else { "spacing" };
        if !(n >= 1.0 && (n * pitch[k] / edge - 1.0).abs() < 1e-6) {
            return Err(invalid(
                "walls.grains.spacing",
                &g.spacing,
                format!(
                    "must tile the box: edge {} ({edge:e} m) over the {what} ({:e} m) is {:.4}, not a whole number",
                    names[plane[k]],
                    pitch[k],
                    edge / pitch[k]
                ),
            ));
        }
        if k == 1 && hexagonal && n as u64 % 2 == 1 {
            return Err(invalid(
                "walls.grains.spacing",
                &g.spacing,
                format!(
                    "gives {n} rows along {}: a hexagonal lattice needs an even row count to be periodic",
                    names[plane[1]]
                ),
            ));
        }
        counts[k] = n as usize;
    }
    let grains = counts[0] as f64 * counts[1] as f64;
    if grains > MAX_GRAINS_PER_PLANE {
        return Err(invalid(
            "walls.grains.spacing",
            &g.spacing,
            format!("gives {grains:e} grains per plane; at most {MAX_GRAINS_PER_PLANE:e}: give a larger spacing"),
        ));
    }
    let largest = scene.diameter_range().1;
    if !(scene.box_size[axis] > diameter + 2.0 * largest) {
        return Err(invalid(
            "walls.grains.diameter",
            &g.diameter,
            format!(
                "leaves no room between the linings: the walled edge {} must exceed the grain diameter plus two \
                 particle diameters",
                names[axis]
            ),
        ));
    }
    // A contact is keyed by its grain's index, so a sphere must meet at most one image of
    // each grain: the in-plane edges must exceed twice the farthest a grain can be listed.
    let law = riser_kernels::contact::Law::new(scene.normal_law, scene.restitution, scene.cohesion);
    let grain_reach = 0.5 * largest + law.beyond_contact(0.5 * largest) + scene.skin + 0.5 * diameter;
    if let Some(k) = (0..2).find(|&k| !(scene.box_size[plane[k]] > 2.0 * grain_reach)) {
        return Err(invalid(
            "walls.grains.diameter",
            &g.diameter,
            format!(
                "is too large for the box: edge {} ({:e} m) must exceed twice the particle radius plus the grain \
                 radius, the skin and the cohesion's reach ({:e} m), or a sphere would meet two images of a grain",
                names[plane[k]],
                scene.box_size[plane[k]],
                2.0 * grain_reach
            ),
        ));
    }
    let spacing = [0, 1].map(|k| scene.box_size[plane[k]] / counts[k] as f64);
    let layer = riser_kernels::wall::GrainLayer { axis, radius: 0.5 * diameter, counts, spacing, hexagonal };
    if let Some(initial) = &scene.initial {
        file_particles_clear_the_lining(initial, scene, &layer)?;
    }
    Ok(layer)
}

/// Grains per plane of a `[walls.grains]` lining, at most: the rebuild lists them by a
/// u32 index (`riser_kernels::wall::PLANE` is the plane's own).
const MAX_GRAINS_PER_PLANE: f64 = 1e8;

/// `particles.from` against the lining: a particle may overlap a grain by at most the
/// pairs' allowance (5% of the touching distance), as it may another particle.
fn file_particles_clear_the_lining(
    initial: &InitialParticles,
    scene: &Scene,
    layer: &riser_kernels::wall::GrainLayer,
) -> Result<(), SceneError> {
    let bx = riser_kernels::PeriodicBox::new(scene.box_size);
    let mut near = Vec::new();
    for (id, &position) in initial.position.iter().enumerate() {
        let r = 0.5 * scene.sizes.as_ref().map_or(scene.diameter, |s| s.diameters[id]);
        let touching = r + layer.radius;
        for upper in [false, true] {
            let wall = (layer.axis as u8) << 1 | u8::from(upper);
            near.clear();
            layer.near(&bx, position, touching, &mut near);
            for &grain in &near {
                let d = riser_kernels::wall::grain_offset(&bx, layer.axis, position, layer.centre(&bx, wall, grain));
                let overlap = touching - (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                if overlap > MAX_IMPORT_OVERLAP * touching {
                    return Err(invalid(
                        "particles.from",
                        format!(
                            "(particle {id} overlaps grain {grain} of the {} lining by {overlap:e} m)",
                            riser_kernels::wall::wall_name(wall)
                        ),
                        format!(
                            "overlaps with the lining's grains must stay within {} of the touching distance ({:e} m)",
                            MAX_IMPORT_OVERLAP,
                            MAX_IMPORT_OVERLAP * touching
                        ),
                    ));
                }
            }
        }
    }
    Ok(())
}

/// The particles and the box they fill.
struct ParticleSection {
    diameter: f64,
    density: f64,
    box_size: [f64; 3],
    count: usize,
    particle_volume: f64,
    initial: Option<super::InitialParticles>,
    sizes: Option<super::ParticleSizes>,
}

/// `[particles]` and `[box]`.
fn particles(
    p: &raw::Particles,
    domain: &raw::Domain,
    folder: Option<&std::path::Path>,
) -> Result<ParticleSection, SceneError> {
    let diameter = p.diameter.to_metres("particles.diameter", None)?;
    let (lo, hi) = DIAMETER_RANGE;
    if !(diameter >= lo && diameter <= hi) {
        return Err(invalid(
            "particles.diameter",
            &p.diameter,
            format!("must be a positive length in [{lo:e}, {hi:e}] m"),
        ));
    }
    let (lo, hi) = PARTICLE_DENSITY_RANGE;
    let density = within("particles.density", p.density, lo, hi, "kg/m^3")?;

    if domain.size.len() != 3 {
        return Err(invalid(
            "box.size",
            format!("({} entries)", domain.size.len()),
            "must be three edges [x, y, z], e.g. [\"30 d\", \"120 d\", \"30 d\"]",
        ));
    }
    let mut box_size = [0.0; 3];
    for (a, length) in domain.size.iter().enumerate() {
        let v = length.to_metres("box.size", Some(diameter))?;
        if !(v.is_finite() && v > diameter) {
            return Err(invalid(
                "box.size",
                length,
                format!(
                    "each edge must be finite and longer than one particle diameter ({diameter:e} m); edge {} is not",
                    ["x", "y", "z"][a]
                ),
            ));
        }
        box_size[a] = v;
    }
    let volume = box_size.iter().product::<f64>();
    let particle_volume = std::f64::consts::PI / 6.0 * diameter.powi(3);
    if let Some(given) = &p.from {
        if p.sizes.is_some() {
            return Err(invalid(
                "particles.sizes",
                "(given with particles.from)",
                "the file gives every particle's diameter: remove it",
            ));
        }
        let (initial, sizes) = initial_particles(p, given, folder, diameter, density, box_size)?;
        let count = initial.position.len();
        return Ok(ParticleSection {
            diameter,
            density,
            box_size,
            count,
            particle_volume,
            initial: Some(initial),
            sizes,
        });
    }
    let shape = p.sizes.as_ref().map(|s| super::sizes::Shape::parse(s, diameter)).transpose()?;
    let mean_volume = shape.as_ref().map_or(particle_volume, super::sizes::Shape::mean_volume);
    let count = particle_count(p, mean_volume, volume, shape.is_some())?;
    let sizes = shape.map(|s| s.particles(count)).transpose()?;
    let phi = sizes.as_ref().map_or(count as f64 * particle_volume, super::ParticleSizes::solid_volume) / volume;
    if phi >= 0.6 {
        return Err(invalid(
            "particles.count",
            count,
            format!("gives solid fraction {phi:.3}; it must stay below 0.6"),
        ));
    }
    if let Some(t) = p.granular_temperature {
        within("particles.granular_temperature", t, 0.0, SPEED_LIMIT * SPEED_LIMIT, "m^2/s^2 per component")?;
    }
    Ok(ParticleSection { diameter, density, box_size, count, particle_volume, initial: None, sizes })
}

/// The number of particles `count` or `solid_fraction` asks for, for particles of mean
/// volume `mean_volume` in a box of `volume` [m³] (`sized`: of a size distribution).
fn particle_count(p: &raw::Particles, mean_volume: f64, volume: f64, sized: bool) -> Result<usize, SceneError> {
    match (p.solid_fraction, p.count) {
        (Some(phi), None) => {
            if !(phi.is_finite() && phi > 0.0 && phi < 0.6) {
                return Err(invalid(
                    "particles.solid_fraction",
                    Number(phi),
                    "must be in (0, 0.6): random placement cannot pack denser",
                ));
            }
            let count = (phi * volume / mean_volume).floor();
            if count > MAX_PARTICLES {
                return Err(invalid(
                    "particles.solid_fraction",
                    Number(phi),
                    format!("gives {count:.3e} particles in this box; at most {MAX_PARTICLES:e}: use a smaller box"),
                ));
            }
            if count < 1.0 {
                let valid = if sized {
                    "gives no particle of this size distribution in this box".to_owned()
                } else {
                    format!(
                        "gives no particle in this box (one particle is solid fraction {:.3e}); use `count = 0` for an empty box",
                        mean_volume / volume
                    )
                };
                return Err(invalid("particles.solid_fraction", Number(phi), valid));
            }
            Ok(count as usize)
        }
        (None, Some(n)) => {
            if n as f64 > MAX_PARTICLES {
                return Err(invalid("particles.count", n, format!("must be at most {MAX_PARTICLES:e}")));
            }
            usize::try_from(n).map_err(|_| invalid("particles.count", n, "too many particles for this machine"))
        }
        (Some(_), Some(_)) => Err(invalid(
            "particles.count",
            "(given with solid_fraction)",
            "give either `count` or `solid_fraction`, not both",
        )),
        (None, None) => {
            Err(invalid("particles", "(neither count nor solid_fraction)", "give `count` or `solid_fraction`"))
        }
    }
}

/// `particles.from`: the file read and checked against the scene's material and box.
/// Random placement's `count`, `solid_fraction` and `granular_temperature` do not apply.
fn initial_particles(
    p: &raw::Particles,
    given: &str,
    folder: Option<&std::path::Path>,
    diameter: f64,
    density: f64,
    box_size: [f64; 3],
) -> Result<(super::InitialParticles, Option<super::ParticleSizes>), SceneError> {
    for (field, present) in [
        ("particles.count", p.count.is_some()),
        ("particles.solid_fraction", p.solid_fraction.is_some()),
        ("particles.granular_temperature", p.granular_temperature.is_some()),
    ] {
        if present {
            return Err(invalid(
                field,
                "(given with particles.from)",
                "the file gives the particles and their velocities: remove it",
            ));
        }
    }
    let path = match folder {
        Some(dir) if std::path::Path::new(given).is_relative() => dir.join(given),
        _ => std::path::PathBuf::from(given),
    };
    let bytes = std::fs::read(&path)
        .map_err(|e| invalid("particles.from", given, format!("cannot read {}: {e}", path.display())))?;
    let table = super::particle_file::parse(&path, &bytes).map_err(|e| invalid("particles.from", given, e))?;
    let order = super::particle_file::check(&table, density, box_size)
        .map_err(|e| invalid("particles.from", given, format!("{}: {e}", path.display())))?;
    let low = table.bounds.map_or([0.0; 3], |(low, _)| low);
    let position = order.iter().map(|&k| std::array::from_fn(|a| table.position[k][a] - low[a])).collect();
    let velocity = order.iter().map(|&k| table.velocity[k]).collect();
    // One size, the scene's: no distribution (so such a scene is the same physics as
    // before sizes existed). Otherwise every particle keeps its own diameter.
    let one_size = table.diameter.iter().all(|&d| (d - diameter).abs() <= 1e-9 * diameter);
    let sizes = (!one_size).then(|| {
        super::ParticleSizes::new("particles.from".to_owned(), order.iter().map(|&k| table.diameter[k]).collect())
    });
    let initial = super::InitialParticles {
        given: given.to_owned(),
        path,
        digest: xxhash_rust::xxh3::xxh3_64(&bytes),
        position: std::sync::Arc::new(position),
        velocity: std::sync::Arc::new(velocity),
    };
    Ok((initial, sizes))
}

/// `[contact]`: the restitution and the normal law; `mass` is a particle's [kg].
fn contact(c: &raw::Contact, mass: f64) -> Result<(f64, NormalLawSpec), SceneError> {
    let restitution = c.restitution;
    if !(restitution > 0.0 && restitution <= 1.0) {
        return Err(invalid("contact.restitution", Number(restitution), "must be in (0, 1]"));
    }
    let normal_law = match c.model {
        raw::NormalModel::Hertz => {
            for (field, given) in
                [("contact.stiffness", c.stiffness.is_some()), ("contact.collision_time", c.collision_time.is_some())]
            {
                if given {
                    return Err(invalid(
                        field,
                        "(given)",
                        "is for model = \"linear\"; a Hertz spring is set by youngs_modulus and poisson_ratio",
                    ));
                }
            }
            let youngs_modulus = c.youngs_modulus.ok_or_else(|| {
                invalid("contact.youngs_modulus", "(missing)", "a Hertz contact needs a Young's modulus in Pa")
            })?;
            let (lo, hi) = YOUNGS_MODULUS_RANGE;
            let youngs_modulus = within("contact.youngs_modulus", youngs_modulus, lo, hi, "Pa")?;
            let poisson_ratio = c.poisson_ratio.unwrap_or(0.22);
            if !(poisson_ratio > -1.0 && poisson_ratio < 0.5) {
                return Err(invalid("contact.poisson_ratio", Number(poisson_ratio), "must be in (-1, 0.5)"));
            }
            let damping = match c.damping.unwrap_or(raw::Damping::AntypovElliott) {
                raw::Damping::AntypovElliott => riser_kernels::contact::DampingCalibration::AntypovElliott,
                raw::Damping::Mfix => riser_kernels::contact::DampingCalibration::Mfix,
            };
            NormalLawSpec::Hertz { youngs_modulus, poisson_ratio, damping }
        }
        raw::NormalModel::Linear => {
            for (field, given) in [
                ("contact.youngs_modulus", c.youngs_modulus.is_some()),
                ("contact.poisson_ratio", c.poisson_ratio.is_some()),
                ("contact.damping", c.damping.is_some()),
            ] {
                if given {
                    return Err(invalid(
                        field,
                        "(given)",
                        "is for model = \"hertz\"; a linear spring takes `stiffness` or `collision_time`",
                    ));
                }
            }
            let stiffness = match (c.stiffness, c.collision_time) {
                (Some(k), None) => positive("contact.stiffness", k, "stiffness in N/m")?,
                (None, Some(t)) => {
                    let t = positive("contact.collision_time", t, "time in s")?;
                    riser_kernels::contact::LinearSpringDashpot::stiffness_for_collision_time(
                        t,
                        mass / 2.0,
                        restitution,
                    )
                }
                (given, _) => {
                    let value = if given.is_some() {
                        "(given with `collision_time`)"
                    } else {
                        "(missing, and so is `collision_time`)"
                    };
                    return Err(invalid(
                        "contact.stiffness",
                        value,
                        "give exactly one of `stiffness` [N/m] or `collision_time` [s]",
                    ));
                }
            };
            NormalLawSpec::Linear { stiffness }
        }
    };
    Ok((restitution, normal_law))
}

/// `[friction]`: Mindlin's no-slip spring (E and ν of the Hertz contact) or a linear one
/// (`stiffness` [N/m]; with a linear normal spring it defaults to 2/7 of its stiffness, the
/// ratio that gives the tangential and normal oscillations one period for spheres), and
/// the Coulomb coefficient μ in [0, 10].
fn friction(f: Option<&raw::Friction>, restitution: f64, normal: NormalLawSpec) -> Result<Friction, SceneError> {
    use riser_kernels::contact::{Coulomb, LinearShear, Mindlin};
    let Some(f) = f else { return Ok(Friction::None) };
    let mu = within("friction.coefficient", f.coefficient, 0.0, 10.0, "")?;
    match f.model {
        raw::FrictionModel::Mindlin => {
            if f.stiffness.is_some() {
                return Err(invalid(
                    "friction.stiffness",
                    "(given)",
                    "is for model = \"linear_history\"; Mindlin's spring follows from the contact's E and nu",
                ));
            }
            let NormalLawSpec::Hertz { youngs_modulus, poisson_ratio, .. } = normal else {
                return Err(invalid(
                    "friction.model",
                    "\"mindlin\"",
                    "needs contact.model = \"hertz\" (its E and nu); with a linear contact use \"linear_history\"",
                ));
            };
            let law = Coulomb::new(mu, Mindlin::same_material(youngs_modulus, poisson_ratio), restitution);
            Ok(with_rolling(Friction::Mindlin(law), f)?)
        }
        raw::FrictionModel::LinearHistory => {
            let stiffness = match (f.stiffness, normal) {
                (Some(k), _) => positive("friction.stiffness", k, "stiffness in N/m")?,
                (None, NormalLawSpec::Linear { stiffness }) => stiffness * 2.0 / 7.0,
                (None, NormalLawSpec::Hertz { .. }) => {
                    return Err(invalid(
                        "friction.stiffness",
                        "(missing)",
                        "model = \"linear_history\" with a Hertz contact needs the tangential stiffness in N/m",
                    ))
                }
            };
            let law = Coulomb::new(mu, LinearShear { stiffness }, restitution);
            Ok(with_rolling(Friction::LinearHistory(law), f)?)
        }
    }
}

/// `friction`'s rolling resistance, when `[friction]` names one with `rolling`: "sds"
/// with `rolling_stiffness` and `rolling_coefficient` (and optionally `rolling_damping`,
/// default 0), or "constant_torque" with `rolling_coefficient`.
fn with_rolling(friction: Friction, f: &raw::Friction) -> Result<Friction, SceneError> {
    use riser_kernels::contact::{RollingConstant, RollingSds, RollingSpec};
    let Some(model) = f.rolling else {
        for (field, given) in [
            ("friction.rolling_stiffness", f.rolling_stiffness.is_some()),
            ("friction.rolling_damping", f.rolling_damping.is_some()),
            ("friction.rolling_coefficient", f.rolling_coefficient.is_some()),
        ] {
            if given {
                return Err(invalid(
                    field,
                    "(given)",
                    "needs `rolling = \"sds\"` or \"constant_torque\" to choose the model",
                ));
            }
        }
        return Ok(friction);
    };
    let needed = |field: &'static str, what: &str| {
        invalid(
            field,
            "(missing)",
            format!("this rolling resistance needs `{}`, {what}", field.trim_start_matches("friction.")),
        )
    };
    let coefficient = f.rolling_coefficient.ok_or_else(|| needed("friction.rolling_coefficient", "mu_r"))?;
    let coefficient = within("friction.rolling_coefficient", coefficient, 0.0, 10.0, "")?;
    let spec = match model {
        raw::RollingModel::Sds => {
            let stiffness = f.rolling_stiffness.ok_or_else(|| needed("friction.rolling_stiffness", "k_r in N/m"))?;
            let stiffness = positive("friction.rolling_stiffness", stiffness, "stiffness in N/m")?;
            let damping = within("friction.rolling_damping", f.rolling_damping.unwrap_or(0.0), 0.0, 1.0, "N s/m")?;
            RollingSpec::SpringDashpotSlider(RollingSds { stiffness, damping, coefficient })
        }
        raw::RollingModel::ConstantTorque => {
            for (field, given) in [
                ("friction.rolling_stiffness", f.rolling_stiffness.is_some()),
                ("friction.rolling_damping", f.rolling_damping.is_some()),
            ] {
                if given {
                    return Err(invalid(
                        field,
                        "(given)",
                        "is for rolling = \"sds\"; the constant torque takes only `rolling_coefficient`",
                    ));
                }
            }
            RollingSpec::ConstantTorque(RollingConstant { coefficient })
        }
    };
    Ok(friction.with_rolling(spec))
}

/// `[cohesion]`: the square force F_c [N], or van der Waals (Hamaker constant and cut-offs,
/// lengths in metres or diameters `d`). Either way its largest pull, in contact, may be up
/// to a million times the grain's weight at 9.8 m/s^2 (the paper's Bo is 161): beyond that
/// no step resolves the cohesive well.
fn cohesion(
    cohesion: Option<&raw::Cohesion>,
    mass: f64,
    diameter: f64,
    normal_law: NormalLawSpec,
) -> Result<Option<CohesionSpec>, SceneError> {
    let Some(coh) = cohesion else { return Ok(None) };
    let limit = 1e6 * mass * STANDARD_GRAVITY;
    let refuse_for = |field: &'static str, given: bool, model: &str, valid: &str| {
        if given {
            Err(invalid(field, "given", format!("is not a parameter of model = \"{model}\" ({valid})")))
        } else {
            Ok(())
        }
    };
    if coh.model != raw::CohesionModel::Jkr {
        let model = if coh.model == raw::CohesionModel::SquareForce { "square_force" } else { "van_der_waals" };
        let valid = "surface_energy and separation are JKR's (model = \"jkr\")";
        refuse_for("cohesion.surface_energy", coh.surface_energy.is_some(), model, valid)?;
        refuse_for("cohesion.separation", coh.separation.is_some(), model, valid)?;
    }
    match coh.model {
        raw::CohesionModel::Jkr => jkr(coh, limit, diameter, normal_law, refuse_for),
        raw::CohesionModel::SquareForce => {
            let square = "square_force takes only `force` [N]";
            refuse_for("cohesion.hamaker_constant", coh.hamaker_constant.is_some(), "square_force", square)?;
            refuse_for("cohesion.inner_cutoff", coh.inner_cutoff.is_some(), "square_force", square)?;
            refuse_for("cohesion.outer_cutoff", coh.outer_cutoff.is_some(), "square_force", square)?;
            refuse_for("cohesion.asperities", coh.asperities.is_some(), "square_force", square)?;
            let force = coh.force.ok_or_else(|| {
                invalid("cohesion.force", "missing", "model = \"square_force\" needs `force`, the pull in contact [N]")
            })?;
            within("cohesion.force", force, 0.0, limit, "N (Bond number <= 1e6)")?;
            Ok(Some(CohesionSpec::SquareForce { force }))
        }
        raw::CohesionModel::VanDerWaals => {
            let vdw = "van_der_waals takes `hamaker_constant`, `inner_cutoff`, `outer_cutoff` and `asperities`";
            refuse_for("cohesion.force", coh.force.is_some(), "van_der_waals", vdw)?;
            let needed = |field: &'static str, what: &str| {
                invalid(
                    field,
                    "missing",
                    format!("model = \"van_der_waals\" needs `{}`, {what}", field.trim_start_matches("cohesion.")),
                )
            };
            let length = |field: &'static str, value: Option<&raw::Length>| {
                value.map(|l| l.to_metres(field, Some(diameter))).transpose()
            };
            let hamaker = coh.hamaker_constant.ok_or_else(|| needed("cohesion.hamaker_constant", "A [J]"))?;
            within("cohesion.hamaker_constant", hamaker, 1e-23, 1e-16, "J")?;
            let inner = length("cohesion.inner_cutoff", coh.inner_cutoff.as_ref())?.ok_or_else(|| {
                needed("cohesion.inner_cutoff", "the gap z0 where the pull stops growing (e.g. \"0.4 nm\")")
            })?;
            within("cohesion.inner_cutoff", inner, 1e-12, 1e-3 * diameter, "m (at most 1e-3 d)")?;
            let outer = length("cohesion.outer_cutoff", coh.outer_cutoff.as_ref())?.ok_or_else(|| {
                needed("cohesion.outer_cutoff", "the gap from which the pull is zero (0: in contact only)")
            })?;
            if outer != 0.0 && !(outer > inner && outer <= diameter) {
                return Err(invalid(
                    "cohesion.outer_cutoff",
                    Number(outer),
                    format!("must be 0 (in contact only) or in ({inner:e}, {diameter:e}] m: beyond inner_cutoff, at most 1 d"),
                ));
            }
            let asperities = length("cohesion.asperities", coh.asperities.as_ref())?.unwrap_or(0.0);
            within("cohesion.asperities", asperities, 0.0, diameter, "m (at most 1 d)")?;
            let law = VanDerWaals { hamaker, inner_cutoff: inner, outer_cutoff: outer, asperities };
            let peak = CohesionSpec::VanDerWaals(law).peak_force(diameter / 4.0);
            if peak > limit {
                return Err(invalid(
                    "cohesion.hamaker_constant",
                    Number(hamaker),
                    format!(
                        "pulls {peak:e} N in contact, more than 1e6 times the grain's weight ({limit:e} N): \
                         lower it or raise inner_cutoff"
                    ),
                ));
            }
            Ok(Some(CohesionSpec::VanDerWaals(law)))
        }
    }
}

/// `[cohesion] model = "jkr"`: the surface energy γ [J/m²] (positive; its pull-off force
/// 3π γ R* between two grains of the reference size at most 1e6 weights) and where a neck
/// lets go, with a Hertz contact only (JKR is Hertz's elastic sphere with adhesion).
fn jkr(
    coh: &raw::Cohesion,
    limit: f64,
    diameter: f64,
    normal_law: NormalLawSpec,
    refuse_for: impl Fn(&'static str, bool, &str, &str) -> Result<(), SceneError>,
) -> Result<Option<CohesionSpec>, SceneError> {
    let valid = "jkr takes `surface_energy` [J/m^2] and `separation` (\"neck_end\" or \"pull_off\")";
    refuse_for("cohesion.force", coh.force.is_some(), "jkr", valid)?;
    refuse_for("cohesion.hamaker_constant", coh.hamaker_constant.is_some(), "jkr", valid)?;
    refuse_for("cohesion.inner_cutoff", coh.inner_cutoff.is_some(), "jkr", valid)?;
    refuse_for("cohesion.outer_cutoff", coh.outer_cutoff.is_some(), "jkr", valid)?;
    refuse_for("cohesion.asperities", coh.asperities.is_some(), "jkr", valid)?;
    if let NormalLawSpec::Linear { .. } = normal_law {
        return Err(invalid(
            "cohesion.model",
            "\"jkr\"",
            "needs contact.model = \"hertz\" (JKR adds adhesion to the Hertz contact; the contact is linear)",
        ));
    }
    let surface_energy = coh.surface_energy.ok_or_else(|| {
        invalid("cohesion.surface_energy", "missing", "model = \"jkr\" needs `surface_energy`, gamma [J/m^2]")
    })?;
    let pull_off = 3.0 * std::f64::consts::PI * diameter / 4.0;
    let largest = limit / pull_off;
    if !(surface_energy > 0.0 && surface_energy <= largest) {
        return Err(invalid(
            "cohesion.surface_energy",
            Number(surface_energy),
            format!(
                "must be positive, at most {largest:e} J/m^2 (a pull-off force 3 pi gamma R* of at most 1e6 times \
                 the grain's weight, {limit:e} N)"
            ),
        ));
    }
    let separation = match coh.separation.as_deref() {
        None | Some("neck_end") => Separation::NeckEnd,
        Some("pull_off") => Separation::PullOff,
        Some(other) => {
            return Err(invalid(
                "cohesion.separation",
                format!("{other:?}"),
                "must be \"neck_end\" (the default: the neck breaks where dδ/da = 0, F = -5/9 F_po) or \
                 \"pull_off\" (at the force minimum -F_po, as LAMMPS)",
            ))
        }
    };
    Ok(Some(CohesionSpec::Jkr { surface_energy, separation }))
}

/// `[gravity]` [m/s²].
fn gravity(gravity: Option<&raw::Gravity>) -> Result<Option<[f64; 3]>, SceneError> {
    Ok(match gravity {
        None => None,
        Some(g) => {
            let [x, y, z] = g.acceleration[..] else {
                return Err(invalid(
                    "gravity.acceleration",
                    format!("{:?}", g.acceleration),
                    "must be three components [x, y, z] in m/s^2",
                ));
            };
            if g.acceleration.iter().any(|a| !(a.abs() <= GRAVITY_RANGE)) {
                return Err(invalid(
                    "gravity.acceleration",
                    format!("{:?}", g.acceleration),
                    format!("each component must be finite and in [-{GRAVITY_RANGE:e}, {GRAVITY_RANGE:e}] m/s^2"),
                ));
            }
            Some([x, y, z])
        }
    })
}

/// `[time]`: the DEM step, absolute or as a fraction of the collision time.
fn time(t: &raw::Time, scene: &mut Scene) -> Result<(), SceneError> {
    match (t.dt, t.dt_fraction) {
        (Some(dt), None) => {
            if t.reference_speed.is_some() {
                return Err(invalid(
                    "time.reference_speed",
                    "(given with dt)",
                    "goes with `dt_fraction`, not with an absolute `dt`",
                ));
            }
            scene.dt = positive("time.dt", dt, "time step in s")?;
        }
        (None, Some(fraction)) => {
            if !(fraction > 0.0 && fraction <= 1.0) {
                return Err(invalid(
                    "time.dt_fraction",
                    Number(fraction),
                    "must be in (0, 1]: the fraction of the collision time per step",
                ));
            }
            let reference_speed = positive("time.reference_speed", t.reference_speed.unwrap_or(1.0), "speed in m/s")?;
            within("time.reference_speed", reference_speed, 0.0, SPEED_LIMIT, "m/s")?;
            scene.dt_rule = TimeStepRule::CollisionFraction { fraction, reference_speed };
            scene.dt = fraction * scene.collision_time(reference_speed);
        }
        (given, _) => {
            let value =
                if given.is_some() { "(given with `dt_fraction`)" } else { "(missing, and so is `dt_fraction`)" };
            return Err(invalid(
                "time.dt",
                value,
                "give exactly one of `dt` [s] or `dt_fraction` (of the collision time at `reference_speed`)",
            ));
        }
    }
    Ok(())
}

/// `[neighbours]`: the skin, and the box edge it allows.
fn neighbours(n: &raw::Neighbours, domain: &raw::Domain, scene: &mut Scene) -> Result<(), SceneError> {
    let (diameter, box_size) = (scene.diameter, scene.box_size);
    let skin = match &n.skin {
        Some(s) => s.to_metres("neighbours.skin", Some(diameter))?,
        None => DEFAULT_SKIN_DIAMETERS * diameter,
    };
    if !(skin.is_finite() && skin > 0.0) {
        let written = n.skin.as_ref().map_or_else(String::new, ToString::to_string);
        return Err(invalid("neighbours.skin", format!("{written} (= {skin:e} m)"), "must be a positive length"));
    }
    scene.skin = skin;
    let cutoff = scene.neighbour_cutoff();
    if let Some(a) = box_size.iter().position(|&l| l < 2.0 * cutoff) {
        return Err(invalid(
            "box.size",
            &domain.size[a],
            format!(
                "each edge must be at least twice the neighbour cutoff (largest diameter + skin = {cutoff:.4e} m), i.e. >= {:.4e} m, for periodic minimum image; edge {} is not",
                2.0 * cutoff,
                ["x", "y", "z"][a]
            ),
        ));
    }
    Ok(())
}

/// `[output]`: the row and snapshot intervals.
fn output(o: &raw::Output, scene: &mut Scene) -> Result<(), SceneError> {
    let interval = o.interval.unwrap_or(1e-3_f64.min(scene.duration.max(scene.dt) / 10.0));
    scene.output_interval = positive("output.interval", interval, "time in s")?;
    if let Some(t) = o.snapshot_interval {
        scene.snapshot_interval = Some(positive("output.snapshot_interval", t, "time in s")?);
    }
    Ok(())
}

/// `[diagnostics]` (physics.md §10).
fn diagnostics(d: &raw::Diagnostics, spec: &mut DiagnosticsSpec, scene: &Scene) -> Result<(), SceneError> {
    let diameter = scene.diameter;
    if let Some(t) = d.bond_time {
        spec.bond_time = positive("diagnostics.bond_time", t, "contact duration in s")?;
    }
    if let Some(bin) = &d.bin {
        let side = bin.to_metres("diagnostics.bin", Some(diameter))?;
        spec.bin = positive("diagnostics.bin", side, "length")
            .map_err(|_| invalid("diagnostics.bin", bin, "must be a positive length, e.g. \"10 d\""))?;
        // The heterogeneity index needs a whole number of bins per edge and a counter per
        // bin: bound the count in f64 before anything allocates it.
        let per_axis = scene.box_size.map(|l| l / spec.bin);
        let total: f64 = per_axis.iter().product();
        if total > MAX_HETEROGENEITY_BINS {
            let smallest = (scene.box_size.iter().product::<f64>() / MAX_HETEROGENEITY_BINS).cbrt();
            return Err(invalid(
                "diagnostics.bin",
                bin,
                format!(
                    "gives {total:.3e} bins ({:.3e} x {:.3e} x {:.3e}); at most {MAX_HETEROGENEITY_BINS:e} \
                     (one counter each): use a bin of at least {smallest:.3e} m ({:.2} d)",
                    per_axis[0],
                    per_axis[1],
                    per_axis[2],
                    smallest / diameter
                ),
            ));
        }
        if let Some(a) = per_axis.iter().position(|&n| (n - n.round()).abs() > 1e-9 * n || n.round() < 1.0) {
            return Err(invalid(
                "diagnostics.bin",
                bin,
                format!(
                    "box edge {} ({:e} m) must be a whole number of bins; it is {:.4} bins",
                    ["x", "y", "z"][a],
                    scene.box_size[a],
                    per_axis[a]
                ),
            ));
        }
    }
    if let Some(t) = d.average_from {
        if !(t.is_finite() && t >= 0.0) {
            return Err(invalid("diagnostics.average_from", Number(t), "must be a finite time >= 0 s"));
        }
        spec.average_from = t;
    }
    if let Some(v) = d.v_a_crit {
        spec.v_a_crit = Some(positive("diagnostics.v_a_crit", v, "speed in m/s")?);
    }
    if let Some(v) = d.v_b_crit {
        spec.v_b_crit = positive("diagnostics.v_b_crit", v, "speed in m/s")?;
    }
    Ok(())
}

/// `[checkpoint]`: when checkpoints are written and how many are kept.
fn checkpoint(c: &raw::Checkpoint) -> Result<CheckpointPolicy, SceneError> {
    let mut policy = CheckpointPolicy::default();
    if c.every_steps.is_some() || c.every_seconds.is_some() {
        policy.every_steps = c.every_steps;
        policy.every_seconds = c.every_seconds;
    }
    if policy.every_steps == Some(0) {
        return Err(invalid("checkpoint.every_steps", 0, "must be at least 1"));
    }
    if let Some(t) = policy.every_seconds {
        positive("checkpoint.every_seconds", t, "wall time in s")?;
    }
    if let Some(k) = c.keep {
        if k == 0 {
            return Err(invalid(
                "checkpoint.keep",
                0,
                "must be at least 1: the newest valid checkpoint is never deleted",
            ));
        }
        policy.keep = usize::try_from(k).unwrap_or(usize::MAX);
    }
    Ok(policy)
}

/// `[gas]`: the gas phase and its solver's iteration cap.
fn gas(g: &raw::Gas, scene: &mut Scene) -> Result<(), SceneError> {
    scene.gas = Some(gas_spec(g, scene)?);
    if let Some(cap) = g.pressure_max_iterations {
        if cap == 0 {
            return Err(invalid(
                "gas.pressure_max_iterations",
                0,
                format!("must be at least 1 (default {DEFAULT_PRESSURE_MAX_ITERATIONS})"),
            ));
        }
        scene.pressure_max_iterations = usize::try_from(cap).unwrap_or(usize::MAX);
    }
    Ok(())
}

fn gas_spec(g: &raw::Gas, scene: &Scene) -> Result<GasSpec, SceneError> {
    let (lo, hi) = GAS_DENSITY_RANGE;
    let density = within("gas.density", g.density, lo, hi, "kg/m^3")?;
    let (lo, hi) = GAS_VISCOSITY_RANGE;
    let viscosity = within("gas.viscosity", g.viscosity, lo, hi, "Pa s")?;
    let superficial_velocity = match g.superficial_velocity {
        Some(u) => Some(within("gas.superficial_velocity", u, -SPEED_LIMIT, SPEED_LIMIT, "m/s")?),
        None => None,
    };
    let cell_size = match &g.cell_size {
        Some(l) => l.to_metres("gas.cell_size", Some(scene.diameter))?,
        None => 2.0 * scene.diameter,
    };
    let cell_size = positive("gas.cell_size", cell_size, "length")?;
    let largest = scene.diameter_range().1;
    if cell_size < largest {
        return Err(invalid(
            "gas.cell_size",
            Number(cell_size),
            format!("must be at least the largest particle diameter ({largest:e} m)"),
        ));
    }
    let cells: f64 = scene.box_size.iter().map(|l| l / cell_size).product();
    if cells > MAX_GAS_CELLS {
        return Err(invalid(
            "gas.cell_size",
            Number(cell_size),
            format!("gives {cells:.3e} gas cells; at most {MAX_GAS_CELLS:e}: use larger cells or a smaller box"),
        ));
    }
    for (a, &l) in scene.box_size.iter().enumerate() {
        let cells = l / cell_size;
        if (cells - cells.round()).abs() > 1e-6 * cells || cells.round() < 1.0 {
            return Err(invalid(
                "gas.cell_size",
                Number(cell_size),
                format!(
                    "box edge {} ({l:e} m) must be a whole number of cells; it is {cells:.4} cells",
                    ["x", "y", "z"][a]
                ),
            ));
        }
    }
    let dt = positive("gas.dt", g.dt.unwrap_or(DEFAULT_FLUID_DT), "fluid time step in s")?;
    if dt < scene.dt {
        return Err(invalid("gas.dt", Number(dt), format!("must be at least the DEM step time.dt = {:e} s", scene.dt)));
    }
    let pressure_tolerance = g.pressure_tolerance.unwrap_or(1e-10);
    if !(pressure_tolerance > 0.0 && pressure_tolerance < 1.0) {
        return Err(invalid(
            "gas.pressure_tolerance",
            Number(pressure_tolerance),
            "must be in (0, 1): a relative residual",
        ));
    }
    use riser_kernels::{coupling::Scheme, drag::DragLaw};
    let spec = GasSpec {
        density,
        viscosity,
        superficial_velocity,
        drag: match g.drag.unwrap_or(raw::Drag::Hkl) {
            raw::Drag::Hkl => DragLaw::Hkl,
            raw::Drag::WenYu => DragLaw::WenYu,
            raw::Drag::Stokes => DragLaw::Stokes,
        },
        coupling: match g.coupling.unwrap_or(raw::Coupling::ParticleInCell) {
            raw::Coupling::ParticleInCell => Scheme::ParticleInCell,
            raw::Coupling::LinearHat => Scheme::LinearHat,
        },
        cell_size,
        dt,
        pressure_tolerance,
        projection: match g.projection.unwrap_or(raw::Projection::Split) {
            raw::Projection::Split => riser_kernels::gas::flow::Projection::Split,
            raw::Projection::Exact => riser_kernels::gas::flow::Projection::Exact,
        },
    };
    // A fluid step beyond a stability limit is refused here, at load, rather than run:
    // the explicit advection and viscous terms blow up past theirs, and past the
    // displacement limit the coupling lags the particles by more than the estimates hold.
    let limits = FluidLimits::new(scene, &spec);
    let (binding, limit) = limits.smallest();
    if dt > limit {
        return Err(invalid(
            "gas.dt",
            Number(dt),
            format!(
                "exceeds the fluid step's {binding} limit {limit:.3e} s, so it is refused (limits: advection {:.3e} s \
                 at CFL {FLUID_CFL} and |u| = {:.3} m/s, viscous {:.3e} s at eps_g = {}, particle displacement {:.3e} s \
                 at the Stokes slip {:.3} m/s): use gas.dt <= {limit:.3e} s (physics.md 7.4 recommends 1e-5 to 2e-5 s \
                 for the paper's case)",
                limits.advection,
                limits.speed,
                limits.viscous,
                riser_kernels::coupling::MIN_GAS_FRACTION,
                limits.displacement,
                limits.slip
            ),
        ));
    }
    Ok(spec)
}
