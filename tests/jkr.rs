//! JKR cohesion through the engine: head-on collisions against the energy the neck takes
//! (capture below v_s = √(2 ΔE/m*), rebound at √(v² - v_s²) above it, ΔE integrated here
//! from the law), γ -> 0 against Hertz, momentum in random collisions, friction on a held
//! neck, the scene's refusals, and a run stopped and resumed (on other thread counts)
//! against the straight run, byte for byte.

mod common;

use common::{assert_restart_is_bitwise, lammps_client, riser, scratch_dir};
use proptest::prelude::*;
use riser::scene::{CohesionSpec, Scene};
use riser::studies::collision::{binary_collision, capture_speed, Outcome};
use riser::Simulation;
use riser_kernels::contact::{Jkr, Law, NormalLaw, Separation};
use riser_kernels::neighbours::IN_CONTACT;
use riser_kernels::pair::pair_state;
use riser_kernels::Particles;
use std::f64::consts::PI;

const D: f64 = 69e-6;
const DENSITY: f64 = 2500.0;
const E: f64 = 1.0e7;
const NU: f64 = 0.22;

/// Two grains of the paper's material in an 8 d box with JKR of surface energy `gamma`
/// (none when 0), restitution `e`, time step `dt`, and `extra` appended (a section).
fn scene_text(gamma: f64, separation: &str, e: f64, dt: f64, extra: &str) -> String {
    let cohesion = if gamma > 0.0 {
        format!("[cohesion]\nmodel = \"jkr\"\nsurface_energy = {gamma:e}\nseparation = \"{separation}\"\n")
    } else {
        String::new()
    };
    format!(
        "format = 1\n[particles]\ndiameter = \"69 um\"\ndensity = 2500.0\ncount = 2\n[box]\nsize = [\"8 d\", \"8 d\", \"8 d\"]\n\
         [contact]\nmodel = \"hertz\"\nrestitution = {e:?}\nyoungs_modulus = 1.0e7\npoisson_ratio = 0.22\n\
         {cohesion}{extra}[time]\ndt = {dt:e}\nduration = 1.0\n"
    )
}

fn scene(gamma: f64, separation: &str, e: f64, dt: f64) -> Scene {
    let text = scene_text(gamma, separation, e, dt, "");
    Scene::parse(&text).unwrap_or_else(|err| panic!("{err}\n{text}"))
}

fn mass(radius: f64) -> f64 {
    DENSITY * 4.0 / 3.0 * PI * radius.powi(3)
}

/// The energy an undamped collision loses to the neck, by the trapezoidal rule on the
/// law's own F(a) and δ(a) from the snap-in radius (δ = 0) down to the let-go radius
/// (where dδ/da = 0, or the force minimum for pull-off): -∫ F dδ over the unloading from
/// δ = 0 to the separation point.
fn hysteresis_by_integration(gamma: f64, separation: Separation, radius_eff: f64) -> f64 {
    let e_star = E / (2.0 * (1.0 - NU * NU));
    let w = 2.0 * gamma;
    let force = |a: f64| 4.0 * e_star * a.powi(3) / (3.0 * radius_eff) - (8.0 * PI * w * e_star * a.powi(3)).sqrt();
    let overlap = |a: f64| a * a / radius_eff - (2.0 * PI * w * a / e_star).sqrt();
    let a0 = (9.0 * PI * w * radius_eff * radius_eff / (2.0 * e_star)).cbrt();
    let a_snap = (4.0f64 / 9.0).cbrt() * a0;
    let a_end = match separation {
        Separation::NeckEnd => a0 / 36f64.cbrt(),
        Separation::PullOff => a0 / 4f64.cbrt(),
    };
    let n = 400_000;
    let mut work = 0.0;
    for k in 0..n {
        let a1 = a_end + (a_snap - a_end) * k as f64 / n as f64;
        let a2 = a_end + (a_snap - a_end) * (k + 1) as f64 / n as f64;
        work += 0.5 * (force(a1) + force(a2)) * (overlap(a2) - overlap(a1));
    }
    // ∫ from the separation point up to δ = 0 of F dδ is negative: the pull.
    -work
}

