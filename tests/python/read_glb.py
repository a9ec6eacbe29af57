"""Reads a .glb with trimesh (the test venv's), as a Python user would, and prints what it saw.

Usage: read_glb.py FILE.glb
Prints one JSON object: per mesh of the scene (by name), its vertex and face counts, its
vertices (as trimesh holds them, float64 of the file's f32, in the file's Y-up frame) and its
faces. Loaded with process=False, so trimesh neither merges nor reorders vertices: the Rust side
(tests/gltf.rs) compares them with the PLY surface and the model it exported.
"""
import json
import sys

import trimesh

scene = trimesh.load(sys.argv[1], force="scene", process=False)
out = {}
for name, mesh in scene.geometry.items():
    out[name] = {
        "vertices": len(mesh.vertices),
        "faces": len(mesh.faces),
        "positions": mesh.vertices.tolist(),
        "triangles": mesh.faces.tolist(),
    }
print(json.dumps(out))
