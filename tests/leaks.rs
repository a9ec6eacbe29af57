//! A flood against a defective model leaks no particle into its buildings, with every wall
//! model (issue 16): a ground sheet with two buildings standing on it as separate closed shells
//! that overlap (a union of solids, as city models come), with one face in ten wound the wrong
//! way, hit by a dam break. In every frame, no particle lies inside either building (an exact,
//! analytic test of the boxes) or below the ground, beyond the f32 rounding of the frames.

mod common;

use common::{read_frames, Sandbox};
use floodsph::geometry::Vec3;
use floodsph::mesh::generate::box_mesh;
use floodsph::mesh::TriMesh;

const SIMULATE: &str = env!("CARGO_BIN_EXE_simulate");
const PREPROCESS: &str = env!("CARGO_BIN_EXE_preprocess");

/// The buildings: `(min, max)` corners, m.
const BUILDINGS: [([f64; 3], [f64; 3]); 2] = [
    ([1.2, 0.4, 0.0], [1.8, 1.2, 0.5]),
    ([1.6, 0.9, 0.0], [2.2, 1.7, 0.35]),
];

/// The model as OBJ text (Z up): the ground sheet 3 m × 2 m at z = 0 facing up, and the two
/// closed boxes, every tenth face reversed.
fn model_obj() -> String {
    let ground = {
        let slab = box_mesh(Vec3::new(0.0, 0.0, -1.0), Vec3::new(3.0, 2.0, 0.0), 6);
        let top: Vec<[u32; 3]> = slab
            .triangles
            .iter()
            .copied()
            .filter(|t| t.iter().all(|&v| slab.vertices[v as usize].z == 0.0))
            .collect();
        TriMesh {
            vertices: slab.vertices.clone(),
            triangles: top,
        }
    };
    let mut parts = vec![ground];
    for (lo, hi) in BUILDINGS {
        parts.push(box_mesh(Vec3::from(lo), Vec3::from(hi), 3));
    }
    let mut text = String::from("o model\n");
    let (mut base, mut face) = (1, 0);
    for part in &parts {
        for v in &part.vertices {
            text.push_str(&format!("v {} {} {}\n", v.x, v.y, v.z));
        }
        for t in &part.triangles {
            let [a, b, c] = t.map(|i| i as usize + base);
            let (b, c) = if face % 10 == 3 { (c, b) } else { (b, c) };
            text.push_str(&format!("f {a} {b} {c}\n"));
            face += 1;
        }
        base += part.vertices.len();
    }
    text
}

fn scene(method: &str) -> String {
    format!(
        "[simulation]\nduration = 1.2\nfps = 20\nparticle_spacing = 0.05\n\n\
         [domain]\nmin = [-0.5, -0.5, -0.5]\nmax = [3.5, 2.5, 1.5]\n\n\
         [[fluid]]\nmin = [0.0, 0.0, 0.0]\nmax = [0.8, 2.0, 0.5]\n\n\
         [model]\nmesh = \"model.obj\"\nup_axis = \"z\"\nfluid_side = \"outside\"\n\n\
         [collision]\nmethod = \"{method}\"\n"
    )
}

#[test]
fn a_flood_against_flipped_overlapping_buildings_leaks_into_none() {
    let sb = Sandbox::new();
    sb.write("model.obj", model_obj());
    // h = 2 s = 0.1 m: one grid (cell h/2, band h) with the volume map serves every method.
    let args = [
        "model.obj",
        "-q",
        "--up-axis",
        "z",
        "--cell-size",
        "0.05",
        "--band",
        "0.1",
        "--support-radius",
        "0.1",
        "--fluid-side",
        "outside",
        "-o",
        "model.grid",
    ];
    sb.run(PREPROCESS, &args, None).ok();
    // Tolerance: the f32 rounding of a stored position (4 ulp of its largest coordinate).
    let tolerance = 4.0 * f32::EPSILON as f64 * 3.5;
    for method in ["distance", "intersection", "volume-map"] {
        let name = format!("{method}.toml");
        sb.write(&name, scene(method));
        sb.run(
            SIMULATE,
            &[&name, "--grid", "model.grid", "-o", method, "-q"],
            None,
        )
        .ok();
        let frames = read_frames(&sb.path(method));
        assert_eq!(frames.len(), 25, "{method}: frames");
        let mut reached = false;
        for frame in &frames {
            for p in &frame.position {
                let p = p.map(|c| c as f64);
                let depth_in = |(lo, hi): &([f64; 3], [f64; 3])| {
                    (0..3)
                        .map(|k| (p[k] - lo[k]).min(hi[k] - p[k]))
                        .fold(f64::INFINITY, f64::min)
                };
                for b in &BUILDINGS {
                    assert!(
                        depth_in(b) <= tolerance,
                        "{method}, frame {}: a particle at {p:?} inside a building",
                        frame.frame
                    );
                    reached |= depth_in(b) > -0.15;
                }
                let on_ground = (0.0..=3.0).contains(&p[0]) && (0.0..=2.0).contains(&p[1]);
                assert!(
                    !on_ground || p[2] >= -tolerance,
                    "{method}, frame {}: a particle at {p:?} below the ground",
                    frame.frame
                );
            }
        }
        // The test means something only if the water reaches the buildings.
        assert!(
            reached,
            "{method}: the water never came within 0.15 m of a building"
        );
    }
}
