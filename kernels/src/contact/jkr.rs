//! JKR adhesive elastic contact (Johnson, Kendall & Roberts, Proc. R. Soc. A 324, 1971;
//! LAMMPS `pair granular` `jkr`), with the Hertz law's δ^{1/4}-type dashpot taken at the
//! contact radius.
//!
//! With E* and R* as for Hertz and the work of adhesion w = 2γ (γ the surface energy), a
//! contact of radius a carries F = 4 E* a³/(3 R*) - √(8π w E* a³) at the overlap
//! δ = a²/R* - √(2π w a / E*). Landmarks (a_0³ = 9π w R*²/(2 E*), the radius at zero load,
//! F_po = (3/2)π w R* = 3π γ R* the pull-off force):
//!
//! - snap-in at δ = 0 on approach: a_s³ = (4/9) a_0³, F = -8/9 F_po (the force jumps there);
//! - the force minimum (pull-off under load control): a³ = a_0³/4, F = -F_po;
//! - the neck's end (pull-off under displacement control, where dδ/da = 0; Thornton &
//!   Ning, Powder Technol. 99, 1998): a³ = a_0³/36, F = -5/9 F_po, at
//!   δ_c = -(3/4) (π² w² R* / E*²)^{1/3}.
//!
//! A pair that touched keeps its neck while the overlap stays above the separation
//! point (δ_c, or the force minimum's overlap for `separation = "pull_off"`, as LAMMPS
//! lets go), then the force drops to zero: the hysteresis that dissipates
//! [`Jkr::hysteresis_energy`] per collision even without a dashpot.
//!
//! JKR is a [`NormalLaw`] with its adhesion built in, not a [`super::Cohesion`]: its pull
//! depends on the contact radius, i.e. on the overlap, not on the radii alone as the
//! `Cohesion` trait's constant in-contact force does, and the neck's hysteresis is state
//! of the normal contact (the pair kernel's contact bit). So it pairs with
//! [`super::NoCohesion`] and answers the neck's questions through the `NormalLaw` hooks
//! (`ADHESIVE`, `neck_edge`, `let_go_jump`, `adhesion_load`, `contact_radius`).

use super::hertz::HERTZ_TIME_CONSTANT;
use super::NormalLaw;
use std::f64::consts::PI;

/// Where a held neck lets go.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Separation {
    /// At the end of the stable neck, dδ/da = 0 (F = -5/9 F_po; Thornton & Ning 1998).
    NeckEnd,
    /// At the force minimum, F = -F_po (LAMMPS `pair granular` `jkr`).
    PullOff,
}

/// a_let-go / a_0: 36^{-1/3} at the neck's end (a³ = a_0³/36), 4^{-1/3} at the force
/// minimum (a³ = a_0³/4).
const NECK_END_RADIUS: f64 = 0.302_853_432_138_689_94;
const PULL_OFF_RADIUS: f64 = 0.629_960_524_947_436_58;

/// JKR normal law with a dashpot η(a) = α √(m* (4/3) E* a).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Jkr {
    /// E* = [(1-ν_i²)/E_i + (1-ν_j²)/E_j]^{-1} [Pa].
    pub modulus_eff: f64,
    /// Work of adhesion w = 2γ [J/m²].
    pub work: f64,
    /// Dimensionless damping α (see `damping`), as the Hertz law's.
    pub alpha: f64,
    pub separation: Separation,
}

impl Jkr {
    /// Same material on both sides (E* = E / (2 (1 - ν²))) with surface energy
    /// `surface_energy` γ [J/m²].
    #[must_use]
    pub fn same_material(
        youngs_modulus: f64,
        poisson_ratio: f64,
        surface_energy: f64,
        alpha: f64,
        separation: Separation,
    ) -> Self {
        Self {
            modulus_eff: youngs_modulus / (2.0 * (1.0 - poisson_ratio * poisson_ratio)),
            work: 2.0 * surface_energy,
            alpha,
            separation,
        }
    }

    /// The JKR law of `hertz`'s material and damping (w = 0 until set).
    #[must_use]
    pub fn from_hertz(hertz: super::Hertz) -> Self {
        Self { modulus_eff: hertz.modulus_eff, work: 0.0, alpha: hertz.alpha, separation: Separation::NeckEnd }
    }

    /// Pull-off force F_po = (3/2) π w R* [N].
    #[inline(always)]
    #[must_use]
    pub fn pull_off_force(&self, radius_eff: f64) -> f64 {
        1.5 * PI * self.work * radius_eff
    }

