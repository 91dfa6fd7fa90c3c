//! Steps one absent-physics variant (see `benches/physics.rs`) a given number of times,
//! for instruction counts under callgrind, which do not depend on the machine's load:
//!
//!     cargo build --release --example absent_physics
//!     valgrind --tool=callgrind target/release/examples/absent_physics absent 1000
//!
//! Variants: kernel_only, absent, zero_cohesion, zero_gravity, zero_both, cohesion,
//! gravity. The per-step cost is the difference of two step counts over their
//! difference (set-up and warm-up cancel).

#[path = "../benches/common/mod.rs"]
mod common;

use common::{physics_variant, warmed, KernelOnly, PHYSICS_VARIANTS};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let usage = "usage: absent_physics <variant> <steps>";
    let name = args.get(1).expect(usage);
    let steps: usize = args.get(2).and_then(|s| s.parse().ok()).expect(usage);
    let start = std::time::Instant::now();
    if name == "kernel_only" {
        let mut k = KernelOnly::new(&physics_variant(None, None));
        for _ in 0..steps {
            k.step();
        }
    } else {
        let (_, cohesion, gravity) =
            PHYSICS_VARIANTS.iter().find(|v| v.0 == name).unwrap_or_else(|| panic!("no variant {name}"));
        let mut sim = warmed(physics_variant(*cohesion, *gravity));
        for _ in 0..steps {
            sim.step().expect("step");
        }
    }
    println!("{name}: {steps} steps in {:.3} s", start.elapsed().as_secs_f64());
}
