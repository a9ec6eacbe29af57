//! DFSPH beside WCSPH on the Martin & Moyce flume (issue 11): the volume-map runs of
//! [`super::volume_map`] with each solver at the same spacings, their pooled front error against
//! Martin & Moyce 1952 (both column sizes, T ≥ 1, Z < 5) against the wall time of the steps, so
//! that the page shows which solver buys a given error sooner.
//!
//! Not here: the distance method with DFSPH (DFSPH's walls are the volume maps'), the Ritter
//! levels (the parent's `ritter` compares the two wall models with WCSPH).

use super::volume_map::{DfsphRun, FrontRun};
use super::{martin_moyce_rms, Reference};
use crate::page::{keyed_rows, sig, Context, Figure, Section, Series, Style};

/// Writes the DFSPH fronts and the comparison's CSV, figure and paragraph into `section`.
pub fn compare(
    ctx: &Context,
    (wcsph, dfsph_runs): (&[FrontRun], &[DfsphRun]),
    references: &[Reference],
    section: &mut Section,
) -> Result<(), String> {
    let dfsph: Vec<FrontRun> = dfsph_runs
        .iter()
        .filter_map(|(_, r)| r.as_ref().ok().cloned())
        .collect();
    let failed: Vec<String> = dfsph_runs
        .iter()
        .filter_map(|(a_over_s, r)| {
            r.as_ref()
                .err()
                .map(|e| format!("At a/s = {a_over_s} DFSPH broke down: {e}"))
        })
        .collect();
    let dfsph = &dfsph[..];
    let rows = keyed_rows(dfsph.iter().map(|r| (r.a_over_s, &r.front[..])));
    ctx.csv(
        "dam_break_front_dfsph.csv",
        "The front of dam_break_front_volume_map.csv with DFSPH ([solver] kind = \"dfsph\", its keys at their defaults).\n\
         a_over_s: resolution; T = t sqrt(2 g / a) [-]; Z = (99th percentile of x + s/2) / a [-].",
        &["a_over_s", "T", "Z"],
        &rows,
    )?;
    let score = |r: &FrontRun| martin_moyce_rms(&r.front, references).unwrap_or(f64::NAN);
    let mut rows = Vec::new();
    for (solver, runs) in [(0.0, wcsph), (1.0, dfsph)] {
        for r in runs {
            rows.push(vec![
                solver,
                r.a_over_s,
                r.wall,
                r.steps as f64,
                score(r),
                r.max_compression,
            ]);
        }
    }
    let csv = ctx.csv(
        "dam_break_solvers.csv",
        "The volume-map flume with each solver: solver: 0 WCSPH (the scene's default), 1 DFSPH; a_over_s: resolution; \
         wall_s: wall time of the steps [s]; steps; rms_dZ: RMS of Z_sph - Z_ref against Martin & Moyce 1952, both sizes, T >= 1, Z < 5 [-]; \
         max_compression: largest (rho - rho0) / rho0 of any particle over the steps [-].",
        &["solver", "a_over_s", "wall_s", "steps", "rms_dZ", "max_compression"],
        &rows,
    )?;
    let mut figure = Figure::new(
        "dam_break_solvers.png",
        "Dam-break front: WCSPH and DFSPH, error against wall time",
        "wall time of the steps, s",
        "RMS ΔZ against Martin & Moyce 1952",
    )
    .log_log()
    .caption(
        "The volume-map flume with each solver, one point per resolution (a/s increasing to \
         the right): the pooled front error against Martin & Moyce (both sizes) and the wall \
         time of the steps.",
    );
    for (solver, label) in [(0.0, "WCSPH"), (1.0, "DFSPH")] {
        figure = figure.series(
            Series::new(&csv, "wall_s", "rms_dZ", label, Style::LinePoints)
                .filter("solver", solver),
        );
    }
    section.figure(figure);
    let pairs: Vec<String> = dfsph
        .iter()
        .map(|d| {
            let w = wcsph.iter().find(|w| w.a_over_s == d.a_over_s);
            let describe = |r: &FrontRun| {
                format!(
                    "RMS ΔZ {}, {} steps, {:.1} s, peak compression {:.1} %",
                    sig(score(r), 2),
                    r.steps,
                    r.wall,
                    100.0 * r.max_compression
                )
            };
            format!(
                "a/s = {}: DFSPH {} (WCSPH {})",
                d.a_over_s,
                describe(d),
                w.map_or("no run".into(), describe)
            )
        })
        .collect();
    // Which solver reaches the error of the other's finest run sooner.
    let sooner = |of: &[FrontRun], target: f64| {
        of.iter()
            .filter(|r| score(r) <= target)
            .map(|r| r.wall)
            .fold(f64::INFINITY, f64::min)
    };
    let verdict = match (wcsph.last(), dfsph.last()) {
        (Some(w), Some(d)) => {
            let target = score(w).max(score(d));
            let (tw, td) = (sooner(wcsph, target), sooner(dfsph, target));
            format!(
                " To the larger of the two finest runs' errors ({}): WCSPH in {}, DFSPH in {}.",
                sig(target, 2),
                seconds(tw),
                seconds(td)
            )
        }
        _ => String::new(),
    };
    let failures = if failed.is_empty() {
        String::new()
    } else {
        format!(" {}.", failed.join("; "))
    };
    section.text(format!(
        "**DFSPH beside WCSPH.** The volume-map flume again with `[solver] kind = \"dfsph\"` \
         (divergence-free SPH, issue 11; its keys at their defaults): {}.{verdict}{failures} \
         DFSPH steps with the flow speed instead of the speed of sound; it is not the default \
         yet (issue 11: its wall pressures and compression at impacts, `tests/dfsph.rs`).",
        pairs.join("; ")
    ));
    Ok(())
}

fn seconds(s: f64) -> String {
    if s.is_finite() {
        format!("{s:.1} s")
    } else {
        "none of its runs".into()
    }
}
