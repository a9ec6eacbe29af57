//! The `simulate` stage: a scene, advanced in time by the SPH solver, written as Parquet frames.
//!
//! Why it exists: it is the one place that knows the order of a run: check every input (scene,
//! mesh, grid, initial fluid) before writing anything, then step the solver, write frame `i` at
//! exactly `t = i / fps` (the step before a frame is shortened to land on it), checkpoint after
//! every frame, and stop with a clear error on a blow-up, keeping what was written.
//!
//! Resume: after each frame, `OUT/_checkpoint.bin` holds the exact f64 state in the solver's
//! memory order, with the solver's accelerations. [`Solver::initialise`] recomputes density and
//! pressure from it exactly as the end of the interrupted step did (the particles are already in
//! cell order, so the neighbour sort is the identity), and the accelerations are put back rather
//! than recomputed (the viscous terms of the interrupted step saw the mid-step velocities), so a
//! resumed run writes the same bytes as an uninterrupted one.
//!
//! Blow-up: a non-finite position or velocity, or a speed beyond the speed of sound of the
//! equation of state (a weakly compressible fluid assumes Mach ≲ 0.1: Mach 1 means the
//! integration has broken down), stops the run with the frame and time.
//!
//! What it does not do: inflow/outflow of fluid, moving obstacles.

pub mod memory;
pub mod setup;
mod share;
mod state;

use crate::cli::{Classify, ExitKind};
use crate::collision::CollisionError;
use crate::distance_grid::GridError;
use crate::distributed::{Communicator, Single};
use crate::frames::{Checkpoint, FrameWriter, FramesError};
use crate::gauges::{self, GaugeRecorder, LoadRecorder};
use crate::memory::format_bytes;
use crate::mesh::MeshError;
use crate::particles::Particles;
use crate::progress::Progress;
use crate::scene::Scene;
use crate::solver::{Solver, SolverError, StepStats};
use share::{Frame, Share};
use state::{decode_states, save_checkpoint};
use std::path::PathBuf;
use std::time::Duration;

/// How to run a scene.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// The frames directory.
    pub output: PathBuf,
    /// Replaces the scene's `model.grid` path.
    pub grid: Option<PathBuf>,
    /// Continue from `OUT/_checkpoint.bin` instead of starting over.
    pub resume: bool,
    /// No progress bar and no summary line.
    pub quiet: bool,
    /// Refuse a scene whose run would need more bytes than this ([`memory::estimate`]).
    pub max_memory: u64,
}

/// What a finished run did.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSummary {
    pub particles_initial: usize,
    pub particles_final: usize,
    /// Frames written by this invocation (a resumed run counts only its own).
    pub frames_written: u32,
    pub last_frame: u32,
    /// Solver steps of this invocation.
    pub steps: u64,
    /// Particles removed for leaving the domain, over the whole run.
    pub removed: u64,
    pub wall_time: Duration,
    /// Σ particles over this invocation's steps.
    pub particle_steps: u64,
    /// Mean neighbours per particle over the run (from the last step).
    pub mean_neighbours: f64,
    /// Largest compression seen, `(ρ − ρ0) / ρ0`.
    pub max_compression: f64,
    /// DFSPH's solves over this invocation's steps (`None` for WCSPH).
    pub solves: Option<SolveTotals>,
    /// The process's peak resident memory, bytes (`None` where the system does not say).
    pub peak_memory: Option<u64>,
    /// What a distributed run's ranks exchanged (`None` for one process).
    pub exchanges: Option<crate::distributed::ExchangeTotals>,
}

/// DFSPH's solves summed over steps.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct SolveTotals {
    pub steps: u64,
    pub density_iterations: u64,
    pub divergence_iterations: u64,
    /// Σ of each step's density error reached.
    pub density_error_sum: f64,
    /// The largest density error a step's solve reached.
    pub density_error_max: f64,
}

impl SolveTotals {
    fn add(&mut self, stats: &StepStats) {
        if let Some(s) = &stats.solve {
            self.steps += 1;
            self.density_iterations += u64::from(s.density_iterations);
            self.divergence_iterations += u64::from(s.divergence_iterations);
            self.density_error_sum += s.density_error;
            self.density_error_max = self.density_error_max.max(s.density_error);
        }
    }

