//! Reading glTF 2.0 (`.gltf` JSON or `.glb` binary) into a [`LoadedMesh`] in the Z-up world.
//!
//! Why it exists: glTF is the format city-model tools (Blender, CesiumJS pipelines, photogrammetry)
//! exchange meshes in. The `gltf` crate parses and validates the JSON document, with only its
//! `names` feature: its `import` feature would pull in the `image` decoders for textures we
//! never look at, and its `utils` accessor readers trust a file's strides and counts (a
//! malformed file can make them panic). So this module splits a `.glb` container itself, loads
//! buffers itself (the GLB `BIN` chunk, `data:` URIs in base64, or files next to the `.gltf`),
//! and reads accessors with every offset, stride and count checked.
//!
//! What is read: the default scene (else the first scene; a file without scenes has every mesh
//! placed untransformed), walking nodes from its roots and composing their transforms (matrix or
//! translation-rotation-scale, in f64). Primitives of mode `TRIANGLES`, `TRIANGLE_STRIP` and
//! `TRIANGLE_FAN` make triangles, indexed or not; points and lines are ignored, as in OBJ.
//! A node whose world transform mirrors (negative determinant) has its windings reversed, as the
//! specification requires. glTF is Y-up metres by specification: the default options
//! (`up_axis: y`, `scale: 1`) fit, and `--up-axis`/`--scale` apply as for OBJ.
//!
//! Objects: each mesh node is an object named by the node's name, else its mesh's name, else
//! the file stem (nodes of the same name are one object). Per face, [`SourceUnit::Triangle`] is
//! its number among the file's triangles in that walking order, before cleanup. Not supported
//! (refused with the accessor named): sparse accessors, quantized positions
//! (`KHR_mesh_quantization`), Draco compression; morph targets and skins are ignored.

use super::load::{check_scale, file_stem, finish, to_world, LoadedMesh, RawMesh, SourceUnit};
use super::{MeshError, ObjOptions};
use crate::geometry::Vec3;
use ::gltf::accessor::{DataType, Dimensions};
use ::gltf::mesh::Mode;
use base64::Engine as _;
use nalgebra::Matrix4;
use std::path::Path;

const GLB_MAGIC: &[u8; 4] = b"glTF";
const CHUNK_JSON: u32 = 0x4E4F_534A;
const CHUNK_BIN: u32 = 0x004E_4942;

/// Reads a `.gltf` or `.glb` file (see the module doc).
pub fn load_gltf(path: impl AsRef<Path>, options: &ObjOptions) -> Result<LoadedMesh, MeshError> {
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
    let (json, bin) = if bytes.starts_with(GLB_MAGIC) {
        split_glb(&bytes).map_err(|(offset, what)| at(format!("byte {offset}"), what))?
    } else {
        (&bytes[..], None)
    };
    let document = ::gltf::Gltf::from_slice(json)
        .map_err(|e| at("document".into(), gltf_error(&e)))?
        .document;
    let buffers =
        load_buffers(path, &document, bin).map_err(|(i, what)| at(format!("buffer {i}"), what))?;

    let identity = Matrix4::<f64>::identity();
    // (node or mesh name, mesh, world transform), in walking order.
    let mut placed: Vec<(Option<String>, ::gltf::Mesh, Matrix4<f64>)> = Vec::new();
    let scene = document
        .default_scene()
        .or_else(|| document.scenes().next());
    match scene {
        Some(scene) => {
            let node_count = document.nodes().len();
            // Depth-first, children in order; a depth beyond the node count is a cycle.
            let mut stack: Vec<(::gltf::Node, Matrix4<f64>, usize)> =
                scene.nodes().map(|n| (n, identity, 0)).collect();
            stack.reverse();
            while let Some((node, parent, depth)) = stack.pop() {
                if depth > node_count {
                    return Err(at(
                        format!("node {}", node.index()),
                        "the node hierarchy has a cycle (expected a tree)".into(),
                    ));
                }
                let local = node.transform().matrix();
                let local = Matrix4::from_fn(|r, c| local[c][r] as f64);
                let world = parent * local;
                if let Some(mesh) = node.mesh() {
                    let name = node.name().or(mesh.name()).map(str::to_string);
                    placed.push((name, mesh, world));
                }
                for child in node.children().collect::<Vec<_>>().into_iter().rev() {
                    stack.push((child, world, depth + 1));
                }
            }
        }
        None => {
            for mesh in document.meshes() {
                placed.push((mesh.name().map(str::to_string), mesh, identity));
            }
        }
    }

    let stem = file_stem(path);
    let mut raw = RawMesh::default();
    let mut triangle_number = 0u32;
    for (name, mesh, world) in &placed {
        let object = raw.object(name.as_deref().unwrap_or(&stem));
        let mirrored = world.fixed_view::<3, 3>(0, 0).determinant() < 0.0;
        for primitive in mesh.primitives() {
            let here = format!("mesh {} primitive {}", mesh.index(), primitive.index());
            let triangles = primitive_triangles(&primitive, &buffers, world, options)
                .map_err(|what| at(here.clone(), what))?;
            let Some((positions, corners)) = triangles else {
                continue;
            };
            let base = raw.vertices.len() as u32;
            raw.vertices.extend(positions);
            for t in corners {
                let t = t.map(|i| base + i);
                raw.triangles
                    .push(if mirrored { [t[0], t[2], t[1]] } else { t });
                raw.face_object.push(object);
                raw.face_source.push(triangle_number);
                triangle_number = triangle_number.saturating_add(1);
            }
        }
    }
    finish(path, raw, SourceUnit::Triangle)
}

