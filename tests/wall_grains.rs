//! Walls lined with fixed grains (`[walls.grains]`): the lattice search finds exactly the
//! grains a brute-force search over every grain finds; a grain is a sphere of infinite
//! mass met with R* = R r / (R + r) (restitution and Hertz's contact time); a sphere in
//! the pocket of four grains on a tilted floor stays below atan(1/√2) and leaves above
//! it, with friction or without; elastic spheres keep their energy against linings of
//! either lattice; bad linings are refused by name.

mod common;

use proptest::prelude::*;
use riser::scene::Scene;
use riser::Simulation;
use riser_kernels::wall::{GrainLayer, WallList, PLANE};
use riser_kernels::{Particles, PeriodicBox};

const D: f64 = 69e-6;
const R: f64 = 0.5 * D;
const G: f64 = 9.8;

fn mass(radius: f64) -> f64 {
    2500.0 * 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3)
}

/// One grain of the paper's material in a box of `size` diameters walled in y, lined
/// with `lining` (the `[walls.grains]` body), extra sections `extra`.
fn scene(size: [f64; 3], lining: &str, restitution: f64, extra: &str, dt: f64) -> Scene {
    let text = format!(
        "format = 1\n[particles]\ndiameter = \"69 um\"\ndensity = 2500.0\ncount = 1\n[box]\n\
         size = [\"{} d\", \"{} d\", \"{} d\"]\n[contact]\nmodel = \"hertz\"\nrestitution = {restitution:?}\n\
         youngs_modulus = 1.0e7\npoisson_ratio = 0.22\n{extra}[walls]\naxes = [\"y\"]\n[walls.grains]\n{lining}\
         [time]\ndt = {dt:e}\nduration = 1.0\n",
        size[0], size[1], size[2]
    );
    Scene::parse(&text).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

fn one(position: [f64; 3], velocity: [f64; 3]) -> Particles {
    let mut p = Particles::with_capacity(1);
    p.push(0, position, velocity, R, mass(R));
    p
}

#[test]
fn the_lattice_search_finds_exactly_the_grains_within_reach() {
    let mut rng = riser::sim::rng::Rng::new(7);
    for hexagonal in [false, true] {
        for (counts, spacing, radius) in
            [([1, 2], 5.0, 1.5), ([2, 2], 2.0, 0.4), ([5, 8], 1.0, 0.5), ([7, 4], 1.3, 1.2)]
        {
            let pitch = if hexagonal { spacing * 3f64.sqrt() / 2.0 } else { spacing };
            let bx = PeriodicBox::new([counts[0] as f64 * spacing * D, 9.0 * D, counts[1] as f64 * pitch * D]);
            let layer =
                GrainLayer { axis: 1, radius: radius * D, counts, spacing: [spacing * D, pitch * D], hexagonal };
            let mut particles = Particles::with_capacity(400);
            for id in 0..400u64 {
                let y = if id % 2 == 0 { rng.uniform() * 3.0 * D } else { bx.length[1] - rng.uniform() * 3.0 * D };
                let x = [rng.uniform() * bx.length[0], y, rng.uniform() * bx.length[2]];
                particles.push(id, x, [0.0; 3], R * (0.3 + rng.uniform()), 1e-9);
            }
            let beyond = 0.2 * D;
            let mut walls = WallList {
                walled: [false, true, false],
                lining: Some(layer),
                beyond_contact: beyond,
                ..WallList::default()
            };
            walls.rebuild(&particles, &bx);
            for k in 0..particles.len() {
                let c = [particles.x[k], particles.y[k], particles.z[k]];
                let reach = particles.radius[k] + beyond + layer.radius;
                let mut expected = Vec::new();
                for wall in [2u8, 3] {
                    for g in 0..layer.count() as u32 {
                        let centre = layer.centre(&bx, wall, g);
                        // The walled axis y is not periodic.
                        let d2: f64 = (0..3)
                            .map(|a| {
                                let d = centre[a] - c[a];
                                if a == 1 { d } else { PeriodicBox::minimum_image(d, bx.length[a], bx.half[a]) }.powi(2)
                            })
                            .sum();
                        if d2 < reach * reach {
                            expected.push((wall, g));
                        }
                    }
                    let distance = if wall == 2 { c[1] } else { bx.length[1] - c[1] };
                    if distance < particles.radius[k] + beyond {
                        expected.push((wall, PLANE));
                    }
                }
                let found: Vec<(u8, u32)> = (0..walls.len())
                    .filter(|&e| walls.slot[e] as usize == k)
                    .map(|e| (walls.wall[e], walls.grain[e]))
                    .collect();
                assert_eq!(found, expected, "hexagonal {hexagonal}, counts {counts:?}, particle {k} at {c:?}");
            }
        }
    }
    // A hexagonal layer's grains have six neighbours a spacing away.
    let s = 1.0 * D;
    let bx = PeriodicBox::new([6.0 * s, 9.0 * D, 8.0 * s * 3f64.sqrt() / 2.0]);
    let layer =
        GrainLayer { axis: 1, radius: 0.5 * s, counts: [6, 8], spacing: [s, s * 3f64.sqrt() / 2.0], hexagonal: true };
    for g in 0..layer.count() as u32 {
        let c = layer.centre(&bx, 2, g);
        let close = (0..layer.count() as u32)
            .filter(|&h| {
                let e = layer.centre(&bx, 2, h);
                let d2: f64 =
                    (0..3).map(|a| PeriodicBox::minimum_image(e[a] - c[a], bx.length[a], bx.half[a]).powi(2)).sum();
                h != g && (d2.sqrt() / s - 1.0).abs() < 1e-12
            })
            .count();
        assert_eq!(close, 6, "grain {g}");
    }
}

#[test]
fn a_head_on_impact_on_a_grain_keeps_the_restitution_and_hertz_time_for_its_r_star() {
    let speed = 0.05;
    let lining = "lattice = \"square\"\nspacing = \"4 d\"\ndiameter = \"2 d\"\n";
    for e in [0.5, 0.9, 1.0] {
        let s = scene([8.0, 8.0, 8.0], lining, e, "", 1e-9);
        let law = s.normal_law;
        // Straight down onto the top of grain (0, 0) at (2 d, 0, 2 d): touching at y = 1.5 d.
        let start = 1.5 * D + 1e-8;
        let mut sim = Simulation::from_particles(s, one([2.0 * D, start, 2.0 * D], [0.0, -speed, 0.0])).unwrap();
        let mut touching = 0u64;
        let rebound = loop {
            sim.step().unwrap();
            let p = sim.particles();
            if p.y[0] < 1.5 * D {
                touching += 1;
            } else if p.vy[0] > 0.0 {
                assert!(p.vx[0].abs() < 1e-12 * speed && p.vz[0].abs() < 1e-12 * speed, "head-on stays head-on");
                break p.vy[0] / speed;
            }
        };
        let duration = touching as f64 * 1e-9;
        println!("e = {e}: rebound {rebound:.5}, contact {duration:.5e} s");
        assert!((rebound - e).abs() < 1e-4, "e = {e}: {rebound}");
        if e == 1.0 {
            let r_star = R * D / (R + D);
            let expected = law.elastic_collision_time(speed, r_star, mass(R));
            println!("contact time {duration:.6e} s against Hertz's {expected:.6e} s for R* = R r/(R + r)");
            assert!((duration / expected - 1.0).abs() < 2e-4, "{duration} vs {expected}");
            // The plane's R* = R would be 10% away.
            assert!((duration / law.elastic_collision_time(speed, R, mass(R)) - 1.0).abs() > 0.05);
        }
    }
}

/// The walled axis is not periodic for grains either: in a box 5.05 d thick lined with
/// grains of 3 d, with a 1.1 d skin (so the upper lining's grains are within the list's
/// reach of a sphere on the lower one), a sphere pressed onto a lower grain feels that
/// grain alone, bit for bit as in a box 12 d tall (a minimum image along the walled axis
/// put the upper grain of the same index on top of the lower one, doubling the force).
#[test]
fn a_thin_lined_box_keeps_its_upper_grains_at_the_upper_plane() {
    let lining = "lattice = \"square\"\nspacing = \"4 d\"\ndiameter = \"3 d\"\n";
    let skin = "[neighbours]\nskin = \"1.1 d\"\n";
    let run = |height: f64| {
        let s = scene([8.0, height, 8.0], lining, 0.9, skin, 1e-8);
        // On top of grain (0, 0) at (2 d, 0, 2 d), 1% of the touching distance 2 d inside it.
        let p = one([2.0 * D, 1.98 * D, 2.0 * D], [0.0, -0.01, 0.0]);
        let mut sim = Simulation::from_particles(s, p).unwrap();
        for _ in 0..200 {
            sim.step().unwrap();
        }
        let p = sim.particles();
        [p.x[0], p.y[0], p.z[0], p.vx[0], p.vy[0], p.vz[0]]
    };
    let (thin, tall) = (run(5.05), run(12.0));
    assert!(tall[4] > 0.0, "the grain pushes the sphere back up: {tall:?}");
    assert_eq!(thin, tall, "the thin box's upper lining reached across the walled axis");
}

/// How far [m] a sphere starting at rest in the pocket of four touching grains (square
/// lattice, spacing and grain diameter d) moves in 30 ms with the floor tilted by
/// `angle` along a lattice axis, with extra sections `friction`.
fn from_the_pocket(angle_deg: f64, friction: &str) -> f64 {
    let theta = angle_deg.to_radians();
    let gravity = format!("[gravity]\nacceleration = [{:e}, {:e}, 0.0]\n", G * theta.sin(), -G * theta.cos());
    let lining = "lattice = \"square\"\nspacing = \"1 d\"\ndiameter = \"1 d\"\n";
    let s = scene([4.0, 6.0, 4.0], lining, 0.3, &format!("{gravity}{friction}"), 1e-7);
    // Grain centres at (i + 1/2) d: the pocket's centre at (2 d, 2 d), touching at d/√2.
    let start = [2.0 * D, D / 2f64.sqrt(), 2.0 * D];
    let mut sim = Simulation::from_particles(s, one(start, [0.0; 3])).unwrap();
    for _ in 0..300_000 {
        sim.step().unwrap();
    }
    let p = sim.particles();
    let dx = PeriodicBox::minimum_image(p.x[0] - start[0], 4.0 * D, 2.0 * D);
    // Unwrapped: a sphere that left rolls many boxes; its speed tells it apart.
    dx.abs() + p.vx[0].abs() * 1e-3
}

#[test]
fn a_sphere_in_a_pocket_of_grains_holds_below_the_pocket_angle_and_leaves_above_it() {
    // Tipping over the two downhill grains: tan θ = (d/2) / (d/√2).
    let pocket = (1.0 / 2f64.sqrt()).atan().to_degrees();
    for friction in ["", "[friction]\nmodel = \"mindlin\"\ncoefficient = 0.5\n"] {
        let below = from_the_pocket(pocket - 1.0, friction);
        let above = from_the_pocket(pocket + 1.0, friction);
        println!(
            "{}: {:.4} deg holds (moved {:.2e} d), {:.4} deg leaves ({:.2e} d)",
            if friction.is_empty() { "frictionless" } else { "mu = 0.5" },
            pocket - 1.0,
            below / D,
            pocket + 1.0,
            above / D
        );
        assert!(below < 1e-3 * D, "held below the pocket angle: {below:e} m");
        assert!(above > 0.5 * D, "leaves above it: {above:e} m");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 16, ..ProptestConfig::default() })]

    /// An elastic, frictionless sphere sent at a lining of either lattice, grains 0.3-3 d,
    /// spacings 1-2 grains, from anywhere (seams included) at any angle, keeps its energy
    /// once it has left every contact, and never passes the plane.
    #[test]
    fn an_elastic_sphere_keeps_its_energy_against_any_lining(
        hexagonal in any::<bool>(),
        grain in 0.3f64..3.0,
        gap in 1.0f64..2.0,
        at in (0.0f64..1.0, 0.0f64..1.0),
        direction in (-1.0f64..1.0, -1.0f64..1.0),
        speed in 0.01f64..0.3,
    ) {
        let spacing = grain * gap;
        let (nx, nz) = ((6.0 / spacing).ceil().max(1.0), (6.0 / spacing).ceil().max(2.0));
        let nz = if hexagonal { (nz / 2.0).ceil() * 2.0 } else { nz };
        let pitch = if hexagonal { spacing * 3f64.sqrt() / 2.0 } else { spacing };
        let size = [nx * spacing, 4.0 + grain + 2.0, nz * pitch];
        let lattice = if hexagonal { "hexagonal" } else { "square" };
        let lining = format!("lattice = \"{lattice}\"\nspacing = \"{spacing} d\"\ndiameter = \"{grain} d\"\n");
        let mut s = scene(size, &lining, 1.0, "", 1.0);
        s.dt = s.collision_time(speed) / 200.0;
        let start = [at.0 * size[0] * D, (0.5 * grain + 1.5) * D, at.1 * size[2] * D];
        let v = [direction.0 * speed, -speed, direction.1 * speed];
        let mut sim = Simulation::from_particles(s, one(start, v)).unwrap();
        let energy = |sim: &Simulation| {
            let p = sim.particles();
            0.5 * mass(R) * (p.vx[0].powi(2) + p.vy[0].powi(2) + p.vz[0].powi(2))
        };
        let before = energy(&sim);
        let mut bounced = false;
        for _ in 0..2_000_000 {
            sim.step().unwrap();
            let p = sim.particles();
            // Between wide-spaced grains it may reach the plane, never pass it.
            prop_assert!(p.y[0] > 0.5 * R, "through the plane: y = {:e}", p.y[0]);
            if p.vy[0] > 0.0 && p.y[0] > (0.5 * grain + 1.0) * D {
                bounced = true;
                break;
            }
        }
        prop_assert!(bounced, "no rebound");
        let after = energy(&sim);
        prop_assert!((after / before - 1.0).abs() < 1e-4, "energy {before:e} -> {after:e}");
    }
}

