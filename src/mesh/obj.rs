//! Reading a Wavefront OBJ file into a [`LoadedMesh`] in the Z-up world.
//!
//! tobj parses (all objects and groups merged, polygons fan-triangulated, points and lines
//! ignored, materials ignored: a missing `.mtl` is not an error). Y-up files (the OBJ
//! convention, Blender's default export) are rotated into the Z-up world by
//! (x, y, z)_obj → (x, −z, y), a proper rotation, so windings and outward normals are kept.
//!
//! Objects: tobj treats `o` and `g` alike: each starts a new model named by the rest of its
//! line (trimmed; `g a b` is one model `a b`, and `o city` followed by `g ground` names the
//! faces `ground`), a `usemtl` change may split a model into two of the same name, and faces
//! above any `o`/`g` (or under an empty one) get tobj's placeholder `unnamed_object`. Models of
//! the same name are one object here, and the placeholder becomes the file stem, so a file
//! without names is one object named after the file.
//!
//! Lines: tobj reports no line numbers. A cheap scan of the text maps every triangle to the line
//! of its statement: tobj makes `k − 2` triangles, fanned from the first corner, of every `f`
//! statement with `k ≥ 3` corners, and (a tobj quirk) of every `l` statement with as many, in
//! file order; shorter statements make none. When tobj fails, or a coordinate is NaN or
//! infinite, the same kind of scan finds the offending line for the message.

use super::load::{check_scale, file_stem, finish, to_world, LoadedMesh, RawMesh, SourceUnit};
use super::MeshError;
use crate::geometry::Vec3;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// Which axis of the file points up.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum UpAxis {
    /// Y up (the OBJ convention): rotated into the Z-up world.
    #[default]
    Y,
    /// Z up: taken as is.
    Z,
}

impl FromStr for UpAxis {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "y" => Ok(UpAxis::Y),
            "z" => Ok(UpAxis::Z),
            other => Err(format!("`{other}` is not an up axis (expected `y` or `z`)")),
        }
    }
}

impl std::fmt::Display for UpAxis {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            UpAxis::Y => "y",
            UpAxis::Z => "z",
        })
    }
}

/// How to map the file into the world.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct ObjOptions {
    /// Metres per file unit (applied before the rotation).
    pub scale: f64,
    pub up_axis: UpAxis,
}

impl Default for ObjOptions {
    fn default() -> Self {
        ObjOptions {
            scale: 1.0,
            up_axis: UpAxis::Y,
        }
    }
}

/// Reads an OBJ file (see the module doc for what is done to it).
pub fn load_obj(path: impl AsRef<Path>, options: &ObjOptions) -> Result<LoadedMesh, MeshError> {
    let path = path.as_ref();
    let owned = || path.to_path_buf();
    check_scale(path, options)?;
    let bytes = std::fs::read(path).map_err(|source| MeshError::Read {
        path: owned(),
        source,
    })?;
    let text = std::str::from_utf8(&bytes).map_err(|e| MeshError::NotText {
        path: owned(),
        offset: e.valid_up_to(),
    })?;
    // Field by field: other tobj features add fields that must keep their defaults.
    #[allow(clippy::field_reassign_with_default)]
    let load_options = {
        let mut o = tobj::LoadOptions::default();
        o.triangulate = true;
        o.single_index = true;
        o.ignore_points = true;
        o.ignore_lines = true;
        o
    };
    let (models, _materials) = tobj::load_obj_buf(
        &mut std::io::Cursor::new(text.as_bytes()),
        &load_options,
        // Materials are irrelevant to the geometry; never read them.
        |_| Err(tobj::LoadError::GenericFailure),
    )
    .map_err(|e| syntax_error(path, text, e))?;

    let stem = file_stem(path);
    let mut raw = RawMesh::default();
    for model in &models {
        let base = raw.vertices.len() as u32;
        let mesh = &model.mesh;
        for p in mesh.positions.chunks_exact(3) {
            raw.vertices
                .push(to_world(Vec3::new(p[0], p[1], p[2]), options));
        }
        let name = if model.name == "unnamed_object" {
            stem.as_str()
        } else {
            model.name.as_str()
        };
        let object = raw.object(name);
        for t in mesh.indices.chunks_exact(3) {
            raw.triangles.push([base + t[0], base + t[1], base + t[2]]);
            raw.face_object.push(object);
        }
    }
    if raw
        .vertices
        .iter()
        .any(|v| !v.iter().all(|c| c.is_finite()))
    {
        let line = first_line(text, |words| {
            words.first() == Some(&"v")
                && words[1..words.len().min(4)]
                    .iter()
                    .any(|w| w.parse::<f64>().is_ok_and(|x| !x.is_finite()))
        });
        return Err(match line {
            Some(line) => MeshError::Syntax {
                path: owned(),
                line,
                what: "vertex coordinate is not finite (expected a finite number)".into(),
            },
            None => MeshError::Invalid {
                path: owned(),
                what: format!(
                    "a vertex coordinate overflows after scaling by {} (expected finite numbers)",
                    options.scale
                ),
            },
        });
    }
    raw.face_source = triangle_lines(text);
    if raw.face_source.len() != raw.triangles.len() {
        // The scan disagrees with tobj (a construct it treats otherwise): lines unknown, rather
        // than wrong.
        raw.face_source = vec![0; raw.triangles.len()];
    }
    finish(path, raw, SourceUnit::Line)
}

