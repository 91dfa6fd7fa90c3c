//! The pair kernel: one loop over the Verlet list, generic over the contact law.
//!
//! Each pair's force is computed once and stored as the force on its `j`; the
//! integrator gives `i` exactly its negation, so Newton's third law holds to the bit.

use crate::contact::{effective_mass, effective_radius, Cohesion, ContactLaw, NormalLaw, Tangential};
use crate::fork_join::{split_reduce, Grain, Split};
use crate::neighbours::{NeighbourList, PairForce, HAS_FORCE, IN_CONTACT, WAS_IN_CONTACT};
use crate::{Particles, PeriodicBox};

/// What one force evaluation saw, reduced over all pairs. Every field is a maximum (with
/// the first pair index on ties) or an integer count, so the reduction is exact and the
/// same for any split of the pair list.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairSummary {
    /// Largest overlap over the sum of radii among pairs in contact.
    pub max_overlap_ratio: f64,
    /// Pair index where it occurred (first on ties).
    pub max_overlap_pair: u32,
    /// Largest dt·(ω + γ) among pairs in contact (see `NormalLaw::step_rate`): the step
    /// in units of the stiffest contact's own time scale.
    pub max_step_rate: f64,
    /// Pair index where it occurred (first on ties).
    pub max_step_rate_pair: u32,
    /// Pairs that came into or left contact in this evaluation.
    pub changes: u32,
    /// Pairs in contact.
    pub contacts: u32,
}

impl PairSummary {
    fn merge(a: Self, b: Self) -> Self {
        // `a` covers the lower pair indices, so keeping it on ties keeps the first.
        let (max_overlap_ratio, max_overlap_pair) = if b.max_overlap_ratio > a.max_overlap_ratio {
            (b.max_overlap_ratio, b.max_overlap_pair)
        } else {
            (a.max_overlap_ratio, a.max_overlap_pair)
        };
        let (max_step_rate, max_step_rate_pair) = if b.max_step_rate > a.max_step_rate {
            (b.max_step_rate, b.max_step_rate_pair)
        } else {
            (a.max_step_rate, a.max_step_rate_pair)
        };
        Self {
            max_overlap_ratio,
            max_overlap_pair,
            max_step_rate,
            max_step_rate_pair,
            changes: a.changes + b.changes,
            contacts: a.contacts + b.contacts,
        }
    }
}

/// The geometry and kinematics of one pair, as the kernel sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairState {
    /// Unit normal from i to j.
    pub normal: [f64; 3],
    /// Overlap δ = R_i + R_j - s [m] (positive in contact).
    pub overlap: f64,
    /// (v_i - v_j)·n [m/s].
    pub normal_speed: f64,
}

/// Geometry of slots `i`, `j`: minimum-image normal, overlap and approach speed.
///
/// Coincident centres (s = 0, including separations so small that s² underflows) have
/// no direction. The normal is then the x axis pointing from the lower id to the higher,
/// so the spring pushes the lower id towards -x and the higher towards +x: finite, the
/// same for any storage order or thread count, and exactly opposite on the two
/// particles. Any s² > 0, however small, gives a finite unit normal (1/s ≤ 1e162).
#[inline(always)]
#[must_use]
pub fn pair_state(p: &Particles, bx: &PeriodicBox, i: usize, j: usize) -> PairState {
    let [lx, ly, lz] = bx.length;
    let [hx, hy, hz] = bx.half;
    let dx = PeriodicBox::minimum_image(p.x[j] - p.x[i], lx, hx);
    let dy = PeriodicBox::minimum_image(p.y[j] - p.y[i], ly, hy);
    let dz = PeriodicBox::minimum_image(p.z[j] - p.z[i], lz, hz);
    let s2 = dx * dx + dy * dy + dz * dz;
    let reach = p.radius[i] + p.radius[j];
    let (normal, s) = if s2 > 0.0 {
        let s = s2.sqrt();
        let inv = 1.0 / s;
        ([dx * inv, dy * inv, dz * inv], s)
    } else {
        ([if p.id[i] < p.id[j] { 1.0 } else { -1.0 }, 0.0, 0.0], 0.0)
    };
    let normal_speed =
        (p.vx[i] - p.vx[j]) * normal[0] + (p.vy[i] - p.vy[j]) * normal[1] + (p.vz[i] - p.vz[j]) * normal[2];
    PairState { normal, overlap: reach - s, normal_speed }
}

