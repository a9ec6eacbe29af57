//! One scene on several processes (MPI ranks): the fluid cut into slabs, one per rank
//! (`slabs.rs`), each rank advancing the particles it owns with copies of its neighbours'
//! particles within reach (the halo), the ranks agreeing on one time step and combining their
//! statistics, and every rank writing its range of ids of each frame and checkpoint
//! ([`by_id`], `crate::frames::shared`).
//!
//! Same bits as one process: the solver orders each cell's particles by id
//! (`neighbours::cell_index`), so a particle's neighbours, and every sum over them, come in
//! the same order whichever particles beside them a rank holds; a halo of two support radii
//! gives every neighbour of an owned particle its exact density (its own neighbours are all
//! there); the time step is the minimum of the ranks' steps, each a non-increasing function of
//! the rank's largest speed and acceleration, so it is the step of the largest over all; the
//! ranks write a frame's row groups by id ranges that start on row-group boundaries, so the
//! file is one process's; rank 0 sums the loads on the model over the particles with a wall
//! sample in one process's memory order ([`Domain::gather_loads`]). The frames and loads are
//! then byte-identical to a single process's, whatever the rank count, and the checkpoint
//! holds the same state (tests/distributed.rs).
//!
//! The continuity density drifts with the neighbours' mid-step velocities before the drift:
//! the solver keeps the ghosts of a force pass until then ([`Halo`]), their last kick
//! exact within one support radius of the rank's particles (their own neighbours are in the
//! halo, and their densities are state, sent with them).
//!
//! The messages of a step: one all-to-all of the particles that change owner and the halo
//! copies ([`RECORD`] f64 a particle), and one reduction of the step's statistics; at a
//! frame, the id histograms and one all-to-all to the writers ([`Domain::share_by_id`]), the
//! gather of the wall samples for the loads, the shared writes' reductions, and the
//! rebalancing histogram; at a gauge sample, a gather of the particles near the gauges
//! ([`Domain::gather_near`]).
//!
//! What it does not do (yet): DFSPH (its solves need exchanges within the step),
//! decompositions other than slabs; every rank loads the whole grid and, at the start, makes
//! (or reads from the checkpoint) the whole fluid before keeping its slab. The communication itself is behind
//! [`Communicator`]: `mpi.rs` (the `mpi` cargo feature) over MPI, [`Single`] for one process.

pub mod by_id;
pub mod slabs;

#[cfg(feature = "mpi")]
pub mod mpi;

pub use slabs::{Slab, Slabs};

use crate::geometry::Vec3;
use crate::neighbours::{NeighbourError, NeighbourSearch};
use crate::particles::{ParticleId, Particles};

/// What a process that holds part of the fluid does within a step (a rank of a distributed
/// run): the solver calls it between the drift and the neighbour search, and keeps only the
/// particles it owns afterwards.
pub trait Halo {
    /// After the drift: hands over the particles this process no longer owns, and appends
    /// those it now owns and copies of the other processes' particles within two support
    /// radii of its own ("ghosts": their densities, summed here, are then exact within one).
    fn exchange(&mut self, particles: &mut Particles);
    /// The positions this process owns.
    fn slab(&self) -> Slab;
}

/// f64 values a particle travels as between ranks: id, position, velocity, density, pressure.
pub const RECORD: usize = 9;

/// The collective operations a distributed run uses, on every rank at once.
pub trait Communicator {
    fn rank(&self) -> usize;
    fn size(&self) -> usize;
    /// `send[r]` goes to rank `r`; `received` is replaced by what every rank sent here, in
    /// rank order.
    fn all_to_all(&self, send: &[Vec<f64>], received: &mut Vec<f64>);
    /// Element-wise sums over the ranks, into `values` on every rank.
    fn sum(&self, values: &mut [f64]);
    /// Element-wise maxima over the ranks, into `values` on every rank.
    fn max(&self, values: &mut [f64]);
    /// Rank 0 gets every rank's `data`, concatenated in rank order; the others `None`.
    fn gather(&self, data: &[f64]) -> Option<Vec<f64>>;
    /// Rank 0 gets every rank's `bytes`, one entry a rank; the others `None`.
    fn gather_bytes(&self, bytes: &[u8]) -> Option<Vec<Vec<u8>>>;
}

