//! The streaming COLLADA emitter: validated meshes in, document bytes out, written as they are
//! formatted (markup between two arrays in one write, number arrays in pieces formatted in
//! parallel).
//!
//! Element order follows the 1.4.1 schema (`asset`, libraries, `scene`; inside `<asset>`:
//! contributor, created, modified, unit, up_axis; inside `<blinn>`/`<lambert>`: diffuse,
//! specular, shininess, transparent, transparency). Ids are `<role>-<part>` so they are unique
//! and start with a letter; names are the user's (checked NCNames, nothing to escape).

use super::{ColladaOptions, Look, MeshRole};
use crate::surface_mesh::SurfaceMesh;
use rayon::prelude::*;
use std::io::{self, Write};

/// One mesh to write and how to call and shade it.
pub(super) struct Object<'a> {
    pub role: MeshRole,
    pub name: &'a str,
    pub mesh: &'a SurfaceMesh,
    pub look: Look,
}

/// Rows (vertices or triangles) per piece formatted by one rayon task: ~120 KB of text.
const PIECE_ROWS: usize = 4096;

/// Pieces formatted in parallel before they are written, in order: bounds the scratch memory
/// to about 16 × 120 KB whatever the mesh size.
const PIECES_PER_BATCH: usize = 16;

/// Bytes being formatted, with fast number formatting.
#[derive(Default)]
struct Text {
    bytes: Vec<u8>,
    floats: zmij::Buffer,
    integers: itoa::Buffer,
}

impl Text {
    #[inline]
    fn text(&mut self, text: &str) {
        self.bytes.extend_from_slice(text.as_bytes());
    }

    /// Shortest text that reads back as exactly `value` (finite: checked by the caller).
    #[inline]
    fn float(&mut self, value: f32) {
        let text = self.floats.format_finite(value);
        self.bytes.extend_from_slice(text.as_bytes());
    }

    #[inline]
    fn integer(&mut self, value: impl itoa::Integer) {
        let text = self.integers.format(value);
        self.bytes.extend_from_slice(text.as_bytes());
    }

    /// Three floats separated by spaces, then a newline.
    #[inline]
    fn float_row(&mut self, [a, b, c]: [f32; 3]) {
        self.float(a);
        self.bytes.push(b' ');
        self.float(b);
        self.bytes.push(b' ');
        self.float(c);
        self.bytes.push(b'\n');
    }

    /// Three indices separated by spaces, then a newline.
    #[inline]
    fn index_row(&mut self, [a, b, c]: [u32; 3]) {
        self.integer(a);
        self.bytes.push(b' ');
        self.integer(b);
        self.bytes.push(b' ');
        self.integer(c);
        self.bytes.push(b'\n');
    }
}

/// The output: markup accumulates in `text` (a few KiB at most) and goes out before each array
/// and at the end; the numbers of the big arrays are formatted in parallel pieces
/// (see [`Sink::rows`]).
struct Sink<W: Write> {
    out: W,
    text: Text,
    /// Scratch for [`Sink::rows`], reused across arrays.
    pieces: Vec<Text>,
}

impl<W: Write> Sink<W> {
    fn new(out: W) -> Self {
        Sink {
            out,
            text: Text::default(),
            pieces: Vec::new(),
        }
    }

    fn text(&mut self, text: &str) {
        self.text.text(text);
    }

    fn float(&mut self, value: f32) {
        self.text.float(value);
    }

    fn integer(&mut self, value: impl itoa::Integer) {
        self.text.integer(value);
    }

    /// Writes one line per row. Pieces of [`PIECE_ROWS`] rows are formatted by rayon tasks,
    /// a batch of [`PIECES_PER_BATCH`] at a time, and written in row order: the bytes are the
    /// same whatever the thread count, and the scratch memory stays bounded.
    fn rows<T: Sync>(
        &mut self,
        rows: &[T],
        format: impl Fn(&mut Text, &T) + Sync,
    ) -> io::Result<()> {
        self.out.write_all(&self.text.bytes)?;
        self.text.bytes.clear();
        if self.pieces.len() < PIECES_PER_BATCH {
            self.pieces.resize_with(PIECES_PER_BATCH, Text::default);
        }
        for batch in rows.chunks(PIECE_ROWS * PIECES_PER_BATCH) {
            self.pieces
                .par_iter_mut()
                .zip(batch.par_chunks(PIECE_ROWS))
                .for_each(|(piece, piece_rows)| {
                    piece.bytes.clear();
                    for row in piece_rows {
                        format(piece, row);
                    }
                });
            for piece in &self.pieces[..batch.len().div_ceil(PIECE_ROWS)] {
                self.out.write_all(&piece.bytes)?;
            }
        }
        Ok(())
    }

