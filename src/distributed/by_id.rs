//! A frame's particles handed to the ranks that write them: rank `r` gets a contiguous range
//! of ids, cut so that its rows of the id-sorted frame start on a row-group boundary, and then
//! writes that range's row groups and checkpoint part itself (`crate::frames::shared`).
//!
//! Why by id and on row-group boundaries: a Parquet row group's bytes depend only on its rows,
//! so rank `r`'s row groups are those one process writes for the same rows, and the frame file
//! the ranks write together is byte for byte a single process's. Slabs would make every rank
//! write a file that is only sorted within its slab.
//!
//! How the cuts are found without gathering the ids: a histogram of the ids in buckets of `w`
//! ids (at most [`BUCKETS`] buckets), summed over the ranks, gives the bucket of each cut's row;
//! a second sum of the presence of each id in those few buckets gives the cut's id exactly.
//! Then one all-to-all moves every particle to its writer (all of them move but a rank's
//! share: the volume of the gather it replaces, spread over the ranks).
//!
//! Also here: the loads on the model, summed on rank 0 over the particles with a wall sample
//! in one process's order ([`Domain::gather_loads`]); only those particles are sent.

use super::{pull_record, push_record, Communicator, Domain, Halo, RECORD};
use crate::geometry::Vec3;
use crate::neighbours::{NeighbourError, NeighbourSearch};
use crate::particles::Particles;

/// Buckets of the id histogram, at most.
pub const BUCKETS: usize = 1 << 16;

/// f64 values a particle travels as to its writer: [`RECORD`] and its acceleration.
const WRITER_RECORD: usize = RECORD + 3;

/// f64 values of a particle with a wall sample sent for the loads: id, position, the sample's
/// object and acceleration.
const LOAD_RECORD: usize = 8;

/// The particles a rank writes of a frame.
pub struct IdRange {
    /// Sorted by id.
    pub particles: Particles,
    /// The particles' accelerations, in the same order.
    pub accelerations: Vec<Vec3>,
    /// The first particle's row in the whole frame (sorted by id).
    pub first_row: usize,
    /// Rows of the whole frame.
    pub rows: usize,
}

/// The first row each rank writes (and the frame's rows last): whole row groups of
/// `group_rows`, as evenly as the groups allow.
pub fn writer_rows(rows: usize, group_rows: usize, ranks: usize) -> Vec<usize> {
    let groups = rows.div_ceil(group_rows.max(1)).max(1);
    (0..=ranks)
        .map(|r| (r * groups / ranks * group_rows).min(rows))
        .collect()
}

impl Domain<'_> {
    /// Hands every owned particle of `particles` (and its acceleration) to the rank that
    /// writes its rows (row groups of `group_rows`), which gets them sorted by id.
    pub fn share_by_id(
        &mut self,
        particles: &Particles,
        accelerations: &[Vec3],
        group_rows: usize,
    ) -> IdRange {
        let comm = self.comm;
        let slab = self.slab();
        let owned: Vec<usize> = (0..particles.len())
            .filter(|&i| slab.owns(&particles.position[i]))
            .collect();
        let ids: Vec<u32> = owned.iter().map(|&i| particles.id[i].0).collect();
        let cuts = id_cuts(comm, &ids, group_rows);
        let rows = *cuts.rows.last().unwrap_or(&0);
        // The writer of each: the last rank whose first id is at most its id.
        let writers: Vec<usize> = ids
            .iter()
            .map(|&id| {
                cuts.first_ids
                    .partition_point(|&first| first <= u64::from(id))
                    - 1
            })
            .collect();
        let mut counts = vec![0usize; comm.size()];
        for &rank in &writers {
            counts[rank] += 1;
        }
        for (buffer, &count) in self.send.iter_mut().zip(&counts) {
            buffer.clear();
            buffer.reserve(count * WRITER_RECORD);
        }
        for (&i, &rank) in owned.iter().zip(&writers) {
            push_record(&mut self.send[rank], particles, i);
            self.send[rank].extend_from_slice(accelerations[i].as_slice());
        }
        let send = std::mem::take(&mut self.send);
        let mut received = std::mem::take(&mut self.received);
        self.timed(|comm| comm.all_to_all(&send, &mut received));
        self.send = send;
        // Sorted as (id, record) pairs, not records: the comparisons stay in cache (the pull
        // took 0.1 s for half of 1 M particles, sorting the records in place). Ids are
        // unique: the order is total.
        let mut order: Vec<(u32, u32)> = received
            .chunks_exact(WRITER_RECORD)
            .enumerate()
            .map(|(k, r)| (r[0] as u32, k as u32))
            .collect();
        order.sort_unstable();
        let mut range = IdRange {
            particles: Particles::with_capacity(order.len()),
            accelerations: Vec::with_capacity(order.len()),
            first_row: cuts.rows[comm.rank()],
            rows,
        };
        for &(_, k) in &order {
            let record = &received[k as usize * WRITER_RECORD..][..WRITER_RECORD];
            pull_record(&mut range.particles, record);
            range
                .accelerations
                .push(Vec3::new(record[9], record[10], record[11]));
        }
        self.received = received;
        range
    }

    /// The loads on the model's `objects`, N, on rank 0 (the others `None`): `−m a` of every
    /// owned particle's wall sample (`wall_terms`, the solver's, per particle: the object, or
    /// `u32::MAX` without one, and the acceleration), summed in the order one process holds
    /// them (by cell, then id: `search`'s [`NeighbourSearch::cell_order`]), so the bits are
    /// one process's.
    pub fn gather_loads(
        &self,
        particles: &Particles,
        (wall_terms, particle_mass, objects): (&[(u32, Vec3)], f64, usize),
        search: &mut NeighbourSearch,
    ) -> Result<Option<Vec<Vec3>>, NeighbourError> {
        let slab = self.slab();
        let mut data = Vec::new();
        for (i, &(object, a)) in wall_terms.iter().enumerate() {
            let x = &particles.position[i];
            if object != u32::MAX && slab.owns(x) {
                data.push(f64::from(particles.id[i].0));
                data.extend_from_slice(x.as_slice());
                data.push(f64::from(object));
                data.extend_from_slice(a.as_slice());
            }
        }
        let Some(all) = self.comm.gather(&data) else {
            return Ok(None);
        };
        // Without walls in the sums (on every rank alike), no loads.
        if wall_terms.is_empty() {
            return Ok(Some(Vec::new()));
        }
        let mut loads = vec![Vec3::zeros(); objects.max(1)];
        let records: Vec<&[f64]> = all.chunks_exact(LOAD_RECORD).collect();
        let positions: Vec<Vec3> = records
            .iter()
            .map(|r| Vec3::new(r[1], r[2], r[3]))
            .collect();
        let ids: Vec<_> = records
            .iter()
            .map(|r| crate::particles::ParticleId(r[0] as u32))
            .collect();
        let identity: Vec<u32>;
        let order = match search.cell_order(&positions, &ids)? {
            Some(order) => order,
            None => {
                identity = (0..records.len() as u32).collect();
                &identity
            }
        };
        for &o in order {
            let r = records[o as usize];
            loads[r[4] as usize] -= Vec3::new(r[5], r[6], r[7]) * particle_mass;
        }
        Ok(Some(loads))
    }
}

