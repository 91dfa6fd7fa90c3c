//! Scene-file validation: a corpus of bad scenes that must each be refused with a
//! message naming the field and value, every shipped scene must load, and a few
//! conversions of good scenes.
//!
//! Each file in `tests/scenes/bad/` starts with one or more comment lines
//! `# error: <substring>`; loading the file must fail and the error's `Display` must
//! contain every such substring.

use riser::scene::{Scene, TimeStepRule};
use std::path::{Path, PathBuf};

/// Fewest bad-scene cases the corpus must hold.
const MIN_BAD_SCENES: usize = 25;

fn manifest_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The `*.toml` files of `dir`, sorted by name.
fn toml_files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("cannot list {}: {e}", dir.display()))
        .map(|entry| entry.expect("directory entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    files
}

/// The `# error:` substrings at the head of a corpus file.
fn expected_errors(text: &str) -> Vec<String> {
    text.lines()
        .filter_map(|line| line.trim_start().strip_prefix("# error:"))
        .map(|s| s.trim().to_owned())
        .filter(|s| !s.is_empty())
        .collect()
}

fn relative_metres_eq(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(b.abs())
}

#[test]
fn bad_scenes_are_refused_with_a_message_naming_field_and_value() {
    let dir = manifest_dir().join("tests/scenes/bad");
    let files = toml_files(&dir);
    assert!(
        files.len() >= MIN_BAD_SCENES,
        "only {} bad scenes in {}; want at least {MIN_BAD_SCENES}",
        files.len(),
        dir.display()
    );

    let mut failures = Vec::new();
    for path in &files {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{name}: cannot read: {e}"));
        let expected = expected_errors(&text);
        if expected.is_empty() {
            failures.push(format!("{name}: has no `# error:` line"));
            continue;
        }
        match Scene::load(path) {
            Ok(scene) => failures.push(format!("{name}: loaded, but should have been refused (scene: {scene:?})")),
            Err(e) => {
                let message = e.to_string();
                println!("{name}: {message}");
                // toml's parse errors quote the offending source line; when that line is
                // one of this file's own `# error:` comments (e.g. a missing key reported
                // at line 1) it would match itself, so drop such quoted lines first.
                let message: String =
                    message.lines().filter(|line| !line.contains("# error:")).collect::<Vec<_>>().join("\n");
                for want in &expected {
                    if !message.contains(want.as_str()) {
                        failures.push(format!("{name}: message does not contain {want:?}\n    message: {message}"));
                    }
                }
            }
        }
    }
    assert!(failures.is_empty(), "{} of {} bad scenes failed:\n{}", failures.len(), files.len(), failures.join("\n"));
}

#[test]
fn shipped_scenes_are_valid() {
    let dir = manifest_dir().join("scenes");
    let files = toml_files(&dir);
    assert!(!files.is_empty(), "no scenes in {}", dir.display());
    let failures: Vec<String> = files
        .iter()
        .filter_map(|path| {
            Scene::load(path).err().map(|e| format!("{}: {e}", path.file_name().unwrap().to_string_lossy()))
        })
        .collect();
    assert!(failures.is_empty(), "shipped scenes failed to load:\n{}", failures.join("\n"));
}

/// A minimal valid scene with the given diameter, box size and `[time]` step lines.
fn scene_with(diameter: &str, box_size: &str, time: &str) -> String {
    format!(
        r#"
format = 1

[particles]
diameter = {diameter}
density = 2500.0
solid_fraction = 0.01

[box]
size = {box_size}

[contact]
model = "hertz"
restitution = 0.97
youngs_modulus = 1.0e7
poisson_ratio = 0.22

[time]
{time}
duration = 0.01
"#
    )
}

fn parse(text: &str) -> Scene {
    Scene::parse(text).unwrap_or_else(|e| panic!("scene should be valid: {e}\n{text}"))
}

#[test]
fn lengths_convert_to_metres() {
    let d = 69e-6;
    let scene = parse(&scene_with(r#""69 um""#, r#"["30 d", "2 mm", 1.5e-3]"#, "dt = 1.0e-7"));
    assert!(relative_metres_eq(scene.diameter, d), "\"69 um\" -> {} m", scene.diameter);
    assert!(relative_metres_eq(scene.box_size[0], 30.0 * d), "\"30 d\" -> {} m, want {}", scene.box_size[0], 30.0 * d);
    assert!(relative_metres_eq(scene.box_size[1], 2e-3), "\"2 mm\" -> {} m", scene.box_size[1]);
    assert!(relative_metres_eq(scene.box_size[2], 1.5e-3), "1.5e-3 -> {} m", scene.box_size[2]);

    let scene = parse(&scene_with(r#""0.069 mm""#, r#"["30 d", "120 d", "3e-3 m"]"#, "dt = 1.0e-7"));
    assert!(relative_metres_eq(scene.diameter, d), "\"0.069 mm\" -> {} m", scene.diameter);
    assert!(relative_metres_eq(scene.box_size[1], 120.0 * d));
    assert!(relative_metres_eq(scene.box_size[2], 3e-3), "\"3e-3 m\" -> {} m", scene.box_size[2]);
}

/// floor(φ · W · 4W · W / V_p) with W = `w_diameters` d, d = 69 µm, φ = 0.01.
fn expected_count(w_diameters: f64) -> usize {
    let d = 69e-6_f64;
    let w = w_diameters * d;
    let particle_volume = std::f64::consts::PI / 6.0 * d.powi(3);
    (0.01 * w * (4.0 * w) * w / particle_volume).floor() as usize
}

#[test]
fn default_scene_has_2062_particles() {
    let scene = Scene::parse(riser::COOLING_SCENE).unwrap_or_else(|e| panic!("default scene: {e}"));
    assert_eq!(expected_count(30.0), 2062);
    assert_eq!(scene.particle_count, 2062);
    assert!(relative_metres_eq(scene.diameter, 69e-6));
    assert!(relative_metres_eq(scene.box_size[0], 30.0 * 69e-6));
    assert!(relative_metres_eq(scene.box_size[1], 120.0 * 69e-6));
}

#[test]
fn bench_w60_scene_has_16501_particles() {
    let scene = Scene::load(&manifest_dir().join("scenes/bench_w60.toml")).unwrap_or_else(|e| panic!("bench_w60: {e}"));
    assert_eq!(expected_count(60.0), 16_501);
    assert_eq!(scene.particle_count, 16_501);
    assert_eq!(scene.name, "bench_w60");
}

#[test]
fn dt_fraction_is_a_fraction_of_the_collision_time() {
    let scene =
        parse(&scene_with(r#""69 um""#, r#"["30 d", "120 d", "30 d"]"#, "dt_fraction = 0.02\nreference_speed = 1.0"));
    let want = 0.02 * scene.collision_time(1.0);
    assert!(want > 0.0 && want.is_finite());
    assert!(relative_metres_eq(scene.dt, want), "dt = {} s, want {want} s", scene.dt);
    assert_eq!(scene.dt_rule, TimeStepRule::CollisionFraction { fraction: 0.02, reference_speed: 1.0 });

    // reference_speed defaults to 1 m/s.
    let default_speed = parse(&scene_with(r#""69 um""#, r#"["30 d", "120 d", "30 d"]"#, "dt_fraction = 0.02"));
    assert!(relative_metres_eq(default_speed.dt, want));
}
