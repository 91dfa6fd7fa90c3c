//! The simulation state as it is checkpointed: an rkyv archive of plain columns in id
//! order, fixed-width integers only, no scratch. Everything needed to continue bit for
//! bit is here; the neighbour list is not, because the trajectory does not depend on
//! when it was built (see `tests/determinism.rs`), so a restart simply rebuilds it.

use crate::analysis::diagnostics::DiagnosticsState;
use crate::scene::Scene;
use crate::sim::history::ContactHistory;
use crate::sim::history::{ContactRecord, Strain};
use crate::sim::{Clock, RestoredParts, SimError, Simulation};
use riser_checkpoints::{Checkpoint, CheckpointError};
use riser_kernels::wall::PLANE;
use riser_kernels::Particles;
use rkyv::{Archive, Deserialize, Serialize};

/// Layout version of [`SimState`]; bump on any change to it. 2: gas fields; 3: diagnostics;
/// 4: the fluctuation histogram counts its two tails apart; 5: spin and each contact's
/// tangential displacement (friction); 6: wall contacts.
pub const STATE_SCHEMA: u32 = 6;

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
    /// Tangential displacement [m] (zero without friction).
    pub shear: [f64; 3],
    /// Rolling displacement [m] (zero without rolling resistance).
    pub roll: [f64; 3],
}

/// A particle's contact with a wall (`riser_kernels::wall`), in contact when saved.
#[derive(Archive, Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
pub struct WallContactState {
    pub id: u64,
    /// 2 a for the plane x_a = 0, 2 a + 1 for x_a = L_a.
    pub wall: u8,
    /// The grain of the wall's lining met, or `riser_kernels::wall::PLANE`.
    pub grain: u32,
    /// Tangential and rolling displacements [m] (zero without friction).
    pub shear: [f64; 3],
    pub roll: [f64; 3],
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
    /// Angular velocity [rad/s]; empty without friction.
    pub wx: Vec<f64>,
    pub wy: Vec<f64>,
    pub wz: Vec<f64>,
    /// Active contacts in key order.
    pub contacts: Vec<ContactState>,
    /// Collisions since the run began.
    pub collisions: u64,
    pub series: SeriesState,
    /// The gas phase, when the scene has one.
    pub gas: Option<GasSnapshot>,
    /// The diagnostics' accumulators (histograms), so a resumed run continues them.
    pub diagnostics: DiagnosticsState,
    /// Wall contacts in contact, in (id, wall) order; empty without walls.
    pub wall_contacts: Vec<WallContactState>,
}

impl SimState {
    /// The state of `sim`, columns gathered into id order.
    #[must_use]
    pub fn capture(sim: &Simulation, series: SeriesState, diagnostics: &DiagnosticsState) -> Self {
        let slots = sim.slots_by_id();
        let p = sim.particles();
        let (clock, history) = (sim.clock(), sim.history_as_it_stands());
        let column = |c: &[f64]| slots.iter().map(|&k| c[k as usize]).collect::<Vec<f64>>();
        // Absent without friction.
        let spin = |c: &[f64]| if c.is_empty() { Vec::new() } else { column(c) };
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
            wx: spin(&p.wx),
            wy: spin(&p.wy),
            wz: spin(&p.wz),
            contacts: history
                .iter()
                .map(|(&(lower_id, higher_id), r)| {
                    let Strain { shear, roll } = history.strain((lower_id, higher_id));
                    ContactState {
                        lower_id,
                        higher_id,
                        onset_step: r.onset_step,
                        onset_time: r.onset_time,
                        impact_speed: r.impact_speed,
                        shear,
                        roll,
                    }
                })
                .collect(),
            collisions: history.collisions,
            wall_contacts: history
                .wall_contacts()
                .map(|(&(id, wall, grain), s)| WallContactState { id, wall, grain, shear: s.shear, roll: s.roll })
                .collect(),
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

/// The largest step a state may hold: beyond 2^53 the step no longer converts to f64
/// exactly and the simulated time cannot resolve one step.
pub const MAX_STEP: u64 = 1 << 53;

/// The state of `checkpoint`, archive-validated and checked for meaning
/// ([`ArchivedSimState::check`]) against `scene` when it is known.
/// `converted` holds the state of a checkpoint of an older layout once converted
/// ([`super::migrate`]); pass `&mut None`.
pub fn open_state<'a>(
    checkpoint: &'a Checkpoint,
    converted: &'a mut Option<rkyv::util::AlignedVec>,
    scene: Option<&Scene>,
) -> Result<&'a ArchivedSimState, CheckpointError> {
    let state = access_state(checkpoint, converted)?;
    let refused = |reason: String| CheckpointError::Refused { path: checkpoint.path().to_path_buf(), reason };
    let meta = checkpoint.meta();
    if meta.step != state.step.to_native() || meta.time.to_bits() != state.time.to_native().to_bits() {
        return Err(refused(format!(
            "the header says step {} at t = {:e} s, the state step {} at t = {:e} s",
            meta.step,
            meta.time,
            state.step.to_native(),
            state.time.to_native()
        )));
    }
    state.check(scene).map_err(refused)?;
    Ok(state)
}