/// Where the writers' ranges start.
struct Cuts {
    /// The first id each rank writes, ascending (`u64::MAX` for a rank that writes none), and
    /// a last entry past every id.
    first_ids: Vec<u64>,
    /// [`writer_rows`].
    rows: Vec<usize>,
}

/// The writers' first ids for the ids `ids` this rank owns (a collective).
fn id_cuts(comm: &dyn Communicator, ids: &[u32], group_rows: usize) -> Cuts {
    let ranks = comm.size();
    let mut totals = [
        ids.len() as f64,
        ids.iter()
            .map(|&id| f64::from(id) + 1.0)
            .fold(0.0, f64::max),
    ];
    let mut sum = [totals[0]];
    comm.sum(&mut sum);
    comm.max(&mut totals[1..]);
    let (rows, end) = (sum[0] as usize, totals[1] as u64);
    let rows_at = writer_rows(rows, group_rows, ranks);
    let width = end.div_ceil(BUCKETS as u64).max(1);
    let buckets = end.div_ceil(width) as usize;
    let mut histogram = vec![0.0; buckets];
    for &id in ids {
        histogram[(u64::from(id) / width) as usize] += 1.0;
    }
    comm.sum(&mut histogram);
    // For each rank's first row, the bucket holding it and the rows before that bucket.
    let mut before = 0usize;
    let mut bucket = 0usize;
    let mut located = Vec::with_capacity(ranks);
    for &row in &rows_at[1..ranks] {
        while bucket < buckets && before + histogram[bucket] as usize <= row {
            before += histogram[bucket] as usize;
            bucket += 1;
        }
        located.push((bucket, row - before));
    }
    // The presence of each id of those buckets, summed: the cut ids exactly.
    let w = width as usize;
    let mut presence = vec![0.0; located.len() * w];
    for &id in ids {
        let b = (u64::from(id) / width) as usize;
        for (slot, &(bucket, _)) in located.iter().enumerate() {
            if bucket == b {
                presence[slot * w + (u64::from(id) % width) as usize] = 1.0;
            }
        }
    }
    comm.sum(&mut presence);
    let mut first_ids = vec![0u64];
    for (slot, &(bucket, within)) in located.iter().enumerate() {
        let mut seen = 0usize;
        let mut first = u64::MAX;
        if bucket < buckets {
            for (k, &p) in presence[slot * w..][..w].iter().enumerate() {
                if p > 0.0 {
                    if seen == within {
                        first = bucket as u64 * width + k as u64;
                        break;
                    }
                    seen += 1;
                }
            }
        }
        first_ids.push(first);
    }
    first_ids.push(u64::MAX);
    Cuts {
        first_ids,
        rows: rows_at,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writers_start_on_row_group_boundaries() {
        // 5 groups of 4 (the last of 1) over 2 ranks: groups 0-1 and 2-4.
        assert_eq!(writer_rows(17, 4, 2), vec![0, 8, 17]);
        // Fewer groups than ranks: the first ranks write none.
        assert_eq!(writer_rows(3, 4, 3), vec![0, 0, 0, 3]);
        assert_eq!(writer_rows(0, 4, 2), vec![0, 0, 0]);
    }

    #[test]
    fn one_process_cuts_at_the_rows_ids() {
        // Ids with gaps (removed particles): the writer of rows 8.. starts at the 9th id.
        let ids: Vec<u32> = (0..40).filter(|i| i % 3 != 1).collect();
        let cuts = id_cuts(&super::super::Single, &ids, 4);
        assert_eq!(cuts.rows, vec![0, ids.len()]);
        assert_eq!(cuts.first_ids, vec![0, u64::MAX]);
    }
}
