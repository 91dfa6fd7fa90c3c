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
use riser::collision::{binary_collision, binary_collision_with, capture_speed_formula, Collision, Outcome};
use riser::run::{RunError, RunOptions};
use riser::scene::{CheckpointPolicy, GasSpec, Scene};
use riser::sim::{Limits, SimError};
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
        if first_contact.is_none() && pair_state(&sim.particles, &sim.bx, 0, 1).overlap > 0.0 {
            first_contact = Some(sim.clock.step);
        }
        match sim.step() {
            Ok(()) => assert!(sim.clock.step < 10, "no stop after 10 steps"),
            Err(e) => break e,
        }
    };
    let first_contact = first_contact.expect("the pair overlaps at some evaluation");
    assert_eq!(first_contact, 1);
    assert!(sim.clock.step - first_contact <= 1, "stopped at step {}", sim.clock.step);
    let SimError::Unresolved(report) = &error else { panic!("expected Unresolved, got {error}") };
    assert_eq!(report.ids, (0, 1));
    assert!((report.ratio / 0.05 - 1.0).abs() < 1e-6, "{report:?}");
    assert!(report.rate > 10.0, "{report:?}");
    assert!(finite(&sim.particles), "the state is left finite");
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
    unchecked.limits = NO_LIMITS;
    let before: f64 = unchecked.kinetic_energy().iter().sum();
    for _ in 0..3 {
        unchecked.step().unwrap();
    }
    let after: f64 = unchecked.kinetic_energy().iter().sum();
    assert!(after > 100.0 * before, "kinetic energy {before:e} -> {after:e} J");
}

/// Where the bound sits: a collision resolved by 1.5 steps (dt (ω + γ) ≈ 2.7 at its
/// peak for e near 1) rebounds faster than it came in when unchecked, and the check stops
/// it; one resolved by 5 steps (≈ 0.8) runs and keeps e within 2%. A strong dashpot adds
/// its rate γ to ω, so low restitution needs more steps: e = 0.01 at 12 steps runs.
#[test]
fn the_step_rate_bound_stops_before_energy_is_created() {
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
        let slot = sim.particles.id.iter().position(|&id| id == 137).unwrap();
        match what {
            "vx" => sim.particles.vx[slot] = value,
            "vy" => sim.particles.vy[slot] = value,
            "x" => sim.particles.x[slot] = value,
            _ => sim.particles.z[slot] = value,
        }
        let error = sim.step().unwrap_err();
        let SimError::NonFinite(report) = &error else { panic!("{what}: expected NonFinite, got {error}") };
        assert_eq!(report.id, 137, "{what}");
        assert_eq!(report.at.step, 1);
        let message = error.to_string();
        assert!(
            message.contains("particle 137 is no longer finite") && message.contains("lower time.dt"),
            "{message}"
        );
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
