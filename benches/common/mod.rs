//! The benchmarks' scenes: `scenes/bench_w60.toml`'s material and settings (d = 69 um,
//! Hertz e = 0.97, E = 1e7, no gravity, T = 2.5e-3 m²/s², dt = 1e-7 s, skin 0.5 d) in a
//! W x 4W x W box sized for a particle count and solid fraction.

use riser::Scene;

/// `count` particles at solid fraction `solid_fraction`, with square-force cohesion of
/// `cohesion` [N] if given.
pub fn bench_scene(name: String, count: usize, solid_fraction: f64, cohesion: Option<f64>) -> Scene {
    let mut scene = Scene::parse(include_str!("../../scenes/bench_w60.toml")).expect("bench_w60 is valid");
    let w = (count as f64 * std::f64::consts::PI / 6.0 / solid_fraction / 4.0).cbrt() * scene.diameter;
    scene.name = name;
    scene.box_size = [w, 4.0 * w, w];
    scene.particle_count = count;
    scene.cohesion_force = cohesion;
    scene
}