/// One process: every collective is the identity.
#[derive(Copy, Clone, Debug, Default)]
pub struct Single;

impl Communicator for Single {
    fn rank(&self) -> usize {
        0
    }
    fn size(&self) -> usize {
        1
    }
    fn all_to_all(&self, send: &[Vec<f64>], received: &mut Vec<f64>) {
        received.clear();
        received.extend_from_slice(&send[0]);
    }
    fn sum(&self, _: &mut [f64]) {}
    fn max(&self, _: &mut [f64]) {}
    fn gather(&self, data: &[f64]) -> Option<Vec<f64>> {
        Some(data.to_vec())
    }
    fn gather_bytes(&self, bytes: &[u8]) -> Option<Vec<Vec<u8>>> {
        Some(vec![bytes.to_vec()])
    }
}

/// What a distributed run's ranks exchanged, summed over the ranks (the times: the largest
/// rank's), for the summary line and the cost model (docs/scaling.md).
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct ExchangeTotals {
    pub ranks: usize,
    /// The slabs' axis (0 x, 1 y, 2 z).
    pub axis: usize,
    /// Exchanges (one a step, and one at the start).
    pub exchanges: u64,
    /// Halo copies received, summed over exchanges and ranks.
    pub ghosts: u64,
    /// Particles handed to another rank, summed likewise.
    pub migrated: u64,
    /// Particles owned, summed over exchanges and ranks (the ghosts' denominator).
    pub owned: u64,
    /// Bytes sent between ranks in the exchanges.
    pub bytes: u64,
    /// Seconds in the communicator's calls of the steps (transfer and waiting for the other
    /// ranks), the largest rank's.
    pub communication_seconds: f64,
}

impl ExchangeTotals {
    /// The summary line's clause.
    pub fn clause(&self, wall_seconds: f64) -> String {
        let per = |v: u64| v as f64 / self.exchanges.max(1) as f64;
        format!(
            ", {} ranks (slabs along {}): halo {:.1} % of the particles, {:.2} MB and {:.0} \
             particles changing rank a step, {:.1} % of the wall in MPI calls",
            self.ranks,
            ["x", "y", "z"][self.axis],
            100.0 * self.ghosts as f64 / self.owned.max(1) as f64,
            per(self.bytes) / 1e6,
            per(self.migrated),
            100.0 * self.communication_seconds / wall_seconds.max(1e-9)
        )
    }
}

/// This rank's share of a distributed run: its slab, the halo's width, the buffers of the
/// exchange (reused across steps).
pub struct Domain<'c> {
    comm: &'c dyn Communicator,
    slabs: Slabs,
    /// The domain's extent along the slabs' axis, m (the histogram's range).
    extent: (f64, f64),
    /// The halo's width, m: two support radii.
    width: f64,
    send: Vec<Vec<f64>>,
    received: Vec<f64>,
    keep: Vec<bool>,
    histogram: Vec<f64>,
    /// This rank's share of [`ExchangeTotals`] (counts) and its time in the communicator.
    totals: ExchangeTotals,
}

