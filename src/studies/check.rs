//! `riser check`: the derived numbers of a scene, before anything runs.

use crate::analysis::formulas::capture_speed_formula;
use crate::scene::{FluidLimits, NormalLawSpec, Scene, TimeStepRule, FLUID_CFL, MIN_STEPS_PER_COLLISION};
use riser_kernels::contact::Hertz;
use riser_kernels::coupling::MIN_GAS_FRACTION;
use std::fmt::Write;

/// Bytes of state per particle, estimated as `riser bench` measures it.
pub const BYTES_PER_PARTICLE_ESTIMATE: f64 = 170.0;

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
    match scene.cohesion_force {
        Some(f) => {
            let _ =
                writeln!(s, "cohesion              square-force, F_c = {f:.4e} N, Bond number {:.2}", f / (m * 9.8));
            if let Some(t) = capture_speed_formula(scene) {
                let _ = writeln!(s, "v_a,crit (formula)    {:.5} cm/s (c = {:.4})", 100.0 * t.speed, t.c);
            }
        }
        None => {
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
    let _ =
        write!(s, "memory estimate       {:.1} MB", scene.particle_count as f64 * BYTES_PER_PARTICLE_ESTIMATE / 1e6);
    s
}
