//! Checkpoint write and open at 1M particles: GB/s written, open time before and after
//! archive validation, bytes per particle on disk.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use riser::run::state::{ArchivedSimState, ContactState, SeriesState, SimState, STATE_SCHEMA};
use riser_checkpoints::{Checkpoint, Meta};

const PARTICLES: usize = 1_000_000;
const CONTACTS: usize = 20_000;

fn state() -> SimState {
    let column = |k: f64| (0..PARTICLES).map(|i| k + i as f64 * 1e-9).collect::<Vec<f64>>();
    SimState {
        step: 1,
        time: 1e-7,
        x: column(1.0),
        y: column(2.0),
        z: column(3.0),
        vx: column(4.0),
        vy: column(5.0),
        vz: column(6.0),
        fx: column(7.0),
        fy: column(8.0),
        fz: column(9.0),
        radius: column(10.0),
        inv_mass: column(11.0),
        wx: Vec::new(),
        wy: Vec::new(),
        wz: Vec::new(),
        contacts: (0..CONTACTS as u64)
            .map(|i| ContactState {
                lower_id: i,
                higher_id: i + 1,
                onset_step: i,
                onset_time: 0.0,
                impact_speed: 0.01,
                shear: [0.0; 3],
                roll: [0.0; 3],
            })
            .collect(),
        collisions: 0,
        series: SeriesState::default(),
        gas: None,
        diagnostics: riser::analysis::diagnostics::DiagnosticsState::default(),
        wall_contacts: Vec::new(),
    }
}

fn bench(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("riser-bench-ckpt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(riser_checkpoints::file_name(1));
    let state = state();
    let bytes = state.to_bytes().unwrap();
    let meta = Meta { schema_version: STATE_SCHEMA, scene_hash: 1, step: 1, time: 1e-7 };
    riser_checkpoints::write(&path, &meta, &bytes).unwrap();
    let on_disk = std::fs::metadata(&path).unwrap().len();
    eprintln!(
        "checkpoint of {PARTICLES} particles and {CONTACTS} contacts: {on_disk} bytes, {:.1} bytes per particle ({:.1} with contacts at 40 B each)",
        on_disk as f64 / PARTICLES as f64,
        (on_disk - 40 * CONTACTS as u64) as f64 / PARTICLES as f64
    );

    let mut group = c.benchmark_group("checkpoint_1M");
    group.sample_size(10);
    group.throughput(Throughput::Bytes(on_disk));
    group.bench_function("serialise_and_write_fsync", |b| {
        b.iter(|| {
            let bytes = state.to_bytes().unwrap();
            riser_checkpoints::write(&path, &meta, &bytes).unwrap();
        });
    });
    group.bench_function("open_verify_checksums", |b| b.iter(|| Checkpoint::open(&path).unwrap()));
    group.bench_function("open_and_validate_archive", |b| {
        b.iter(|| {
            let c = Checkpoint::open(&path).unwrap();
            c.access::<ArchivedSimState>(STATE_SCHEMA).unwrap().particle_count()
        });
    });
    group.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, bench);
criterion_main!(benches);
