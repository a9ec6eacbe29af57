//! The solver on one rank of a distributed run (`crate::distributed`): its set-up and step
//! with a [`Halo`], which particles of a force pass it owns, and when the other ranks'
//! copies (ghosts) go.
//!
//! The step is the solver's own (`mod.rs`); the halo's exchange runs after the drift, and the
//! ghosts are dropped after the force pass (summation density: the pass then computes no
//! acceleration for them, which took 2-3 % of a rank's time at 2 ranks) or after the next
//! step's density drift (continuity), which needs their mid-step velocities. What it does not do:
//! DFSPH (its solves would need exchanges within the step) or any search other than the cell
//! index (only it orders a cell's particles by id, which makes a rank's sums one process's).

use super::{NeighbourMethod, Solver, SolverError, StepStats};
use crate::collision::Collider;
use crate::distributed::{Halo, Slab};
use crate::geometry::Vec3;
use crate::particles::{retain_marked, Particles};
use crate::walls::WallModel;
use rayon::prelude::*;

impl Solver {
    /// [`initialise_with`](Self::initialise_with) on the part of the fluid `halo` gives this
    /// process (`particles` is all of it or any part: the exchange sorts it out). WCSPH with
    /// the cell-index search only: DFSPH's solves need exchanges within the step, which
    /// [`Halo`] does not make, and only the cell index orders a cell's particles by id.
    pub fn initialise_with_halo(
        &mut self,
        particles: &mut Particles,
        walls: Option<&dyn WallModel>,
        halo: &mut dyn Halo,
    ) -> Result<StepStats, SolverError> {
        self.check_halo()?;
        let (removed, non_finite) = self.remove_outside(particles);
        halo.exchange(particles);
        self.search.reserve(particles.len())?;
        let slab = halo.slab();
        self.update_forces(particles, walls, Some(slab))?;
        self.measure(particles);
        self.last.removed = removed;
        self.last.non_finite = non_finite;
        Ok(self.last)
    }

    /// Refuses what [`Halo`] cannot distribute.
    fn check_halo(&self) -> Result<(), SolverError> {
        let refuse = |field: &str, expected: &str| {
            Err(SolverError::Parameter {
                field: field.into(),
                expected: expected.into(),
            })
        };
        if self.dfsph.is_some() {
            return refuse(
                "solver.kind",
                "\"wcsph\" in a distributed run (DFSPH is not distributed yet)",
            );
        }
        if self.search.method() != NeighbourMethod::CellIndex {
            return refuse(
                "neighbour_search.method",
                "\"cell-index\" in a distributed run (its order is what makes the ranks' sums \
                 those of one process)",
            );
        }
        Ok(())
    }

    /// [`step`](Self::step) on this process's part of the fluid, after
    /// [`initialise_with_halo`](Self::initialise_with_halo): the statistics are of the
    /// particles it owns (the caller combines the processes').
    pub fn step_with_halo(
        &mut self,
        particles: &mut Particles,
        dt: f64,
        collider: &dyn Collider,
        halo: &mut dyn Halo,
    ) -> StepStats {
        self.step_in(particles, dt, collider, Some(halo))
    }

    /// Which particles of the force pass this process owns, into `owned`.
    pub(super) fn mark_owned(&mut self, particles: &Particles, slab: Slab) {
        particles
            .position
            .par_iter()
            .map(|x| slab.owns(x))
            .collect_into_vec(&mut self.owned);
    }

    /// After a force pass with a [`Halo`]: the neighbour pairs counted are the owned
    /// particles', the wall terms are kept per particle (this process's loads count its
    /// ghosts: rank 0 sums the terms instead), and the ghosts go now with the summation
    /// density, which needs nothing of them until the next exchange. The continuity density
    /// drifts with the velocities of those within reach, which their last kick here gives
    /// exactly (their own neighbours, within two support radii of this process's particles,
    /// are all here): they stay until then.
    pub(super) fn finish_halo_pass(&mut self, particles: &mut Particles, walls: bool) {
        if walls {
            crate::walls::terms_per_particle(&self.walls, particles.len(), &mut self.wall_terms);
        }
        let lists = self.search.lists();
        self.last.neighbour_pairs = self
            .owned
            .par_iter()
            .enumerate()
            .filter(|(_, &owned)| owned)
            .map(|(i, _)| lists.neighbours(i).len())
            .sum();
        self.ghosts = true;
        if self.params.density_model != super::DensityModel::Continuity {
            self.drop_ghosts(particles);
        }
    }

    /// Drops the ghosts of the last force pass with a [`Halo`]: the owned particles keep
    /// their order and accelerations. The wall samples and lists index the dropped order from
    /// here on, so nothing reads them before the next force pass rebuilds them.
    pub(super) fn drop_ghosts(&mut self, particles: &mut Particles) {
        particles.retain(&self.owned);
        retain_marked(&mut self.acceleration, &self.owned);
        if !self.wall_terms.is_empty() {
            retain_marked(&mut self.wall_terms, &self.owned);
        }
        self.ghosts = false;
    }

    /// With a [`Halo`] and walls in the sums: per particle (in the particles' order), the
    /// model object of its wall sample at the last force pass and the sample's acceleration,
    /// m/s² (`u32::MAX` and zero without one): what [`wall_loads`](Self::wall_loads) sums,
    /// for summing the processes' particles in one process's order. Empty otherwise.
    pub fn wall_terms(&self) -> &[(u32, Vec3)] {
        &self.wall_terms
    }
}
