//! Particles of several sizes: a scene's distribution becomes the asked counts and solid
//! fraction, a file keeps each particle's diameter, the gas sees each particle's own
//! volume, and runs stay bitwise identical for any thread count and across a restart.

mod common;

use common::{riser, scratch_dir};
use riser::{Scene, Simulation};
use std::f64::consts::PI;

fn bidisperse() -> Scene {
    Scene::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/bidisperse_cooling.toml")).unwrap()
}

/// The default CFD-DEM scene with log-normal sizes (σ = 0.25, cut to 0.6-1.8 d).
fn coupled_text(duration: &str) -> String {
    riser::DEFAULT_SCENE
        .replace("solid_fraction = 0.01\n", "solid_fraction = 0.01\n\n[particles.sizes]\nmedian = \"1 d\"\nsigma = 0.25\nmin = \"0.6 d\"\nmax = \"1.8 d\"\n")
        .replace("duration = 0.06", &format!("duration = {duration}"))
        .replace("interval = 1.0e-3", "interval = 1.0e-4")
}

#[test]
fn discrete_sizes_by_volume_get_their_counts_and_solid_fraction() {
    let scene = bidisperse();
    let sizes = scene.sizes.as_ref().expect("the scene has sizes");
    let d = scene.diameter;
    let large = sizes.diameters.iter().filter(|&&x| x == 2.0 * d).count();
    let small = sizes.diameters.iter().filter(|&&x| x == d).count();
    assert_eq!(large + small, scene.particle_count);
    // Half the volume each, volumes 8:1, so 8 small grains per large one (to rounding).
    assert!((small as f64 - 8.0 * large as f64).abs() <= 8.0, "{small} small, {large} large");
    let phi = scene.solid_fraction();
    let one_large = PI / 6.0 * (2.0 * d).powi(3) / scene.box_size.iter().product::<f64>();
    assert!(phi <= 0.05 && phi > 0.05 - one_large, "solid fraction {phi}");
    // Largest first, then the cutoff, the collision check and the hash follow the sizes.
    assert_eq!(sizes.diameters[0], 2.0 * d);
    assert_eq!(*sizes.diameters.last().unwrap(), d);
    assert_eq!(scene.neighbour_cutoff(), 2.0 * d + scene.skin);
    let mut one_size = scene.clone();
    one_size.sizes = None;
    assert_eq!(scene.collision_time(1.0), one_size.collision_time(1.0), "the small pair is the shortest");
    assert_ne!(scene.physics_hash(), one_size.physics_hash());
    // `resume --scene` names the field that only one of them has.
    let differences = scene.physics_differences(&one_size);
    assert!(differences.iter().any(|(f, _, b)| *f == "particles.sizes" && b == "(absent)"), "{differences:?}");
    assert!(one_size.physics_differences(&scene).iter().any(|(f, a, _)| *f == "particles.sizes" && a == "(absent)"));
    let sim = Simulation::new(scene.clone()).unwrap();
    let p = sim.particles();
    for k in 0..p.len() {
        let diameter = sizes.diameters[p.id[k] as usize];
        assert_eq!(p.radius[k], 0.5 * diameter);
        assert_eq!(p.inv_mass[k], 1.0 / scene.mass_of(diameter));
    }
}

#[test]
fn log_normal_sizes_keep_their_median_and_cut() {
    let scene = Scene::parse(&coupled_text("0.001")).unwrap();
    let sizes = scene.sizes.as_ref().unwrap();
    let d = scene.diameter;
    let mut sorted = sizes.diameters.to_vec();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2];
    // The cut at ln(0.6)/0.25 = -2.043σ and ln(1.8)/0.25 = +2.351σ keeps the probabilities
    // Φ = 0.020510 to 0.990643, so the cut distribution's median is at Φ⁻¹(0.505577) =
    // 0.013979σ, d = 1.003501 d (to within one of the ~2,000 quantiles' spacing).
    assert!((median / d - 1.003501).abs() < 5e-4, "median {} d", median / d);
    assert!(sizes.smallest >= 0.6 * d && sizes.largest <= 1.8 * d);
    let logs: Vec<f64> = sorted.iter().map(|x| (x / d).ln()).collect();
    let mean = logs.iter().sum::<f64>() / logs.len() as f64;
    let sigma = (logs.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / logs.len() as f64).sqrt();
    // The cut at -2.0σ and +2.35σ narrows the σ of ln d a little.
    assert!(sigma > 0.2 && sigma < 0.25, "σ of ln d {sigma}");
    assert!((scene.solid_fraction() - 0.01).abs() < 0.01 / scene.particle_count as f64 * 4.0);
}

/// The deposit weighs each particle by its own volume: the gas fraction's deficit over
/// the box is the particles' total volume.
#[test]
fn the_gas_sees_each_particles_own_volume() {
    let scene = Scene::parse(&coupled_text("0.001")).unwrap();
    let sim = Simulation::new(scene.clone()).unwrap();
    let gas = sim.gas().unwrap();
    let cell = gas.grid.dx.powi(3);
    let deficit: f64 = gas.state.eps.iter().map(|e| (1.0 - e) * cell).sum();
    let solid = scene.sizes.as_ref().unwrap().solid_volume();
    assert!((deficit / solid - 1.0).abs() < 1e-9, "deposited {deficit:e} m3, particles {solid:e} m3");
    let one_size = scene.diameter.powi(3) * PI / 6.0 * scene.particle_count as f64;
    assert!((solid / one_size - 1.0).abs() > 0.05, "the sizes change the volume the test looks at");
}

