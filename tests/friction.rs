//! Friction: oblique impacts against the rigid-body result in gross sliding (Chung & Ooi
//! 2011, test 5, for two spheres), the Coulomb bound on every collision's tangential
//! impulse and energy, and tangential history through a restart, bit for bit.

mod common;

use common::{assert_restart_is_bitwise, lammps_client, riser, scratch_dir};
use proptest::prelude::*;
use riser::scene::Scene;
use riser::Simulation;
use riser_kernels::contact::{RollingConstant, RollingSds, RollingSpec};
use riser_kernels::neighbours::{HAS_FORCE, IN_CONTACT};
use riser_kernels::Particles;

const D: f64 = 69e-6;
const DENSITY: f64 = 2500.0;

/// Two grains of the paper's material in a 8 d periodic box, no gravity, no cohesion
/// unless `cohesion` [N], with friction `model` of coefficient `mu`.
fn scene(model: &str, mu: f64, restitution: f64, cohesion: Option<f64>) -> Scene {
    let stiffness = if model == "linear_history" { "stiffness = 30.0\n" } else { "" };
    let cohesion = cohesion.map_or(String::new(), |f| format!("[cohesion]\nmodel = \"square_force\"\nforce = {f:e}\n"));
    let text = format!(
        "format = 1\n[particles]\ndiameter = \"69 um\"\ndensity = 2500.0\ncount = 2\n[box]\nsize = [\"8 d\", \"8 d\", \"8 d\"]\n\
         [contact]\nmodel = \"hertz\"\nrestitution = {restitution:?}\nyoungs_modulus = 1.0e7\npoisson_ratio = 0.22\n\
         {cohesion}[friction]\nmodel = \"{model}\"\ncoefficient = {mu:?}\n{stiffness}[time]\ndt = 1.0e-8\nduration = 1.0\n"
    );
    Scene::parse(&text).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

fn mass(radius: f64) -> f64 {
    DENSITY * 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3)
}

/// A pair about to meet along x with relative velocity `relative` (of 0 with respect to
/// 1; its x part the approach speed), spins `spin`, radii `radii`, centred in the box, or
/// straddling the seam when `at_seam`.
fn pair(relative: [f64; 3], spin: [[f64; 3]; 2], radii: [f64; 2], at_seam: bool) -> Particles {
    let l = 8.0 * D;
    let centre = if at_seam { 0.2 * radii[0] } else { 0.5 * l };
    // Close enough that the pair meets with its normal along x (the tangential travel
    // over the gap tilts it by gap x v_t / (v_n d)).
    let gap = 1e-4 * D;
    let x0 = (centre - radii[0] - 0.5 * gap).rem_euclid(l);
    let x1 = (centre + radii[1] + 0.5 * gap).rem_euclid(l);
    let (m0, m1) = (mass(radii[0]), mass(radii[1]));
    // Zero total momentum: each takes its share of the relative velocity.
    let v0 = relative.map(|v| v * m1 / (m0 + m1));
    let v1 = relative.map(|v| -v * m0 / (m0 + m1));
    let mut p = Particles::with_capacity(2);
    p.push(0, [x0, 0.5 * l, 0.5 * l], v0, radii[0], m0);
    p.push(1, [x1, 0.5 * l, 0.5 * l], v1, radii[1], m1);
    p.enable_spin();
    for (k, w) in spin.iter().enumerate() {
        (p.wx[k], p.wy[k], p.wz[k]) = (w[0], w[1], w[2]);
    }
    p
}

/// What one collision did, from the state by id before and after, and the force of
/// every step in contact.
#[derive(Debug)]
struct Collision {
    before: [[f64; 11]; 2],
    after: [[f64; 11]; 2],
    /// Σ F_n dt (repulsive positive), Σ |F_t| dt and Σ μ |F_n| dt over the steps in
    /// contact [N s], each in the contact's frame of its step.
    normal_impulse: f64,
    tangential_impulse: f64,
    /// Σ n × F_t dt with F_t the tangential force on 0 [N s]: each sphere's angular
    /// momentum changes by its radius times this.
    turning_impulse: [f64; 3],
    coulomb_impulse: f64,
    /// Largest |F_t| / (μ |F_n|) of any step in contact.
    worst_ratio: f64,
    steps_in_contact: u64,
    /// Whether the contact ended (a cohesive pair may stay captured).
    ended: bool,
}

