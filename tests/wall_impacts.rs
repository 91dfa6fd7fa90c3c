//! Oblique impacts of a sphere with a rigid wall: Chung & Ooi (Granular Matter 13, 2011,
//! 643-656) tests 5 (no initial spin) and 6 (a spinning sphere), in Maw, Barber &
//! Fawcett's normalised form (Wear 38, 1976, 101-114; J. Lubr. Technol. 103, 1981, 74-80)
//! as Thornton, Cummins & Cleary use it (Powder Technol. 210, 2011, 189-197).
//!
//! The contact point's tangential velocity before (v_c) and after (v_c') the impact,
//! v_c = v_x + R ω_z for a floor y = 0 met along n = -y, is normalised by the normal
//! approach speed v_n and by the ratio of the contact's tangential to normal compliance,
//! 2(1-ν)/(2-ν) (Mindlin's k_t = 8 G* a against Hertz's incremental k_n = 2 E* a, a the
//! contact radius, for the same material: 4 G*/E* = 2(1-ν)/(2-ν)):
//!
//!   Ψ1 = 2(1-ν)/(μ(2-ν)) v_c/v_n,   Ψ2 = 2(1-ν)/(μ(2-ν)) v_c'/v_n
//!
//! (the sign: both along the incident tangential direction, so that a contact point
//! whose tangential motion is reversed by the spring's recoil has Ψ2 < 0; at e = 1 the
//! normal rebound speed equals v_n, so Thornton's V_nr or V_ni makes no difference).
//! Maw et al.'s χ = (1-ν)/(2-ν) (1 + 1/K²), K² = I/(mR²) = 2/5 for a solid sphere:
//! χ = 7/2 (1-ν)/(2-ν) (1.5337 for ν = 0.22). In gross sliding, from touch to
//! separation, the tangential impulse is μ J_n = μ (1+e) m v_n, which changes the
//! contact point's velocity by μ (1+e) v_n (1 + mR²/I) = 7 μ v_n at e = 1, so
//!
//!   Ψ2 = Ψ1 - 2(1-ν)/(μ(2-ν)) 7μ = Ψ1 - 4χ.
//!
//! The reference is the same contact law (Hertz normal spring, Mindlin's no-slip spring
//! in displacement form F_t = -k_t(δ) ξ with the Coulomb cap |F_t| <= μ F_n, no damping)
//! for a rigid sphere of mass m and I = (2/5) m R² on a rigid plane, integrated here by
//! RK4 at h = 1e-10 s (1/100 of riser's step), and checked converged by halving h. The
//! tangential problem sees only the contact point's velocity (its rate of change is
//! F_t/m (1 + mR²/I) whatever the split between v_x and ω), so tests 5 and 6 at the same
//! Ψ1 give the same Ψ2. The paper's grains: d = 69 µm, 2500 kg/m³, E = 10 MPa, ν = 0.22,
//! μ = 0.3, v_n = 2 cm/s, riser's dt = 1e-8 s.

mod common;

use common::{lammps_client, scratch_dir};
use riser::scene::Scene;
use riser::Simulation;
use riser_kernels::contact::hertz::HERTZ_TIME_CONSTANT;
use riser_kernels::Particles;

const D: f64 = 69e-6;
const R: f64 = 0.5 * D;
const DENSITY: f64 = 2500.0;
const YOUNGS_MODULUS: f64 = 1e7;
const NU: f64 = 0.22;
const MU: f64 = 0.3;
const VN: f64 = 0.02;
const DT: f64 = 1e-8;
/// The reference's RK4 step [s].
const H: f64 = 1e-10;

/// The incident angles: Ψ1 from the sticking range through partial slip to gross
/// sliding (4χ = 6.13).
const PSI1: [f64; 13] = [0.1, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 12.0];

fn mass() -> f64 {
    DENSITY * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3)
}

fn inertia() -> f64 {
    0.4 * mass() * R * R
}

/// 2(1-ν)/(μ(2-ν)): Ψ per v_c/v_n.
fn psi_scale() -> f64 {
    2.0 * (1.0 - NU) / (MU * (2.0 - NU))
}