/// The archived state of `checkpoint`, validated as an archive only: in place for
/// today's layout, else converted into `converted` ([`super::migrate`]) and read there.
pub fn access_state<'a>(
    checkpoint: &'a Checkpoint,
    converted: &'a mut Option<rkyv::util::AlignedVec>,
) -> Result<&'a ArchivedSimState, CheckpointError> {
    *converted = super::migrate::current_layout(checkpoint)?;
    match converted {
        Some(bytes) => rkyv::access::<ArchivedSimState, rkyv::rancor::Error>(bytes)
            .map_err(|e| CheckpointError::Invalid { path: checkpoint.path().to_path_buf(), reason: e.to_string() }),
        None => checkpoint.access::<ArchivedSimState>(STATE_SCHEMA),
    }
}

/// `Err` naming `field`, its `value` and what is valid, unless `ok`.
fn require(ok: bool, field: impl FnOnce() -> String, value: impl std::fmt::Display, valid: &str) -> Result<(), String> {
    if ok {
        Ok(())
    } else {
        Err(format!("{} = {value} (valid: {valid})", field()))
    }
}

impl ArchivedSimState {
    /// Checks that the state means something before anything uses it (a writer bug or
    /// a flipped bit in memory passes every checksum): columns of one length, a finite
    /// non-negative time consistent with the step, finite positive radii and inverse
    /// masses, finite velocities and forces, contacts between existing particles,
    /// finite gas fields; with the scene, also the particle count, the positions inside
    /// the box and the time equal to step x dt. The error names the field and value.
    pub fn check(&self, scene: Option<&Scene>) -> Result<(), String> {
        self.check_alone()?;
        let Some(scene) = scene else { return Ok(()) };
        self.check_fits(scene)?;
        let (step, time) = (self.step.to_native(), self.time.to_native());
        let expected = step as f64 * scene.dt;
        // The clock adds dt once per step, so its rounding grows with the step count.
        let slack = 1e-9 * expected + 0.5 * scene.dt;
        let consistent = format!("step x dt = {expected:e} s (step {step}, dt {:e} s)", scene.dt);
        require((time - expected).abs() <= slack, || "time".into(), time, &consistent)
    }

