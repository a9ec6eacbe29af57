//! The grid file: a self-contained little-endian binary (docs/formats.md, "Nearest-face grid").
//!
//! Why it exists: the grid is the expensive precomputation users cache between runs; `probe`,
//! `simulate` and `reconstruct` answer queries from the file alone (it holds the triangles and
//! their pseudonormals). A blake3 checksum over everything after it catches truncation and
//! corruption; the mesh and parameter hashes let a later stage refuse a stale grid.
//!
//! Writing streams the body twice (once into the hasher, once into the file) rather than
//! holding a second copy; loading reads the whole file and bulk-converts each array.

use super::map_layer::{self, LayerBytes, Streamed};
use super::{DistanceGrid, GridError, GridParams, Pseudonormals, BRICK, BRICK_CELLS};
use crate::atomic_file::write_atomically;
use crate::geometry::Vec3;
use crate::mesh::{hash_parts, TriMesh};
use std::io::{self, Write};
use std::path::Path;

/// First 8 bytes of a grid file.
pub const MAGIC: [u8; 8] = *b"FSPHGRID";
/// The format version this build reads and writes (4: the volume map behind a checksum of its
/// own, so that a stage that does not need it skips it unread).
pub const VERSION: u32 = 4;
/// Bytes before the payload arrays.
pub const HEADER_LEN: usize = 248;
/// Offset of the first byte covered by the checksum.
const CHECKED_FROM: usize = 48;