/// A primitive's world positions and triangles (indices into them), or `None` for points and
/// lines.
#[allow(clippy::type_complexity)]
fn primitive_triangles(
    primitive: &::gltf::Primitive,
    buffers: &[Vec<u8>],
    world: &Matrix4<f64>,
    options: &ObjOptions,
) -> Result<Option<(Vec<Vec3>, Vec<[u32; 3]>)>, String> {
    let mode = primitive.mode();
    if !matches!(
        mode,
        Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
    ) {
        return Ok(None);
    }
    let accessor = primitive
        .get(&::gltf::Semantic::Positions)
        .ok_or("no POSITION attribute (expected one for triangles)")?;
    let label = format!("accessor {} (POSITION)", accessor.index());
    if accessor.data_type() != DataType::F32 || accessor.dimensions() != Dimensions::Vec3 {
        return Err(format!(
            "{label}: expected VEC3 of FLOAT, found {:?} of {:?} (quantized positions are not supported)",
            accessor.dimensions(),
            accessor.data_type()
        ));
    }
    let (data, stride, count) =
        accessor_bytes(&accessor, buffers, 12).map_err(|e| format!("{label}: {e}"))?;
    let mut positions = Vec::with_capacity(count);
    for k in 0..count {
        let at = k * stride;
        let f = |i: usize| {
            let b = &data[at + 4 * i..at + 4 * i + 4];
            f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64
        };
        let local = Vec3::new(f(0), f(1), f(2));
        let p = world.transform_point(&local.into()).coords;
        let p = to_world(p, options);
        if !p.iter().all(|c| c.is_finite()) {
            return Err(format!(
                "{label}: element {k} ({local:?}) is not finite after the node transform and scale"
            ));
        }
        positions.push(p);
    }
    let indices: Vec<u32> = match primitive.indices() {
        None => (0..count as u32).collect(),
        Some(accessor) => {
            let label = format!("accessor {} (indices)", accessor.index());
            let size = match accessor.data_type() {
                DataType::U8 => 1,
                DataType::U16 => 2,
                DataType::U32 => 4,
                other => {
                    return Err(format!(
                        "{label}: expected unsigned integers, found {other:?}"
                    ))
                }
            };
            if accessor.dimensions() != Dimensions::Scalar {
                return Err(format!(
                    "{label}: expected SCALAR, found {:?}",
                    accessor.dimensions()
                ));
            }
            let (data, stride, n) =
                accessor_bytes(&accessor, buffers, size).map_err(|e| format!("{label}: {e}"))?;
            let mut indices = Vec::with_capacity(n);
            for k in 0..n {
                let b = &data[k * stride..k * stride + size];
                let i = match size {
                    1 => b[0] as u32,
                    2 => u16::from_le_bytes([b[0], b[1]]) as u32,
                    _ => u32::from_le_bytes([b[0], b[1], b[2], b[3]]),
                };
                if i as usize >= count {
                    return Err(format!(
                        "{label}: element {k} is vertex {i}, but POSITION has {count} (expected an index below it)"
                    ));
                }
                indices.push(i);
            }
            indices
        }
    };
    let n = indices.len();
    let corners: Vec<[u32; 3]> = match mode {
        Mode::Triangles => indices
            .chunks_exact(3)
            .map(|t| [t[0], t[1], t[2]])
            .collect(),
        // The specification's orders: strips alternate to keep one winding, fans pivot on the
        // first vertex.
        Mode::TriangleStrip => (0..n.saturating_sub(2))
            .map(|i| {
                if i % 2 == 0 {
                    [indices[i], indices[i + 1], indices[i + 2]]
                } else {
                    [indices[i + 1], indices[i], indices[i + 2]]
                }
            })
            .collect(),
        _ => (1..n.saturating_sub(1))
            .map(|i| [indices[i], indices[i + 1], indices[0]])
            .collect(),
    };
    Ok(Some((positions, corners)))
}

