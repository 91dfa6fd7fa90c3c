//! Multi-rate DEM: over an interval of DEM sub-steps (a fluid step, or a fixed number of
//! DEM steps without gas), a particle that no other can reach is in free flight and is
//! advanced once, exactly; only the others are sub-stepped (issue 12).
//!
//! Free flight under the constant accelerations a DEM step holds (gravity, the gas force
//! held over a fluid step) is what symplectic Euler integrates exactly up to round-off:
//! after sub-steps h_1..h_n, v = v0 + a T and x = x0 + v0 T + a S with T = Σ h_k and
//! S = Σ_k h_k (h_1 + ... + h_k). The driver accumulates T and S along its own schedule
//! (`FlightClock`), so a shortened last sub-step is covered too.
//!
//! Who is free follows from the state at the interval's start alone:
//! - every particle moves at most `margin` = V (T + 2 dt) + A T²/2 over the interval, where
//!   A bounds |gravity + held gas acceleration| and V = 1.25 max|v| + A T + 1 mm/s bounds
//!   the speed of every sub-stepped particle. Free particles obey it by construction; the
//!   sub-stepped ones are checked every step against V (`drift_bounded` reports a breach),
//!   and at a breach the driver wakes every free particle (`advance_free` to that step) and
//!   sub-steps all of them to the interval's end, so a contact is never missed;
//! - a particle is free when it is in no contact and every candidate pair of it has a
//!   surface gap over 2 margin (plus the law's reach beyond touching).
//!
//! The pairs come from the Verlet list, which holds every pair within `cutoff - 2 moved`
//! (moved: the largest displacement since its rebuild); the driver rebuilds first when
//! that does not cover `reach + 2 margin`. Either way the result is the same function of
//! the positions, so trajectories do not depend on the rebuild schedule, the storage order
//! or the thread count (every reduction here is an exact max or OR).

use crate::fork_join::{split_reduce, Grain, Split};
use crate::integrate::Drift;
use crate::neighbours::NeighbourList;
use crate::particles::pick;
use crate::{Particles, PeriodicBox};

/// Head room on the fastest particle's speed for the speed bound V: collisions between
/// equal grains never make a particle faster than the faster of the two, and cohesion's
/// well adds at most the capture speed, so 25% is a wide margin that is rarely breached.
/// Between unequal grains a light one can leave faster than either came in; that is a
/// breach like any other (caught, every free grain woken), so it costs speed, not a contact.
pub const SPEED_HEADROOM: f64 = 1.25;

/// Floor of the speed bound V [m/s], so that a bed at rest still has a positive margin.
pub const SPEED_FLOOR: f64 = 1e-3;

/// Elapsed flight time T and its running integral S = Σ h_k T_k of an interval so far.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FlightClock {
    /// T = Σ h_k [s].
    pub elapsed: f64,
    /// S = Σ_k h_k T_k [s²], the weight of a constant acceleration in the position.
    pub weighted: f64,
}

impl FlightClock {
    /// Adds one sub-step of `h`, as the kick-then-drift integrator takes it.
    pub fn tick(&mut self, h: f64) {
        self.elapsed += h;
        self.weighted += h * self.elapsed;
    }
}

/// The motion bounds of an interval, from the state at its start.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Bounds {
    /// Largest |v| [m/s].
    pub fastest: f64,
    /// Largest |gravity + held acceleration| [m/s²].
    pub strongest: f64,
    /// Largest displacement since the neighbour list's rebuild [m].
    pub moved: f64,
    /// Speed bound V of the sub-stepped particles [m/s].
    pub speed_bound: f64,
    /// Largest displacement of any particle over the interval, `margin` above [m].
    pub margin: f64,
}

