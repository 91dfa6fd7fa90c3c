//! The physics of a scene as text and its hash: what a checkpoint is tied to, and what
//! `riser resume --scene` compares.

use super::{CohesionSpec, NormalLawSpec, Scene};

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
            ("cohesion.force", format!("{:?}", self.square_force())),
            ("gravity.acceleration", format!("{:?}", self.gravity)),
            ("time.dt", format!("{:?}", self.dt)),
            ("gas", format!("{:?}", self.gas)),
        ];
        // Only when given, so every scene without it keeps its hash.
        if let Some(initial) = &self.initial {
            fields.push(("particles.from", format!("{} xxh3={:016x}", initial.given, initial.digest)));
        }
        if self.walled.iter().any(|&w| w) {
            fields.push(("walls", format!("{:?} lining {:?}", self.walled, self.lining)));
        }
        if let Some(sizes) = &self.sizes {
            fields.push(("particles.sizes", sizes.given.clone()));
        }
        if let Some(CohesionSpec::VanDerWaals(vdw)) = &self.cohesion {
            fields.push(("cohesion.van_der_waals", format!("{vdw:?}")));
        }
        if let Some(CohesionSpec::Jkr { surface_energy, separation }) = &self.cohesion {
            fields.push(("cohesion.jkr", format!("surface_energy={surface_energy:?} separation={separation:?}")));
        }
        if self.friction.is_active() {
            fields.push(("friction", format!("{:?}", self.friction)));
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
    /// other's value), "(absent)" for a field only one of them has (`particles.from`,
    /// `particles.sizes`, `cohesion.van_der_waals`, `cohesion.jkr`, `friction`).
    #[must_use]
    pub fn physics_differences(&self, other: &Self) -> Vec<(&'static str, String, String)> {
        let (mine, theirs) = (self.physics_fields(), other.physics_fields());
        let value = |fields: &[(&'static str, String)], name: &str| {
            fields.iter().find(|f| f.0 == name).map_or_else(|| "(absent)".to_owned(), |f| f.1.clone())
        };
        let mut names: Vec<&'static str> = mine.iter().map(|f| f.0).collect();
        names.extend(theirs.iter().map(|f| f.0).filter(|n| !mine.iter().any(|f| f.0 == *n)));
        names
            .into_iter()
            .map(|name| (name, value(&mine, name), value(&theirs, name)))
            .filter(|(_, a, b)| a != b)
            .collect()
    }
}
