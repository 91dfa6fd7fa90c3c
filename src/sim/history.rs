//! Contact history keyed by particle ids (physics.md §10.2): every pair in contact has
//! a record with its onset and impact speed; when it separates, its duration is known.
//! A `BTreeMap` keeps iteration in key order, so nothing downstream depends on hashing
//! or on storage order.

use std::collections::BTreeMap;

/// A pair key: (lower id, higher id).
pub type PairKey = (u64, u64);

/// The key of the pair of ids `a`, `b`.
#[must_use]
pub fn pair_key(a: u64, b: u64) -> PairKey {
    if a < b {
        (a, b)
    } else {
        (b, a)
    }
}

/// What is known about a contact while it lasts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactRecord {
    /// Step of the first force evaluation with overlap > 0.
    pub onset_step: u64,
    /// Simulated time of that evaluation [s].
    pub onset_time: f64,
    /// Normal approach speed (v_i - v_j)·n at that evaluation [m/s].
    pub impact_speed: f64,
}

/// The displacements a frictional contact carries [m]: tangential ξ and rolling ξ_r.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Strain {
    pub shear: [f64; 3],
    pub roll: [f64; 3],
}

/// A contact that has just ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EndedContact {
    pub pair: PairKey,
    pub record: ContactRecord,
    /// From onset to the first evaluation without overlap [s].
    pub duration: f64,
}

/// Active contacts plus running totals; part of the simulation state.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ContactHistory {
    active: BTreeMap<PairKey, ContactRecord>,
    /// Displacements of the active contacts that have one (friction), as the neighbour
    /// list last left them: what a rebuild or a restart hands on.
    strain: BTreeMap<PairKey, Strain>,
    /// The wall contacts in contact at the last rebuild (or as they stand, for a
    /// checkpoint), by (particle id, wall index), with their displacements (zero
    /// without friction): what a rebuild or a restart hands on. Walls are bodies, not
    /// particles, so they keep no onset records and count no collisions.
    walls: BTreeMap<WallKey, Strain>,
    /// Collisions (contact onsets) since the run began.
    pub collisions: u64,
}

/// A wall contact's key: (particle id, wall index, grain of the wall's lining or
/// `riser_kernels::wall::PLANE`), as in `riser_kernels::wall`.
pub type WallKey = (u64, u8, u32);

/// Contacts that began and ended in the last step, in key order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StepEvents {
    pub began: Vec<(PairKey, ContactRecord)>,
    pub ended: Vec<EndedContact>,
}

impl StepEvents {
    /// Forgets the previous step's events, keeping the buffers.
    pub fn clear(&mut self) {
        self.began.clear();
        self.ended.clear();
    }
}

impl ContactHistory {
    /// Pairs in contact.
    #[must_use]
    pub fn active_count(&self) -> usize {
        self.active.len()
    }

    /// The record of a pair in contact.
    #[must_use]
    pub fn get(&self, pair: PairKey) -> Option<&ContactRecord> {
        self.active.get(&pair)
    }

    /// Active contacts in key order.
    pub fn iter(&self) -> impl Iterator<Item = (&PairKey, &ContactRecord)> {
        self.active.iter()
    }

    /// Records a contact onset.
    pub fn begin(&mut self, pair: PairKey, record: ContactRecord, events: &mut StepEvents) {
        self.collisions += 1;
        self.active.insert(pair, record);
        events.began.push((pair, record));
    }

    /// Closes a contact at simulated time `time`.
    pub fn end(&mut self, pair: PairKey, time: f64, events: &mut StepEvents) {
        self.strain.remove(&pair);
        if let Some(record) = self.active.remove(&pair) {
            events.ended.push(EndedContact { pair, record, duration: time - record.onset_time });
        }
    }

    /// The tangential displacement of contact `pair` [m] (zero when it has none).
    #[must_use]
    pub fn strain(&self, pair: PairKey) -> Strain {
        self.strain.get(&pair).copied().unwrap_or_default()
    }

    /// Keeps the tangential displacement of active contact `pair` (a zero one is not
    /// stored).
    pub fn set_strain(&mut self, pair: PairKey, strain: Strain) {
        debug_assert!(self.active.contains_key(&pair), "only active contacts carry a displacement");
        if strain == Strain::default() {
            self.strain.remove(&pair);
        } else {
            self.strain.insert(pair, strain);
        }
    }

    /// Wall contacts in contact, in key order.
    pub fn wall_contacts(&self) -> impl Iterator<Item = (&WallKey, &Strain)> {
        self.walls.iter()
    }

    /// Whether wall contact `key` is in contact, and its displacements.
    #[must_use]
    pub fn wall_contact(&self, key: WallKey) -> Option<Strain> {
        self.walls.get(&key).copied()
    }

    /// Replaces the wall contacts with `contacts` (in any order).
    pub fn set_wall_contacts(&mut self, contacts: impl IntoIterator<Item = (WallKey, Strain)>) {
        self.walls.clear();
        self.walls.extend(contacts);
    }

    /// A history from saved contacts (in any order) and its collision total.
    #[must_use]
    pub fn restored(contacts: impl IntoIterator<Item = (PairKey, ContactRecord)>, collisions: u64) -> Self {
        Self { active: contacts.into_iter().collect(), collisions, ..Self::default() }
    }

    /// Approximate heap bytes (B-tree nodes hold up to 11 entries plus links).
    #[must_use]
    pub fn heap_bytes(&self) -> usize {
        (self.active.len() * (std::mem::size_of::<PairKey>() + std::mem::size_of::<ContactRecord>())
            + self.strain.len() * (std::mem::size_of::<PairKey>() + std::mem::size_of::<Strain>())
            + self.walls.len() * (std::mem::size_of::<WallKey>() + std::mem::size_of::<Strain>()))
            * 3
            / 2
    }
}
