//! The simulation state as it is checkpointed: an rkyv archive of plain columns in id
//! order, fixed-width integers only, no scratch. Everything needed to continue bit for
//! bit is here; the neighbour list is not, because the trajectory does not depend on
//! when it was built (see `tests/determinism.rs`), so a restart simply rebuilds it.

use crate::analysis::diagnostics::DiagnosticsState;
use crate::scene::Scene;
use crate::sim::history::ContactHistory;
use crate::sim::history::ContactRecord;
use crate::sim::{Clock, RestoredParts, SimError, Simulation};
use riser_kernels::Particles;
use rkyv::{Archive, Deserialize, Serialize};

/// Layout version of [`SimState`]; bump on any change to it. 2: gas fields; 3: diagnostics.
pub const STATE_SCHEMA: u32 = 3;

/// The gas phase's evolving fields (cell-indexed, see `riser_kernels::gas::flow`).
#[derive(Archive, Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct GasSnapshot {
    pub vel_x: Vec<f64>,
    pub vel_y: Vec<f64>,
    pub vel_z: Vec<f64>,
    pub pressure: Vec<f64>,
    /// Gas fraction the velocities belong to (ε^{n-1} of the next fluid step).
    pub eps: Vec<f64>,
    pub mean_gradient: f64,
    pub fluid_steps: u64,
}

/// One active contact.
#[derive(Archive, Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
pub struct ContactState {
    pub lower_id: u64,
    pub higher_id: u64,
    pub onset_step: u64,
    pub onset_time: f64,
    pub impact_speed: f64,
}

/// Where the run's time series stands.
#[derive(Archive, Serialize, Deserialize, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SeriesState {
    /// Data rows written up to and including this state's step.
    pub rows: u64,
    /// Collision count at the last row (the next row reports the difference).
    pub collisions_at_last_row: u64,
    /// Singlet–singlet and singlet–doublet collision counts at the last row.
    pub tagged_at_last_row: [u64; 2],
}

/// Everything a run needs to continue exactly. Particle columns are indexed by id.
#[derive(Archive, Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct SimState {
    pub step: u64,
    pub time: f64,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub z: Vec<f64>,
    pub vx: Vec<f64>,
    pub vy: Vec<f64>,
    pub vz: Vec<f64>,
    /// Contact force of the last evaluation: the dashpot's velocity predictor uses it.
    pub fx: Vec<f64>,
    pub fy: Vec<f64>,
    pub fz: Vec<f64>,
    pub radius: Vec<f64>,
    pub inv_mass: Vec<f64>,
    /// Active contacts in key order.
    pub contacts: Vec<ContactState>,
    /// Collisions since the run began.
    pub collisions: u64,
    pub series: SeriesState,
    /// The gas phase, when the scene has one.
    pub gas: Option<GasSnapshot>,
    /// The diagnostics' accumulators (histograms), so a resumed run continues them.
    pub diagnostics: DiagnosticsState,
}

impl SimState {
    /// The state of `sim`, columns gathered into id order.
    #[must_use]
    pub fn capture(sim: &Simulation, series: SeriesState, diagnostics: &DiagnosticsState) -> Self {
        let slots = sim.slots_by_id();
        let p = sim.particles();
        let (clock, history) = (sim.clock(), sim.history());
        let column = |c: &[f64]| slots.iter().map(|&k| c[k as usize]).collect::<Vec<f64>>();
        Self {
            step: clock.step,
            time: clock.time,
            x: column(&p.x),
            y: column(&p.y),
            z: column(&p.z),
            vx: column(&p.vx),
            vy: column(&p.vy),
            vz: column(&p.vz),
            fx: column(&p.fx),
            fy: column(&p.fy),
            fz: column(&p.fz),
            radius: column(&p.radius),
            inv_mass: column(&p.inv_mass),
            contacts: history
                .iter()
                .map(|(&(lower_id, higher_id), r)| ContactState {
                    lower_id,
                    higher_id,
                    onset_step: r.onset_step,
                    onset_time: r.onset_time,
                    impact_speed: r.impact_speed,
                })
                .collect(),
            collisions: history.collisions,
            series,
            gas: sim.gas().map(|g| GasSnapshot {
                vel_x: g.state.vel[0].clone(),
                vel_y: g.state.vel[1].clone(),
                vel_z: g.state.vel[2].clone(),
                pressure: g.state.pressure.clone(),
                eps: g.state.eps.clone(),
                mean_gradient: g.state.mean_gradient,
                fluid_steps: g.fluid_steps,
            }),
            diagnostics: diagnostics.clone(),
        }
    }

