//! Rigid planar walls: the planes x_a = 0 and x_a = L_a of each walled axis a, met by
//! the pair laws as a body of infinite mass at rest (LAMMPS `fix wall/gran granular`:
//! R* = R, m* = m, the wall of the particles' own material).
//!
//! A walled axis is not periodic: the pair list drops pairs that would reach across
//! it (see [`NeighbourList::rebuild`]), and a particle has a wall contact entry for each
//! plane, and each grain of a plane's lining ([`GrainLayer`]), within its reach plus the
//! skin, renewed with the pair list. Between rebuilds no
//! particle moves more than skin/2, so no entry can be missing. A scene without walls
//! has an empty list and never calls into this module.

use crate::contact::{effective_radius, Cohesion, ContactLaw, NormalLaw, Tangential};
use crate::neighbours::{NeighbourList, PairForce, HAS_FORCE};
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

/// The two axes of a plane normal to `axis`, in x, y, z order.
#[must_use]
pub fn in_plane_axes(axis: usize) -> [usize; 2] {
    match axis {
        0 => [1, 2],
        1 => [0, 2],
        _ => [0, 1],
    }
}

/// The axis of wall `wall` and whether it is the upper plane.
#[inline(always)]
#[must_use]
pub fn wall_plane(wall: WallIndex) -> (usize, bool) {
    (usize::from(wall >> 1), wall & 1 == 1)
}

/// The grain index of a wall's plane itself, as opposed to a grain of its lining.
pub const PLANE: u32 = u32::MAX;

/// What a particle meets at a wall: the plane, or a fixed grain of radius
/// `grain_radius` on it. No motion, no spin, infinite mass.
#[derive(Clone, Copy)]
struct Fixed {
    /// 0 for the plane.
    grain_radius: f64,
}

impl Partner for Fixed {
    /// The plane: R* = R; a grain: R* = R r / (R + r); m* = m for both.
    #[inline(always)]
    fn effective(self, p: &Particles, i: usize) -> (f64, f64) {
        let r = p.radius[i];
        let radius = if self.grain_radius > 0.0 { effective_radius(r, self.grain_radius) } else { r };
        (radius, 1.0 / p.inv_mass[i])
    }
    /// A grain's is the radius sum; the plane's twice the radius, the radius sum of the
    /// particle and its mirror image, so the overlap bound means the same for walls as
    /// for pairs (δ = R puts the centre on the plane).
    #[inline(always)]
    fn reach(self, p: &Particles, i: usize) -> f64 {
        p.radius[i] + if self.grain_radius > 0.0 { self.grain_radius } else { p.radius[i] }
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

/// A layer of fixed grains lining each plane of the walled axis, centres on the plane
/// on a square or hexagonal lattice that tiles the box exactly (LIGGGHTS users build
/// rough walls from frozen particles; here the grains are lattice arithmetic, not
/// particles: nothing is stored per grain).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GrainLayer {
    /// The walled axis the layer lines (both its planes).
    pub axis: usize,
    pub radius: f64,
    /// Grains along the plane's first and second in-plane axes (in x, y, z order).
    pub counts: [usize; 2],
    /// Centre spacing along them [m] (a hexagonal lattice's second is its row pitch).
    pub spacing: [f64; 2],
    /// Alternate rows shifted by half a spacing.
    pub hexagonal: bool,
}

impl GrainLayer {
    /// The plane's in-plane axes.
    #[must_use]
    pub fn plane_axes(&self) -> [usize; 2] {
        in_plane_axes(self.axis)
    }

    /// Grains per plane.
    #[must_use]
    pub fn count(&self) -> usize {
        self.counts[0] * self.counts[1]
    }