    /// Contact radius at zero load a_0 = (9π w R*² / (2 E*))^{1/3} [m].
    #[must_use]
    pub fn zero_load_radius(&self, radius_eff: f64) -> f64 {
        (4.5 * PI * self.work * radius_eff * radius_eff / self.modulus_eff).cbrt()
    }

    /// Contact radius at snap-in, where δ(a) = 0: a_s = (2π w R*² / E*)^{1/3} [m].
    #[inline(always)]
    #[must_use]
    pub fn snap_in_radius(&self, radius_eff: f64) -> f64 {
        (2.0 * PI * self.work * radius_eff * radius_eff / self.modulus_eff).cbrt()
    }

    /// Contact radius at which a held neck lets go [m].
    #[inline(always)]
    #[must_use]
    pub fn let_go_radius(&self, radius_eff: f64) -> f64 {
        let factor = match self.separation {
            Separation::NeckEnd => NECK_END_RADIUS,
            Separation::PullOff => PULL_OFF_RADIUS,
        };
        factor * self.zero_load_radius(radius_eff)
    }

    /// δ(a) = a²/R* - √(2π w a / E*) [m].
    #[inline(always)]
    #[must_use]
    pub fn overlap_at(&self, a: f64, radius_eff: f64) -> f64 {
        a * a / radius_eff - (2.0 * PI * self.work * a / self.modulus_eff).sqrt()
    }

    /// The elastic (undamped) force F(a) = 4 E* a³/(3 R*) - √(8π w E* a³) [N].
    #[inline(always)]
    #[must_use]
    pub fn elastic_force_at(&self, a: f64, radius_eff: f64) -> f64 {
        let a3 = a * a * a;
        4.0 * self.modulus_eff * a3 / (3.0 * radius_eff) - (8.0 * PI * self.work * self.modulus_eff * a3).sqrt()
    }

    /// The dashpot coefficient at contact radius `a`: η = α √(m* (4/3) E* a) [N s/m]. With
    /// a = √(R* δ) it is the Hertz law's η₀ δ^{1/4}, η₀ = α √(m* K_h).
    #[inline(always)]
    fn dashpot(&self, a: f64, mass_eff: f64) -> f64 {
        self.alpha * (mass_eff * (4.0 / 3.0) * self.modulus_eff * a).sqrt()
    }

    /// The stable-branch contact radius a(δ) [m]: the largest root of δ(a) = `overlap`,
    /// by Newton's method.
    ///
    /// Newton starts from a_0 = √(R* max(δ, 0)) + a_s, which is above that root: with
    /// b = √(2π w / E*), a_s^{3/2} = b R*, so for a ≥ a_s, b R* √a ≤ a_s a and
    /// a² - b R* √a ≥ a (a - a_s) ≥ R* max(δ, 0), i.e. δ(a_0) ≥ δ; and δ'(a) = 2a/R* -
    /// b/(2√a) > 0 there. δ(a) is convex (δ'' = 2/R* + b/(4 a^{3/2}) > 0), so from a point
    /// where δ(a) - δ ≥ 0 and δ' > 0 each Newton step stays above the largest root and
    /// descends to it monotonically: the loop stops when a step no longer lowers a (round-off).
    /// Below the neck's end (no root) it stops near the neck's end radius.
    #[inline(always)]
    #[must_use]
    pub fn contact_radius_at(&self, overlap: f64, radius_eff: f64) -> f64 {
        let b = (2.0 * PI * self.work / self.modulus_eff).sqrt();
        let inv_r = 1.0 / radius_eff;
        let mut a = (radius_eff * overlap.max(0.0)).sqrt() + self.snap_in_radius(radius_eff);
        for _ in 0..100 {
            let root = a.sqrt();
            let excess = a * a * inv_r - b * root - overlap;
            let slope = 2.0 * a * inv_r - 0.5 * b / root;
            let next = a - excess / slope;
            if !(next < a) {
                break;
            }
            a = next;
        }
        a
    }

    /// The law's force at contact radius `a` and approach speed `normal_speed` [N].
    #[inline(always)]
    fn force_at(&self, a: f64, normal_speed: f64, radius_eff: f64, mass_eff: f64) -> f64 {
        self.elastic_force_at(a, radius_eff) + self.dashpot(a, mass_eff) * normal_speed
    }

