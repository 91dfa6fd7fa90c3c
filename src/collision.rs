//! Binary collisions run with the engine itself, the capture-speed bisection, and the
//! capture speed of the continuous model for comparison (physics.md §8.1).

use crate::scene::{NormalLawSpec, Scene};
use crate::sim::{Limits, SimError, Simulation};
use riser_kernels::pair::pair_state;
use riser_kernels::Particles;

/// A contact still closed this long after onset counts as stuck [s]: ~80 periods of the
/// cohesive well (21-29 µs), far beyond any rebounding contact (< 26 µs, physics.md §3.4).
pub const STUCK_AFTER: f64 = 2e-3;

/// How a binary collision ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Outcome {
    /// The pair separated; `restitution` = separation speed / impact speed.
    Rebound { restitution: f64, contact_duration: f64 },
    /// Still in contact after [`STUCK_AFTER`].
    Stuck,
}

/// The result of one binary collision.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Collision {
    pub outcome: Outcome,
    /// Largest overlap seen [m].
    pub max_overlap: f64,
    pub steps: u64,
}

/// Two particles of `scene`'s material approaching head-on along the unit vector
/// `direction` at relative speed `speed` [m/s]. `phase` in [0, 1) shifts where contact
/// begins within a step, so tests can sample it. The box is 8 d on a side, centred on
/// the pair.
pub fn binary_collision(scene: &Scene, speed: f64, direction: [f64; 3], phase: f64) -> Result<Collision, SimError> {
    binary_collision_with(scene, speed, direction, phase, Limits::default())
}

/// [`binary_collision`] under other health bounds, e.g. loosened to see what a step the
/// checks refuse would do.
pub fn binary_collision_with(
    scene: &Scene,
    speed: f64,
    direction: [f64; 3],
    phase: f64,
    limits: Limits,
) -> Result<Collision, SimError> {
    let d = scene.diameter;
    let mut pair_scene = scene.clone();
    pair_scene.particle_count = 2;
    pair_scene.box_size = [8.0 * d; 3];
    pair_scene.gravity = None;
    pair_scene.gas = None;
    pair_scene.granular_temperature = None;
    let gap = speed * scene.dt * (2.0 + phase);
    let centre = [4.0 * d; 3];
    let half = 0.5 * (d + gap);
    let mut particles = Particles::with_capacity(2);
    for (id, sign) in [(0u64, -1.0), (1, 1.0)] {
        let position = [0, 1, 2].map(|a| centre[a] + sign * half * direction[a]);
        let velocity = [0, 1, 2].map(|a| -sign * 0.5 * speed * direction[a]);
        particles.push(id, position, velocity, 0.5 * d, scene.particle_mass());
    }
    let mut sim = Simulation::from_particles(pair_scene, particles)?;
    sim.limits = limits;
    let mut max_overlap = 0.0f64;
    let mut onset: Option<f64> = None;
    let approach_limit = 10.0 * gap / speed + 10.0 * scene.dt;
    loop {
        sim.step()?;
        let state = pair_state(&sim.particles, &sim.bx, 0, 1);
        max_overlap = max_overlap.max(state.overlap);
        if let Some(e) = sim.events.began.first() {
            onset = Some(e.1.onset_time);
        }
        if let Some(end) = sim.events.ended.first() {
            return Ok(Collision {
                outcome: Outcome::Rebound { restitution: -state.normal_speed / speed, contact_duration: end.duration },
                max_overlap,
                steps: sim.clock.step,
            });
        }
        match onset {
            Some(t) if sim.clock.time - t > STUCK_AFTER => {
                return Ok(Collision { outcome: Outcome::Stuck, max_overlap, steps: sim.clock.step })
            }
            None if sim.clock.time > approach_limit => {
                unreachable!("particles set {gap:e} m apart at {speed} m/s never met")
            }
            _ => {}
        }
    }
}

