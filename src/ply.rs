//! PLY surface files: the binary little-endian PLY 1.0 that `reconstruct` writes, and a reader for
//! it and the common variants that `export` reads surfaces with.
//!
//! Written: `element vertex N` with `float x y z nx ny nz`, `element face M` with `property list
//! uchar int vertex_indices` (triangles), and a `comment floodsph <version>` line. The writer
//! streams record by record into the atomic file's buffer (no copy of the mesh); `-` is stdout.
//!
//! Read: `ascii`, `binary_little_endian` and `binary_big_endian`; vertex properties in any order
//! and of any scalar type (`x y z` required, `nx ny nz` optional: missing normals are computed as
//! area-weighted face normals); extra properties and extra elements skipped; faces as a list
//! (`vertex_indices` or `vertex_index`) of any integer types, polygons fan-triangulated. Errors
//! are one line: file, header line or element (and line for ascii), what was expected. It does
//! not read texture coordinates, colours or edges (skipped), nor write ascii.

use crate::atomic_file::{is_stdio, AtomicFile};
use crate::cli::{Classify, ExitKind};
use crate::surface_mesh::SurfaceMesh;
use std::fs::File;
use std::io::{self, BufRead, BufReader, Write};
use std::path::Path;

/// Why a PLY file could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum PlyError {
    /// The file could not be opened or read (the source says why).
    #[error("{file}")]
    Io {
        file: String,
        #[source]
        source: io::Error,
    },
    /// The file is not a PLY file we can read: where, and what was expected.
    #[error("{file}: {location}: {message}")]
    Format {
        file: String,
        location: String,
        message: String,
    },
    /// The mesh cannot be written as PLY (too many vertices for `int` indices, normals missing).
    #[error("{file}: {message}")]
    Unwritable { file: String, message: String },
    /// Writing failed (disk full, closed pipe, ...).
    #[error("writing {file}")]
    Write {
        file: String,
        #[source]
        source: io::Error,
    },
}