/// Undamped head-on collisions: below v_s they stick, above it they rebound at
/// √(v² - v_s²), with ΔE integrated from the law (and the kernel's closed form agrees).
#[test]
fn undamped_collisions_capture_below_and_rebound_above_the_hysteresis_speed() {
    let gamma = 4.2e-3;
    for (separation, name) in [(Separation::NeckEnd, "neck_end"), (Separation::PullOff, "pull_off")] {
        let s = scene(gamma, name, 1.0, 2e-9);
        let (r_eff, m_eff) = (D / 4.0, mass(D / 2.0) / 2.0);
        let loss = hysteresis_by_integration(gamma, separation, r_eff);
        let law = Jkr::same_material(E, NU, gamma, 0.0, separation);
        assert!((law.hysteresis_energy(r_eff) / loss - 1.0).abs() < 1e-8, "{name}: closed form vs integral");
        let v_s = (2.0 * loss / m_eff).sqrt();
        eprintln!("{name}: dE = {loss:.6e} J, v_s = {:.6} cm/s", 100.0 * v_s);
        for factor in [0.5, 0.97] {
            let c = binary_collision(&s, factor * v_s, [1.0, 0.0, 0.0], 0.5).unwrap();
            assert_eq!(c.outcome, Outcome::Stuck, "{name}: {factor} v_s should stick");
        }
        for (factor, tolerance) in [(1.03, 1e-3), (1.5, 1e-4), (3.0, 1e-4), (10.0, 1e-4)] {
            let v = factor * v_s;
            let c = binary_collision(&s, v, [1.0, 0.0, 0.0], 0.5).unwrap();
            let Outcome::Rebound { restitution, .. } = c.outcome else { panic!("{name}: {factor} v_s should rebound") };
            let want = (1.0 - 1.0 / (factor * factor)).sqrt();
            let error = restitution / want - 1.0;
            eprintln!(
                "{name}: v = {factor} v_s: e = {restitution:.8}, sqrt(1 - (v_s/v)^2) = {want:.8}, rel {error:.2e}"
            );
            assert!(error.abs() < tolerance, "{name}: v = {factor} v_s: e = {restitution}, want {want}");
        }
    }
}

/// The engine's bisection (`riser threshold`'s) finds v_s at e = 1.
#[test]
fn the_engine_capture_speed_is_the_hysteresis_speed_when_undamped() {
    let s = scene(4.2e-3, "neck_end", 1.0, 5e-9);
    let v = capture_speed(&s, 1e-4).unwrap();
    let v_s = riser::analysis::formulas::jkr_elastic_capture_speed(&s).unwrap();
    eprintln!("engine {v:.6e} m/s, v_s {v_s:.6e} m/s, ratio {:.6}", v / v_s);
    assert!((v / v_s - 1.0).abs() < 2e-3, "engine {v} vs v_s {v_s}");
    // The dashpot takes more: a damped pair is captured faster.
    let damped = capture_speed(&scene(4.2e-3, "neck_end", 0.9, 5e-9), 1e-3).unwrap();
    assert!(damped > 1.05 * v, "{damped} vs {v}");
}

/// γ -> 0: the collision is Hertz's (restitution, duration, largest overlap).
#[test]
fn vanishing_surface_energy_collides_as_hertz() {
    let dt = 1e-8;
    let hertz = binary_collision(&scene(0.0, "", 0.97, dt), 0.05, [1.0, 0.0, 0.0], 0.3).unwrap();
    let jkr = binary_collision(&scene(1e-12, "neck_end", 0.97, dt), 0.05, [1.0, 0.0, 0.0], 0.3).unwrap();
    let (Outcome::Rebound { restitution: e_h, contact_duration: t_h }, Outcome::Rebound { restitution: e_j, .. }) =
        (hertz.outcome, jkr.outcome)
    else {
        panic!("both rebound: {hertz:?} {jkr:?}")
    };
    eprintln!("Hertz e = {e_h:.10}, JKR(1e-12 J/m^2) e = {e_j:.10}, t_c = {t_h:.4e} s");
    assert!((e_j - e_h).abs() < 1e-6, "{e_j} vs {e_h}");
    assert!((jkr.max_overlap / hertz.max_overlap - 1.0).abs() < 1e-6);
    // The law itself: the registry's JKR with γ = 0 is the Hertz force to round-off.
    let s = scene(1e-3, "neck_end", 0.97, dt);
    let Law::Jkr(l) = Law::new(s.normal_law, s.restitution, s.cohesion) else { panic!("not JKR") };
    let Law::Hertz(h) = Law::new(s.normal_law, s.restitution, None) else { panic!("not Hertz") };
    let zero = Jkr { work: 0.0, ..l.normal };
    for delta in [1e-9, 1e-7, 1e-6] {
        let (f, want) = (zero.force(delta, 0.1, D / 4.0, 1e-10), h.normal.force(delta, 0.1, D / 4.0, 1e-10));
        assert!((f / want - 1.0).abs() < 1e-14, "{f} vs {want}");
    }
    assert!((l.normal.work - 2e-3).abs() < 1e-18, "w = 2 gamma");
}

