//! The driver's part of a checkpoint: what it writes beside the particles (the solver's
//! accelerations and DFSPH's warm starts, the gauges' and loads' histories) and reads back on
//! `--resume`, for one process or for a rank's part of a distributed run's checkpoint.

use super::{Clock, SimulationError};
use crate::distributed::Communicator;
use crate::frames::{CheckpointRef, SolverStateRef, StateArray};
use crate::geometry::Vec3;
use crate::particles::Particles;
use crate::scene::Scene;
use std::path::Path;

/// The solver's state of a checkpoint: accelerations, DFSPH's warm starts, and the gauge and
/// load histories.
pub(super) type SolverArrays<'a> = (&'a [Vec3], &'a [f64], (&'a [f64], &'a [f64]));

/// Writes the checkpoint of the state after a frame: the particles (one process's in its
/// memory order; with `comm`, this rank's part, its range of ids) and, as the solver state,
/// their accelerations, then the gauges' and loads' histories (each as a `u64` count of f64
/// values, then the values, little-endian), which a resumed run puts back.
pub(super) fn save_checkpoint(
    (dir, comm): (&Path, Option<&dyn Communicator>),
    scene: &Scene,
    clock: &Clock,
    particles: &Particles,
    (accelerations, warm_start, (gauge_rows, load_rows)): SolverArrays,
) -> Result<(), SimulationError> {
    // Written straight into the file (no blob of 24 bytes a particle at the run's peak).
    // DFSPH's warm starts last; WCSPH writes none (its checkpoints stay as they were).
    let arrays = [
        StateArray::Vectors(accelerations),
        StateArray::Scalars(gauge_rows),
        StateArray::Scalars(load_rows),
        StateArray::Scalars(warm_start),
    ];
    let count = if warm_start.is_empty() { 3 } else { 4 };
    let checkpoint = CheckpointRef {
        scene_hash: scene.hash(),
        frame: clock.frame,
        time: clock.time,
        step: clock.step,
        removed: clock.removed,
        particles,
        solver_state: SolverStateRef::Arrays(&arrays[..count]),
    };
    match comm {
        None => checkpoint.save(dir)?,
        Some(comm) => checkpoint.save_shared(dir, comm)?,
    }
    Ok(())
}

/// What [`save_checkpoint`] encoded: accelerations, gauge and load histories, DFSPH's warm starts
/// (empty when absent) (`None` if the bytes are not three or four whole arrays; the caller
/// refuses the checkpoint).
pub(super) type SolverState = (Vec<Vec3>, Vec<f64>, Vec<f64>, Vec<f64>);

/// [`decode_state`] of every part, each array concatenated in part order (the histories are
/// in the first part only).
pub(super) fn decode_states(parts: &[Vec<u8>]) -> Option<SolverState> {
    let mut whole: SolverState = Default::default();
    for part in parts {
        let (accelerations, gauges, loads, warm_start) = decode_state(part)?;
        whole.0.extend(accelerations);
        whole.1.extend(gauges);
        whole.2.extend(loads);
        whole.3.extend(warm_start);
    }
    Some(whole)
}

fn decode_state(bytes: &[u8]) -> Option<SolverState> {
    let mut at = 0;
    let flat = read_array(bytes, &mut at)?;
    let gauges = read_array(bytes, &mut at)?;
    let loads = read_array(bytes, &mut at)?;
    let warm_start = if at < bytes.len() {
        read_array(bytes, &mut at)?
    } else {
        Vec::new()
    };
    if at != bytes.len() || flat.len() % 3 != 0 {
        return None;
    }
    let accelerations = flat
        .chunks_exact(3)
        .map(|c| Vec3::new(c[0], c[1], c[2]))
        .collect();
    Some((accelerations, gauges, loads, warm_start))
}

/// One `u64` count and that many f64 values at `*at`, little-endian; moves `at` past them.
fn read_array(bytes: &[u8], at: &mut usize) -> Option<Vec<f64>> {
    let count = u64::from_le_bytes(bytes.get(*at..*at + 8)?.try_into().ok()?) as usize;
    *at += 8;
    let end = at.checked_add(count.checked_mul(8)?)?;
    let values = bytes
        .get(*at..end)?
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap_or_default()))
        .collect();
    *at = end;
    Some(values)
}