struct Columns<'a> {
    x: [&'a [f64]; 3],
    v: [&'a [f64]; 3],
    a: [&'a [f64]; 3],
    reference: [&'a [f32]; 3],
}

impl Split for Columns<'_> {
    fn len(&self) -> usize {
        self.x[0].len()
    }
    fn split_at(self, mid: usize) -> (Self, Self) {
        fn cut<'b, T>(c: [&'b [T]; 3], mid: usize) -> ([&'b [T]; 3], [&'b [T]; 3]) {
            // Absent columns (no held acceleration) stay empty on both sides.
            let halves = c.map(|s| if s.is_empty() { (s, s) } else { s.split_at(mid) });
            (halves.map(|h| h.0), halves.map(|h| h.1))
        }
        let (x, v, a, r) = (cut(self.x, mid), cut(self.v, mid), cut(self.a, mid), cut(self.reference, mid));
        (Self { x: x.0, v: v.0, a: a.0, reference: r.0 }, Self { x: x.1, v: v.1, a: a.1, reference: r.1 })
    }
}

/// The interval's bounds: one streaming pass over every particle (exact maxima).
/// `interval` is T, `dt` the DEM step; `gravity` is applied to all, the held
/// acceleration columns only when present.
#[must_use]
pub fn bounds(
    p: &Particles,
    list: &NeighbourList,
    bx: &PeriodicBox,
    gravity: [f64; 3],
    interval: f64,
    dt: f64,
) -> Bounds {
    bounds_from_maxima(bound_maxima(p, list, bx, gravity), bx, interval, dt)
}