#[test]
fn coupled_steps_with_sizes_are_identical_for_one_two_and_three_threads() {
    let base = Simulation::new(Scene::parse(&coupled_text("0.001")).unwrap()).unwrap();
    let bits = |threads: usize| {
        riser_kernels::fork_join::set_grains(500, 50);
        let mut sim = base.clone();
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            for _ in 0..4 {
                sim.step().unwrap();
            }
        });
        let slots = sim.slots_by_id();
        let p = sim.particles();
        let columns: Vec<u64> = slots
            .iter()
            .flat_map(|&k| [p.x[k as usize], p.vy[k as usize], p.ay[k as usize]])
            .map(f64::to_bits)
            .collect();
        let gas: Vec<u64> = sim.gas().unwrap().state.vel.iter().flatten().map(|v| v.to_bits()).collect();
        (columns, gas)
    };
    let one = bits(1);
    assert_eq!(one, bits(2), "2 threads");
    assert_eq!(one, bits(3), "3 threads");
}

#[test]
fn runs_with_sizes_restart_bit_for_bit() {
    let dir = scratch_dir("polydisperse");
    let scene = dir.join("sizes.toml");
    std::fs::write(&scene, coupled_text("0.0005")).unwrap();
    let scene = scene.to_str().unwrap();
    let (straight, split) = (dir.join("straight"), dir.join("split"));
    let (ok, _, err) = riser(&["--threads", "2", "run", scene, "--out", straight.to_str().unwrap()]);
    assert!(ok, "{err}");
    let (ok, _, err) = riser(&["--threads", "1", "run", scene, "--out", split.to_str().unwrap(), "--until", "0.00023"]);
    assert!(ok, "{err}");
    let (ok, _, err) = riser(&["--threads", "2", "resume", split.to_str().unwrap()]);
    assert!(ok, "{err}");
    let newest = |run: &std::path::Path| {
        std::fs::read(riser_checkpoints::list(&run.join("checkpoints")).unwrap().pop().unwrap()).unwrap()
    };
    assert_eq!(newest(&split), newest(&straight));
    assert_eq!(
        std::fs::read_to_string(split.join("timeseries.csv")).unwrap(),
        std::fs::read_to_string(straight.join("timeseries.csv")).unwrap()
    );
}

/// A particle file of two sizes starts a run with each particle's own diameter; export
/// writes them back.
#[test]
fn a_file_of_two_sizes_keeps_each_diameter() {
    let dir = scratch_dir("polydisperse-file");
    let d = 69e-6;
    let mut csv = String::from("id,x,y,z,diameter,density\n");
    for k in 0..40 {
        let size = if k % 4 == 0 { 2.0 * d } else { d };
        let (x, y, z) = ((k % 5) as f64 * 5.0 * d + 2.0 * d, (k / 5) as f64 * 5.0 * d + 2.0 * d, 10.0 * d);
        csv.push_str(&format!("{},{x:e},{y:e},{z:e},{size:e},2500\n", 100 + k));
    }
    std::fs::write(dir.join("init.csv"), csv).unwrap();
    let text = riser::COOLING_SCENE
        .replace("solid_fraction = 0.01\n", "from = \"init.csv\"\n")
        .replace("granular_temperature = 4.0e-4     # (2 cm/s)^2 per component\n", "")
        .replace("duration = 0.25", "duration = 0.0002")
        .replace("[\"30 d\", \"120 d\", \"30 d\"]", "[\"30 d\", \"45 d\", \"30 d\"]");
    std::fs::write(dir.join("scene.toml"), &text).unwrap();
    let scene = Scene::load(&dir.join("scene.toml")).unwrap();
    let sizes = scene.sizes.as_ref().expect("two sizes make a distribution");
    assert_eq!(sizes.diameters.iter().filter(|&&x| x == 2.0 * d).count(), 10);
    assert_eq!(sizes.diameters[0], 2.0 * d, "file id 100, riser id 0, is a large one");
    let run = dir.join("run");
    let (ok, _, err) = riser(&["run", dir.join("scene.toml").to_str().unwrap(), "--out", run.to_str().unwrap()]);
    assert!(ok, "{err}");
    let out = dir.join("out.csv");
    let (ok, _, err) = riser(&["export", run.to_str().unwrap(), "--to", out.to_str().unwrap()]);
    assert!(ok, "{err}");
    let exported = std::fs::read_to_string(out).unwrap();
    let large = exported.lines().skip(1).filter(|l| l.split(',').nth(7).unwrap().parse::<f64>().unwrap() == 2.0 * d);
    assert_eq!(large.count(), 10, "{exported}");
}

/// Overlaps in a file are judged by each pair's own contact distance.
#[test]
fn a_file_overlap_is_measured_against_the_pairs_mean_diameter() {
    let dir = scratch_dir("polydisperse-overlap");
    let d = 69e-6;
    // A small and a large grain 1.4 d apart: apart for two small grains, 0.07 of their
    // mean diameter (1.5 d) into each other.
    let csv = format!(
        "id,x,y,z,diameter,density\n1,{:e},{:e},{:e},{d:e},2500\n2,{:e},{:e},{:e},{:e},2500\n",
        5.0 * d,
        5.0 * d,
        5.0 * d,
        6.4 * d,
        5.0 * d,
        5.0 * d,
        2.0 * d
    );
    std::fs::write(dir.join("init.csv"), csv).unwrap();
    let text = riser::COOLING_SCENE
        .replace("solid_fraction = 0.01\n", "from = \"init.csv\"\n")
        .replace("granular_temperature = 4.0e-4     # (2 cm/s)^2 per component\n", "");
    std::fs::write(dir.join("scene.toml"), &text).unwrap();
    let err = Scene::load(&dir.join("scene.toml")).unwrap_err().to_string();
    assert!(err.contains("particles 1 and 2 overlap by 0.067 of their mean diameter"), "{err}");
}
