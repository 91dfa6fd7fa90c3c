//! Stability at the extremes: each case is either handled correctly or stopped with a
//! message that names the cause and the fix, keeping the last good checkpoint.
//!
//! 1. a DEM step far too large for the contact stiffness;
//! 2. restitution from 0.01 to 0.999, cohesion up to Bond number 1e4, impacts up to
//!    10 m/s, Young's moduli from 1e5 to 1e11 Pa;
//! 3. coincident particles and particles on the periodic seam;
//! 4. zero, one and a million particles;
//! 5. the gas: cells packed beyond random close packing, a fluid step beyond its limits,
//!    a pressure solve that does not converge.

mod common;

use common::{riser, scratch_dir};
use proptest::prelude::*;
use riser::analysis::formulas::capture_speed_formula;
use riser::run::{RunError, RunOptions};
use riser::scene::{CheckpointPolicy, Scene};
use riser::sim::{Limits, SimError};
use riser::studies::collision::{binary_collision, binary_collision_with, Collision, Outcome};
use riser::Simulation;
use riser_kernels::pair::pair_state;
use riser_kernels::Particles;
use std::path::{Path, PathBuf};

const D: f64 = 69e-6;
const NO_LIMITS: Limits = Limits { max_overlap_ratio: f64::INFINITY, max_step_rate: f64::INFINITY };

/// The paper's material (cooling_w30 scene) with restitution `e`, Young's modulus
/// `youngs`, cohesion `fc` [N] (none if `None`) and the `[time]` step line(s) `step`.
fn material_text(e: f64, youngs: f64, fc: Option<f64>, step: &str) -> String {
    let mut text = riser::COOLING_SCENE
        .replace("restitution = 0.97", &format!("restitution = {e:?}"))
        .replace("youngs_modulus = 1.0e7", &format!("youngs_modulus = {youngs:e}"))
        .replace("dt = 1.0e-7", step);
    let cohesion = "[cohesion]\nmodel = \"square_force\"\nforce = 680e-9\n";
    assert!(text.contains(cohesion));
    text = match fc {
        Some(f) => text.replace("force = 680e-9", &format!("force = {f:e}")),
        None => text.replace(cohesion, ""),
    };
    text
}

fn material(e: f64, youngs: f64, fc: Option<f64>, step: &str) -> Scene {
    let text = material_text(e, youngs, fc, step);
    Scene::parse(&text).unwrap_or_else(|err| panic!("{err}\n{text}"))
}

/// dt = `fraction` of the elastic collision time at `speed`, through the scene's own rule.
fn at_fraction(fraction: f64, speed: f64) -> String {
    format!("dt_fraction = {fraction:e}\nreference_speed = {speed:e}")
}

fn rebound(c: &Collision) -> f64 {
    match c.outcome {
        Outcome::Rebound { restitution, .. } => restitution,
        Outcome::Stuck => panic!("stuck: {c:?}"),
    }
}

fn unit(theta: f64, phi: f64) -> [f64; 3] {
    [theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos()]
}

fn finite(p: &Particles) -> bool {
    [&p.x, &p.y, &p.z, &p.vx, &p.vy, &p.vz, &p.fx, &p.fy, &p.fz].iter().all(|c| c.iter().all(|v| v.is_finite()))
}

/// `scene` with exactly `particles` in a box of `edge` (DEM only).
fn pair_sim(mut scene: Scene, edge: [f64; 3], particles: Particles) -> Simulation {
    scene.box_size = edge;
    scene.particle_count = particles.len();
    scene.gravity = None;
    scene.gas = None;
    scene.granular_temperature = None;
    Simulation::from_particles(scene, particles).unwrap()
}

fn particles(list: &[(u64, [f64; 3], [f64; 3])], mass: f64) -> Particles {
    let mut p = Particles::with_capacity(list.len());
    for &(id, x, v) in list {
        p.push(id, x, v, 0.5 * D, mass);
    }
    p
}

// ---------------------------------------------------------------------------------------
// 1. A DEM step far too large for the contact stiffness.
// ---------------------------------------------------------------------------------------

/// dt = 50 t_c(10 m/s) = 2.2e-4 s. Two of the paper's grains approach at 10 m/s, placed so
/// the first force evaluation that sees them overlap (by 5% of d) is the second one. The
/// run stops there, before that contact's kick (which would fling the pair apart at
/// hundreds of m/s), naming the pair, the measure, and a time step that works; and that
/// advice does work.
#[test]
fn a_step_fifty_collision_times_long_stops_at_the_first_contact() {
    let scene = material(0.97, 1e7, None, "dt = 1.0e-7");
    let dt = 50.0 * scene.collision_time(10.0);
    let mut scene = scene;
    scene.dt = dt;
    let (v, depth) = (10.0, 0.05 * D);
    let s0 = D + v * dt - depth;
    let c = 40.0 * D;
    let m = scene.particle_mass();
    let list = [(0, [c - 0.5 * s0, c, c], [0.5 * v, 0.0, 0.0]), (1, [c + 0.5 * s0, c, c], [-0.5 * v, 0.0, 0.0])];
    let mut sim = pair_sim(scene.clone(), [80.0 * D; 3], particles(&list, m));
    let mut first_contact = None;
    let error = loop {
        if first_contact.is_none() && pair_state(sim.particles(), sim.periodic_box(), 0, 1).overlap > 0.0 {
            first_contact = Some(sim.clock().step);
        }
        match sim.step() {
            Ok(()) => assert!(sim.clock().step < 10, "no stop after 10 steps"),
            Err(e) => break e,
        }
    };
    let first_contact = first_contact.expect("the pair overlaps at some evaluation");
    assert_eq!(first_contact, 1);
    assert!(sim.clock().step - first_contact <= 1, "stopped at step {}", sim.clock().step);
    let SimError::Unresolved(report) = &error else { panic!("expected Unresolved, got {error}") };
    assert_eq!(report.ids, (0, 1));
    assert!((report.ratio / 0.05 - 1.0).abs() < 1e-6, "{report:?}");
    assert!(report.rate > 10.0, "{report:?}");
    assert!(finite(sim.particles()), "the state is left finite");
    let message = error.to_string();
    println!("{message}");
    for needle in [
        "particles 0 and 1",
        "not resolved by the time step",
        "overlap 5.0% of the radius sum",
        "approach speed 1.000e1 m/s",
        &format!("time.dt = {dt:e} s is too large for this contact stiffness"),
        "lower time.dt below",
        "time.dt_fraction <=",
        "time.reference_speed = 1 m/s",
    ] {
        assert!(message.contains(needle), "missing {needle:?} in\n{message}");
    }
    // The advice: at dt_resolved this contact's rate is 0.1; and a scene with the
    // advised dt_fraction gets the 10 m/s collision right.
    let advice = report.advice;
    assert!((report.rate * advice.dt_resolved / dt / riser::sim::RESOLVED_STEP_RATE - 1.0).abs() < 1e-9);
    assert!((report.rate * advice.dt_at_bound / dt - 1.0).abs() < 1e-9);
    let advised = material(0.97, 1e7, None, &at_fraction(advice.dt_fraction, advice.reference_speed));
    let e = rebound(&binary_collision(&advised, 10.0, [1.0, 0.0, 0.0], 0.5).unwrap());
    assert!((e / 0.97 - 1.0).abs() < 0.01, "at the advised step e = {e}");

    // Without the check the same step creates energy: the contact's one kick flings
    // the pair apart far faster than it came.
    let mut unchecked = pair_sim(scene, [80.0 * D; 3], particles(&list, m));
    unchecked.set_limits(NO_LIMITS);
    let before: f64 = unchecked.kinetic_energy().iter().sum();
    for _ in 0..3 {
        unchecked.step().unwrap();
    }
    let after: f64 = unchecked.kinetic_energy().iter().sum();
    assert!(after > 100.0 * before, "kinetic energy {before:e} -> {after:e} J");
}