    fn finish(mut self) -> io::Result<()> {
        self.out.write_all(&self.text.bytes)?;
        self.text.bytes.clear();
        self.out.flush()
    }
}

/// Writes the whole document; the inputs were validated (finite, indices in range, non-empty).
pub(super) fn write_document<W: Write>(
    out: W,
    objects: &[Object<'_>],
    options: &ColladaOptions,
) -> io::Result<()> {
    let mut sink = Sink::new(out);
    write_asset(&mut sink, options);
    write_effects(&mut sink, objects);
    write_materials(&mut sink, objects);
    sink.text("  <library_geometries>\n");
    for object in objects {
        write_geometry(&mut sink, object, options)?;
    }
    sink.text("  </library_geometries>\n");
    write_visual_scene(&mut sink, objects);
    sink.text("  <scene>\n    <instance_visual_scene url=\"#scene\"/>\n  </scene>\n</COLLADA>\n");
    sink.finish()
}

fn write_asset<W: Write>(sink: &mut Sink<W>, options: &ColladaOptions) {
    sink.text(concat!(
        "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n",
        "<COLLADA xmlns=\"http://www.collada.org/2005/11/COLLADASchema\" version=\"1.4.1\">\n",
        "  <asset>\n",
        "    <contributor>\n",
        "      <authoring_tool>floodsph ",
        env!("CARGO_PKG_VERSION"),
        "</authoring_tool>\n",
        "    </contributor>\n",
        "    <created>"
    ));
    sink.text(&options.created);
    sink.text("</created>\n    <modified>");
    sink.text(&options.modified);
    sink.text("</modified>\n    <unit name=\"meter\" meter=\"1\"/>\n    <up_axis>");
    sink.text(options.up_axis.as_collada());
    sink.text("</up_axis>\n  </asset>\n");
}

/// `<color>` text: RGB and alpha.
fn color<W: Write>(sink: &mut Sink<W>, [r, g, b]: [f32; 3], alpha: f32) {
    sink.text("<color>");
    for (i, value) in [r, g, b, alpha].into_iter().enumerate() {
        if i > 0 {
            sink.text(" ");
        }
        sink.float(value);
    }
    sink.text("</color>");
}

fn write_effects<W: Write>(sink: &mut Sink<W>, objects: &[Object<'_>]) {
    sink.text("  <library_effects>\n");
    for object in objects {
        let id = object.role.id();
        // Water is glossy (blinn highlights show the waves); the model is matte.
        let shader = match object.role {
            MeshRole::Water => "blinn",
            MeshRole::Model => "lambert",
        };
        sink.text("    <effect id=\"");
        sink.text(id);
        sink.text("-effect\" name=\"");
        sink.text(object.name);
        sink.text("\">\n      <profile_COMMON>\n        <technique sid=\"common\">\n          <");
        sink.text(shader);
        sink.text(">\n            <diffuse>");
        color(sink, object.look.diffuse, 1.0);
        sink.text("</diffuse>\n");
        if object.role == MeshRole::Water {
            sink.text("            <specular>");
            color(sink, [0.5, 0.5, 0.5], 1.0);
            sink.text("</specular>\n            <shininess><float>50</float></shininess>\n");
        }
        if object.look.opacity < 1.0 {
            // opaque="A_ONE": opacity = alpha of <transparent> × <transparency> (1.4.1 §8,
            // "Determining Transparency"); alpha 1 leaves the opacity to <transparency> alone.
            sink.text("            <transparent opaque=\"A_ONE\">");
            color(sink, [1.0, 1.0, 1.0], 1.0);
            sink.text("</transparent>\n            <transparency><float>");
            sink.float(object.look.opacity);
            sink.text("</float></transparency>\n");
        }
        sink.text("          </");
        sink.text(shader);
        sink.text(">\n        </technique>\n      </profile_COMMON>\n    </effect>\n");
    }
    sink.text("  </library_effects>\n");
}

fn write_materials<W: Write>(sink: &mut Sink<W>, objects: &[Object<'_>]) {
    sink.text("  <library_materials>\n");
    for object in objects {
        let id = object.role.id();
        sink.text("    <material id=\"");
        sink.text(id);
        sink.text("-material\" name=\"");
        sink.text(object.name);
        sink.text("\">\n      <instance_effect url=\"#");
        sink.text(id);
        sink.text("-effect\"/>\n    </material>\n");
    }
    sink.text("  </library_materials>\n");
}

fn write_geometry<W: Write>(
    sink: &mut Sink<W>,
    object: &Object<'_>,
    options: &ColladaOptions,
) -> io::Result<()> {
    let id = object.role.id();
    let mesh = object.mesh;
    sink.text("    <geometry id=\"");
    sink.text(id);
    sink.text("-mesh\" name=\"");
    sink.text(object.name);
    sink.text("\">\n      <mesh>\n");
    for (part, values) in [("positions", &mesh.positions), ("normals", &mesh.normals)] {
        sink.text("        <source id=\"");
        sink.text(id);
        sink.text("-");
        sink.text(part);
        sink.text("\">\n          <float_array id=\"");
        sink.text(id);
        sink.text("-");
        sink.text(part);
        sink.text("-array\" count=\"");
        sink.integer(values.len() as u64 * 3);
        sink.text("\">\n");
        let up_axis = options.up_axis;
        sink.rows(values, |text, &value| {
            text.float_row(up_axis.from_world(value))
        })?;
        sink.text("</float_array>\n          <technique_common>\n            <accessor source=\"#");
        sink.text(id);
        sink.text("-");
        sink.text(part);
        sink.text("-array\" count=\"");
        sink.integer(values.len() as u64);
        sink.text(concat!(
            "\" stride=\"3\">\n",
            "              <param name=\"X\" type=\"float\"/>\n",
            "              <param name=\"Y\" type=\"float\"/>\n",
            "              <param name=\"Z\" type=\"float\"/>\n",
            "            </accessor>\n",
            "          </technique_common>\n",
            "        </source>\n"
        ));
    }
    sink.text("        <vertices id=\"");
    sink.text(id);
    sink.text("-vertices\">\n          <input semantic=\"POSITION\" source=\"#");
    sink.text(id);
    sink.text("-positions\"/>\n        </vertices>\n        <triangles material=\"");
    sink.text(id);
    sink.text("-surface\" count=\"");
    sink.integer(mesh.triangles.len() as u64);
    sink.text("\">\n          <input semantic=\"VERTEX\" source=\"#");
    sink.text(id);
    sink.text("-vertices\" offset=\"0\"/>\n          <input semantic=\"NORMAL\" source=\"#");
    sink.text(id);
    sink.text("-normals\" offset=\"0\"/>\n          <p>");
    sink.rows(&mesh.triangles, |text, &corners| text.index_row(corners))?;
    sink.text("</p>\n        </triangles>\n      </mesh>\n    </geometry>\n");
    Ok(())
}

fn write_visual_scene<W: Write>(sink: &mut Sink<W>, objects: &[Object<'_>]) {
    sink.text("  <library_visual_scenes>\n    <visual_scene id=\"scene\" name=\"floodsph\">\n");
    for object in objects {
        let id = object.role.id();
        sink.text("      <node id=\"");
        sink.text(id);
        sink.text("-node\" name=\"");
        sink.text(object.name);
        sink.text("\" type=\"NODE\">\n        <instance_geometry url=\"#");
        sink.text(id);
        sink.text("-mesh\">\n          <bind_material>\n            <technique_common>\n");
        sink.text("              <instance_material symbol=\"");
        sink.text(id);
        sink.text("-surface\" target=\"#");
        sink.text(id);
        sink.text("-material\"/>\n            </technique_common>\n");
        sink.text("          </bind_material>\n        </instance_geometry>\n      </node>\n");
    }
    sink.text("    </visual_scene>\n  </library_visual_scenes>\n");
}
