//! `riser check`: the derived numbers of a scene, before anything runs.

use crate::analysis::formulas::capture_speed_formula;
use crate::scene::{CohesionSpec, FluidLimits, NormalLawSpec, Scene, TimeStepRule, FLUID_CFL, MIN_STEPS_PER_COLLISION};
use riser_kernels::contact::Hertz;
use riser_kernels::coupling::MIN_GAS_FRACTION;

/// The peak memory of a run (its VmHWM, which falls while the final checkpoint is
/// written: the state, its serialised copy and the write buffer) as
/// base + per particle + per gas cell + per heterogeneity bin. Measured with VmHWM on
/// 2 cores (cooling_w30, bench_w60, default, paper_w80): about 5.4 MB + 457 B per
/// particle + 400 B per gas cell; the constants below are those with a 1.5x margin.
pub const BASE_BYTES: f64 = 16e6;
pub const BYTES_PER_PARTICLE: f64 = 700.0;
pub const BYTES_PER_GAS_CELL: f64 = 600.0;
pub const BYTES_PER_BIN: f64 = 8.0;

/// The estimated peak memory of a run of `scene` [bytes].
#[must_use]
pub fn memory_estimate(scene: &Scene) -> f64 {
    let cells = scene.gas.map_or(0.0, |g| g.cells(scene.box_size).iter().map(|&n| n as f64).product());
    let bins: f64 = scene.box_size.iter().map(|l| (l / scene.diagnostics.bin).round()).product();
    BASE_BYTES + scene.particle_count as f64 * BYTES_PER_PARTICLE + cells * BYTES_PER_GAS_CELL + bins * BYTES_PER_BIN
}

/// A `kB` entry of a /proc status file [bytes].
fn proc_kilobytes(path: &str, key: &str) -> Option<f64> {
    let text = std::fs::read_to_string(path).ok()?;
    let line = text.lines().find(|l| l.starts_with(key))?;
    let kb: f64 = line[key.len()..].trim().trim_end_matches("kB").trim().parse().ok()?;
    Some(kb * 1024.0)
}

/// This machine's memory (MemTotal of /proc/meminfo) [bytes]; `None` where unknown.
#[must_use]
pub fn machine_memory() -> Option<f64> {
    proc_kilobytes("/proc/meminfo", "MemTotal:")
}

/// This process's peak resident memory so far (VmHWM of /proc/self/status) [bytes].
#[must_use]
pub fn peak_memory() -> Option<f64> {
    proc_kilobytes("/proc/self/status", "VmHWM:")
}

/// Refuses a scene whose estimated peak memory exceeds this machine's, with both numbers
/// and how to lower the estimate.
pub fn refuse_beyond_memory(scene: &Scene) -> Result<(), String> {
    let need = memory_estimate(scene);
    match machine_memory() {
        Some(have) if need > have => Err(format!(
            "memory: a run of this scene needs about {:.3e} bytes at its peak ({} particles x {BYTES_PER_PARTICLE} B, \
             gas cells x {BYTES_PER_GAS_CELL} B, heterogeneity bins x {BYTES_PER_BIN} B, + {BASE_BYTES:e} B), more \
             than this machine's {:.3e} bytes (MemTotal in /proc/meminfo): use a smaller `box.size`, a lower \
             `particles.solid_fraction` or `particles.count`, a larger `gas.cell_size` or `diagnostics.bin`",
            need, scene.particle_count, have
        )),
        _ => Ok(()),
    }
}

/// The contact law's derived numbers.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ContactNumbers {
    /// `hertz` or `linear`.
    pub law: &'static str,
    pub restitution: f64,
    /// Hertz: the damping model, K_h [N/m^1.5], α and η_0 [N s/m^1.25].
    pub damping: Option<String>,
    pub hertz_stiffness: Option<f64>,
    pub alpha: Option<f64>,
    pub eta_0: Option<f64>,
    /// Linear: the spring stiffness [N/m].
    pub linear_stiffness: Option<f64>,
    /// (impact speed [m/s], collision time [s]) at 0.5, 5 and 50 cm/s.
    pub collision_times: [(f64, f64); 3],
}

