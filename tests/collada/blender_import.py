"""Imports a COLLADA or glTF file with Blender's own importer and reports what the user would see.

Run by tests/collada.rs (`blender_imports_both_up_axes`) and tests/gltf.rs
(`blender_imports_the_glb`), ignored unless asked for, since they need Debian's `blender`
package:

    blender -b --factory-startup --python blender_import.py -- FILE.dae|FILE.glb

Prints one line `FLOODSPH-REPORT {json}`: the import result and, per mesh object, its vertex
and face counts, material name and alpha (Principled BSDF, where Blender puts the COLLADA
opacity; for glTF the base colour's alpha), whether custom (imported) normals are present, and
world-space vertex coordinates (after Blender applies the file's up axis: glTF's importer turns
the file's Y up into Blender's Z up).
"""

import json
import sys

import bpy

path = sys.argv[sys.argv.index("--") + 1]
bpy.ops.wm.read_factory_settings(use_empty=True)
if path.endswith(".glb"):
    # Debian bookworm's Blender 3.4 glTF importer needs python3-numpy and still calls
    # `np.bool`, which that numpy (1.24) removed: restore the alias it meant.
    import numpy

    if not hasattr(numpy, "bool"):
        numpy.bool = bool
    result = bpy.ops.import_scene.gltf(filepath=path)
else:
    result = bpy.ops.wm.collada_import(filepath=path)
objects = []
for ob in sorted(bpy.context.scene.objects, key=lambda o: o.name):
    if ob.type != "MESH":
        continue
    mesh = ob.data
    material = mesh.materials[0] if mesh.materials else None
    alpha = None
    if material is not None and material.use_nodes:
        bsdf = material.node_tree.nodes.get("Principled BSDF")
        if bsdf is not None:
            alpha = bsdf.inputs["Alpha"].default_value
    world = [ob.matrix_world @ v.co for v in mesh.vertices]
    objects.append(
        {
            "name": ob.name,
            "vertices": len(mesh.vertices),
            "faces": len(mesh.polygons),
            "material": material.name if material is not None else None,
            "alpha": alpha,
            "custom_normals": mesh.has_custom_normals,
            "world": [list(w) for w in world],
        }
    )
print("FLOODSPH-REPORT " + json.dumps({"result": sorted(result), "objects": objects}))