/// The squares of the largest speed, acceleration and displacement since the list's
/// last rebuild, over `p`: what [`bounds`] is made of. Maxima are exact in any order,
/// so the ranks of a distributed run combine theirs into the whole system's.
#[must_use]
pub fn bound_maxima(p: &Particles, list: &NeighbourList, bx: &PeriodicBox, gravity: [f64; 3]) -> [f64; 3] {
    let held = p.ax.len() == p.len();
    let empty: &[f64] = &[];
    let whole = Columns {
        x: [&p.x, &p.y, &p.z],
        v: [&p.vx, &p.vy, &p.vz],
        a: if held { [&p.ax, &p.ay, &p.az] } else { [empty; 3] },
        reference: [&list.ref_x, &list.ref_y, &list.ref_z],
    };
    let [lx, ly, lz] = bx.length;
    let [hx, hy, hz] = bx.half;
    let (v2, a2, d2) = split_reduce(
        whole,
        Grain::Stream,
        &|_, c: Columns<'_>| {
            let (mut v2, mut a2, mut d2) = (0.0f64, 0.0f64, 0.0f64);
            for k in 0..c.x[0].len() {
                let v = [c.v[0][k], c.v[1][k], c.v[2][k]];
                v2 = v2.max(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
                let a = if held {
                    [gravity[0] + c.a[0][k], gravity[1] + c.a[1][k], gravity[2] + c.a[2][k]]
                } else {
                    gravity
                };
                a2 = a2.max(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
                let dx = PeriodicBox::minimum_image(c.x[0][k] - f64::from(c.reference[0][k]), lx, hx);
                let dy = PeriodicBox::minimum_image(c.x[1][k] - f64::from(c.reference[1][k]), ly, hy);
                let dz = PeriodicBox::minimum_image(c.x[2][k] - f64::from(c.reference[2][k]), lz, hz);
                d2 = d2.max(dx * dx + dy * dy + dz * dz);
            }
            (v2, a2, d2)
        },
        &|a, b| (a.0.max(b.0), a.1.max(b.1), a.2.max(b.2)),
    );
    [v2, a2, d2]
}

/// [`Bounds`] from [`bound_maxima`].
#[must_use]
pub fn bounds_from_maxima([v2, a2, d2]: [f64; 3], bx: &PeriodicBox, interval: f64, dt: f64) -> Bounds {
    let (fastest, strongest) = (v2.sqrt(), a2.sqrt());
    let (speed_bound, margin) = margin(fastest, strongest, interval, dt);
    // The reference positions are f32: their rounding (half an ulp per coordinate) is
    // part of the displacement the list has to cover.
    let rounding = 3f64.sqrt() * 0.5 * f64::from(f32::EPSILON) * bx.length.iter().fold(0.0f64, |a, &l| a.max(l));
    Bounds { fastest, strongest, moved: d2.sqrt() + rounding, speed_bound, margin }
}

/// The speed bound V and the margin (the farthest any particle moves in the interval) for
/// the fastest speed and strongest acceleration at its start.
#[must_use]
pub fn margin(fastest: f64, strongest: f64, interval: f64, dt: f64) -> (f64, f64) {
    let speed_bound = SPEED_HEADROOM * fastest + strongest * interval + SPEED_FLOOR;
    (speed_bound, speed_bound * (interval + 2.0 * dt) + 0.5 * strongest * interval * interval)
}

/// Whether the list, last rebuilt for `cutoff`, still holds every pair within
/// `reach + 2 margin` (else rebuild, then ask again).
#[must_use]
pub fn list_covers(b: &Bounds, cutoff: f64, reach: f64) -> bool {
    cutoff - 2.0 * b.moved > reach + 2.0 * b.margin
}

/// Splits the slots into `active` (sub-stepped) and `free` (ascending each) for an
/// interval: a particle is active when a candidate pair of it is in contact (any contact
/// bit) or within `r_i + r_j + range + 2 margin` centre to centre, `range` being the
/// law's reach beyond touching. `is_active` is scratch (one flag per slot). Call only
/// when [`list_covers`] holds for the largest pair's reach.
#[allow(clippy::too_many_arguments)]
pub fn classify(
    p: &Particles,
    list: &NeighbourList,
    bx: &PeriodicBox,
    range: f64,
    margin: f64,
    is_active: &mut Vec<bool>,
    active: &mut Vec<u32>,
    free: &mut Vec<u32>,
) {
    is_active.clear();
    is_active.resize(p.len(), false);
    let [lx, ly, lz] = bx.length;
    let [hx, hy, hz] = bx.half;
    for k in 0..list.pair_count() {
        let (i, j) = (list.pair_i[k] as usize, list.pair_j[k] as usize);
        let dx = PeriodicBox::minimum_image(p.x[j] - p.x[i], lx, hx);
        let dy = PeriodicBox::minimum_image(p.y[j] - p.y[i], ly, hy);
        let dz = PeriodicBox::minimum_image(p.z[j] - p.z[i], lz, hz);
        // Each pair's own reach, so small particles of a wide size distribution are not
        // held to the largest pair's.
        let near = p.radius[i] + p.radius[j] + range + 2.0 * margin;
        // A non-finite distance compares false: such a pair is kept active, where the
        // health check will name it.
        if list.contact[k] != 0 || !(dx * dx + dy * dy + dz * dz > near * near) {
            is_active[i] = true;
            is_active[j] = true;
        }
    }
    slot_lists(is_active, active, free);
}

/// Rebuilds the ascending slot lists from the per-slot flags (after a rebuild permuted
/// the slots, the driver re-derives the flags from ids and calls this).
pub fn slot_lists(is_active: &[bool], active: &mut Vec<u32>, free: &mut Vec<u32>) {
    active.clear();
    free.clear();
    for (k, &a) in is_active.iter().enumerate() {
        if a {
            active.push(k as u32);
        } else {
            free.push(k as u32);
        }
    }
}

/// The pairs of two sub-stepped particles and the sub-stepped slots with candidate pairs
/// (ascending each): what the pair kernel and the contact kick visit in an interval. No
/// other pair can touch before it ends.
pub fn interval_lists(list: &NeighbourList, is_active: &[bool], pairs: &mut Vec<u32>, touched: &mut Vec<u32>) {
    pairs.clear();
    pairs.extend(
        (0..list.pair_count() as u32)
            .filter(|&k| is_active[list.pair_i[k as usize] as usize] && is_active[list.pair_j[k as usize] as usize]),
    );
    touched.clear();
    touched.extend(list.touched.iter().copied().filter(|&slot| is_active[slot as usize]));
}

/// Slot and pair renumbering scratch for [`gather_active`]: `u32::MAX` everywhere
/// between calls.
#[derive(Clone, Debug, Default)]
pub struct Renumbering {
    slot: Vec<u32>,
    pair: Vec<u32>,
}

/// Copies the sub-stepped slots `active` (ascending) of `p` and the interval's `pairs`
/// and `touched` (see [`interval_lists`]) into `sub` and `sub_list`, renumbered 0.. in
/// the same order, so that the interval's sub-steps stream dense columns instead of a
/// few scattered slots of every column (a cache line per column per particle). Each
/// particle keeps its refs to sub-stepped partners in the same partner order; its refs
/// to free partners carry no force (no contact bit, or it would not be free) and add
/// nothing, so the sub-steps give the full list's sums bit for bit.
#[allow(clippy::too_many_arguments)]
pub fn gather_active(
    p: &Particles,
    list: &NeighbourList,
    active: &[u32],
    pairs: &[u32],
    touched: &[u32],
    renumbering: &mut Renumbering,
    sub: &mut Particles,
    sub_list: &mut NeighbourList,
) {
    let Renumbering { slot: local_slot, pair: local_pair } = renumbering;
    local_slot.resize(p.len(), u32::MAX);
    local_pair.resize(list.pair_count(), u32::MAX);
    for (l, &s) in active.iter().enumerate() {
        local_slot[s as usize] = l as u32;
    }
    for (l, &k) in pairs.iter().enumerate() {
        local_pair[k as usize] = l as u32;
    }
    p.gather_into(active, sub);
    pick(&list.ref_x, active, &mut sub_list.ref_x);
    pick(&list.ref_y, active, &mut sub_list.ref_y);
    pick(&list.ref_z, active, &mut sub_list.ref_z);
    sub_list.pair_i.clear();
    sub_list.pair_j.clear();
    sub_list.contact.clear();
    sub_list.pair_force.clear();
    sub_list.tangential = list.tangential;
    sub_list.rolling = list.rolling;
    for column in [&mut sub_list.shear, &mut sub_list.torque, &mut sub_list.roll, &mut sub_list.roll_torque] {
        column.clear();
    }
    for &k in pairs {
        let k = k as usize;
        sub_list.pair_i.push(local_slot[list.pair_i[k] as usize]);
        sub_list.pair_j.push(local_slot[list.pair_j[k] as usize]);
        sub_list.contact.push(list.contact[k]);
        sub_list.pair_force.push(list.pair_force[k]);
        if list.tangential {
            sub_list.shear.push(list.shear[k]);
            sub_list.torque.push(list.torque[k]);
        }
        if list.rolling {
            sub_list.roll.push(list.roll[k]);
            sub_list.roll_torque.push(list.roll_torque[k]);
        }
    }
    sub_list.ref_start.clear();
    sub_list.refs.clear();
    sub_list.ref_start.push(0);
    for &s in active {
        let s = s as usize;
        for &r in &list.refs[list.ref_start[s] as usize..list.ref_start[s + 1] as usize] {
            let local = local_pair[(r >> 1) as usize];
            if local != u32::MAX {
                sub_list.refs.push(local << 1 | (r & 1));
            }
        }
        sub_list.ref_start.push(sub_list.refs.len() as u32);
    }
    sub_list.touched.clear();
    sub_list.touched.extend(touched.iter().map(|&s| local_slot[s as usize]));
    for &s in active {
        local_slot[s as usize] = u32::MAX;
    }
    for &k in pairs {
        local_pair[k as usize] = u32::MAX;
    }
}

/// Writes what sub-steps changed in `sub` and `sub_list` (gathered by [`gather_active`]
/// from the same `active` and `pairs`) back into `p` and `list`: positions, velocities,
/// contact forces and spin, and each pair's contact bits, force and tangential state.
pub fn scatter_active(
    sub: &Particles,
    sub_list: &NeighbourList,
    active: &[u32],
    pairs: &[u32],
    p: &mut Particles,
    list: &mut NeighbourList,
) {
    p.scatter_from(sub, active);
    for (l, &k) in pairs.iter().enumerate() {
        list.contact[k as usize] = sub_list.contact[l];
        list.pair_force[k as usize] = sub_list.pair_force[l];
        if list.tangential {
            list.shear[k as usize] = sub_list.shear[l];
            list.torque[k as usize] = sub_list.torque[l];
        }
        if list.rolling {
            list.roll[k as usize] = sub_list.roll[l];
            list.roll_torque[k as usize] = sub_list.roll_torque[l];
        }
    }
}

/// The columns of the slots in `slots` (ascending), from slot `base` on.
struct Listed<'a> {
    slots: &'a [u32],
    base: usize,
    x: [&'a mut [f64]; 3],
    v: [&'a mut [f64]; 3],
}

impl Split for Listed<'_> {
    fn len(&self) -> usize {
        self.slots.len()
    }
    fn split_at(self, mid: usize) -> (Self, Self) {
        let cut = self.slots[mid] as usize - self.base;
        let (sa, sb) = self.slots.split_at(mid);
        let [x, y, z] = self.x.map(|c| c.split_at_mut(cut));
        let [vx, vy, vz] = self.v.map(|c| c.split_at_mut(cut));
        (
            Self { slots: sa, base: self.base, x: [x.0, y.0, z.0], v: [vx.0, vy.0, vz.0] },
            Self { slots: sb, base: self.base + cut, x: [x.1, y.1, z.1], v: [vx.1, vy.1, vz.1] },
        )
    }
}

/// Advances the particles in `free` (ascending slots, at rest in the interval so far) by
/// the flight `clock` in closed form under gravity and their held acceleration, wraps
/// them, and reports the skin trigger and finiteness as `drift` does.
#[allow(clippy::too_many_arguments)]
pub fn advance_free<const GRAVITY: bool, const EXTERNAL: bool>(
    p: &mut Particles,
    free: &[u32],
    list: &NeighbourList,
    bx: &PeriodicBox,
    clock: FlightClock,
    gravity: [f64; 3],
    trigger: f64,
) -> Drift {
    let whole =
        Listed { slots: free, base: 0, x: [&mut p.x, &mut p.y, &mut p.z], v: [&mut p.vx, &mut p.vy, &mut p.vz] };
    let held = [&p.ax[..], &p.ay[..], &p.az[..]];
    let reference = [&list.ref_x[..], &list.ref_y[..], &list.ref_z[..]];
    let FlightClock { elapsed: t, weighted: w } = clock;
    let trigger_sq = trigger * trigger;
    let [lx, ly, lz] = bx.length;
    let [hx, hy, hz] = bx.half;
    split_reduce(
        whole,
        Grain::Stream,
        &|_, part: Listed<'_>| {
            let Listed { slots, base, x: [x, y, z], v: [vx, vy, vz] } = part;
            let (mut beyond, mut non_finite) = (false, false);
            for &slot in slots {
                let (s, k) = (slot as usize, slot as usize - base);
                let mut a = if GRAVITY { gravity } else { [0.0; 3] };
                if EXTERNAL {
                    a = [a[0] + held[0][s], a[1] + held[1][s], a[2] + held[2][s]];
                }
                x[k] = PeriodicBox::wrap(x[k] + vx[k] * t + a[0] * w, lx);
                y[k] = PeriodicBox::wrap(y[k] + vy[k] * t + a[1] * w, ly);
                z[k] = PeriodicBox::wrap(z[k] + vz[k] * t + a[2] * w, lz);
                vx[k] += a[0] * t;
                vy[k] += a[1] * t;
                vz[k] += a[2] * t;
                let dx = PeriodicBox::minimum_image(x[k] - f64::from(reference[0][s]), lx, hx);
                let dy = PeriodicBox::minimum_image(y[k] - f64::from(reference[1][s]), ly, hy);
                let dz = PeriodicBox::minimum_image(z[k] - f64::from(reference[2][s]), lz, hz);
                let d2 = dx * dx + dy * dy + dz * dz;
                beyond |= d2 > trigger_sq;
                non_finite |= !(d2 < f64::INFINITY);
            }
            Drift { beyond_trigger: beyond, non_finite }
        },
        &Drift::merge,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::drift;

    fn lone(velocity: [f64; 3], held: [f64; 3]) -> Particles {
        let mut p = Particles::with_capacity(1);
        p.push(0, [1e-6, 2e-3, 3e-3], velocity, 3.45e-5, 4.3e-10);
        p.ax = vec![held[0]];
        p.ay = vec![held[1]];
        p.az = vec![held[2]];
        p
    }

    /// Free flight in closed form is what the sub-steps integrate: the same state to
    /// round-off after 99 whole steps and a shortened last one, across the seam.
    #[test]
    fn closed_form_flight_matches_the_sub_steps() {
        let bx = PeriodicBox::new([2.07e-3, 8.28e-3, 2.07e-3]);
        let (g, held) = ([0.0, -9.8, 0.0], [0.3, 11.0, -0.7]);
        let mut stepped = lone([-0.2, -0.5, 0.1], held);
        let mut closed = stepped.clone();
        let mut list = NeighbourList::default();
        list.ref_x = vec![stepped.x[0] as f32];
        list.ref_y = vec![stepped.y[0] as f32];
        list.ref_z = vec![stepped.z[0] as f32];
        let mut clock = FlightClock::default();
        let (h, last) = (1e-7, 0.37e-7);
        for k in 0..100 {
            let step = if k == 99 { last } else { h };
            drift::<true, true>(&mut stepped, &list, &bx, step, g, 1.0);
            clock.tick(step);
        }
        advance_free::<true, true>(&mut closed, &[0], &list, &bx, clock, g, 1.0);
        assert!(stepped.x[0] > 1e-3, "the particle should have crossed the x seam");
        let seam = |a: f64, b: f64, l: f64| PeriodicBox::minimum_image(a - b, l, 0.5 * l);
        for (a, b, scale) in [
            (seam(stepped.x[0], closed.x[0], bx.length[0]) + 1.0, 1.0, 1e-2),
            (stepped.y[0], closed.y[0], 1e-2),
            (stepped.z[0], closed.z[0], 1e-2),
            (stepped.vx[0], closed.vx[0], 1.0),
            (stepped.vy[0], closed.vy[0], 1.0),
            (stepped.vz[0], closed.vz[0], 1.0),
        ] {
            assert!((a - b).abs() < 1e-14 * scale, "stepped {a} closed {b}");
        }
    }

    /// A particle whose pair is in contact, or within reach + 2 margin, is active; one
    /// farther away is free; the lists are ascending and partition the slots.
    #[test]
    fn classification_keeps_contacts_and_close_pairs_active() {
        let bx = PeriodicBox::new([1e-2, 1e-2, 1e-2]);
        let mut p = Particles::with_capacity(6);
        let r = 3.45e-5;
        // 0-1 touching across the x seam, 2-3 close, 4-5 in a pair beyond the margin.
        for (id, x) in [
            (0, [1e-2 - 0.5 * r, 5e-3, 5e-3]),
            (1, [1.4 * r, 5e-3, 5e-3]),
            (2, [3e-3, 3e-3, 3e-3]),
            (3, [3e-3 + 2.0 * r + 1e-6, 3e-3, 3e-3]),
            (4, [7e-3, 7e-3, 7e-3]),
            (5, [7e-3 + 2.0 * r + 1e-4, 7e-3, 7e-3]),
        ] {
            p.push(id, x, [0.0; 3], r, 4.3e-10);
        }
        let list = NeighbourList {
            pair_i: vec![0, 2, 4],
            pair_j: vec![1, 3, 5],
            contact: vec![crate::neighbours::IN_CONTACT, 0, 0],
            ..NeighbourList::default()
        };
        let (mut flags, mut active, mut free) = (Vec::new(), Vec::new(), Vec::new());
        classify(&p, &list, &bx, 0.0, 1e-6, &mut flags, &mut active, &mut free);
        assert_eq!(active, vec![0, 1, 2, 3]);
        assert_eq!(free, vec![4, 5]);
        // A wider margin takes the far pair in as well.
        classify(&p, &list, &bx, 0.0, 6e-5, &mut flags, &mut active, &mut free);
        assert_eq!(active, vec![0, 1, 2, 3, 4, 5]);
        assert!(free.is_empty());
    }

    /// Each pair is held to its own reach: two small grains and two large ones at the same
    /// centre distance, beyond the small pair's reach and within the large pair's.
    #[test]
    fn classification_uses_each_pairs_own_radii() {
        let bx = PeriodicBox::new([1e-2, 1e-2, 1e-2]);
        let (small, large, gap) = (3.45e-5, 3.45e-4, 1e-4);
        let mut p = Particles::with_capacity(4);
        let s = 2.0 * small + 2.0 * gap;
        for (id, x, r) in [
            (0, [2e-3, 2e-3, 2e-3], small),
            (1, [2e-3 + s, 2e-3, 2e-3], small),
            (2, [6e-3, 6e-3, 6e-3], large),
            (3, [6e-3 + 2.0 * large + gap, 6e-3, 6e-3], large),
        ] {
            p.push(id, x, [0.0; 3], r, 1e-9);
        }
        let list =
            NeighbourList { pair_i: vec![0, 2], pair_j: vec![1, 3], contact: vec![0, 0], ..NeighbourList::default() };
        let (mut flags, mut active, mut free) = (Vec::new(), Vec::new(), Vec::new());
        // Margin 0.6 gap: the small pair's gap (2 gap) is beyond 2 margin, the large's is not.
        classify(&p, &list, &bx, 0.0, 0.6 * gap, &mut flags, &mut active, &mut free);
        assert_eq!(active, vec![2, 3]);
        assert_eq!(free, vec![0, 1]);
    }

    /// The bounds are exact maxima and the margin covers the fastest particle's flight.
    #[test]
    fn bounds_cover_the_fastest_flight() {
        let bx = PeriodicBox::new([1e-2, 1e-2, 1e-2]);
        let mut p = lone([0.3, 0.4, 0.0], [0.0, 2.0, 0.0]);
        p.push(1, [5e-3, 5e-3, 5e-3], [0.0, -1.0, 0.0], 3.45e-5, 4.3e-10);
        p.ax.push(0.0);
        p.ay.push(0.0);
        p.az.push(0.0);
        let list = NeighbourList {
            ref_x: p.x.iter().map(|&x| x as f32).collect(),
            ref_y: p.y.iter().map(|&x| x as f32).collect(),
            ref_z: p.z.iter().map(|&x| x as f32).collect(),
            ..NeighbourList::default()
        };
        let b = bounds(&p, &list, &bx, [0.0, -9.8, 0.0], 1e-5, 1e-7);
        assert_eq!(b.fastest, 1.0);
        assert!((b.strongest - 9.8).abs() < 1e-12);
        assert!(b.moved < 2e-9, "{}", b.moved);
        assert!(b.margin > 1.0 * 1e-5 + 0.5 * 9.8 * 1e-10);
        assert!(b.speed_bound > 1.0);
    }
}