    /// The elastic energy along the stable branch, U(a) = ∫ F dδ from snap-in (a_s) to a
    /// [J]: with F δ'(a) integrated in closed form,
    /// U(a) = 8 E* a⁵/(15 R*²) - (2/(3 R*)) √(8π w E*) a^{7/2} + π w a², less U(a_s).
    #[must_use]
    pub fn branch_energy(&self, a: f64, radius_eff: f64) -> f64 {
        let u = |a: f64| {
            8.0 * self.modulus_eff * a.powi(5) / (15.0 * radius_eff * radius_eff)
                - 2.0 / (3.0 * radius_eff) * (8.0 * PI * self.work * self.modulus_eff).sqrt() * a.powf(3.5)
                + PI * self.work * a * a
        };
        u(a) - u(self.snap_in_radius(radius_eff))
    }

    /// Energy an undamped collision loses to the neck [J]: the work against the pull from
    /// δ = 0 to the separation point, U(a_let-go) - U(a_s) (the snap-in does no work).
    #[must_use]
    pub fn hysteresis_energy(&self, radius_eff: f64) -> f64 {
        self.branch_energy(self.let_go_radius(radius_eff), radius_eff)
    }

    /// The Hertz law of the same material and damping: what JKR tends to as w -> 0.
    #[must_use]
    pub fn hertz(&self) -> super::Hertz {
        super::Hertz { modulus_eff: self.modulus_eff, alpha: self.alpha }
    }
}

impl NormalLaw for Jkr {
    /// F(a(δ)) + η(a) v_n, for δ above the separation point.
    #[inline(always)]
    fn force(&self, overlap: f64, normal_speed: f64, radius_eff: f64, mass_eff: f64) -> f64 {
        let a = self.contact_radius_at(overlap, radius_eff);
        self.force_at(a, normal_speed, radius_eff, mass_eff)
    }

    const JUMPS: bool = true;

    /// The snap-in: F(a_s) + η(a_s) v_n, F(a_s) = -8/9 F_po.
    #[inline(always)]
    fn onset_jump(&self, normal_speed: f64, radius_eff: f64, mass_eff: f64) -> f64 {
        self.force_at(self.snap_in_radius(radius_eff), normal_speed, radius_eff, mass_eff)
    }

    /// Cohesionless, JKR is Hertz: the energy of the Hertz spring. The adhesive branch's
    /// energy is [`Jkr::branch_energy`].
    fn elastic_energy(&self, overlap: f64, radius_eff: f64) -> f64 {
        self.hertz().elastic_energy(overlap, radius_eff)
    }

    fn elastic_collision_time(&self, speed: f64, radius_eff: f64, mass_eff: f64) -> f64 {
        HERTZ_TIME_CONSTANT * (mass_eff / self.hertz().stiffness(radius_eff)).powf(0.4) * speed.powf(-0.2)
    }

    fn elastic_max_overlap(&self, speed: f64, radius_eff: f64, mass_eff: f64) -> f64 {
        self.hertz().max_overlap(speed, radius_eff, mass_eff)
    }

    /// The Hertz law's ω + γ at the same contact radius: ω from the contact stiffness
    /// 2 E* a (Hertz's ∂F/∂δ = (3/2) K_h δ^{1/2} = 2 E* a), γ = η(a)/m*. JKR's tangent
    /// stiffness is 2 E* a · 3(2x - 1)/(6x - 1), x = (a/a_0)^{3/2}: at most 2 E* a while
    /// x > 1/3, negative below x = 1/2 and unbounded as a neck nears its end (x = 1/6),
    /// where it lets go within a step (the jump is stepped like the snap-in's), so that
    /// singular stretch is not a step the integrator must resolve.
    #[inline(always)]
    fn step_rate(&self, overlap: f64, radius_eff: f64, mass_eff: f64) -> f64 {
        let a = self.contact_radius_at(overlap, radius_eff);
        (1.5f64.sqrt() + self.alpha) * ((4.0 / 3.0) * self.modulus_eff * a / mass_eff).sqrt()
    }

    const ADHESIVE: bool = true;

    /// The separation point δ(a_let-go) < 0.
    #[inline(always)]
    fn neck_edge(&self, radius_eff: f64) -> f64 {
        self.overlap_at(self.let_go_radius(radius_eff), radius_eff)
    }

    /// F(a_let-go) + η(a_let-go) v_n: -5/9 F_po (neck end) or -F_po (pull-off), plus the
    /// dashpot.
    #[inline(always)]
    fn let_go_jump(&self, normal_speed: f64, radius_eff: f64, mass_eff: f64) -> f64 {
        self.force_at(self.let_go_radius(radius_eff), normal_speed, radius_eff, mass_eff)
    }

    /// Marshall (J. Comput. Phys. 228, 2009): the Coulomb limit is μ |F_n + 2 F_po|.
    #[inline(always)]
    fn adhesion_load(&self, radius_eff: f64) -> f64 {
        2.0 * self.pull_off_force(radius_eff)
    }