/// The cohesion's derived numbers.
#[derive(Clone, Debug, serde::Serialize)]
pub struct CohesionNumbers {
    /// "square_force" or "van_der_waals".
    pub model: &'static str,
    /// The pull in contact of two grains of the reference size [N] (the square force's F_c).
    pub force: f64,
    /// The gap across which it attracts [m] (0: in contact only).
    pub range: f64,
    pub bond_number: f64,
    /// The closed-form capture speed v_a,crit [m/s] and its c(e), for the Hertz law.
    pub capture_speed_formula: Option<f64>,
    pub c: Option<f64>,
    /// JKR (`force` is then the pull-off force F_po = 3π γ R*): its numbers.
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub jkr: Option<JkrNumbers>,
}

/// JKR's derived numbers, for two grains of the reference size.
#[derive(Clone, Debug, serde::Serialize)]
pub struct JkrNumbers {
    /// γ [J/m²].
    pub surface_energy: f64,
    /// "neck_end" or "pull_off".
    pub separation: &'static str,
    /// How far into negative overlap a formed neck holds [m] (-δ at let-go).
    pub neck_length: f64,
    /// The force as the neck lets go [N] (-5/9 or -1 times F_po).
    pub let_go_force: f64,
    /// Energy an undamped collision loses to the neck [J].
    pub hysteresis_energy: f64,
    /// The undamped capture speed √(2 ΔE/m*) [m/s]: slower impacts stick (the dashpot
    /// raises it).
    pub elastic_capture_speed: f64,
}

/// The tangential law's numbers.
#[derive(Clone, Debug, serde::Serialize)]
pub struct FrictionNumbers {
    /// "mindlin" or "linear_history".
    pub model: &'static str,
    pub coefficient: f64,
    /// The tangential spring's stiffness [N/m] (Mindlin: at an overlap of 1% of the
    /// reference diameter between two grains of the reference size).
    pub stiffness: f64,
    /// The rolling resistance, if any, described.
    pub rolling: Option<String>,
}

/// The gas phase's derived numbers; limits that do not bind are `None`.
#[derive(Clone, Debug, serde::Serialize)]
pub struct GasNumbers {
    pub density: f64,
    pub viscosity: f64,
    pub superficial_velocity: Option<f64>,
    pub drag: String,
    pub coupling: String,
    pub cells: [usize; 3],
    pub cell_size: f64,
    pub cell_size_d: f64,
    pub cell_per_particle_volume: f64,
    pub dt: f64,
    pub dem_steps_per_fluid_step: f64,
    pub cfl_limit: Option<f64>,
    pub viscous_limit: Option<f64>,
    pub displacement_limit: Option<f64>,
    /// Interstitial |u| + Stokes slip, and the Stokes slip [m/s].
    pub limit_speed: f64,
    pub stokes_slip: f64,
    pub pressure_max_iterations: usize,
    /// Stokes τ_p [s] and the coupling interval dt_f / τ_p.
    pub stokes_time: f64,
    pub coupling_ratio: f64,
}

/// `[walls.grains]`, as `riser check` prints it.
#[derive(Clone, Debug, serde::Serialize)]
pub struct WallGrainNumbers {
    pub lattice: &'static str,
    pub diameter: f64,
    /// Centre spacing along the plane's two axes [m] (a hexagonal lattice's second is
    /// its row pitch).
    pub spacing: [f64; 2],
    pub per_plane: usize,
}

/// A scene's derived numbers in SI units, as `riser check` prints them (and `--json`).
#[derive(Clone, Debug, serde::Serialize)]
pub struct Derived {
    pub scene: String,
    pub particles: usize,
    pub solid_fraction: f64,
    pub box_size: [f64; 3],
    pub box_size_d: [f64; 3],
    pub particle_mass: f64,
    /// With a size distribution: its range and means.
    pub sizes: Option<SizeNumbers>,
    pub contact: ContactNumbers,
    pub cohesion: Option<CohesionNumbers>,
    pub friction: Option<FrictionNumbers>,
    /// The walled axes ("x", "y", "z"); empty when the box is periodic in all three.
    pub walls: Vec<&'static str>,
    /// The fixed grains lining the walled planes, if any.
    pub wall_grains: Option<WallGrainNumbers>,
    pub gravity: Option<[f64; 3]>,
    pub gas: Option<GasNumbers>,
    pub dt: f64,
    /// How the time step was set: `given`, or the collision-time fraction.
    pub dt_rule: String,
    pub steps_per_collision_at_1_m_s: f64,
    pub steps_per_collision_at_5_cm_s: f64,
    pub min_steps_per_collision: f64,
    pub duration: f64,
    pub steps: f64,
    pub skin: f64,
    pub cutoff: f64,
    /// With multi-rate DEM: the estimated sub-stepped fraction and the fastest grain
    /// [m/s] it assumes.
    pub multirate: Option<(f64, f64)>,
    /// Estimated peak memory and this machine's [bytes].
    pub memory_estimate: f64,
    pub machine_memory: Option<f64>,
}

