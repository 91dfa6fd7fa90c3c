//! A tiny fixed scene's checkpoint has a committed digest, so an accidental change of
//! the file format or of the trajectory fails loudly. After an intended change, bump
//! `riser_checkpoints::FORMAT_VERSION` or `riser::run::state::STATE_SCHEMA` as fits, and
//! update the digest here with the reason in the commit message.

use riser::analysis::diagnostics::Diagnostics;
use riser::run::state::{SeriesState, SimState, STATE_SCHEMA};
use riser::{Scene, Simulation};

const GOLDEN_XXH3: u64 = 0x2aef_797e_de05_d7ec;

#[test]
fn tiny_scene_checkpoint_matches_its_golden_digest() {
    let text = riser::COOLING_SCENE
        .replace("solid_fraction = 0.01", "count = 40")
        .replace("granular_temperature = 4.0e-4", "granular_temperature = 1.0e-2")
        .replace(r#"size = ["30 d", "120 d", "30 d"]"#, r#"size = ["8 d", "8 d", "8 d"]"#);
    let mut sim = Simulation::new(Scene::parse(&text).unwrap()).unwrap();
    let mut diagnostics = Diagnostics::new(&sim.view(), sim.scene().diagnostics);
    for _ in 0..20_000 {
        sim.step().unwrap();
        diagnostics.observe(sim.events());
    }
    assert!(sim.history().collisions > 0, "the tiny scene should collide");
    let bytes = SimState::capture(&sim, SeriesState::default(), &diagnostics.state).to_bytes().unwrap();
    let meta = riser_checkpoints::Meta {
        schema_version: STATE_SCHEMA,
        scene_hash: sim.scene().physics_hash(),
        step: sim.clock().step,
        time: sim.clock().time,
    };
    let mut file = riser_checkpoints::header(&meta, &bytes).to_vec();
    file.extend_from_slice(&bytes);
    let digest = xxhash_rust::xxh3::xxh3_64(&file);
    assert_eq!(digest, GOLDEN_XXH3, "checkpoint digest {digest:#018x} ({} bytes)", file.len());
}
