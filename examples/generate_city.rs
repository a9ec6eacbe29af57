//! Generates the bundled city district (`scenes/city/city.obj`): a deterministic, seeded
//! procedural city of streets and buildings on a ground plane, in metres, Y-up like most OBJ
//! exports (the toolkit's world is Z-up: `preprocess --up-axis y` rotates it on load).
//!
//! Why it exists: the flood scene needs a city with real streets, varied buildings and enough
//! triangles (façades split into storey-by-bay panels, as city models from photogrammetry or
//! CAD have) to exercise the nearest-face grid. The output is committed; this program documents
//! exactly how it was made and regenerates it byte for byte:
//!
//! ```text
//! cargo run --release --example generate_city -- 7 scenes/city/city.obj
//! ```
//!
//! Layout (metres, in the toolkit's Z-up world after `--up-axis y`, where OBJ (x, y, z) becomes
//! (x, −z, y)): the ground is x ∈ [0, 170] × y ∈ [0, 120] at z = 0; the reservoir strip
//! x ∈ [0, 40) is the reservoir basin where the scene places the body of water, walled 9 m high
//! on its west, north and south sides (2 m thick walls on the ground: x < 2, y < 2, y > 118); the
//! district beyond is
//! a 4 × 4 grid of city blocks separated by streets 10 m wide, each block holding 2–6 buildings
//! of varied footprints and heights.

use std::fmt::Write as _;

/// SplitMix64: tiny, well-known, and identical on every platform, so the city never changes.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [lo, hi).
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
    /// Rounded to a multiple of `step`, so coordinates print exactly.
    fn stepped(&mut self, lo: f64, hi: f64, step: f64) -> f64 {
        (self.range(lo, hi) / step).round() * step
    }
}

const GROUND_X: f64 = 170.0;
const GROUND_Z: f64 = 120.0;
const GROUND_TILE: f64 = 2.0;
const DISTRICT_X0: f64 = 40.0;
const BLOCKS: usize = 4;
const STREET: f64 = 10.0;
const STOREY: f64 = 3.0;
const BASIN_WALL: f64 = 2.0;
const BASIN_HEIGHT: f64 = 9.0;
const BAY: f64 = 2.0;

#[derive(Default)]
struct Obj {
    text: String,
    vertices: usize,
    triangles: usize,
}