/// Each id's (vx, vy, vz, wx, wy, wz, radius, 1/m, x, y, z).
fn by_id(sim: &Simulation) -> [[f64; 11]; 2] {
    let p = sim.particles();
    let mut rows = [[0.0; 11]; 2];
    for k in 0..2 {
        rows[p.id[k] as usize] =
            [p.vx[k], p.vy[k], p.vz[k], p.wx[k], p.wy[k], p.wz[k], p.radius[k], p.inv_mass[k], p.x[k], p.y[k], p.z[k]];
    }
    rows
}

/// Runs the pair through one collision, until its contact has ended or for at most
/// `max_steps`.
fn collide(scene: Scene, particles: Particles, mu: f64) -> Collision {
    collide_for(scene, particles, mu, 2_000_000)
}

/// [`collide`] for at most `max_steps`. The Coulomb load is the spring-dashpot's force,
/// the net normal force plus the scene's square-force pull (which presses the contact).
fn collide_for(scene: Scene, particles: Particles, mu: f64, max_steps: u64) -> Collision {
    let pull = scene.square_force().unwrap_or(0.0);
    let dt = scene.dt;
    let l = scene.box_size[0];
    let mut sim = Simulation::from_particles(scene, particles).unwrap();
    let before = by_id(&sim);
    let (mut tangential_impulse, mut coulomb_impulse, mut worst_ratio, mut steps_in_contact) = (0.0, 0.0, 0.0f64, 0);
    let mut normal_impulse = 0.0;
    let mut turning_impulse = [0.0; 3];
    let mut ended = false;
    for _ in 0..max_steps {
        // The force of a step is evaluated where the particles stand before it.
        let start = by_id(&sim);
        let d = [8, 9, 10].map(|k| {
            let d = start[1][k] - start[0][k];
            d - l * (d / l).round()
        });
        let s = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let n = d.map(|c| c / s);
        sim.step().unwrap();
        let list = sim.neighbour_list();
        if list.pair_count() == 1 && list.contact[0] & (IN_CONTACT | HAS_FORCE) == IN_CONTACT | HAS_FORCE {
            // The stored force is the one on the pair's j; n from id 0 to id 1 along x.
            let j_is_one = sim.particles().id[list.pair_j[0] as usize] == 1;
            let f = list.pair_force[0].force.map(|c| if j_is_one { c } else { -c });
            let normal = f[0] * n[0] + f[1] * n[1] + f[2] * n[2];
            let t = [0, 1, 2].map(|a| f[a] - normal * n[a]);
            let tangential = (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt();
            normal_impulse += normal * dt;
            // F_t on 0 is minus the tangential part of the force on 1.
            let turn = [n[1] * -t[2] + n[2] * t[1], n[2] * -t[0] + n[0] * t[2], n[0] * -t[1] + n[1] * t[0]];
            turning_impulse = [0, 1, 2].map(|a| turning_impulse[a] + turn[a] * dt);
            tangential_impulse += tangential * dt;
            let load = (normal + pull).abs();
            coulomb_impulse += mu * load * dt;
            if mu > 0.0 && load != 0.0 {
                worst_ratio = worst_ratio.max(tangential / (mu * load));
            }
            steps_in_contact += 1;
        }
        if sim.history().collisions == 1 && sim.history().active_count() == 0 {
            ended = true;
            break;
        }
    }
    Collision {
        before,
        after: by_id(&sim),
        normal_impulse,
        tangential_impulse,
        turning_impulse,
        coulomb_impulse,
        worst_ratio,
        steps_in_contact,
        ended,
    }
}

fn kinetic_energy(rows: &[[f64; 11]; 2]) -> f64 {
    rows.iter()
        .map(|r| {
            let m = 1.0 / r[7];
            let inertia = 0.4 * m * r[6] * r[6];
            0.5 * m * (r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
                + 0.5 * inertia * (r[3] * r[3] + r[4] * r[4] + r[5] * r[5])
        })
        .sum()
}

/// Slip of 0's contact point relative to 1's: v0 - v1 + (R0 ω0 + R1 ω1) × n, n = x.
fn slip(rows: &[[f64; 11]; 2]) -> [f64; 3] {
    let [a, b] = rows;
    let w = [0, 1, 2].map(|k| a[6] * a[3 + k] + b[6] * b[3 + k]);
    // w × x = (0, w_z, -w_y)
    [a[0] - b[0], a[1] - b[1] + w[2], a[2] - b[2] - w[1]]
}

/// Chung & Ooi test 5 for two equal spheres: an impact at 2 cm/s approach with a
/// tangential speed 1.5 times the rigid-body sliding bound 7 μ v_n (1 + e)/2 slides for
/// all of its contact (the spring's force outgrows μ F_n from the first step), so the
/// rigid-body result holds: J_n = m*(1 + e) v_n, the tangential impulse J_t is μ J_n, each
/// sphere spins up by R J_t / I and the slip falls by 7 J_t / m.
#[test]
fn oblique_impact_in_gross_sliding_gives_the_rigid_body_result() {
    let (vn, mu) = (0.02, 0.1);
    let r = 0.5 * D;
    let m = mass(r);
    for (model, e) in [("mindlin", 1.0), ("mindlin", 0.7), ("linear_history", 0.9)] {
        let vt = 1.5 * 7.0 * mu * vn * (1.0 + e) / 2.0;
        let c = collide(scene(model, mu, e, None), pair([vn, vt, 0.0], [[0.0; 3]; 2], [r, r], false), mu);
        assert!(c.ended && c.steps_in_contact > 100, "{model}: resolved over {} steps", c.steps_in_contact);
        let expected_jn = 0.5 * m * (1.0 + e) * vn;
        // The spheres slide past each other, so the normal turns by some 0.3% of a radian
        // over the contact (a wall's would not): J_n falls short by about as much.
        assert!(
            (c.normal_impulse / expected_jn - 1.0).abs() < 5e-3,
            "{model}: J_n {} vs {expected_jn}",
            c.normal_impulse
        );
        // Elastic grains slide from the first step to the last. With a dashpot the normal
        // force at first touch is the dashpot's (η δ^{1/4} v_n, far above the spring's
        // K δ^{3/2}), so the contact sticks for its first steps and falls short by ~1%.
        let sliding = if e == 1.0 { 1e-9 } else { 0.02 };
        let share = c.tangential_impulse / c.coulomb_impulse;
        assert!(share <= 1.0 + 1e-12 && share > 1.0 - sliding, "{model} e = {e}: J_t / μ J_n = {share}");
        // Friction on 0 points to -y at its contact point (+x): it spins 0 about -z, and
        // 1 (friction +y at its contact point, -x) about -z as well, by R J_t / I while
        // it slides; exactly R (Σ n × F_t dt) / I.
        let spin = r * c.tangential_impulse / (0.4 * m * r * r);
        for k in 0..2 {
            let wz = c.after[k][5];
            let exact = r * c.turning_impulse[2] / (0.4 * m * r * r);
            assert!((wz - exact).abs() < 1e-9 * spin, "{model}: ω_z of {k} {wz} vs {exact}");
            assert!((wz + spin).abs() < sliding.max(1e-6) * 2.0 * spin, "{model}: ω_z of {k} {wz} vs {}", -spin);
        }
        // The slip, against its rigid-body fall (the turning normal tilts the impulses).
        // The net tangential impulse on 0 is -y: n × F_t ≈ x × F_t,y y = F_t,y z.
        let expected_slip = vt + 7.0 * c.turning_impulse[2] / m;
        let measured = slip(&c.after)[1];
        assert!(
            (measured - expected_slip).abs() < 0.02 * (vt - expected_slip),
            "{model}: slip {measured} vs {expected_slip}"
        );
    }
}

/// Far below the sliding range the contact sticks: the tangential impulse falls well
/// short of μ J_n, and the slip at separation is of the impact's own size (the
/// spring's elastic recoil, Maw et al. 1976), not the sliding bound's.
#[test]
fn a_small_tangential_speed_sticks() {
    let (vn, vt, mu) = (0.1, 0.01, 0.5);
    let r = 0.5 * D;
    let c = collide(scene("mindlin", mu, 1.0, None), pair([vn, vt, 0.0], [[0.0; 3]; 2], [r, r], false), mu);
    assert!(c.tangential_impulse < 0.5 * c.coulomb_impulse, "{c:?}");
    let after = slip(&c.after)[1].abs();
    assert!(after < 1.5 * vt, "the slip at separation {after} vs {vt} before");
    assert!(c.worst_ratio <= 1.0 + 1e-12);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// For any oblique impact (spins, size ratios to 3, restitution, either spring, with
    /// and without cohesion, next to the periodic seam): the tangential force never
    /// exceeds μ times the normal load in any step; without cohesion, the tangential
    /// impulse is at most μ times the normal one, the energy friction removes at most
    /// what sliding the whole impulse along the initial slip could, and the collision
    /// creates no energy; linear momentum is conserved to round-off.
    #[test]
    fn friction_stays_within_the_coulomb_bound(
        vn in 0.01f64..0.5,
        tangent in (0.0f64..5.0, 0.0f64..std::f64::consts::TAU),
        spin in prop::array::uniform2(prop::array::uniform3(-1.0f64..1.0)),
        ratio in 1.0f64..3.0,
        mu in 0.0f64..1.0,
        e in 0.5f64..=1.0,
        linear in any::<bool>(),
        cohesive in any::<bool>(),
        at_seam in any::<bool>(),
    ) {
        let radii = [0.5 * D / ratio.sqrt(), 0.5 * D * ratio.sqrt()];
        let vt = tangent.0 * vn;
        let relative = [vn, vt * tangent.1.cos(), vt * tangent.1.sin()];
        // Spins up to the approach speed over the radius.
        let spin = spin.map(|w| w.map(|c| c * vn / radii[0]));
        let model = if linear { "linear_history" } else { "mindlin" };
        let cohesion = cohesive.then_some(68e-9);
        let c = collide_for(scene(model, mu, e, cohesion), pair(relative, spin, radii, at_seam), mu, 400_000);
        prop_assert!(c.worst_ratio <= 1.0 + 1e-9, "{c:?}");
        prop_assert!(c.ended || cohesive, "a cohesionless collision ends");
        let momentum = |rows: &[[f64; 11]; 2], k: usize| rows.iter().map(|r| r[k] / r[7]).sum::<f64>();
        for k in 0..3 {
            let scale = c.before.iter().map(|r| (r[k] / r[7]).abs()).sum::<f64>() + mass(radii[0]) * vn;
            prop_assert!((momentum(&c.after, k) - momentum(&c.before, k)).abs() <= 1e-12 * scale);
        }
        if !cohesive {
            prop_assert!(c.tangential_impulse <= c.coulomb_impulse * (1.0 + 1e-9) + 1e-30, "{c:?}");
            let (before, after) = (kinetic_energy(&c.before), kinetic_energy(&c.after));
            prop_assert!(after <= before * (1.0 + 1e-6), "energy created: {before} -> {after}");
        }
    }
}

/// A frictional cohesive cooling run stopped and resumed (on another thread count)
/// ends in the straight run's bytes: spin and every contact's tangential and rolling
/// displacements go through the checkpoint.
#[test]
fn tangential_history_survives_a_restart_bit_for_bit() {
    let dir = scratch_dir("friction-restart");
    let rolling = "rolling = \"sds\"\nrolling_stiffness = 10.0\nrolling_damping = 1e-7\nrolling_coefficient = 0.1\n";
    for (name, multirate, rolling) in [("plain", false, ""), ("multirate", true, ""), ("rolling", true, rolling)] {
        let mut text = riser::COOLING_SCENE
            .replace("duration = 0.25", "duration = 0.002")
            .replace("granular_temperature = 4.0e-4", "granular_temperature = 1.0e-4")
            .replace("interval = 1.0e-3", "interval = 2.0e-4")
            + "\n[friction]\nmodel = \"mindlin\"\ncoefficient = 0.3\n"
            + rolling;
        if multirate {
            text = text.replace("[time]\n", "[time]\nmultirate = true\n");
        }
        let scene = dir.join(format!("{name}.toml"));
        std::fs::write(&scene, text).unwrap();
        let scene = scene.to_str().unwrap();
        let (ok, check, err) = riser(&["check", scene]);
        assert!(ok && check.contains("friction              mindlin, mu = 0.3"), "{check}{err}");
        let (straight, _) = assert_restart_is_bitwise(scene, &dir, name, ["2", "1"], "0.00113");
        // The spin leaves riser with the state: CSV columns and LAMMPS's Velocities.
        let csv = dir.join(format!("{name}.csv"));
        let (ok, _, err) = riser(&["export", straight.to_str().unwrap(), "--to", csv.to_str().unwrap()]);
        assert!(ok, "{err}");
        let text = std::fs::read_to_string(&csv).unwrap();
        assert!(text.lines().next().unwrap().ends_with(",wx [rad/s],wy [rad/s],wz [rad/s]"), "{}", &text[..200]);
        let spinning =
            text.lines().skip(1).filter(|l| l.rsplit(',').next().unwrap().parse::<f64>().unwrap() != 0.0).count();
        assert!(spinning > 0, "some grain should spin about z after {name}'s frictional contacts");
        // `riser inspect` reports the spin's energy: Σ ½ (2/5) m R² ω² over the exported rows.
        let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
        let column = |name: &str| header.iter().position(|h| h.starts_with(name)).unwrap();
        let (d, rho, w) = (column("diameter"), column("density"), column("wx"));
        let rotational: f64 = text
            .lines()
            .skip(1)
            .map(|l| {
                let v: Vec<f64> = l.split(',').map(|c| c.parse().unwrap()).collect();
                let mass = v[rho] * std::f64::consts::PI / 6.0 * v[d].powi(3);
                0.5 * 0.4 * mass * (0.5 * v[d]).powi(2) * (v[w] * v[w] + v[w + 1] * v[w + 1] + v[w + 2] * v[w + 2])
            })
            .sum();
        let (ok, json, err) = riser(&["inspect", straight.to_str().unwrap(), "--json"]);
        assert!(ok, "{err}");
        let inspected: serde_json::Value = serde_json::from_str(&json).unwrap();
        let reported = inspected["rotational_energy"].as_f64().expect("a rotational energy with friction");
        assert!(rotational > 0.0 && (reported / rotational - 1.0).abs() < 1e-9, "{reported} vs {rotational}");
        assert_eq!(inspected["spin_momentum"].as_array().map(Vec::len), Some(3));
        let data = dir.join(format!("{name}.data"));
        let (ok, _, err) = riser(&["export", straight.to_str().unwrap(), "--to", data.to_str().unwrap()]);
        assert!(ok, "{err}");
        let data = std::fs::read_to_string(&data).unwrap();
        let velocities = data.split("Velocities").nth(1).unwrap();
        assert!(velocities.lines().filter(|l| l.split_whitespace().count() == 7).any(|l| !l.ends_with(" 0e0")));
    }
}

#[test]
fn bad_friction_settings_are_refused_by_name() {
    let base = "format = 1\n[particles]\ndiameter = \"69 um\"\ndensity = 2500.0\ncount = 2\n[box]\nsize = [\"8 d\", \"8 d\", \"8 d\"]\n[time]\ndt = 1.0e-7\nduration = 1.0\n";
    let hertz = "[contact]\nmodel = \"hertz\"\nrestitution = 0.9\nyoungs_modulus = 1.0e7\n";
    let linear = "[contact]\nmodel = \"linear\"\nrestitution = 0.9\nstiffness = 100.0\n";
    for (contact, friction, field) in [
        (hertz, "model = \"mindlin\"\ncoefficient = -0.1\n", "friction.coefficient"),
        (hertz, "model = \"mindlin\"\ncoefficient = 0.3\nstiffness = 5.0\n", "friction.stiffness"),
        (linear, "model = \"mindlin\"\ncoefficient = 0.3\n", "friction.model"),
        (hertz, "model = \"linear_history\"\ncoefficient = 0.3\n", "friction.stiffness"),
        (hertz, "model = \"linear_history\"\ncoefficient = 0.3\nstiffness = -1.0\n", "friction.stiffness"),
        (hertz, "model = \"mindlin\"\ncoefficient = 0.3\nrolling_coefficient = 0.1\n", "friction.rolling_coefficient"),
        (hertz, "model = \"mindlin\"\ncoefficient = 0.3\nrolling = \"sds\"\nrolling_coefficient = 0.1\n", "friction.rolling_stiffness"),
        (hertz, "model = \"mindlin\"\ncoefficient = 0.3\nrolling = \"sds\"\nrolling_stiffness = 10.0\n", "friction.rolling_coefficient"),
        (
            hertz,
            "model = \"mindlin\"\ncoefficient = 0.3\nrolling = \"sds\"\nrolling_stiffness = 10.0\nrolling_coefficient = 0.1\nrolling_damping = -1.0\n",
            "friction.rolling_damping",
        ),
        (
            hertz,
            "model = \"mindlin\"\ncoefficient = 0.3\nrolling = \"constant_torque\"\nrolling_coefficient = 0.1\nrolling_stiffness = 1.0\n",
            "friction.rolling_stiffness",
        ),
    ] {
        let text = format!("{base}{contact}[friction]\n{friction}");
        let err = Scene::parse(&text).expect_err(&text).to_string();
        assert!(err.contains(field), "{field}: {err}");
    }
    let text = format!("{base}{linear}[friction]\nmodel = \"linear_history\"\ncoefficient = 0.3\n");
    let scene = Scene::parse(&text).unwrap();
    let riser_kernels::contact::Friction::LinearHistory(law) = scene.friction else { panic!("{:?}", scene.friction) };
    assert_eq!(law.spring.stiffness, 100.0 * 2.0 / 7.0);
}

/// LAMMPS `pair granular`'s impacts of the `cases` ([v_n, v_t, ω_z of each]) between two
/// grains of the paper's size and material with Mindlin friction `mu`, the rolling
/// resistance `rolling` ([k_r, γ_r, μ_r]) and no damping (`tests/clients/oblique_impact.py`),
/// or `None` where its Python module is missing (an error under RISER_CLIENTS=required).
fn lammps_impacts(
    name: &str,
    cases: &[[f64; 4]],
    mu: f64,
    rolling: Option<[f64; 3]>,
    dt: f64,
) -> Option<Vec<[[f64; 6]; 2]>> {
    let dir = scratch_dir(name);
    let spec = format!(
        "{{\"diameter\": {D:?}, \"density\": {DENSITY:?}, \"youngs_modulus\": 1e7, \"poisson_ratio\": 0.22, \"mu\": {mu:?}, \
         \"dt\": {dt:?}, \"steps\": 8000, \"gap\": {:?}, \"rolling\": {}, \"cases\": {cases:?}}}",
        1e-4 * D,
        rolling.map_or("null".to_owned(), |r| format!("{r:?}"))
    );
    lammps_client("oblique_impact.py", &dir, &spec)
}

/// riser's impacts of the same `cases`, set beside LAMMPS's: the same velocities (within
/// 0.5% of the approach speed) and spins (within 1% of the largest spin, plus 1e-3 of
/// v_n/R): LAMMPS turns the grains about the contact point at R - δ/2, riser at R, and
/// integrates by velocity Verlet. Prints the table.
fn compare_with_lammps(
    label: &str,
    cases: &[[f64; 4]],
    lammps: &[[[f64; 6]; 2]],
    mu: f64,
    rolling: Option<[f64; 3]>,
    dt: f64,
) {
    let r = 0.5 * D;
    let spin_scale = lammps.iter().map(|l| l[0][5].abs()).fold(0.0, f64::max);
    eprintln!("{label}: v_t/v_n, R w_z/v_n | riser: v_x, v_y of 0 [m/s], w_z [rad/s] | LAMMPS: the same");
    for (case, theirs) in cases.iter().zip(lammps) {
        let mut s = scene("mindlin", mu, 1.0, None);
        s.dt = dt;
        if let Some([stiffness, damping, coefficient]) = rolling {
            s.friction = s.friction.with_rolling(RollingSpec::SpringDashpotSlider(RollingSds {
                stiffness,
                damping,
                coefficient,
            }));
        }
        let spin = [[0.0, 0.0, case[2]], [0.0, 0.0, case[3]]];
        let c = collide(s, pair([case[0], case[1], 0.0], spin, [r, r], false), mu);
        assert!(c.ended);
        let ours = c.after[0];
        eprintln!(
            "{:>8.4} {:>8.4} | {:+.6e} {:+.6e} {:+.5e} | {:+.6e} {:+.6e} {:+.5e}",
            case[1] / case[0],
            r * case[2] / case[0],
            ours[0],
            ours[1],
            ours[5],
            theirs[0][0],
            theirs[0][1],
            theirs[0][5]
        );
        for k in 0..3 {
            assert!(
                (ours[k] - theirs[0][k]).abs() < 5e-3 * case[0],
                "{case:?}: v[{k}] {} vs LAMMPS {}",
                ours[k],
                theirs[0][k]
            );
        }
        for (side, ours) in c.after.iter().enumerate() {
            for k in 3..6 {
                let tolerance = 1e-2 * spin_scale + 1e-3 * case[0] / r;
                let theirs = theirs[side][k];
                assert!(
                    (ours[k] - theirs).abs() < tolerance,
                    "{case:?}: w[{}] of {side} {} vs LAMMPS {theirs}",
                    k - 3,
                    ours[k]
                );
            }
        }
    }
}

/// Chung & Ooi (2011) test 5 between two spheres, riser beside LAMMPS `pair granular`
/// (hertz/material, tangential mindlin): a normal approach of 2 cm/s with tangential
/// speeds from 5 to 85 degrees of impact angle, through sticking, partial slip and gross
/// sliding.
#[test]
fn lammps_pair_granular_gives_the_same_oblique_impacts() {
    let (vn, mu, dt) = (0.02, 0.3, 1e-8);
    let cases: Vec<[f64; 4]> =
        (0..9).map(|k| [vn, vn * (5.0 + 10.0 * k as f64).to_radians().tan(), 0.0, 0.0]).collect();
    if let Some(lammps) = lammps_impacts("friction-lammps-oblique", &cases, mu, None, dt) {
        compare_with_lammps("oblique impacts (test 5)", &cases, &lammps, mu, None, dt);
    }
}

/// Chung & Ooi test 7 between two spheres: a head-on approach of 2 cm/s with both grains
/// spinning about z (their contact points slipping at 2 R ω), from 0.05 to 20 times v_n.
#[test]
fn lammps_pair_granular_gives_the_same_impacts_of_spinning_spheres() {
    let (vn, mu, dt) = (0.02, 0.3, 1e-8);
    let r = 0.5 * D;
    let cases: Vec<[f64; 4]> =
        [0.025, 0.1, 0.25, 0.5, 1.0, 2.0, 5.0, 10.0].map(|s| [vn, 0.0, s * vn / r, s * vn / r]).to_vec();
    if let Some(lammps) = lammps_impacts("friction-lammps-spin", &cases, mu, None, dt) {
        compare_with_lammps("spinning impacts (test 7)", &cases, &lammps, mu, None, dt);
    }
}

/// Rolling resistance (LAMMPS `rolling sds`) beside LAMMPS: head-on impacts of
/// counter-rotating spheres (contact points moving together: they roll on each other,
/// no slip) and of a spinning sphere meeting one that does not, obliquely (slip and
/// rolling both), at 2 cm/s approach.
#[test]
fn lammps_pair_granular_gives_the_same_rolling_resistance() {
    let (vn, mu, dt) = (0.02, 0.3, 1e-8);
    let rolling = [10.0, 0.0, 0.1];
    let r = 0.5 * D;
    let mut cases: Vec<[f64; 4]> = [0.1, 0.5, 2.0, 10.0].map(|s| [vn, 0.0, s * vn / r, -s * vn / r]).to_vec();
    cases.extend([0.5, 5.0].map(|s| [vn, 0.3 * vn, s * vn / r, 0.0]));
    if let Some(lammps) = lammps_impacts("friction-lammps-rolling", &cases, mu, Some(rolling), dt) {
        compare_with_lammps("rolling resistance", &cases, &lammps, mu, Some(rolling), dt);
    }
}

/// Rolling resistance is a couple: counter-rotating spheres meeting head-on roll on each
/// other without slip, so their spins stay opposite (Σ ω unchanged to round-off), their
/// relative rotation slows (it is unchanged without the resistance), and no velocity
/// changes but the normal one.
#[test]
fn rolling_resistance_is_a_pure_couple_that_slows_the_relative_rotation() {
    let (vn, mu) = (0.02, 0.3);
    let r = 0.5 * D;
    let w = 2.0 * vn / r;
    for rolling in [None, Some(RollingSds { stiffness: 10.0, damping: 1e-6, coefficient: 0.1 })] {
        let mut s = scene("mindlin", mu, 1.0, None);
        if let Some(law) = rolling {
            s.friction = s.friction.with_rolling(RollingSpec::SpringDashpotSlider(law));
        }
        let c = collide(s, pair([vn, 0.0, 0.0], [[0.0, 0.0, w], [0.0, 0.0, -w]], [r, r], false), mu);
        let (w0, w1) = (c.after[0][5], c.after[1][5]);
        assert!((w0 + w1).abs() < 1e-9 * w, "{rolling:?}: spins {w0} and {w1} stay opposite");
        assert!(c.after[0][1].abs() < 1e-9 * vn, "{rolling:?}: no slip, no tangential velocity: {}", c.after[0][1]);
        if rolling.is_some() {
            assert!(w0 < 0.99 * w && w0 > 0.0, "the relative rotation slows: {w0} of {w}");
        } else {
            assert!((w0 - w).abs() < 1e-9 * w, "without the resistance it is kept: {w0} of {w}");
        }
    }
}

/// The constant-torque form (Ai et al. 2011, model A): counter-rotating spheres meeting
/// head-on each lose R* μ_r J_n / I of spin, J_n the normal impulse (the couple is
/// μ_r R* F_n for the whole contact while they still roll), and stay opposite.
#[test]
fn the_constant_rolling_torque_takes_mu_r_r_star_times_the_normal_impulse() {
    let (vn, mu, mu_r) = (0.02, 0.3, 0.05);
    let r = 0.5 * D;
    let w = 5.0 * vn / r;
    let mut s = scene("mindlin", mu, 1.0, None);
    s.friction = s.friction.with_rolling(RollingSpec::ConstantTorque(RollingConstant { coefficient: mu_r }));
    let c = collide(s, pair([vn, 0.0, 0.0], [[0.0, 0.0, w], [0.0, 0.0, -w]], [r, r], false), mu);
    let (w0, w1) = (c.after[0][5], c.after[1][5]);
    assert!((w0 + w1).abs() < 1e-9 * w, "spins {w0} and {w1} stay opposite");
    let inertia = 0.4 * mass(r) * r * r;
    let expected = w - 0.5 * r * mu_r * c.normal_impulse / inertia;
    assert!(expected > 0.0 && expected < 0.99 * w, "the case should slow the rotation, not stop it: {expected}");
    assert!((w0 - expected).abs() < 1e-9 * (w - expected), "spin {w0} against {expected}");
}
