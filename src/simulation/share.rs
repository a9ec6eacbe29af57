//! The part of the fluid this process advances: all of it ([`Share::Whole`], one process), or
//! one rank's slab of a distributed run ([`Share::Part`], `crate::distributed`). The run's
//! loop is the same for both; this is where they differ.

use super::SimulationError;
use crate::collision::Collider;
use crate::distributed::by_id::IdRange;
use crate::distributed::{Communicator, Domain, ExchangeTotals};
use crate::gauges::GaugeRecorder;
use crate::geometry::Vec3;
use crate::neighbours::NeighbourSearch;
use crate::particles::Particles;
use crate::scene::Scene;
use crate::solver::{Solver, SolverError, StepStats};
use crate::walls::WallModel;
use std::borrow::Cow;

/// What a process writes of a frame.
pub(super) enum Frame<'a> {
    /// One process: all of it.
    Whole {
        particles: &'a Particles,
        accelerations: &'a [Vec3],
        loads: &'a [Vec3],
    },
    /// A rank of several: its range of ids, written with the others; the loads on rank 0.
    Range {
        range: IdRange,
        loads: Option<Vec<Vec3>>,
        comm: &'a dyn Communicator,
    },
}

impl Frame<'_> {
    /// The loads on the model's objects, on the process that records them.
    pub fn loads(&self) -> Option<&[Vec3]> {
        match self {
            Frame::Whole { loads, .. } => Some(loads),
            Frame::Range { loads, .. } => loads.as_deref(),
        }
    }
}

pub(super) enum Share<'c> {
    Whole,
    Part {
        domain: Box<Domain<'c>>,
        /// Puts what rank 0 gathers (the wall samples for the loads, a gauge sample) in one
        /// process's order.
        search: Box<NeighbourSearch>,
    },
}

impl<'c> Share<'c> {
    /// All of the fluid for one process; a slab of it, balanced on `positions` (all of the
    /// fluid), for a rank of several (what a rank cannot run, the solver refuses:
    /// `Solver::initialise_with_halo`).
    pub fn new(
        comm: &'c dyn Communicator,
        scene: &Scene,
        positions: &[Vec3],
    ) -> Result<Self, SimulationError> {
        if comm.size() == 1 {
            return Ok(Share::Whole);
        }
        let (min, max) = (scene.domain.min(), scene.domain.max());
        let h = scene.physics.support_radius;
        let search = NeighbourSearch::new(scene.neighbour_search, h, min, max)
            .map_err(|e| SimulationError::Solver(e.into()))?;
        Ok(Share::Part {
            domain: Box::new(Domain::new(comm, (min, max), h, positions)),
            search: Box::new(search),
        })
    }

