//! `riser check`: the derived numbers of a scene, before anything runs.

use crate::analysis::formulas::capture_speed_formula;
use crate::scene::{FluidLimits, NormalLawSpec, Scene, TimeStepRule, FLUID_CFL, MIN_STEPS_PER_COLLISION};
use riser_kernels::contact::Hertz;
use riser_kernels::coupling::MIN_GAS_FRACTION;
use std::fmt::Write;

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

/// A human-readable report of a scene's derived numbers.
#[must_use]
pub fn report(scene: &Scene) -> String {
    let mut s = String::new();
    let m = scene.particle_mass();
    let (r_eff, m_eff) = (scene.diameter / 4.0, m / 2.0);
    let _ = writeln!(s, "scene                 {}", scene.name);
    let _ =
        writeln!(s, "particles             {} (solid fraction {:.5})", scene.particle_count, scene.solid_fraction());
    let _ = writeln!(
        s,
        "box                   {:.4e} x {:.4e} x {:.4e} m ({:.1} x {:.1} x {:.1} d)",
        scene.box_size[0],
        scene.box_size[1],
        scene.box_size[2],
        scene.box_size[0] / scene.diameter,
        scene.box_size[1] / scene.diameter,
        scene.box_size[2] / scene.diameter
    );
    let _ = writeln!(s, "particle mass         {m:.5e} kg");
    match scene.normal_law {
        NormalLawSpec::Hertz { youngs_modulus, poisson_ratio, damping } => {
            let alpha = damping.alpha(scene.restitution);
            let h = Hertz::same_material(youngs_modulus, poisson_ratio, alpha);
            let k = h.stiffness(r_eff);
            let _ = writeln!(s, "contact               Hertz, damping {damping:?}, e = {}", scene.restitution);
            let _ = writeln!(s, "K_h                   {k:.5e} N/m^1.5");
            let _ =
                writeln!(s, "eta_0                 {:.5e} N s/m^1.25 (alpha = {alpha:.6})", alpha * (m_eff * k).sqrt());
        }
        NormalLawSpec::Linear { stiffness } => {
            let _ = writeln!(
                s,
                "contact               linear spring-dashpot, k = {stiffness:.5e} N/m, e = {}",
                scene.restitution
            );
        }
    }
    for v in [0.005, 0.05, 0.5] {
        let _ = writeln!(s, "collision time {:>4} cm/s  {:.4e} s", v * 100.0, scene.collision_time(v));
    }
    match (scene.cohesion_force, scene.bond_number()) {
        (Some(f), Some(bo)) => {
            let _ = writeln!(s, "cohesion              square-force, F_c = {f:.4e} N, Bond number {bo:.2}");
            if let Some(t) = capture_speed_formula(scene) {
                let _ = writeln!(s, "v_a,crit (formula)    {:.5} cm/s (c = {:.4})", 100.0 * t.speed, t.c);
            }
        }
        _ => {
            let _ = writeln!(s, "cohesion              none");
        }
    }
    let _ = writeln!(s, "gravity               {}", scene.gravity.map_or("none".into(), |g| format!("{g:?} m/s^2")));
    if let Some(gas) = &scene.gas {
        let [nx, ny, nz] = gas.cells(scene.box_size);
        let h = gas.cell_size;
        let limits = FluidLimits::new(scene, gas);
        let tau = scene.density * scene.diameter.powi(2) / (18.0 * gas.viscosity);
        let seconds = |t: f64| if t.is_finite() { format!("{t:.4e} s") } else { "none".to_string() };
        let _ = writeln!(
            s,
            "gas                   rho_g = {} kg/m^3, mu_g = {:e} Pa s, U = {:?} m/s, drag {:?}, {:?}",
            gas.density, gas.viscosity, gas.superficial_velocity, gas.drag, gas.coupling
        );
        let _ = writeln!(
            s,
            "gas grid              {nx} x {ny} x {nz} cells of {h:.4e} m ({:.2} d); cell / particle volume {:.2}",
            h / scene.diameter,
            h.powi(3) / (std::f64::consts::PI / 6.0 * scene.diameter.powi(3))
        );
        let _ = writeln!(s, "fluid dt              {:.4e} s = {:.1} DEM steps", gas.dt, gas.dt / scene.dt);
        let _ = writeln!(
            s,
            "  CFL limit ({FLUID_CFL})     {} at the interstitial |u| + Stokes slip = {:.3} m/s",
            seconds(limits.advection),
            limits.speed
        );
        let _ = writeln!(
            s,
            "  viscous limit       {} (eps_g rho_g dx^2 / (6 mu_g) at eps_g = {MIN_GAS_FRACTION})",
            seconds(limits.viscous)
        );
        let _ = writeln!(
            s,
            "  displacement limit  {} (particles move < 0.2 dx at the Stokes slip {:.3} m/s)",
            seconds(limits.displacement),
            limits.slip
        );
        let _ = writeln!(
            s,
            "  (scene loading refuses a gas.dt above the smallest; pressure solves stop the run after {} iterations)",
            scene.pressure_max_iterations
        );
        let _ = writeln!(s, "coupling interval     dt_f / tau_p = {:.3e} (Stokes tau_p = {:.4} s)", gas.dt / tau, tau);
    }
    let rule = match scene.dt_rule {
        TimeStepRule::Absolute => "given".to_string(),
        TimeStepRule::CollisionFraction { fraction, reference_speed } => {
            format!("{fraction} x collision time at {reference_speed} m/s")
        }
    };
    let _ = writeln!(s, "dt                    {:.4e} s ({rule})", scene.dt);
    let _ = writeln!(
        s,
        "steps per collision   {:.1} at 1 m/s, {:.1} at 5 cm/s (minimum allowed at 1 m/s: {MIN_STEPS_PER_COLLISION})",
        scene.steps_per_fast_collision(),
        scene.collision_time(0.05) / scene.dt
    );
    let _ = writeln!(s, "duration              {} s = {} steps", scene.duration, (scene.duration / scene.dt).round());
    let _ = writeln!(
        s,
        "skin                  {:.4e} m ({:.2} d), cutoff {:.4e} m",
        scene.skin,
        scene.skin / scene.diameter,
        scene.neighbour_cutoff()
    );
    if scene.multirate {
        // The fastest grain: 4.5 standard deviations of the initial temperature, or, for
        // grains starting at rest in gas, 0.5 m/s (developed riser flow here reaches
        // about that: <v_y> 0.15 m/s plus fluctuations of 0.05 m/s, measured at W = 30 d).
        let fastest = match (scene.granular_temperature, scene.gas) {
            (Some(t), _) => 4.5 * t.sqrt(),
            (None, Some(_)) => 0.5,
            (None, None) => 0.0,
        };
        let _ = writeln!(
            s,
            "multirate             on: about {:.1}% of grains sub-stepped per interval with the fastest at {fastest} m/s \
             (plus those in agglomerates)",
            100.0 * crate::sim::multirate::estimated_active_fraction(scene, fastest)
        );
    } else {
        let _ = writeln!(s, "multirate             off: every grain sub-stepped");
    }
    let _ = write!(s, "memory estimate       {:.1} MB at the peak", memory_estimate(scene) / 1e6);
    if let Some(have) = machine_memory() {
        let _ = write!(s, " (this machine has {:.1} MB)", have / 1e6);
    }
    s
}
