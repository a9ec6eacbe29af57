//! Reading STL files (binary or ASCII) into a [`LoadedMesh`] in the Z-up world.
//!
//! Why it exists: city and building models often come from CAD or photogrammetry tools that
//! export STL. stl_io decodes the facets; this module decides the flavour, names the objects and
//! says where a malformed file is wrong.
//!
//! - Binary or ASCII is decided by the size, not by the header: a file of exactly
//!   84 + 50·n bytes, n being the facet count at byte 80, is binary even when its 80-byte header
//!   starts with `solid` (many exporters write that; stl_io alone would then try ASCII and fail).
//!   Otherwise a file starting with `solid` is ASCII; anything else is refused with the sizes.
//! - ASCII files may hold several `solid NAME … endsolid` blocks: each is an object named
//!   `NAME` (the file stem when unnamed). A binary file is one object named after the file.
//! - Positions: ASCII errors name the line (found by re-reading the failed facet's lines);
//!   binary errors the byte offset and the facet. Per face, [`SourceUnit::Line`] is the line of
//!   its `facet` statement (ASCII) and [`SourceUnit::Triangle`] its facet number (binary).
//! - Coordinates are f32 (the format's precision) widened to f64; the stored facet normals are
//!   ignored (the winding is what counts); the same scale and up axis as OBJ apply (STL has no
//!   convention; `--up-axis z` suits most CAD exports).

use super::load::{check_scale, file_stem, finish, to_world, LoadedMesh, RawMesh, SourceUnit};
use super::{MeshError, ObjOptions};
use crate::geometry::Vec3;
use std::path::Path;

/// Bytes of the binary header: 80 free bytes and the facet count.
const BINARY_HEADER: usize = 84;
/// Bytes of one binary facet: normal, three vertices (12 f32) and a 2-byte attribute.
const BINARY_FACET: usize = 50;

