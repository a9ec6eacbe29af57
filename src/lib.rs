//! floodsph: water flooding a city, by Smoothed Particle Hydrodynamics, turned into meshes.
//!
//! The library holds all the logic; the four binaries in `src/bin/` are thin shells over it:
//! `preprocess` (mesh → nearest-face grid), `simulate` (scene → Parquet particle frames),
//! `reconstruct` (frame → water surface mesh), `export` (meshes → COLLADA).
//! `../docs/` and the README document formats, scenes and exit codes; `METHOD.md` sections are
//! cited by each module that implements an equation.
//!
//! World convention: right-handed, metres, **Z up** (gravity along −z). Meshes authored Y-up
//! (the OBJ convention) are rotated on load (`--up-axis y`, the default of `preprocess`).

pub mod atomic_file;
pub mod bvh;
pub mod cli;
pub mod collada;
pub mod collision;
pub mod distance_grid;
pub mod distributed;
pub mod eos;
pub mod export;
pub mod frames;
pub mod gauges;
pub mod geometry;
pub mod gltf;
pub mod kernels;
pub mod marching_cubes;
pub mod memory;
pub mod mesh;
pub mod neighbours;
pub mod particles;
pub mod ply;
pub mod progress;
pub mod reconstruct;
pub mod scene;
pub mod simulation;
pub mod solver;
pub mod surface_mesh;
pub mod volume_map;
pub mod walls;