    #[inline(always)]
    fn contact_radius(&self, overlap: f64, radius_eff: f64) -> f64 {
        self.contact_radius_at(overlap, radius_eff)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's grains (d = 69 µm, E = 10 MPa, ν = 0.22), γ = 4.2 mJ/m² (F_po ≈ 680 nN).
    fn law(separation: Separation) -> (Jkr, f64, f64) {
        let d = 69e-6;
        let m = 2500.0 * PI / 6.0 * d * d * d;
        (Jkr::same_material(1e7, 0.22, 4.2e-3, 0.0, separation), d / 4.0, m / 2.0)
    }

    #[test]
    fn the_radius_constants_are_the_landmarks() {
        assert!((NECK_END_RADIUS.powi(3) * 36.0 - 1.0).abs() < 1e-15);
        assert!((PULL_OFF_RADIUS.powi(3) * 4.0 - 1.0).abs() < 1e-15);
    }

    #[test]
    fn landmarks_snap_in_minimum_and_neck_end() {
        let (jkr, r, m) = law(Separation::NeckEnd);
        let f_po = jkr.pull_off_force(r);
        assert!((f_po / (3.0 * PI * 4.2e-3 * r) - 1.0).abs() < 1e-15);
        // Snap-in: δ = 0, F = -8/9 F_po.
        let snap = jkr.onset_jump(0.0, r, m);
        assert!((snap / f_po + 8.0 / 9.0).abs() < 1e-14, "{}", snap / f_po);
        assert!(jkr.overlap_at(jkr.snap_in_radius(r), r).abs() < 1e-15 * r);
        let just_in = jkr.force(1e-6 * jkr.neck_edge(r).abs(), 0.0, r, m);
        assert!((just_in / f_po + 8.0 / 9.0).abs() < 1e-3, "{}", just_in / f_po);
        // The minimum: -F_po at a³ = a_0³/4, and nothing on the branch pulls harder.
        let a0 = jkr.zero_load_radius(r);
        let a_min = PULL_OFF_RADIUS * a0;
        assert!((jkr.elastic_force_at(a_min, r) / f_po + 1.0).abs() < 1e-14);
        let edge = jkr.neck_edge(r);
        for k in 1..1000 {
            let delta = edge + (k as f64 / 1000.0) * (0.5 * a0 * a0 / r - edge);
            assert!(jkr.force(delta, 0.0, r, m) >= -f_po * (1.0 + 1e-12), "{delta}");
        }
        let at_min = jkr.force(jkr.overlap_at(a_min, r), 0.0, r, m);
        assert!((at_min / f_po + 1.0).abs() < 1e-12, "{}", at_min / f_po);
        // The neck's end: δ_c = -(3/4)(π² w² R*/E*²)^{1/3}, F = -5/9 F_po, dδ/da = 0.
        let w = jkr.work;
        let delta_c = -0.75 * (PI * PI * w * w * r / (jkr.modulus_eff * jkr.modulus_eff)).cbrt();
        assert!((edge / delta_c - 1.0).abs() < 1e-14, "{edge} vs {delta_c}");
        let letgo = jkr.let_go_jump(0.0, r, m);
        assert!((letgo / f_po + 5.0 / 9.0).abs() < 1e-14, "{}", letgo / f_po);
        let a_c = jkr.let_go_radius(r);
        let h = 1e-6 * a_c;
        let slope = (jkr.overlap_at(a_c + h, r) - jkr.overlap_at(a_c - h, r)) / (2.0 * h);
        assert!(slope.abs() < 1e-9, "dδ/da = {slope} at the neck's end");
        // Just inside the neck's end the branch's force is -5/9 F_po (F ≈ F_c + C √(δ - δ_c)).
        let inside = jkr.force(edge * (1.0 - 1e-12), 0.0, r, m);
        assert!((inside / f_po + 5.0 / 9.0).abs() < 1e-4, "{}", inside / f_po);
    }

    #[test]
    fn pull_off_separation_lets_go_at_the_force_minimum() {
        let (jkr, r, m) = law(Separation::PullOff);
        let f_po = jkr.pull_off_force(r);
        assert!((jkr.let_go_jump(0.0, r, m) / f_po + 1.0).abs() < 1e-14);
        let (neck_end, ..) = law(Separation::NeckEnd);
        // LAMMPS' pull-off distance: a = (9π γ R*²/(4 E*))^{1/3}, δ = a²/R* - 2√(π γ a/E*).
        let gamma = 4.2e-3;
        let a = (9.0 * PI * gamma * r * r / (4.0 * jkr.modulus_eff)).cbrt();
        let lammps = a * a / r - 2.0 * (PI * gamma * a / jkr.modulus_eff).sqrt();
        assert!((jkr.neck_edge(r) / lammps - 1.0).abs() < 1e-13, "{} vs {lammps}", jkr.neck_edge(r));
        assert!(neck_end.neck_edge(r) < jkr.neck_edge(r) && jkr.neck_edge(r) < 0.0);
    }

    #[test]
    fn newton_finds_the_stable_root_of_the_overlap_relation() {
        let (jkr, r, _) = law(Separation::NeckEnd);
        let a0 = jkr.zero_load_radius(r);
        let a_c = jkr.let_go_radius(r);
        for k in 0..=200 {
            // Radii from just above the neck's end to 30 a_0 (deep loading).
            let a = a_c * (1.0 + 1e-3) + (k as f64 / 200.0).powi(2) * 30.0 * a0;
            let found = jkr.contact_radius_at(jkr.overlap_at(a, r), r);
            assert!((found / a - 1.0).abs() < 1e-12, "a = {a}: found {found}");
        }
    }

    /// γ -> 0 is Hertz: at γ = 0 to round-off, and converging as γ falls.
    #[test]
    fn zero_surface_energy_is_hertz() {
        let (mut jkr, r, m) = law(Separation::NeckEnd);
        jkr.alpha = 0.02;
        let hertz = jkr.hertz();
        let zero = Jkr { work: 0.0, ..jkr };
        for &delta in &[1e-9, 3e-8, 1e-6, 5e-6] {
            for v in [0.0, 0.3, -0.2] {
                let (f, want) = (zero.force(delta, v, r, m), hertz.force(delta, v, r, m));
                assert!((f - want).abs() <= 1e-14 * want.abs(), "{delta} {v}: {f} vs {want}");
                let rate = (zero.step_rate(delta, r, m), hertz.step_rate(delta, r, m));
                assert!((rate.0 / rate.1 - 1.0).abs() < 1e-14);
            }
            assert!((zero.contact_radius(delta, r) / hertz.contact_radius(delta, r) - 1.0).abs() < 1e-15);
        }
        assert_eq!(zero.onset_jump(0.3, r, m), 0.0);
        let mut previous = f64::INFINITY;
        for gamma in [1e-3, 1e-5, 1e-7, 1e-9] {
            let small = Jkr { work: 2.0 * gamma, ..jkr };
            let delta = 1e-6;
            let gap = (small.force(delta, 0.1, r, m) / hertz.force(delta, 0.1, r, m) - 1.0).abs();
            assert!(gap < previous, "{gamma}: {gap}");
            previous = gap;
        }
        assert!(previous < 1e-5, "{previous}");
    }

    /// The closed-form branch energy against the trapezoidal integral of F dδ along a.
    #[test]
    fn branch_energy_is_the_integral_of_the_force() {
        let (jkr, r, _) = law(Separation::NeckEnd);
        let (a_s, a_c) = (jkr.snap_in_radius(r), jkr.let_go_radius(r));
        let n = 200_000;
        let mut integral = 0.0;
        for k in 0..n {
            let (a1, a2) = (a_c + (a_s - a_c) * k as f64 / n as f64, a_c + (a_s - a_c) * (k + 1) as f64 / n as f64);
            let f = 0.5 * (jkr.elastic_force_at(a1, r) + jkr.elastic_force_at(a2, r));
            integral += f * (jkr.overlap_at(a2, r) - jkr.overlap_at(a1, r));
        }
        // ∫ from a_c to a_s of F dδ is U(a_s) - U(a_c) = -hysteresis.
        let loss = jkr.hysteresis_energy(r);
        assert!(loss > 0.0);
        assert!((integral / -loss - 1.0).abs() < 1e-8, "{integral} vs {loss}");
    }

    #[test]
    fn step_rate_is_the_hertz_rate_at_the_contact_radius() {
        let (mut jkr, r, m) = law(Separation::NeckEnd);
        jkr.alpha = 0.3;
        let edge = jkr.neck_edge(r);
        for &delta in &[0.9 * edge, 0.0, 1e-8, 1e-6] {
            let a = jkr.contact_radius(delta, r);
            let hertz_at_a = jkr.hertz().step_rate(a * a / r, r, m);
            assert!((jkr.step_rate(delta, r, m) / hertz_at_a - 1.0).abs() < 1e-13);
            assert!(jkr.step_rate(delta, r, m).is_finite());
        }
    }
}
