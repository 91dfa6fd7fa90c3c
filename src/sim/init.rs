//! Initial states: random non-overlapping placement and Gaussian velocities.

use crate::sim::rng::Rng;
use riser_kernels::Particles;

/// Why an initial state could not be made.
#[derive(Clone, Debug, PartialEq)]
pub enum PlacementError {
    /// Random sequential addition stopped finding room.
    Jammed { placed: usize, wanted: usize, solid_fraction: f64, attempts: u64 },
}

impl std::fmt::Display for PlacementError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Jammed { placed, wanted, solid_fraction, attempts } => write!(
                f,
                "random placement found no room for particle {} of {wanted} after {attempts} attempts \
                 (solid fraction {solid_fraction:.3} wanted; random sequential addition jams near 0.38 \
                 and slows long before): lower particles.solid_fraction, below about 0.3",
                placed + 1
            ),
        }
    }
}

impl std::error::Error for PlacementError {}

/// Attempts allowed for one particle before placement gives up.
const ATTEMPTS_PER_PARTICLE: u64 = 100_000;

/// The particles' sizes: one for all, or each its own (by id).
#[derive(Clone, Copy, Debug)]
pub enum Sizes<'a> {
    One { count: usize, diameter: f64 },
    Each(&'a [f64]),
}

impl Sizes<'_> {
    fn count(&self) -> usize {
        match self {
            Self::One { count, .. } => *count,
            Self::Each(d) => d.len(),
        }
    }

    fn diameter(&self, id: usize) -> f64 {
        match self {
            Self::One { diameter, .. } => *diameter,
            Self::Each(d) => d[id],
        }
    }

    fn largest(&self) -> f64 {
        match self {
            Self::One { diameter, .. } => *diameter,
            Self::Each(d) => d.iter().copied().fold(0.0, f64::max),
        }
    }
}

/// Places spheres of `sizes` and `density` at random, without overlap, in the periodic
/// box `size` (random sequential addition on a bucket grid). Ids are 0..count in
/// placement order; velocities are zero.
pub fn random_placement(
    rng: &mut Rng,
    sizes: Sizes<'_>,
    density: f64,
    size: [f64; 3],
) -> Result<Particles, PlacementError> {
    let count = sizes.count();
    let volume = size.iter().product::<f64>();
    let solid: f64 = (0..count).map(|k| std::f64::consts::PI / 6.0 * sizes.diameter(k).powi(3)).sum();
    let solid_fraction = solid / volume;
    let width = sizes.largest().max((volume / count.max(1) as f64).cbrt());
    let dims = size.map(|l| ((l / width).floor() as usize).max(1));
    let cell_width = [size[0] / dims[0] as f64, size[1] / dims[1] as f64, size[2] / dims[2] as f64];
    let mut head = vec![u32::MAX; dims[0] * dims[1] * dims[2]];
    let mut next: Vec<u32> = Vec::with_capacity(count);
    let mut particles = Particles::with_capacity(count);
    let cell_of = |p: [f64; 3]| -> [usize; 3] { [0, 1, 2].map(|a| ((p[a] / cell_width[a]) as usize).min(dims[a] - 1)) };
    let offsets = dims.map(|n| match n {
        1 => vec![0isize],
        2 => vec![0, 1],
        _ => vec![-1, 0, 1],
    });
    for placed in 0..count {
        let diameter = sizes.diameter(placed);
        let mut attempts = 0u64;
        let position = loop {
            attempts += 1;
            if attempts > ATTEMPTS_PER_PARTICLE {
                return Err(PlacementError::Jammed { placed, wanted: count, solid_fraction, attempts: attempts - 1 });
            }
            let candidate = [rng.uniform() * size[0], rng.uniform() * size[1], rng.uniform() * size[2]];
            let c = cell_of(candidate);
            let mut free = true;
            'search: for &oz in &offsets[2] {
                for &oy in &offsets[1] {
                    for &ox in &offsets[0] {
                        let n = [ox, oy, oz];
                        let cc: [usize; 3] = [0, 1, 2].map(|a| ((c[a] + dims[a]) as isize + n[a]) as usize % dims[a]);
                        let mut k = head[(cc[2] * dims[1] + cc[1]) * dims[0] + cc[0]];
                        while k != u32::MAX {
                            let ku = k as usize;
                            let other = [particles.x[ku], particles.y[ku], particles.z[ku]];
                            let mut s2 = 0.0;
                            for a in 0..3 {
                                let mut d = other[a] - candidate[a];
                                if d > 0.5 * size[a] {
                                    d -= size[a];
                                } else if d < -0.5 * size[a] {
                                    d += size[a];
                                }
                                s2 += d * d;
                            }
                            let contact = 0.5 * (diameter + 2.0 * particles.radius[ku]);
                            if s2 < contact * contact {
                                free = false;
                                break 'search;
                            }
                            k = next[ku];
                        }
                    }
                }
            }
            if free {
                break candidate;
            }
        };
        let c = cell_of(position);
        let cell = (c[2] * dims[1] + c[1]) * dims[0] + c[0];
        next.push(head[cell]);
        head[cell] = placed as u32;
        let mass = density * std::f64::consts::PI / 6.0 * diameter.powi(3);
        particles.push(placed as u64, position, [0.0; 3], 0.5 * diameter, mass);
    }
    Ok(particles)
}

/// Gives every particle a Gaussian velocity with variance `temperature` [m²/s²] per
/// component, then removes the mass-weighted mean so the total momentum is zero.
pub fn gaussian_velocities(rng: &mut Rng, particles: &mut Particles, temperature: f64) {
    let sigma = temperature.sqrt();
    let n = particles.len();
    for k in 0..n {
        particles.vx[k] = sigma * rng.normal();
        particles.vy[k] = sigma * rng.normal();
        particles.vz[k] = sigma * rng.normal();
    }
    let total_mass: f64 = particles.inv_mass.iter().map(|w| 1.0 / w).sum();
    if n == 0 {
        return;
    }
    for v in [&mut particles.vx, &mut particles.vy, &mut particles.vz] {
        let momentum: f64 = v.iter().zip(&particles.inv_mass).map(|(v, w)| v / w).sum();
        let mean = momentum / total_mass;
        v.iter_mut().for_each(|x| *x -= mean);
    }
}