/// Capture speed measured with the engine: bisection on the impact speed between a
/// sticking and a rebounding head-on collision, to `rel_tol` relative width.
pub fn capture_speed(scene: &Scene, rel_tol: f64) -> Result<f64, SimError> {
    let guess = capture_speed_formula(scene).map_or(0.01, |f| f.speed);
    let sticks = |v: f64| -> Result<bool, SimError> {
        Ok(matches!(binary_collision(scene, v, [1.0, 0.0, 0.0], 0.5)?.outcome, Outcome::Stuck))
    };
    let (mut lo, mut hi) = (0.5 * guess, 2.0 * guess);
    while !sticks(lo)? {
        lo *= 0.5;
    }
    while sticks(hi)? {
        hi *= 2.0;
    }
    while (hi - lo) > rel_tol * hi {
        let mid = 0.5 * (lo + hi);
        if sticks(mid)? {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(0.5 * (lo + hi))
}

/// The capture speed of the continuous Hertz + δ^{1/4} damping + square-force model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FormulaThreshold {
    /// v_a,crit [m/s].
    pub speed: f64,
    /// c(e) in v_a,crit = c F_c^{5/6} (1-ν²)^{1/3} / (d^{5/3} ρ^{1/2} E^{1/3}).
    pub c: f64,
    /// The dimensional scale that multiplies c [m/s].
    pub scale: f64,
}

/// The agglomeration speed the diagnostics use for ψ_a [m/s]: the scene's
/// `diagnostics.v_a_crit` if set, else the formula below; `None` without either.
#[must_use]
pub fn agglomeration_speed(scene: &Scene) -> Option<f64> {
    scene.diagnostics.v_a_crit.or_else(|| capture_speed_formula(scene).map(|f| f.speed))
}

/// v_a,crit = u₀*(α) √(δ_c F_c / m*) with δ_c = (F_c/K_h)^{2/3}, where u₀* is the
/// critical speed of x'' = 1 - x^{3/2} - α x^{1/4} x' (physics.md §8.1), found here by
/// bisection on an RK4 integration. `None` unless the scene is Hertz with cohesion.
#[must_use]
pub fn capture_speed_formula(scene: &Scene) -> Option<FormulaThreshold> {
    let NormalLawSpec::Hertz { youngs_modulus, poisson_ratio, damping } = scene.normal_law else {
        return None;
    };
    let force = scene.cohesion_force.filter(|&f| f > 0.0)?;
    let alpha = damping.alpha(scene.restitution);
    let d = scene.diameter;
    let hertz = riser_kernels::contact::Hertz::same_material(youngs_modulus, poisson_ratio, alpha);
    let k = hertz.stiffness(d / 4.0);
    let m_eff = scene.particle_mass() / 2.0;
    let delta_c = (force / k).powf(2.0 / 3.0);
    let u0 = dimensionless_capture_speed(alpha);
    let speed = u0 * (delta_c * force / m_eff).sqrt();
    let scale = force.powf(5.0 / 6.0) * (1.0 - poisson_ratio * poisson_ratio).cbrt()
        / (d.powf(5.0 / 3.0) * scene.density.sqrt() * youngs_modulus.cbrt());
    Some(FormulaThreshold { speed, c: speed / scale, scale })
}

/// Critical u₀ of x'' = 1 - x^{3/2} - α x^{1/4} x', x(0) = 0, x'(0) = u₀.
fn dimensionless_capture_speed(alpha: f64) -> f64 {
    // Sticks when the energy E = x'²/2 + (2/5) x^{5/2} - x goes negative in contact
    // (exact for the ODE: dE/dτ = -α x^{1/4} x'² <= 0 and E >= 0 at x = 0).
    let sticks = |u0: f64| -> bool {
        let accel = |x: f64, v: f64| {
            let x = x.max(0.0);
            1.0 - x * x.sqrt() - alpha * x.sqrt().sqrt() * v
        };
        let h = 1e-3;
        let (mut x, mut v) = (0.0f64, u0);
        for _ in 0..10_000_000 {
            let (k1x, k1v) = (v, accel(x, v));
            let (k2x, k2v) = (v + 0.5 * h * k1v, accel(x + 0.5 * h * k1x, v + 0.5 * h * k1v));
            let (k3x, k3v) = (v + 0.5 * h * k2v, accel(x + 0.5 * h * k2x, v + 0.5 * h * k2v));
            let (k4x, k4v) = (v + h * k3v, accel(x + h * k3x, v + h * k3v));
            x += h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
            v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
            if x <= 0.0 {
                return false;
            }
            if 0.5 * v * v + 0.4 * x * x * x.sqrt() - x < 0.0 {
                return true;
            }
        }
        true
    };
    let (mut lo, mut hi) = (0.0, 1.0);
    while sticks(hi) {
        hi *= 2.0;
    }
    for _ in 0..50 {
        let mid = 0.5 * (lo + hi);
        if sticks(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}