/// The 1-based line of each triangle tobj makes, in its order (see the module doc).
fn triangle_lines(text: &str) -> Vec<u32> {
    let mut lines = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        if matches!(words.next(), Some("f") | Some("l")) {
            let corners = words.count();
            let line = u32::try_from(n + 1).unwrap_or(u32::MAX);
            lines.extend(std::iter::repeat_n(line, corners.saturating_sub(2)));
        }
    }
    lines
}

/// The 1-based number of the first line whose whitespace-split words satisfy `bad`.
fn first_line(text: &str, mut bad: impl FnMut(&[&str]) -> bool) -> Option<usize> {
    let mut words = Vec::new();
    for (n, line) in text.lines().enumerate() {
        words.clear();
        words.extend(line.split_whitespace());
        if bad(&words) {
            return Some(n + 1);
        }
    }
    None
}

/// Turns a tobj failure into an error naming the line, found by re-scanning the text.
fn syntax_error(path: &Path, text: &str, error: tobj::LoadError) -> MeshError {
    use tobj::LoadError::*;
    let path: PathBuf = path.to_path_buf();
    let not_float = |w: &&str| w.parse::<f64>().is_err();
    let (line, what) = match error {
        PositionParseError | ScalingByZeroError | ColorParseError => (
            first_line(text, |w| {
                w.first() == Some(&"v")
                    && (w.len() < 4
                        || w[1..].iter().any(not_float)
                        || w.len() == 5 && w[4].parse::<f64>() == Ok(0.0)
                        || w.len() == 6
                        || w.len() > 7)
            }),
            "expected `v x y z` with 3 numbers (optionally w, or r g b)",
        ),
        NormalParseError => (
            first_line(text, |w| {
                w.first() == Some(&"vn") && (w.len() < 4 || w[1..4].iter().any(not_float))
            }),
            "expected `vn x y z` with 3 numbers",
        ),
        TexcoordParseError => (
            first_line(text, |w| {
                w.first() == Some(&"vt") && (w.len() < 3 || w[1..3].iter().any(not_float))
            }),
            "expected `vt u v` with 2 numbers",
        ),
        FaceParseError
        | FaceVertexOutOfBounds
        | FaceTexCoordOutOfBounds
        | FaceNormalOutOfBounds
        | InvalidPolygon => {
            let mut counts = [0usize; 3];
            let line = first_line(text, |w| match w.first() {
                Some(&"v") => {
                    counts[0] += 1;
                    false
                }
                Some(&"vt") => {
                    counts[1] += 1;
                    false
                }
                Some(&"vn") => {
                    counts[2] += 1;
                    false
                }
                Some(&"f") => w[1..].iter().any(|corner| !valid_corner(corner, &counts)),
                _ => false,
            });
            (
                line,
                "face refers to a vertex that does not exist (expected 1-based indices of vertices defined above, or negative relative ones)",
            )
        }
        _ => (None, "not a valid OBJ file"),
    };
    match line {
        Some(line) => MeshError::Syntax {
            path,
            line,
            what: what.to_string(),
        },
        None => MeshError::Invalid {
            path,
            what: format!("{what} ({error})"),
        },
    }
}