/// Maw et al.'s χ = (1-ν)/(2-ν) (1 + mR²/I).
fn chi() -> f64 {
    (1.0 - NU) / (2.0 - NU) * (1.0 + mass() * R * R / inertia())
}

/// E* = E/(2(1-ν²)) and G* = G/(2(2-ν)), G = E/(2(1+ν)): the particle against a wall
/// of its own material (LAMMPS `fix wall/gran granular hertz/material`, `mindlin NULL`).
fn moduli() -> (f64, f64) {
    let e_star = YOUNGS_MODULUS / (2.0 * (1.0 - NU * NU));
    let g = YOUNGS_MODULUS / (2.0 * (1.0 + NU));
    (e_star, g / (2.0 * (2.0 - NU)))
}

/// The Ψ1 from which the contact slides from touch to separation. While it slides the
/// contact point's Ψ falls as Ψ1 - 2χ j, j = J_n(t)/(m v_n) rising from 0 to 2, and ξ on
/// the cap c = μ E* δ/(6 G*) moves at c' = μ E* δ'/(6 G*), δ' = v_n (1 - j): it stays on
/// the cap while the slip would carry it further, Ψ >= 2/3 (1 - j) in Ψ's units. At
/// j = 0 that is Ψ1 >= 2/3 (slip from first touch), and the tightest is j = 2:
/// Ψ1 >= 4χ - 2/3.
fn gross_sliding_onset() -> f64 {
    4.0 * chi() - 2.0 / 3.0
}

/// The centre's tangential velocity and spin of test 5 (no spin) or test 6 (the centre
/// moving back at -v_c, the spin carrying the contact point forward by 2 v_c) at Ψ1.
fn incident(psi1: f64, spinning: bool) -> (f64, f64) {
    let vc = psi1 * VN / psi_scale();
    if spinning {
        (-vc, 2.0 * vc / R)
    } else {
        (vc, 0.0)
    }
}

/// What an impact left: the centre's velocity and spin after it, the time in contact,
/// and whether the contact slid (|F_t| = μ F_n) at every step of it.
#[derive(Clone, Copy, Debug)]
struct Rebound {
    vx: f64,
    vy: f64,
    wz: f64,
    contact_time: f64,
    slid_throughout: bool,
}

impl Rebound {
    fn psi2(&self) -> f64 {
        psi_scale() * (self.vx + R * self.wz) / VN
    }
}

