//! Rigid planar walls: impacts keep the law's restitution and Hertz's contact time for
//! R* = R, m* = m; a sphere on a tilted floor rolls at 5/7 g sin θ below the Coulomb
//! angle and slides at g (sin θ - μ cos θ) above it; constant-torque rolling resistance
//! holds a sphere on a gentle slope and slows it on a steep one; elastic spheres in
//! walled boxes keep their energy and stay inside; a walled, frictional, cohesive bed is
//! the same for any thread count, skin and restart; bad [walls] settings are refused.

mod common;

use common::{riser, scratch_dir};
use proptest::prelude::*;
use riser::scene::Scene;
use riser::Simulation;
use riser_kernels::Particles;

const D: f64 = 69e-6;
const R: f64 = 0.5 * D;
const DENSITY: f64 = 2500.0;
const G: f64 = 9.8;

fn mass(radius: f64) -> f64 {
    DENSITY * 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3)
}

/// A scene of the paper's material in a `[x, y, z]`-diameter box walled in `axes`, with
/// extra sections `extra` (friction, gravity) and time step `dt`.
fn scene(size: [f64; 3], axes: &str, restitution: f64, extra: &str, dt: f64) -> Scene {
    let text = format!(
        "format = 1\n{extra_top}[particles]\ndiameter = \"69 um\"\ndensity = 2500.0\ncount = 1\n[box]\n\
         size = [\"{} d\", \"{} d\", \"{} d\"]\n[contact]\nmodel = \"hertz\"\nrestitution = {restitution:?}\n\
         youngs_modulus = 1.0e7\npoisson_ratio = 0.22\n[walls]\naxes = [{axes}]\n{extra}[time]\ndt = {dt:e}\n\
         duration = 1.0\n",
        size[0],
        size[1],
        size[2],
        extra_top = "",
    );
    Scene::parse(&text).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

fn one(position: [f64; 3], velocity: [f64; 3]) -> Particles {
    let mut p = Particles::with_capacity(1);
    p.push(0, position, velocity, R, mass(R));
    p
}

/// Sends a sphere at the floor y = 0 at `speed`; returns the rebound speed over the
/// impact speed and the time spent with overlap.
fn floor_impact(restitution: f64, speed: f64, dt: f64) -> (f64, f64) {
    let s = scene([6.0, 6.0, 6.0], "\"y\"", restitution, "", dt);
    let start = R + 0.5 * speed * dt * 10.0;
    let mut sim = Simulation::from_particles(s, one([3.0 * D, start, 3.0 * D], [0.0, -speed, 0.0])).unwrap();
    let mut in_contact = 0u64;
    for _ in 0..10_000_000 {
        sim.step().unwrap();
        let p = sim.particles();
        if p.y[0] < R {
            in_contact += 1;
        } else if p.vy[0] > 0.0 {
            let p = sim.particles();
            assert_eq!((p.vx[0], p.vz[0]), (0.0, 0.0), "a head-on impact stays head-on");
            return (p.vy[0] / speed, in_contact as f64 * dt);
        }
    }
    panic!("no rebound");
}

#[test]
fn normal_wall_impacts_keep_the_restitution_and_hertz_contact_time() {
    let speed = 0.05;
    for e in [0.3, 0.5, 0.9, 1.0] {
        let (measured, duration) = floor_impact(e, speed, 1e-9);
        println!("e = {e}: rebound {measured:.6}, contact {duration:.5e} s");
        assert!((measured - e).abs() < 1e-4, "e = {e}: rebound ratio {measured}");
        if e == 1.0 {
            // Hertz against a rigid plane of the same material: R* = R, m* = m.
            let s = scene([6.0, 6.0, 6.0], "\"y\"", 1.0, "", 1e-9);
            let expected = s.normal_law.elastic_collision_time(speed, R, mass(R));
            println!("elastic contact time {duration:.6e} s against Hertz's {expected:.6e} s");
            // To the step count's resolution (1e-9 s of 1.5e-5 s).
            assert!((duration / expected - 1.0).abs() < 2e-4, "{duration} vs {expected}");
            // A pair's R* and m* (half each) would give a time 2^{-1/5} away: the test
            // tells the wall's effective values apart.
            let pair = s.normal_law.elastic_collision_time(speed, 0.5 * R, 0.5 * mass(R));
            assert!((duration / pair - 1.0).abs() > 0.05);
        }
    }
}

/// A sphere resting on the floor y = 0 under gravity tilted by `angle` (about z) with
/// sections `friction`: its mean down-slope acceleration over 1-6 ms and its final
/// down-slope displacement [m].
fn on_a_slope(angle_deg: f64, friction: &str) -> (f64, f64) {
    let theta = angle_deg.to_radians();
    let gravity = format!("[gravity]\nacceleration = [{:e}, {:e}, 0.0]\n", G * theta.sin(), -G * theta.cos());
    let s = scene([6.0, 6.0, 6.0], "\"y\"", 0.3, &format!("{gravity}{friction}"), 2e-8);
    // Start at the static Hertz overlap for the normal load, so the sphere sits still.
    let load = mass(R) * G * theta.cos();
    let mut delta = 1e-7;
    for _ in 0..60 {
        let f = s_spring(&s, delta) - load;
        let df = (s_spring(&s, delta * (1.0 + 1e-6)) - s_spring(&s, delta)) / (delta * 1e-6);
        delta -= f / df;
    }
    let mut sim = Simulation::from_particles(s, one([3.0 * D, R - delta, 3.0 * D], [0.0; 3])).unwrap();
    let steps_per_ms = (1e-3 / 2e-8) as usize;
    let at = |ms: usize, sim: &mut Simulation| {
        while sim.clock().step < (ms * steps_per_ms) as u64 {
            sim.step().unwrap();
        }
        (sim.particles().vx[0], sim.particles().x[0])
    };
    let (v1, x0) = at(1, &mut sim);
    let (v6, x6) = at(6, &mut sim);
    ((v6 - v1) / 5e-3, x6 - x0)
}

fn s_spring(s: &Scene, overlap: f64) -> f64 {
    let law = riser_kernels::contact::Law::new(s.normal_law, s.restitution, None);
    law.spring_force(overlap, R, mass(R))
}

#[test]
fn a_sphere_on_a_tilted_floor_rolls_below_the_coulomb_angle_and_slides_above() {
    let mu = 0.3;
    let friction = format!("[friction]\nmodel = \"mindlin\"\ncoefficient = {mu}\n");
    // Rolling without slip needs tan θ <= 7/2 μ = 1.05, i.e. θ <= 46.4 degrees.
    for (angle, rolls) in [(10.0, true), (20.0, true), (40.0, true), (50.0, false), (60.0, false)] {
        let theta: f64 = f64::to_radians(angle);
        let expected = if rolls { 5.0 / 7.0 * G * theta.sin() } else { G * (theta.sin() - mu * theta.cos()) };
        let (a, _) = on_a_slope(angle, &friction);
        println!("{angle} deg: a = {a:.8} m/s^2, expected {expected:.8} ({})", if rolls { "rolls" } else { "slides" });
        assert!((a / expected - 1.0).abs() < 1e-5, "{angle} deg: {a} vs {expected}");
    }
    // Frictionless it slides at g sin θ.
    let (a, _) = on_a_slope(20.0, "");
    let expected = G * 20f64.to_radians().sin();
    assert!((a / expected - 1.0).abs() < 1e-6, "{a} vs {expected}");
}

#[test]
fn constant_torque_rolling_resistance_holds_a_gentle_slope_and_slows_a_steep_one() {
    let mu_r = 0.1;
    let friction = format!(
        "[friction]\nmodel = \"mindlin\"\ncoefficient = 0.5\nrolling = \"constant_torque\"\nrolling_coefficient = {mu_r}\n"
    );
    // Below tan θ = μ_r (5.7 degrees) the couple holds it.
    let (_, moved) = on_a_slope(3.0, &friction);
    println!("3 deg: moved {:.3e} d in 5 ms", moved / D);
    assert!(moved.abs() < 1e-3 * D, "held: {moved}");
    // Above, it rolls at 5/7 g (sin θ - μ_r cos θ).
    let theta = 20f64.to_radians();
    let expected = 5.0 / 7.0 * G * (theta.sin() - mu_r * theta.cos());
    let (a, _) = on_a_slope(20.0, &friction);
    println!("20 deg: a = {a:.8}, expected {expected:.8}");
    assert!((a / expected - 1.0).abs() < 1e-5, "{a} vs {expected}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// Elastic, frictionless spheres in a box walled in any set of axes, some starting
    /// next to a periodic seam or a wall, keep their kinetic energy once no contact is
    /// open, never leave the box, and the walls only ever push outward-moving grains in.
    #[test]
    fn elastic_spheres_in_a_walled_box_keep_their_energy_and_stay_inside(
        seed in 0u64..1_000_000,
        walled in 1usize..8,
        edge in 3.0f64..12.0,
        count in 1usize..12,
        speed in 0.01f64..0.5,
    ) {
        let axes: Vec<&str> = (0..3).filter(|a| walled >> a & 1 == 1).map(|a| ["\"x\"", "\"y\"", "\"z\""][a]).collect();
        let mut s = scene([edge, edge, edge], &axes.join(", "), 1.0, "", 1.0);
        s.dt = s.collision_time(speed) / 200.0;
        let l = edge * D;
        let mut rng = riser::sim::rng::Rng::new(seed);
        let mut p = Particles::with_capacity(count);
        let mut tries = 0;
        while p.len() < count && tries < 10_000 {
            tries += 1;
            // Some at a seam or a wall: coordinates near 0 or L.
            let x: [f64; 3] = std::array::from_fn(|a| {
                let u = rng.uniform();
                let c = if rng.uniform() < 0.3 { (u - 0.5) * 0.4 * D } else { u * l };
                let c = c.rem_euclid(l);
                if walled >> a & 1 == 1 { c.clamp(R * 1.0001, l - R * 1.0001) } else { c }
            });
            let clear = (0..p.len()).all(|k| {
                let d2: f64 = (0..3).map(|a| {
                    let d = [p.x[k], p.y[k], p.z[k]][a] - x[a];
                    if walled >> a & 1 == 1 { d * d } else { let d = d - l * (d / l).round(); d * d }
                }).sum();
                d2 > (1.001 * D) * (1.001 * D)
            });
            if clear {
                let v = std::array::from_fn(|_| speed * (2.0 * rng.uniform() - 1.0));
                let id = p.len() as u64;
                p.push(id, x, v, R, mass(R));
            }
        }
        let energy = |sim: &Simulation| {
            let p = sim.particles();
            (0..p.len()).map(|k| 0.5 * mass(R) * (p.vx[k].powi(2) + p.vy[k].powi(2) + p.vz[k].powi(2))).sum::<f64>()
        };
        let mut sim = Simulation::from_particles(s, p).unwrap();
        let before = energy(&sim);
        let steps = (2.0 * l / speed / sim.scene().dt).min(400_000.0) as u64;
        for _ in 0..steps {
            sim.step().unwrap();
            let p = sim.particles();
            for k in 0..p.len() {
                for a in (0..3).filter(|a| walled >> a & 1 == 1) {
                    let c = [p.x[k], p.y[k], p.z[k]][a];
                    prop_assert!(c > 0.5 * R && c < l - 0.5 * R, "particle {} left the walls of axis {a}: {c}", p.id[k]);
                }
            }
        }
        // Step on until no contact is open (pairs or walls), then compare.
        let open = |sim: &Simulation| {
            let p = sim.particles();
            let walls = (0..p.len()).any(|k| (0..3).any(|a| walled >> a & 1 == 1 && {
                let c = [p.x[k], p.y[k], p.z[k]][a];
                c < R || c > l - R
            }));
            walls || sim.last_pairs().contacts > 0
        };
        let mut extra = 0;
        while open(&sim) && extra < 1_000_000 {
            sim.step().unwrap();
            extra += 1;
        }
        let after = energy(&sim);
        prop_assert!((after / before - 1.0).abs() < 1e-4, "energy {before:e} -> {after:e}");
    }
}

/// A settling bed on a floor, walls in y, Mindlin friction, rolling resistance and
/// square-force cohesion, on the bare plane and on a hexagonal lining of fixed grains:
/// straight on 2 threads, stopped on 1 and resumed on 2, and with another skin: the same
/// checkpoint bytes and time series (the skin: the same state).
#[test]
fn a_walled_frictional_bed_is_the_same_for_any_thread_count_skin_and_restart() {
    let dir = scratch_dir("walls-restart");
    // A hexagonal lattice of spacing 1.25 d tiles 10 d by 8 rows of 1.25 √3/2 d.
    let hexagonal = "[walls.grains]\nlattice = \"hexagonal\"\nspacing = \"1.25 d\"\ndiameter = \"1 d\"\n";
    for (floor, lining, depth) in [("plain", "", 10.0), ("lined", hexagonal, 8.0 * 1.25 * 3f64.sqrt() / 2.0)] {
        let text = |skin: &str| {
            format!(
                "format = 1\nname = \"bed\"\nseed = 11\n[particles]\ndiameter = \"69 um\"\ndensity = 2500.0\n\
                 solid_fraction = 0.08\ngranular_temperature = 1.0e-4\n[box]\nsize = [\"10 d\", \"8 d\", \"{depth} d\"]\n\
                 [contact]\nmodel = \"hertz\"\nrestitution = 0.5\nyoungs_modulus = 1.0e7\npoisson_ratio = 0.22\n\
                 [cohesion]\nmodel = \"square_force\"\nforce = 680e-9\n[friction]\nmodel = \"mindlin\"\n\
                 coefficient = 0.3\nrolling = \"sds\"\nrolling_stiffness = 10.0\nrolling_coefficient = 0.1\n\
                 [gravity]\nacceleration = [0.0, -9.8, 0.0]\n[walls]\naxes = [\"y\"]\n{lining}[time]\ndt = 1.0e-7\n\
                 duration = 0.01\n[neighbours]\nskin = \"{skin}\"\n[output]\ninterval = 5.0e-4\n"
            )
        };
        let at = |name: &str| dir.join(format!("{floor}-{name}"));
        let path = |p: &std::path::Path| p.to_str().unwrap().to_string();
        std::fs::write(at("bed.toml"), text("0.5 d")).unwrap();
        std::fs::write(at("thin.toml"), text("0.05 d")).unwrap();
        let bed = path(&at("bed.toml"));
        let (ok, check, err) = riser(&["check", &bed]);
        assert!(ok && check.contains("walls                 rigid planes at y = 0 and y = L"), "{check}{err}");
        assert_eq!(
            check.contains("wall grains           hexagonal lattice of 64 fixed grains"),
            !lining.is_empty(),
            "{check}"
        );
        let (straight, split, thin) = (at("straight"), at("split"), at("thin-run"));
        let (ok, _, err) = riser(&["--threads", "2", "run", &bed, "--out", &path(&straight)]);
        assert!(ok, "{err}");
        let (ok, _, err) = riser(&["--threads", "1", "run", &bed, "--out", &path(&split), "--until", "0.0063"]);
        assert!(ok, "{err}");
        let newest = |run: &std::path::Path| riser_checkpoints::list(&run.join("checkpoints")).unwrap().pop().unwrap();
        let (ok, _, err) = riser(&["--threads", "2", "resume", &path(&split)]);
        assert!(ok, "{err}");
        let same = std::fs::read(newest(&split)).unwrap() == std::fs::read(newest(&straight)).unwrap();
        assert!(same, "{floor}: the restart changed the bits");
        let series = |run: &std::path::Path| std::fs::read_to_string(run.join("timeseries.csv")).unwrap();
        assert_eq!(series(&split), series(&straight), "{floor}");
        let (ok, _, err) = riser(&["run", &path(&at("thin.toml")), "--out", &path(&thin)]);
        assert!(ok, "{err}");
        let export = |run: &std::path::Path, to: &str| {
            let to = at(to);
            let (ok, _, err) = riser(&["export", &path(run), "--to", &path(&to)]);
            assert!(ok, "{err}");
            std::fs::read_to_string(to).unwrap()
        };
        let state = export(&straight, "straight.csv");
        assert!(state == export(&thin, "thin.csv"), "{floor}: the skin changed the trajectory");
        // The bed did settle: the lowest grains rest on the floor (the plane, or the
        // lining's grains), none went through.
        let heights: Vec<f64> =
            state.lines().skip(1).map(|l| l.split(',').nth(2).unwrap().parse::<f64>().unwrap()).collect();
        let lowest = heights.iter().copied().fold(f64::INFINITY, f64::min);
        let resting = if lining.is_empty() { R } else { 0.5 * D };
        println!("{floor}: lowest centre {:.4} d", lowest / D);
        assert!(lowest > 0.9 * resting && lowest < 1.5 * R + R, "{floor}: lowest centre {lowest:e} m");
        assert!(heights.iter().all(|&y| y < 8.0 * D - 0.5 * R));
    }
}

#[test]
fn bad_wall_settings_are_refused_by_name() {
    let base = riser::COOLING_SCENE.to_string();
    let cases = [
        ("[walls]\naxes = []\n", "walls.axes"),
        ("[walls]\naxes = [\"w\"]\n", "walls.axes"),
        ("[walls]\naxes = [\"y\", \"y\"]\n", "names an axis twice"),
        ("[walls]\naxes = [\"y\"]\nfloor = 1\n", "floor"),
    ];
    for (section, expected) in cases {
        let text = format!("{base}\n{section}");
        let err = Scene::parse(&text).expect_err(section).to_string();
        assert!(err.contains(expected), "{section}: {err}");
    }
    let multirate = base.replace("[time]\n", "[time]\nmultirate = true\n") + "\n[walls]\naxes = [\"x\"]\n";
    let err = Scene::parse(&multirate).unwrap_err().to_string();
    assert!(err.contains("time.multirate"), "{err}");
    let narrow = base.replace("size = [\"30 d\", \"120 d\", \"30 d\"]", "size = [\"2.5 d\", \"120 d\", \"30 d\"]")
        + "\n[walls]\naxes = [\"x\"]\n";
    let err = Scene::parse(&narrow).unwrap_err().to_string();
    assert!(err.contains("box.size") && err.contains("edge x"), "{err}");
    let gas = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/paper_w30.toml")).unwrap()
        + "\n[walls]\naxes = [\"y\"]\n";
    let err = Scene::parse(&gas).unwrap_err().to_string();
    assert!(err.contains("[gas]") && err.contains("walls"), "{err}");
    // Random placement keeps every centre a radius from the walls.
    let walled = base.replace("duration = 0.25", "duration = 0.0") + "\n[walls]\naxes = [\"x\", \"y\", \"z\"]\n";
    let sim = Simulation::new(Scene::parse(&walled).unwrap()).unwrap();
    let p = sim.particles();
    let l = sim.scene().box_size;
    for k in 0..p.len() {
        for (a, c) in [p.x[k], p.y[k], p.z[k]].into_iter().enumerate() {
            assert!(c >= R && c <= l[a] - R, "particle {k} at {c} on axis {a}");
        }
    }
}

/// A grain driven too hard into a wall for the step stops the run with a message that
/// names the particle, the wall and the fix.
#[test]
fn a_wall_impact_the_step_cannot_resolve_stops_with_a_clear_message() {
    let s = scene([6.0, 6.0, 6.0], "\"y\"", 0.9, "", 4e-6);
    let mut sim = Simulation::from_particles(s, one([3.0 * D, 1.2 * R, 3.0 * D], [0.0, -3.0, 0.0])).unwrap();
    let err = (0..1000).find_map(|_| sim.step().err()).expect("the run stops");
    let text = err.to_string();
    println!("{text}");
    assert!(text.contains("particle 0 against the wall y = 0") && text.contains("time.dt"), "{text}");
}
