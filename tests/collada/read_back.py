"""Reads a COLLADA file the way a user's Python would, and reports what it found as JSON.

Used by tests/collada.rs (run with the test venv's Python, which has pycollada==0.8):

    python read_back.py FILE.dae

1. pycollada loads FILE strictly: `collada.Collada(path, ignore=[])` raises on any DaeError
   (broken reference, malformed source, unsupported input...). A raise exits non-zero.
2. For each geometry and its triangle sets it reports the counts pycollada sees, every vertex
   position and normal as float32 bit patterns (exact: no decimal round trip through JSON), the
   indices, and whether the normal index equals the vertex index (our shared-index layout).
3. Materials and effects as pycollada interprets them (shading, colours, transparency mode), and
   which geometry and material each scene node binds.
4. pycollada does not check the `count` attributes against the data, so a second pass over the
   XML (ElementTree, the parser pycollada itself uses here) compares every float_array count,
   accessor count x stride and triangles count with the data; mismatches go to
   `count_problems`.
"""

import json
import sys
import xml.etree.ElementTree as ElementTree

import collada
import numpy

NS = "{http://www.collada.org/2005/11/COLLADASchema}"


def bits(array):
    """float64 values (pycollada parses as double) -> float32 bit patterns, flattened."""
    return numpy.asarray(array, dtype=numpy.float64).astype(numpy.float32).view(numpy.uint32).ravel().tolist()


def count_problems(path):
    problems = []
    root = ElementTree.parse(path).getroot()
    arrays = {}
    for array in root.iter(NS + "float_array"):
        values = (array.text or "").split()
        arrays[array.get("id")] = len(values)
        if int(array.get("count")) != len(values):
            problems.append(f"float_array {array.get('id')}: count {array.get('count')} but {len(values)} values")
    for accessor in root.iter(NS + "accessor"):
        source = accessor.get("source", "").lstrip("#")
        needed = int(accessor.get("count")) * int(accessor.get("stride", "1"))
        if source in arrays and arrays[source] != needed:
            problems.append(f"accessor of {source}: count x stride = {needed} but the array has {arrays[source]} values")
    for triangles in root.iter(NS + "triangles"):
        offsets = [int(i.get("offset")) for i in triangles.findall(NS + "input")]
        stride = max(offsets) + 1
        p = triangles.find(NS + "p")
        indices = len((p.text or "").split()) if p is not None else 0
        if int(triangles.get("count")) * 3 * stride != indices:
            problems.append(f"triangles {triangles.get('material')}: count {triangles.get('count')} but {indices} indices")
    return problems


def main(path):
    document = collada.Collada(path, ignore=[])
    asset = document.assetInfo
    report = {
        "up_axis": asset.upaxis,
        "unit_name": asset.unitname,
        "unit_meter": asset.unitmeter,
        "created": asset.created.isoformat() if asset.created else None,
        "modified": asset.modified.isoformat() if asset.modified else None,
        "authoring_tools": [c.authoring_tool for c in asset.contributors],
        "errors": [str(e) for e in document.errors],
        "geometries": [],
        "materials": [],
        "scene_nodes": [],
        "count_problems": count_problems(path),
    }
    for geometry in document.geometries:
        primitives = []
        for primitive in geometry.primitives:
            entry = {
                "kind": type(primitive).__name__,
                "material": primitive.material,
                "triangles": len(primitive),
                "vertices": int(primitive.vertex.shape[0]),
                "normals": int(primitive.normal.shape[0]) if primitive.normal is not None else 0,
                "positions_bits": bits(primitive.vertex),
                "normals_bits": bits(primitive.normal) if primitive.normal is not None else [],
                "vertex_index": numpy.asarray(primitive.vertex_index).ravel().tolist(),
                "normal_index_is_vertex_index": primitive.normal_index is not None
                and bool(numpy.array_equal(primitive.normal_index, primitive.vertex_index)),
            }
            primitives.append(entry)
        report["geometries"].append({"id": geometry.id, "name": geometry.name, "primitives": primitives})
    for material in document.materials:
        effect = material.effect
        report["materials"].append(
            {
                "id": material.id,
                "name": material.name,
                "shading": effect.shadingtype,
                "diffuse": list(effect.diffuse) if isinstance(effect.diffuse, tuple) else None,
                "transparent": list(effect.transparent) if isinstance(effect.transparent, tuple) else None,
                "transparency": effect.transparency,
                "opaque_mode": effect.opaque_mode,
            }
        )
    if document.scene is not None:
        for bound in document.scene.objects("geometry"):
            for primitive in bound.primitives():
                report["scene_nodes"].append(
                    {
                        "geometry": bound.original.id,
                        "material": primitive.material.id if primitive.material is not None else None,
                        "triangles": len(primitive),
                    }
                )
    json.dump(report, sys.stdout)


if __name__ == "__main__":
    main(sys.argv[1])