impl DistanceGrid {
    /// Writes the grid to `path` atomically (temp file + rename).
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), GridError> {
        let path = path.as_ref();
        let io_error = |source| GridError::Write {
            path: path.to_path_buf(),
            source,
        };
        // The map's checksum is in the header, which the file's checksum covers: hash the map
        // first, then everything else.
        let mut hasher = blake3::Hasher::new();
        map_layer::write(self.volume_map.as_ref(), &mut hasher).map_err(io_error)?;
        let map_checksum = *hasher.finalize().as_bytes();
        let mut hasher = blake3::Hasher::new();
        self.write_checked(&mut hasher, &map_checksum)
            .map_err(io_error)?;
        let checksum = hasher.finalize();
        write_atomically(path, |file| {
            file.write_all(&MAGIC)?;
            file.write_all(&VERSION.to_le_bytes())?;
            file.write_all(&(HEADER_LEN as u32).to_le_bytes())?;
            file.write_all(checksum.as_bytes())?;
            self.write_checked(file, &map_checksum)?;
            map_layer::write(self.volume_map.as_ref(), file)
        })
        .map_err(io_error)
    }

    fn payload_len(&self) -> u64 {
        payload_len(&Counts {
            vertices: self.mesh.vertices.len() as u64,
            faces: self.mesh.triangles.len() as u64,
            bricks: self.brick_keys.len() as u64,
            candidates: self.candidates.len() as u64,
        }) + 24
            + self.mesh_report.as_ref().map_or(0, |r| r.len() as u64)
            + self.winding_sign.as_ref().map_or(0, |s| {
                8 * s.cells().len() as u64 + 72 * s.closure().len() as u64
            })
            + self.volume_map.as_ref().map_or(0, map_layer::len)
    }

    /// Everything from byte 48 to the volume map: the rest of the header, then the arrays.
    fn write_checked(&self, w: &mut impl Write, map_checksum: &[u8; 32]) -> io::Result<()> {
        let mut header = Vec::with_capacity(HEADER_LEN - CHECKED_FROM);
        header.extend_from_slice(&self.payload_len().to_le_bytes());
        header.extend_from_slice(&self.mesh_hash);
        header.extend_from_slice(&self.params.hash());
        header.extend_from_slice(&self.params.cell_size.to_le_bytes());
        header.extend_from_slice(&self.params.band.to_le_bytes());
        for k in 0..3 {
            header.extend_from_slice(&self.origin[k].to_le_bytes());
        }
        for k in 0..3 {
            header.extend_from_slice(&self.dims[k].to_le_bytes());
        }
        header.extend_from_slice(&(BRICK as u32).to_le_bytes());
        for n in [
            self.mesh.vertices.len(),
            self.mesh.triangles.len(),
            self.brick_keys.len(),
            self.candidates.len(),
        ] {
            header.extend_from_slice(&(n as u64).to_le_bytes());
        }
        header.extend_from_slice(
            &self
                .volume_map
                .as_ref()
                .map_or(0, map_layer::len)
                .to_le_bytes(),
        );
        header.extend_from_slice(map_checksum);
        debug_assert_eq!(header.len(), HEADER_LEN - CHECKED_FROM);
        w.write_all(&header)?;
        let mut buffer = Vec::with_capacity(1 << 16);
        write_f64s(w, &mut buffer, vec3s(&self.mesh.vertices))?;
        write_u32s(
            w,
            &mut buffer,
            self.mesh.triangles.iter().flatten().copied(),
        )?;
        write_f64s(w, &mut buffer, vec3s(&self.normals.face))?;
        write_f64s(w, &mut buffer, vec3s(self.normals.edge.iter().flatten()))?;
        write_f64s(w, &mut buffer, vec3s(&self.normals.vertex))?;
        write_chunked(
            w,
            &mut buffer,
            self.brick_keys.iter().map(|k| k.to_le_bytes()),
        )?;
        write_u32s(w, &mut buffer, self.cell_start.iter().copied())?;
        write_u32s(w, &mut buffer, self.candidates.iter().copied())?;
        let report = self.mesh_report.as_deref().unwrap_or("").as_bytes();
        w.write_all(&(report.len() as u64).to_le_bytes())?;
        w.write_all(report)?;
        let (cells, closure) = match &self.winding_sign {
            Some(sign) => (sign.cells(), sign.closure()),
            None => (&[][..], &[][..]),
        };
        w.write_all(&(cells.len() as u64).to_le_bytes())?;
        write_chunked(w, &mut buffer, cells.iter().map(|c| c.to_le_bytes()))?;
        w.write_all(&(closure.len() as u64).to_le_bytes())?;
        write_f64s(w, &mut buffer, vec3s(closure.iter().flatten()))?;
        Ok(())
    }

    /// Reads a grid file, refusing a truncated, corrupted, foreign or other-version one. The
    /// volume map is streamed from the file into its arrays (see `map_layer`).
    pub fn load(path: impl AsRef<Path>) -> Result<DistanceGrid, GridError> {
        let path = path.as_ref();
        let (mut file, bytes, header) = read_to_map(path)?;
        let mut grid =
            Self::parse_checked(&bytes, false).map_err(|what| format_error(path, what))?;
        drop(bytes);
        if header.map_len > 0 {
            let read_error = |source| GridError::Read {
                path: path.to_path_buf(),
                source,
            };
            let mut stream = Streamed::new(&mut file);
            let (bricks, faces) = (grid.brick_keys.len(), grid.mesh.triangles.len());
            let map =
                map_layer::read(&mut stream, header.map_len, bricks, faces).map_err(read_error)?;
            // Damage anywhere in the layer reads as damage, whatever the parse made of it.
            let rest = header.map_len - stream.consumed;
            stream
                .feed(rest as usize, 1, &mut |_| {})
                .map_err(read_error)?;
            if stream.hasher.finalize().as_bytes() != &header.map_checksum {
                return Err(format_error(
                    path,
                    "corrupted (volume map checksum mismatch)".into(),
                ));
            }
            grid.volume_map =
                Some(map.ok_or_else(|| {
                    format_error(path, "inconsistent grid file (volume map)".into())
                })?);
        }
        Ok(grid)
    }

    /// [`load`](Self::load) without the volume map, which is neither read nor checked: for
    /// `reconstruct`, which only asks for nearest faces. The map is most of a volume-map grid
    /// (250 of the city's 296 MiB), and reading it was most of a one-frame `reconstruct` (1.3 of
    /// 1.5 s).
    pub fn load_without_volume_map(path: impl AsRef<Path>) -> Result<DistanceGrid, GridError> {
        let path = path.as_ref();
        let (_, bytes, _) = read_to_map(path)?;
        Self::parse_checked(&bytes, false).map_err(|what| format_error(path, what))
    }

    /// Parses the bytes of a grid file; the error says what is wrong with them.
    pub fn from_bytes(bytes: &[u8]) -> Result<DistanceGrid, String> {
        let file_len = bytes.len() as u64;
        let header = check_header(bytes, file_len)?;
        let end = checked_end(&header, file_len)? as usize;
        check_sum(&bytes[..end], &header.checksum)?;
        if blake3::hash(&bytes[end..]).as_bytes() != &header.map_checksum {
            return Err("corrupted (volume map checksum mismatch)".into());
        }
        Self::parse_checked(bytes, true)
    }

    /// The grid in `bytes`, whose header and checksum have been checked; `with_map`: whether
    /// `bytes` holds the volume map layer (else they end at its length, and the grid has none).
    fn parse_checked(bytes: &[u8], with_map: bool) -> Result<DistanceGrid, String> {
        let Header {
            stated_payload,
            mesh_hash,
            params_hash,
            params,
            origin,
            dims,
            brick,
            counts,
            map_len,
            ..
        } = Header::read(bytes);
        // From here on the bytes are what `save` wrote, unless crafted: the checks below keep
        // a crafted file from making a query index out of bounds.
        let corrupt = |what: &str| Err(format!("inconsistent grid file ({what})"));
        let Some(base_len) = checked_payload_len(&counts) else {
            return corrupt("array sizes");
        };
        if brick as usize != BRICK || base_len.checked_add(24).is_none_or(|n| n > stated_payload) {
            return corrupt("array sizes");
        }
        if params.validate().is_err() || params.hash() != params_hash {
            return corrupt("grid parameters");
        }
        if !origin.iter().all(|x| x.is_finite()) {
            return corrupt("origin");
        }
        let mut data = Reader {
            bytes,
            at: HEADER_LEN,
        };
        let (nv, nf, nb, nc) = (
            counts.vertices as usize,
            counts.faces as usize,
            counts.bricks as usize,
            counts.candidates as usize,
        );
        let vertices = data.vec3s(nv);
        let flat = data.u32s(3 * nf);
        let triangles: Vec<[u32; 3]> = flat.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect();
        let face = data.vec3s(nf);
        let edge_flat = data.vec3s(3 * nf);
        let edge: Vec<[Vec3; 3]> = edge_flat
            .chunks_exact(3)
            .map(|e| [e[0], e[1], e[2]])
            .collect();
        let vertex = data.vec3s(nv);
        let brick_keys = data.u64s(nb);
        let cell_start = data.u32s(nb * BRICK_CELLS + 1);
        let candidates = data.u32s(nc);
        // The layers after the cell table, each behind its length: the mesh report, the
        // winding-number sign, the volume map.
        let mut left = stated_payload - base_len;
        let mut take_len = |unit: u64, data: &mut Reader| -> Option<u64> {
            left = left.checked_sub(8)?;
            let n = data.u64();
            let bytes = n.checked_mul(unit)?;
            left = left.checked_sub(bytes)?;
            Some(n)
        };
        let Some(report_len) = take_len(1, &mut data) else {
            return corrupt("mesh report length");
        };
        let mesh_report = match report_len {
            0 => None,
            n => match String::from_utf8(data.take(n as usize).to_vec()) {
                Ok(text) => Some(text),
                Err(_) => return corrupt("mesh report"),
            },
        };
        let Some(words) = take_len(8, &mut data) else {
            return corrupt("winding sign length");
        };
        let cells = data.u64s(words as usize);
        let Some(closure_count) = take_len(72, &mut data) else {
            return corrupt("closure length");
        };
        let closure_points = data.vec3s(3 * closure_count as usize);
        let closure: Vec<[Vec3; 3]> = closure_points
            .chunks_exact(3)
            .map(|t| [t[0], t[1], t[2]])
            .collect();
        if words != 0 && words as usize != (nb * BRICK_CELLS).div_ceil(64) {
            return corrupt("winding sign cells");
        }
        if left != map_len {
            return corrupt("volume map length");
        }
        let volume_map = if map_len == 0 || !with_map {
            None
        } else {
            // In memory: the reads cannot fail (the lengths were checked against the bytes').
            match map_layer::read(&mut data, map_len, nb, nf) {
                Ok(Some(map)) => Some(map),
                _ => return corrupt("volume map"),
            }
        };
        if flat.iter().any(|&i| i as usize >= nv) {
            return corrupt("triangle index");
        }
        if hash_parts(&vertices, &triangles) != mesh_hash {
            return corrupt("mesh hash");
        }
        let Some(total_bricks) = super::total_bricks(dims) else {
            return corrupt("grid dimensions");
        };
        if brick_keys.windows(2).any(|w| w[0] >= w[1])
            || brick_keys.last().is_some_and(|&k| k >= total_bricks)
        {
            return corrupt("brick keys");
        }
        if cell_start.first() != Some(&0)
            || cell_start.windows(2).any(|w| w[0] > w[1])
            || cell_start.last().map(|&n| n as usize) != Some(nc)
        {
            return corrupt("cell offsets");
        }
        if candidates.iter().any(|&f| f as usize >= nf) {
            return corrupt("candidate face");
        }
        let mesh = TriMesh {
            vertices,
            triangles,
        };
        let (corners, boxes) = super::face_corners(&mesh);
        Ok(DistanceGrid {
            corners,
            boxes,
            params,
            origin,
            dims,
            mesh,
            mesh_hash,
            normals: Pseudonormals { face, edge, vertex },
            brick_lookup: super::BrickLookup::new(&brick_keys, total_bricks),
            brick_keys,
            cell_start,
            candidates,
            volume_map,
            mesh_report,
            winding_sign: None,
        })
        .map(|mut grid| {
            let layer = super::sign::WindingSign::new(grid.face_corners(), cells, closure);
            grid.set_winding_sign_layer(layer);
            grid
        })
    }
}

