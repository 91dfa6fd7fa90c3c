//! Contact laws, composed from a normal spring-dashpot part, a cohesion part and,
//! for grains with friction, a tangential part (`friction`). A law is a small `Copy` parameter struct plus pure functions;
//! the pair loop (`crate::pair`) is generic over [`ContactLaw`], so a run without
//! cohesion compiles no cohesion term.

pub mod cohesion;
pub mod damping;
pub mod friction;
pub mod hertz;
pub mod jkr;
pub mod law;
pub mod linear;

pub use cohesion::{Cohesion, NoCohesion, SquareForce, VanDerWaals};
pub use damping::DampingCalibration;
pub use friction::{
    Coulomb, Friction, Frictionless, LinearShear, Mindlin, NoRolling, Rolling, RollingConstant, RollingSds,
    RollingSpec, ShearStiffness, Tangential,
};
pub use hertz::Hertz;
pub use jkr::{Jkr, Separation};
pub use law::{CohesionSpec, Law, NormalLawSpec};
pub use linear::LinearSpringDashpot;

/// The repulsive part of a normal contact law: spring plus dashpot.
pub trait NormalLaw: Copy + Send + Sync {
    /// Repulsive normal force magnitude [N] (negative = net pull from the dashpot) at
    /// `overlap` > 0 [m] and approach speed `normal_speed` [m/s] (positive when closing),
    /// for a pair of effective radius `radius_eff` [m] and effective mass `mass_eff` [kg].
    fn force(&self, overlap: f64, normal_speed: f64, radius_eff: f64, mass_eff: f64) -> f64;

    /// Whether the force jumps at first contact (a dashpot that does not vanish at
    /// zero overlap).
    const JUMPS: bool;

    /// The force's limit as the overlap goes to 0+ [N]: the jump at contact.
    fn onset_jump(&self, normal_speed: f64, radius_eff: f64, mass_eff: f64) -> f64;

    /// Potential energy stored in the spring [J] at `overlap` > 0.
    fn elastic_energy(&self, overlap: f64, radius_eff: f64) -> f64;

    /// Duration of an elastic (undamped, cohesionless) head-on collision at impact
    /// speed `speed` [s].
    fn elastic_collision_time(&self, speed: f64, radius_eff: f64, mass_eff: f64) -> f64;

    /// Largest overlap of an elastic (undamped, cohesionless) head-on collision at impact
    /// speed `speed` [m].
    fn elastic_max_overlap(&self, speed: f64, radius_eff: f64, mass_eff: f64) -> f64;

    /// ω + γ [1/s] at `overlap` > 0: the contact's local angular frequency
    /// ω = √(k_t/m*), k_t = ∂F/∂δ, plus its damping rate γ = c/m*, c = ∂F/∂v_n.
    ///
    /// It is how fast the contact changes the pair's relative motion, so dt·(ω + γ) is the
    /// step measured in the contact's own time: the kick-drift integrator follows a contact
    /// while it is well below 1 and creates energy beyond about 2 (an undamped linear
    /// spring is unstable for ω dt > 2).
    fn step_rate(&self, overlap: f64, radius_eff: f64, mass_eff: f64) -> f64;

    /// Whether the law has its adhesion built in (JKR): a pair that touched then holds its
    /// contact (a neck) down to the overlap [`NormalLaw::neck_edge`] < 0, lets go there with
    /// the jump [`NormalLaw::let_go_jump`], and presses its Coulomb limit with
    /// [`NormalLaw::adhesion_load`]. `false` compiles all of it out of the pair loop.
    const ADHESIVE: bool = false;

    /// The overlap down to which a formed contact holds [m] (<= 0).
    #[inline(always)]
    fn neck_edge(&self, _radius_eff: f64) -> f64 {
        0.0
    }

    /// The force's limit as a held contact's overlap falls to [`NormalLaw::neck_edge`] [N]:
    /// the jump as it lets go.
    #[inline(always)]
    fn let_go_jump(&self, _normal_speed: f64, _radius_eff: f64, _mass_eff: f64) -> f64 {
        0.0
    }

    /// The pull the Coulomb limit adds to the net normal force [N].
    #[inline(always)]
    fn adhesion_load(&self, _radius_eff: f64) -> f64 {
        0.0
    }

