//! Unit tests of the writer's text and its input checks; tests/collada.rs runs real readers and
//! validators on the files.

use super::*;

fn options() -> ColladaOptions {
    ColladaOptions::with_timestamp("2026-01-31T12:00:00Z")
}

fn triangle() -> SurfaceMesh {
    SurfaceMesh {
        positions: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.25]],
        normals: vec![[0.0, 0.0, 1.0]; 3],
        triangles: vec![[0, 1, 2]],
    }
}

fn document(
    water: Option<&SurfaceMesh>,
    model: Option<&SurfaceMesh>,
    o: &ColladaOptions,
) -> String {
    let mut bytes = Vec::new();
    write_collada(&mut bytes, water, model, o).unwrap();
    String::from_utf8(bytes).unwrap()
}

#[test]
fn floats_read_back_exactly() {
    // Shortest round-trip text: parsing it as f32 must give the same bits, including values
    // with long expansions, tiny and huge magnitudes and negative zero.
    let values = [
        0.1f32,
        -0.0,
        1.0 / 3.0,
        1e-30,
        3.4e38,
        -123456.79,
        16777217.0,
        f32::MIN_POSITIVE,
        1e-45,
    ];
    let mesh = SurfaceMesh {
        positions: vec![
            [values[0], values[1], values[2]],
            [values[3], values[4], values[5]],
            [values[6], values[7], values[8]],
        ],
        normals: vec![[0.0, 0.0, 1.0]; 3],
        triangles: vec![[0, 1, 2]],
    };
    let text = document(Some(&mesh), None, &options());
    let start = text.find("water-positions-array\" count=\"9\">\n").unwrap();
    let body = &text[start..];
    let body = &body[body.find('\n').unwrap() + 1..body.find("</float_array>").unwrap()];
    let parsed: Vec<f32> = body
        .split_whitespace()
        .map(|t| t.parse().unwrap())
        .collect();
    assert_eq!(parsed.len(), 9);
    for (read, written) in parsed.iter().zip(values) {
        assert_eq!(
            read.to_bits(),
            written.to_bits(),
            "{written} read back as {read}"
        );
    }
}

#[test]
fn asset_carries_tool_dates_unit_and_up_axis() {
    let mut o = options();
    o.modified = "2026-02-01T08:30:00+01:00".into();
    o.up_axis = UpAxis::YUp;
    let text = document(Some(&triangle()), None, &o);
    for needle in [
        "<COLLADA xmlns=\"http://www.collada.org/2005/11/COLLADASchema\" version=\"1.4.1\">",
        concat!(
            "<authoring_tool>floodsph ",
            env!("CARGO_PKG_VERSION"),
            "</authoring_tool>"
        ),
        "<created>2026-01-31T12:00:00Z</created>",
        "<modified>2026-02-01T08:30:00+01:00</modified>",
        "<unit name=\"meter\" meter=\"1\"/>",
        "<up_axis>Y_UP</up_axis>",
        "<transparent opaque=\"A_ONE\"><color>1.0 1.0 1.0 1.0</color></transparent>",
        "<transparency><float>0.6</float></transparency>",
    ] {
        assert!(text.contains(needle), "missing {needle}");
    }
}

#[test]
fn y_up_rotates_positions_and_normals() {
    let mut o = options();
    o.up_axis = UpAxis::YUp;
    let mut mesh = triangle();
    mesh.normals = vec![[0.0, 0.6, 0.8]; 3];
    let text = document(Some(&mesh), None, &o);
    // (x, y, z) -> (x, z, -y): the third position (0, 1, 0.25) becomes (0, 0.25, -1).
    assert!(
        text.contains("1.0 0.0 -0.0\n0.0 0.25 -1.0\n</float_array>"),
        "{text}"
    );
    assert!(text.contains("0.0 0.8 -0.6\n</float_array>"));
    assert_eq!(UpAxis::YUp.from_world([1.0, 2.0, 3.0]), [1.0, 3.0, -2.0]);
    assert_eq!(UpAxis::ZUp.from_world([1.0, 2.0, 3.0]), [1.0, 2.0, 3.0]);
}

#[test]
fn empty_water_leaves_only_the_model() {
    let empty = SurfaceMesh::default();
    let text = document(Some(&empty), Some(&triangle()), &options());
    assert!(!text.contains("water"), "{text}");
    assert_eq!(text.matches("<geometry ").count(), 1);
    assert_eq!(text.matches("<node ").count(), 1);
    assert!(text.contains("<lambert>"));
    // The model's default look is opaque: no transparency elements at all.
    assert!(!text.contains("transparen"));
}

#[test]
fn same_inputs_same_bytes() {
    let (water, model) = (triangle(), triangle());
    let a = document(Some(&water), Some(&model), &options());
    let b = document(Some(&water), Some(&model), &options());
    assert_eq!(a, b);
}

#[test]
fn nothing_to_export_is_an_error() {
    let empty = SurfaceMesh::default();
    let error = write_collada(Vec::new(), Some(&empty), None, &options()).unwrap_err();
    assert!(matches!(error, ColladaError::NothingToExport));
    assert_eq!(error.exit_kind(), ExitKind::BadInput);
}