impl<'c> Domain<'c> {
    /// Slabs along the longest axis of the domain box `[min, max]` balanced on `positions`
    /// (the whole fluid, which every rank holds at the start), with a halo of two
    /// `support_radius`.
    pub fn new(
        comm: &'c dyn Communicator,
        (min, max): (Vec3, Vec3),
        support_radius: f64,
        positions: &[Vec3],
    ) -> Self {
        let size = max - min;
        let axis = (0..3).fold(0, |a, b| if size[b] > size[a] { b } else { a });
        let extent = (min[axis], max[axis]);
        let mut histogram = vec![0.0; slabs::BINS];
        Slabs::histogram(positions, (axis, extent.0, extent.1), 1.0, &mut histogram);
        // A margin of a millionth: a neighbour at exactly two radii (in rounding) is in.
        let width = 2.0 * support_radius * (1.0 + 1e-6);
        Domain {
            comm,
            slabs: Slabs::balanced(comm.size(), axis, extent.0, extent.1, &histogram),
            extent,
            width,
            send: vec![Vec::new(); comm.size()],
            received: Vec::new(),
            keep: Vec::new(),
            histogram,
            totals: ExchangeTotals {
                ranks: comm.size(),
                axis,
                ..ExchangeTotals::default()
            },
        }
    }

    /// The exchanges so far, over all ranks (a collective: every rank calls it).
    pub fn totals(&self) -> ExchangeTotals {
        let t = self.totals;
        let mut sums = [
            t.ghosts as f64,
            t.migrated as f64,
            t.owned as f64,
            t.bytes as f64,
        ];
        self.comm.sum(&mut sums);
        let mut seconds = [t.communication_seconds];
        self.comm.max(&mut seconds);
        ExchangeTotals {
            ghosts: sums[0] as u64,
            migrated: sums[1] as u64,
            owned: sums[2] as u64,
            bytes: sums[3] as u64,
            communication_seconds: seconds[0],
            ..t
        }
    }

    /// Runs a communicator call, its time counted.
    fn timed<T>(&mut self, call: impl FnOnce(&dyn Communicator) -> T) -> T {
        let start = std::time::Instant::now();
        let result = call(self.comm);
        self.totals.communication_seconds += start.elapsed().as_secs_f64();
        result
    }

    pub fn is_root(&self) -> bool {
        self.comm.rank() == 0
    }

    /// The ranks' communicator.
    pub fn comm(&self) -> &'c dyn Communicator {
        self.comm
    }

    pub fn slabs(&self) -> &Slabs {
        &self.slabs
    }

    /// Keeps the particles this rank owns.
    pub fn restrict(&mut self, particles: &mut Particles) {
        let slab = self.slab();
        self.keep.clear();
        self.keep
            .extend(particles.position.iter().map(|x| slab.owns(x)));
        particles.retain(&self.keep);
    }

    /// New cuts from the ranks' summed histogram of the particles they own (a rank may hold
    /// ghosts too): the next exchange hands each particle to its new owner. The cuts change
    /// who computes a particle, never its bits. Measured, cutting by each rank's measured
    /// computing time per particle instead (every 8 steps) did not beat cutting by count on
    /// the 1 M-particle dam break at 2 ranks (whole process 1.53× against 1.50×, 4 and 3
    /// paired runs whose spread is ±0.15×), so the cuts stay by count.
    pub fn rebalance(&mut self, particles: &Particles) {
        let (min, max) = self.extent;
        let axis = self.slabs.axis;
        let slab = self.slab();
        let owned = particles.position.iter().filter(|x| slab.owns(x));
        self.histogram.fill(0.0);
        Slabs::histogram(owned, (axis, min, max), 1.0, &mut self.histogram);
        self.comm.sum(&mut self.histogram);
        self.slabs = Slabs::balanced(self.comm.size(), axis, min, max, &self.histogram);
    }

    /// The smallest of the ranks' time steps.
    pub fn time_step(&mut self, dt: f64) -> f64 {
        let mut value = [-dt];
        self.timed(|comm| comm.max(&mut value));
        -value[0]
    }

    /// Element-wise sums of `sums` and maxima of `maxima` over the ranks, in place (a
    /// step's statistics), the time counted.
    pub fn reduce(&mut self, sums: &mut [f64], maxima: &mut [f64]) {
        self.timed(|comm| {
            comm.sum(sums);
            comm.max(maxima);
        });
    }

    /// `count` summed over the ranks.
    pub fn sum_count(&self, count: usize) -> usize {
        let mut value = [count as f64];
        self.comm.sum(&mut value);
        value[0] as usize
    }

    /// Whether every rank is `ok` (a rank that failed to write makes all stop together).
    pub fn all_ok(&self, ok: bool) -> bool {
        let mut failed = [f64::from(u8::from(!ok))];
        self.comm.max(&mut failed);
        failed[0] == 0.0
    }
}

