//! The JSON chunk of a GLB file: the glTF 2.0 document (specification section 5), as serde
//! structs in the order the specification lists the properties (serde keeps field order, so
//! the same meshes give the same bytes).
//!
//! Per mesh: three buffer views (positions, normals, indices: `target` ARRAY_BUFFER or
//! ELEMENT_ARRAY_BUFFER), three accessors over them, one material, one mesh of one triangle
//! primitive, one node; the scene lists the nodes.

use super::Part;
use crate::collada::MeshRole;
use serde::Serialize;

/// `componentType` FLOAT and UNSIGNED_INT; buffer view targets; primitive mode TRIANGLES.
const FLOAT: u32 = 5126;
const UNSIGNED_INT: u32 = 5125;
const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const TRIANGLES: u32 = 4;

#[derive(Serialize)]
pub(super) struct Document<'a> {
    asset: Asset,
    scene: u32,
    scenes: [Scene; 1],
    nodes: Vec<Node<'a>>,
    meshes: Vec<Mesh<'a>>,
    materials: Vec<Material<'a>>,
    accessors: Vec<Accessor>,
    #[serde(rename = "bufferViews")]
    buffer_views: Vec<BufferView>,
    buffers: [Buffer; 1],
}

#[derive(Serialize)]
struct Asset {
    version: &'static str,
    generator: String,
}

#[derive(Serialize)]
struct Scene {
    nodes: Vec<u32>,
}

#[derive(Serialize)]
struct Node<'a> {
    name: &'a str,
    mesh: u32,
}

#[derive(Serialize)]
struct Mesh<'a> {
    name: &'a str,
    primitives: [Primitive; 1],
}

#[derive(Serialize)]
struct Primitive {
    attributes: Attributes,
    indices: u32,
    material: u32,
    mode: u32,
}

#[derive(Serialize)]
struct Attributes {
    #[serde(rename = "POSITION")]
    position: u32,
    #[serde(rename = "NORMAL")]
    normal: u32,
}

#[derive(Serialize)]
struct Material<'a> {
    name: &'a str,
    #[serde(rename = "pbrMetallicRoughness")]
    pbr: Pbr,
    #[serde(rename = "alphaMode")]
    alpha_mode: &'static str,
    #[serde(rename = "doubleSided")]
    double_sided: bool,
}

#[derive(Serialize)]
struct Pbr {
    #[serde(rename = "baseColorFactor")]
    base_color: [f32; 4],
    #[serde(rename = "metallicFactor")]
    metallic: f32,
    #[serde(rename = "roughnessFactor")]
    roughness: f32,
}

#[derive(Serialize)]
struct Accessor {
    #[serde(rename = "bufferView")]
    buffer_view: u32,
    #[serde(rename = "componentType")]
    component_type: u32,
    count: u64,
    #[serde(rename = "type")]
    kind: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    min: Option<[f32; 3]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    max: Option<[f32; 3]>,
}

#[derive(Serialize)]
struct BufferView {
    buffer: u32,
    #[serde(rename = "byteOffset")]
    byte_offset: u64,
    #[serde(rename = "byteLength")]
    byte_length: u64,
    target: u32,
}

#[derive(Serialize)]
struct Buffer {
    #[serde(rename = "byteLength")]
    byte_length: u64,
}

impl<'a> Document<'a> {
    /// The document of `parts`, whose arrays fill a binary chunk of `binary_length` bytes.
    pub fn new(parts: &[Part<'a>], binary_length: u64) -> Self {
        let mut document = Document {
            asset: Asset {
                version: "2.0",
                generator: format!("floodsph export {}", env!("CARGO_PKG_VERSION")),
            },
            scene: 0,
            scenes: [Scene { nodes: Vec::new() }],
            nodes: Vec::new(),
            meshes: Vec::new(),
            materials: Vec::new(),
            accessors: Vec::new(),
            buffer_views: Vec::new(),
            buffers: [Buffer {
                byte_length: binary_length,
            }],
        };
        for (k, part) in parts.iter().enumerate() {
            let k = k as u32;
            let mut offset = part.offset;
            let first_view = document.buffer_views.len() as u32;
            for (length, target) in
                part.lengths()
                    .into_iter()
                    .zip([ARRAY_BUFFER, ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER])
            {
                document.buffer_views.push(BufferView {
                    buffer: 0,
                    byte_offset: offset,
                    byte_length: length,
                    target,
                });
                offset += length;
            }
            let vertices = part.mesh.positions.len() as u64;
            let (low, high) = part.bounds;
            document.accessors.extend([
                Accessor {
                    buffer_view: first_view,
                    component_type: FLOAT,
                    count: vertices,
                    kind: "VEC3",
                    min: Some(low),
                    max: Some(high),
                },
                Accessor {
                    buffer_view: first_view + 1,
                    component_type: FLOAT,
                    count: vertices,
                    kind: "VEC3",
                    min: None,
                    max: None,
                },
                Accessor {
                    buffer_view: first_view + 2,
                    component_type: UNSIGNED_INT,
                    count: part.mesh.triangles.len() as u64 * 3,
                    kind: "SCALAR",
                    min: None,
                    max: None,
                },
            ]);
            let water = part.role == MeshRole::Water;
            let [r, g, b] = part.look.diffuse;
            document.materials.push(Material {
                name: part.name,
                pbr: Pbr {
                    base_color: [r, g, b, part.look.opacity],
                    metallic: 0.0,
                    roughness: if water { 0.1 } else { 0.8 },
                },
                alpha_mode: if part.look.opacity < 1.0 {
                    "BLEND"
                } else {
                    "OPAQUE"
                },
                double_sided: water,
            });
            document.meshes.push(Mesh {
                name: part.name,
                primitives: [Primitive {
                    attributes: Attributes {
                        position: 3 * k,
                        normal: 3 * k + 1,
                    },
                    indices: 3 * k + 2,
                    material: k,
                    mode: TRIANGLES,
                }],
            });
            document.nodes.push(Node {
                name: part.name,
                mesh: k,
            });
            document.scenes[0].nodes.push(k);
        }
        document
    }
}
