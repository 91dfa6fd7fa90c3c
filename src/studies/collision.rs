//! Binary collisions run with the engine itself and the capture-speed bisection
//! (physics.md §8.1); the continuous model's capture speed is in `analysis::formulas`.

use crate::analysis::formulas::{capture_speed_formula, jkr_elastic_capture_speed};
use crate::scene::Scene;
use crate::sim::{Limits, SimError, Simulation};
use glam::DVec3;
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

/// The box a binary collision runs in, in particle diameters per edge.
pub const PAIR_BOX_DIAMETERS: f64 = 8.0;

/// The fastest impact a binary collision can start at `phase`: the pair starts
/// speed·dt·(2 + phase) beyond the cohesion's range apart, and its centres must stay
/// nearer than half the box (4 d) or the periodic images meet first, so the gap is at
/// most 3 d [m/s].
#[must_use]
pub fn fastest_impact(scene: &Scene, phase: f64) -> f64 {
    ((0.5 * PAIR_BOX_DIAMETERS - 1.0) * scene.diameter - attraction_range(scene)) / (scene.dt * (2.0 + phase))
}

/// The gap across which the scene's cohesion attracts [m] (0 for the square force).
fn attraction_range(scene: &Scene) -> f64 {
    scene.cohesion.map_or(0.0, |c| c.range())
}

/// Two particles of `scene`'s material approaching head-on along the unit vector
/// `direction` at relative speed `speed` [m/s]. `phase` in [0, 1) shifts where contact
/// begins within a step, so tests can sample it. The box is 8 d on a side, centred on
/// the pair. With an attraction across a gap (van der Waals) `speed` is the approach
/// speed where the attraction begins, and a pair rebounds only once it leaves the
/// attraction's range separating; one that falls back into contact first is still
/// counted from its first onset.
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
    if !(speed > 0.0 && speed < fastest_impact(scene, phase)) {
        return Err(SimError::BadState(format!(
            "impact speed {speed} m/s: a binary collision needs a speed in (0, {:e}) m/s at time.dt = {:e} s \
             (the pair starts speed x dt x {} apart, which must stay below 3 d in its {PAIR_BOX_DIAMETERS} d box)",
            fastest_impact(scene, phase),
            scene.dt,
            2.0 + phase
        )));
    }
    let mut pair_scene = scene.clone();
    pair_scene.particle_count = 2;
    pair_scene.box_size = [PAIR_BOX_DIAMETERS * d; 3];
    pair_scene.gravity = None;
    pair_scene.gas = None;
    pair_scene.granular_temperature = None;
    let range = attraction_range(scene);
    let gap = range + speed * scene.dt * (2.0 + phase);
    let (centre, direction) = (DVec3::splat(4.0 * d), DVec3::from(direction));
    let half = 0.5 * (d + gap);
    let mut particles = Particles::with_capacity(2);
    for (id, sign) in [(0u64, -1.0), (1, 1.0)] {
        let position = centre + sign * half * direction;
        let velocity = -sign * 0.5 * speed * direction;
        particles.push(id, position.to_array(), velocity.to_array(), 0.5 * d, scene.particle_mass());
    }
    let mut sim = Simulation::from_particles(pair_scene, particles)?;
    sim.set_limits(limits);
    let mut max_overlap = 0.0f64;
    let mut onset: Option<f64> = None;
    let mut first_contact: Option<f64> = None;
    let approach_limit = 10.0 * gap / speed + 10.0 * scene.dt;
    loop {
        sim.step()?;
        let state = pair_state(sim.particles(), sim.periodic_box(), 0, 1);
        max_overlap = max_overlap.max(state.overlap);
        if let Some(e) = sim.events().began.first() {
            onset = onset.or(Some(e.1.onset_time));
        }
        if let Some(end) = sim.events().ended.first() {
            first_contact = first_contact.or(Some(end.duration));
        }
        // In contact only: rebound as the contact ends.
        let escaped = range == 0.0 || (-state.overlap >= range && state.normal_speed < 0.0);
        if let (Some(contact_duration), true) = (first_contact, escaped) {
            return Ok(Collision {
                outcome: Outcome::Rebound { restitution: -state.normal_speed / speed, contact_duration },
                max_overlap,
                steps: sim.clock().step,
            });
        }
        match onset {
            Some(t) if sim.clock().time - t > STUCK_AFTER => {
                return Ok(Collision { outcome: Outcome::Stuck, max_overlap, steps: sim.clock().step })
            }
            None if sim.clock().time > approach_limit => {
                return Err(SimError::BadState(format!("particles set {gap:e} m apart at {speed} m/s never met")))
            }
            _ => {}
        }
    }
}

/// Capture speed measured with the engine: bisection on the impact speed between a
/// sticking and a rebounding head-on collision, to `rel_tol` relative width.
pub fn capture_speed(scene: &Scene, rel_tol: f64) -> Result<f64, SimError> {
    let guess =
        capture_speed_formula(scene).map(|f| f.speed).or_else(|| jkr_elastic_capture_speed(scene)).unwrap_or(0.01);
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
