//! The registry of contact laws: every law a scene can ask for, as one enum of
//! monomorphised [`ContactLaw`]s. The hot pair loop is reached through [`with_law!`],
//! which matches once per call into the generic kernel; the cold queries (reach, step
//! rate, elastic overlap and collision time, spring force and energy) are methods.
//!
//! A new normal law is its own file (a [`NormalLaw`]), a variant of [`NormalLawSpec`],
//! its variants here (with and without cohesion) and their arms in [`with_law!`].

use super::{
    ContactLaw, DampingCalibration, Hertz, Jkr, LinearSpringDashpot, NoCohesion, NormalLaw, Separation, SquareForce,
    VanDerWaals,
};

/// The normal law and its parameters, as a scene gives them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum NormalLawSpec {
    /// Hertz spring, δ^{1/4} dashpot.
    Hertz { youngs_modulus: f64, poisson_ratio: f64, damping: DampingCalibration },
    /// Linear spring-dashpot with stiffness [N/m].
    Linear { stiffness: f64 },
}

impl NormalLawSpec {
    /// Duration of an elastic (undamped, cohesionless) head-on collision at `speed`
    /// [s] for a pair of effective radius `radius_eff` and mass `mass_eff`.
    #[must_use]
    pub fn elastic_collision_time(&self, speed: f64, radius_eff: f64, mass_eff: f64) -> f64 {
        match *self {
            Self::Hertz { youngs_modulus, poisson_ratio, .. } => {
                Hertz::same_material(youngs_modulus, poisson_ratio, 0.0)
                    .elastic_collision_time(speed, radius_eff, mass_eff)
            }
            Self::Linear { stiffness } => LinearSpringDashpot { stiffness, damping_ratio: 0.0 }
                .elastic_collision_time(speed, radius_eff, mass_eff),
        }
    }
}

/// The cohesion law and its parameters, as a scene gives them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CohesionSpec {
    /// Constant attraction [N] while in contact (the paper's).
    SquareForce { force: f64 },
    /// MFiX's van der Waals attraction, across gaps up to its outer cut-off.
    VanDerWaals(VanDerWaals),
    /// JKR adhesion of surface energy γ [J/m²] (with a Hertz contact only): the normal
    /// law becomes [`Jkr`], whose neck lets go at `separation`.
    Jkr { surface_energy: f64, separation: Separation },
}

impl CohesionSpec {
    /// The largest attraction [N] a pair of effective radius `radius_eff` feels (in
    /// contact): what the Bond number compares with the weight.
    #[must_use]
    pub fn peak_force(&self, radius_eff: f64) -> f64 {
        use super::Cohesion;
        match self {
            Self::SquareForce { force } => *force,
            Self::VanDerWaals(vdw) => vdw.force_in_contact(radius_eff),
            // F_po = 3π γ R*, the pull-off force.
            Self::Jkr { surface_energy, .. } => 3.0 * std::f64::consts::PI * surface_energy * radius_eff,
        }
    }

    /// The gap across which it attracts [m] (0: in contact only; JKR's neck, held into
    /// negative overlap, is in contact).
    #[must_use]
    pub fn range(&self) -> f64 {
        match self {
            Self::SquareForce { .. } | Self::Jkr { .. } => 0.0,
            Self::VanDerWaals(vdw) => vdw.outer_cutoff,
        }
    }

    /// The square-force F_c [N], for the results that hold for that law alone (the
    /// capture-speed formula, the paper's Eq. 1).
    #[must_use]
    pub fn square_force(&self) -> Option<f64> {
        match self {
            Self::SquareForce { force } => Some(*force),
            Self::VanDerWaals(_) | Self::Jkr { .. } => None,
        }
    }
}

/// The contact law of a run, monomorphised per combination a scene can ask for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Law {
    Hertz(ContactLaw<Hertz, NoCohesion>),
    HertzCohesive(ContactLaw<Hertz, SquareForce>),
    Linear(ContactLaw<LinearSpringDashpot, NoCohesion>),
    LinearCohesive(ContactLaw<LinearSpringDashpot, SquareForce>),
    HertzVanDerWaals(ContactLaw<Hertz, VanDerWaals>),
    LinearVanDerWaals(ContactLaw<LinearSpringDashpot, VanDerWaals>),
    /// JKR: its adhesion is in the normal law (see `jkr`), so no separate cohesion.
    Jkr(ContactLaw<Jkr, NoCohesion>),
}

