//! Checkpoints of an older state layout, read by this riser: a run of days started by
//! one version continues under the next. Each older layout is mirrored here exactly as
//! it was written (rkyv reads by layout, so field order and types must match), converted
//! to today's [`SimState`] and archived again in memory, where the usual checks then read
//! it as they read a current checkpoint.
//!
//! - Schema 3 (before 2026-12-15): the fluctuation histogram held both tails in one
//!   count per direction. Today's keeps them apart; the old sum is carried as the lower
//!   tail (only the tails' sum enters the densities and sample counts, so no result
//!   changes), as `riser analyze` reads the old fluctuations.csv.
//! - Schema 4 (before 2026-12-22): no spin columns and no tangential displacement per
//!   contact; every run before was frictionless, so they are empty and zero.
//! - Schema 5 (before 2026-12-24): no wall contacts (there were no walls), and each
//!   contact's tangential displacement stored as its list side i's, a side the file does
//!   not record (today's is the lower id's): those displacements are zeroed, so a
//!   frictional run resumes with its contacts unstrained (their spin, velocities and
//!   rolling displacements as saved); frictionless ones resume exactly.

use super::state::{ContactState, GasSnapshot, SeriesState, SimState, STATE_SCHEMA};
use crate::analysis::diagnostics::{DiagnosticsState, FluctuationHistogram, ImpactSet};
use riser_checkpoints::{Checkpoint, CheckpointError};
use rkyv::{Archive, Deserialize};

/// The oldest layout this riser reads.
pub const OLDEST_SCHEMA: u32 = 3;

#[derive(Archive, Deserialize)]
struct FluctuationHistogramV3 {
    range: f64,
    counts: [Vec<u64>; 3],
    outside: [u64; 3],
}

#[derive(Archive, Deserialize)]
struct DiagnosticsStateV3 {
    totals: ImpactSet,
    window: ImpactSet,
    fluctuations: FluctuationHistogramV3,
    window_samples: u64,
}

/// A contact before schema 5: no tangential displacement.
#[derive(Archive, Deserialize)]
struct ContactStateV4 {
    lower_id: u64,
    higher_id: u64,
    onset_step: u64,
    onset_time: f64,
    impact_speed: f64,
}

impl From<ContactStateV4> for ContactState {
    fn from(c: ContactStateV4) -> Self {
        Self {
            lower_id: c.lower_id,
            higher_id: c.higher_id,
            onset_step: c.onset_step,
            onset_time: c.onset_time,
            impact_speed: c.impact_speed,
            shear: [0.0; 3],
            roll: [0.0; 3],
        }
    }
}

#[derive(Archive, Deserialize)]
struct SimStateV4 {
    step: u64,
    time: f64,
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    vx: Vec<f64>,
    vy: Vec<f64>,
    vz: Vec<f64>,
    fx: Vec<f64>,
    fy: Vec<f64>,
    fz: Vec<f64>,
    radius: Vec<f64>,
    inv_mass: Vec<f64>,
    contacts: Vec<ContactStateV4>,
    collisions: u64,
    series: SeriesState,
    gas: Option<GasSnapshot>,
    diagnostics: DiagnosticsState,
}

/// Schema 5: as today's, without wall contacts.
#[derive(Archive, Deserialize)]
struct SimStateV5 {
    step: u64,
    time: f64,
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    vx: Vec<f64>,
    vy: Vec<f64>,
    vz: Vec<f64>,
    fx: Vec<f64>,
    fy: Vec<f64>,
    fz: Vec<f64>,
    radius: Vec<f64>,
    inv_mass: Vec<f64>,
    wx: Vec<f64>,
    wy: Vec<f64>,
    wz: Vec<f64>,
    contacts: Vec<ContactState>,
    collisions: u64,
    series: SeriesState,
    gas: Option<GasSnapshot>,
    diagnostics: DiagnosticsState,
}

impl From<SimStateV5> for SimState {
    fn from(s: SimStateV5) -> Self {
        Self {
            step: s.step,
            time: s.time,
            x: s.x,
            y: s.y,
            z: s.z,
            vx: s.vx,
            vy: s.vy,
            vz: s.vz,
            fx: s.fx,
            fy: s.fy,
            fz: s.fz,
            radius: s.radius,
            inv_mass: s.inv_mass,
            wx: s.wx,
            wy: s.wy,
            wz: s.wz,
            // Schema 5 kept a tangential displacement as the list's i's, which it did not
            // record, so the side is unknown: such contacts restart unstrained.
            contacts: s.contacts.into_iter().map(|c| ContactState { shear: [0.0; 3], ..c }).collect(),
            collisions: s.collisions,
            series: s.series,
            gas: s.gas,
            diagnostics: s.diagnostics,
            wall_contacts: Vec::new(),
        }
    }
}