    /// The contact radius a [m] at `overlap` (in contact): √(R* δ) for Hertz's geometry,
    /// what Mindlin's k_t = 8 G* a takes.
    #[inline(always)]
    fn contact_radius(&self, overlap: f64, radius_eff: f64) -> f64 {
        (radius_eff * overlap).sqrt()
    }
}

/// A complete normal law: spring-dashpot `N` plus cohesion `C`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactLaw<N, C> {
    pub normal: N,
    pub cohesion: C,
}

impl<N: NormalLaw, C: Cohesion> ContactLaw<N, C> {
    /// Whether the net force jumps at first contact.
    pub const JUMPS: bool = N::JUMPS || C::ACTIVE;

    /// The force to apply for a kick interval of which the fraction `fraction` is spent
    /// in contact: the continuous part (in contact, or the attraction across the gap
    /// where `overlap` <= 0), plus `fraction` of the jump at contact. `neck` is the
    /// held contact's edge (see [`NormalLaw::neck_edge`]) for an adhesive law's pair that
    /// was in contact: then the contact reaches down to that overlap and the jump is the
    /// let-go's; `None` otherwise.
    #[inline(always)]
    pub fn stepped_force(
        &self,
        overlap: f64,
        normal_speed: f64,
        radius_eff: f64,
        mass_eff: f64,
        fraction: f64,
        neck: Option<f64>,
    ) -> f64 {
        let (edge, mut jump) = match neck {
            Some(edge) if N::ADHESIVE => (edge, self.normal.let_go_jump(normal_speed, radius_eff, mass_eff)),
            _ => (0.0, self.normal.onset_jump(normal_speed, radius_eff, mass_eff)),
        };
        if C::ACTIVE {
            jump -= self.cohesion.onset_jump(radius_eff);
        }
        let continuous = if overlap > edge {
            self.normal_force(overlap, normal_speed, radius_eff, mass_eff) - jump
        } else if C::ACROSS_GAP {
            -self.cohesion.force_across_gap(-overlap, radius_eff)
        } else {
            0.0
        };
        continuous + fraction * jump
    }

    /// Net repulsive normal force [N] while in contact (`overlap` > 0).
    ///
    /// F_i = -[K(δ) δ + η(δ) v_n - F_c] n with n from i to j (physics.md §3.2, §4.2).
    #[inline(always)]
    pub fn normal_force(&self, overlap: f64, normal_speed: f64, radius_eff: f64, mass_eff: f64) -> f64 {
        let mut f = self.normal.force(overlap, normal_speed, radius_eff, mass_eff);
        if C::ACTIVE {
            f -= self.cohesion.force_in_contact(radius_eff);
        }
        f
    }

    /// ω + γ of the spring-dashpot at `overlap` (see [`NormalLaw::step_rate`]); both
    /// cohesion laws are constant in contact, so they add nothing.
    #[inline(always)]
    pub fn step_rate(&self, overlap: f64, radius_eff: f64, mass_eff: f64) -> f64 {
        self.normal.step_rate(overlap, radius_eff, mass_eff)
    }

    /// How far beyond touching a contact of effective radius `radius_eff` can interact
    /// [m]: the cohesion's range across a gap, or a held neck's length.
    #[inline]
    pub fn beyond_contact(&self, radius_eff: f64) -> f64 {
        let range = self.cohesion.range();
        if N::ADHESIVE {
            range.max(-self.normal.neck_edge(radius_eff))
        } else {
            range
        }
    }

    /// Largest centre distance at which a pair of radii `ri`, `rj` can interact [m].
    #[inline]
    pub fn reach(&self, ri: f64, rj: f64) -> f64 {
        ri + rj + self.beyond_contact(effective_radius(ri, rj))
    }
}

/// Effective radius R* = R_i R_j / (R_i + R_j) (physics.md §3.1).
#[inline(always)]
#[must_use]
pub fn effective_radius(ri: f64, rj: f64) -> f64 {
    ri * rj / (ri + rj)
}

/// Effective mass m* = 1 / (1/m_i + 1/m_j), from inverse masses.
#[inline(always)]
#[must_use]
pub fn effective_mass(inv_mi: f64, inv_mj: f64) -> f64 {
    1.0 / (inv_mi + inv_mj)
}