/// Grains of radii `radii` approaching along `direction` at relative speed `speed`, zero
/// total momentum, centred in the 8 d box.
fn approaching(speed: f64, direction: [f64; 3], radii: [f64; 2], gap: f64) -> Particles {
    let l = 8.0 * D;
    let norm = direction.iter().map(|c| c * c).sum::<f64>().sqrt();
    let n = direction.map(|c| c / norm);
    let (m0, m1) = (mass(radii[0]), mass(radii[1]));
    let half = 0.5 * (radii[0] + radii[1] + gap);
    let mut p = Particles::with_capacity(2);
    for (id, sign, m, share) in [(0u64, -1.0, m0, m1 / (m0 + m1)), (1, 1.0, m1, m0 / (m0 + m1))] {
        let x = n.map(|c| 0.5 * l + sign * half * c);
        let v = n.map(|c| -sign * speed * share * c);
        p.push(id, x, v, radii[id as usize], m);
    }
    p
}

fn momentum(sim: &Simulation) -> [f64; 3] {
    let p = sim.particles();
    [0, 1, 2].map(|a| {
        (0..2)
            .map(|k| {
                let v = [p.vx[k], p.vy[k], p.vz[k]][a];
                v / p.inv_mass[k]
            })
            .sum()
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Random approach speeds, directions, radii and surface energies: momentum is kept
    /// to round-off through snap-in, the held neck and the let-go, and all stays finite.
    #[test]
    fn momentum_is_conserved_in_random_jkr_collisions(
        speed in 1e-3f64..0.2,
        dir in prop::array::uniform3(-1.0f64..1.0),
        ratio in 0.5f64..1.0,
        gamma in 1e-4f64..2e-2,
        pull_off in any::<bool>(),
        e in 0.5f64..1.0,
    ) {
        prop_assume!(dir.iter().map(|c| c * c).sum::<f64>() > 1e-2);
        let separation = if pull_off { "pull_off" } else { "neck_end" };
        let s = scene(gamma, separation, e, 1e-8);
        let radii = [0.5 * D, 0.5 * D * ratio];
        let p = approaching(speed, dir, radii, 3.0 * speed * 1e-8);
        let mut sim = Simulation::from_particles(s, p).unwrap();
        let before = momentum(&sim);
        let scale = mass(radii[0]) * speed;
        for _ in 0..20_000 {
            sim.step().unwrap();
        }
        prop_assert!(sim.history().collisions >= 1, "the pair met");
        let after = momentum(&sim);
        for a in 0..3 {
            prop_assert!((after[a] - before[a]).abs() <= 1e-13 * scale, "{a}: {} -> {}", before[a], after[a]);
        }
        let q = sim.particles();
        prop_assert!((0..2).all(|k| q.vx[k].is_finite() && q.x[k].is_finite()));
    }
}

/// A slow impact that is captured swings back out past touching: the neck holds it at
/// negative overlap (in contact, `IN_CONTACT`), and with Mindlin friction on a tilted
/// approach everything stays finite and within the Coulomb limit loaded by F_n + 2 F_po.
#[test]
fn a_held_neck_reaches_negative_overlap_and_friction_stays_finite() {
    let gamma = 4.2e-3;
    let friction = "[friction]\nmodel = \"mindlin\"\ncoefficient = 0.3\n";
    let text = scene_text(gamma, "neck_end", 0.97, 1e-8, friction);
    let s = Scene::parse(&text).unwrap();
    let f_po = 3.0 * PI * gamma * D / 4.0;
    let law = Jkr::same_material(E, NU, gamma, 0.0, Separation::NeckEnd);
    let v_s = (2.0 * law.hysteresis_energy(D / 4.0) / (mass(D / 2.0) / 2.0)).sqrt();
    // Below the (damped) capture speed, along a tilted line so the contact slides.
    let mut p = approaching(0.9 * v_s, [1.0, 0.0, 0.0], [0.5 * D; 2], 1e-4 * D);
    p.vy[0] += 0.5 * v_s;
    p.vy[1] -= 0.5 * v_s;
    let mut sim = Simulation::from_particles(s, p).unwrap();
    let (mut least, mut held_steps, mut worst) = (f64::INFINITY, 0, 0.0f64);
    for _ in 0..200_000 {
        // The step's force is evaluated where the pair stands before it.
        let state = pair_state(sim.particles(), sim.periodic_box(), 0, 1);
        sim.step().unwrap();
        let list = sim.neighbour_list();
        assert!(list.pair_count() == 1);
        if list.contact[0] & IN_CONTACT != 0 {
            least = least.min(state.overlap);
            held_steps += u64::from(state.overlap < 0.0);
            let f = list.pair_force[0].force;
            assert!(f.iter().all(|c| c.is_finite()), "{f:?}");
            let n = state.normal;
            let normal = f[0] * n[0] + f[1] * n[1] + f[2] * n[2];
            let t = [0, 1, 2].map(|a| f[a] - normal * n[a]);
            let tangential = (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt();
            // The force on j (slot 1; n from slot 0 to 1): its normal part is the net repulsion.
            worst = worst.max(tangential / (0.3 * (normal + 2.0 * f_po).abs()));
        }
        let q = sim.particles();
        assert!((0..2).all(|k| q.wz[k].is_finite() && q.vx[k].is_finite()));
    }
    let edge = law.neck_edge(D / 4.0);
    eprintln!(
        "least overlap in contact {least:.4e} m (edge {edge:.4e} m), {held_steps} steps at negative overlap, \
         worst |F_t| / (mu |F_n + 2 F_po|) = {worst:.6}"
    );
    assert_eq!(sim.history().active_count(), 1, "captured");
    assert!(least < 0.0 && least > edge, "the neck held the pair apart: {least} (edge {edge})");
    assert!(held_steps > 100);
    assert!(worst <= 1.0 + 1e-9, "{worst}");
    assert!(sim.particles().wz.iter().any(|&w| w != 0.0), "the sliding contact turned the grains");
}

fn refusal(extra_cohesion: &str, contact: &str) -> String {
    let text = format!(
        "format = 1\n[particles]\ndiameter = \"69 um\"\ndensity = 2500.0\ncount = 2\n[box]\nsize = [\"8 d\", \"8 d\", \"8 d\"]\n\
         [contact]\n{contact}\n[cohesion]\n{extra_cohesion}\n[time]\ndt = 1e-8\nduration = 1.0\n"
    );
    Scene::parse(&text).map(|_| ()).expect_err("refused").to_string()
}

#[test]
fn the_scene_refuses_bad_jkr_by_name() {
    let hertz = "model = \"hertz\"\nrestitution = 0.9\nyoungs_modulus = 1.0e7\npoisson_ratio = 0.22";
    let linear = "model = \"linear\"\nrestitution = 0.9\nstiffness = 30.0";
    let cases = [
        ("model = \"jkr\"\nsurface_energy = 1e-3", linear, &["cohesion.model", "hertz"][..]),
        ("model = \"jkr\"", hertz, &["cohesion.surface_energy", "missing"]),
        ("model = \"jkr\"\nsurface_energy = 0.0", hertz, &["cohesion.surface_energy", "0.0", "positive"]),
        ("model = \"jkr\"\nsurface_energy = -1e-3", hertz, &["cohesion.surface_energy", "-0.001"]),
        ("model = \"jkr\"\nsurface_energy = 1e3", hertz, &["cohesion.surface_energy", "1e6"]),
        ("model = \"jkr\"\nsurface_energy = 1e-3\nforce = 1e-7", hertz, &["cohesion.force", "jkr"]),
        ("model = \"jkr\"\nsurface_energy = 1e-3\nhamaker_constant = 1e-19", hertz, &["cohesion.hamaker_constant"]),
        ("model = \"jkr\"\nsurface_energy = 1e-3\nseparation = \"snap\"", hertz, &["cohesion.separation", "\"snap\"", "pull_off"]),
        ("model = \"square_force\"\nforce = 1e-7\nsurface_energy = 1e-3", hertz, &["cohesion.surface_energy", "square_force"]),
        ("model = \"square_force\"\nforce = 1e-7\nseparation = \"pull_off\"", hertz, &["cohesion.separation"]),
        (
            "model = \"van_der_waals\"\nhamaker_constant = 1e-19\ninner_cutoff = \"0.4 nm\"\nouter_cutoff = 0.0\nsurface_energy = 1e-3",
            hertz,
            &["cohesion.surface_energy", "van_der_waals"],
        ),
    ];
    for (cohesion, contact, words) in cases {
        let message = refusal(cohesion, contact);
        for w in words {
            assert!(message.contains(w), "{cohesion}: {message:?} lacks {w:?}");
        }
    }
}

/// JKR enters the physics hash (its γ and separation), leaving scenes without it alone
/// (`tests/golden.rs` pins those).
#[test]
fn jkr_is_in_the_physics_hash() {
    let a = scene(1e-3, "neck_end", 0.9, 1e-8);
    let b = scene(1e-3, "pull_off", 0.9, 1e-8);
    let c = scene(2e-3, "neck_end", 0.9, 1e-8);
    let none = scene(0.0, "", 0.9, 1e-8);
    assert_ne!(a.physics_hash(), b.physics_hash());
    assert_ne!(a.physics_hash(), c.physics_hash());
    assert_ne!(a.physics_hash(), none.physics_hash());
    assert!(!none.physics_fields().iter().any(|f| f.0 == "cohesion.jkr"));
    let diff = a.physics_differences(&b);
    assert_eq!(diff.len(), 1, "{diff:?}");
    assert_eq!(diff[0].0, "cohesion.jkr");
    // The default separation is the neck's end.
    let text = scene_text(1e-3, "neck_end", 0.9, 1e-8, "").replace("separation = \"neck_end\"\n", "");
    assert_eq!(Scene::parse(&text).unwrap().physics_hash(), a.physics_hash());
    assert!(matches!(a.cohesion, Some(CohesionSpec::Jkr { separation: Separation::NeckEnd, .. })));
}

/// `riser check` (text and JSON), `collide` and `threshold` on a JKR scene.
#[test]
fn the_cli_checks_collides_and_thresholds_jkr() {
    let dir = scratch_dir("jkr-cli");
    let path = dir.join("jkr.toml");
    std::fs::write(&path, scene_text(4.2e-3, "neck_end", 0.97, 1e-8, "")).unwrap();
    let path = path.to_str().unwrap();
    let f_po = 3.0 * PI * 4.2e-3 * D / 4.0;
    let (ok, text, err) = riser(&["check", path]);
    assert!(ok, "{err}");
    assert!(text.contains("cohesion              JKR, gamma = 4.2000e-3 J/m^2"), "{text}");
    assert!(text.contains(&format!("F_po = {f_po:.4e} N")), "{text}");
    assert!(text.contains("JKR neck              lets go at neck_end"), "{text}");
    let (ok, json, err) = riser(&["check", path, "--json"]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let co = &v["cohesion"];
    assert_eq!(co["model"], "jkr");
    assert!((co["force"].as_f64().unwrap() / f_po - 1.0).abs() < 1e-12, "{co}");
    assert_eq!(co["separation"], "neck_end");
    assert!((co["let_go_force"].as_f64().unwrap() / f_po + 5.0 / 9.0).abs() < 1e-12, "{co}");
    let v_s = co["elastic_capture_speed"].as_f64().unwrap();
    assert!(v_s > 0.0);
    let (ok, out, err) = riser(&["collide", "--scene", path, "--speed", &format!("{}", 0.5 * v_s), "--json"]);
    assert!(ok, "{err}");
    assert!(out.contains("\"outcome\": \"stuck\""), "{out}");
    let (ok, out, err) = riser(&["collide", "--scene", path, "--speed", &format!("{}", 3.0 * v_s)]);
    assert!(ok, "{err}");
    assert!(out.contains("outcome              rebound"), "{out}");
    let (ok, out, err) = riser(&["threshold", "--scene", path, "--tolerance", "1e-3", "--json"]);
    assert!(ok, "{err}");
    let t: serde_json::Value = serde_json::from_str(&out).unwrap();
    let v = t["capture_speed_m_s"].as_f64().unwrap();
    assert!(v > v_s && v < 3.0 * v_s, "damped capture speed {v} vs undamped {v_s}");
    let (ok, _, err) = riser(&["threshold", "--scene", path, "--law", "linear"]);
    assert!(!ok && err.contains("--law linear"), "{err}");
}

/// A JKR cooling run (with and without friction) stopped and resumed is the straight
/// run byte for byte, on 1 and 2 threads: held necks cross the checkpoint in the contact
/// history.
#[test]
fn a_jkr_run_resumes_bit_for_bit_on_any_thread_count() {
    let dir = scratch_dir("jkr-restart");
    let friction = "\n[friction]\nmodel = \"mindlin\"\ncoefficient = 0.3\n";
    for (name, extra) in [("plain", ""), ("mindlin", friction)] {
        let text = riser::COOLING_SCENE
            .replace("model = \"square_force\"\nforce = 680e-9", "model = \"jkr\"\nsurface_energy = 4.2e-3")
            .replace("duration = 0.25", "duration = 0.002")
            .replace("granular_temperature = 4.0e-4", "granular_temperature = 1.0e-4")
            .replace("interval = 1.0e-3", "interval = 2.0e-4")
            + extra;
        assert!(text.contains("model = \"jkr\""), "the cooling scene's cohesion was replaced");
        let scene = dir.join(format!("{name}.toml"));
        std::fs::write(&scene, text).unwrap();
        let scene = scene.to_str().unwrap();
        assert_restart_is_bitwise(scene, &dir, name, ["1", "2"], "0.00113");
    }
}

/// A grain sent undamped at a JKR floor (`[walls]`, R* = R, m* = m): captured below
/// v_s = √(2 ΔE(R)/m), its neck held through rebuilds into negative overlap; above v_s it
/// rebounds at √(v² - v_s²). The wall's neck is longer than a pair's (it grows as R*^(1/3)),
/// so the wall list's reach must hold it.
#[test]
fn a_jkr_floor_captures_below_and_rebounds_above_its_hysteresis_speed() {
    let gamma = 4.2e-3;
    let walls = "[walls]\naxes = [\"y\"]\n";
    let text = scene_text(gamma, "neck_end", 1.0, 2e-9, walls).replace("count = 2", "count = 1");
    let s = Scene::parse(&text).unwrap_or_else(|err| panic!("{err}\n{text}"));
    let (r, m) = (0.5 * D, mass(0.5 * D));
    let law = Jkr::same_material(E, NU, gamma, 0.0, Separation::NeckEnd);
    let loss = hysteresis_by_integration(gamma, Separation::NeckEnd, r);
    assert!((law.hysteresis_energy(r) / loss - 1.0).abs() < 1e-8, "closed form vs integral at R* = R");
    let v_s = (2.0 * loss / m).sqrt();
    let edge = law.neck_edge(r);
    eprintln!("floor: dE = {loss:.6e} J, v_s = {:.6} cm/s, neck edge {edge:.4e} m", 100.0 * v_s);
    for factor in [0.5, 0.97, 1.03, 1.5, 3.0] {
        let v = factor * v_s;
        let mut p = Particles::with_capacity(1);
        p.push(0, [4.0 * D, r + 1e-4 * D, 4.0 * D], [0.0, -v, 0.0], r, m);
        let mut sim = Simulation::from_particles(s.clone(), p).unwrap();
        let (mut rebound, mut highest) = (None, 0.0f64);
        for _ in 0..400_000 {
            sim.step().unwrap();
            let q = sim.particles();
            highest = highest.max(q.y[0]);
            // Past the neck's end, moving away: let go.
            if q.y[0] > r - 2.0 * edge && q.vy[0] > 0.0 {
                rebound = Some(q.vy[0]);
                break;
            }
        }
        match rebound {
            None => {
                assert!(factor < 1.0, "{factor} v_s should rebound");
                let q = sim.particles();
                // Held: in contact, once swung out past touching (negative overlap).
                assert_eq!(sim.history_as_it_stands().wall_contacts().count(), 1, "in contact with the floor");
                assert!(r - q.y[0] > edge, "the neck holds: overlap {} (edge {edge})", r - q.y[0]);
                assert!(highest > r, "it swung out past touching, held by the neck");
                eprintln!("v = {factor} v_s: captured, overlap now {:.3e} m", r - q.y[0]);
            }
            Some(vy) => {
                assert!(factor > 1.0, "{factor} v_s should stick (left at {vy} m/s)");
                let want = (1.0 - 1.0 / (factor * factor)).sqrt();
                let e = vy / v;
                eprintln!("v = {factor} v_s: e = {e:.8}, sqrt(1 - (v_s/v)^2) = {want:.8}");
                assert!((e / want - 1.0).abs() < 1e-4, "v = {factor} v_s: e = {e}, want {want}");
            }
        }
    }
}

/// Head-on undamped impacts beside LAMMPS `pair granular jkr E 0 nu gamma` (its neck lets
/// go at the pull-off force, riser's `separation = "pull_off"`): both capture at 0.5 and
/// 0.9 v_s, and above v_s both rebound at √(v² - v_s²). LAMMPS applies the snap-in jump
/// whole at the first step in contact, riser weights it by the step's fraction in contact,
/// which moves the energy taken by up to 8/9 F_po v dt: 2e-3 of the rebound speed just
/// above v_s, 1e-4 well above it. Prints the table (docs/cohesion.md).
#[test]
fn lammps_pair_granular_jkr_gives_the_same_captures_and_rebounds() {
    let gamma = 4.2e-3;
    let dt = 2e-9;
    let s = scene(gamma, "pull_off", 1.0, dt);
    let (r_eff, m_eff) = (D / 4.0, mass(D / 2.0) / 2.0);
    let law = Jkr::same_material(E, NU, gamma, 0.0, Separation::PullOff);
    let v_s = (2.0 * law.hysteresis_energy(r_eff) / m_eff).sqrt();
    let factors = [0.5, 0.9, 1.03, 1.5, 3.0, 10.0];
    let cases: Vec<f64> = factors.iter().map(|f| f * v_s).collect();
    let spec = format!(
        "{{\"diameter\": {D:?}, \"density\": {DENSITY:?}, \"youngs_modulus\": {E:?}, \"poisson_ratio\": {NU:?}, \
         \"surface_energy\": {gamma:?}, \"dt\": {dt:?}, \"steps\": 30000, \"gap\": {:?}, \"cases\": {cases:?}}}",
        1e-10
    );
    let dir = scratch_dir("jkr-lammps");
    let Some(lammps): Option<Vec<[f64; 2]>> = lammps_client("jkr_impact.py", &dir, &spec) else { return };
    let edge = law.neck_edge(r_eff);
    eprintln!("v / v_s | riser e | LAMMPS e | sqrt(1 - (v_s/v)^2)  (v_s = {:.6} cm/s)", 100.0 * v_s);
    for ((factor, v), [relative, gap]) in factors.iter().zip(&cases).zip(&lammps) {
        let lammps_left = *relative > 0.0 && *gap > -edge;
        let c = binary_collision(&s, *v, [1.0, 0.0, 0.0], 0.5).unwrap();
        let want = (1.0 - 1.0 / (factor * factor)).max(0.0).sqrt();
        match c.outcome {
            Outcome::Stuck => {
                eprintln!("{factor} | stuck | {} | 0", if lammps_left { "rebound" } else { "stuck" });
                assert!(*factor < 1.0 && !lammps_left, "{factor} v_s: riser stuck, LAMMPS left at {relative} m/s");
            }
            Outcome::Rebound { restitution, .. } => {
                let theirs = relative / v;
                eprintln!("{factor} | {restitution:.7} | {theirs:.7} | {want:.7}");
                assert!(lammps_left, "{factor} v_s: riser rebounded, LAMMPS held (gap {gap} m)");
                let tolerance = if *factor < 1.1 { 3e-3 } else { 3e-4 };
                assert!(
                    (restitution / theirs - 1.0).abs() < tolerance,
                    "{factor} v_s: {restitution} vs LAMMPS {theirs}"
                );
            }
        }
    }
}
