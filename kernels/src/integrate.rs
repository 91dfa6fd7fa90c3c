//! Symplectic (semi-implicit) Euler: v += a dt, then x += v dt, then wrap.
//!
//! Kick-then-drift is leapfrog with velocities at half steps: symplectic, one force
//! evaluation per step, and it needs no stored previous acceleration, so the state to
//! checkpoint is just positions and velocities.
//!
//! The kick is split in two passes to keep memory traffic low, since at solid fraction
//! 0.01 the step is bound by streaming the columns: `contact_kick` visits only the
//! particles that have candidate pairs (gathering their force and kicking them), and
//! `drift` streams every particle once (uniform kick from gravity, drift, wrap, and the
//! displacement for the skin trigger).

use crate::fork_join::{split_reduce, Grain, Split};
use crate::neighbours::{NeighbourList, HAS_FORCE};
use crate::{Particles, PeriodicBox};

/// The columns a contact kick writes, from slot `base` on, and the slots with pairs
/// that fall in them.
struct Kicked<'a> {
    touched: &'a [u32],
    base: usize,
    f: [&'a mut [f64]; 3],
    v: [&'a mut [f64]; 3],
    /// Angular velocity; empty without friction.
    w: [&'a mut [f64]; 3],
}

impl Split for Kicked<'_> {
    fn len(&self) -> usize {
        self.touched.len()
    }
    fn split_at(self, mid: usize) -> (Self, Self) {
        // `touched` is ascending, so its first `mid` slots all lie before this cut.
        let cut = self.touched[mid] as usize - self.base;
        let (ta, tb) = self.touched.split_at(mid);
        let [fx, fy, fz] = self.f.map(|c| c.split_at_mut(cut));
        let [vx, vy, vz] = self.v.map(|c| c.split_at_mut(cut));
        let [wx, wy, wz] = self.w.map(|c| if c.is_empty() { (c, &mut [][..]) } else { c.split_at_mut(cut) });
        (
            Self { touched: ta, base: self.base, f: [fx.0, fy.0, fz.0], v: [vx.0, vy.0, vz.0], w: [wx.0, wy.0, wz.0] },
            Self {
                touched: tb,
                base: self.base + cut,
                f: [fx.1, fy.1, fz.1],
                v: [vx.1, vy.1, vz.1],
                w: [wx.1, wy.1, wz.1],
            },
        )
    }
}

/// For every particle with candidate pairs: sets its force to the sum of its contact
/// forces (in the order of its partners' ids, so the sum does not depend on storage
/// order) and kicks its velocity by f dt / m. Particles with no candidate pair keep the
/// zero force the rebuild gave them.
///
/// With friction (the list carries `torque`), it also sums each particle's torque
/// R (n × F_t), and with rolling resistance the rolling couples, in the same order, and
/// kicks its spin by T dt / I, I = (2/5) m R² for a solid sphere.
pub fn contact_kick(p: &mut Particles, list: &NeighbourList, dt: f64) {
    match (list.tangential, list.rolling) {
        (false, _) => contact_kick_with::<false, false>(p, list, dt),
        (true, false) => contact_kick_with::<true, false>(p, list, dt),
        (true, true) => contact_kick_with::<true, true>(p, list, dt),
    }
}

fn contact_kick_with<const SPIN: bool, const ROLL: bool>(p: &mut Particles, list: &NeighbourList, dt: f64) {
    let whole = Kicked {
        touched: &list.touched,
        base: 0,
        f: [&mut p.fx, &mut p.fy, &mut p.fz],
        v: [&mut p.vx, &mut p.vy, &mut p.vz],
        w: [&mut p.wx, &mut p.wy, &mut p.wz],
    };
    let (inv_mass, radius) = (&p.inv_mass, &p.radius);
    split_reduce(
        whole,
        Grain::Pair,
        &|_, part: Kicked<'_>| {
            let Kicked { touched, base, f: [fx, fy, fz], v: [vx, vy, vz], w: [wx, wy, wz] } = part;
            for &slot in touched {
                let slot = slot as usize;
                let (first, last) = (list.ref_start[slot] as usize, list.ref_start[slot + 1] as usize);
                let mut sum = [0.0f64; 3];
                // Σ n × F_t (each times this grain's R below) and Σ rolling couples.
                let mut turning = [0.0f64; 3];
                let mut couple = [0.0f64; 3];
                for &r in &list.refs[first..last] {
                    let pair = (r >> 1) as usize;
                    if list.contact[pair] & HAS_FORCE != 0 {
                        // The side by the sign bit, not a branch: in agglomerated states
                        // it is unpredictable. The i side adds the negated force, the
                        // same bits as subtracting it (a - b is a + (-b)).
                        let flip = u64::from(r & 1 == 0) << 63;
                        let g = list.pair_force[pair].force.map(|c| f64::from_bits(c.to_bits() ^ flip));
                        sum = [sum[0] + g[0], sum[1] + g[1], sum[2] + g[2]];
                        if SPIN {
                            // Both sides turn the same way about n × F_t (see `pair`).
                            let c = list.torque[pair];
                            turning = [turning[0] + c[0], turning[1] + c[1], turning[2] + c[2]];
                        }
                        if ROLL {
                            // The rolling couple: +R* n × F_r on i, its negation on j.
                            let q = list.roll_torque[pair].map(|c| f64::from_bits(c.to_bits() ^ flip ^ (1 << 63)));
                            couple = [couple[0] + q[0], couple[1] + q[1], couple[2] + q[2]];
                        }
                    }
                }
                let w = inv_mass[slot] * dt;
                let k = slot - base;
                fx[k] = sum[0];
                fy[k] = sum[1];
                fz[k] = sum[2];
                vx[k] += sum[0] * w;
                vy[k] += sum[1] * w;
                vz[k] += sum[2] * w;
                if SPIN {
                    // T dt / I = (R Σ n × F_t + Σ rolling couples) dt / ((2/5) m R²).
                    let r = radius[slot];
                    let moment = [0, 1, 2].map(|a| r * turning[a] + couple[a]);
                    let spin_kick = 2.5 * inv_mass[slot] * dt / (r * r);
                    wx[k] += moment[0] * spin_kick;
                    wy[k] += moment[1] * spin_kick;
                    wz[k] += moment[2] * spin_kick;
                }
            }
        },
        &|(), ()| (),
    );
}