    /// The positions of `positions` this process owns.
    pub fn own<'a>(&self, positions: &'a [Vec3]) -> Cow<'a, [Vec3]> {
        match self {
            Share::Whole => Cow::Borrowed(positions),
            Share::Part { domain, .. } => {
                let slab = crate::distributed::Halo::slab(domain.as_ref());
                Cow::Owned(positions.iter().filter(|x| slab.owns(x)).copied().collect())
            }
        }
    }

    /// `count` summed over the processes.
    pub fn sum(&self, count: usize) -> usize {
        match self {
            Share::Whole => count,
            Share::Part { domain, .. } => domain.sum_count(count),
        }
    }

    pub fn is_root(&self) -> bool {
        match self {
            Share::Whole => true,
            Share::Part { domain, .. } => domain.is_root(),
        }
    }

    /// The solver's state from `particles` (all of the fluid), keeping this process's part
    /// of them, and `restored` accelerations (a resumed run's, in the particles' order) put
    /// in the order of the particles this process then holds, ghosts included.
    pub fn initialise(
        &mut self,
        solver: &mut Solver,
        particles: &mut Particles,
        restored: Option<&mut Vec<Vec3>>,
        walls: Option<&dyn WallModel>,
    ) -> Result<StepStats, SolverError> {
        match self {
            Share::Whole => solver.initialise_with(particles, walls),
            Share::Part { domain, .. } => {
                // By id: every rank read the whole checkpoint. A restored acceleration that
                // does not fit its particles is left for the caller's check to refuse.
                let by_id = restored
                    .as_ref()
                    .filter(|a| a.len() == particles.len())
                    .map(|accelerations| {
                        let size = particles.id.iter().map(|id| id.0 as usize + 1).max();
                        let mut by_id = vec![Vec3::zeros(); size.unwrap_or(0)];
                        for (id, a) in particles.id.iter().zip(accelerations.iter()) {
                            by_id[id.0 as usize] = *a;
                        }
                        by_id
                    });
                domain.restrict(particles);
                let stats = solver.initialise_with_halo(particles, walls, domain.as_mut())?;
                if let (Some(restored), Some(by_id)) = (restored, by_id) {
                    restored.clear();
                    restored.extend(particles.id.iter().map(|id| by_id[id.0 as usize]));
                }
                Ok(combine(domain, stats))
            }
        }
    }

    /// The step everywhere: the smallest of the processes'.
    pub fn time_step(&mut self, dt: f64) -> f64 {
        match self {
            Share::Whole => dt,
            Share::Part { domain, .. } => domain.time_step(dt),
        }
    }

    /// One step; the statistics of all processes.
    pub fn step(
        &mut self,
        solver: &mut Solver,
        particles: &mut Particles,
        dt: f64,
        collider: &dyn Collider,
    ) -> StepStats {
        match self {
            Share::Whole => solver.step(particles, dt, collider),
            Share::Part { domain, .. } => {
                let stats = solver.step_with_halo(particles, dt, collider, domain.as_mut());
                combine(domain, stats)
            }
        }
    }

    /// What this process writes of a frame: all of it for one process; for a rank, its
    /// range of ids (`distributed::by_id`), and the loads on the model's `objects` (empty
    /// without walls in the sums) on rank 0. Then, for a rank, new slabs for the next steps.
    pub fn frame<'a>(
        &'a mut self,
        particles: &'a Particles,
        solver: &'a Solver,
        objects: usize,
    ) -> Result<Frame<'a>, SimulationError> {
        match self {
            Share::Whole => Ok(Frame::Whole {
                particles,
                accelerations: solver.accelerations(),
                loads: solver.wall_loads(),
            }),
            Share::Part { domain, search } => {
                let terms = (
                    solver.wall_terms(),
                    solver.parameters().particle_mass,
                    objects,
                );
                let loads = domain
                    .gather_loads(particles, terms, search)
                    .map_err(|e| SimulationError::Solver(e.into()))?;
                let range = domain.share_by_id(
                    particles,
                    solver.accelerations(),
                    crate::frames::ROW_GROUP_ROWS,
                );
                domain.rebalance(particles);
                Ok(Frame::Range {
                    range,
                    loads,
                    comm: domain.comm(),
                })
            }
        }
    }

    /// Samples the gauges if a sample is due at `time`: from this process's particles, or,
    /// for a distributed run, from the particles near the gauges gathered on rank 0 (the
    /// others record a dry sample, which they never write, to keep their clocks in step).
    pub fn record_gauges(
        &mut self,
        gauges: &mut GaugeRecorder,
        time: f64,
        particles: &Particles,
    ) -> Result<(), SimulationError> {
        match self {
            Share::Whole => gauges.record(time, particles),
            Share::Part { domain, search } => {
                if !gauges.due(time) {
                    return Ok(());
                }
                let near = domain
                    .gather_near(particles, |x| gauges.near(x), search)
                    .map_err(|e| SimulationError::Solver(e.into()))?;
                gauges.record(time, &near.unwrap_or_default());
            }
        }
        Ok(())
    }

    /// What the ranks exchanged (`None` for one process). A collective.
    pub fn exchange_totals(&self) -> Option<ExchangeTotals> {
        match self {
            Share::Whole => None,
            Share::Part { domain, .. } => Some(domain.totals()),
        }
    }

    /// Whether every process is `ok` (so that all stop together when one cannot go on), at
    /// the end of a frame.
    pub fn all_ok(&self, ok: bool) -> bool {
        match self {
            Share::Whole => ok,
            Share::Part { domain, .. } => domain.all_ok(ok),
        }
    }
}

/// The step's statistics over all ranks: counts and the kinetic energy summed, the largest
/// speed, acceleration and compression taken.
fn combine(domain: &mut Domain, stats: StepStats) -> StepStats {
    let mut sums = [
        stats.removed as f64,
        stats.non_finite as f64,
        stats.particles as f64,
        stats.neighbour_pairs as f64,
        stats.collisions as f64,
        stats.kinetic_energy,
    ];
    let mut maxima = [
        stats.max_speed,
        stats.max_acceleration,
        stats.max_compression,
    ];
    domain.reduce(&mut sums, &mut maxima);
    StepStats {
        removed: sums[0] as usize,
        non_finite: sums[1] as usize,
        particles: sums[2] as usize,
        neighbour_pairs: sums[3] as usize,
        collisions: sums[4] as usize,
        kinetic_energy: sums[5],
        max_speed: maxima[0],
        max_acceleration: maxima[1],
        max_compression: maxima[2],
        solve: None,
    }
}