/// Reads an STL file (see the module doc).
pub fn load_stl(path: impl AsRef<Path>, options: &ObjOptions) -> Result<LoadedMesh, MeshError> {
    let path = path.as_ref();
    check_scale(path, options)?;
    let bytes = std::fs::read(path).map_err(|source| MeshError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let at = |at: String, what: String| MeshError::At {
        path: path.to_path_buf(),
        at,
        what,
    };
    let declared = (bytes.len() >= BINARY_HEADER)
        .then(|| u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize);
    let binary_size = declared.map(|n| BINARY_HEADER as u64 + BINARY_FACET as u64 * n as u64);
    if binary_size == Some(bytes.len() as u64) {
        return load_binary(path, bytes, options);
    }
    if bytes.starts_with(b"solid") {
        let text = std::str::from_utf8(&bytes).map_err(|e| {
            at(
                format!("byte {}", e.valid_up_to()),
                "invalid UTF-8 in an ASCII STL file (expected text after `solid`, or a binary \
                 file of 84 + 50 × facets bytes)"
                    .into(),
            )
        })?;
        return load_ascii(path, text, options);
    }
    Err(match (declared, binary_size) {
        (Some(n), Some(size)) => at(
            format!("byte {}", bytes.len().min(size as usize)),
            format!(
                "a binary STL file declaring {n} facets must have 84 + 50 × {n} = {size} bytes, \
                 this one has {} (truncated or not STL; an ASCII STL file starts with `solid`)",
                bytes.len()
            ),
        ),
        _ => at(
            format!("byte {}", bytes.len()),
            format!(
                "not an STL file: {} bytes, expected `solid` (ASCII) or an 84-byte header and \
                 50 bytes per facet (binary)",
                bytes.len()
            ),
        ),
    })
}

fn load_binary(
    path: &Path,
    mut bytes: Vec<u8>,
    options: &ObjOptions,
) -> Result<LoadedMesh, MeshError> {
    // stl_io picks ASCII for a header starting with "solid "; the header is free text, so blank
    // its first byte to make it read the facets as the size says they are.
    if let Some(first) = bytes.first_mut() {
        *first = b' ';
    }
    let mut cursor = std::io::Cursor::new(&bytes[..]);
    let reader = stl_io::create_stl_reader(&mut cursor).map_err(|e| MeshError::At {
        path: path.to_path_buf(),
        at: "byte 0".into(),
        what: format!("cannot read the binary STL header: {e}"),
    })?;
    let mut raw = RawMesh::default();
    let object = raw.object(&file_stem(path));
    for (facet, triangle) in reader.enumerate() {
        let offset = BINARY_HEADER + BINARY_FACET * facet;
        let triangle = triangle.map_err(|e| MeshError::At {
            path: path.to_path_buf(),
            at: format!("byte {offset} (facet {facet})"),
            what: format!("expected 50 bytes of facet data: {e}"),
        })?;
        push_facet(&mut raw, &triangle, options, object, facet as u32).map_err(|what| {
            MeshError::At {
                path: path.to_path_buf(),
                at: format!("byte {} (facet {facet})", offset + 12),
                what,
            }
        })?;
    }
    finish(path, raw, SourceUnit::Triangle)
}

/// Appends a facet's three (unwelded) vertices and its triangle; errors on a non-finite
/// coordinate.
fn push_facet(
    raw: &mut RawMesh,
    triangle: &stl_io::Triangle,
    options: &ObjOptions,
    object: u32,
    source: u32,
) -> Result<(), String> {
    let base = raw.vertices.len() as u32;
    for v in &triangle.vertices {
        let p = Vec3::new(v.0[0] as f64, v.0[1] as f64, v.0[2] as f64);
        let world = to_world(p, options);
        if !world.iter().all(|c| c.is_finite()) {
            return Err(format!(
                "vertex ({}, {}, {}) is not finite after scaling by {} (expected finite numbers)",
                v.0[0], v.0[1], v.0[2], options.scale
            ));
        }
        raw.vertices.push(world);
    }
    raw.triangles.push([base, base + 1, base + 2]);
    raw.face_object.push(object);
    raw.face_source.push(source);
    Ok(())
}

/// One `solid … endsolid` block of an ASCII file: its name and its lines (1-based numbers).
struct Solid<'a> {
    name: &'a str,
    /// Lines after the `solid` line up to and including `endsolid` (or the end of the file).
    lines: Vec<(usize, &'a str)>,
    solid_line: usize,
}

fn load_ascii(path: &Path, text: &str, options: &ObjOptions) -> Result<LoadedMesh, MeshError> {
    let at_line = |line: usize, what: String| MeshError::Syntax {
        path: path.to_path_buf(),
        line,
        what,
    };
    let mut solids: Vec<Solid> = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let words: Vec<&str> = line.split_whitespace().collect();
        let open = solids.last().is_some_and(|s| {
            s.lines
                .last()
                .is_none_or(|(_, l)| l.split_whitespace().next() != Some("endsolid"))
        });
        match (words.first(), open) {
            (None, _) => {}
            (Some(&"solid"), false) => solids.push(Solid {
                name: line.trim_start()["solid".len()..].trim(),
                lines: Vec::new(),
                solid_line: n + 1,
            }),
            (Some(_), true) => {
                if let Some(s) = solids.last_mut() {
                    s.lines.push((n + 1, line));
                }
            }
            (Some(word), false) => {
                return Err(at_line(
                    n + 1,
                    format!("expected `solid NAME` after `endsolid`, found `{word}`"),
                ))
            }
        }
    }
    let stem = file_stem(path);
    let mut raw = RawMesh::default();
    for solid in &solids {
        let name = if solid.name.is_empty() {
            stem.as_str()
        } else {
            solid.name
        };
        let object = raw.object(name);
        // stl_io wants exactly "solid " on the first line; the name is ours already.
        let mut chunk = String::from("solid \n");
        for (_, line) in &solid.lines {
            chunk.push_str(line);
            chunk.push('\n');
        }
        let mut cursor = std::io::Cursor::new(chunk.as_bytes());
        let reader = stl_io::create_stl_reader(&mut cursor)
            .map_err(|e| at_line(solid.solid_line, format!("cannot read the solid: {e}")))?;
        // stl_io skips blank lines: facet k starts at the (7k)-th non-blank line of the block.
        let non_blank: Vec<(usize, &str)> = solid
            .lines
            .iter()
            .copied()
            .filter(|(_, l)| !l.trim().is_empty())
            .collect();
        for (facet, triangle) in reader.enumerate() {
            let first = 7 * facet;
            let triangle = triangle.map_err(|e| {
                let (line, what) = facet_error(&non_blank[first.min(non_blank.len())..]);
                let line = line.unwrap_or_else(|| text.lines().count());
                at_line(line, format!("{what} ({e})"))
            })?;
            let line = non_blank.get(first).map_or(0, |(n, _)| *n) as u32;
            push_facet(&mut raw, &triangle, options, object, line)
                .map_err(|what| at_line(non_blank.get(first + 2).map_or(0, |(n, _)| *n), what))?;
        }
    }
    finish(path, raw, SourceUnit::Line)
}

