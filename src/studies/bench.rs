//! `riser bench`: particle-steps per second and where a step's time goes.

use crate::sim::gas::GasTimers;
use crate::sim::ranks::Rank;
use crate::sim::{SimError, Simulation, StageTimers};
use std::time::{Duration, Instant};

/// One benchmark's measurements.
#[derive(Clone, Copy, Debug)]
pub struct BenchReport {
    pub particles: usize,
    pub steps: u64,
    pub threads: usize,
    pub wall: Duration,
    pub timers: StageTimers,
    pub particle_steps_per_second: f64,
    pub candidate_pairs: usize,
    pub contacts: usize,
    pub heap_bytes: usize,
    /// Multi-rate stepping's counts, when it is on.
    pub multirate: Option<crate::sim::multirate::MultirateStats>,
    /// The fluid steps' stages and the gas cell count, with gas.
    pub gas: Option<(GasTimers, usize)>,
    /// A distributed run's ranks, as rank 0 saw them (its stage timers are its slab's).
    pub ranks: Option<RanksReport>,
}

/// What the ranks of a distributed benchmark spent on communication, as rank 0 saw it.
#[derive(Clone, Copy, Debug)]
pub struct RanksReport {
    pub ranks: usize,
    /// How the box is cut ([`Rank::slabs`]).
    pub slabs: &'static str,
    /// Particles rank 0 owns, and holds with its ghosts.
    pub owned: usize,
    pub local: usize,
    /// Wall time in communication calls (waits for slower ranks included).
    pub communication: Duration,
    /// Words (8 bytes) rank 0 sent to other ranks: ghost updates, migrations, all.
    pub ghost_words: u64,
    pub migration_words: u64,
    pub words: u64,
    /// Whole-system rebuilds (migrations).
    pub rebuilds: u64,
}

/// `bench` on the ranks of a distributed run (every rank calls it; rank 0's report
/// speaks for the run): particle-steps per second of the whole system.
pub fn bench_ranks(rank: &mut Rank, warmup: u64, steps: u64) -> Result<BenchReport, SimError> {
    let (steps, wall) = timed(rank, warmup, steps, Rank::local, Rank::reset_counters, |r| r.step(false))?;
    let (communication, words) = rank.communication();
    let sim = rank.local();
    Ok(BenchReport {
        ranks: Some(RanksReport {
            ranks: rank.comm().size(),
            slabs: rank.slabs(),
            owned: rank.owned_count(),
            local: sim.particles().len(),
            communication,
            ghost_words: rank.words_sent[0],
            migration_words: rank.words_sent[1],
            words,
            rebuilds: rank.rebuilds,
        }),
        ..BenchReport::of(sim, rank.particle_count(), steps, wall)
    })
}

/// Runs `warmup` steps untimed, then `steps` timed steps.
pub fn bench(sim: &mut Simulation, warmup: u64, steps: u64) -> Result<BenchReport, SimError> {
    let (steps, wall) = timed(sim, warmup, steps, |s| s, Simulation::reset_timers, Simulation::step)?;
    Ok(BenchReport::of(sim, sim.particles().len(), steps, wall))
}

/// `warmup` untimed steps of `runner`, its counters reset, then `steps` timed ones:
/// the DEM steps taken (with gas a step is a whole fluid step) and the wall time.
fn timed<R>(
    runner: &mut R,
    warmup: u64,
    steps: u64,
    sim: impl Fn(&R) -> &Simulation,
    reset: impl Fn(&mut R),
    mut step: impl FnMut(&mut R) -> Result<(), SimError>,
) -> Result<(u64, Duration), SimError> {
    for _ in 0..warmup {
        step(runner)?;
    }
    let _awake = riser_kernels::fork_join::Spinners::for_items(sim(runner).particles().len());
    reset(runner);
    let first = sim(runner).clock().step;
    let start = Instant::now();
    for _ in 0..steps {
        step(runner)?;
    }
    Ok((sim(runner).clock().step - first, start.elapsed()))
}