struct PairOut<'a> {
    pair_i: &'a [u32],
    pair_j: &'a [u32],
    contact: &'a mut [u8],
    force: &'a mut [PairForce],
    /// Empty without friction.
    shear: &'a mut [[f64; 3]],
    torque: &'a mut [[f64; 3]],
    /// Empty without rolling resistance.
    roll: &'a mut [[f64; 3]],
    roll_torque: &'a mut [[f64; 3]],
}

/// `column` cut at `mid`, or two empty halves when it is empty (an absent column).
fn split_optional<T>(column: &mut [T], mid: usize) -> (&mut [T], &mut [T]) {
    if column.is_empty() {
        (&mut [], &mut [])
    } else {
        column.split_at_mut(mid)
    }
}

impl Split for PairOut<'_> {
    fn len(&self) -> usize {
        self.pair_i.len()
    }
    fn split_at(self, mid: usize) -> (Self, Self) {
        let (ia, ib) = self.pair_i.split_at(mid);
        let (ja, jb) = self.pair_j.split_at(mid);
        let (ca, cb) = self.contact.split_at_mut(mid);
        let (fa, fb) = self.force.split_at_mut(mid);
        let (sa, sb) = split_optional(self.shear, mid);
        let (ta, tb) = split_optional(self.torque, mid);
        let (ra, rb) = split_optional(self.roll, mid);
        let (qa, qb) = split_optional(self.roll_torque, mid);
        (
            Self { pair_i: ia, pair_j: ja, contact: ca, force: fa, shear: sa, torque: ta, roll: ra, roll_torque: qa },
            Self { pair_i: ib, pair_j: jb, contact: cb, force: fb, shear: sb, torque: tb, roll: rb, roll_torque: qb },
        )
    }
}

/// Evaluates every candidate pair: contact state bits shift by one evaluation, and
/// pairs in contact get their force. Pairs without force keep a stale value that the
/// integrator ignores (it reads only pairs with `HAS_FORCE`).
///
/// Velocities are held at half steps (see `integrate`), so the dashpot sees the
/// approach speed moved to the force's time level, v_n ≈ v_{n-1/2} + a_{n-1} dt/2, with
/// a_{n-1} from the previous contact force in the force columns. Without it the
/// restitution error is first order in dt; with it, second order.
///
/// A law whose force jumps at contact (square-force cohesion, a linear dashpot, JKR's
/// snap-in and let-go) has the jump weighted by the fraction of this kick's interval [t - dt/2, t + dt/2] that the
/// pair spends in contact, assuming the overlap moves linearly within it: the midpoint
/// rule for a step function. Without it a jump is felt for a whole step or not at all,
/// depending on where contact begins within a step, which moved the capture speed by
/// several percent at dt = t_c/70.
///
/// An adhesive law (JKR, `NormalLaw::ADHESIVE`) keeps a pair that was in contact
/// (`IN_CONTACT` of the last evaluation) in contact while its overlap stays above the
/// neck's edge, which may be negative; there it lets go, its jump weighted the same way.
///
/// With a tangential law (`T::ACTIVE`), pairs in contact also get a tangential force,
/// kept in `force` with the normal one, and `torque`'s n × F_t; pairs out of contact
/// have their tangential displacement reset. `list.tangential` must be set.
pub fn pair_forces<N: NormalLaw, C: Cohesion, T: Tangential>(
    law: &ContactLaw<N, C>,
    tangential: &T,
    bx: &PeriodicBox,
    p: &Particles,
    list: &mut NeighbourList,
    dt: f64,
) -> PairSummary {
    debug_assert_eq!(T::ACTIVE, list.tangential, "the list carries tangential state exactly when the law has it");
    debug_assert_eq!(T::ROLLING, list.rolling, "the list carries rolling state exactly when the law has it");
    debug_assert!(!T::ACTIVE || p.spins(), "a tangential law needs the spin columns");
    let half_dt = 0.5 * dt;
    let whole = PairOut {
        pair_i: &list.pair_i,
        pair_j: &list.pair_j,
        contact: &mut list.contact,
        force: &mut list.pair_force,
        shear: &mut list.shear,
        torque: &mut list.torque,
        roll: &mut list.roll,
        roll_torque: &mut list.roll_torque,
    };
    split_reduce(
        whole,
        Grain::Pair,
        &|offset, part: PairOut<'_>| {
            let mut summary = PairSummary::default();
            for k in 0..part.pair_i.len() {
                let (i, j) = (part.pair_i[k] as usize, part.pair_j[k] as usize);
                let pair = (offset + k) as u32;
                let out = Out {
                    contact: &mut part.contact[k],
                    force: &mut part.force[k],
                    shear: if T::ACTIVE { Some((&mut part.shear[k], &mut part.torque[k])) } else { None },
                    roll: if T::ROLLING { Some((&mut part.roll[k], &mut part.roll_torque[k])) } else { None },
                };
                let state = pair_state(p, bx, i, j);
                evaluate(law, tangential, p, i, Particle(j), state, dt, half_dt, pair, out, &mut summary);
            }
            summary
        },
        &PairSummary::merge,
    )
}