    /// Mean iterations per step of the constant-density and the divergence-free solve.
    pub fn mean_iterations(&self) -> (f64, f64) {
        let n = self.steps.max(1) as f64;
        (
            self.density_iterations as f64 / n,
            self.divergence_iterations as f64 / n,
        )
    }

    /// The mean over steps of the density error reached.
    pub fn mean_density_error(&self) -> f64 {
        self.density_error_sum / self.steps.max(1) as f64
    }
}

impl RunSummary {
    /// The one-line summary `simulate` prints.
    pub fn line(&self) -> String {
        let seconds = self.wall_time.as_secs_f64();
        let rate = if seconds > 0.0 {
            self.particle_steps as f64 / seconds
        } else {
            0.0
        };
        format!(
            "simulate: {} particles ({} at the end), {} frames (last {}), {} steps, {:.2} s wall, \
             {:.3} M particle-steps/s, {} removed, {:.1} neighbours, max compression {:.3} %",
            self.particles_initial,
            self.particles_final,
            self.frames_written,
            self.last_frame,
            self.steps,
            seconds,
            rate / 1e6,
            self.removed,
            self.mean_neighbours,
            100.0 * self.max_compression
        ) + &self
            .exchanges
            .map_or_else(String::new, |e| e.clause(seconds))
            + &self.solves.map_or_else(String::new, |s| {
                let (density, divergence) = s.mean_iterations();
                format!(
                ", DFSPH {density:.2} + {divergence:.2} iterations per step (constant-density + \
                 divergence-free), density error reached {:.4} % mean, {:.4} % worst step",
                100.0 * s.mean_density_error(),
                100.0 * s.density_error_max
            )
            })
            + &self.peak_memory.map_or_else(String::new, |bytes| {
                format!(
                    ", peak memory {} ({} B/particle)",
                    crate::memory::format_bytes(bytes),
                    bytes / self.particles_initial.max(1) as u64
                )
            })
    }
}

