//! Rigid planar walls: the planes x_a = 0 and x_a = L_a of each walled axis a, met by
//! the pair laws as a body of infinite mass at rest (LAMMPS `fix wall/gran granular`:
//! R* = R, m* = m, the wall of the particles' own material).
//!
//! A walled axis is not periodic: the pair list drops pairs that would reach across
//! it (see [`NeighbourList::rebuild`]), and a particle has a wall contact entry for each
//! plane within its reach plus the skin, renewed with the pair list. Between rebuilds no
//! particle moves more than skin/2, so no entry can be missing. A scene without walls
//! has an empty list and never calls into this module.

use crate::contact::{Cohesion, ContactLaw, NormalLaw, Tangential};
use crate::neighbours::{NeighbourList, PairForce, HAS_FORCE, IN_CONTACT};
use crate::pair::{evaluate, Out, PairState, PairSummary, Partner};
use crate::{Particles, PeriodicBox};

/// A wall's index: `2 a` is the plane x_a = 0 of axis a, `2 a + 1` the plane x_a = L_a.
pub type WallIndex = u8;

/// The plane of wall `wall` as a person names it: `y = 0`, `x = L`.
#[must_use]
pub fn wall_name(wall: WallIndex) -> String {
    let (axis, upper) = wall_plane(wall);
    format!("{} = {}", ["x", "y", "z"][axis], if upper { "L" } else { "0" })
}

/// The axis of wall `wall` and whether it is the upper plane.
#[inline(always)]
#[must_use]
pub fn wall_plane(wall: WallIndex) -> (usize, bool) {
    (usize::from(wall >> 1), wall & 1 == 1)
}

/// A wall met by a particle: no motion, no spin, infinite mass.
#[derive(Clone, Copy)]
struct Plane;

impl Partner for Plane {
    #[inline(always)]
    fn effective(self, p: &Particles, i: usize) -> (f64, f64) {
        (p.radius[i], 1.0 / p.inv_mass[i])
    }
    /// Twice the radius, the radius sum of the particle and its mirror image, so the
    /// overlap bound means the same for walls as for pairs (δ = R puts the centre on
    /// the plane).
    #[inline(always)]
    fn reach(self, p: &Particles, i: usize) -> f64 {
        2.0 * p.radius[i]
    }
    #[inline(always)]
    fn velocity(self, _: &Particles) -> [f64; 3] {
        [0.0; 3]
    }
    #[inline(always)]
    fn acceleration(self, _: &Particles) -> [f64; 3] {
        [0.0; 3]
    }
    #[inline(always)]
    fn surface_spin(self, _: &Particles) -> [f64; 3] {
        [0.0; 3]
    }
    #[inline(always)]
    fn spin(self, _: &Particles) -> [f64; 3] {
        [0.0; 3]
    }
}

/// The geometry of particle `i` against wall `wall` of box `bx`: the normal from the
/// particle to the plane, the overlap R - distance, and the approach speed v·n.
#[inline(always)]
#[must_use]
pub fn wall_state(p: &Particles, bx: &PeriodicBox, i: usize, wall: WallIndex) -> PairState {
    let (axis, upper) = wall_plane(wall);
    let position = [p.x[i], p.y[i], p.z[i]][axis];
    let velocity = [p.vx[i], p.vy[i], p.vz[i]][axis];
    let (distance, sign) = if upper { (bx.length[axis] - position, 1.0) } else { (position, -1.0) };
    let mut normal = [0.0; 3];
    normal[axis] = sign;
    PairState { normal, overlap: p.radius[i] - distance, normal_speed: sign * velocity }
}

/// The wall contacts of a run: a particle slot and a wall per entry, in (slot, wall)
/// order, with each entry's contact bits, force and (with friction) displacements,
/// kept as the pair list keeps them. Renewed at every neighbour-list rebuild.
#[derive(Clone, Debug, Default)]
pub struct WallList {
    /// Which axes are walled.
    pub walled: [bool; 3],
    pub slot: Vec<u32>,
    pub wall: Vec<WallIndex>,
    /// `IN_CONTACT | WAS_IN_CONTACT | HAS_FORCE` bits per entry.
    pub contact: Vec<u8>,
    /// The force on the wall (the particle gets its negation) and the approach speed.
    pub force: Vec<PairForce>,
    /// As [`NeighbourList`]'s columns: present with friction and rolling resistance.
    pub tangential: bool,
    pub shear: Vec<[f64; 3]>,
    pub torque: Vec<[f64; 3]>,
    pub rolling: bool,
    pub roll: Vec<[f64; 3]>,
    pub roll_torque: Vec<[f64; 3]>,
}

impl WallList {
    /// Whether any axis is walled.
    #[must_use]
    pub fn any(&self) -> bool {
        self.walled.iter().any(|&w| w)
    }