impl From<SimStateV4> for SimStateV5 {
    fn from(s: SimStateV4) -> Self {
        Self {
            step: s.step,
            time: s.time,
            x: s.x,
            y: s.y,
            z: s.z,
            vx: s.vx,
            vy: s.vy,
            vz: s.vz,
            fx: s.fx,
            fy: s.fy,
            fz: s.fz,
            radius: s.radius,
            inv_mass: s.inv_mass,
            wx: Vec::new(),
            wy: Vec::new(),
            wz: Vec::new(),
            contacts: s.contacts.into_iter().map(ContactState::from).collect(),
            collisions: s.collisions,
            series: s.series,
            gas: s.gas,
            diagnostics: s.diagnostics,
        }
    }
}

#[derive(Archive, Deserialize)]
struct SimStateV3 {
    step: u64,
    time: f64,
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    vx: Vec<f64>,
    vy: Vec<f64>,
    vz: Vec<f64>,
    fx: Vec<f64>,
    fy: Vec<f64>,
    fz: Vec<f64>,
    radius: Vec<f64>,
    inv_mass: Vec<f64>,
    contacts: Vec<ContactStateV4>,
    collisions: u64,
    series: SeriesState,
    gas: Option<GasSnapshot>,
    diagnostics: DiagnosticsStateV3,
}

impl From<SimStateV3> for SimStateV4 {
    fn from(s: SimStateV3) -> Self {
        let f = s.diagnostics.fluctuations;
        Self {
            step: s.step,
            time: s.time,
            x: s.x,
            y: s.y,
            z: s.z,
            vx: s.vx,
            vy: s.vy,
            vz: s.vz,
            fx: s.fx,
            fy: s.fy,
            fz: s.fz,
            radius: s.radius,
            inv_mass: s.inv_mass,
            contacts: s.contacts,
            collisions: s.collisions,
            series: s.series,
            gas: s.gas,
            diagnostics: DiagnosticsState {
                totals: s.diagnostics.totals,
                window: s.diagnostics.window,
                fluctuations: FluctuationHistogram {
                    range: f.range,
                    counts: f.counts,
                    below: f.outside,
                    above: [0; 3],
                },
                window_samples: s.diagnostics.window_samples,
            },
        }
    }
}

/// The state of an older checkpoint in today's layout, archived; `None` when the
/// checkpoint is of today's layout already.
///
/// # Errors
/// A layout older than [`OLDEST_SCHEMA`] or newer than this riser's, or an archive that
/// does not validate as its layout.
pub fn current_layout(checkpoint: &Checkpoint) -> Result<Option<rkyv::util::AlignedVec>, CheckpointError> {
    let found = checkpoint.meta().schema_version;
    if found == STATE_SCHEMA {
        return Ok(None);
    }
    let invalid = |reason: String| CheckpointError::Invalid { path: checkpoint.path().to_path_buf(), reason };
    let state: SimState = match found {
        3 => {
            let archived = checkpoint.access::<ArchivedSimStateV3>(3)?;
            let v3 =
                rkyv::deserialize::<SimStateV3, rkyv::rancor::Error>(archived).map_err(|e| invalid(e.to_string()))?;
            SimStateV5::from(SimStateV4::from(v3)).into()
        }
        4 => {
            let archived = checkpoint.access::<ArchivedSimStateV4>(4)?;
            let v4 =
                rkyv::deserialize::<SimStateV4, rkyv::rancor::Error>(archived).map_err(|e| invalid(e.to_string()))?;
            SimStateV5::from(v4).into()
        }
        5 => {
            let archived = checkpoint.access::<ArchivedSimStateV5>(5)?;
            rkyv::deserialize::<SimStateV5, rkyv::rancor::Error>(archived).map_err(|e| invalid(e.to_string()))?.into()
        }
        _ => {
            return Err(CheckpointError::WrongSchema {
                path: checkpoint.path().to_path_buf(),
                found,
                expected: STATE_SCHEMA,
            })
        }
    };
    state.to_bytes().map(Some).map_err(|e| invalid(e.to_string()))
}