    /// The centre of grain `grain` of wall `wall`.
    #[must_use]
    pub fn centre(&self, bx: &PeriodicBox, wall: WallIndex, grain: u32) -> [f64; 3] {
        let (axis, upper) = wall_plane(wall);
        let [u, v] = self.plane_axes();
        let (i, j) = (grain as usize % self.counts[0], grain as usize / self.counts[0]);
        let shift = if self.hexagonal && j % 2 == 1 { 0.5 } else { 0.0 };
        let mut c = [0.0; 3];
        c[axis] = if upper { bx.length[axis] } else { 0.0 };
        c[u] = PeriodicBox::wrap((i as f64 + 0.5 + shift) * self.spacing[0], bx.length[u]);
        c[v] = (j as f64 + 0.5) * self.spacing[1];
        c
    }

    /// Appends to `out` every grain of the layer (each once, ascending) whose centre
    /// lies within `reach` [m] of `position` along both in-plane axes (minimum image),
    /// found by lattice arithmetic, however small the plane.
    pub fn near(&self, bx: &PeriodicBox, position: [f64; 3], reach: f64, out: &mut Vec<u32>) {
        let [u, v] = self.plane_axes();
        let [nu, nv] = self.counts.map(|n| n as i64);
        let [su, sv] = self.spacing;
        // Lattice indices whose centres (k + 0.5 + offset) pitch can lie within reach of
        // x, at most one period of them.
        let window = |x: f64, pitch: f64, offset: f64, n: i64| {
            let first = ((x - reach) / pitch - 0.5 - offset).floor() as i64;
            let last = ((x + reach) / pitch - 0.5 - offset).ceil() as i64;
            first..=last.min(first + n - 1)
        };
        let start = out.len();
        for row in window(position[v], sv, 0.0, nv) {
            let j = row.rem_euclid(nv) as usize;
            let dv = PeriodicBox::minimum_image((j as f64 + 0.5) * sv - position[v], bx.length[v], bx.half[v]);
            if dv.abs() >= reach {
                continue;
            }
            let shift = if self.hexagonal && j % 2 == 1 { 0.5 } else { 0.0 };
            for column in window(position[u], su, shift, nu) {
                out.push((j * nu as usize + column.rem_euclid(nu) as usize) as u32);
            }
        }
        // Rows and columns are each at most one period of consecutive indices, so no
        // grain comes twice; wrapped rows only need the order restored.
        out[start..].sort_unstable();
    }
}

/// The geometry of particle `i` against the plane of wall `wall` of box `bx`: the
/// normal from the particle to the plane, the overlap R - distance, and the approach
/// speed v·n.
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

/// The separation from `position` to the centre `centre` of a grain of the lining on the
/// planes of `walled_axis`: the minimum image along the periodic in-plane axes, the plain
/// difference along the walled one (it is not periodic: in a thin box the upper plane's
/// grains must not appear at the lower plane).
#[inline(always)]
#[must_use]
pub fn grain_offset(bx: &PeriodicBox, walled_axis: usize, position: [f64; 3], centre: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|a| {
        let d = centre[a] - position[a];
        if a == walled_axis {
            d
        } else {
            PeriodicBox::minimum_image(d, bx.length[a], bx.half[a])
        }
    })
}

/// The geometry of particle `i` against the fixed grain `grain` of wall `wall` in
/// `layer`: the normal from the particle to the grain ([`grain_offset`]), the overlap
/// and the approach speed. A grain's centre lies on its plane, which no particle centre
/// reaches, so the separation is never zero.
#[inline(always)]
#[must_use]
pub fn grain_state(
    p: &Particles,
    bx: &PeriodicBox,
    i: usize,
    layer: &GrainLayer,
    wall: WallIndex,
    grain: u32,
) -> PairState {
    let position = [p.x[i], p.y[i], p.z[i]];
    let d = grain_offset(bx, layer.axis, position, layer.centre(bx, wall, grain));
    let radius = layer.radius;
    let s = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    let normal = d.map(|c| c / s);
    let normal_speed = p.vx[i] * normal[0] + p.vy[i] * normal[1] + p.vz[i] * normal[2];
    PairState { normal, overlap: p.radius[i] + radius - s, normal_speed }
}

