//! Judging a COLLADA file against the meshes it should hold, with every tool of
//! tests/collada/validators.rs: the schema (xmllint), DAEValidator, assimp (mesh names and
//! counts) and pycollada (geometries, indices, bit-identical positions and normals).
//!
//! Shared by tests/collada.rs (the writer) and the `export` and pipeline tests (the binaries).
//! Include beside the validators:
//! `#[path = "collada/validators.rs"] mod validators;`
//! `#[path = "common/collada_check.rs"] mod collada_check;`
#![allow(dead_code)]

use crate::validators::{
    assimp_info, dae_validator, pycollada, xmllint_schema, AssimpMesh, Verdict,
};
use floodsph::collada::UpAxis;
use floodsph::surface_mesh::SurfaceMesh;
use serde_json::Value;
use std::path::Path;

/// One geometry the file should hold: its id and the mesh as given to the writer.
pub struct Expected<'a> {
    pub id: &'static str,
    pub mesh: &'a SurfaceMesh,
}

pub fn f32_bits(mesh_values: &[[f32; 3]], up_axis: UpAxis) -> Vec<u64> {
    mesh_values
        .iter()
        .flat_map(|v| up_axis.from_world(*v))
        .map(|c| u64::from(c.to_bits()))
        .collect()
}

pub fn u64s(value: &Value) -> Vec<u64> {
    value
        .as_array()
        .expect("an array")
        .iter()
        .map(|v| v.as_u64().expect("an integer"))
        .collect()
}

/// Runs every tool on `path` and judges it against what was written. assimp and pycollada
/// fail their verdict when they load fine but find other meshes or counts than written.
pub fn judge(path: &Path, expected: &[Expected<'_>], up_axis: UpAxis) -> Vec<Verdict> {
    let mut verdicts = vec![xmllint_schema(path), dae_validator(path)];

    let (mut assimp, info) = assimp_info(path);
    let wanted: Vec<AssimpMesh> = expected
        .iter()
        .map(|e| AssimpMesh {
            name: e.id.to_string(),
            vertices: e.mesh.positions.len(),
            faces: e.mesh.triangles.len(),
        })
        .collect();
    if assimp.ok && info.meshes != wanted {
        assimp.ok = false;
        assimp.output = format!(
            "assimp found meshes {:?}, expected {wanted:?}\n{}",
            info.meshes, assimp.output
        );
    }
    verdicts.push(assimp);

    let (mut python, report) = pycollada(path);
    if let Some(report) = report {
        if let Err(problem) = compare_report(&report, expected, up_axis) {
            python.ok = false;
            python.output = format!("{problem}\n{}", python.output);
        }
    }
    verdicts.push(python);
    verdicts
}

/// pycollada's view of the file against the written meshes: same geometries, triangles,
/// indices, and bit-identical positions and normals (in the file's frame).
pub fn compare_report(
    report: &Value,
    expected: &[Expected<'_>],
    up_axis: UpAxis,
) -> Result<(), String> {
    let problems = report["count_problems"].as_array().unwrap();
    if !problems.is_empty() {
        return Err(format!(
            "count attributes disagree with the data: {problems:?}"
        ));
    }
    if report["up_axis"] != up_axis.as_collada() {
        return Err(format!("up axis {}", report["up_axis"]));
    }
    let geometries = report["geometries"].as_array().unwrap();
    let ids: Vec<&str> = geometries
        .iter()
        .map(|g| g["id"].as_str().unwrap())
        .collect();
    let wanted: Vec<&str> = expected.iter().map(|e| e.id).collect();
    if ids != wanted {
        return Err(format!("geometries {ids:?}, expected {wanted:?}"));
    }
    for (geometry, want) in geometries.iter().zip(expected) {
        let primitives = geometry["primitives"].as_array().unwrap();
        if primitives.len() != 1 {
            return Err(format!("{}: {} primitives", want.id, primitives.len()));
        }
        let p = &primitives[0];
        let triangles = p["triangles"].as_u64().unwrap() as usize;
        if p["kind"] != "TriangleSet" || triangles != want.mesh.triangles.len() {
            return Err(format!("{}: {} {triangles} triangles", want.id, p["kind"]));
        }
        let indices: Vec<u64> = want
            .mesh
            .triangles
            .iter()
            .flatten()
            .map(|&i| i as u64)
            .collect();
        if u64s(&p["vertex_index"]) != indices {
            return Err(format!("{}: triangle indices differ", want.id));
        }
        if p["normal_index_is_vertex_index"] != true {
            return Err(format!("{}: normals not indexed like positions", want.id));
        }
        if u64s(&p["positions_bits"]) != f32_bits(&want.mesh.positions, up_axis) {
            return Err(format!("{}: positions differ", want.id));
        }
        if u64s(&p["normals_bits"]) != f32_bits(&want.mesh.normals, up_axis) {
            return Err(format!("{}: normals differ", want.id));
        }
    }
    let nodes = report["scene_nodes"].as_array().unwrap();
    if nodes.len() != expected.len() {
        return Err(format!("{} scene nodes", nodes.len()));
    }
    for (node, want) in nodes.iter().zip(expected) {
        let material = want.id.replace("-mesh", "-material");
        if node["geometry"] != want.id || node["material"] != material.as_str() {
            return Err(format!(
                "scene node {node} does not bind {} to {material}",
                want.id
            ));
        }
    }
    Ok(())
}

pub fn assert_all_pass(verdicts: &[Verdict], path: &Path) {
    for verdict in verdicts {
        assert!(
            verdict.ok,
            "{} rejected {}:\n{}",
            verdict.tool,
            path.display(),
            verdict.output
        );
    }
}

pub fn pycollada_report(path: &Path) -> Value {
    let (verdict, report) = pycollada(path);
    report.unwrap_or_else(|| panic!("pycollada failed:\n{}", verdict.output))
}

#[allow(unused_imports)]
pub use crate::common::model_as_exported;

/// Asserts that every tool accepts `dae`, a document `export` wrote from `water` (read from its
/// PLY; empty: the model alone) and `model`, and finds exactly those meshes in it.
pub fn assert_export_valid(dae: &Path, water: &SurfaceMesh, model: &SurfaceMesh, up: UpAxis) {
    let mut expected = Vec::new();
    if !water.triangles.is_empty() {
        expected.push(Expected {
            id: "water-mesh",
            mesh: water,
        });
    }
    expected.push(Expected {
        id: "model-mesh",
        mesh: model,
    });
    assert_all_pass(&judge(dae, &expected, up), dae);
}