/// What a particle meets in a contact: another particle ([`Particle`]) or a wall
/// ([`crate::wall`]: infinite mass, at rest). The kernel reads the partner's motion
/// through it, so one response serves both.
pub(crate) trait Partner: Copy {
    /// R* and m* of the contact of particle `i` with this partner.
    fn effective(self, p: &Particles, i: usize) -> (f64, f64);
    /// The distance of touching (R_i + R_j; a wall's is R_i), the overlap's scale.
    fn reach(self, p: &Particles, i: usize) -> f64;
    /// The partner's velocity, acceleration at the last evaluation (F/m), surface spin
    /// R ω and spin ω.
    fn velocity(self, p: &Particles) -> [f64; 3];
    fn acceleration(self, p: &Particles) -> [f64; 3];
    fn surface_spin(self, p: &Particles) -> [f64; 3];
    fn spin(self, p: &Particles) -> [f64; 3];
}

/// The particle in slot `.0`.
#[derive(Clone, Copy)]
pub(crate) struct Particle(pub usize);

impl Partner for Particle {
    #[inline(always)]
    fn effective(self, p: &Particles, i: usize) -> (f64, f64) {
        (effective_radius(p.radius[i], p.radius[self.0]), effective_mass(p.inv_mass[i], p.inv_mass[self.0]))
    }
    #[inline(always)]
    fn reach(self, p: &Particles, i: usize) -> f64 {
        p.radius[i] + p.radius[self.0]
    }
    #[inline(always)]
    fn velocity(self, p: &Particles) -> [f64; 3] {
        [p.vx[self.0], p.vy[self.0], p.vz[self.0]]
    }
    #[inline(always)]
    fn acceleration(self, p: &Particles) -> [f64; 3] {
        let w = p.inv_mass[self.0];
        [p.fx[self.0] * w, p.fy[self.0] * w, p.fz[self.0] * w]
    }
    #[inline(always)]
    fn surface_spin(self, p: &Particles) -> [f64; 3] {
        let (j, r) = (self.0, p.radius[self.0]);
        [r * p.wx[j], r * p.wy[j], r * p.wz[j]]
    }
    #[inline(always)]
    fn spin(self, p: &Particles) -> [f64; 3] {
        [p.wx[self.0], p.wy[self.0], p.wz[self.0]]
    }
}