/// `with_law!(law, l => expr)`: evaluates `expr` with `l` bound to the law's concrete
/// [`ContactLaw`] (by reference when `law` is a reference), one match per call, so the
/// generic kernel in `expr` is compiled once per law with nothing absent in it.
#[macro_export]
macro_rules! with_law {
    ($law:expr, $l:ident => $body:expr) => {
        match $law {
            $crate::contact::Law::Hertz($l) => $body,
            $crate::contact::Law::HertzCohesive($l) => $body,
            $crate::contact::Law::Linear($l) => $body,
            $crate::contact::Law::LinearCohesive($l) => $body,
            $crate::contact::Law::HertzVanDerWaals($l) => $body,
            $crate::contact::Law::LinearVanDerWaals($l) => $body,
            $crate::contact::Law::Jkr($l) => $body,
        }
    };
}

impl Law {
    /// The law of `spec` with restitution `restitution` and cohesion `cohesion`, if any.
    /// A zero cohesion force is kept as cohesion (the scene asked for it), so its cost
    /// can be measured.
    ///
    /// # Panics
    ///
    /// For JKR with a linear contact, which the scene refuses (JKR is a Hertz contact's
    /// adhesion: `cohesion.model`).
    #[must_use]
    pub fn new(spec: NormalLawSpec, restitution: f64, cohesion: Option<CohesionSpec>) -> Self {
        match spec {
            NormalLawSpec::Hertz { youngs_modulus, poisson_ratio, damping } => {
                let normal = Hertz::same_material(youngs_modulus, poisson_ratio, damping.alpha(restitution));
                match cohesion {
                    None => Self::Hertz(ContactLaw { normal, cohesion: NoCohesion }),
                    Some(CohesionSpec::SquareForce { force }) => {
                        Self::HertzCohesive(ContactLaw { normal, cohesion: SquareForce { force } })
                    }
                    Some(CohesionSpec::VanDerWaals(cohesion)) => {
                        Self::HertzVanDerWaals(ContactLaw { normal, cohesion })
                    }
                    Some(CohesionSpec::Jkr { surface_energy, separation }) => {
                        let normal = Jkr { work: 2.0 * surface_energy, separation, ..Jkr::from_hertz(normal) };
                        Self::Jkr(ContactLaw { normal, cohesion: NoCohesion })
                    }
                }
            }
            NormalLawSpec::Linear { stiffness } => {
                let normal =
                    LinearSpringDashpot { stiffness, damping_ratio: super::damping::log_decrement_ratio(restitution) };
                match cohesion {
                    None => Self::Linear(ContactLaw { normal, cohesion: NoCohesion }),
                    Some(CohesionSpec::SquareForce { force }) => {
                        Self::LinearCohesive(ContactLaw { normal, cohesion: SquareForce { force } })
                    }
                    Some(CohesionSpec::VanDerWaals(cohesion)) => {
                        Self::LinearVanDerWaals(ContactLaw { normal, cohesion })
                    }
                    Some(CohesionSpec::Jkr { .. }) => {
                        panic!(
                            "JKR needs a Hertz contact (contact.model = \"hertz\"); the scene refuses it with linear"
                        )
                    }
                }
            }
        }
    }

    /// Largest centre distance at which two particles of radius `radius` interact [m].
    #[must_use]
    pub fn reach(&self, radius: f64) -> f64 {
        with_law!(self, l => l.reach(radius, radius))
    }

    /// How far beyond touching a contact of effective radius at most `radius_eff` can
    /// interact [m] (the cohesion's range, or a JKR neck's length, which grows with R*).
    #[must_use]
    pub fn beyond_contact(&self, radius_eff: f64) -> f64 {
        with_law!(self, l => l.beyond_contact(radius_eff))
    }

    /// The gap across which the law attracts a pair that is not in contact [m].
    #[must_use]
    pub fn gap_range(&self) -> f64 {
        use super::Cohesion;
        with_law!(self, l => l.cohesion.range())
    }

    /// ω + γ [1/s] of a contact at `overlap` (see [`NormalLaw::step_rate`]).
    #[must_use]
    pub fn step_rate(&self, overlap: f64, radius_eff: f64, mass_eff: f64) -> f64 {
        with_law!(self, l => l.step_rate(overlap, radius_eff, mass_eff))
    }

    /// Largest overlap of an elastic head-on collision at `speed` [m].
    #[must_use]
    pub fn elastic_max_overlap(&self, speed: f64, radius_eff: f64, mass_eff: f64) -> f64 {
        with_law!(self, l => l.normal.elastic_max_overlap(speed, radius_eff, mass_eff))
    }

    /// The spring's force at `overlap` with no approach speed [N] (no cohesion).
    #[must_use]
    pub fn spring_force(&self, overlap: f64, radius_eff: f64, mass_eff: f64) -> f64 {
        with_law!(self, l => l.normal.force(overlap, 0.0, radius_eff, mass_eff))
    }

    /// Energy stored in the spring at `overlap` [J].
    #[must_use]
    pub fn elastic_energy(&self, overlap: f64, radius_eff: f64) -> f64 {
        with_law!(self, l => l.normal.elastic_energy(overlap, radius_eff))
    }
}