impl Domain<'_> {
    /// Rank 0 gets the particles `near` accepts, of all ranks, in one process's relative
    /// order (by cell, then id); the others `None`. What a gauge sample reads.
    pub fn gather_near(
        &self,
        particles: &Particles,
        near: impl Fn(&Vec3) -> bool,
        search: &mut NeighbourSearch,
    ) -> Result<Option<Particles>, NeighbourError> {
        let slab = self.slab();
        let mut data = Vec::new();
        for (i, x) in particles.position.iter().enumerate() {
            if slab.owns(x) && near(x) {
                push_record(&mut data, particles, i);
            }
        }
        let Some(all) = self.comm.gather(&data) else {
            return Ok(None);
        };
        let mut near = Particles::default();
        for record in all.chunks_exact(RECORD) {
            pull_record(&mut near, record);
        }
        if let Some(order) = search.cell_order(&near.position, &near.id)? {
            let order = order.to_vec();
            near.permute(&order, &mut crate::particles::PermuteScratch::default());
        }
        Ok(Some(near))
    }
}

impl Halo for Domain<'_> {
    fn exchange(&mut self, particles: &mut Particles) {
        let me = self.comm.rank();
        for buffer in &mut self.send {
            buffer.clear();
        }
        self.keep.clear();
        for i in 0..particles.len() {
            let x = &particles.position[i];
            // The owner is in the range (as the receiver of a particle that changed
            // owner); a particle leaving this rank stays here as a ghost if within reach.
            let ranks = self.slabs.halo_ranks(x, self.width);
            self.keep.push(ranks.contains(&me));
            for rank in ranks {
                if rank != me {
                    push_record(&mut self.send[rank], particles, i);
                }
            }
        }
        particles.retain(&self.keep);
        let sent: usize = self.send.iter().map(Vec::len).sum();
        let (send, mut received) = (
            std::mem::take(&mut self.send),
            std::mem::take(&mut self.received),
        );
        self.timed(|comm| comm.all_to_all(&send, &mut received));
        (self.send, self.received) = (send, received);
        let slab = self.slab();
        let owned = particles.len();
        for record in self.received.chunks_exact(RECORD) {
            pull_record(particles, record);
        }
        let arrived = &particles.position[owned..];
        let migrated = arrived.iter().filter(|x| slab.owns(x)).count();
        let t = &mut self.totals;
        t.exchanges += 1;
        t.bytes += 8 * sent as u64;
        t.migrated += migrated as u64;
        t.ghosts += (arrived.len() - migrated) as u64;
        t.owned += (owned + migrated) as u64;
    }

    fn slab(&self) -> Slab {
        self.slabs.slab(self.comm.rank())
    }
}

fn push_record(data: &mut Vec<f64>, particles: &Particles, i: usize) {
    data.push(f64::from(particles.id[i].0));
    data.extend_from_slice(particles.position[i].as_slice());
    data.extend_from_slice(particles.velocity[i].as_slice());
    data.push(particles.density[i]);
    data.push(particles.pressure[i]);
}

fn pull_record(particles: &mut Particles, record: &[f64]) {
    particles.id.push(ParticleId(record[0] as u32));
    particles
        .position
        .push(Vec3::new(record[1], record[2], record[3]));
    particles
        .velocity
        .push(Vec3::new(record[4], record[5], record[6]));
    particles.density.push(record[7]);
    particles.pressure.push(record[8]);
}
