//! Surface fitting onto the model (METHOD.md section 4, Eq 21): every vertex of the water surface
//! closer than `d_s` to the model is moved onto it, `x̄ = x − D(x) n(x)`.
//!
//! Why it exists: the colour field ends about half a particle spacing from a wall and is blurred
//! over `h`, so the raw iso-surface floats in front of the model or cuts into it; fitting glues
//! the water to the walls it touches. `x − D n` with `D` the signed distance and `n` the outward
//! normal at the closest point *is* the closest point, so [`SurfaceField::query`]'s
//! `closest_point` is used directly (exact for points on either side).
//!
//! Vertices behind the model (negative signed distance) are projected too, however deep (as long
//! as the field answers): no vertex ends inside the model. Normals are left as the colour field
//! gave them. It does not fit to the domain box (the domain is not a model surface).

use crate::geometry::{SurfaceField, Vec3};
use rayon::prelude::*;

/// Moves the vertices within `fit_distance` of the model (or behind it) onto it. Returns one
/// flag per vertex, true where it was moved.
pub fn fit_to_model(
    positions: &mut [Vec3],
    model: &dyn SurfaceField,
    fit_distance: f64,
) -> Vec<bool> {
    positions
        .par_iter_mut()
        .map(|x| match model.query(x) {
            Some(q) if q.distance < fit_distance || q.signed_distance < 0.0 => {
                *x = q.closest_point;
                true
            }
            _ => false,
        })
        .collect()
}

/// Projects the flagged vertices back onto the model (after smoothing moved them).
pub fn reproject(positions: &mut [Vec3], fitted: &[bool], model: &dyn SurfaceField) {
    positions
        .par_iter_mut()
        .zip(fitted.par_iter())
        .for_each(|(x, &f)| {
            if f {
                if let Some(q) = model.query(x) {
                    *x = q.closest_point;
                }
            }
        });
}