impl BenchReport {
    /// The report of `steps` DEM steps of `particles` in `wall`, with `sim`'s stage
    /// timers and counts.
    fn of(sim: &Simulation, particles: usize, steps: u64, wall: Duration) -> Self {
        Self {
            particles,
            steps,
            threads: rayon::current_num_threads(),
            wall,
            timers: sim.timers(),
            particle_steps_per_second: steps as f64 * particles as f64 / wall.as_secs_f64().max(1e-12),
            candidate_pairs: sim.neighbour_pairs(),
            contacts: sim.history().active_count(),
            heap_bytes: sim.heap_bytes(),
            multirate: sim.multirate_stats(),
            gas: sim.gas().map(|g| (g.timers, g.grid.len())),
            ranks: None,
        }
    }
}

impl std::fmt::Display for BenchReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let total = self.wall.as_secs_f64();
        let share = |d: Duration| 100.0 * d.as_secs_f64() / total;
        let per_step = |d: Duration| 1e6 * d.as_secs_f64() / self.steps as f64;
        writeln!(f, "particles            {}", self.particles)?;
        if let Some(r) = self.ranks {
            let per_step = |w: u64| 8.0 * w as f64 / self.steps.max(1) as f64;
            writeln!(
                f,
                "ranks                {} (slabs {}; rank 0 owns {} and holds {} with its ghosts; its stage \
                 timers below)",
                r.ranks, r.slabs, r.owned, r.local
            )?;
            writeln!(
                f,
                "communication        {:.1}% of the wall time on rank 0 (waits included); it sent {:.0} B/step: \
                 ghosts {:.0}, migrations {:.0} ({} rebuilds)",
                100.0 * r.communication.as_secs_f64() / total,
                per_step(r.words),
                per_step(r.ghost_words),
                per_step(r.migration_words),
                r.rebuilds
            )?;
        }
        writeln!(f, "threads              {}", self.threads)?;
        writeln!(f, "steps                {} in {:.3} s", self.steps, total)?;
        writeln!(f, "particle-steps/s     {:.4e}", self.particle_steps_per_second)?;
        writeln!(f, "ns per particle-step {:.3}", 1e9 * total / (self.steps as f64 * self.particles as f64))?;
        writeln!(f, "stage                 us/step   share")?;
        let dem = self.timers.rebuild
            + self.timers.pair_forces
            + self.timers.history
            + self.timers.integrate
            + self.timers.free_flight;
        let (gas, other) = match self.gas {
            Some((timers, _)) => (timers.total(), self.wall.saturating_sub(dem + timers.total())),
            None => (Duration::ZERO, self.wall.saturating_sub(dem)),
        };
        for (name, d) in [
            ("gas (fluid steps)", gas),
            ("cell rebuild", self.timers.rebuild),
            ("pair forces", self.timers.pair_forces),
            ("contact history", self.timers.history),
            ("integration", self.timers.integrate),
            ("free flight", self.timers.free_flight),
            ("other", other),
        ] {
            writeln!(f, "  {name:<18} {:>8.3} {:>6.1}%", per_step(d), share(d))?;
        }
        if let Some((timers, cells)) = self.gas {
            let steps = timers.fluid_steps.max(1) as f64;
            writeln!(
                f,
                "gas, per fluid step  {} fluid steps on {cells} cells: {:.1} ns per cell, {:.1} pressure iterations",
                timers.fluid_steps,
                1e9 * timers.total().as_secs_f64() / (steps * cells.max(1) as f64),
                timers.iterations_per_step()
            )?;
            writeln!(f, "  stage                 us/step  ns/cell   share")?;
            for (name, d) in timers.stages() {
                let us = 1e6 * d.as_secs_f64() / steps;
                writeln!(f, "  {name:<18} {:>10.1} {:>8.2} {:>6.1}%", us, 1e3 * us / cells.max(1) as f64, share(d))?;
            }
        }
        writeln!(
            f,
            "rebuilds             {} (every {:.0} steps)",
            self.timers.rebuilds,
            self.steps as f64 / self.timers.rebuilds.max(1) as f64
        )?;
        writeln!(
            f,
            "candidate pairs      {} ({:.3} per particle)",
            self.candidate_pairs,
            self.candidate_pairs as f64 / self.particles.max(1) as f64
        )?;
        writeln!(f, "contacts             {}", self.contacts)?;
        match self.multirate {
            Some(m) => writeln!(
                f,
                "multirate            on: {:.2}% of particles sub-stepped per interval ({} intervals, {} woken, {} uncovered)",
                100.0 * m.active_fraction(),
                m.intervals,
                m.woken,
                m.uncovered
            )?,
            None => writeln!(f, "multirate            off")?,
        }
        write!(
            f,
            "memory               {:.1} bytes per particle (state, cell list, pair list, history)",
            self.heap_bytes as f64 / self.particles.max(1) as f64
        )
    }
}