    /// Lists every particle within `beyond_contact` [m] (the law's reach beyond touching
    /// plus the skin) of a walled plane, in slot order, after the particles were sorted.
    /// Every entry starts out of contact: the caller restores the contacts it knows.
    pub fn rebuild(&mut self, p: &Particles, bx: &PeriodicBox, beyond_contact: f64) {
        self.slot.clear();
        self.wall.clear();
        for k in 0..p.len() {
            let position = [p.x[k], p.y[k], p.z[k]];
            let reach = p.radius[k] + beyond_contact;
            for axis in (0..3).filter(|&a| self.walled[a]) {
                for (upper, distance) in [(false, position[axis]), (true, bx.length[axis] - position[axis])] {
                    if distance < reach {
                        self.slot.push(k as u32);
                        self.wall.push((axis as u8) << 1 | u8::from(upper));
                    }
                }
            }
        }
        let n = self.slot.len();
        self.contact.clear();
        self.contact.resize(n, 0);
        self.force.clear();
        self.force.resize(n, PairForce::default());
        for (present, column) in [
            (self.tangential, &mut self.shear),
            (self.tangential, &mut self.torque),
            (self.rolling, &mut self.roll),
            (self.rolling, &mut self.roll_torque),
        ] {
            column.clear();
            if present {
                column.resize(n, [0.0; 3]);
            }
        }
    }

    /// Number of entries.
    #[must_use]
    pub fn len(&self) -> usize {
        self.slot.len()
    }

    /// Whether there are none.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.slot.is_empty()
    }

    /// Heap bytes held, for memory reports.
    #[must_use]
    pub fn heap_bytes(&self) -> usize {
        use crate::heap_bytes as h;
        h(&self.slot)
            + h(&self.wall)
            + h(&self.contact)
            + h(&self.force)
            + h(&self.shear)
            + h(&self.torque)
            + h(&self.roll)
            + h(&self.roll_torque)
    }
}

/// Evaluates every wall entry with the pair laws (see [`crate::pair::pair_forces`]):
/// contact bits shift, entries in contact get their force. The summary's pair indices
/// are entry indices. Serial: the entries are the particles next to a wall.
pub fn wall_forces<N: NormalLaw, C: Cohesion, T: Tangential>(
    law: &ContactLaw<N, C>,
    tangential: &T,
    bx: &PeriodicBox,
    p: &Particles,
    walls: &mut WallList,
    dt: f64,
) -> PairSummary {
    debug_assert_eq!(T::ACTIVE, walls.tangential, "the wall list carries tangential state exactly when the law has it");
    debug_assert_eq!(T::ROLLING, walls.rolling, "the wall list carries rolling state exactly when the law has it");
    let mut summary = PairSummary::default();
    let half_dt = 0.5 * dt;
    for k in 0..walls.slot.len() {
        let i = walls.slot[k] as usize;
        let state = wall_state(p, bx, i, walls.wall[k]);
        let out = Out {
            contact: &mut walls.contact[k],
            force: &mut walls.force[k],
            shear: if T::ACTIVE { Some((&mut walls.shear[k], &mut walls.torque[k])) } else { None },
            roll: if T::ROLLING { Some((&mut walls.roll[k], &mut walls.roll_torque[k])) } else { None },
        };
        evaluate(law, tangential, p, i, Plane, state, dt, half_dt, k as u32, out, &mut summary);
    }
    summary
}

/// Adds each wall entry's force (and with friction its torque) to its particle and
/// kicks it, after [`crate::integrate::contact_kick`] has set the pair forces. A
/// particle without candidate pairs in `pairs` has its force set by its first wall
/// entry rather than added, since the contact kick left it as it was.
pub fn wall_kick(p: &mut Particles, pairs: &NeighbourList, walls: &WallList, dt: f64) {
    let mut previous = u32::MAX;
    for k in 0..walls.slot.len() {
        let slot = walls.slot[k];
        let i = slot as usize;
        let first = slot != previous;
        previous = slot;
        let on_wall = walls.contact[k] & HAS_FORCE != 0;
        // The force on the particle is the negation of the force on the wall.
        let f = if on_wall { walls.force[k].force.map(|c| -c) } else { [0.0; 3] };
        if first && pairs.ref_start[i] == pairs.ref_start[i + 1] {
            p.fx[i] = f[0];
            p.fy[i] = f[1];
            p.fz[i] = f[2];
        } else {
            p.fx[i] += f[0];
            p.fy[i] += f[1];
            p.fz[i] += f[2];
        }
        let w = p.inv_mass[i] * dt;
        p.vx[i] += f[0] * w;
        p.vy[i] += f[1] * w;
        p.vz[i] += f[2] * w;
        if walls.tangential && on_wall {
            // R (n × F_t) plus the rolling couple, over I = (2/5) m R².
            let r = p.radius[i];
            let turning = walls.torque[k];
            let couple = if walls.rolling { walls.roll_torque[k] } else { [0.0; 3] };
            let spin_kick = 2.5 * p.inv_mass[i] * dt / (r * r);
            p.wx[i] += (r * turning[0] + couple[0]) * spin_kick;
            p.wy[i] += (r * turning[1] + couple[1]) * spin_kick;
            p.wz[i] += (r * turning[2] + couple[2]) * spin_kick;
        }
    }
}

/// True when entry `k` is in contact.
#[must_use]
pub fn in_contact(walls: &WallList, k: usize) -> bool {
    walls.contact[k] & IN_CONTACT != 0
}