/// The wall contacts of a run: a particle slot and a wall per entry, in (slot, wall)
/// order, with each entry's contact bits, force and (with friction) displacements,
/// kept as the pair list keeps them. Renewed at every neighbour-list rebuild.
#[derive(Clone, Debug, Default)]
pub struct WallList {
    /// Which axes are walled.
    pub walled: [bool; 3],
    /// Fixed grains lining the walled planes, if any.
    pub lining: Option<GrainLayer>,
    /// The law's reach beyond touching plus the skin [m]: how near a plane or grain a
    /// particle is listed.
    pub beyond_contact: f64,
    pub slot: Vec<u32>,
    pub wall: Vec<WallIndex>,
    /// The lining's grain met, or [`PLANE`] for the plane itself.
    pub grain: Vec<u32>,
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
    /// The rebuild's grain candidates (scratch).
    pub near: Vec<u32>,
}

impl WallList {
    /// Whether any axis is walled.
    #[must_use]
    pub fn any(&self) -> bool {
        self.walled.iter().any(|&w| w)
    }

    /// Lists every particle within `beyond_contact` of a walled plane or of a grain of its lining, in slot order, and
    /// for a particle in (wall, grain) order with the plane last, so the order of a
    /// particle's force sum does not depend on storage order or on when the list was
    /// built. Every entry starts out of contact: the caller restores the contacts it
    /// knows.
    pub fn rebuild(&mut self, p: &Particles, bx: &PeriodicBox) {
        let beyond_contact = self.beyond_contact;
        self.slot.clear();
        self.wall.clear();
        self.grain.clear();
        for k in 0..p.len() {
            let position = [p.x[k], p.y[k], p.z[k]];
            let reach = p.radius[k] + beyond_contact;
            for axis in (0..3).filter(|&a| self.walled[a]) {
                for (upper, distance) in [(false, position[axis]), (true, bx.length[axis] - position[axis])] {
                    let wall = (axis as u8) << 1 | u8::from(upper);
                    if let Some(layer) = self.lining.filter(|l| l.axis == axis && distance < reach + l.radius) {
                        let grain_reach = reach + layer.radius;
                        self.near.clear();
                        layer.near(bx, position, grain_reach, &mut self.near);
                        for &g in &self.near {
                            let d = grain_offset(bx, axis, position, layer.centre(bx, wall, g));
                            if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < grain_reach * grain_reach {
                                self.slot.push(k as u32);
                                self.wall.push(wall);
                                self.grain.push(g);
                            }
                        }
                    }
                    if distance < reach {
                        self.slot.push(k as u32);
                        self.wall.push(wall);
                        self.grain.push(PLANE);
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

    /// The geometry of entry `k` and the radius of the grain it meets (0 for the plane).
    #[inline(always)]
    #[must_use]
    pub fn entry_state(&self, p: &Particles, bx: &PeriodicBox, k: usize) -> (PairState, f64) {
        let (i, wall, grain) = (self.slot[k] as usize, self.wall[k], self.grain[k]);
        match self.lining.filter(|_| grain != PLANE) {
            Some(layer) => (grain_state(p, bx, i, &layer, wall, grain), layer.radius),
            None => (wall_state(p, bx, i, wall), 0.0),
        }
    }

    /// R* of entry `k` and its touching distance (see [`Partner::reach`]).
    #[must_use]
    pub fn entry_scales(&self, p: &Particles, k: usize, grain_radius: f64) -> (f64, f64) {
        let fixed = Fixed { grain_radius };
        let i = self.slot[k] as usize;
        (fixed.effective(p, i).0, fixed.reach(p, i))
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
            + h(&self.grain)
            + h(&self.near)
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
        let (state, grain_radius) = walls.entry_state(p, bx, k);
        let partner = Fixed { grain_radius };
        let out = Out {
            contact: &mut walls.contact[k],
            force: &mut walls.force[k],
            shear: if T::ACTIVE { Some((&mut walls.shear[k], &mut walls.torque[k])) } else { None },
            roll: if T::ROLLING { Some((&mut walls.roll[k], &mut walls.roll_torque[k])) } else { None },
        };
        evaluate(law, tangential, p, i, partner, state, dt, half_dt, k as u32, out, &mut summary);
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