/// Why a run could not start or did not finish.
#[derive(Debug, thiserror::Error)]
pub enum SimulationError {
    #[error("model mesh")]
    Mesh(#[source] MeshError),
    /// The grid's own errors name its file.
    #[error("grid")]
    Grid {
        #[source]
        source: GridError,
    },
    #[error("grid {}: {message}", path.display())]
    StaleGrid { path: PathBuf, message: String },
    #[error("collision")]
    Collision(#[source] CollisionError),
    #[error("solver")]
    Solver(#[source] SolverError),
    #[error("fluid: {inside} of {total} particles start inside the model (fluid_side = {side}): move the fluid blocks out of it")]
    FluidInsideModel {
        inside: usize,
        total: usize,
        side: &'static str,
    },
    #[error("the fluid blocks hold {particles} particles, which would need about {} ({bytes_per_particle} bytes each: see docs/simulate.md), over --max-memory {}; use a larger particle_spacing or smaller fluid blocks, or raise --max-memory", format_bytes(*.needed), format_bytes(*.limit))]
    TooLarge {
        particles: u64,
        bytes_per_particle: u64,
        needed: u64,
        limit: u64,
    },
    #[error("the scene has no fluid: every fluid block is empty at particle_spacing {spacing} m")]
    NoFluid { spacing: f64 },
    #[error(transparent)]
    Frames(#[from] FramesError),
    #[error("blow-up while computing frame {frame} at t = {time:.6} s (step {step}): {reason}; frames up to {written} are kept (try {hint})")]
    BlowUp {
        frame: u32,
        time: f64,
        step: u64,
        written: u32,
        reason: String,
        /// What to change in the scene, for the time stepping the run used.
        hint: &'static str,
    },
    #[error("another rank of the run failed at frame {frame} (its error is above); frames up to {written} are kept")]
    PeerFailed { frame: u32, written: u32 },
}

/// The remedy a blow-up message suggests: an adaptive run already has adaptive stepping, so it is
/// told which of its limits to tighten.
fn blow_up_hint(
    solver: &crate::solver::SolverKind,
    stepping: &crate::solver::TimeStepping,
) -> &'static str {
    use crate::solver::TimeStepping;
    if !solver.is_wcsph() {
        return "a smaller [solver] cfl or max_time_step";
    }
    match stepping {
        TimeStepping::Fixed { .. } => "[time_stepping] method = \"adaptive\" or a smaller dt",
        TimeStepping::Adaptive { .. } => "a smaller [time_stepping] max_dt, cfl or force_factor",
    }
}

impl Classify for SimulationError {
    fn exit_kind(&self) -> ExitKind {
        match self {
            SimulationError::Mesh(e) => e.exit_kind(),
            SimulationError::Grid { source, .. } => source.exit_kind(),
            SimulationError::Collision(e) => e.exit_kind(),
            SimulationError::Solver(e) => e.exit_kind(),
            SimulationError::Frames(e) => e.exit_kind(),
            SimulationError::StaleGrid { .. }
            | SimulationError::FluidInsideModel { .. }
            | SimulationError::NoFluid { .. }
            | SimulationError::TooLarge { .. } => ExitKind::BadInput,
            SimulationError::BlowUp { .. } | SimulationError::PeerFailed { .. } => {
                ExitKind::Runtime
            }
        }
    }
}

/// Where a run is in simulated time.
struct Clock {
    frame: u32,
    time: f64,
    step: u64,
    removed: u64,
}

/// Runs `scene` to its end (or resumes it), writing frames into `options.output`.
pub fn run(scene: &Scene, options: &RunOptions) -> Result<RunSummary, SimulationError> {
    run_on(scene, options, &Single)
}

/// [`run`] as one of the processes of `comm` (`crate::distributed`): each advances its slab
/// of the fluid and writes its range of ids of every frame and checkpoint, and the first
/// writes the gauges and the loads; every process returns the run's summary.
pub fn run_on(
    scene: &Scene,
    options: &RunOptions,
    comm: &dyn Communicator,
) -> Result<RunSummary, SimulationError> {
    // First, from the particle count alone: a scene too large must be refused before the mesh,
    // the grid or a single particle is loaded, not abort in the allocator.
    let needs = memory::estimate(scene);
    if needs.bytes > options.max_memory {
        return Err(SimulationError::TooLarge {
            particles: needs.particles,
            bytes_per_particle: needs.bytes_per_particle,
            needed: needs.bytes,
            limit: options.max_memory,
        });
    }
    let obstacle = setup::load_obstacle(scene, options.grid.as_deref())?;
    let collider = setup::collider(scene, obstacle.as_ref())?;
    let mut solver = setup::solver(scene)?;
    let stepping = scene.time_stepping;
    let speed_limit = SpeedLimit {
        speed: scene.physics.equation_of_state.speed_of_sound(),
        what: if scene.solver.is_wcsph() {
            "the speed of sound of the equation of state"
        } else if scene.physics.gravity.iter().any(|&g| g != 0.0) {
            "10 × the free-fall speed √(2 g H) of the fluid column"
        } else {
            "the speed at which the CFL step falls below solver.min_time_step"
        },
    };
    let bed = setup::gauge_bed(scene, obstacle.as_ref())?;
    let mut gauges = GaugeRecorder::new(
        &scene.gauges,
        scene.output.gauge_rate,
        bed.as_ref(),
        scene.domain.min[2],
        scene.physics.support_radius,
        scene.physics.particle_mass,
    );
    // Loads exist where the walls are part of the sums.
    let mut loads = collider.walls().map(|_| {
        LoadRecorder::new(
            obstacle
                .as_ref()
                .map_or_else(Vec::new, |o| o.objects.clone()),
        )
    });

    let mut restored = None;
    let (mut particles, mut clock) = if options.resume {
        let checkpoint = Checkpoint::load(&options.output, scene)?;
        restored = Some(decode_states(&checkpoint.solver_states));
        let clock = Clock {
            frame: checkpoint.frame,
            time: checkpoint.time,
            step: checkpoint.step,
            removed: checkpoint.removed,
        };
        (checkpoint.particles, clock)
    } else {
        let positions = scene.fluid_positions();
        if positions.is_empty() {
            return Err(SimulationError::NoFluid {
                spacing: scene.particle_spacing,
            });
        }
        let densities = setup::initial_densities(scene, &positions);
        let mut particles = Particles::at_rest(positions, scene.physics.rest_density);
        particles.density = densities;
        let clock = Clock {
            frame: 0,
            time: 0.0,
            step: 0,
            removed: 0,
        };
        (particles, clock)
    };
    let particles_initial = particles.len();
    let mut share = Share::new(comm, scene, &particles.position)?;
    if let (Some(obstacle), false) = (&obstacle, options.resume) {
        // Each process checks its own part (the ray casts are a fair share of the start).
        let inside = share.sum(setup::count_inside(
            obstacle,
            &share.own(&particles.position),
        )?);
        if inside > 0 {
            return Err(SimulationError::FluidInsideModel {
                inside,
                total: particles.len(),
                side: match obstacle.side {
                    crate::collision::FluidSide::Inside => "inside",
                    crate::collision::FluidSide::Outside => "outside",
                },
            });
        }
    }
    // Before the writer touches the output directory: the last check that can refuse the run
    // (the cell-index keys' bit budget for this many particles in this domain).
    let restored_accelerations = restored
        .as_mut()
        .and_then(|state| state.as_mut())
        .map(|state| &mut state.0);
    let first = share
        .initialise(
            &mut solver,
            &mut particles,
            restored_accelerations,
            collider.walls(),
        )
        .map_err(SimulationError::Solver)?;
    // Every rank writes its part of the frames; rank 0's writer prepares the directory, and
    // the first shared write (a collective) comes after it.
    let mut writer = match (share.is_root(), options.resume) {
        (false, _) => FrameWriter::beside(&options.output, scene),
        (true, true) => FrameWriter::resume(&options.output, scene, clock.frame + 1)?,
        (true, false) => FrameWriter::new(&options.output, scene)?,
    };
    if let Some(obstacle) = &obstacle {
        let hash = blake3::Hash::from_bytes(obstacle.grid.mesh_hash());
        writer.set_model_mesh_hash(hash.to_hex().to_string());
    }
    clock.removed += first.removed as u64;
    if let Some(state) = restored {
        let fits = state.is_some_and(|(accelerations, gauge_rows, load_rows, warm_start)| {
            solver.restore_accelerations(&accelerations)
                && solver.restore_warm_start(&warm_start, &mut particles)
                && gauges.restore(gauge_rows)
                && loads.as_mut().is_none_or(|l| l.restore(load_rows))
        });
        if !fits {
            return Err(SimulationError::Frames(FramesError::Checkpoint {
                path: Checkpoint::path(&options.output),
                message: "its solver state does not match its particles: delete the output \
                          directory or run without --resume"
                    .into(),
            }));
        }
    } else {
        share.record_gauges(&mut gauges, clock.time, &particles)?;
    }
    let mut record = |clock: &Clock,
                      particles: &Particles,
                      solver: &Solver,
                      share: &mut Share,
                      gauges: &GaugeRecorder,
                      loads: &mut Option<LoadRecorder>| {
        let result = (|| {
            let objects = collider.walls().map_or(0, |w| w.object_count());
            let root = share.is_root();
            let frame = share.frame(particles, solver, objects)?;
            if let (Some(recorder), Some(on_model)) = (loads.as_mut(), frame.loads()) {
                recorder.record(clock.frame, clock.time, on_model);
            }
            // The histories travel in rank 0's part of the checkpoint.
            let histories = if root {
                (gauges.rows(), loads.as_ref().map_or(&[][..], |l| l.rows()))
            } else {
                (&[][..], &[][..])
            };
            let warm_start = solver.warm_start();
            match &frame {
                Frame::Whole {
                    particles,
                    accelerations,
                    ..
                } => {
                    writer.write_frame(clock.frame, clock.time, particles)?;
                    save_checkpoint(
                        (&options.output, None),
                        scene,
                        clock,
                        particles,
                        (accelerations, &warm_start[..], histories),
                    )
                }
                Frame::Range { range, comm, .. } => {
                    writer.write_frame_shared(*comm, clock.frame, clock.time, range)?;
                    save_checkpoint(
                        (&options.output, Some(*comm)),
                        scene,
                        clock,
                        &range.particles,
                        (&range.accelerations, &warm_start[..], histories),
                    )
                }
            }
        })();
        // Another rank's failure inside a shared write: this rank reports it as such.
        let result = match result {
            Err(SimulationError::Frames(FramesError::Peer)) => Err(SimulationError::PeerFailed {
                frame: clock.frame,
                written: clock.frame.saturating_sub(1),
            }),
            other => other,
        };
        // A rank that cannot go on stops them all here, not in the next step's exchange.
        if share.all_ok(result.is_ok()) {
            return Ok(());
        }
        result.and(Err(SimulationError::PeerFailed {
            frame: clock.frame,
            written: clock.frame.saturating_sub(1),
        }))
    };
    if !options.resume {
        record(&clock, &particles, &solver, &mut share, &gauges, &mut loads)?;
    }
    let root = share.is_root();
    let write_histories = |gauges: &GaugeRecorder, loads: &Option<LoadRecorder>| {
        if !root {
            return Ok(());
        }
        gauges::files::write_gauges(&options.output, scene, gauges)?;
        if let Some(loads) = loads {
            gauges::files::write_loads(&options.output, scene, loads)?;
        }
        Ok::<(), FramesError>(())
    };

    let last_frame = scene.frame_count() - 1;
    let progress = Progress::new(last_frame as u64, "frames", options.quiet || !root);
    progress.set_position(clock.frame as u64);
    let mut frames_written = u32::from(!options.resume);
    let (mut steps, mut particle_steps) = (0u64, 0u64);
    let mut last = first;
    let mut max_compression = first.max_compression;
    let mut solves = SolveTotals::default();
    while clock.frame < last_frame {
        let target = scene.frame_time(clock.frame + 1);
        loop {
            let remaining = target - clock.time;
            let (dt, lands) = land_on(share.time_step(solver.next_dt(&stepping)), remaining);
            last = share.step(&mut solver, &mut particles, dt, collider.as_ref());
            clock.time = if lands { target } else { clock.time + dt };
            clock.step += 1;
            clock.removed += last.removed as u64;
            steps += 1;
            particle_steps += last.particles as u64;
            max_compression = max_compression.max(last.max_compression);
            solves.add(&last);
            if let Some((reason, hint)) = breakdown(&last, &speed_limit) {
                write_histories(&gauges, &loads)?;
                return Err(SimulationError::BlowUp {
                    frame: clock.frame + 1,
                    time: clock.time,
                    step: clock.step,
                    written: clock.frame,
                    reason,
                    hint: hint.unwrap_or_else(|| blow_up_hint(&scene.solver, &stepping)),
                });
            }
            share.record_gauges(&mut gauges, clock.time, &particles)?;
            if lands {
                break;
            }
        }
        clock.frame += 1;
        record(&clock, &particles, &solver, &mut share, &gauges, &mut loads)?;
        frames_written += 1;
        progress.set_position(clock.frame as u64);
        progress.set_message(format!(
            "t = {:.3} s, {} particles{}",
            clock.time,
            last.particles,
            last.solve.map_or_else(String::new, |s| format!(
                ", {} + {} iterations, density error {:.4} %",
                s.density_iterations,
                s.divergence_iterations,
                100.0 * s.density_error
            ))
        ));
    }
    write_histories(&gauges, &loads)?;
    let summary = RunSummary {
        particles_initial,
        particles_final: last.particles,
        frames_written,
        last_frame,
        steps,
        removed: clock.removed,
        wall_time: progress.elapsed(),
        particle_steps,
        mean_neighbours: last.mean_neighbours(),
        max_compression,
        solves: (solves.steps > 0).then_some(solves),
        peak_memory: crate::memory::peak_resident_memory(),
        exchanges: share.exchange_totals(),
    };
    progress.finish(summary.line());
    Ok(summary)
}

/// The step to take when `remaining` seconds are left to the next frame and the solver allows
/// `dt`: `(step, lands on the frame)`. The rest of the frame interval is divided into the
/// fewest equal steps of at most `dt` (a step within 1e-9 of `dt` counts as `dt`, so round-off
/// does not add one), and the last one lands exactly on the frame time. Why equal steps rather
/// than full steps and a short last one: DFSPH's pressures are impulses per step, and a step
/// half the length of its neighbours doubled the floor's load in the step before a frame and
/// left a third of it in the frame's own (measured on the 0.4 m column: −330 N and −50 N against
/// a weight of 155 N), so every frame sampled the odd step.
pub fn land_on(dt: f64, remaining: f64) -> (f64, bool) {
    let steps = (remaining / dt * (1.0 - 1e-9)).ceil();
    if steps <= 1.0 || !steps.is_finite() {
        (remaining, true)
    } else {
        (remaining / steps, false)
    }
}

/// The speed beyond which a run has broken down, m/s, and what it is.
pub struct SpeedLimit {
    pub speed: f64,
    /// E.g. "the speed of sound of the equation of state".
    pub what: &'static str,
}

/// Why the state after a step is not a fluid any more, if it is not: a non-finite value, or a
/// speed beyond the speed of sound `speed_limit` (m/s) of the equation of state (WCSPH).
pub fn blow_up(stats: &StepStats, speed_limit: f64) -> Option<String> {
    let limit = SpeedLimit {
        speed: speed_limit,
        what: "the speed of sound of the equation of state",
    };
    breakdown(stats, &limit).map(|(reason, _)| reason)
}

/// Why the state after a step is not a fluid any more, if it is not: a non-finite value, a speed
/// beyond `limit`, or a DFSPH solve that did not converge; with the remedy when it is not the
/// time step's (`None`: [`blow_up_hint`]'s).
pub fn breakdown(stats: &StepStats, limit: &SpeedLimit) -> Option<(String, Option<&'static str>)> {
    if stats.non_finite > 0 {
        return Some((
            format!(
                "{} particles have a non-finite position or velocity",
                stats.non_finite
            ),
            None,
        ));
    }
    if !stats.max_speed.is_finite() || stats.max_speed > limit.speed {
        return Some((
            format!(
                "speed {:.3e} m/s exceeds {} ({:.3} m/s)",
                stats.max_speed, limit.what, limit.speed
            ),
            None,
        ));
    }
    if let Some((solve, error)) = stats.solve.and_then(|s| s.unconverged) {
        return Some((
            format!(
                "the {} solve stopped at solver.max_iterations with an error of {:.4} %, above \
                 {}",
                solve.name(),
                100.0 * error,
                solve.tolerance_key()
            ),
            Some(
                "a larger [solver] max_iterations, a looser tolerance, or a smaller cfl or \
                 max_time_step",
            ),
        ));
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::TimeStepping;

    #[test]
    fn blow_up_hint_names_the_knobs_of_the_stepping_used() {
        let wcsph = crate::solver::SolverKind::Wcsph;
        let fixed = blow_up_hint(&wcsph, &TimeStepping::Fixed { dt: 0.01 });
        assert!(
            fixed.contains("\"adaptive\"") && fixed.contains("dt"),
            "{fixed}"
        );
        // An adaptive run is not told to use adaptive stepping, but which limits to tighten.
        let adaptive = blow_up_hint(&wcsph, &TimeStepping::adaptive(0.05));
        assert!(!adaptive.contains("\"adaptive\""), "{adaptive}");
        for knob in ["max_dt", "cfl", "force_factor"] {
            assert!(adaptive.contains(knob), "{adaptive}");
        }
    }

    /// A frame interval is stepped in equal steps of at most the solver's, the last landing
    /// exactly on the frame; round-off in the remaining time does not add a step.
    #[test]
    fn frame_intervals_are_divided_into_equal_steps() {
        // 0.05 s at 0.005 s: ten steps of 0.005 s, whatever the sum's round-off.
        let (mut time, mut steps, target) = (0.0f64, 0, 0.05);
        loop {
            let (dt, lands) = land_on(0.005, target - time);
            assert!((dt - 0.005).abs() < 1e-15, "step {steps}: {dt}");
            steps += 1;
            if lands {
                break;
            }
            time += dt;
        }
        assert_eq!(steps, 10);
        // 0.05 s at 0.0045 s: twelve equal steps (0.05 / 12), not eleven and a sliver.
        let (dt, lands) = land_on(0.0045, 0.05);
        assert!(!lands && (dt - 0.05 / 12.0).abs() < 1e-15, "{dt}");
        // Less than a step left: land.
        assert_eq!(land_on(0.01, 0.004), (0.004, true));
    }
}