/// Where the bound sits: a collision resolved by 1.5 steps (dt (ω + γ) ≈ 2.7 at its
/// peak for e near 1) rebounds faster than it came in, for every e, when unchecked, and
/// the check stops it; one resolved by 5 steps (≈ 0.8) runs and keeps e within 2%. A
/// strong dashpot adds its rate γ to ω, so low restitution needs more steps: e = 0.01 at
/// 12 steps runs.
#[test]
fn the_step_rate_bound_stops_steps_that_create_energy_and_passes_resolved_ones() {
    for e in [1.0, 0.97, 0.5, 0.01] {
        let coarse = material(e, 1e7, None, &at_fraction(1.0 / 1.5, 1.0));
        let unchecked = binary_collision_with(&coarse, 1.0, [1.0, 0.0, 0.0], 0.5, NO_LIMITS).unwrap();
        let unchecked_e = rebound(&unchecked);
        match binary_collision(&coarse, 1.0, [1.0, 0.0, 0.0], 0.5) {
            Err(SimError::Unresolved(r)) => assert!(r.rate > 1.0, "e = {e}: {r:?}"),
            other => panic!("e = {e}: expected a stop, got {other:?}"),
        }
        println!("e = {e}: 1.5 steps per collision, unchecked rebound {unchecked_e}");
        assert!(unchecked_e > 1.0, "e = {e}: unchecked rebound {unchecked_e} should exceed 1 (energy created)");
        let steps = if e >= 0.97 { 5.0 } else { 12.0 };
        let fair = material(e, 1e7, None, &at_fraction(1.0 / steps, 1.0));
        let measured = rebound(&binary_collision(&fair, 1.0, [1.0, 0.0, 0.0], 0.5).unwrap());
        if e >= 0.97 {
            assert!((measured / e - 1.0).abs() < 0.02, "e = {e}: 5 steps per collision give {measured}");
        }
        assert!(measured <= 1.0, "e = {e}: {measured}");
    }
}

/// A NaN or an infinity anywhere in the particle state stops the step it appears in,
/// naming the particle.
#[test]
fn a_non_finite_state_stops_the_step_it_appears_in() {
    let scene = material(0.97, 1e7, Some(680e-9), "dt = 1.0e-7");
    let reference = Simulation::new(scene).unwrap();
    for (what, value) in [("vx", f64::NAN), ("vy", f64::INFINITY), ("x", f64::NAN), ("z", f64::NEG_INFINITY)] {
        let mut sim = reference.clone();
        sim.step().unwrap();
        let p = sim.particles();
        let slot = p.id.iter().position(|&id| id == 137).unwrap();
        let (mut position, mut velocity) = ([p.x[slot], p.y[slot], p.z[slot]], [p.vx[slot], p.vy[slot], p.vz[slot]]);
        match what {
            "vx" => velocity[0] = value,
            "vy" => velocity[1] = value,
            "x" => position[0] = value,
            _ => position[2] = value,
        }
        sim.set_particle_state(137, position, velocity);
        let error = sim.step().unwrap_err();
        let SimError::NonFinite(report) = &error else { panic!("{what}: expected NonFinite, got {error}") };
        assert_eq!(report.id, 137, "{what}");
        assert_eq!(report.at.step, 1);
        let message = error.to_string();
        assert!(message.contains("particle 137 is no longer finite") && message.contains("lower time.dt"), "{message}");
    }
}