#[test]
fn bad_inputs_give_one_line_errors_and_no_bytes() {
    let mut out_of_range = triangle();
    out_of_range.triangles.push([0, 2, 7]);
    let mut nan = triangle();
    nan.positions[1][2] = f32::NAN;
    let mut bad_normal = triangle();
    bad_normal.normals[2][0] = f32::INFINITY;
    let mut short_normals = triangle();
    short_normals.normals.pop();
    let cases: [(SurfaceMesh, &str); 4] = [
        (out_of_range, "water mesh: triangle 1 refers to vertex 7, but the mesh has 3 vertices"),
        (nan, "water mesh: vertex 1 has a non-finite position (NaN or infinite); expected finite coordinates"),
        (bad_normal, "water mesh: vertex 2 has a non-finite normal"),
        (short_normals, "water mesh: 2 normals for 3 positions; expected one normal per vertex"),
    ];
    for (mesh, message) in cases {
        let mut out = Vec::new();
        let error =
            write_collada(&mut out, Some(&mesh), Some(&triangle()), &options()).unwrap_err();
        assert!(error.to_string().starts_with(message), "{error}");
        assert!(!error.to_string().contains('\n'));
        assert_eq!(error.exit_kind(), ExitKind::BadInput);
        assert!(out.is_empty(), "partial output for: {message}");
    }
    let mut model = triangle();
    model.triangles[0] = [3, 0, 1];
    let error = write_collada(Vec::new(), None, Some(&model), &options()).unwrap_err();
    assert!(error
        .to_string()
        .starts_with("model mesh: triangle 0 refers to vertex 3"));
}

#[test]
fn bad_options_are_refused() {
    let mesh = triangle();
    let check = |o: ColladaOptions, message: &str| {
        let error = write_collada(Vec::new(), Some(&mesh), None, &o).unwrap_err();
        assert_eq!(error.to_string(), message);
    };
    let mut o = options();
    o.water_name = "1st water".into();
    check(o, "water name `1st water` is not an XML name; expected an ASCII letter or `_` first, then letters, digits, `_`, `-` or `.`");
    let mut o = options();
    o.created = "yesterday".into();
    check(
        o,
        "created date `yesterday` is not an xs:dateTime; expected e.g. `2026-01-31T12:00:00Z`",
    );
    let mut o = options();
    o.water_look.opacity = 1.5;
    check(o, "water opacity 1.5 is outside [0, 1]");
    let mut o = options();
    o.model_look.diffuse[1] = -0.1;
    check(o, "model colour component -0.1 is outside [0, 1]");
    assert!(is_ncname("water_0042.frame-1"));
    assert!(!is_ncname("a:b") && !is_ncname("") && !is_ncname("-x") && !is_ncname("wäter"));
}

#[test]
fn up_axis_parses_both_spellings() {
    assert_eq!("y".parse::<UpAxis>().unwrap(), UpAxis::YUp);
    assert_eq!("Z_UP".parse::<UpAxis>().unwrap(), UpAxis::ZUp);
    assert_eq!(
        "x".parse::<UpAxis>().unwrap_err().to_string(),
        "up axis `x` is not one of y, z"
    );
}

#[test]
fn write_failures_are_runtime_errors() {
    struct Full;
    impl Write for Full {
        fn write(&mut self, _: &[u8]) -> io::Result<usize> {
            Err(io::Error::new(io::ErrorKind::StorageFull, "disk full"))
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }
    let error = write_collada(Full, Some(&triangle()), None, &options()).unwrap_err();
    assert_eq!(error.exit_kind(), ExitKind::Runtime);
    assert_eq!(
        crate::cli::chain(&error),
        "writing the COLLADA document: disk full"
    );
}

/// A sheet of `cells` × `cells` quads with irregular coordinates (every float a different
/// length of text), big enough for several pieces and batches of the parallel formatter.
fn big_sheet(cells: u32) -> SurfaceMesh {
    let mut mesh = SurfaceMesh::default();
    let row = cells + 1;
    for j in 0..row {
        for i in 0..row {
            let (x, y) = (i as f32 * 0.37, j as f32 * 0.41);
            mesh.positions
                .push([x, y, (x * 1.3).sin() * (y * 0.7).cos()]);
            mesh.normals.push([0.0, (x * 0.1).sin() * 0.01, 1.0]);
        }
    }
    for j in 0..cells {
        for i in 0..cells {
            let a = j * row + i;
            mesh.triangles.push([a, a + 1, a + row + 1]);
            mesh.triangles.push([a, a + row + 1, a + row]);
        }
    }
    mesh
}

#[test]
fn bytes_do_not_depend_on_the_thread_count() {
    // 200 × 200 cells: 40 401 vertices and 80 000 triangles, i.e. 10 and 20 pieces of 4096
    // rows, over two batches of 16 pieces for the triangles.
    let mesh = big_sheet(200);
    let in_pool = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| document(Some(&mesh), Some(&triangle()), &options()))
    };
    let one = in_pool(1);
    assert_eq!(one, in_pool(2));
    assert_eq!(one, in_pool(3));
    // And the pieces join into whole, ordered rows: the last vertex and triangle are where
    // they belong, right before the closing tags.
    let [x, y, z] =
        mesh.positions[mesh.positions.len() - 1].map(|v| zmij::Buffer::new().format(v).to_string());
    let last_vertex = format!("\n{x} {y} {z}\n</float_array>");
    assert!(one.contains(&last_vertex), "{last_vertex}");
    let [a, b, c] = mesh.triangles[mesh.triangles.len() - 1];
    assert!(one.contains(&format!("\n{a} {b} {c}\n</p>")));
    assert_eq!(one.matches('\n').count(), one.lines().count());
}