/// A size distribution's numbers [m].
#[derive(Clone, Debug, serde::Serialize)]
pub struct SizeNumbers {
    pub smallest: f64,
    pub largest: f64,
    /// Number mean d₁₀ and Sauter mean d₃₂ = Σd³/Σd².
    pub mean: f64,
    pub sauter_mean: f64,
    /// The distribution as the scene gave it.
    pub given: String,
}

/// The derived numbers of `scene`.
#[must_use]
pub fn derived(scene: &Scene) -> Derived {
    let m = scene.particle_mass();
    let (r_eff, m_eff) = (scene.diameter / 4.0, m / 2.0);
    let collision_times = [0.005, 0.05, 0.5].map(|v| (v, scene.collision_time(v)));
    let contact = match scene.normal_law {
        NormalLawSpec::Hertz { youngs_modulus, poisson_ratio, damping } => {
            let alpha = damping.alpha(scene.restitution);
            let k = Hertz::same_material(youngs_modulus, poisson_ratio, alpha).stiffness(r_eff);
            ContactNumbers {
                law: "hertz",
                restitution: scene.restitution,
                damping: Some(format!("{damping:?}")),
                hertz_stiffness: Some(k),
                alpha: Some(alpha),
                eta_0: Some(alpha * (m_eff * k).sqrt()),
                linear_stiffness: None,
                collision_times,
            }
        }
        NormalLawSpec::Linear { stiffness } => ContactNumbers {
            law: "linear",
            restitution: scene.restitution,
            damping: None,
            hertz_stiffness: None,
            alpha: None,
            eta_0: None,
            linear_stiffness: Some(stiffness),
            collision_times,
        },
    };
    let cohesion = match (scene.cohesion, scene.bond_number()) {
        (Some(spec), Some(bond_number)) => {
            let formula = capture_speed_formula(scene);
            Some(CohesionNumbers {
                model: match spec {
                    CohesionSpec::SquareForce { .. } => "square_force",
                    CohesionSpec::VanDerWaals(_) => "van_der_waals",
                    CohesionSpec::Jkr { .. } => "jkr",
                },
                force: spec.peak_force(scene.diameter / 4.0),
                range: spec.range(),
                bond_number,
                capture_speed_formula: formula.map(|f| f.speed),
                c: formula.map(|f| f.c),
                jkr: jkr_numbers(scene),
            })
        }
        _ => None,
    };
    let gas = scene.gas.as_ref().map(|gas| {
        let limits = FluidLimits::new(scene, gas);
        let stokes_time = scene.density * scene.diameter.powi(2) / (18.0 * gas.viscosity);
        let finite = |t: f64| t.is_finite().then_some(t);
        GasNumbers {
            density: gas.density,
            viscosity: gas.viscosity,
            superficial_velocity: gas.superficial_velocity,
            drag: format!("{:?}", gas.drag),
            coupling: format!("{:?}", gas.coupling),
            cells: gas.cells(scene.box_size),
            cell_size: gas.cell_size,
            cell_size_d: gas.cell_size / scene.diameter,
            cell_per_particle_volume: gas.cell_size.powi(3) / (std::f64::consts::PI / 6.0 * scene.diameter.powi(3)),
            dt: gas.dt,
            dem_steps_per_fluid_step: gas.dt / scene.dt,
            cfl_limit: finite(limits.advection),
            viscous_limit: finite(limits.viscous),
            displacement_limit: finite(limits.displacement),
            limit_speed: limits.speed,
            stokes_slip: limits.slip,
            pressure_max_iterations: scene.pressure_max_iterations,
            stokes_time,
            coupling_ratio: gas.dt / stokes_time,
        }
    });
    let dt_rule = match scene.dt_rule {
        TimeStepRule::Absolute => "given".to_string(),
        TimeStepRule::CollisionFraction { fraction, reference_speed } => {
            format!("{fraction} x collision time at {reference_speed} m/s")
        }
    };
    // The fastest grain: 4.5 standard deviations of the initial temperature, or, for
    // grains starting at rest in gas, 0.5 m/s (developed riser flow here reaches about
    // that: <v_y> 0.15 m/s plus fluctuations of 0.05 m/s, measured at W = 30 d).
    let multirate = scene.multirate.then(|| {
        let fastest = match (scene.granular_temperature, scene.gas) {
            (Some(t), _) => 4.5 * t.sqrt(),
            (None, Some(_)) => 0.5,
            (None, None) => 0.0,
        };
        (crate::sim::multirate::estimated_active_fraction(scene, fastest), fastest)
    });
    Derived {
        scene: scene.name.clone(),
        particles: scene.particle_count,
        solid_fraction: scene.solid_fraction(),
        box_size: scene.box_size,
        box_size_d: scene.box_size.map(|l| l / scene.diameter),
        particle_mass: m,
        sizes: scene.sizes.as_ref().map(|s| {
            let sum = |power: i32| s.diameters.iter().map(|d| d.powi(power)).sum::<f64>();
            SizeNumbers {
                smallest: s.smallest,
                largest: s.largest,
                mean: sum(1) / s.diameters.len() as f64,
                sauter_mean: sum(3) / sum(2),
                given: s.given.clone(),
            }
        }),
        contact,
        cohesion,
        friction: friction_numbers(scene),
        walls: (0..3).filter(|&a| scene.walled[a]).map(|a| ["x", "y", "z"][a]).collect(),
        wall_grains: scene.lining.map(|l| WallGrainNumbers {
            lattice: if l.hexagonal { "hexagonal" } else { "square" },
            diameter: 2.0 * l.radius,
            spacing: l.spacing,
            per_plane: l.count(),
        }),
        gravity: scene.gravity,
        gas,
        dt: scene.dt,
        dt_rule,
        steps_per_collision_at_1_m_s: scene.steps_per_fast_collision(),
        steps_per_collision_at_5_cm_s: scene.collision_time(0.05) / scene.dt,
        min_steps_per_collision: MIN_STEPS_PER_COLLISION,
        duration: scene.duration,
        steps: (scene.duration / scene.dt).round(),
        skin: scene.skin,
        cutoff: scene.neighbour_cutoff(),
        multirate,
        memory_estimate: memory_estimate(scene),
        machine_memory: machine_memory(),
    }
}