impl Obj {
    /// Writes a vertex shifted by −GROUND_Z along OBJ z, so that the Z-up world (where OBJ z
    /// becomes −y) has the district at y ∈ [0, GROUND_Z].
    fn vertex(&mut self, x: f64, y: f64, z: f64) -> usize {
        let z = z - GROUND_Z;
        writeln!(self.text, "v {x:.3} {y:.3} {z:.3}").unwrap();
        self.vertices += 1;
        self.vertices
    }
    /// A quad as two triangles; `a b c d` counter-clockwise seen from the outside.
    fn quad(&mut self, a: usize, b: usize, c: usize, d: usize) {
        writeln!(self.text, "f {a} {b} {c}\nf {a} {c} {d}").unwrap();
        self.triangles += 2;
    }
    /// A planar rectangle split into `nu × nv` quads: `origin + u·du + v·dv`, facing du × dv.
    fn panel(&mut self, origin: [f64; 3], du: [f64; 3], dv: [f64; 3], nu: usize, nv: usize) {
        let mut index = vec![0usize; (nu + 1) * (nv + 1)];
        for j in 0..=nv {
            for i in 0..=nu {
                let (s, t) = (i as f64 / nu as f64, j as f64 / nv as f64);
                let p: Vec<f64> = (0..3).map(|k| origin[k] + s * du[k] + t * dv[k]).collect();
                index[j * (nu + 1) + i] = self.vertex(p[0], p[1], p[2]);
            }
        }
        for j in 0..nv {
            for i in 0..nu {
                let at = |i: usize, j: usize| index[j * (nu + 1) + i];
                self.quad(at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            }
        }
    }
    /// A building: four façades split into storeys × bays and a flat roof; no floor (it stands
    /// on the ground plane, which closes it from below).
    fn building(&mut self, x0: f64, z0: f64, width: f64, depth: f64, height: f64) {
        let (x1, z1) = (x0 + width, z0 + depth);
        let storeys = ((height / STOREY).round() as usize).max(1);
        let bays = |length: f64| ((length / BAY).round() as usize).max(1);
        // Outward normals (OBJ axes: y up): south +z, east +x, north −z, west −x.
        self.panel(
            [x0, 0.0, z1],
            [width, 0.0, 0.0],
            [0.0, height, 0.0],
            bays(width),
            storeys,
        );
        self.panel(
            [x1, 0.0, z1],
            [0.0, 0.0, -depth],
            [0.0, height, 0.0],
            bays(depth),
            storeys,
        );
        self.panel(
            [x1, 0.0, z0],
            [-width, 0.0, 0.0],
            [0.0, height, 0.0],
            bays(width),
            storeys,
        );
        self.panel(
            [x0, 0.0, z0],
            [0.0, 0.0, depth],
            [0.0, height, 0.0],
            bays(depth),
            storeys,
        );
        self.panel(
            [x0, height, z1],
            [width, 0.0, 0.0],
            [0.0, 0.0, -depth],
            1,
            1,
        );
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() != 3 {
        eprintln!("usage: generate_city SEED OUTPUT.obj");
        std::process::exit(2);
    }
    let Ok(seed) = args[1].parse::<u64>() else {
        eprintln!(
            "error: SEED: expected an unsigned integer, found `{}`",
            args[1]
        );
        std::process::exit(2);
    };
    let mut rng = SplitMix64(seed);
    let mut obj = Obj::default();
    writeln!(
        obj.text,
        "# floodsph bundled city district, seed {seed}: `cargo run --release --example \
         generate_city -- {seed} OUTPUT.obj`\n# metres, Y up; ground {GROUND_X} x {GROUND_Z} m, \
         reservoir basin x < {DISTRICT_X0} m\no city"
    )
    .unwrap();

    obj.text.push_str("g ground\n");
    let tiles = |length: f64| (length / GROUND_TILE) as usize;
    // Facing up: du along +x then dv along −z gives du × dv = +y.
    obj.panel(
        [0.0, 0.0, GROUND_Z],
        [GROUND_X, 0.0, 0.0],
        [0.0, 0.0, -GROUND_Z],
        tiles(GROUND_X),
        tiles(GROUND_Z),
    );

    // The reservoir basin: walls on its west, north and south sides (the east side is the dam
    // that the flood scene removes at t = 0), on the ground, 2 m thick, like the buildings.
    // OBJ z runs opposite to world y: world y ∈ [0, 2] is OBJ z ∈ [GROUND_Z − 2, GROUND_Z].
    obj.text.push_str("g basin\n");
    obj.building(0.0, 0.0, BASIN_WALL, GROUND_Z, BASIN_HEIGHT);
    obj.building(
        BASIN_WALL,
        0.0,
        DISTRICT_X0 - BASIN_WALL,
        BASIN_WALL,
        BASIN_HEIGHT,
    );
    obj.building(
        BASIN_WALL,
        GROUND_Z - BASIN_WALL,
        DISTRICT_X0 - BASIN_WALL,
        BASIN_WALL,
        BASIN_HEIGHT,
    );

    let block_x = (GROUND_X - DISTRICT_X0 - STREET * (BLOCKS as f64 + 1.0)) / BLOCKS as f64;
    let block_z = (GROUND_Z - STREET * (BLOCKS as f64 + 1.0)) / BLOCKS as f64;
    let mut buildings = 0;
    for bx in 0..BLOCKS {
        for bz in 0..BLOCKS {
            let x0 = DISTRICT_X0 + STREET + bx as f64 * (block_x + STREET);
            let z0 = STREET + bz as f64 * (block_z + STREET);
            // Split the block into a 2 × 1, 2 × 2 or 3 × 2 arrangement of lots.
            let (nx, nz) = [(2, 1), (2, 2), (3, 2), (1, 2)][(rng.next_u64() % 4) as usize];
            let (lot_x, lot_z) = (block_x / nx as f64, block_z / nz as f64);
            for i in 0..nx {
                for k in 0..nz {
                    let width = rng.stepped(0.55 * lot_x, 0.9 * lot_x, 0.5);
                    let depth = rng.stepped(0.55 * lot_z, 0.9 * lot_z, 0.5);
                    let height = rng.stepped(6.0, 36.0, STOREY);
                    let lx = x0 + i as f64 * lot_x + rng.stepped(0.0, lot_x - width, 0.5);
                    let lz = z0 + k as f64 * lot_z + rng.stepped(0.0, lot_z - depth, 0.5);
                    buildings += 1;
                    writeln!(obj.text, "g building_{buildings:03}").unwrap();
                    obj.building(lx, lz, width, depth, height);
                }
            }
        }
    }
    if let Err(error) = std::fs::write(&args[2], &obj.text) {
        eprintln!("error: writing {}: {error}", args[2]);
        std::process::exit(1);
    }
    eprintln!(
        "wrote {}: {buildings} buildings, {} vertices, {} triangles",
        args[2], obj.vertices, obj.triangles
    );
}