impl Classify for PlyError {
    fn exit_kind(&self) -> ExitKind {
        match self {
            PlyError::Io { source, .. } => source.exit_kind(),
            PlyError::Format { .. } => ExitKind::BadInput,
            PlyError::Unwritable { .. } | PlyError::Write { .. } => ExitKind::Runtime,
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Writing

/// Writes `mesh` to `path` atomically (or to stdout for `-`).
pub fn write_ply(path: &Path, mesh: &SurfaceMesh) -> Result<(), PlyError> {
    let file = path.display().to_string();
    check_writable(mesh, &file)?;
    let write_error = |source| PlyError::Write {
        file: file.clone(),
        source,
    };
    let mut out = AtomicFile::create(path).map_err(write_error)?;
    write_ply_to(&mut out, mesh).map_err(write_error)?;
    out.commit().map_err(write_error)
}

fn check_writable(mesh: &SurfaceMesh, file: &str) -> Result<(), PlyError> {
    let unwritable = |message: String| PlyError::Unwritable {
        file: file.to_string(),
        message,
    };
    if mesh.normals.len() != mesh.positions.len() {
        return Err(unwritable(format!(
            "mesh has {} normals for {} vertices",
            mesh.normals.len(),
            mesh.positions.len()
        )));
    }
    if mesh.positions.len() > i32::MAX as usize || mesh.triangles.len() > i32::MAX as usize {
        return Err(unwritable(format!(
            "{} vertices and {} triangles: PLY `int` indices hold at most {}",
            mesh.positions.len(),
            mesh.triangles.len(),
            i32::MAX
        )));
    }
    Ok(())
}

/// Writes the binary little-endian PLY of `mesh` to any writer (buffer it).
pub fn write_ply_to(out: &mut impl Write, mesh: &SurfaceMesh) -> io::Result<()> {
    check_writable(mesh, "mesh")
        .map_err(|e| io::Error::new(io::ErrorKind::InvalidInput, e.to_string()))?;
    write!(
        out,
        "ply\nformat binary_little_endian 1.0\ncomment floodsph {} water surface\n\
         element vertex {}\nproperty float x\nproperty float y\nproperty float z\n\
         property float nx\nproperty float ny\nproperty float nz\n\
         element face {}\nproperty list uchar int vertex_indices\nend_header\n",
        env!("CARGO_PKG_VERSION"),
        mesh.positions.len(),
        mesh.triangles.len()
    )?;
    let mut record = [0u8; 24];
    for (p, n) in mesh.positions.iter().zip(&mesh.normals) {
        for (k, value) in p.iter().chain(n.iter()).enumerate() {
            record[4 * k..4 * k + 4].copy_from_slice(&value.to_le_bytes());
        }
        out.write_all(&record)?;
    }
    let mut face = [0u8; 13];
    face[0] = 3;
    for t in &mesh.triangles {
        for (k, &v) in t.iter().enumerate() {
            face[1 + 4 * k..5 + 4 * k].copy_from_slice(&(v as i32).to_le_bytes());
        }
        out.write_all(&face)?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Reading

#[derive(Copy, Clone, Debug, PartialEq, Eq)]
enum Format {
    Ascii,
    LittleEndian,
    BigEndian,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(name: &str) -> Option<Scalar> {
        Some(match name {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    fn is_integer(self) -> bool {
        !matches!(self, Scalar::F32 | Scalar::F64)
    }

    fn decode(self, bytes: &[u8], big_endian: bool) -> f64 {
        macro_rules! num {
            ($t:ty, $n:expr) => {{
                let mut b = [0u8; $n];
                b.copy_from_slice(&bytes[..$n]);
                (if big_endian {
                    <$t>::from_be_bytes(b)
                } else {
                    <$t>::from_le_bytes(b)
                }) as f64
            }};
        }
        match self {
            Scalar::I8 => bytes[0] as i8 as f64,
            Scalar::U8 => bytes[0] as f64,
            Scalar::I16 => num!(i16, 2),
            Scalar::U16 => num!(u16, 2),
            Scalar::I32 => num!(i32, 4),
            Scalar::U32 => num!(u32, 4),
            Scalar::F32 => num!(f32, 4),
            Scalar::F64 => num!(f64, 8),
        }
    }
}

#[derive(Clone, Debug)]
enum Property {
    Scalar {
        name: String,
        kind: Scalar,
    },
    List {
        name: String,
        count: Scalar,
        item: Scalar,
    },
}

impl Property {
    fn name(&self) -> &str {
        match self {
            Property::Scalar { name, .. } | Property::List { name, .. } => name,
        }
    }
}

#[derive(Clone, Debug)]
struct Element {
    name: String,
    count: usize,
    properties: Vec<Property>,
}

/// Reads a PLY surface from `path` (`-`: stdin).
pub fn read_ply(path: &Path) -> Result<SurfaceMesh, PlyError> {
    let file = path.display().to_string();
    if is_stdio(path) {
        return read_ply_from(BufReader::new(io::stdin().lock()), "<stdin>");
    }
    let handle = File::open(path).map_err(|source| PlyError::Io {
        file: file.clone(),
        source,
    })?;
    read_ply_from(BufReader::with_capacity(1 << 20, handle), &file)
}

/// Reads a PLY surface from any buffered reader; `name` is used in error messages.
pub fn read_ply_from(reader: impl BufRead, name: &str) -> Result<SurfaceMesh, PlyError> {
    Reader {
        input: reader,
        file: name.to_string(),
        line: 0,
    }
    .read()
}

struct Reader<R> {
    input: R,
    file: String,
    /// Lines read so far (header, then ascii body).
    line: usize,
}

impl<R: BufRead> Reader<R> {
    fn format_error(&self, location: String, message: impl Into<String>) -> PlyError {
        PlyError::Format {
            file: self.file.clone(),
            location,
            message: message.into(),
        }
    }

    fn header_error(&self, message: impl Into<String>) -> PlyError {
        self.format_error(format!("header line {}", self.line), message)
    }

    fn io_error(&self, source: io::Error) -> PlyError {
        PlyError::Io {
            file: self.file.clone(),
            source,
        }
    }

    /// The next line without its end of line, `None` at end of file.
    fn next_line(&mut self) -> Result<Option<String>, PlyError> {
        let mut bytes = Vec::new();
        let n = self
            .input
            .read_until(b'\n', &mut bytes)
            .map_err(|e| self.io_error(e))?;
        if n == 0 {
            return Ok(None);
        }
        self.line += 1;
        while matches!(bytes.last(), Some(b'\n' | b'\r')) {
            bytes.pop();
        }
        String::from_utf8(bytes)
            .map(Some)
            .map_err(|_| self.header_error("expected text (is this a PLY file?)"))
    }

    fn read(mut self) -> Result<SurfaceMesh, PlyError> {
        let (format, elements) = self.header()?;
        let mut mesh = SurfaceMesh::default();
        let mut have_normals = false;
        let mut vertices_read = false;
        for element in &elements {
            match element.name.as_str() {
                "vertex" => {
                    have_normals = self.vertices(format, element, &mut mesh)?;
                    vertices_read = true;
                }
                "face" => {
                    if !vertices_read {
                        return Err(self.format_error(
                            "element face".into(),
                            "faces before vertices: expected `element vertex` first",
                        ));
                    }
                    self.faces(format, element, &mut mesh)?;
                }
                _ => self.skip(format, element)?,
            }
        }
        if !have_normals {
            mesh.normals = area_weighted_normals(&mesh);
        }
        Ok(mesh)
    }

    fn header(&mut self) -> Result<(Format, Vec<Element>), PlyError> {
        match self.next_line()? {
            Some(l) if l.trim() == "ply" => {}
            _ => return Err(self.header_error("expected `ply` (not a PLY file)")),
        }
        let mut format = None;
        let mut elements: Vec<Element> = Vec::new();
        loop {
            let Some(line) = self.next_line()? else {
                return Err(self.header_error("unexpected end of file: expected `end_header`"));
            };
            let words: Vec<&str> = line.split_whitespace().collect();
            match words.as_slice() {
                [] | ["comment", ..] | ["obj_info", ..] => {}
                ["format", kind, "1.0"] => {
                    format = Some(match *kind {
                        "ascii" => Format::Ascii,
                        "binary_little_endian" => Format::LittleEndian,
                        "binary_big_endian" => Format::BigEndian,
                        _ => return Err(self.header_error(format!(
                            "expected format ascii, binary_little_endian or binary_big_endian, found `{kind}`"
                        ))),
                    })
                }
                ["element", name, count] => {
                    let count = count.parse::<usize>().map_err(|_| {
                        self.header_error(format!("element {name}: expected a count, found `{count}`"))
                    })?;
                    elements.push(Element {
                        name: name.to_string(),
                        count,
                        properties: Vec::new(),
                    });
                }
                ["property", "list", count, item, name] => {
                    let (Some(c), Some(i)) = (Scalar::parse(count), Scalar::parse(item)) else {
                        return Err(self.header_error(format!(
                            "property {name}: expected list types like `uchar int`, found `{count} {item}`"
                        )));
                    };
                    if !c.is_integer() {
                        return Err(self.header_error(format!(
                            "property {name}: expected an integer list count type, found `{count}`"
                        )));
                    }
                    let property = Property::List {
                        name: name.to_string(),
                        count: c,
                        item: i,
                    };
                    self.add_property(&mut elements, property)?;
                }
                ["property", kind, name] => {
                    let Some(kind) = Scalar::parse(kind) else {
                        return Err(self.header_error(format!(
                            "property {name}: expected a type (char uchar short ushort int uint float double), found `{kind}`"
                        )));
                    };
                    let property = Property::Scalar {
                        name: name.to_string(),
                        kind,
                    };
                    self.add_property(&mut elements, property)?;
                }
                ["end_header"] => break,
                _ => {
                    return Err(self.header_error(format!(
                        "expected format, element, property, comment or end_header, found `{line}`"
                    )))
                }
            }
        }
        let Some(format) = format else {
            return Err(self.header_error("no `format` line before end_header"));
        };
        match elements.iter().find(|e| e.name == "vertex") {
            Some(vertex) => {
                for axis in ["x", "y", "z"] {
                    if !vertex
                        .properties
                        .iter()
                        .any(|p| matches!(p, Property::Scalar { name, .. } if name == axis))
                    {
                        return Err(self.header_error(format!(
                            "element vertex: expected a scalar property `{axis}`"
                        )));
                    }
                }
            }
            None => return Err(self.header_error("expected an `element vertex`")),
        }
        if let Some(face) = elements.iter().find(|e| e.name == "face") {
            if !face.properties.iter().any(|p| matches!(p, Property::List { name, item, .. } if (name == "vertex_indices" || name == "vertex_index") && item.is_integer())) {
                return Err(self.header_error(
                    "element face: expected an integer list property `vertex_indices`",
                ));
            }
        }
        Ok((format, elements))
    }

    fn add_property(&self, elements: &mut [Element], property: Property) -> Result<(), PlyError> {
        match elements.last_mut() {
            Some(element) => {
                element.properties.push(property);
                Ok(())
            }
            None => Err(self.header_error("property before any `element`")),
        }
    }

    /// Reads one element instance's values (lists flattened after their count).
    fn record(
        &mut self,
        format: Format,
        element: &Element,
        index: usize,
        values: &mut Vec<f64>,
        lists: &mut Vec<Vec<f64>>,
    ) -> Result<(), PlyError> {
        values.clear();
        lists.iter_mut().for_each(Vec::clear);
        lists.resize(element.properties.len(), Vec::new());
        let where_ = |line: usize| match format {
            Format::Ascii => format!("line {line} ({} {index})", element.name),
            _ => format!("{} {index} of {}", element.name, element.count),
        };
        if format == Format::Ascii {
            let Some(line) = self.next_line()? else {
                return Err(self.format_error(where_(self.line + 1), "unexpected end of file"));
            };
            let mut tokens = line.split_whitespace();
            let mut parse = |what: &str, integer: bool| -> Result<f64, PlyError> {
                let token = tokens.next().ok_or_else(|| {
                    self.format_error(
                        where_(self.line),
                        format!("expected a value for `{what}`, found end of line"),
                    )
                })?;
                let value = token
                    .parse::<f64>()
                    .ok()
                    .filter(|v| !integer || v.fract() == 0.0);
                value.ok_or_else(|| {
                    self.format_error(
                        where_(self.line),
                        format!("`{what}`: expected a number, found `{token}`"),
                    )
                })
            };
            for (k, property) in element.properties.iter().enumerate() {
                match property {
                    Property::Scalar { name, kind } => values.push(parse(name, kind.is_integer())?),
                    Property::List { name, item, .. } => {
                        let n = parse(name, true)?;
                        values.push(n);
                        for _ in 0..n as usize {
                            lists[k].push(parse(name, item.is_integer())?);
                        }
                    }
                }
            }
        } else {
            let big = format == Format::BigEndian;
            let mut buffer = [0u8; 8];
            for (k, property) in element.properties.iter().enumerate() {
                let mut read = |kind: Scalar, this: &mut Self| -> Result<f64, PlyError> {
                    let bytes = &mut buffer[..kind.size()];
                    this.input.read_exact(bytes).map_err(|e| {
                        if e.kind() == io::ErrorKind::UnexpectedEof {
                            this.format_error(
                                where_(0),
                                format!("unexpected end of file in `{}`", property.name()),
                            )
                        } else {
                            this.io_error(e)
                        }
                    })?;
                    Ok(kind.decode(bytes, big))
                };
                match property {
                    Property::Scalar { kind, .. } => values.push(read(*kind, self)?),
                    Property::List { count, item, .. } => {
                        let n = read(*count, self)?;
                        if n < 0.0 {
                            return Err(self.format_error(
                                where_(0),
                                format!("`{}`: negative list length {n}", property.name()),
                            ));
                        }
                        values.push(n);
                        for _ in 0..n as usize {
                            let v = read(*item, self)?;
                            lists[k].push(v);
                        }
                    }
                }
            }
        }
        Ok(())
    }

    fn vertices(
        &mut self,
        format: Format,
        element: &Element,
        mesh: &mut SurfaceMesh,
    ) -> Result<bool, PlyError> {
        let column = |axis: &str| element.properties.iter().position(|p| p.name() == axis);
        let position = ["x", "y", "z"].map(|a| column(a).expect("checked in the header"));
        let normal = ["nx", "ny", "nz"].map(column);
        let have_normals = normal.iter().all(Option::is_some);
        mesh.positions.reserve(element.count.min(1 << 24));
        let (mut values, mut lists) = (Vec::new(), Vec::new());
        for i in 0..element.count {
            self.record(format, element, i, &mut values, &mut lists)?;
            mesh.positions.push(position.map(|k| values[k] as f32));
            if have_normals {
                mesh.normals
                    .push(normal.map(|k| values[k.expect("all present")] as f32));
            }
        }
        Ok(have_normals)
    }

    fn faces(
        &mut self,
        format: Format,
        element: &Element,
        mesh: &mut SurfaceMesh,
    ) -> Result<(), PlyError> {
        let column = element
            .properties
            .iter()
            .position(|p| p.name() == "vertex_indices" || p.name() == "vertex_index")
            .expect("checked in the header");
        let vertices = mesh.positions.len();
        mesh.triangles.reserve(element.count.min(1 << 24));
        let (mut values, mut lists) = (Vec::new(), Vec::new());
        for i in 0..element.count {
            self.record(format, element, i, &mut values, &mut lists)?;
            let indices = &lists[column];
            let location = || match format {
                Format::Ascii => format!("line {} (face {i})", self.line),
                _ => format!("face {i} of {}", element.count),
            };
            if indices.len() < 3 {
                return Err(self.format_error(
                    location(),
                    format!("{} vertex indices, expected at least 3", indices.len()),
                ));
            }
            let mut checked = [0u32; 3];
            for (k, &v) in indices.iter().enumerate() {
                if v < 0.0 || v >= vertices as f64 {
                    return Err(self.format_error(
                        location(),
                        format!(
                            "vertex index {v} out of range (expected 0 to {})",
                            vertices as i64 - 1
                        ),
                    ));
                }
                let v = v as u32;
                if k < 2 {
                    checked[k] = v;
                } else {
                    checked[2] = v;
                    mesh.triangles.push(checked);
                    checked[1] = v;
                }
            }
        }
        Ok(())
    }

    fn skip(&mut self, format: Format, element: &Element) -> Result<(), PlyError> {
        let (mut values, mut lists) = (Vec::new(), Vec::new());
        for i in 0..element.count {
            self.record(format, element, i, &mut values, &mut lists)?;
        }
        Ok(())
    }
}

/// Unit area-weighted vertex normals of a mesh (for files without normals).
pub fn area_weighted_normals(mesh: &SurfaceMesh) -> Vec<[f32; 3]> {
    let mut sums = vec![[0f64; 3]; mesh.positions.len()];
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|v| mesh.positions[v as usize].map(f64::from));
        let (u, w) = (
            [b[0] - a[0], b[1] - a[1], b[2] - a[2]],
            [c[0] - a[0], c[1] - a[1], c[2] - a[2]],
        );
        let n = [
            u[1] * w[2] - u[2] * w[1],
            u[2] * w[0] - u[0] * w[2],
            u[0] * w[1] - u[1] * w[0],
        ];
        for &v in t {
            for k in 0..3 {
                sums[v as usize][k] += n[k];
            }
        }
    }
    sums.into_iter()
        .map(|s| {
            let norm = (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt();
            if norm > 0.0 {
                s.map(|x| (x / norm) as f32)
            } else {
                [0.0, 0.0, 0.0]
            }
        })
        .collect()
}