/// Whether a face corner `v`, `v/vt`, `v//vn` or `v/vt/vn` refers to existing elements.
fn valid_corner(corner: &str, counts: &[usize; 3]) -> bool {
    let parts: Vec<&str> = corner.split('/').collect();
    if parts.len() > 3 || parts[0].is_empty() {
        return false;
    }
    parts.iter().zip(counts).all(|(part, &count)| {
        part.is_empty()
            || part.parse::<i64>().is_ok_and(|i| {
                (i > 0 && i as usize <= count) || (i < 0 && i.unsigned_abs() as usize <= count)
            })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        path
    }

    #[test]
    fn quad_is_triangulated_and_y_up_rotated() {
        let dir = tempfile::tempdir().unwrap();
        let path = write(
            dir.path(),
            "q.obj",
            "mtllib missing.mtl\no a\nv 0 0 0\nv 1 0 0\nv 1 0 -1\nv 0 0 -1\nusemtl x\nf 1 2 3 4\n",
        );
        let loaded = load_obj(&path, &ObjOptions::default()).unwrap();
        assert_eq!(loaded.mesh.triangles.len(), 2);
        // (1, 0, -1)_obj -> (1, 1, 0)_world: the OBJ's y=0 floor is the world's z=0 floor.
        assert!(loaded
            .mesh
            .vertices
            .iter()
            .any(|v| (v - Vec3::new(1.0, 1.0, 0.0)).norm() == 0.0));
        // Counter-clockwise seen from +y_obj, i.e. from +z_world: the normal points up.
        let [a, b, c] = loaded.mesh.triangle(crate::geometry::FaceId(0));
        assert!((b - a).cross(&(c - a)).z > 0.0);
    }

    #[test]
    fn objects_and_lines_follow_tobj() {
        let dir = tempfile::tempdir().unwrap();
        let path = write(
            dir.path(),
            "t.obj",
            "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nf 1 2 3 4\no roof\nf 1 2 2\nl 1 3 5\ng\nf 1 5 2\n",
        );
        let loaded = load_obj(&path, &ObjOptions::default()).unwrap();
        // The quad fans into two triangles of line 6; the degenerate face of line 8 is dropped;
        // tobj makes a triangle of the 3-corner `l` of line 9; the empty `g` is the file stem.
        assert_eq!(loaded.face_source, vec![6, 6, 9, 11]);
        assert_eq!(loaded.degenerate_skipped, 1);
        assert_eq!(loaded.objects, vec!["t".to_string(), "roof".to_string()]);
        assert_eq!(loaded.face_object, vec![0, 0, 1, 0]);
        assert_eq!(loaded.source_unit, SourceUnit::Line);
        assert_eq!(loaded.object_of(crate::geometry::FaceId(2)), "roof");
        assert_eq!(
            loaded.source_of(crate::geometry::FaceId(3)).to_string(),
            "line 11"
        );
    }

    #[test]
    fn errors_name_the_line() {
        let dir = tempfile::tempdir().unwrap();
        let nan = write(
            dir.path(),
            "n.obj",
            "v 0 0 0\nv 1 0 0\nv 0 nan 0\nf 1 2 3\n",
        );
        let e = load_obj(&nan, &ObjOptions::default()).unwrap_err();
        assert!(e.to_string().contains("line 3"), "{e}");
        let bad = write(
            dir.path(),
            "b.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 9\n",
        );
        let e = load_obj(&bad, &ObjOptions::default()).unwrap_err();
        assert!(e.to_string().contains("line 5"), "{e}");
        let text = write(dir.path(), "t.obj", "v 0 0 x\n");
        let e = load_obj(&text, &ObjOptions::default()).unwrap_err();
        assert!(e.to_string().contains("line 1"), "{e}");
        let empty = write(dir.path(), "e.obj", "# nothing\n");
        let e = load_obj(&empty, &ObjOptions::default()).unwrap_err();
        assert!(e.to_string().contains("no triangles"), "{e}");
        assert_eq!("Z".parse::<UpAxis>(), Ok(UpAxis::Z));
        assert_eq!(serde_json::from_str::<UpAxis>("\"y\"").unwrap(), UpAxis::Y);
        assert!(serde_json::from_str::<UpAxis>("\"x\"").is_err());
        assert!("x".parse::<UpAxis>().is_err());
    }
}