/// A human-readable report of a scene's derived numbers.
#[must_use]
pub fn report(scene: &Scene) -> String {
    derived(scene).to_string()
}

impl std::fmt::Display for Derived {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let d = self.box_size[0] / self.box_size_d[0];
        let [lx, ly, lz] = self.box_size;
        let [wx, wy, wz] = self.box_size_d;
        writeln!(f, "scene                 {}", self.scene)?;
        writeln!(f, "particles             {} (solid fraction {:.5})", self.particles, self.solid_fraction)?;
        writeln!(f, "box                   {lx:.4e} x {ly:.4e} x {lz:.4e} m ({wx:.1} x {wy:.1} x {wz:.1} d)")?;
        if let Some(s) = &self.sizes {
            writeln!(
                f,
                "sizes                 {:.4e} to {:.4e} m ({:.3} to {:.3} d), mean {:.4e} m, Sauter mean {:.4e} m",
                s.smallest,
                s.largest,
                s.smallest / d,
                s.largest / d,
                s.mean,
                s.sauter_mean
            )?;
            writeln!(f, "  given as            {}", s.given)?;
            writeln!(f, "particle mass         {:.5e} kg (of the reference diameter d)", self.particle_mass)?;
        } else {
            writeln!(f, "particle mass         {:.5e} kg", self.particle_mass)?;
        }
        let c = &self.contact;
        match (c.hertz_stiffness, c.alpha, c.eta_0, c.linear_stiffness) {
            (Some(k), Some(alpha), Some(eta), _) => {
                let damping = c.damping.as_deref().unwrap_or("");
                writeln!(f, "contact               Hertz, damping {damping}, e = {}", c.restitution)?;
                writeln!(f, "K_h                   {k:.5e} N/m^1.5")?;
                writeln!(f, "eta_0                 {eta:.5e} N s/m^1.25 (alpha = {alpha:.6})")?;
            }
            (_, _, _, Some(k)) => {
                writeln!(f, "contact               linear spring-dashpot, k = {k:.5e} N/m, e = {}", c.restitution)?;
            }
            _ => {}
        }
        for (v, t) in c.collision_times {
            writeln!(f, "collision time {:>4} cm/s  {t:.4e} s", v * 100.0)?;
        }
        match &self.cohesion {
            Some(co) => {
                if co.model == "square_force" {
                    writeln!(
                        f,
                        "cohesion              square-force, F_c = {:.4e} N, Bond number {:.2}",
                        co.force, co.bond_number
                    )?;
                } else if let Some(j) = &co.jkr {
                    writeln!(
                        f,
                        "cohesion              JKR, gamma = {:.4e} J/m^2, F_po = {:.4e} N, Bond number {:.2}",
                        j.surface_energy, co.force, co.bond_number
                    )?;
                    writeln!(
                        f,
                        "JKR neck              lets go at {} ({:.4e} N) {:.4e} m beyond touching, loses {:.4e} J \
                         (undamped capture speed {:.5} cm/s)",
                        j.separation,
                        j.let_go_force,
                        j.neck_length,
                        j.hysteresis_energy,
                        100.0 * j.elastic_capture_speed
                    )?;
                } else {
                    writeln!(
                        f,
                        "cohesion              van der Waals, {:.4e} N in contact, Bond number {:.2}, across gaps up to {:.4e} m",
                        co.force, co.bond_number, co.range
                    )?;
                }
                if let (Some(speed), Some(c)) = (co.capture_speed_formula, co.c) {
                    writeln!(f, "v_a,crit (formula)    {:.5} cm/s (c = {c:.4})", 100.0 * speed)?;
                }
            }
            None => writeln!(f, "cohesion              none")?,
        }
        match &self.friction {
            Some(fr) => writeln!(
                f,
                "friction              {}, mu = {}, tangential stiffness {:.4e} N/m{}{}",
                fr.model,
                fr.coefficient,
                fr.stiffness,
                if fr.model == "mindlin" { " at 1% overlap" } else { "" },
                fr.rolling.as_ref().map_or(String::new(), |r| format!("; rolling resistance: {r}"))
            )?,
            None => writeln!(f, "friction              none (no spin)")?,
        }
        if self.walls.is_empty() {
            writeln!(f, "walls                 none (periodic in x, y, z)")?;
        } else {
            let planes: Vec<String> = self.walls.iter().map(|a| format!("{a} = 0 and {a} = L")).collect();
            writeln!(
                f,
                "walls                 rigid planes at {} (infinite mass, the contact law's material)",
                planes.join(", ")
            )?;
            if let Some(g) = &self.wall_grains {
                writeln!(
                    f,
                    "wall grains           {} lattice of {} fixed grains per plane, diameter {:.4e} m, spacing \
                     {:.4e} x {:.4e} m",
                    g.lattice, g.per_plane, g.diameter, g.spacing[0], g.spacing[1]
                )?;
            }
        }
        writeln!(f, "gravity               {}", self.gravity.map_or("none".into(), |g| format!("{g:?} m/s^2")))?;
        if let Some(g) = &self.gas {
            let [nx, ny, nz] = g.cells;
            let seconds = |t: Option<f64>| t.map_or("none".to_string(), |t| format!("{t:.4e} s"));
            writeln!(
                f,
                "gas                   rho_g = {} kg/m^3, mu_g = {:e} Pa s, U = {:?} m/s, drag {}, {}",
                g.density, g.viscosity, g.superficial_velocity, g.drag, g.coupling
            )?;
            writeln!(
                f,
                "gas grid              {nx} x {ny} x {nz} cells of {:.4e} m ({:.2} d); cell / particle volume {:.2}",
                g.cell_size, g.cell_size_d, g.cell_per_particle_volume
            )?;
            writeln!(f, "fluid dt              {:.4e} s = {:.1} DEM steps", g.dt, g.dem_steps_per_fluid_step)?;
            writeln!(
                f,
                "  CFL limit ({FLUID_CFL})     {} at the interstitial |u| + Stokes slip = {:.3} m/s",
                seconds(g.cfl_limit),
                g.limit_speed
            )?;
            writeln!(
                f,
                "  viscous limit       {} (eps_g rho_g dx^2 / (6 mu_g) at eps_g = {MIN_GAS_FRACTION})",
                seconds(g.viscous_limit)
            )?;
            writeln!(
                f,
                "  displacement limit  {} (particles move < 0.2 dx at the Stokes slip {:.3} m/s)",
                seconds(g.displacement_limit),
                g.stokes_slip
            )?;
            writeln!(
                f,
                "  (scene loading refuses a gas.dt above the smallest; pressure solves stop the run after {} iterations)",
                g.pressure_max_iterations
            )?;
            writeln!(
                f,
                "coupling interval     dt_f / tau_p = {:.3e} (Stokes tau_p = {:.4} s)",
                g.coupling_ratio, g.stokes_time
            )?;
        }
        writeln!(f, "dt                    {:.4e} s ({})", self.dt, self.dt_rule)?;
        writeln!(
            f,
            "steps per collision   {:.1} at 1 m/s, {:.1} at 5 cm/s (minimum allowed at 1 m/s: {})",
            self.steps_per_collision_at_1_m_s, self.steps_per_collision_at_5_cm_s, self.min_steps_per_collision
        )?;
        writeln!(f, "duration              {} s = {} steps", self.duration, self.steps)?;
        writeln!(
            f,
            "skin                  {:.4e} m ({:.2} d), cutoff {:.4e} m",
            self.skin,
            self.skin / d,
            self.cutoff
        )?;
        match self.multirate {
            Some((fraction, fastest)) => writeln!(
                f,
                "multirate             on: about {:.1}% of grains sub-stepped per interval with the fastest at {fastest} \
                 m/s (plus those in agglomerates)",
                100.0 * fraction
            )?,
            None => writeln!(f, "multirate             off: every grain sub-stepped")?,
        }
        write!(f, "memory estimate       {:.1} MB at the peak", self.memory_estimate / 1e6)?;
        if let Some(have) = self.machine_memory {
            write!(f, " (this machine has {:.1} MB)", have / 1e6)?;
        }
        Ok(())
    }
}