/// What a drift pass saw.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Drift {
    /// Some particle has moved more than the trigger distance since the last rebuild.
    pub beyond_trigger: bool,
    /// Some position is NaN or infinite.
    pub non_finite: bool,
}

impl Drift {
    /// Either pass's flags (an exact OR, so the same for any split).
    #[must_use]
    pub fn merge(a: Self, b: Self) -> Self {
        Self { beyond_trigger: a.beyond_trigger | b.beyond_trigger, non_finite: a.non_finite | b.non_finite }
    }
}

struct Moving<'a> {
    x: [&'a mut [f64]; 3],
    v: [&'a mut [f64]; 3],
}

impl Split for Moving<'_> {
    fn len(&self) -> usize {
        self.x[0].len()
    }
    fn split_at(self, mid: usize) -> (Self, Self) {
        let [x, y, z] = self.x.map(|c| c.split_at_mut(mid));
        let [vx, vy, vz] = self.v.map(|c| c.split_at_mut(mid));
        (Self { x: [x.0, y.0, z.0], v: [vx.0, vy.0, vz.0] }, Self { x: [x.1, y.1, z.1], v: [vx.1, vy.1, vz.1] })
    }
}

/// Kicks every particle by `gravity` when `GRAVITY` is set and by its own held gas
/// acceleration (`ax`, `ay`, `az`) when `EXTERNAL` is set, drifts it by `dt`, wraps it
/// into `bx`, and reports whether any particle is now farther than `trigger` [m] from
/// where it was at the last rebuild.
pub fn drift<const GRAVITY: bool, const EXTERNAL: bool>(
    p: &mut Particles,
    list: &NeighbourList,
    bx: &PeriodicBox,
    dt: f64,
    gravity: [f64; 3],
    trigger: f64,
) -> Drift {
    drift_bounded::<GRAVITY, EXTERNAL>(p, list, bx, dt, gravity, trigger, f64::INFINITY).0
}

