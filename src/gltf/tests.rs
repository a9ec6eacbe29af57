//! Unit tests of the GLB layout and the input checks, with a reader written here from the
//! specification (not the writer's code); tests/gltf.rs runs the Khronos validator and trimesh
//! on real files.

use super::*;
use serde_json::Value;

fn triangle(z: f32) -> SurfaceMesh {
    SurfaceMesh {
        positions: vec![[0.0, 0.0, z], [1.0, 0.0, z], [0.0, 1.0, z + 0.25]],
        normals: vec![[0.0, 0.0, 1.0], [0.0, 0.6, 0.8], [0.6, 0.0, 0.8]],
        triangles: vec![[0, 1, 2]],
    }
}

fn glb(water: Option<&SurfaceMesh>, model: Option<&SurfaceMesh>) -> Vec<u8> {
    let mut bytes = Vec::new();
    write_glb(&mut bytes, water, model, &GltfOptions::default()).unwrap();
    bytes
}

fn word(bytes: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap())
}

/// The JSON document and the binary chunk of a GLB file, after checking the header and the
/// chunk framing (specification 4.4).
fn parse(bytes: &[u8]) -> (Value, &[u8]) {
    assert_eq!(&bytes[0..4], b"glTF");
    assert_eq!(word(bytes, 4), 2, "container version");
    assert_eq!(word(bytes, 8) as usize, bytes.len(), "total length");
    let json_length = word(bytes, 12) as usize;
    assert_eq!(&bytes[16..20], b"JSON");
    assert_eq!(json_length % 4, 0, "JSON chunk aligned");
    let json: Value = serde_json::from_slice(&bytes[20..20 + json_length]).unwrap();
    let at = 20 + json_length;
    let bin_length = word(bytes, at) as usize;
    assert_eq!(&bytes[at + 4..at + 8], b"BIN\0");
    assert_eq!(
        at + 8 + bin_length,
        bytes.len(),
        "nothing after the binary chunk"
    );
    (json, &bytes[at + 8..])
}

/// Accessor `index`'s values as f64, read through its buffer view.
fn accessor(json: &Value, bin: &[u8], index: usize) -> Vec<f64> {
    let a = &json["accessors"][index];
    let view = &json["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
    let offset = view["byteOffset"].as_u64().unwrap() as usize;
    let length = view["byteLength"].as_u64().unwrap() as usize;
    let width = match a["type"].as_str().unwrap() {
        "VEC3" => 3,
        "SCALAR" => 1,
        other => panic!("type {other}"),
    };
    let count = a["count"].as_u64().unwrap() as usize;
    assert_eq!(length, 4 * width * count, "tightly packed");
    assert_eq!(offset % 4, 0, "aligned");
    bin[offset..offset + length]
        .chunks_exact(4)
        .map(|c| {
            let raw = c.try_into().unwrap();
            match a["componentType"].as_u64().unwrap() {
                5126 => f32::from_le_bytes(raw) as f64,
                5125 => u32::from_le_bytes(raw) as f64,
                other => panic!("component type {other}"),
            }
        })
        .collect()
}

#[test]
fn a_world_mesh_reads_back_rotated_into_y_up() {
    let water = triangle(0.5);
    let bytes = glb(Some(&water), None);
    let (json, bin) = parse(&bytes);
    assert_eq!(json["asset"]["version"], "2.0");
    let primitive = &json["meshes"][0]["primitives"][0];
    assert_eq!(primitive["mode"], 4, "triangles");
    let positions = accessor(
        &json,
        bin,
        primitive["attributes"]["POSITION"].as_u64().unwrap() as usize,
    );
    let normals = accessor(
        &json,
        bin,
        primitive["attributes"]["NORMAL"].as_u64().unwrap() as usize,
    );
    let indices = accessor(&json, bin, primitive["indices"].as_u64().unwrap() as usize);
    // Z-up (x, y, z) is glTF's (x, z, −y), bit for bit.
    for (v, [x, y, z]) in water.positions.iter().enumerate() {
        assert_eq!(
            &positions[3 * v..3 * v + 3],
            &[*x as f64, *z as f64, -*y as f64]
        );
    }
    for (v, [x, y, z]) in water.normals.iter().enumerate() {
        assert_eq!(
            &normals[3 * v..3 * v + 3],
            &[*x as f64, *z as f64, -*y as f64]
        );
    }
    assert_eq!(indices, vec![0.0, 1.0, 2.0]);
    // min/max are those of the written values.
    let a = &json["accessors"][primitive["attributes"]["POSITION"].as_u64().unwrap() as usize];
    for k in 0..3 {
        let column = positions.iter().skip(k).step_by(3);
        let low = column.clone().cloned().fold(f64::INFINITY, f64::min);
        let high = column.cloned().fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(a["min"][k].as_f64().unwrap(), low);
        assert_eq!(a["max"][k].as_f64().unwrap(), high);
    }
}

#[test]
fn water_and_model_are_two_nodes_with_their_materials() {
    let bytes = glb(Some(&triangle(0.5)), Some(&triangle(0.0)));
    let (json, bin) = parse(&bytes);
    assert_eq!(json["scenes"][0]["nodes"], serde_json::json!([0, 1]));
    assert_eq!(json["nodes"][0]["name"], "water");
    assert_eq!(json["nodes"][1]["name"], "model");
    let water = &json["materials"][0];
    assert_eq!(water["alphaMode"], "BLEND");
    let alpha = water["pbrMetallicRoughness"]["baseColorFactor"][3]
        .as_f64()
        .unwrap();
    assert_eq!(alpha as f32, Look::WATER.opacity);
    assert_eq!(json["materials"][1]["alphaMode"], "OPAQUE");
    // The model's arrays follow the water's in the one buffer.
    let model_positions = accessor(&json, bin, 3);
    assert_eq!(model_positions[1], 0.0, "model z = 0 is glTF y = 0");
    assert_eq!(
        json["buffers"][0]["byteLength"].as_u64().unwrap() as usize,
        bin.len()
    );
}

#[test]
fn an_empty_water_mesh_is_left_out() {
    let bytes = glb(Some(&SurfaceMesh::default()), Some(&triangle(0.0)));
    let (json, _) = parse(&bytes);
    assert_eq!(json["nodes"].as_array().unwrap().len(), 1);
    assert_eq!(json["nodes"][0]["name"], "model");
    let mut out = Vec::new();
    let error = write_glb(
        &mut out,
        None,
        Some(&SurfaceMesh::default()),
        &GltfOptions::default(),
    );
    assert!(matches!(error, Err(GltfError::NothingToExport)));
    assert!(out.is_empty());
}

#[test]
fn a_bad_mesh_is_refused_before_any_byte_is_written() {
    let mut bad = triangle(0.0);
    bad.triangles[0][2] = 7;
    let mut out = Vec::new();
    let error = write_glb(
        &mut out,
        Some(&triangle(0.5)),
        Some(&bad),
        &GltfOptions::default(),
    )
    .unwrap_err();
    assert!(
        error
            .to_string()
            .contains("model mesh: triangle 0 refers to vertex 7"),
        "{error}"
    );
    assert!(out.is_empty());
}

#[test]
fn the_same_meshes_give_the_same_bytes() {
    let (water, model) = (triangle(0.5), triangle(0.0));
    assert_eq!(
        glb(Some(&water), Some(&model)),
        glb(Some(&water), Some(&model))
    );
}