impl BenchReport {
    /// The report as JSON for `riser bench --json`: times in seconds per DEM step (the
    /// gas stages per fluid step), rates in particle-steps per second.
    #[must_use]
    pub fn json(&self) -> serde_json::Value {
        use serde_json::json;
        let per_step = |d: Duration| d.as_secs_f64() / self.steps.max(1) as f64;
        let t = &self.timers;
        let gas = self.gas.map(|(timers, cells)| {
            let steps = timers.fluid_steps.max(1) as f64;
            let stages: serde_json::Map<String, serde_json::Value> = timers
                .stages()
                .into_iter()
                .map(|(name, d)| (name.to_string(), json!(d.as_secs_f64() / steps)))
                .collect();
            json!({
                "cells": cells,
                "fluid_steps": timers.fluid_steps,
                "seconds_per_fluid_step": timers.total().as_secs_f64() / steps,
                "ns_per_cell": 1e9 * timers.total().as_secs_f64() / (steps * cells.max(1) as f64),
                "pressure_iterations_per_step": timers.iterations_per_step(),
                "stages_seconds_per_fluid_step": stages,
            })
        });
        let multirate = self.multirate.map(|m| {
            json!({
                "active_fraction": m.active_fraction(),
                "intervals": m.intervals,
                "woken": m.woken,
                "uncovered": m.uncovered,
            })
        });
        json!({
            "particles": self.particles,
            "threads": self.threads,
            "steps": self.steps,
            "wall_s": self.wall.as_secs_f64(),
            "particle_steps_per_s": self.particle_steps_per_second,
            "stages_seconds_per_step": {
                "cell_rebuild": per_step(t.rebuild),
                "pair_forces": per_step(t.pair_forces),
                "contact_history": per_step(t.history),
                "integration": per_step(t.integrate),
                "free_flight": per_step(t.free_flight),
            },
            "rebuilds": t.rebuilds,
            "candidate_pairs": self.candidate_pairs,
            "contacts": self.contacts,
            "heap_bytes_per_particle": self.heap_bytes as f64 / self.particles.max(1) as f64,
            "multirate": multirate,
            "gas": gas,
            "ranks": self.ranks.map(|r| json!({
                "ranks": r.ranks,
                "owned_on_rank_0": r.owned,
                "local_on_rank_0": r.local,
                "communication_s": r.communication.as_secs_f64(),
                "bytes_sent_per_step": 8.0 * r.words as f64 / self.steps.max(1) as f64,
                "ghost_bytes_per_step": 8.0 * r.ghost_words as f64 / self.steps.max(1) as f64,
                "migration_bytes_per_step": 8.0 * r.migration_words as f64 / self.steps.max(1) as f64,
                "rebuilds": r.rebuilds,
            })),
        })
    }
}