/// [`drift`], also reporting whether any particle is now faster than `speed_bound`
/// [m/s] (multi-rate stepping's check on the sub-stepped particles; an infinite bound
/// compiles the check out).
#[allow(clippy::too_many_arguments)]
pub fn drift_bounded<const GRAVITY: bool, const EXTERNAL: bool>(
    p: &mut Particles,
    list: &NeighbourList,
    bx: &PeriodicBox,
    dt: f64,
    gravity: [f64; 3],
    trigger: f64,
    speed_bound: f64,
) -> (Drift, bool) {
    let whole = Moving { x: [&mut p.x, &mut p.y, &mut p.z], v: [&mut p.vx, &mut p.vy, &mut p.vz] };
    let external = [&p.ax[..], &p.ay[..], &p.az[..]];
    let squares = (trigger * trigger, speed_bound * speed_bound);
    split_reduce(
        whole,
        Grain::Stream,
        &|offset, part: Moving<'_>| {
            let span = offset..offset + part.len();
            let reference = [&list.ref_x[span.clone()], &list.ref_y[span.clone()], &list.ref_z[span.clone()]];
            let kick = if EXTERNAL { external.map(|c| &c[span.clone()]) } else { [&[][..]; 3] };
            let gravity_kick = gravity.map(|a| a * dt);
            if speed_bound < f64::INFINITY {
                drift_leaf::<GRAVITY, EXTERNAL, true>(part, reference, kick, bx, dt, gravity_kick, squares)
            } else {
                drift_leaf::<GRAVITY, EXTERNAL, false>(part, reference, kick, bx, dt, gravity_kick, squares)
            }
        },
        &|a: (Drift, bool), b: (Drift, bool)| (Drift::merge(a.0, b.0), a.1 | b.1),
    )
}

/// One leaf of `drift`; its own function so that profiles show it by name.
#[inline(never)]
fn drift_leaf<const GRAVITY: bool, const EXTERNAL: bool, const BOUNDED: bool>(
    part: Moving<'_>,
    reference: [&[f32]; 3],
    external: [&[f64]; 3],
    bx: &PeriodicBox,
    dt: f64,
    gravity_kick: [f64; 3],
    (trigger_sq, bound_sq): (f64, f64),
) -> (Drift, bool) {
    let Moving { x: [x, y, z], v: [vx, vy, vz] } = part;
    // Every slice re-cut to one length, so the loop runs without bounds checks.
    let len = x.len();
    let (y, z, vx, vy, vz) = (&mut y[..len], &mut z[..len], &mut vx[..len], &mut vy[..len], &mut vz[..len]);
    let (ref_x, ref_y, ref_z) = (&reference[0][..len], &reference[1][..len], &reference[2][..len]);
    let external = if EXTERNAL { external.map(|c| &c[..len]) } else { external };
    let [lx, ly, lz] = bx.length;
    let [hx, hy, hz] = bx.half;
    // Integer OR reductions vectorise (a float max or sum would be a serial chain).
    let (mut beyond, mut non_finite, mut fast) = (0u64, 0u64, 0u64);
    for k in 0..len {
        if GRAVITY {
            vx[k] += gravity_kick[0];
            vy[k] += gravity_kick[1];
            vz[k] += gravity_kick[2];
        }
        if EXTERNAL {
            vx[k] += external[0][k] * dt;
            vy[k] += external[1][k] * dt;
            vz[k] += external[2][k] * dt;
        }
        let px = PeriodicBox::wrap(x[k] + vx[k] * dt, lx);
        let py = PeriodicBox::wrap(y[k] + vy[k] * dt, ly);
        let pz = PeriodicBox::wrap(z[k] + vz[k] * dt, lz);
        x[k] = px;
        y[k] = py;
        z[k] = pz;
        let dx = PeriodicBox::minimum_image(px - f64::from(ref_x[k]), lx, hx);
        let dy = PeriodicBox::minimum_image(py - f64::from(ref_y[k]), ly, hy);
        let dz = PeriodicBox::minimum_image(pz - f64::from(ref_z[k]), lz, hz);
        let d2 = dx * dx + dy * dy + dz * dz;
        beyond |= u64::from(d2 > trigger_sq);
        non_finite |= u64::from(!(d2 < f64::INFINITY));
        if BOUNDED {
            let v2 = vx[k] * vx[k] + vy[k] * vy[k] + vz[k] * vz[k];
            fast |= u64::from(!(v2 <= bound_sq));
        }
    }
    (Drift { beyond_trigger: beyond != 0, non_finite: non_finite != 0 }, fast != 0)
}