/// What one pair's evaluation writes.
pub(crate) struct Out<'a> {
    pub contact: &'a mut u8,
    pub force: &'a mut PairForce,
    /// The tangential displacement and n × F_t, with friction.
    pub shear: Option<(&'a mut [f64; 3], &'a mut [f64; 3])>,
    /// The rolling displacement and torque, with rolling resistance.
    pub roll: Option<(&'a mut [f64; 3], &'a mut [f64; 3])>,
}

/// One contact's evaluation, of particle `i` with `other` in geometry `state`: its
/// contact bits shift, its force (on `other`) when it has one, and the summary's maxima
/// and counts (`pair` is the index they report).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn evaluate<N: NormalLaw, C: Cohesion, T: Tangential, O: Partner>(
    law: &ContactLaw<N, C>,
    tangential: &T,
    p: &Particles,
    i: usize,
    other: O,
    state: PairState,
    dt: f64,
    half_dt: f64,
    pair: u32,
    out: Out<'_>,
    summary: &mut PairSummary,
) {
    let Out { contact, force, mut shear, mut roll } = out;
    let was = (*contact & IN_CONTACT) << 1;
    // An adhesive law's pair that was in contact holds its neck down to the edge
    // overlap (< 0); every other pair is in contact while it overlaps.
    let neck = if N::ADHESIVE && was != 0 { Some(law.normal.neck_edge(other.effective(p, i).0)) } else { None };
    let edge = neck.unwrap_or(0.0);
    let touching = state.overlap > edge;
    // A jump law also acts on a pair about to touch (or let go) within this kick's
    // interval, and an attraction across a gap on every pair within its range.
    // (Without a neck the edge is 0, and 0 - x is -x exactly.)
    let near = ContactLaw::<N, C>::JUMPS && state.overlap > edge - half_dt * state.normal_speed.abs();
    let attracted = C::ACROSS_GAP && state.overlap > -law.cohesion.range();
    let mut bits = 0;
    if touching || near || attracted {
        let (r_eff, m_eff) = other.effective(p, i);
        let n = state.normal;
        let wi = p.inv_mass[i];
        let aj = other.acceleration(p);
        let relative_accel =
            (p.fx[i] * wi - aj[0]) * n[0] + (p.fy[i] * wi - aj[1]) * n[1] + (p.fz[i] * wi - aj[2]) * n[2];
        let normal_speed = state.normal_speed + half_dt * relative_accel;
        let fn_ = if ContactLaw::<N, C>::JUMPS {
            let travel = dt * normal_speed.abs();
            let beyond_edge = if N::ADHESIVE { state.overlap - edge } else { state.overlap };
            let fraction =
                if travel > 0.0 { (0.5 + beyond_edge / travel).clamp(0.0, 1.0) } else { f64::from(u8::from(touching)) };
            law.stepped_force(state.overlap, normal_speed, r_eff, m_eff, fraction, neck)
        } else {
            law.normal_force(state.overlap, normal_speed, r_eff, m_eff)
        };
        let mut f = [fn_ * n[0], fn_ * n[1], fn_ * n[2]];
        if T::ACTIVE && touching {
            // The Coulomb and rolling limits scale the spring-dashpot's force: cohesion's
            // pull presses the contact as a load does, so it is added back to the net
            // (JKR's: twice the pull-off force, Marshall 2009).
            let mut load = if C::ACTIVE { fn_ + law.cohesion.force_in_contact(r_eff) } else { fn_ };
            if N::ADHESIVE {
                load += law.normal.adhesion_load(r_eff);
            }
            if let Some((shear, torque)) = shear.as_mut() {
                let a = law.normal.contact_radius(state.overlap, r_eff);
                let ft = tangential_force(tangential, p, i, other, n, load, a, r_eff, m_eff, dt, shear);
                // The force on j is the normal one less i's tangential force.
                f = [f[0] - ft[0], f[1] - ft[1], f[2] - ft[2]];
                **torque = cross(n, ft);
            }
            if let Some((roll, roll_torque)) = roll.as_mut() {
                **roll_torque = rolling_torque(tangential, p, i, other, n, load, r_eff, dt, roll);
            }
        }
        *force = PairForce { force: f, normal_speed };
        bits = HAS_FORCE;
        if touching {
            // The health check's measure: a root, a division and a compare per contact,
            // and contacts are rare at the paper's solid fraction (+0.15% instructions on
            // scenes/bench_w60.toml).
            let rate = dt * law.step_rate(state.overlap, r_eff, m_eff);
            if rate > summary.max_step_rate {
                summary.max_step_rate = rate;
                summary.max_step_rate_pair = pair;
            }
        }
    }
    if touching {
        let ratio = state.overlap / other.reach(p, i);
        if ratio > summary.max_overlap_ratio {
            summary.max_overlap_ratio = ratio;
            summary.max_overlap_pair = pair;
        }
        summary.contacts += 1;
        bits |= IN_CONTACT;
    }
    if !touching {
        // Out of contact the displacements are forgotten: a new contact starts unstrained.
        for (history, torque) in [shear, roll].into_iter().flatten() {
            *history = [0.0; 3];
            *torque = [0.0; 3];
        }
    }
    summary.changes += u32::from(((bits & IN_CONTACT) << 1) != was);
    *contact = was | bits;
}