/// The first line of a facet's statements (from its `facet` line on) that is not what ASCII STL
/// expects there, and what was expected; `None` when the file ends first.
fn facet_error(lines: &[(usize, &str)]) -> (Option<usize>, String) {
    const EXPECTED: [&str; 7] = [
        "facet normal NX NY NZ (or endsolid)",
        "outer loop",
        "vertex X Y Z",
        "vertex X Y Z",
        "vertex X Y Z",
        "endloop",
        "endfacet",
    ];
    let numbers = |w: &[&str]| {
        w.len() == 3
            && w.iter()
                .all(|x| x.parse::<f32>().is_ok_and(|v| v.is_finite()))
    };
    for (k, expected) in EXPECTED.iter().enumerate() {
        let Some((line, text)) = lines.get(k) else {
            return (None, format!("the file ends; expected `{expected}`"));
        };
        let w: Vec<&str> = text.split_whitespace().collect();
        let ok = match k {
            0 => w.len() == 5 && w[0] == "facet" && w[1] == "normal" && numbers(&w[2..]),
            1 => w == ["outer", "loop"],
            2..=4 => w.len() == 4 && w[0] == "vertex" && numbers(&w[1..]),
            5 => w == ["endloop"],
            _ => w == ["endfacet"],
        };
        if !ok {
            return (
                Some(*line),
                format!(
                    "expected `{expected}` with finite numbers, found `{}`",
                    text.trim()
                ),
            );
        }
    }
    (
        lines.first().map(|(n, _)| *n),
        "malformed facet".to_string(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const FACET: &str = "facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\n";

    #[test]
    fn ascii_solids_are_objects_with_facet_lines() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("two.stl");
        let text = format!("solid a\n{FACET}endsolid a\n\nsolid\n\n{FACET}endsolid\n");
        std::fs::write(&path, text).unwrap();
        let options = ObjOptions {
            scale: 1.0,
            up_axis: crate::mesh::UpAxis::Z,
        };
        let loaded = load_stl(&path, &options).unwrap();
        assert_eq!(loaded.objects, vec!["a".to_string(), "two".to_string()]);
        assert_eq!(loaded.face_object, vec![0, 1]);
        // Facet lines: 2 (after `solid a`) and 13 (after `endsolid a`, a blank, `solid`, a blank).
        assert_eq!(loaded.face_source, vec![2, 13]);
        assert_eq!(loaded.source_unit, SourceUnit::Line);
    }

    #[test]
    fn ascii_errors_name_the_line() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.stl");
        let bad = FACET.replace("vertex 1 0 0", "vertex 1 zero 0");
        std::fs::write(&path, format!("solid x\n{FACET}{bad}endsolid x\n")).unwrap();
        let e = load_stl(&path, &ObjOptions::default()).unwrap_err();
        assert!(
            e.to_string().contains("line 12: expected `vertex X Y Z`"),
            "{e}"
        );
        std::fs::write(&path, format!("solid x\n{}", &FACET[..40])).unwrap();
        let e = load_stl(&path, &ObjOptions::default()).unwrap_err();
        assert!(e.to_string().contains("line 4"), "{e}");
        assert!(e.to_string().contains("expected `vertex X Y Z`"), "{e}");
    }
}