/// JKR's numbers for two grains of the reference size, when that is the cohesion.
fn jkr_numbers(scene: &Scene) -> Option<JkrNumbers> {
    use riser_kernels::contact::{NormalLaw, Separation};
    let law = crate::analysis::formulas::undamped_jkr(scene)?;
    let (r_eff, m_eff) = (scene.diameter / 4.0, scene.particle_mass() / 2.0);
    Some(JkrNumbers {
        surface_energy: 0.5 * law.work,
        separation: match law.separation {
            Separation::NeckEnd => "neck_end",
            Separation::PullOff => "pull_off",
        },
        neck_length: -law.neck_edge(r_eff),
        let_go_force: law.let_go_jump(0.0, r_eff, m_eff),
        hysteresis_energy: law.hysteresis_energy(r_eff),
        elastic_capture_speed: crate::analysis::formulas::jkr_elastic_capture_speed(scene)?,
    })
}

/// The scene's tangential law, if any, with its spring at a typical overlap.
fn friction_numbers(scene: &Scene) -> Option<FrictionNumbers> {
    use riser_kernels::contact::{Coulomb, Friction, Rolling, RollingConstant, RollingSds, ShearStiffness};
    let radius_eff = 0.25 * scene.diameter;
    let overlap = 0.01 * scene.diameter;
    fn numbers<S: ShearStiffness, R: Rolling>(
        model: &'static str,
        law: Coulomb<S, R>,
        rolling: Option<String>,
        overlap: f64,
        radius_eff: f64,
    ) -> FrictionNumbers {
        FrictionNumbers {
            model,
            coefficient: law.coefficient,
            stiffness: law.spring.stiffness((radius_eff * overlap).sqrt()),
            rolling,
        }
    }
    let sds = |r: RollingSds| {
        Some(format!(
            "spring-dashpot-slider, k_r = {:e} N/m, gamma_r = {:e} N s/m, mu_r = {}",
            r.stiffness, r.damping, r.coefficient
        ))
    };
    let constant = |r: RollingConstant| Some(format!("constant torque, mu_r = {}", r.coefficient));
    Some(match scene.friction {
        Friction::None => return None,
        Friction::Mindlin(law) => numbers("mindlin", law, None, overlap, radius_eff),
        Friction::LinearHistory(law) => numbers("linear_history", law, None, overlap, radius_eff),
        Friction::MindlinRolling(law) => numbers("mindlin", law, sds(law.rolling), overlap, radius_eff),
        Friction::LinearHistoryRolling(law) => numbers("linear_history", law, sds(law.rolling), overlap, radius_eff),
        Friction::MindlinRollingConstant(law) => numbers("mindlin", law, constant(law.rolling), overlap, radius_eff),
        Friction::LinearHistoryRollingConstant(law) => {
            numbers("linear_history", law, constant(law.rolling), overlap, radius_eff)
        }
    })
}