    /// What can be checked without a scene (see [`ArchivedSimState::check`]).
    fn check_alone(&self) -> Result<(), String> {
        let n = self.x.len();
        let step = self.step.to_native();
        let time = self.time.to_native();
        require(step <= MAX_STEP, || "step".into(), step, "at most 2^53")?;
        require(time.is_finite() && time >= 0.0, || "time".into(), time, "a finite time >= 0 s")?;
        let columns = [
            ("y", &self.y),
            ("z", &self.z),
            ("vx", &self.vx),
            ("vy", &self.vy),
            ("vz", &self.vz),
            ("fx", &self.fx),
            ("fy", &self.fy),
            ("fz", &self.fz),
            ("radius", &self.radius),
            ("inv_mass", &self.inv_mass),
        ];
        for (name, column) in columns {
            let what = format!("as many entries as x ({n})");
            require(column.len() == n, || format!("length of {name}"), column.len(), &what)?;
        }
        let spin = self.wx.len();
        let what = format!("as many entries as x ({n}), or none (no friction)");
        require(spin == n || spin == 0, || "length of wx".into(), spin, &what)?;
        for (name, column) in [("wy", &self.wy), ("wz", &self.wz)] {
            let what = format!("as many entries as wx ({spin})");
            require(column.len() == spin, || format!("length of {name}"), column.len(), &what)?;
        }
        for (name, column) in [
            ("vx", &self.vx),
            ("vy", &self.vy),
            ("vz", &self.vz),
            ("fx", &self.fx),
            ("fy", &self.fy),
            ("fz", &self.fz),
            ("wx", &self.wx),
            ("wy", &self.wy),
            ("wz", &self.wz),
        ] {
            for (k, v) in column.iter().enumerate() {
                let v = v.to_native();
                require(v.is_finite(), || format!("{name}[{k}]"), v, "a finite number")?;
            }
        }
        for (name, column) in [("radius", &self.radius), ("inv_mass", &self.inv_mass)] {
            for (k, v) in column.iter().enumerate() {
                let v = v.to_native();
                require(v.is_finite() && v > 0.0, || format!("{name}[{k}]"), v, "a finite number > 0")?;
            }
        }
        for (name, column) in [("x", &self.x), ("y", &self.y), ("z", &self.z)] {
            for (k, v) in column.iter().enumerate() {
                let v = v.to_native();
                require(v.is_finite(), || format!("{name}[{k}]"), v, "a finite position in m")?;
            }
        }
        for (k, c) in self.contacts.iter().enumerate() {
            let (lower, higher) = (c.lower_id.to_native(), c.higher_id.to_native());
            let ids = format!("ids a < b < {n}");
            require(
                lower < higher && higher < n as u64,
                || format!("contacts[{k}] ids"),
                format!("({lower}, {higher})"),
                &ids,
            )?;
            let onset = c.onset_step.to_native();
            require(onset <= step, || format!("contacts[{k}].onset_step"), onset, "at most the state's step")?;
            let t = c.onset_time.to_native();
            require(t.is_finite() && t >= 0.0, || format!("contacts[{k}].onset_time"), t, "a finite time >= 0 s")?;
            let v = c.impact_speed.to_native();
            require(v.is_finite() && v >= 0.0, || format!("contacts[{k}].impact_speed"), v, "a finite speed >= 0 m/s")?;
            for (name, column) in [("shear", &c.shear), ("roll", &c.roll)] {
                for (a, s) in column.iter().enumerate() {
                    let s = s.to_native();
                    require(s.is_finite(), || format!("contacts[{k}].{name}[{a}]"), s, "a finite displacement in m")?;
                }
            }
        }
        for (k, c) in self.wall_contacts.iter().enumerate() {
            let id = c.id.to_native();
            require(id < n as u64, || format!("wall_contacts[{k}].id"), id, &format!("an id below {n}"))?;
            require(c.wall < 6, || format!("wall_contacts[{k}].wall"), c.wall, "a wall index 0 to 5")?;
            for (name, column) in [("shear", &c.shear), ("roll", &c.roll)] {
                for (a, s) in column.iter().enumerate() {
                    let s = s.to_native();
                    let field = || format!("wall_contacts[{k}].{name}[{a}]");
                    require(s.is_finite(), field, s, "a finite displacement in m")?;
                }
            }
        }
        if let Some(g) = self.gas.as_ref() {
            let cells = g.pressure.len();
            for (name, column) in
                [("gas.vel_x", &g.vel_x), ("gas.vel_y", &g.vel_y), ("gas.vel_z", &g.vel_z), ("gas.eps", &g.eps)]
            {
                let what = format!("as many entries as gas.pressure ({cells})");
                require(column.len() == cells, || format!("length of {name}"), column.len(), &what)?;
            }
            for (name, column) in [
                ("gas.vel_x", &g.vel_x),
                ("gas.vel_y", &g.vel_y),
                ("gas.vel_z", &g.vel_z),
                ("gas.pressure", &g.pressure),
            ] {
                for (k, v) in column.iter().enumerate() {
                    let v = v.to_native();
                    require(v.is_finite(), || format!("{name}[{k}]"), v, "a finite number")?;
                }
            }
            for (k, v) in g.eps.iter().enumerate() {
                let v = v.to_native();
                require(v > 0.0 && v <= 1.0, || format!("gas.eps[{k}]"), v, "a gas fraction in (0, 1]")?;
            }
            let m = g.mean_gradient.to_native();
            require(m.is_finite(), || "gas.mean_gradient".into(), m, "a finite pressure gradient")?;
        }
        for (k, counts) in self.diagnostics.fluctuations.counts.iter().enumerate() {
            let bins = crate::analysis::diagnostics::FLUCTUATION_BINS;
            require(
                counts.len() == bins,
                || format!("length of diagnostics.fluctuations.counts[{k}]"),
                counts.len(),
                &bins.to_string(),
            )?;
        }
        Ok(())
    }

