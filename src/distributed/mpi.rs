//! [`Communicator`] over MPI (rsmpi, the `mpi` cargo feature): what `simulate` uses when
//! built with the feature, under `mpirun -np N` or `srun` (one rank without either).
//!
//! Every operation is one MPI collective on the world communicator (an all-to-all with
//! variable counts and its counts before it, `MPI_Allreduce`, `MPI_Gatherv`); MPI's default
//! error handler aborts the job on a failed call, so a rank that dies stops every rank
//! (`mpirun` reports which).
//!
//! What it does not do: overlap the exchange with computation, or count beyond `i32::MAX`
//! values in one message (MPI's `int` counts: a frame gathered to rank 0 is refused beyond
//! 178 M particles).

use super::Communicator;
use mpi::collective::SystemOperation;
use mpi::datatype::{Equivalence, Partition, PartitionMut};
use mpi::traits::{Communicator as _, CommunicatorCollectives as _, Root as _};
use mpi::Count;

/// The MPI world, initialised for the process's lifetime (finalised on drop).
pub struct Mpi {
    _universe: mpi::environment::Universe,
    world: mpi::topology::SimpleCommunicator,
}

impl Mpi {
    /// Initialises MPI; `None` if it was already initialised.
    pub fn initialize() -> Option<Self> {
        let universe = mpi::initialize()?;
        let world = universe.world();
        Some(Mpi {
            _universe: universe,
            world,
        })
    }
}

fn count(n: usize) -> Count {
    Count::try_from(n).unwrap_or_else(|_| {
        panic!("an MPI message of {n} values: beyond MPI's int counts (fewer ranks' particles per message needed)")
    })
}

fn displacements(counts: &[Count]) -> Vec<Count> {
    counts
        .iter()
        .scan(0, |at, &c| {
            let start = *at;
            *at += c;
            Some(start)
        })
        .collect()
}

impl Communicator for Mpi {
    fn rank(&self) -> usize {
        self.world.rank() as usize
    }

    fn size(&self) -> usize {
        self.world.size() as usize
    }

    fn all_to_all(&self, send: &[Vec<f64>], received: &mut Vec<f64>) {
        let send_counts: Vec<Count> = send.iter().map(|s| count(s.len())).collect();
        let mut receive_counts = vec![0 as Count; send.len()];
        self.world
            .all_to_all_into(&send_counts[..], &mut receive_counts[..]);
        let flat = send.concat();
        let send_displs = displacements(&send_counts);
        let receive_displs = displacements(&receive_counts);
        let total: Count = receive_counts.iter().sum();
        received.clear();
        received.resize(total as usize, 0.0);
        let outgoing = Partition::new(&flat[..], &send_counts[..], &send_displs[..]);
        let mut incoming =
            PartitionMut::new(&mut received[..], &receive_counts[..], &receive_displs[..]);
        self.world
            .all_to_all_varcount_into(&outgoing, &mut incoming);
    }

    fn sum(&self, values: &mut [f64]) {
        let local = values.to_vec();
        self.world
            .all_reduce_into(&local[..], values, SystemOperation::sum());
    }

    fn max(&self, values: &mut [f64]) {
        let local = values.to_vec();
        self.world
            .all_reduce_into(&local[..], values, SystemOperation::max());
    }

    fn gather(&self, data: &[f64]) -> Option<Vec<f64>> {
        self.gather_varcount(data).map(|(all, _)| all)
    }

    fn gather_bytes(&self, bytes: &[u8]) -> Option<Vec<Vec<u8>>> {
        let (all, counts) = self.gather_varcount(bytes)?;
        let displs = displacements(&counts);
        Some(
            counts
                .iter()
                .zip(&displs)
                .map(|(&c, &d)| all[d as usize..][..c as usize].to_vec())
                .collect(),
        )
    }
}

impl Mpi {
    /// Rank 0 gets every rank's `data`, concatenated in rank order, and each rank's count;
    /// the others `None`.
    fn gather_varcount<T: Equivalence + Copy + Default>(
        &self,
        data: &[T],
    ) -> Option<(Vec<T>, Vec<Count>)> {
        let root = self.world.process_at_rank(0);
        let n = count(data.len());
        if self.world.rank() != 0 {
            root.gather_into(&n);
            root.gather_varcount_into(data);
            return None;
        }
        let mut counts = vec![0 as Count; self.size()];
        root.gather_into_root(&n, &mut counts[..]);
        let displs = displacements(&counts);
        let total = counts.iter().map(|&c| c as usize).sum();
        let mut all = vec![T::default(); total];
        let mut incoming = PartitionMut::new(&mut all[..], &counts[..], &displs[..]);
        root.gather_varcount_into_root(data, &mut incoming);
        Some((all, counts))
    }
}