fn scene(dt: f64) -> Scene {
    let text = format!(
        "format = 1\n[particles]\ndiameter = \"69 um\"\ndensity = 2500.0\ncount = 1\n[box]\n\
         size = [\"6 d\", \"6 d\", \"6 d\"]\n[contact]\nmodel = \"hertz\"\nrestitution = 1.0\n\
         youngs_modulus = {YOUNGS_MODULUS:e}\npoisson_ratio = {NU}\n[friction]\nmodel = \"mindlin\"\n\
         coefficient = {MU}\n[walls]\naxes = [\"y\"]\n[time]\ndt = {dt:e}\nduration = 1.0\n"
    );
    Scene::parse(&text).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

/// riser's impact on the floor y = 0 at (v_x, -v_n) spinning at ω_z, from a gap of a few
/// steps' travel.
fn riser_impact(vx: f64, wz: f64, dt: f64) -> Rebound {
    let mut p = Particles::with_capacity(1);
    p.push(0, [3.0 * D, R + 5.0 * VN * dt, 3.0 * D], [vx, -VN, 0.0], R, mass());
    p.enable_spin();
    p.wz[0] = wz;
    let mut sim = Simulation::from_particles(scene(dt), p).unwrap();
    let (mut steps_in_contact, mut slid_throughout) = (0u64, true);
    for _ in 0..10_000_000 {
        let (vx0, vy0) = (sim.particles().vx[0], sim.particles().vy[0]);
        sim.step().unwrap();
        let p = sim.particles();
        let (dvx, dvy) = (p.vx[0] - vx0, p.vy[0] - vy0);
        if dvy != 0.0 {
            // The step's wall force, F dt/m: sliding when the tangential part is μ times
            // the normal one, to the rounding of the velocity differences.
            let rounding = 4.0 * f64::EPSILON * (vx0.abs() + vy0.abs());
            slid_throughout &= dvx.abs() >= MU * dvy.abs() * (1.0 - 1e-9) - rounding;
        }
        if p.y[0] < R {
            steps_in_contact += 1;
        } else if p.vy[0] > 0.0 {
            assert_eq!(p.vz[0], 0.0, "the impact stays in the x-y plane");
            return Rebound {
                vx: p.vx[0],
                vy: p.vy[0],
                wz: p.wz[0],
                contact_time: steps_in_contact as f64 * dt,
                slid_throughout,
            };
        }
    }
    panic!("no rebound");
}

/// The reference: the same law for a rigid sphere on a rigid plane, integrated by RK4
/// at step `h` from first touch (δ = 0, δ' = v_n) to separation.
///
/// State: overlap δ, its rate δ', tangential displacement ξ, v_x, ω_z. With
/// F_n = (4/3) E* √R δ^{3/2}, k_t = 8 G* √(R δ), F_t = -k_t ξ on the sphere along x:
/// δ'' = -F_n/m, v_x' = F_t/m, ω_z' = R F_t / I (torque R n × F_t, n = -y), and the
/// contact point's slip s = v_x + R ω_z. The Coulomb cap on ξ is
/// c = μ F_n/k_t = μ E* δ/(6 G*): while |ξ| < c the contact sticks, ξ' = s; on the cap
/// (ξ = σ c) it slides with ξ riding the cap, ξ' = σ c', as long as the free motion would
/// leave it (σ s >= c'), and sticks again (ξ' = s) when not.
fn reference_impact(vx: f64, wz: f64, h: f64) -> Rebound {
    let (e_star, g_star) = (moduli().0, moduli().1);
    let (m, inertia) = (mass(), inertia());
    let k_n = 4.0 / 3.0 * e_star * R.sqrt();
    let cap_per_overlap = MU * e_star / (6.0 * g_star);
    let cap = |delta: f64| cap_per_overlap * delta.max(0.0);
    // Returns the rates and whether the contact slides at this state.
    let rates = |y: [f64; 5]| -> ([f64; 5], bool) {
        let [delta, rate, xi, vx, wz] = y;
        if delta <= 0.0 {
            return ([rate, 0.0, 0.0, 0.0, 0.0], false);
        }
        let c = cap(delta);
        let xi_c = xi.clamp(-c, c);
        let f_n = k_n * delta * delta.sqrt();
        let f_t = -8.0 * g_star * (R * delta).sqrt() * xi_c;
        let s = vx + R * wz;
        let sigma = if xi != 0.0 { xi.signum() } else { s.signum() };
        let dc = cap_per_overlap * rate;
        // On the cap to rounding: RK4 carries ξ = σ c along with δ to the last bits.
        let sliding = xi.abs() >= c * (1.0 - 1e-12) && sigma * s >= dc;
        let dxi = if sliding { sigma * dc } else { s };
        ([rate, -f_n / m, dxi, f_t / m, R * f_t / inertia], sliding)
    };
    let mut y = [0.0, VN, 0.0, vx, wz];
    let mut t = 0.0;
    let mut slid_throughout = true;
    loop {
        let (k1, sliding) = rates(y);
        if y[0] > 0.0 {
            slid_throughout &= sliding;
        }
        let add = |y: [f64; 5], k: [f64; 5], f: f64| std::array::from_fn::<f64, 5, _>(|a| y[a] + f * k[a]);
        let k2 = rates(add(y, k1, 0.5 * h)).0;
        let k3 = rates(add(y, k2, 0.5 * h)).0;
        let k4 = rates(add(y, k3, h)).0;
        let before = y;
        y = std::array::from_fn(|a| y[a] + h / 6.0 * (k1[a] + 2.0 * k2[a] + 2.0 * k3[a] + k4[a]));
        let c = cap(y[0]);
        y[2] = y[2].clamp(-c, c);
        t += h;
        if y[0] <= 0.0 && t > h {
            // Separated within this step: the time of δ = 0 by linear interpolation.
            let exit = t - h + h * before[0] / (before[0] - y[0]);
            return Rebound { vx: y[3], vy: -y[1], wz: y[4], contact_time: exit, slid_throughout };
        }
        assert!(t < 1e-3, "no separation");
    }
}

/// Ψ2 of riser and the reference, test 5 and 6, at every Ψ1: riser within 1e-3 of the
/// reference, spins within 1e-3 v_n/R, contact times within 1e-3 (plus a step), the
/// normal rebound at v_n. Prints Chung & Ooi's curves: Ψ2, the tangential restitution
/// -v_c'/v_c and R ω'/v_n against the incident angle.
#[test]
fn oblique_wall_impacts_follow_the_reference_solution_at_every_angle() {
    let mut worst = 0.0f64;
    for spinning in [false, true] {
        eprintln!(
            "test {}: Psi1, angle atan(v_x/v_n) [deg] | Psi2 riser, reference | e_t riser, reference | R w'/v_n riser, \
             reference | contact time riser, reference [s]",
            if spinning { 6 } else { 5 }
        );
        for psi1 in PSI1 {
            let (vx, wz) = incident(psi1, spinning);
            let ours = riser_impact(vx, wz, DT);
            let exact = reference_impact(vx, wz, H);
            let vc = vx + R * wz;
            let et = |r: &Rebound| -(r.vx + R * r.wz) / vc;
            eprintln!(
                "{psi1:>6.2} {:>7.3} | {:+.6} {:+.6} | {:+.6} {:+.6} | {:+.6} {:+.6} | {:.6e} {:.6e}",
                (vx / VN).atan().to_degrees(),
                ours.psi2(),
                exact.psi2(),
                et(&ours),
                et(&exact),
                R * ours.wz / VN,
                R * exact.wz / VN,
                ours.contact_time,
                exact.contact_time
            );
            worst = worst.max((ours.psi2() - exact.psi2()).abs());
            assert!((ours.psi2() - exact.psi2()).abs() < 1e-3, "Ψ1 = {psi1}: Ψ2 {} vs {}", ours.psi2(), exact.psi2());
            assert!((R * (ours.wz - exact.wz)).abs() < 1e-3 * VN, "Ψ1 = {psi1}: ω' {} vs {}", ours.wz, exact.wz);
            assert!((ours.vy / exact.vy - 1.0).abs() < 1e-4, "Ψ1 = {psi1}: v_n' {} vs {}", ours.vy, exact.vy);
            assert!(
                (ours.contact_time - exact.contact_time).abs() < 1e-3 * exact.contact_time + DT,
                "Ψ1 = {psi1}: contact time {} vs {}",
                ours.contact_time,
                exact.contact_time
            );
        }
    }
    eprintln!("largest |Psi2 riser - reference| = {worst:.3e}");
}

/// The reference is converged (halving h moves Ψ2 by less than 1e-6 and the spin by
/// less than 1e-6 v_n/R), rebounds at v_n after Hertz's contact time, meets Maw et al.'s gross-sliding limit Ψ2 = Ψ1 - 4χ to 1e-6
/// wherever it slides throughout, which it does exactly from Ψ1 = 4χ - 2/3 on (see
/// [`gross_sliding_onset`]), and gives tests 5 and 6 the same Ψ2.
#[test]
fn the_reference_is_converged_and_meets_maws_limits() {
    let four_chi = 4.0 * chi();
    eprintln!("chi = {:.6}, 4 chi = {four_chi:.6}", chi());
    let mut sliding_cases = 0;
    for psi1 in PSI1 {
        let (vx, wz) = incident(psi1, false);
        let fine = reference_impact(vx, wz, 0.5 * H);
        let coarse = reference_impact(vx, wz, H);
        eprintln!(
            "Psi1 {psi1:>6.2}: Psi2 {:+.9} (h) {:+.9} (h/2), slid throughout: {}",
            coarse.psi2(),
            fine.psi2(),
            fine.slid_throughout
        );
        assert!((coarse.psi2() - fine.psi2()).abs() < 1e-6, "Ψ1 = {psi1}: {} vs {}", coarse.psi2(), fine.psi2());
        assert!((R * (coarse.wz - fine.wz)).abs() < 1e-6 * VN);
        assert!((fine.vy / VN - 1.0).abs() < 1e-9, "elastic: v_n' = {}", fine.vy);
        // The normal problem is Hertz's, whatever the friction: t_c = C_T (m/K_h)^{2/5}
        // v_n^{-1/5}, C_T = 2 (2/5) B(2/5, 1/2) (5/4)^{2/5} (Johnson 1985).
        let k_h = 4.0 / 3.0 * moduli().0 * R.sqrt();
        let hertz_time = HERTZ_TIME_CONSTANT * (mass() / k_h).powf(0.4) * VN.powf(-0.2);
        assert!(
            (fine.contact_time / hertz_time - 1.0).abs() < 1e-6,
            "t_c {} vs Hertz's {hertz_time}",
            fine.contact_time
        );
        let spun = reference_impact(incident(psi1, true).0, incident(psi1, true).1, H);
        assert!(
            (spun.psi2() - coarse.psi2()).abs() < 1e-9,
            "Ψ1 = {psi1}: test 6 {} vs test 5 {}",
            spun.psi2(),
            coarse.psi2()
        );
        if fine.slid_throughout {
            sliding_cases += 1;
            let limit = psi1 - four_chi;
            assert!((fine.psi2() - limit).abs() < 1e-6, "Ψ1 = {psi1}: Ψ2 {} vs Ψ1 - 4χ = {limit}", fine.psi2());
        }
        assert_eq!(fine.slid_throughout, psi1 >= gross_sliding_onset(), "Ψ1 = {psi1}");
    }
    assert!(sliding_cases >= 2, "gross sliding at {sliding_cases} angles");
}

/// riser in gross sliding: it slides at every step exactly from Ψ1 = 4χ - 2/3 on, and
/// there meets the rigid-body result Ψ2 = Ψ1 - 4χ to 1e-6; tests 5 and 6 give the same
/// Ψ2 to 1e-6 at every Ψ1.
#[test]
fn riser_meets_the_gross_sliding_limit_and_tests_5_and_6_agree() {
    let mut sliding_cases = 0;
    for psi1 in PSI1 {
        let (vx, wz) = incident(psi1, false);
        let plain = riser_impact(vx, wz, DT);
        let (vx, wz) = incident(psi1, true);
        let spun = riser_impact(vx, wz, DT);
        eprintln!(
            "Psi1 {psi1:>6.2}: Psi2 test 5 {:+.9}, test 6 {:+.9}, Psi1 - 4 chi {:+.9}, slid throughout: {}, v_n'/v_n - 1 = {:.2e}",
            plain.psi2(),
            spun.psi2(),
            psi1 - 4.0 * chi(),
            plain.slid_throughout,
            plain.vy / VN - 1.0
        );
        assert!(
            (plain.psi2() - spun.psi2()).abs() < 1e-6,
            "Ψ1 = {psi1}: test 5 {} vs test 6 {}",
            plain.psi2(),
            spun.psi2()
        );
        assert_eq!(plain.slid_throughout, psi1 >= gross_sliding_onset(), "Ψ1 = {psi1}");
        if plain.slid_throughout {
            sliding_cases += 1;
            let limit = psi1 - 4.0 * chi();
            assert!((plain.psi2() - limit).abs() < 1e-6, "Ψ1 = {psi1}: Ψ2 {} vs Ψ1 - 4χ = {limit}", plain.psi2());
        }
    }
    assert!(sliding_cases >= 2, "gross sliding at {sliding_cases} angles");
}

/// LAMMPS `fix wall/gran granular` on `yplane` (tests/clients/wall_impact.py) for the
/// cases [v_x, v_n, ω_z]: the velocity, spin and time in contact after each, or `None`
/// where its Python module is missing (an error under
/// RISER_CLIENTS=required).
fn lammps_wall_impacts(cases: &[[f64; 3]]) -> Option<Vec<[f64; 7]>> {
    let dir = scratch_dir("wall-impacts-lammps");
    // The gap's 5 steps and twice the contact time.
    let steps = (5.0 + 2.0 * reference_impact(0.0, 0.0, 1e-9).contact_time / DT).ceil() as u64;
    let spec = format!(
        "{{\"diameter\": {D:?}, \"density\": {DENSITY:?}, \"youngs_modulus\": {YOUNGS_MODULUS:?}, \"poisson_ratio\": {NU:?}, \
         \"mu\": {MU:?}, \"dt\": {DT:?}, \"steps\": {steps}, \"gap\": {:?}, \"cases\": {cases:?}}}",
        5.0 * VN * DT
    );
    lammps_client("wall_impact.py", &dir, &spec)
}

/// Tests 5 and 6 beside LAMMPS `fix wall/gran granular hertz/material ... tangential
/// mindlin NULL 0.0 μ damping viscoelastic` with `fix nve/sphere`: the same velocities
/// after the impact within 0.5% of v_n, spins within 1% of the largest spin and the
/// same time in contact to 0.1% and a step. (Between spheres LAMMPS turns a grain about
/// its contact point at R - δ/2, riser at R; against a wall LAMMPS 2025's granular
/// model uses R, as riser does. Velocity Verlet's positions are riser's kick-drift's and
/// both evaluate the slip at the half-step velocity, so with no damping the two agree
/// far inside the tolerances: 1e-14 of v_n when this was written.) Prints the table.
#[test]
fn lammps_fix_wall_gran_gives_the_same_wall_impacts() {
    let cases: Vec<[f64; 3]> = [false, true]
        .iter()
        .flat_map(|&spinning| PSI1.map(|psi1| incident(psi1, spinning)))
        .map(|(vx, wz)| [vx, VN, wz])
        .collect();
    let Some(lammps) = lammps_wall_impacts(&cases) else { return };
    let spin_scale = lammps.iter().map(|l| l[5].abs()).fold(0.0, f64::max);
    let (mut worst_v, mut worst_w) = (0.0f64, 0.0f64);
    eprintln!("test, Psi1 | riser: v_x, v_y [m/s], w_z [rad/s], Psi2 | LAMMPS: the same");
    for (k, (case, theirs)) in cases.iter().zip(&lammps).enumerate() {
        let ours = riser_impact(case[0], case[2], DT);
        let psi1 = PSI1[k % PSI1.len()];
        let their_psi2 = psi_scale() * (theirs[0] + R * theirs[5]) / VN;
        eprintln!(
            "{} {psi1:>6.2} | {:+.6e} {:+.6e} {:+.5e} {:+.6} | {:+.6e} {:+.6e} {:+.5e} {:+.6}",
            if k < PSI1.len() { 5 } else { 6 },
            ours.vx,
            ours.vy,
            ours.wz,
            ours.psi2(),
            theirs[0],
            theirs[1],
            theirs[5],
            their_psi2
        );
        for (a, ours) in [ours.vx, ours.vy, 0.0].into_iter().enumerate() {
            assert!((ours - theirs[a]).abs() < 5e-3 * VN, "{case:?}: v[{a}] {ours} vs LAMMPS {}", theirs[a]);
        }
        // The time in contact (which a wrong R* or m* would change, not Ψ2), to a step.
        assert!(
            (ours.contact_time - theirs[6]).abs() < 1e-3 * theirs[6] + DT,
            "{case:?}: contact time {} vs LAMMPS {}",
            ours.contact_time,
            theirs[6]
        );
        worst_v = worst_v.max((ours.vx - theirs[0]).abs().max((ours.vy - theirs[1]).abs()) / VN);
        worst_w = worst_w.max((ours.wz - theirs[5]).abs() / spin_scale);
        let our_spin = [0.0, 0.0, ours.wz];
        for a in 0..3 {
            assert!(
                (our_spin[a] - theirs[3 + a]).abs() < 1e-2 * spin_scale,
                "{case:?}: w[{a}] {} vs LAMMPS {}",
                our_spin[a],
                theirs[3 + a]
            );
        }
    }
    eprintln!("largest differences: velocity {worst_v:.2e} v_n, spin {worst_w:.2e} of the largest spin");
}