/// The bytes of an accessor's elements, its stride and count, after checking that every element
/// of `element_size` bytes lies inside its buffer view and the view inside its buffer.
fn accessor_bytes<'b>(
    accessor: &::gltf::Accessor,
    buffers: &'b [Vec<u8>],
    element_size: usize,
) -> Result<(&'b [u8], usize, usize), String> {
    if accessor.sparse().is_some() {
        return Err("sparse accessors are not supported (expected a plain buffer view)".into());
    }
    let view = accessor
        .view()
        .ok_or("no buffer view (expected one: sparse-only accessors are not supported)")?;
    let count = accessor.count();
    let stride = view.stride().unwrap_or(element_size);
    if stride < element_size {
        return Err(format!(
            "buffer view {} has byteStride {stride}, less than the element size {element_size}",
            view.index()
        ));
    }
    let buffer = buffers
        .get(view.buffer().index())
        .ok_or_else(|| format!("buffer view {} refers to a missing buffer", view.index()))?;
    let view_end = view
        .offset()
        .checked_add(view.length())
        .filter(|&end| end <= buffer.len())
        .ok_or_else(|| {
            format!(
                "buffer view {} spans bytes {}..{}+{}, beyond buffer {} of {} bytes",
                view.index(),
                view.offset(),
                view.offset(),
                view.length(),
                view.buffer().index(),
                buffer.len()
            )
        })?;
    let view_bytes = &buffer[view.offset()..view_end];
    if count == 0 {
        return Ok((&view_bytes[..0], stride, 0));
    }
    let end = (count - 1)
        .checked_mul(stride)
        .and_then(|x| x.checked_add(element_size))
        .and_then(|x| x.checked_add(accessor.offset()))
        .filter(|&end| end <= view_bytes.len())
        .ok_or_else(|| {
            format!(
                "{count} elements of {element_size} bytes at offset {} with stride {stride} do not fit in buffer view {} of {} bytes",
                accessor.offset(),
                view.index(),
                view_bytes.len()
            )
        })?;
    Ok((&view_bytes[accessor.offset()..end], stride, count))
}

/// A GLB container's JSON chunk and optional BIN chunk.
type GlbChunks<'a> = (&'a [u8], Option<&'a [u8]>);

/// The JSON chunk and the optional BIN chunk of a GLB container; errors carry the byte offset.
fn split_glb(bytes: &[u8]) -> Result<GlbChunks<'_>, (usize, String)> {
    let u32_at = |offset: usize| -> Option<u32> {
        let b = bytes.get(offset..offset + 4)?;
        Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    };
    let (Some(version), Some(length)) = (u32_at(4), u32_at(8)) else {
        return Err((
            bytes.len(),
            "the file ends inside the 12-byte GLB header".into(),
        ));
    };
    if version != 2 {
        return Err((4, format!("GLB version {version} (expected 2)")));
    }
    let length = length as usize;
    if length > bytes.len() || length < 20 {
        return Err((
            8,
            format!(
                "the GLB header declares {length} bytes, the file has {} (truncated, or expected at least a header and a JSON chunk)",
                bytes.len()
            ),
        ));
    }
    let bytes = &bytes[..length];
    let mut offset = 12;
    let mut json = None;
    let mut bin = None;
    while offset < length {
        let (Some(chunk_length), Some(kind)) = (u32_at(offset), u32_at(offset + 4)) else {
            return Err((offset, "the file ends inside a chunk header".into()));
        };
        let start = offset + 8;
        let end = start
            .checked_add(chunk_length as usize)
            .filter(|&end| end <= length)
            .ok_or((
                offset,
                format!(
                    "chunk of {chunk_length} bytes runs past the end of the file ({length} bytes)"
                ),
            ))?;
        match (kind, json.is_none()) {
            (CHUNK_JSON, true) => json = Some(&bytes[start..end]),
            (_, true) => {
                return Err((
                    offset + 4,
                    "the first chunk is not JSON (expected the JSON chunk first)".into(),
                ))
            }
            (CHUNK_BIN, false) if bin.is_none() => bin = Some(&bytes[start..end]),
            // Unknown chunks are to be skipped, by the specification.
            _ => {}
        }
        // Chunks are 4-byte aligned.
        offset = end.div_ceil(4) * 4;
    }
    let json = json.ok_or((12, "no JSON chunk".to_string()))?;
    Ok((json, bin))
}