fn format_error(path: &Path, what: String) -> GridError {
    GridError::Format {
        path: path.to_path_buf(),
        what,
    }
}

/// Opens the grid file at `path` and reads it up to its volume map, header and checksum
/// checked: the file (positioned at the map), those bytes, the header.
fn read_to_map(path: &Path) -> Result<(std::fs::File, Vec<u8>, Header), GridError> {
    use std::io::Read;
    let read_error = |source| GridError::Read {
        path: path.to_path_buf(),
        source,
    };
    let mut file = std::fs::File::open(path).map_err(read_error)?;
    let file_len = file.metadata().map_err(read_error)?.len();
    let mut bytes = Vec::new();
    (&mut file)
        .take(HEADER_LEN as u64)
        .read_to_end(&mut bytes)
        .map_err(read_error)?;
    let header = check_header(&bytes, file_len).map_err(|what| format_error(path, what))?;
    let end = checked_end(&header, file_len).map_err(|what| format_error(path, what))?;
    // Sized once: the length is known (and within the file), no copies while it grows.
    bytes.reserve_exact(end as usize - bytes.len());
    (&mut file)
        .take(end - HEADER_LEN as u64)
        .read_to_end(&mut bytes)
        .map_err(read_error)?;
    if bytes.len() as u64 != end {
        return Err(format_error(path, truncated(file_len, bytes.len() as u64)));
    }
    check_sum(&bytes, &header.checksum).map_err(|what| format_error(path, what))?;
    Ok((file, bytes, header))
}