#[test]
fn bad_linings_are_refused_by_name() {
    let base = |walls: &str, grains: &str| {
        format!(
            "format = 1\n[particles]\ndiameter = \"69 um\"\ndensity = 2500.0\ncount = 1\n[box]\n\
             size = [\"6 d\", \"6 d\", \"6 d\"]\n[contact]\nmodel = \"hertz\"\nrestitution = 0.9\n\
             youngs_modulus = 1.0e7\npoisson_ratio = 0.22\n[walls]\naxes = [{walls}]\n[walls.grains]\n{grains}\
             [time]\ndt = 1e-8\nduration = 1.0\n"
        )
    };
    let good = "lattice = \"square\"\nspacing = \"1 d\"\ndiameter = \"1 d\"\n";
    let cases = [
        (base("\"y\"", "lattice = \"triangle\"\nspacing = \"1 d\"\ndiameter = \"1 d\"\n"), "walls.grains.lattice"),
        (base("\"y\"", "lattice = \"square\"\nspacing = \"1.3 d\"\ndiameter = \"1 d\"\n"), "must tile the box"),
        (base("\"y\"", "lattice = \"hexagonal\"\nspacing = \"1 d\"\ndiameter = \"1 d\"\n"), "walls.grains.spacing"),
        (base("\"y\"", "lattice = \"square\"\nspacing = \"0 d\"\ndiameter = \"1 d\"\n"), "walls.grains.spacing"),
        (base("\"y\"", "lattice = \"square\"\nspacing = \"1 d\"\ndiameter = \"-1 d\"\n"), "walls.grains.diameter"),
        (base("\"y\"", "lattice = \"square\"\nspacing = \"1 d\"\ndiameter = \"5 d\"\n"), "no room"),
        (base("\"x\", \"y\"", good), "a single axis"),
        (base("\"y\"", "lattice = \"square\"\nspacing = \"1 d\"\ndiameter = \"1 d\"\nheight = 2\n"), "height"),
        // A sphere could meet two images of a grain across the 6 d edge.
        (
            base(
                "\"y\"",
                "lattice = \"square\"\nspacing = \"6 d\"\ndiameter = \"3.5 d\"\n[neighbours]\nskin = \"1.5 d\"\n",
            ),
            "two images of a grain",
        ),
        (base("\"y\"", "lattice = \"square\"\nspacing = \"0.0005 d\"\ndiameter = \"0.0005 d\"\n"), "grains per plane"),
    ];
    for (text, expected) in cases {
        let err = Scene::parse(&text).expect_err(&text).to_string();
        assert!(err.contains(expected), "{expected}: {err}");
    }
    let scene = Scene::parse(&base("\"y\"", good)).unwrap();
    assert_eq!(scene.lining.unwrap().counts, [6, 6]);
    // Random placement keeps centres a particle radius plus a grain radius from the planes.
    let text = riser::COOLING_SCENE.replace("duration = 0.25", "duration = 0.0")
        + "\n[walls]\naxes = [\"y\"]\n[walls.grains]\nlattice = \"square\"\nspacing = \"2 d\"\ndiameter = \"2 d\"\n";
    let sim = Simulation::new(Scene::parse(&text).unwrap()).unwrap();
    let ly = sim.scene().box_size[1];
    assert!(sim.particles().y.iter().all(|&y| y >= R + D && y <= ly - R - D));
    // A file's particle may overlap a lining grain by 5% of the touching distance, no more:
    // on top of grain (0, 0) at (0.5 d, 0, 0.5 d), touching at y = d.
    let dir = common::scratch_dir("lining-file");
    for (y, accepted) in [(0.96, true), (0.94, false)] {
        let file = dir.join(format!("one-{y}.csv"));
        std::fs::write(
            &file,
            format!("id,x,y,z,diameter,density\n0,{:e},{:e},{:e},{D:e},2500\n", 0.5 * D, y * D, 0.5 * D),
        )
        .unwrap();
        let text = base("\"y\"", good).replace("count = 1", &format!("from = \"{}\"", file.display()));
        match Scene::parse(&text) {
            Ok(_) => assert!(accepted, "y = {y} d overlaps the grain by 6% and was accepted"),
            Err(e) => {
                assert!(!accepted, "y = {y} d: {e}");
                let e = e.to_string();
                assert!(e.contains("particles.from") && e.contains("particle 0 overlaps grain 0"), "{e}");
            }
        }
    }
}