/// The command line: `--force` passes the pre-run check but not the runtime one. The run
/// stops at its first contact with the message, exits nonzero, and keeps the checkpoint
/// of the last good step (the newest on disk); resuming stops at the same place.
#[test]
fn a_forced_coarse_run_stops_and_keeps_its_last_good_checkpoint() {
    let dir = scratch_dir("forced-coarse");
    let probe = material(0.97, 1e7, None, "dt = 1.0e-7");
    let dt = 50.0 * probe.collision_time(10.0);
    let text = material_text(0.97, 1e7, None, &format!("dt = {dt:e}"))
        .replace("solid_fraction = 0.01", "count = 150")
        .replace(r#"size = ["30 d", "120 d", "30 d"]"#, r#"size = ["10 d", "10 d", "10 d"]"#)
        .replace("granular_temperature = 4.0e-4", "granular_temperature = 2.5e-3")
        .replace("duration = 0.25", &format!("duration = {:e}", 200.0 * dt));
    let scene = dir.join("coarse.toml");
    std::fs::write(&scene, &text).unwrap();
    let out = dir.join("run");
    let out_s = out.to_str().unwrap();
    let (ok, _, stderr) = riser(&["run", scene.to_str().unwrap(), "--out", out_s]);
    assert!(!ok && stderr.contains("--force") && stderr.contains("time.dt_fraction"), "{stderr}");

    let (ok, _, stderr) =
        riser(&["run", scene.to_str().unwrap(), "--out", out_s, "--force", "--checkpoint-every", "1", "--keep", "2"]);
    println!("{stderr}");
    assert!(!ok, "the run should fail:\n{stderr}");
    assert!(stderr.contains("is not resolved by the time step") && stderr.contains("time.dt_fraction <="), "{stderr}");
    let kept = stderr
        .lines()
        .find_map(|l| l.strip_prefix("the last good checkpoint is kept: "))
        .unwrap_or_else(|| panic!("no kept checkpoint named in\n{stderr}"));
    let kept = PathBuf::from(kept.trim());
    assert!(kept.exists(), "{}", kept.display());
    let newest = riser_checkpoints::list(&out.join("checkpoints")).unwrap().pop().unwrap();
    assert_eq!(newest, kept, "nothing is written after the failing step");
    let step: u64 = stderr.split("step ").nth(1).unwrap().split_whitespace().next().unwrap().parse().unwrap();
    assert!(step > 0, "the first contact should come after a few good steps");
    assert_eq!(kept, out.join("checkpoints").join(riser_checkpoints::file_name(step)));
    let (ok, report, _) = riser(&["inspect", kept.to_str().unwrap()]);
    assert!(ok && report.contains(&step.to_string()), "{report}");

    let (ok, _, again) = riser(&["resume", out_s]);
    assert!(!ok);
    let first_line = |s: &str| s.lines().find(|l| l.starts_with("error: ")).unwrap_or_default().to_owned();
    assert_eq!(first_line(&again), first_line(&stderr), "resuming stops at the same contact");
}

// ---------------------------------------------------------------------------------------
// 2. Restitution, cohesion, impact speed and stiffness at their extremes.
// ---------------------------------------------------------------------------------------

/// Steps per collision at the impact speed for the restitution proptests.
const STEPS_PER_IMPACT: f64 = 100.0;

/// Largest overlap of a head-on Hertz impact at `speed` with square-force cohesion `fc`:
/// the root of (2/5) K δ^{5/2} - F_c δ = m* v² / 2 (energy balance without damping, an
/// upper bound for the damped impact).
fn cohesive_max_overlap(scene: &Scene, speed: f64, fc: f64) -> f64 {
    let hertz = riser_kernels::contact::Hertz::same_material(1e7, 0.22, 0.0);
    let k = hertz.stiffness(scene.diameter / 4.0);
    let energy = 0.25 * scene.particle_mass() * speed * speed;
    let (mut lo, mut hi) = (0.0, scene.diameter);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if 0.4 * k * mid.powf(2.5) - fc * mid < energy {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    hi
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// e from 0.01 to 0.999 and impacts from 1 mm/s to 10 m/s, with dt = t_c(v)/100 set
    /// through time.dt_fraction at reference_speed = v: the restitution is e within 1%
    /// (relative, i.e. 1e-4 absolute at e = 0.01), for any orientation and contact phase,
    /// and nothing stops.
    #[test]
    fn restitution_holds_from_0_01_to_0_999_and_up_to_10_m_per_s(
        e in 0.01f64..0.999, log_v in -3.0f64..1.0, theta in 0.0f64..std::f64::consts::PI, phi in 0.0f64..std::f64::consts::TAU, phase in 0.0f64..1.0,
    ) {
        let v = 10f64.powf(log_v);
        let scene = material(e, 1e7, None, &at_fraction(1.0 / STEPS_PER_IMPACT, v));
        let c = binary_collision(&scene, v, unit(theta, phi), phase).unwrap();
        let measured = rebound(&c);
        prop_assert!((measured / e - 1.0).abs() < 0.01, "e = {e}, v = {v}: measured {measured}");
        prop_assert!(c.max_overlap.is_finite() && c.max_overlap < 0.25 * D, "{c:?}");
    }

    /// Young's modulus from 1e5 to 1e11 Pa (10^-2 to 10^4 times the paper's), dt from
    /// dt_fraction at the impact speed: restitution within 1%. Speeds reach 10 m/s, or
    /// less for soft materials where an elastic impact would overlap more than 0.3 d
    /// (0.222 d at 10 m/s for 10 MPa; overlap scales as v^{4/5} E^{-2/5}).
    #[test]
    fn restitution_holds_from_1e5_to_1e11_pa(
        log_e_modulus in 5.0f64..11.0, e in 0.3f64..0.99, speed_share in 0.0f64..1.0, phase in 0.0f64..1.0,
    ) {
        let youngs = 10f64.powf(log_e_modulus);
        let v_max = (10.0 * (0.3f64 / 0.222).powf(1.25) * (youngs / 1e7).sqrt()).min(10.0);
        let v = 1e-3 * (v_max / 1e-3).powf(speed_share);
        let scene = material(e, youngs, None, &at_fraction(1.0 / STEPS_PER_IMPACT, v));
        let c = binary_collision(&scene, v, [0.0, 1.0, 0.0], phase).unwrap();
        let measured = rebound(&c);
        prop_assert!((measured / e - 1.0).abs() < 0.01, "E = {youngs:e}, e = {e}, v = {v}: measured {measured}");
        prop_assert!(c.max_overlap < 0.31 * D, "{c:?}");
    }

    /// Square-force cohesion up to Bond number F_c/(m g) = 1e4 (F_c = 42 µN, 62x the
    /// paper's): an impact below the capture speed sticks and stays stuck with a finite
    /// state and an overlap bounded by the energy balance; one at twice it rebounds with
    /// a finite restitution below e.
    #[test]
    fn cohesion_up_to_bond_number_1e4_sticks_and_stays_finite(
        log_bond in 0.0f64..4.0, below in 0.05f64..0.9, theta in 0.0f64..std::f64::consts::PI, phi in 0.0f64..std::f64::consts::TAU, phase in 0.0f64..1.0,
    ) {
        let probe = material(0.97, 1e7, None, "dt = 1.0e-7");
        let fc = 10f64.powf(log_bond) * probe.particle_mass() * 9.8;
        let scene = material(0.97, 1e7, Some(fc), "dt = 1.0e-7");
        let v_crit = capture_speed_formula(&scene).unwrap().speed;
        let v = below * v_crit;
        let stuck = binary_collision(&scene, v, unit(theta, phi), phase).unwrap();
        prop_assert_eq!(stuck.outcome, Outcome::Stuck, "Bo = {}, {} v_crit = {} m/s", 10f64.powf(log_bond), below, v);
        let bound = cohesive_max_overlap(&scene, v, fc);
        prop_assert!(stuck.max_overlap.is_finite() && stuck.max_overlap <= 1.02 * bound, "{stuck:?} vs {bound:e}");
        let fast = binary_collision(&scene, 2.0 * v_crit, unit(theta, phi), phase).unwrap();
        let e_fast = rebound(&fast);
        prop_assert!(e_fast.is_finite() && e_fast > 0.0 && e_fast < 0.97, "{fast:?}");
    }
}

/// The hardest legitimate impact: 10 m/s between two of the paper's grains overlaps
/// 0.222 d at its peak (physics.md §3.4's δ_max), under half the 0.5 bound, and keeps e.
#[test]
fn a_10_m_per_s_impact_of_the_paper_material_passes_the_overlap_bound() {
    let scene = material(0.97, 1e7, None, &at_fraction(0.02, 10.0));
    let c = binary_collision(&scene, 10.0, [1.0, 0.0, 0.0], 0.5).unwrap();
    let hertz = riser_kernels::contact::Hertz::same_material(1e7, 0.22, 0.0);
    let delta = hertz.max_overlap(10.0, D / 4.0, scene.particle_mass() / 2.0);
    assert!((delta / D - 0.222).abs() < 1e-3, "{}", delta / D);
    assert!((c.max_overlap / delta - 1.0).abs() < 0.02, "{} vs {delta}", c.max_overlap);
    assert!(c.max_overlap / D < 0.5 * riser::sim::MAX_OVERLAP_RATIO, "{}", c.max_overlap / D);
    assert!((rebound(&c) / 0.97 - 1.0).abs() < 0.01);
}

/// Too soft for the speed: E = 1e5 Pa at 10 m/s would overlap 1.4 d elastically. The
/// step is fine (dt_fraction at 10 m/s), so the overlap bound stops the run and says the
/// material, not the step, is the problem.
#[test]
fn a_too_soft_material_for_the_speed_stops_at_the_overlap_bound() {
    let scene = material(0.97, 1e5, None, &at_fraction(0.01, 10.0));
    let error = binary_collision(&scene, 10.0, [1.0, 0.0, 0.0], 0.5).unwrap_err();
    let SimError::Overlap(report) = &error else { panic!("expected Overlap, got {error}") };
    assert!(report.ratio > 0.5 && report.ratio < 0.52, "{report:?}");
    assert!(report.elastic_ratio.unwrap() > 1.3, "{report:?}");
    let message = error.to_string();
    println!("{message}");
    for needle in [
        "particles 0 and 1 overlap by 50.",
        "more than the 50.0% bound",
        "They met at 1.000e1 m/s",
        "too soft",
        "contact.youngs_modulus",
    ] {
        assert!(message.contains(needle), "missing {needle:?} in\n{message}");
    }
}

/// Very stiff: E = 1e11 Pa with the paper's dt = 1e-7 s resolves a 1 m/s collision in
/// 1.8 steps. `riser check` refuses it with the fix; forced, the run stops at the first
/// contact it cannot resolve; with the fix, collisions are right.
#[test]
fn a_very_stiff_material_is_refused_a_coarse_step_and_runs_with_dt_fraction() {
    let scene = material(0.97, 1e11, None, "dt = 1.0e-7");
    let refusal = scene.check_time_step().unwrap_err();
    for needle in [
        "time.dt = 1e-7 s",
        "in 1.8 steps, fewer than 10",
        "lower time.dt to <=",
        "time.dt_fraction <= 0.02",
        "--force",
    ] {
        assert!(refusal.contains(needle), "missing {needle:?} in\n{refusal}");
    }
    let dir = scratch_dir("stiff");
    let path = dir.join("stiff.toml");
    std::fs::write(&path, material_text(0.97, 1e11, None, "dt = 1.0e-7")).unwrap();
    let (ok, _, stderr) = riser(&["check", path.to_str().unwrap()]);
    assert!(!ok && stderr.contains("fewer than 10"), "{stderr}");
    // Forced: the runtime check stops the first 1 m/s contact.
    match binary_collision(&scene, 1.0, [1.0, 0.0, 0.0], 0.5) {
        Err(SimError::Unresolved(r)) => assert!(r.rate > 1.0, "{r:?}"),
        other => panic!("expected a stop, got {other:?}"),
    }
    let fixed = material(0.97, 1e11, None, &at_fraction(0.02, 1.0));
    assert!(fixed.check_time_step().is_ok());
    for v in [0.01, 1.0, 10.0] {
        let e = rebound(&binary_collision(&fixed, v, [0.0, 0.0, 1.0], 0.3).unwrap());
        assert!((e / 0.97 - 1.0).abs() < 0.01, "v = {v}: e = {e}");
    }
}

// ---------------------------------------------------------------------------------------
// 3. Coincident particles and the periodic seam.
// ---------------------------------------------------------------------------------------

/// Every column in id order, as bits.
fn bits(sim: &Simulation) -> Vec<[u64; 9]> {
    let p = sim.particles();
    sim.slots_by_id()
        .iter()
        .map(|&k| {
            let k = k as usize;
            [p.x[k], p.y[k], p.z[k], p.vx[k], p.vy[k], p.vz[k], p.fx[k], p.fy[k], p.fz[k]].map(f64::to_bits)
        })
        .collect()
}

fn with_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap().install(f)
}

/// `list` with its storage order reversed (ids unchanged).
fn reversed(list: &[(u64, [f64; 3], [f64; 3])]) -> Vec<(u64, [f64; 3], [f64; 3])> {
    list.iter().rev().copied().collect()
}

/// 5,832 coincident pairs on a lattice 3 d apart (11,664 particles, so every parallel
/// loop splits). With the default bounds the first step stops on a 100% overlap, naming
/// the same pair for any storage order and thread count. With the bounds lifted, the
/// kernel's fixed normal (+x from the lower id to the higher) pushes each pair apart
/// along x: the lower id to -x, the higher to +x, symmetrically, y and z untouched, bit
/// for bit the same for 1 or 2 threads and either storage order.
#[test]
fn coincident_particles_are_pushed_apart_along_x_deterministically() {
    let scene = material(0.97, 1e7, None, "dt = 1.0e-7");
    let n = 18;
    let edge = 3.0 * D * n as f64;
    let mut list = Vec::new();
    for k in 0..n * n * n {
        let centre = [k % n, (k / n) % n, k / (n * n)].map(|i| (i as f64 + 0.5) * 3.0 * D);
        // Ids interleaved so the lower id is sometimes stored first, sometimes second.
        let (a, b) = if k % 2 == 0 { (2 * k, 2 * k + 1) } else { (2 * k + 1, 2 * k) };
        list.push((a as u64, centre, [0.0; 3]));
        list.push((b as u64, centre, [0.0; 3]));
    }
    let m = scene.particle_mass();
    let build = |l: &[(u64, [f64; 3], [f64; 3])], limits: Limits| {
        let mut sim = pair_sim(scene.clone(), [edge; 3], particles(l, m));
        sim.set_limits(limits);
        sim
    };
    let stopped = |l: &[(u64, [f64; 3], [f64; 3])], threads: usize| {
        with_threads(threads, || build(l, Limits::default()).step().unwrap_err())
    };
    let error = stopped(&list, 1);
    let SimError::Overlap(report) = &error else { panic!("expected Overlap, got {error}") };
    assert_eq!(report.ratio, 1.0);
    assert_eq!(report.ids, (0, 1), "the first pair on ties");
    assert!(error.to_string().contains("placed overlapping"), "{error}");
    assert_eq!(stopped(&list, 2), error);
    assert_eq!(stopped(&reversed(&list), 2), error);

    let run = |l: &[(u64, [f64; 3], [f64; 3])], threads: usize| {
        let mut sim = build(l, NO_LIMITS);
        with_threads(threads, || {
            for _ in 0..5 {
                sim.step().unwrap();
            }
        });
        sim
    };
    let sim = run(&list, 1);
    assert!(finite(sim.particles()));
    let slots = sim.slots_by_id();
    let p = sim.particles();
    for k in 0..n * n * n {
        let centre = list[2 * k].1;
        let (lo, hi) = (slots[2 * k] as usize, slots[2 * k + 1] as usize);
        assert!(p.x[lo] < centre[0] && p.x[hi] > centre[0], "pair {k}: {} {} around {}", p.x[lo], p.x[hi], centre[0]);
        let (dl, dh) = (centre[0] - p.x[lo], p.x[hi] - centre[0]);
        assert!((dl / dh - 1.0).abs() < 1e-9, "pair {k}: {dl:e} vs {dh:e}");
        assert_eq!(p.vx[lo], -p.vx[hi]);
        for q in [lo, hi] {
            assert_eq!([p.y[q], p.z[q], p.vy[q], p.vz[q]], [centre[1], centre[2], 0.0, 0.0]);
        }
    }
    let reference = bits(&sim);
    assert_eq!(bits(&run(&list, 2)), reference);
    assert_eq!(bits(&run(&reversed(&list), 2)), reference);
}

/// Separations too small for s² (1e-170 m: s² underflows to 0) take the fixed x normal;
/// any s² > 0 (1e-150 m, s² = 1e-300) keeps its own direction. Both stay finite. (The
/// pair sits at y = 0, where positions this close are representable.)
#[test]
fn nearly_coincident_particles_stay_finite() {
    let scene = material(0.97, 1e7, None, "dt = 1.0e-7");
    let m = scene.particle_mass();
    let c = 4.0 * D;
    for (gap, axis) in [(1e-170, 0usize), (1e-150, 1)] {
        let list = [(0, [c, 0.0, c], [0.0; 3]), (1, [c, gap, c], [0.0; 3])];
        let mut sim = pair_sim(scene.clone(), [8.0 * D; 3], particles(&list, m));
        sim.set_limits(NO_LIMITS);
        let state = pair_state(sim.particles(), sim.periodic_box(), 0, 1);
        assert!(state.normal.iter().all(|v| v.is_finite()) && state.normal[axis] == 1.0, "{gap:e}: {state:?}");
        sim.step().unwrap();
        assert!(finite(sim.particles()), "{gap:e}");
        let p = sim.particles();
        let moved = [p.vx[1] - p.vx[0], p.vy[1] - p.vy[0], p.vz[1] - p.vz[0]];
        assert!(moved[axis] > 0.0 && moved.iter().enumerate().all(|(a, v)| a == axis || *v == 0.0), "{moved:?}");
    }
}

/// Pairs across the x seam, in three ways: one particle exactly at x = 0; one at
/// x = L - tiny (1 ulp below L); one that wraps from just above 0 to exactly x = L.
/// Each pair's force equals that of the same pair translated to the middle of the box
/// (to round-off of the positions), nothing turns NaN, and 4,800 such pairs (9,600
/// particles, so the loops split) evolve bit for bit alike on 1 and 2 threads and in
/// two storage orders, and alike in two fresh runs.
#[test]
fn pairs_across_the_periodic_seam_behave_like_interior_pairs() {
    let scene = material(0.97, 1e7, Some(680e-9), "dt = 1.0e-7");
    let m = scene.particle_mass();
    let (ny, nz) = (60, 80);
    let edge = [10.0 * D, 1.5 * D * ny as f64, 1.5 * D * nz as f64];
    let l = edge[0];
    let below_l = f64::from_bits(l.to_bits() - 1);
    let s = 0.98 * D;
    let mut seam = Vec::new();
    let mut interior = Vec::new();
    for k in 0..ny * nz {
        let (y, z) = (((k % ny) as f64 + 0.5) * 1.5 * D, ((k / ny) as f64 + 0.5) * 1.5 * D);
        let v = 0.01 * (1.0 + (k % 7) as f64);
        let (a, b, va, vb) = match k % 3 {
            // a at exactly 0, b at L - s (across the seam, to a's left): closing.
            0 => ([0.0, y, z], [l - s, y, z], [-v, 0.0, 0.0], [v, 0.0, 0.0]),
            // a at L - 1 ulp, b at s - 1 ulp, just beyond the seam to a's right.
            1 => ([below_l, y, z], [s - (l - below_l), y, z], [v, 0.0, 0.0], [-v, 0.0, 0.0]),
            // a just above 0, drifting down by 2e-20 m so that its first wrap rounds to
            // exactly L; b, not yet touching, closes in from the right.
            _ => ([1e-20, y, z], [1.0001 * D, y, z], [-2e-20 / scene.dt, 0.0, 0.0], [-v, 0.0, 0.0]),
        };
        seam.push((2 * k as u64, a, va));
        seam.push((2 * k as u64 + 1, b, vb));
        let shift = |p: [f64; 3]| [(p[0] + 0.5 * l) % l, p[1], p[2]];
        interior.push((2 * k as u64, shift(a), va));
        interior.push((2 * k as u64 + 1, shift(b), vb));
    }
    let build = |list: &[(u64, [f64; 3], [f64; 3])]| pair_sim(scene.clone(), edge, particles(list, m));

    // The wrap case lands on exactly L after one step.
    let mut one = build(&seam);
    one.step().unwrap();
    let slot = one.slots_by_id()[4] as usize;
    assert_eq!(one.particles().x[slot], l, "particle 4 should sit exactly at L after wrapping");

    let run = |list: &[(u64, [f64; 3], [f64; 3])], threads: usize| {
        let mut sim = build(list);
        with_threads(threads, || {
            for _ in 0..200 {
                sim.step().unwrap();
            }
        });
        sim
    };
    let a = run(&seam, 1);
    let b = run(&interior, 1);
    assert!(finite(a.particles()) && finite(b.particles()));
    assert!(a.history().collisions >= 2 * (ny * nz / 3) as u64, "collisions {}", a.history().collisions);
    assert_eq!(a.history().collisions, b.history().collisions);
    let (sa, sb) = (a.slots_by_id(), b.slots_by_id());
    for id in 0..2 * ny * nz {
        let (i, j) = (sa[id] as usize, sb[id] as usize);
        let (pa, pb) = (a.particles(), b.particles());
        let scale = pa.vx.iter().fold(1e-3f64, |x, v| x.max(v.abs()));
        assert!((pa.vx[i] - pb.vx[j]).abs() < 1e-9 * scale, "id {id}: {} vs {}", pa.vx[i], pb.vx[j]);
        let dx = riser_kernels::PeriodicBox::minimum_image(pa.x[i] - pb.x[j], l, 0.5 * l).abs();
        assert!((dx - 0.5 * l).abs() < 1e-12 * l, "id {id}: moved {dx:e} from its interior twin");
        assert_eq!([pa.y[i].to_bits(), pa.z[i].to_bits()], [pb.y[j].to_bits(), pb.z[j].to_bits()]);
    }
    let reference = bits(&a);
    assert_eq!(bits(&run(&seam, 1)), reference, "a fresh run");
    assert_eq!(bits(&run(&seam, 2)), reference, "2 threads");
    assert_eq!(bits(&run(&reversed(&seam), 2)), reference, "reversed storage");
}

// ---------------------------------------------------------------------------------------
// 4. Zero, one and a million particles.
// ---------------------------------------------------------------------------------------

/// A small CFD-DEM scene: `count` of the paper's grains in a 12 x 24 x 12 d box of 2 d
/// cells (6 x 12 x 6), gas at U = 0.43 m/s, gravity, 100 DEM steps per fluid step;
/// `gas_extra` adds lines to `[gas]`.
fn gas_scene_text(count: usize, duration: f64, gas_extra: &str) -> String {
    format!(
        r#"
format = 1
name = "small_gas"
seed = 7

[particles]
diameter = "69 um"
density = 2500.0
count = {count}

[box]
size = ["12 d", "24 d", "12 d"]

[contact]
model = "hertz"
restitution = 0.97
youngs_modulus = 1.0e7
poisson_ratio = 0.22

[cohesion]
model = "square_force"
force = 680e-9

[gravity]
acceleration = [0.0, -9.8, 0.0]

[gas]
density = 0.97
viscosity = 1.8335e-5
superficial_velocity = 0.43
cell_size = "2 d"
dt = 1.0e-5
pressure_tolerance = 1.0e-10
{gas_extra}

[time]
dt = 1.0e-7
duration = {duration:e}

[output]
interval = 2.0e-5
"#
    )
}

/// A DEM-only scene of `count` grains at 2 cm/s in a 10 d box.
fn dem_scene_text(count: usize, duration: f64) -> String {
    riser::COOLING_SCENE
        .replace("solid_fraction = 0.01", &format!("count = {count}"))
        .replace(r#"size = ["30 d", "120 d", "30 d"]"#, r#"size = ["10 d", "10 d", "10 d"]"#)
        .replace("duration = 0.25", &format!("duration = {duration:e}"))
        .replace("interval = 1.0e-3", "interval = 2.0e-5")
}

fn options(until: Option<f64>, every_steps: u64) -> RunOptions {
    RunOptions {
        until,
        checkpoint: Some(CheckpointPolicy { every_steps: Some(every_steps), every_seconds: None, keep: 100 }),
        ..RunOptions::default()
    }
}

/// Runs `text` straight to its end in one directory, and in another to `split` then
/// resumed (with the scene's own output settings) to the end: the final checkpoints and
/// time series must be byte-identical.
fn straight_and_resumed(name: &str, text: &str, split: f64, every_steps: u64) -> Simulation {
    let dir = scratch_dir(name);
    let scene = Scene::parse(text).unwrap();
    let straight = dir.join("straight");
    let summary = riser::run::start(text, scene.clone(), &straight, &options(None, every_steps)).unwrap();
    assert!(summary.steps > 0);
    let split_dir = dir.join("split");
    let first = riser::run::start(text, scene.clone(), &split_dir, &options(Some(split), every_steps)).unwrap();
    assert!(first.steps > 0 && first.steps < summary.steps, "{first:?}");
    let resumed = riser::run::resume(&split_dir, None, &options(None, every_steps)).unwrap();
    assert_eq!(first.steps + resumed.steps, summary.steps);
    let newest = |d: &Path| riser_checkpoints::list(&d.join("checkpoints")).unwrap().pop().unwrap();
    assert_eq!(std::fs::read(newest(&straight)).unwrap(), std::fs::read(newest(&split_dir)).unwrap(), "{name}");
    let series = |d: &Path| std::fs::read_to_string(d.join(riser::run::SERIES_FILE)).unwrap();
    assert_eq!(series(&straight), series(&split_dir), "{name}");
    assert!(!series(&straight).contains("NaN") && !series(&straight).contains("inf"), "{}", series(&straight));
    let checkpoint = riser_checkpoints::Checkpoint::open(&newest(&straight)).unwrap();
    let state = checkpoint.access::<riser::run::state::ArchivedSimState>(riser::run::state::STATE_SCHEMA).unwrap();
    state.restore(scene).unwrap()
}

/// An empty box, DEM only and with gas: runs, checkpoints, resumes bit for bit; the gas
/// stays uniform at U with G carrying only its own weight.
#[test]
fn zero_particles_run_checkpoint_and_resume() {
    let dem = straight_and_resumed("zero-dem", &dem_scene_text(0, 2e-5), 0.9e-5, 50);
    assert_eq!(dem.particles().len(), 0);
    assert_eq!(dem.clock().step, 200);
    let gas = straight_and_resumed("zero-gas", &gas_scene_text(0, 6e-5, ""), 3e-5, 200);
    let g = gas.gas().unwrap();
    assert_eq!(g.fluid_steps, 6);
    assert!(g.state.vel[1].iter().all(|v| (v - 0.43).abs() < 1e-12), "the empty gas stays uniform");
    assert!((g.state.mean_gradient / (0.97 * 9.8) - 1.0).abs() < 1e-6, "G = {}", g.state.mean_gradient);
}

/// One particle, DEM only (it flies freely through the seams) and with gas (it settles
/// against the flow): runs, checkpoints, resumes bit for bit.
#[test]
fn one_particle_runs_checkpoints_and_resumes() {
    let text = dem_scene_text(1, 2e-4).replace("granular_temperature = 4.0e-4", "granular_temperature = 1.0");
    let dem = straight_and_resumed("one-dem", &text, 0.77e-4, 300);
    assert_eq!(dem.particles().len(), 1);
    assert!(finite(dem.particles()));
    let start = Simulation::new(Scene::parse(&text).unwrap()).unwrap();
    assert_eq!(start.particles().vx, dem.particles().vx, "a lone particle keeps its velocity");
    let gas = straight_and_resumed("one-gas", &gas_scene_text(1, 6e-5, ""), 3e-5, 200);
    assert!(finite(gas.particles()));
    assert!(gas.particles().vy[0] > 0.0, "the gas lifts it: vy = {}", gas.particles().vy[0]);
}

/// A million particles at solid fraction 0.01 (a 236 x 944 x 236 d box): placed, and a
/// couple of steps, without error.
#[test]
fn a_million_particles_take_a_few_steps() {
    let text =
        riser::COOLING_SCENE.replace(r#"size = ["30 d", "120 d", "30 d"]"#, r#"size = ["236 d", "944 d", "236 d"]"#);
    let scene = Scene::parse(&text).unwrap();
    assert!(scene.particle_count >= 1_000_000, "{}", scene.particle_count);
    let started = std::time::Instant::now();
    let mut sim = Simulation::new(scene).unwrap();
    for _ in 0..2 {
        sim.step().unwrap();
    }
    println!("{} particles: placed and 2 steps in {:.2?}", sim.particles().len(), started.elapsed());
    assert_eq!(sim.clock().step, 2);
    assert!(finite(sim.particles()));
    assert!(sim.neighbour_pairs() > 0);
}

// ---------------------------------------------------------------------------------------
// 5. The gas at its extremes.
// ---------------------------------------------------------------------------------------

fn assert_gas_healthy(sim: &Simulation) {
    let gas = sim.gas().unwrap();
    let s = &gas.state;
    assert!(s.vel.iter().chain([&s.pressure, &s.eps]).all(|c| c.iter().all(|v| v.is_finite())), "gas not finite");
    assert!(s.mean_gradient.is_finite());
    assert!(s.eps.iter().all(|&e| (riser_kernels::coupling::MIN_GAS_FRACTION..=1.0).contains(&e)), "eps out of range");
    let ledger = gas.ledger;
    for a in 0..3 {
        let residual = ledger.change[a] - ledger.external[a];
        assert!(residual.abs() <= 1e-10 * ledger.scale, "axis {a}: {ledger:?}");
    }
    assert!(finite(sim.particles()));
}

/// 14 grains packed face-centred-cubic (nearest neighbours 1.0005 d apart, not
/// overlapping) with their centres in one 2 d cell: 92% of the cell's volume under
/// particle-in-cell deposition. The cell's gas fraction is floored at 0.36 (random close
/// packing); the fields stay finite and the momentum ledger exact over several fluid
/// steps, and the packing report names the cell.
#[test]
fn a_cell_packed_beyond_random_close_packing_is_floored() {
    let text = gas_scene_text(14, 1e-3, "");
    let mut scene = Scene::parse(&text).unwrap();
    let a = 1.0005 * std::f64::consts::SQRT_2 * D;
    let cell = [2.0, 10.0, 4.0].map(|c| c * D);
    let mut list = Vec::new();
    for i in 0..3 {
        for j in 0..3 {
            for k in 0..3 {
                if (i + j + k) % 2 == 0 {
                    let x = [i, j, k].map(|n| n as f64 * 0.5 * a);
                    list.push((
                        list.len() as u64,
                        [cell[0] + x[0] + 1e-9, cell[1] + x[1] + 1e-9, cell[2] + x[2] + 1e-9],
                        [0.0; 3],
                    ));
                }
            }
        }
    }
    assert_eq!(list.len(), 14);
    assert!(list.iter().all(|p| (0..3).all(|a| p.1[a] >= cell[a] && p.1[a] < cell[a] + 2.0 * D)));
    scene.particle_count = list.len();
    let mut sim = Simulation::from_particles(scene.clone(), particles(&list, scene.particle_mass())).unwrap();
    for _ in 0..5 {
        sim.step().unwrap();
        assert_gas_healthy(&sim);
    }
    let packing = sim.gas().unwrap().packing;
    assert!(packing.floored_cells >= 1, "{packing:?}");
    assert!(packing.densest_gas_fraction < 0.1, "{packing:?}");
    assert_eq!(packing.densest_cell, [1, 5, 2]);
}

static NOTES: std::sync::Mutex<Vec<String>> = std::sync::Mutex::new(Vec::new());

fn note(message: &str) {
    NOTES.lock().unwrap().push(message.to_owned());
}

/// 1 d cells (the smallest allowed) at solid fraction 0.1: a cell holding two centres
/// has more particle volume than itself. The run floors those cells, says so once, and
/// finishes with finite fields.
#[test]
fn a_run_with_overfull_cells_says_so_once_and_finishes() {
    let text = gas_scene_text(660, 5e-5, "").replace(r#"cell_size = "2 d""#, r#"cell_size = "1 d""#);
    let scene = Scene::parse(&text).unwrap();
    let dir = scratch_dir("overfull");
    let options = RunOptions { notify: note, ..options(None, 1000) };
    riser::run::start(&text, scene, &dir.join("run"), &options).unwrap();
    let notes: Vec<String> = NOTES.lock().unwrap().iter().filter(|n| n.contains("gas cell")).cloned().collect();
    assert_eq!(notes.len(), 1, "{notes:?}");
    assert!(notes[0].contains("floored at 0.36") && notes[0].contains("random close packing"), "{}", notes[0]);
    let checkpoint = riser_checkpoints::list(&dir.join("run/checkpoints")).unwrap().pop().unwrap();
    let opened = riser_checkpoints::Checkpoint::open(&checkpoint).unwrap();
    let state = opened.access::<riser::run::state::ArchivedSimState>(riser::run::state::STATE_SCHEMA).unwrap();
    let sim = state.restore(Scene::parse(&text).unwrap()).unwrap();
    let eps = &sim.gas().unwrap().state.eps;
    assert!(eps.iter().all(|e| e.is_finite() && *e >= riser_kernels::coupling::MIN_GAS_FRACTION));
    assert!(eps.iter().any(|&e| e == riser_kernels::coupling::MIN_GAS_FRACTION), "some cell is floored");
    // Step by step: finite, and the momentum ledger still exact.
    let mut sim = Simulation::new(Scene::parse(&text).unwrap()).unwrap();
    for _ in 0..5 {
        sim.step().unwrap();
        assert!(sim.gas().unwrap().packing.floored_cells > 0);
        assert_gas_healthy(&sim);
    }
}

/// A particle exactly at the box's upper corner (x = L, y = L, as a wrap can leave it)
/// deposits into and reads from valid cells under both coupling schemes.
#[test]
fn a_particle_exactly_at_the_upper_seam_couples_to_the_gas() {
    for coupling in ["particle_in_cell", "linear_hat"] {
        let text = gas_scene_text(1, 1e-3, &format!("coupling = \"{coupling}\""));
        let scene = Scene::parse(&text).unwrap();
        let [lx, ly, lz] = scene.box_size;
        let list = [(0, [lx, ly, 0.5 * lz], [0.0; 3])];
        let mut sim = Simulation::from_particles(scene.clone(), particles(&list, scene.particle_mass())).unwrap();
        for _ in 0..3 {
            sim.step().unwrap();
            assert_gas_healthy(&sim);
        }
        let solid: f64 = sim.gas().unwrap().state.eps.iter().map(|e| 1.0 - e).sum();
        let expected = std::f64::consts::PI / 6.0 * D.powi(3) / (2.0 * D).powi(3);
        assert!((solid / expected - 1.0).abs() < 1e-9, "{coupling}: deposited {solid} cell volumes");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// A fluid step is accepted exactly when it is within the smallest of the limits
    /// `riser check` prints (advection at CFL 0.3, explicit viscous stress, particle
    /// displacement), over cell sizes and viscosities that make each one bind; a refusal
    /// names gas.dt, its value, the binding limit, and the fix.
    #[test]
    fn a_fluid_step_beyond_its_limits_is_refused_at_load(
        log_dt in -6.0f64..-3.0, cell in 1u32..4, log_mu in -5.5f64..-3.5,
    ) {
        let dt = 10f64.powf(log_dt);
        let mu = 10f64.powf(log_mu);
        let text = gas_scene_text(10, 1e-3, "")
            .replace("dt = 1.0e-5", &format!("dt = {dt:e}"))
            .replace("viscosity = 1.8335e-5", &format!("viscosity = {mu:e}"))
            .replace(r#"cell_size = "2 d""#, &format!("cell_size = \"{} d\"", [1, 2, 4][cell as usize - 1]))
            .replace(r#"size = ["12 d", "24 d", "12 d"]"#, r#"size = ["16 d", "32 d", "16 d"]"#);
        let accepting = text.replace(&format!("dt = {dt:e}\n"), "dt = 1.0e-7\n");
        let probe = Scene::parse(&accepting).unwrap();
        let limits = riser::scene::FluidLimits::new(&probe, probe.gas.as_ref().unwrap());
        let (binding, limit) = limits.smallest();
        match Scene::parse(&text) {
            Ok(scene) => prop_assert!(scene.gas.unwrap().dt <= limit, "{dt:e} > {limit:e} accepted"),
            Err(e) => {
                prop_assert!(dt > limit, "{dt:e} <= {limit:e} refused: {e}");
                let message = e.to_string();
                prop_assert!(message.contains(&format!("`gas.dt` = {dt:?} is invalid")), "{message}");
                prop_assert!(message.contains(&format!("{binding} limit {limit:.3e} s, so it is refused")), "{message}");
                prop_assert!(message.contains(&format!("use gas.dt <= {limit:.3e} s")), "{message}");
            }
        }
    }
}

/// A pressure solve that hits its iteration cap stops the run with the solver's numbers
/// and the fix, and keeps the last good checkpoint: a run with checkpoints is resumed
/// under a scene whose only change is `pressure_max_iterations = 1` (a solver setting,
/// so the resume is allowed), through the library and the command line.
#[test]
fn a_pressure_solve_that_does_not_converge_stops_and_keeps_the_checkpoint() {
    let dir = scratch_dir("unconverged");
    // The exact projection's PCG (the split projection's solve is direct).
    let text = gas_scene_text(40, 3e-4, "projection = \"exact\"");
    let run = dir.join("run");
    riser::run::start(&text, Scene::parse(&text).unwrap(), &run, &options(Some(4e-5), 200)).unwrap();
    let checkpoints = riser_checkpoints::list(&run.join("checkpoints")).unwrap();
    let kept = checkpoints.last().unwrap().clone();
    let capped =
        text.replace("pressure_tolerance = 1.0e-10", "pressure_tolerance = 1.0e-10\npressure_max_iterations = 1");
    let error = riser::run::resume(&run, Some(Scene::parse(&capped).unwrap()), &options(None, 100)).unwrap_err();
    let RunError::Sim { error: SimError::Gas(gas_error), last_checkpoint } = &error else { panic!("{error}") };
    assert!(matches!(gas_error, riser::sim::gas::GasError::Solver { max_iterations: 1, .. }), "{gas_error:?}");
    assert_eq!(last_checkpoint.as_ref(), Some(&kept));
    assert_eq!(riser_checkpoints::list(&run.join("checkpoints")).unwrap(), checkpoints, "nothing new written");
    let message = error.to_string();
    println!("{message}");
    for needle in [
        "gas pressure solve failed",
        "did not converge",
        "raise gas.pressure_max_iterations (now 1)",
        &format!("the last good checkpoint is kept: {}", kept.display()),
    ] {
        assert!(message.contains(needle), "missing {needle:?} in\n{message}");
    }
    let capped_path = dir.join("capped.toml");
    std::fs::write(&capped_path, &capped).unwrap();
    let (ok, _, stderr) = riser(&["resume", run.to_str().unwrap(), "--scene", capped_path.to_str().unwrap()]);
    assert!(!ok && stderr.contains("raise gas.pressure_max_iterations (now 1)"), "{stderr}");
    assert!(stderr.contains(&format!("the last good checkpoint is kept: {}", kept.display())), "{stderr}");
    // The same run resumed with its own scene still finishes: the checkpoint is good.
    riser::run::resume(&run, None, &options(Some(8e-5), 200)).unwrap();
}

/// An unreachable tolerance (1e-300) stalls the first solve at the round-off floor: the
/// run stops at once, saying so and which setting to loosen.
#[test]
fn an_unreachable_pressure_tolerance_stops_the_first_fluid_step() {
    let dir = scratch_dir("tolerance");
    let text = gas_scene_text(40, 3e-4, "projection = \"exact\"")
        .replace("pressure_tolerance = 1.0e-10", "pressure_tolerance = 1.0e-300");
    let error =
        riser::run::start(&text, Scene::parse(&text).unwrap(), &dir.join("run"), &options(None, 200)).unwrap_err();
    let message = error.to_string();
    println!("{message}");
    let RunError::Sim { last_checkpoint: None, .. } = &error else { panic!("{error}") };
    for needle in ["gas pressure solve failed", "loosen gas.pressure_tolerance", "(no checkpoint had been written yet)"]
    {
        assert!(message.contains(needle), "missing {needle:?} in\n{message}");
    }
}

/// A NaN in the gas velocity stops the next fluid step in the pressure solve's input
/// check, naming the field and cell; it never reaches the particles.
#[test]
fn a_non_finite_gas_field_stops_the_fluid_step() {
    let scene = Scene::parse(&gas_scene_text(40, 1e-3, "")).unwrap();
    let mut sim = Simulation::new(scene).unwrap();
    sim.step().unwrap();
    sim.gas_fields_mut().unwrap().vel[0][17] = f64::NAN;
    let error = sim.step().unwrap_err();
    let message = error.to_string();
    assert!(matches!(error, SimError::Gas(_)), "{message}");
    assert!(message.contains("not finite") && message.contains("reduce gas.dt"), "{message}");
    assert!(finite(sim.particles()));
}
