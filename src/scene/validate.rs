//! Validation of a parsed scene file, one function per section, in the order the file's
//! sections are checked (the first invalid value is the one reported). Every error
//! names the field, the value and what would be valid; lengths given in particle
//! diameters are converted to metres here, once.

use super::raw;
use super::{
    invalid, CheckpointPolicy, DiagnosticsSpec, FluidLimits, GasSpec, NormalLawSpec, Number, Scene, SceneError,
    TimeStepRule, DEFAULT_AVERAGE_FROM, DEFAULT_BIN_DIAMETERS, DEFAULT_BOND_TIME, DEFAULT_FLUID_DT,
    DEFAULT_PRESSURE_MAX_ITERATIONS, DEFAULT_SKIN_DIAMETERS, DEFAULT_V_B_CRIT, FLUID_CFL, SCENE_FORMAT,
};

fn positive(field: &'static str, v: f64, what: &str) -> Result<f64, SceneError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(invalid(field, Number(v), format!("must be a positive, finite {what}")))
    }
}

/// The validated scene of a parsed file.
pub(super) fn scene(raw: raw::SceneFile) -> Result<Scene, SceneError> {
    if raw.format != SCENE_FORMAT {
        return Err(invalid("format", raw.format, format!("this riser reads scene format {SCENE_FORMAT}")));
    }
    let p = particles(&raw.particles, &raw.domain)?;
    let (restitution, normal_law) = contact(&raw.contact, p.density * p.particle_volume)?;
    let cohesion_force = cohesion(raw.cohesion.as_ref())?;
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
        granular_temperature: raw.particles.granular_temperature,
        box_size: p.box_size,
        restitution,
        normal_law,
        cohesion_force,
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
    time(t, &mut scene)?;
    neighbours(&raw.neighbours, &raw.domain, &mut scene)?;
    output(&raw.output, &mut scene)?;
    diagnostics(&raw.diagnostics, &mut scene.diagnostics, diameter)?;
    scene.checkpoint = checkpoint(&raw.checkpoint)?;
    if let Some(g) = &raw.gas {
        gas(g, &mut scene)?;
    }
    // Multi-rate stepping is exact to round-off (kernels::multirate); without gas it
    // makes one step() an interval of DEM steps, so there it is asked for.
    scene.multirate = t.multirate.unwrap_or(scene.gas.is_some());
    Ok(scene)
}

/// The particles and the box they fill.
struct ParticleSection {
    diameter: f64,
    density: f64,
    box_size: [f64; 3],
    count: usize,
    particle_volume: f64,
}

/// `[particles]` and `[box]`.
fn particles(p: &raw::Particles, domain: &raw::Domain) -> Result<ParticleSection, SceneError> {
    let diameter = p.diameter.to_metres("particles.diameter", None)?;
    let diameter = positive("particles.diameter", diameter, "length in metres")
        .map_err(|_| invalid("particles.diameter", &p.diameter, "must be a positive, finite length in metres"))?;
    let density = positive("particles.density", p.density, "density in kg/m^3")?;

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
    let particle_count = match (p.solid_fraction, p.count) {
        (Some(phi), None) => {
            if !(phi.is_finite() && phi > 0.0 && phi < 0.6) {
                return Err(invalid(
                    "particles.solid_fraction",
                    Number(phi),
                    "must be in (0, 0.6): random placement cannot pack denser",
                ));
            }
            let count = (phi * volume / particle_volume).floor();
            if count < 1.0 {
                return Err(invalid(
                    "particles.solid_fraction",
                    Number(phi),
                    format!("gives no particle in this box (one particle is solid fraction {:.3e}); use `count = 0` for an empty box", particle_volume / volume),
                ));
            }
            count as usize
        }
        (None, Some(n)) => {
            let phi = n as f64 * particle_volume / volume;
            if phi >= 0.6 {
                return Err(invalid(
                    "particles.count",
                    n,
                    format!("gives solid fraction {phi:.3}; it must stay below 0.6"),
                ));
            }
            usize::try_from(n).map_err(|_| invalid("particles.count", n, "too many particles for this machine"))?
        }
        (Some(_), Some(_)) => {
            return Err(invalid(
                "particles.count",
                "(given with solid_fraction)",
                "give either `count` or `solid_fraction`, not both",
            ))
        }
        (None, None) => {
            return Err(invalid("particles", "(neither count nor solid_fraction)", "give `count` or `solid_fraction`"))
        }
    };
    if let Some(t) = p.granular_temperature {
        if !(t.is_finite() && t >= 0.0) {
            return Err(invalid("particles.granular_temperature", Number(t), "must be >= 0 (m^2/s^2 per component)"));
        }
    }
    Ok(ParticleSection { diameter, density, box_size, count: particle_count, particle_volume })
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
            let youngs_modulus = positive("contact.youngs_modulus", youngs_modulus, "modulus in Pa")?;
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

/// `[cohesion]`: the square-force F_c [N].
fn cohesion(cohesion: Option<&raw::Cohesion>) -> Result<Option<f64>, SceneError> {
    Ok(match cohesion {
        None => None,
        Some(coh) => {
            let raw::CohesionModel::SquareForce = coh.model;
            if !(coh.force.is_finite() && coh.force >= 0.0) {
                return Err(invalid("cohesion.force", Number(coh.force), "must be a finite force >= 0 N"));
            }
            Some(coh.force)
        }
    })
}

/// `[gravity]` [m/s²].
fn gravity(gravity: Option<&raw::Gravity>) -> Result<Option<[f64; 3]>, SceneError> {
    Ok(match gravity {
        None => None,
        Some(g) => {
            if g.acceleration.iter().any(|a| !a.is_finite()) {
                return Err(invalid(
                    "gravity.acceleration",
                    format!("{:?}", g.acceleration),
                    "must be three finite numbers in m/s^2",
                ));
            }
            Some(g.acceleration)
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
                "each edge must be at least twice the neighbour cutoff (diameter + skin = {cutoff:.4e} m), i.e. >= {:.4e} m, for periodic minimum image; edge {} is not",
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
fn diagnostics(d: &raw::Diagnostics, spec: &mut DiagnosticsSpec, diameter: f64) -> Result<(), SceneError> {
    if let Some(t) = d.bond_time {
        spec.bond_time = positive("diagnostics.bond_time", t, "contact duration in s")?;
    }
    if let Some(bin) = &d.bin {
        let side = bin.to_metres("diagnostics.bin", Some(diameter))?;
        spec.bin = positive("diagnostics.bin", side, "length")
            .map_err(|_| invalid("diagnostics.bin", bin, "must be a positive length, e.g. \"10 d\""))?;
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
    let density = positive("gas.density", g.density, "density in kg/m^3")?;
    let viscosity = positive("gas.viscosity", g.viscosity, "viscosity in Pa s")?;
    let superficial_velocity = match g.superficial_velocity {
        Some(u) if !u.is_finite() => {
            return Err(invalid("gas.superficial_velocity", Number(u), "must be finite (m/s)"))
        }
        other => other,
    };
    let cell_size = match &g.cell_size {
        Some(l) => l.to_metres("gas.cell_size", Some(scene.diameter))?,
        None => 2.0 * scene.diameter,
    };
    let cell_size = positive("gas.cell_size", cell_size, "length")?;
    if cell_size < scene.diameter {
        return Err(invalid(
            "gas.cell_size",
            Number(cell_size),
            format!("must be at least one particle diameter ({:e} m)", scene.diameter),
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