/// The fixed-size header, as read (checked by [`check_header`]).
struct Header {
    header_len: usize,
    checksum: [u8; 32],
    stated_payload: u64,
    mesh_hash: [u8; 32],
    params_hash: [u8; 32],
    params: GridParams,
    origin: Vec3,
    dims: [u32; 3],
    brick: u32,
    counts: Counts,
    /// Bytes of the volume map layer, the payload's last (0: no map).
    map_len: u64,
    map_checksum: [u8; 32],
}

impl Header {
    /// From the first [`HEADER_LEN`] bytes of `bytes`.
    fn read(bytes: &[u8]) -> Header {
        let mut r = Reader { bytes, at: 12 };
        let header = Header {
            header_len: r.u32() as usize,
            checksum: r.array(),
            stated_payload: r.u64(),
            mesh_hash: r.array(),
            params_hash: r.array(),
            params: GridParams {
                cell_size: r.f64(),
                band: r.f64(),
            },
            origin: Vec3::new(r.f64(), r.f64(), r.f64()),
            dims: [r.u32(), r.u32(), r.u32()],
            brick: r.u32(),
            counts: Counts {
                vertices: r.u64(),
                faces: r.u64(),
                bricks: r.u64(),
                candidates: r.u64(),
            },
            map_len: r.u64(),
            map_checksum: r.array(),
        };
        debug_assert_eq!(r.at, HEADER_LEN);
        header
    }
}

/// The header of a file of `file_len` bytes starting with `bytes` (at least its header, unless
/// the file is shorter): magic, version, header length and truncation checked.
fn check_header(bytes: &[u8], file_len: u64) -> Result<Header, String> {
    if bytes.len() < 12 || bytes[..8] != MAGIC {
        if bytes.len() < 8 && MAGIC.starts_with(bytes) {
            return Err(truncated(HEADER_LEN as u64, file_len));
        }
        if bytes.len() >= 8 && bytes[..8] == MAGIC {
            return Err(truncated(HEADER_LEN as u64, file_len));
        }
        return Err("not a floodsph grid file (bad magic number)".into());
    }
    let version = Reader { bytes, at: 8 }.u32();
    if version != VERSION {
        return Err(format!(
            "grid format version {VERSION} expected, found {version}"
        ));
    }
    if bytes.len() < HEADER_LEN {
        return Err(truncated(HEADER_LEN as u64, file_len));
    }
    let header = Header::read(bytes);
    if header.header_len != HEADER_LEN {
        return Err(format!(
            "corrupted header (header length {}, expected {HEADER_LEN})",
            header.header_len
        ));
    }
    let expected = (HEADER_LEN as u64).saturating_add(header.stated_payload);
    if file_len < expected {
        return Err(truncated(expected, file_len));
    }
    if file_len > expected {
        return Err(format!(
            "{} bytes of trailing garbage after the grid",
            file_len - expected
        ));
    }
    Ok(header)
}