/// The tangential force on i of a pair in contact (see [`Tangential::force`]) under the
/// normal load `load`: from the slip of i's contact point relative to j's,
/// v_i - v_j + (R_i ω_i + R_j ω_j) × n, without its normal part.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn tangential_force<T: Tangential, O: Partner>(
    tangential: &T,
    p: &Particles,
    i: usize,
    other: O,
    n: [f64; 3],
    load: f64,
    contact_radius: f64,
    r_eff: f64,
    m_eff: f64,
    dt: f64,
    shear: &mut [f64; 3],
) -> [f64; 3] {
    let ri = p.radius[i];
    let (sj, vj) = (other.surface_spin(p), other.velocity(p));
    let spin = [ri * p.wx[i] + sj[0], ri * p.wy[i] + sj[1], ri * p.wz[i] + sj[2]];
    let turn = cross(spin, n);
    let v = [p.vx[i] - vj[0] + turn[0], p.vy[i] - vj[1] + turn[1], p.vz[i] - vj[2] + turn[2]];
    let along = v[0] * n[0] + v[1] * n[1] + v[2] * n[2];
    let slip = [v[0] - along * n[0], v[1] - along * n[1], v[2] - along * n[2]];
    tangential.force(shear, n, slip, load, contact_radius, r_eff, m_eff, dt)
}

/// The rolling torque on i of a pair in contact, R* n × F_r (see
/// [`Tangential::rolling_force`]), from the rolling velocity R* (ω_i - ω_j) × n under the
/// normal load `load`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn rolling_torque<T: Tangential, O: Partner>(
    tangential: &T,
    p: &Particles,
    i: usize,
    other: O,
    n: [f64; 3],
    load: f64,
    r_eff: f64,
    dt: f64,
    roll: &mut [f64; 3],
) -> [f64; 3] {
    let wj = other.spin(p);
    let relative = [p.wx[i] - wj[0], p.wy[i] - wj[1], p.wz[i] - wj[2]];
    let rolling = cross(relative, n).map(|c| r_eff * c);
    let fr = tangential.rolling_force(roll, n, rolling, load, dt);
    cross(n, fr).map(|c| r_eff * c)
}

/// a × b.
#[inline(always)]
#[must_use]
pub fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// True when a pair's contact began at the last evaluation.
#[inline]
#[must_use]
pub fn contact_began(state: u8) -> bool {
    state & (IN_CONTACT | WAS_IN_CONTACT) == IN_CONTACT
}

/// True when a pair's contact ended at the last evaluation.
#[inline]
#[must_use]
pub fn contact_ended(state: u8) -> bool {
    state & (IN_CONTACT | WAS_IN_CONTACT) == WAS_IN_CONTACT
}