    /// Whether the state fits `scene`: its particle count, positions inside its box.
    fn check_fits(&self, scene: &Scene) -> Result<(), String> {
        let n = self.x.len();
        let count = format!("the scene's particle count {}", scene.particle_count);
        require(n == scene.particle_count, || "particle count".into(), n, &count)?;
        for (axis, (name, column)) in [("x", &self.x), ("y", &self.y), ("z", &self.z)].into_iter().enumerate() {
            let length = scene.box_size[axis];
            let inside = format!("inside the box, 0 to {length:e} m");
            for (k, v) in column.iter().enumerate() {
                let v = v.to_native();
                require((0.0..=length).contains(&v), || format!("{name}[{k}]"), v, &inside)?;
            }
        }
        for (k, c) in self.wall_contacts.iter().enumerate() {
            let walled = scene.walled[usize::from(c.wall / 2)];
            let what = "a wall of the scene's [walls]";
            require(walled, || format!("wall_contacts[{k}].wall"), riser_kernels::wall::wall_name(c.wall), what)?;
            let grain = c.grain.to_native();
            let grains = scene.lining.map_or(0, |l| l.count());
            let what = format!("a grain below {grains} of the scene's [walls.grains], or the plane ({PLANE})");
            require(grain == PLANE || (grain as usize) < grains, || format!("wall_contacts[{k}].grain"), grain, &what)?;
        }
        Ok(())
    }

    /// Number of particles.
    #[must_use]
    pub fn particle_count(&self) -> usize {
        self.x.len()
    }

    /// The simulation of `scene` continuing this state exactly (the state is checked for
    /// meaning first, see [`ArchivedSimState::check`]).
    pub fn restore(&self, scene: Scene) -> Result<Simulation, SimError> {
        // Not the clock against this scene's dt: a study may continue a state with
        // another time step (`riser tradeoff --from`).
        self.check_alone().and_then(|()| self.check_fits(&scene)).map_err(SimError::BadState)?;
        let mut history = ContactHistory::restored(self.contacts(), self.collisions.to_native());
        for c in self.contacts.iter() {
            let strain = Strain { shear: c.shear.map(|s| s.to_native()), roll: c.roll.map(|s| s.to_native()) };
            history.set_strain((c.lower_id.to_native(), c.higher_id.to_native()), strain);
        }
        history.set_wall_contacts(self.wall_contacts.iter().map(|c| {
            let strain = Strain { shear: c.shear.map(|s| s.to_native()), roll: c.roll.map(|s| s.to_native()) };
            ((c.id.to_native(), c.wall, c.grain.to_native()), strain)
        }));
        let parts = RestoredParts {
            particles: self.particles(),
            history,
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
            wx: column(&self.wx),
            wy: column(&self.wy),
            wz: column(&self.wz),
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

    /// With spin columns (friction): the rotational kinetic energy Σ ½ I ω² [J] and the
    /// grains' spin angular momentum Σ I ω [kg m²/s], I = (2/5) m R², summed in id order
    /// from the archived columns; `None` without them.
    #[must_use]
    pub fn spin_energy_and_momentum(&self) -> Option<(f64, [f64; 3])> {
        if self.wx.is_empty() {
            return None;
        }
        let (mut energy, mut momentum) = (0.0, [0.0; 3]);
        for k in 0..self.x.len() {
            let r = self.radius[k].to_native();
            let inertia = 0.4 * r * r / self.inv_mass[k].to_native();
            let w = [self.wx[k].to_native(), self.wy[k].to_native(), self.wz[k].to_native()];
            energy += 0.5 * inertia * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
            for a in 0..3 {
                momentum[a] += inertia * w[a];
            }
        }
        Some((energy, momentum))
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
