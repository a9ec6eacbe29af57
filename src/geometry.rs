//! Vectors and small geometric helpers shared by every stage.
//!
//! World convention: right-handed, metres, Z up.

/// A point or vector in the world, in metres (f64: kilometre-sized cities keep millimetre
/// resolution).
pub type Vec3 = nalgebra::Vector3<f64>;

/// Index of a triangle in a mesh's triangulated order (the order `preprocess` reports).
#[derive(Copy, Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct FaceId(pub u32);

/// The answer to "where is the model's surface, seen from this point".
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct SurfaceQuery {
    /// Unsigned distance to the closest point of the surface, m.
    pub distance: f64,
    /// `distance` with the sign of the side: positive where the outward normals point,
    /// negative behind them (inside a closed mesh).
    pub signed_distance: f64,
    /// Outward unit normal at the closest point (angle-weighted pseudonormal of the feature the
    /// closest point lies on: face, edge or vertex).
    pub normal: Vec3,
    /// The closest point of the surface, m.
    pub closest_point: Vec3,
    /// The triangle the closest point lies on.
    pub face: FaceId,
}

/// Anything that answers distance queries to the model (the nearest-face grid, or an analytic
/// surface in tests). `None` means "farther than the field's band": no collision possible.
pub trait SurfaceField: Sync {
    fn query(&self, point: &Vec3) -> Option<SurfaceQuery>;
}