/// Where the bytes the file's checksum covers end: the volume map starts there.
fn checked_end(header: &Header, file_len: u64) -> Result<u64, String> {
    match file_len.checked_sub(header.map_len) {
        Some(end) if end >= HEADER_LEN as u64 => Ok(end),
        // The map's length is under the checksum: a wrong one is a damaged header.
        _ => Err("corrupted (checksum mismatch)".into()),
    }
}

/// Checks the file's checksum over `bytes` (the file up to the volume map).
fn check_sum(bytes: &[u8], checksum: &[u8; 32]) -> Result<(), String> {
    if blake3::hash(&bytes[CHECKED_FROM..]).as_bytes() == checksum {
        Ok(())
    } else {
        Err("corrupted (checksum mismatch)".into())
    }
}

fn truncated(expected: u64, found: u64) -> String {
    format!("truncated grid file ({found} bytes, expected {expected})")
}

struct Counts {
    vertices: u64,
    faces: u64,
    bricks: u64,
    candidates: u64,
}

/// Bytes of the arrays after the header (`None` if a crafted count overflows).
fn checked_payload_len(c: &Counts) -> Option<u64> {
    let parts = [
        c.vertices.checked_mul(48)?,
        c.faces.checked_mul(12 + 24 + 72)?,
        c.bricks.checked_mul(8 + 4 * BRICK_CELLS as u64)?,
        4,
        c.candidates.checked_mul(4)?,
    ];
    parts.iter().try_fold(0u64, |sum, &p| sum.checked_add(p))
}

fn payload_len(c: &Counts) -> u64 {
    checked_payload_len(c).expect("counts of an in-memory grid fit")
}

fn vec3s<'a, I: IntoIterator<Item = &'a Vec3>>(v: I) -> impl Iterator<Item = f64> + use<'a, I> {
    v.into_iter().flat_map(|p| [p.x, p.y, p.z])
}

pub(super) fn write_chunked<const N: usize>(
    w: &mut impl Write,
    buffer: &mut Vec<u8>,
    items: impl Iterator<Item = [u8; N]>,
) -> io::Result<()> {
    buffer.clear();
    for item in items {
        buffer.extend_from_slice(&item);
        if buffer.len() >= 1 << 16 {
            w.write_all(buffer)?;
            buffer.clear();
        }
    }
    w.write_all(buffer)
}

fn write_f64s(
    w: &mut impl Write,
    buffer: &mut Vec<u8>,
    items: impl Iterator<Item = f64>,
) -> io::Result<()> {
    write_chunked(w, buffer, items.map(f64::to_le_bytes))
}

fn write_u32s(
    w: &mut impl Write,
    buffer: &mut Vec<u8>,
    items: impl Iterator<Item = u32>,
) -> io::Result<()> {
    write_chunked(w, buffer, items.map(u32::to_le_bytes))
}

/// Sequential little-endian reads; lengths are checked by the caller (payload_len) first.
struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl LayerBytes for Reader<'_> {
    fn feed(&mut self, n: usize, _unit: usize, f: &mut dyn FnMut(&[u8])) -> io::Result<()> {
        f(self.take(n));
        Ok(())
    }
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> &'a [u8] {
        let slice = &self.bytes[self.at..self.at + n];
        self.at += n;
        slice
    }
    fn array<const N: usize>(&mut self) -> [u8; N] {
        self.take(N).try_into().unwrap()
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.array())
    }
    fn u64(&mut self) -> u64 {
        u64::from_le_bytes(self.array())
    }
    fn f64(&mut self) -> f64 {
        f64::from_le_bytes(self.array())
    }
    fn u64s(&mut self, n: usize) -> Vec<u64> {
        self.take(8 * n)
            .chunks_exact(8)
            .map(|c| u64::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }
    fn u32s(&mut self, n: usize) -> Vec<u32> {
        self.take(4 * n)
            .chunks_exact(4)
            .map(|c| u32::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }
    fn vec3s(&mut self, n: usize) -> Vec<Vec3> {
        self.take(24 * n)
            .chunks_exact(24)
            .map(|c| {
                let x = |i: usize| f64::from_le_bytes(c[8 * i..8 * i + 8].try_into().unwrap());
                Vec3::new(x(0), x(1), x(2))
            })
            .collect()
    }
}
