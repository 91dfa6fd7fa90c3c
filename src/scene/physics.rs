//! The physics of a scene as text and its hash: what a checkpoint is tied to, and what
//! `riser resume --scene` compares.

use super::{NormalLawSpec, Scene};

impl Scene {
    /// The settings that decide the trajectory, as (field, exact value) pairs. Output
    /// settings (name, duration, intervals, checkpoint policy) and the skin are left
    /// out: the trajectory does not depend on them (the skin only changes when the
    /// neighbour list is rebuilt, which `tests/determinism.rs` shows changes nothing).
    #[must_use]
    pub fn physics_fields(&self) -> Vec<(&'static str, String)> {
        let law = match self.normal_law {
            NormalLawSpec::Hertz { youngs_modulus, poisson_ratio, damping } => {
                format!("hertz E={youngs_modulus:?} nu={poisson_ratio:?} damping={damping:?}")
            }
            NormalLawSpec::Linear { stiffness } => format!("linear k={stiffness:?}"),
        };
        let mut fields = vec![
            ("seed", self.seed.to_string()),
            ("particles.diameter", format!("{:?}", self.diameter)),
            ("particles.density", format!("{:?}", self.density)),
            ("particles.count", self.particle_count.to_string()),
            ("particles.granular_temperature", format!("{:?}", self.granular_temperature)),
            ("box.size", format!("{:?}", self.box_size)),
            ("contact.restitution", format!("{:?}", self.restitution)),
            ("contact", law),
            ("cohesion.force", format!("{:?}", self.cohesion_force)),
            ("gravity.acceleration", format!("{:?}", self.gravity)),
            ("time.dt", format!("{:?}", self.dt)),
            ("gas", format!("{:?}", self.gas)),
        ];
        // Only when given, so every scene without it keeps its hash.
        if let Some(initial) = &self.initial {
            fields.push(("particles.from", format!("{} xxh3={:016x}", initial.given, initial.digest)));
        }
        if let Some(sizes) = &self.sizes {
            fields.push(("particles.sizes", sizes.given.clone()));
        }
        fields
    }

    /// xxh3 hash of [`Scene::physics_fields`]: what a checkpoint is tied to.
    #[must_use]
    pub fn physics_hash(&self) -> u64 {
        let mut text = String::new();
        for (field, value) in self.physics_fields() {
            text.push_str(field);
            text.push('=');
            text.push_str(&value);
            text.push('\n');
        }
        xxhash_rust::xxh3::xxh3_64(text.as_bytes())
    }

    /// The physics fields in which `other` differs from `self`: (field, self's value,
    /// other's value).
    #[must_use]
    pub fn physics_differences(&self, other: &Self) -> Vec<(&'static str, String, String)> {
        self.physics_fields()
            .into_iter()
            .zip(other.physics_fields())
            .filter(|(a, b)| a.1 != b.1)
            .map(|(a, b)| (a.0, a.1, b.1))
            .collect()
    }
}