/// Every buffer's bytes, in order; errors carry the buffer index.
fn load_buffers(
    path: &Path,
    document: &::gltf::Document,
    bin: Option<&[u8]>,
) -> Result<Vec<Vec<u8>>, (usize, String)> {
    let mut buffers = Vec::new();
    for buffer in document.buffers() {
        let i = buffer.index();
        let data = match buffer.source() {
            ::gltf::buffer::Source::Bin => bin
                .ok_or((
                    i,
                    "refers to the GLB BIN chunk, but the file has none".to_string(),
                ))?
                .to_vec(),
            ::gltf::buffer::Source::Uri(uri) => load_uri(path, uri).map_err(|e| (i, e))?,
        };
        if data.len() < buffer.length() {
            return Err((
                i,
                format!(
                    "expected {} bytes (its byteLength), found {}",
                    buffer.length(),
                    data.len()
                ),
            ));
        }
        buffers.push(data);
    }
    Ok(buffers)
}

/// A buffer's bytes from a `data:` URI (base64) or a relative file reference.
fn load_uri(path: &Path, uri: &str) -> Result<Vec<u8>, String> {
    if let Some(rest) = uri.strip_prefix("data:") {
        let (header, payload) = rest
            .split_once(',')
            .ok_or("data URI without a comma (expected data:...;base64,...)")?;
        if !header.ends_with(";base64") {
            return Err(format!(
                "data URI `data:{header},…` is not base64 (expected ;base64)"
            ));
        }
        return base64::engine::general_purpose::STANDARD
            .decode(payload.trim())
            .map_err(|e| format!("data URI: invalid base64 ({e})"));
    }
    if uri.contains("://") {
        return Err(format!(
            "URI `{uri}` is not a relative file (expected a file next to the .gltf, or a data URI)"
        ));
    }
    let relative = percent_decode(uri).ok_or(format!("URI `{uri}` has a bad %-escape"))?;
    let file = path.parent().unwrap_or(Path::new("")).join(relative);
    std::fs::read(&file).map_err(|e| format!("cannot read {}: {e}", file.display()))
}

/// Decodes `%XX` escapes of a URI path (`None` for a malformed escape or non-UTF-8 result).
fn percent_decode(uri: &str) -> Option<String> {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = std::str::from_utf8(bytes.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// A gltf crate error on one line: validation errors name the first offending JSON path.
fn gltf_error(error: &::gltf::Error) -> String {
    match error {
        ::gltf::Error::Validation(errors) => match errors.first() {
            Some((path, e)) if errors.len() > 1 => {
                format!("invalid glTF: {path}: {e} (and {} more)", errors.len() - 1)
            }
            Some((path, e)) => format!("invalid glTF: {path}: {e}"),
            None => "invalid glTF".into(),
        },
        other => format!("not a glTF 2.0 document: {other}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percent_escapes() {
        assert_eq!(percent_decode("a%20b.bin").as_deref(), Some("a b.bin"));
        assert_eq!(percent_decode("a%2"), None);
        assert_eq!(percent_decode("plain"), Some("plain".to_string()));
    }

    #[test]
    fn glb_container_errors_name_the_byte() {
        let mut glb = b"glTF".to_vec();
        glb.extend_from_slice(&2u32.to_le_bytes());
        glb.extend_from_slice(&100u32.to_le_bytes());
        assert_eq!(split_glb(&glb).unwrap_err().0, 8);
        let json = br#"{"asset":{"version":"2.0"}}"#;
        let mut ok = b"glTF".to_vec();
        ok.extend_from_slice(&2u32.to_le_bytes());
        ok.extend_from_slice(&((20 + 28) as u32).to_le_bytes());
        ok.extend_from_slice(&28u32.to_le_bytes());
        ok.extend_from_slice(&CHUNK_JSON.to_le_bytes());
        ok.extend_from_slice(json);
        ok.push(b' ');
        let (j, b) = split_glb(&ok).unwrap();
        assert_eq!(&j[..json.len()], json);
        assert!(b.is_none());
        // A chunk longer than the file.
        let mut long = ok.clone();
        long[12..16].copy_from_slice(&1000u32.to_le_bytes());
        assert_eq!(split_glb(&long).unwrap_err().0, 12);
    }
}
