//! Checkpoint files: write-then-open round trips any state exactly, and corrupted,
//! truncated or foreign files give clear errors, never a panic.

use proptest::prelude::*;
use proptest::strategy::ValueTree;
use riser::analysis::diagnostics::DiagnosticsState;
use riser::run::state::{ArchivedSimState, ContactState, SeriesState, SimState, WallContactState, STATE_SCHEMA};
use riser_checkpoints::{Checkpoint, CheckpointError, Meta};
use std::path::PathBuf;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("riser-ckfiles-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn state_strategy() -> impl Strategy<Value = SimState> {
    (0usize..200, 0usize..50, any::<u64>(), any::<u64>()).prop_flat_map(|(n, c, step, collisions)| {
        let column = move || prop::collection::vec(any::<f64>(), n);
        (
            prop::array::uniform11(column()),
            prop::collection::vec((any::<u64>(), any::<u64>(), any::<u64>(), any::<f64>(), any::<f64>()), c),
            Just(step),
            any::<f64>(),
            Just(collisions),
            (any::<u64>(), any::<u64>(), any::<[u64; 2]>()),
            prop::collection::vec(0.0f64..2.0, 0..20),
        )
            .prop_map(|(cols, contacts, step, time, collisions, (rows, at_last, tagged), impacts)| {
                let mut diagnostics = DiagnosticsState::default();
                for (k, &v) in impacts.iter().enumerate() {
                    diagnostics.totals.all.add(v);
                    if k % 2 == 0 {
                        diagnostics.window.singlet_doublet.add(v);
                    }
                }
                diagnostics.window_samples = impacts.len() as u64;
                let [x, y, z, vx, vy, vz, fx, fy, fz, radius, inv_mass] = cols;
                // Spin columns of their own values (a frictional state).
                let (wx, wy, wz) = (fy.clone(), fz.clone(), fx.clone());
                SimState {
                    step,
                    time,
                    x,
                    y,
                    z,
                    vx,
                    vy,
                    vz,
                    fx,
                    fy,
                    fz,
                    radius,
                    inv_mass,
                    wx,
                    wy,
                    wz,
                    // Wall contacts of their own values too, planes and grains.
                    wall_contacts: contacts
                        .iter()
                        .map(|&(a, b, _, onset_time, impact_speed)| WallContactState {
                            id: a,
                            wall: (b % 6) as u8,
                            grain: if b % 2 == 0 { riser_kernels::wall::PLANE } else { b as u32 },
                            shear: [impact_speed, onset_time, 0.0],
                            roll: [0.0, -impact_speed, onset_time],
                        })
                        .collect(),
                    contacts: contacts
                        .into_iter()
                        .map(|(a, b, onset_step, onset_time, impact_speed)| ContactState {
                            lower_id: a,
                            higher_id: b,
                            onset_step,
                            onset_time,
                            impact_speed,
                            shear: [onset_time, -impact_speed, 1e-9 * impact_speed],
                            roll: [impact_speed, 0.0, -onset_time],
                        })
                        .collect(),
                    collisions,
                    series: SeriesState { rows, collisions_at_last_row: at_last, tagged_at_last_row: tagged },
                    gas: None,
                    diagnostics,
                }
            })
    })
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn write(path: &std::path::Path, state: &SimState) {
    let meta = Meta { schema_version: STATE_SCHEMA, scene_hash: 7, step: state.step, time: state.time };
    riser_checkpoints::write(path, &meta, &state.to_bytes().unwrap()).unwrap();
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    #[test]
    fn write_then_open_round_trips(state in state_strategy()) {
        let dir = scratch("roundtrip");
        let path = dir.join(riser_checkpoints::file_name(state.step));
        write(&path, &state);
        let checkpoint = Checkpoint::open(&path).unwrap();
        prop_assert_eq!(checkpoint.meta().step, state.step);
        prop_assert_eq!(checkpoint.meta().time.to_bits(), state.time.to_bits());
        let archived = checkpoint.access::<ArchivedSimState>(STATE_SCHEMA).unwrap();
        // Zero-copy view of the columns.
        prop_assert_eq!(archived.particle_count(), state.x.len());
        let back: SimState = rkyv::deserialize::<SimState, rkyv::rancor::Error>(archived).unwrap();
        for (a, b) in [(&back.x, &state.x), (&back.vy, &state.vy), (&back.fz, &state.fz), (&back.inv_mass, &state.inv_mass)] {
            prop_assert_eq!(bits(a), bits(b));
        }
        prop_assert_eq!(back.contacts.len(), state.contacts.len());
        for (a, b) in back.contacts.iter().zip(&state.contacts) {
            prop_assert_eq!((a.lower_id, a.higher_id, a.onset_step), (b.lower_id, b.higher_id, b.onset_step));
            prop_assert_eq!((a.onset_time.to_bits(), a.impact_speed.to_bits()), (b.onset_time.to_bits(), b.impact_speed.to_bits()));
        }
        prop_assert_eq!((back.collisions, back.series), (state.collisions, state.series));
        std::fs::remove_file(&path).unwrap();
    }
}

fn sample_file(name: &str) -> (PathBuf, Vec<u8>) {
    let dir = scratch(name);
    let path = dir.join("sample.rkyv");
    let mut runner = proptest::test_runner::TestRunner::deterministic();
    let state = state_strategy().new_tree(&mut runner).unwrap().current();
    let mut state = state;
    state.x = (0..64).map(f64::from).collect();
    for c in [
        &mut state.y,
        &mut state.z,
        &mut state.vx,
        &mut state.vy,
        &mut state.vz,
        &mut state.fx,
        &mut state.fy,
        &mut state.fz,
        &mut state.radius,
        &mut state.inv_mass,
    ] {
        *c = vec![1.0; 64];
    }
    write(&path, &state);
    let bytes = std::fs::read(&path).unwrap();
    (path, bytes)
}

fn open_and_access(path: &std::path::Path) -> Result<(), CheckpointError> {
    let c = Checkpoint::open(path)?;
    c.access::<ArchivedSimState>(STATE_SCHEMA).map(|_| ())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    /// Any flipped byte or truncation is caught (by a checksum, the length, the magic
    /// or the archive validation) and reported, never trusted and never a panic.
    #[test]
    fn corrupted_files_are_refused(flips in prop::collection::vec((any::<prop::sample::Index>(), 1u8..=255), 0..4), cut in prop::option::of(any::<prop::sample::Index>())) {
        prop_assume!(!flips.is_empty() || cut.is_some());
        let (path, mut bytes) = sample_file("corrupt");
        for (at, mask) in &flips {
            let i = at.index(bytes.len());
            bytes[i] ^= mask;
        }
        if let Some(cut) = cut {
            bytes.truncate(cut.index(bytes.len()));
        }
        let bad = path.with_file_name(format!("bad-{}.rkyv", std::process::id()));
        std::fs::write(&bad, &bytes).unwrap();
        let result = open_and_access(&bad);
        prop_assert!(result.is_err(), "a corrupted file opened");
        let message = result.unwrap_err().to_string();
        prop_assert!(message.contains("checkpoint") || message.contains("riser"), "{}", message);
    }
}

#[test]
fn wrong_magic_future_format_and_wrong_schema_are_named() {
    let (path, bytes) = sample_file("versions");
    let mut magic = bytes.clone();
    magic[0] = b'X';
    std::fs::write(&path, &magic).unwrap();
    assert!(matches!(open_and_access(&path), Err(CheckpointError::BadMagic { .. })));

    // A future container version with a valid header checksum.
    let mut future = bytes.clone();
    future[8..12].copy_from_slice(&(riser_checkpoints::FORMAT_VERSION + 1).to_le_bytes());
    let own = xxhash_rust::xxh3::xxh3_64(&future[..56]);
    future[56..64].copy_from_slice(&own.to_le_bytes());
    std::fs::write(&path, &future).unwrap();
    let err = open_and_access(&path).unwrap_err();
    assert!(
        matches!(err, CheckpointError::FutureFormat { found, .. } if found == riser_checkpoints::FORMAT_VERSION + 1),
        "{err}"
    );
    assert!(err.to_string().contains("newer riser"));

    let meta = Meta { schema_version: STATE_SCHEMA + 1, scene_hash: 1, step: 0, time: 0.0 };
    riser_checkpoints::write(&path, &meta, &bytes[riser_checkpoints::HEADER_LEN..]).unwrap();
    let err = open_and_access(&path).unwrap_err();
    assert!(matches!(err, CheckpointError::WrongSchema { .. }), "{err}");
}

/// Rotation keeps the newest K and never deletes the newest valid checkpoint, even
/// when newer ones are corrupt.
#[test]
fn rotation_keeps_the_newest_valid_checkpoint() {
    let dir = scratch("rotate");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let (_, bytes) = sample_file("rotate-source");
    for step in 1..=5u64 {
        std::fs::write(dir.join(riser_checkpoints::file_name(step)), &bytes).unwrap();
    }
    for step in 6..=7u64 {
        std::fs::write(dir.join(riser_checkpoints::file_name(step)), b"garbage").unwrap();
    }
    std::fs::write(dir.join(".checkpoint-00000000000000000009.rkyv.tmp-1"), b"half-written").unwrap();
    riser_checkpoints::rotate(&dir, 2).unwrap();
    let left: Vec<String> = riser_checkpoints::list(&dir)
        .unwrap()
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(left, [5u64, 6, 7].map(riser_checkpoints::file_name));
    assert!(!dir.join(".checkpoint-00000000000000000009.rkyv.tmp-1").exists());
    let (newest, skipped) = riser_checkpoints::newest_valid(&dir).unwrap();
    assert_eq!(newest.unwrap().path(), dir.join(riser_checkpoints::file_name(5)));
    assert_eq!(skipped.len(), 2);
}
