//! The hydrostatic column with DFSPH (issue 11): the volume-map set's scene with
//! `[solver] kind = "dfsph"` (Bender & Koschier 2015/2017; every DFSPH key at its default,
//! `artificial_viscosity` too: 0 with DFSPH), the same grid, interior, window and reference,
//! so that the two solvers stand side by side at each spacing: error against wall time.
//!
//! Not here: the distance method with DFSPH (DFSPH's walls are the volume maps').

use super::Resolution;

/// The `set` of these runs in the parent's tables and CSV.
pub const SET: f64 = 4.0;

/// The scene's `[solver]` table for a run of `set`, with the blank line after it (empty for
/// WCSPH, the scene's default).
pub fn solver_table(set: f64) -> &'static str {
    if set == SET {
        "[solver]\nkind = \"dfsph\"\n\n"
    } else {
        ""
    }
}

/// Each DFSPH run against the WCSPH run with the volume-map walls at the same spacing, and the
/// runs that broke down (`failures`, one sentence each).
pub fn paragraph(wcsph: &[&Resolution], dfsph: &[&Resolution], failures: &[String]) -> String {
    let describe = |r: &Resolution| {
        format!(
            "layer RMS {:.2} %, max {:.2} % of ρgH, dp/dz {:+.1} %, H = {:.3} m, {} steps, {} s \
             of wall time per simulated second",
            100.0 * r.rms / r.rho_g_h(),
            100.0 * r.max / r.rho_g_h(),
            100.0 * r.gradient_error(),
            r.surface,
            r.info.steps,
            crate::page::sig(r.info.cost(), 3),
        )
    };
    let pairs: Vec<String> = dfsph
        .iter()
        .map(|d| {
            let w = wcsph.iter().find(|w| w.across == d.across);
            format!(
                "{} across: DFSPH {} (WCSPH: {})",
                d.across,
                describe(d),
                w.map_or("no run".into(), |w| describe(w)),
            )
        })
        .collect();
    // How many DFSPH runs beat the WCSPH run at their spacing by `measure`.
    let count = |measure: fn(&Resolution) -> f64| {
        dfsph
            .iter()
            .filter(|d| {
                wcsph
                    .iter()
                    .find(|w| w.across == d.across)
                    .is_some_and(|w| measure(d) < measure(w))
            })
            .count()
    };
    let better = count(|r| r.rms);
    let cheaper = count(|r| r.info.wall);
    format!(
        "**DFSPH beside WCSPH.** The volume-map column again with `[solver] kind = \"dfsph\"` \
         (divergence-free SPH, its keys at their defaults: no artificial viscosity), the same \
         interior and window: {}.{} DFSPH's layer RMS is the smaller at {better} of {} spacings, \
         its wall time the shorter at {cheaper}. The error-against-cost figure below holds both \
         (DFSPH's curves with points). The layers next to the walls and the floor, outside this \
         interior, are `tests/dfsph.rs`'s (issue 11: DFSPH is not the default yet).",
        pairs.join("; "),
        failures
            .iter()
            .map(|f| format!(" {f}."))
            .collect::<String>(),
        dfsph.len(),
    )
}