    /// Serialises to rkyv bytes.
    pub fn to_bytes(&self) -> Result<rkyv::util::AlignedVec, rkyv::rancor::Error> {
        rkyv::to_bytes::<rkyv::rancor::Error>(self)
    }
}

/// An archived column copied out as native f64.
fn native(column: &rkyv::vec::ArchivedVec<rkyv::rend::f64_le>) -> Vec<f64> {
    column.iter().map(|v| v.to_native()).collect()
}

impl ArchivedSimState {
    /// Number of particles.
    #[must_use]
    pub fn particle_count(&self) -> usize {
        self.x.len()
    }

    /// The simulation of `scene` continuing this state exactly.
    pub fn restore(&self, scene: Scene) -> Result<Simulation, SimError> {
        let parts = RestoredParts {
            particles: self.particles(),
            history: ContactHistory::restored(self.contacts(), self.collisions.to_native()),
            clock: Clock { step: self.step.to_native(), time: self.time.to_native() },
            gas: self.gas_state(),
        };
        Simulation::restored(scene, parts)
    }

    /// Rebuilds the particle columns (id = index) straight from the archive.
    #[must_use]
    pub fn particles(&self) -> Particles {
        let column = native;
        Particles {
            x: column(&self.x),
            y: column(&self.y),
            z: column(&self.z),
            vx: column(&self.vx),
            vy: column(&self.vy),
            vz: column(&self.vz),
            fx: column(&self.fx),
            fy: column(&self.fy),
            fz: column(&self.fz),
            radius: column(&self.radius),
            inv_mass: column(&self.inv_mass),
            id: (0..self.x.len() as u64).collect(),
            ax: Vec::new(),
            ay: Vec::new(),
            az: Vec::new(),
        }
    }

    /// The gas fields, if any, as plain vectors.
    #[must_use]
    pub fn gas_state(&self) -> Option<(riser_kernels::gas::flow::GasState, u64)> {
        let g = self.gas.as_ref()?;
        let column = native;
        Some((
            riser_kernels::gas::flow::GasState {
                vel: [column(&g.vel_x), column(&g.vel_y), column(&g.vel_z)],
                pressure: column(&g.pressure),
                eps: column(&g.eps),
                mean_gradient: g.mean_gradient.to_native(),
            },
            g.fluid_steps.to_native(),
        ))
    }

    /// The diagnostics' accumulators, deserialised.
    #[must_use]
    pub fn diagnostics_state(&self) -> DiagnosticsState {
        rkyv::deserialize::<DiagnosticsState, rkyv::rancor::Error>(&self.diagnostics)
            .expect("a validated archive deserialises")
    }

    /// Where the time series stood.
    #[must_use]
    pub fn series_state(&self) -> SeriesState {
        SeriesState {
            rows: self.series.rows.to_native(),
            collisions_at_last_row: self.series.collisions_at_last_row.to_native(),
            tagged_at_last_row: [
                self.series.tagged_at_last_row[0].to_native(),
                self.series.tagged_at_last_row[1].to_native(),
            ],
        }
    }

    /// Active contacts, as (key, record).
    pub fn contacts(&self) -> impl Iterator<Item = ((u64, u64), ContactRecord)> + '_ {
        self.contacts.iter().map(|c| {
            (
                (c.lower_id.to_native(), c.higher_id.to_native()),
                ContactRecord {
                    onset_step: c.onset_step.to_native(),
                    onset_time: c.onset_time.to_native(),
                    impact_speed: c.impact_speed.to_native(),
                },
            )
        })
    }

    /// Kinetic energy per direction [J] and total momentum [kg m/s], summed in id order
    /// from the archived columns.
    #[must_use]
    pub fn energy_and_momentum(&self) -> ([f64; 3], [f64; 3]) {
        let (mut e, mut p) = ([0.0; 3], [0.0; 3]);
        for k in 0..self.x.len() {
            let m = 1.0 / self.inv_mass[k].to_native();
            for (a, v) in
                [self.vx[k].to_native(), self.vy[k].to_native(), self.vz[k].to_native()].into_iter().enumerate()
            {
                e[a] += 0.5 * m * v * v;
                p[a] += m * v;
            }
        }
        (e, p)
    }
}
