"""Render one floodsph COLLADA frame (city model + water surface) to a PNG with Blender, headless.

Run by `make preview` (see the Makefile), or by hand:

    blender --background --factory-startup --python-exit-code 2 --python tools/preview.py -- \
        --dae out/city/dae/frame_000030.dae --out frame_000030.png [--samples 16] \
        [--resolution 960 540] [--azimuth 252] [--elevation 65] [--water-name water]

What it does: starts from an empty scene, imports the file with Blender's COLLADA importer
(`bpy.ops.wm.collada_import`), gives the water a blue translucent principled BSDF and the model
a matte grey one, frames a camera from the imported objects' extent (a high oblique view from
the south-south-west by default, world Z up: the reservoir basin at the low-x end on the left,
the district beyond), adds a sun and a sky-coloured world, renders with Cycles on the CPU and
writes the PNG through a temporary file renamed into place (no partial output).

What it does not do: animation (one file, one image), GPU rendering, denoising when this Blender
build lacks OpenImageDenoise (Debian's 3.4 lacks it; we then render without it), any check that the
file is a floodsph export beyond "it imports and holds meshes".

Errors print one line `error: ...` on stderr, as the floodsph binaries do, and exit with code 2
for bad input (missing file, failed import, nothing to render, bad arguments) or 1 when a
render of good input wrote no image.
"""

import argparse
import math
import os
import sys
import time

import bpy
from mathutils import Vector

# The floodsph binaries' exit codes (src/cli.rs): 2 for bad input or usage, 1 for a run that
# failed on good input.
EXIT_BAD_INPUT = 2
EXIT_RUNTIME = 1


def fail(message, code=EXIT_BAD_INPUT):
    # One line, as the binaries print it, then leave at once: a SystemExit raised inside
    # Blender's --python script would be reported as a traceback, or Blender would go on to its
    # shutdown messages.
    print(f"error: {message}", file=sys.stderr, flush=True)
    os._exit(code)


class Parser(argparse.ArgumentParser):
    def error(self, message):
        fail(message)


def parse_args():
    argv = sys.argv[sys.argv.index("--") + 1 :] if "--" in sys.argv else []
    parser = Parser(prog="preview.py", description=__doc__.splitlines()[0])
    parser.add_argument("--dae", required=True, help="the COLLADA file (from `export`)")
    parser.add_argument("--out", required=True, help="the PNG to write")
    parser.add_argument("--samples", type=int, default=16, help="Cycles samples per pixel")
    parser.add_argument(
        "--resolution", type=int, nargs=2, default=(960, 540), metavar=("W", "H")
    )
    parser.add_argument(
        "--azimuth", type=float, default=252.0,
        help="where the camera stands, degrees from +x toward +y (225: south-west)",
    )
    parser.add_argument(
        "--elevation", type=float, default=65.0, help="camera height, degrees above the horizon"
    )
    parser.add_argument(
        "--water-name", default="water", help="name of the water object (export's --water-name)"
    )
    args = parser.parse_args(argv)
    if args.samples < 1:
        fail(f"--samples: expected a positive number of samples, got {args.samples}")
    w, h = args.resolution
    if not (16 <= w <= 16384 and 16 <= h <= 16384):
        fail(f"--resolution: expected W H between 16 and 16384 pixels, got {w} {h}")
    if not args.out.lower().endswith(".png"):
        fail(f"--out {args.out}: expected a file name ending in .png")
    return args


def import_dae(path):
    if not os.path.isfile(path):
        fail(f"{path}: no such file (run `make demo` to write the COLLADA frames)")
    bpy.ops.wm.read_factory_settings(use_empty=True)
    try:
        result = bpy.ops.wm.collada_import(filepath=os.path.abspath(path))
    except RuntimeError as err:
        reason = str(err).strip().splitlines()[-1].replace(" (see Blender Console)", "")
        fail(f"{path}: COLLADA import failed: {reason} (the parser's messages precede this line)")
    if "FINISHED" not in result:
        fail(f"{path}: COLLADA import failed ({', '.join(sorted(result))})")
    meshes = [o for o in bpy.data.objects if o.type == "MESH" and len(o.data.polygons) > 0]
    if not meshes:
        fail(f"{path}: no mesh objects with faces after import (expected the model and/or water)")
    return meshes


def world_bbox(objects):
    corners = [o.matrix_world @ Vector(c) for o in objects for c in o.bound_box]
    lo = Vector((min(c.x for c in corners), min(c.y for c in corners), min(c.z for c in corners)))
    hi = Vector((max(c.x for c in corners), max(c.y for c in corners), max(c.z for c in corners)))
    return lo, hi


def principled(name, color, roughness, transmission=0.0, alpha=1.0, ior=1.45):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    bsdf = mat.node_tree.nodes.get("Principled BSDF")
    bsdf.inputs["Base Color"].default_value = (*color, 1.0)
    bsdf.inputs["Roughness"].default_value = roughness
    bsdf.inputs["Transmission"].default_value = transmission
    bsdf.inputs["IOR"].default_value = ior
    bsdf.inputs["Alpha"].default_value = alpha
    if alpha < 1.0:
        mat.blend_method = "BLEND"
    return mat


def set_material(obj, mat):
    obj.data.materials.clear()
    obj.data.materials.append(mat)


def setup_materials(meshes, water_name):
    # The export's own materials (blinn/lambert) come in as principled BSDFs with alpha 0.6 for
    # the water; alpha blending alone reads as a flat tint in Cycles, so the water gets a
    # transmissive shader with a blue tint and a little roughness (less noise at few samples),
    # keeping some alpha so the streets under shallow water stay visible.
    water = principled(
        "preview-water", (0.05, 0.30, 0.80), roughness=0.15, transmission=0.7, alpha=0.85, ior=1.33
    )
    model = principled("preview-model", (0.45, 0.45, 0.45), roughness=0.9)
    waters = []
    for obj in meshes:
        if obj.name.split(".")[0] == water_name:
            set_material(obj, water)
            waters.append(obj)
        else:
            set_material(obj, model)
            sharpen(obj)
    return waters


def sharpen(obj):
    # The export writes area-weighted vertex normals for the model (docs/collada.md, Limits),
    # which shade buildings as rounded blobs. Drop them and let Blender split the normals at
    # edges sharper than 30°: walls and roofs come out flat, as they are.
    mesh = obj.data
    if mesh.has_custom_normals:
        mesh.free_normals_split()
        bpy.context.view_layer.objects.active = obj
        obj.select_set(True)
        bpy.ops.mesh.customdata_custom_splitnormals_clear()
        obj.select_set(False)
    mesh.use_auto_smooth = True
    mesh.auto_smooth_angle = math.radians(30.0)


def fit_points(meshes):
    # The bounding box's upper corners float above empty ground (few buildings reach the top
    # height) and would frame the picture loosely; the model's own vertices frame it tightly.
    # A mesh too big to walk in Python (the water: hundreds of thousands of vertices) gives its
    # bounding-box corners instead; the water lies low, inside the model's footprint, anyway.
    points = []
    for obj in meshes:
        if len(obj.data.vertices) <= 200_000:
            points.extend(obj.matrix_world @ v.co for v in obj.data.vertices)
        else:
            points.extend(obj.matrix_world @ Vector(b) for b in obj.bound_box)
    return points


def look_at(obj, target):
    direction = target - obj.location
    obj.rotation_euler = direction.to_track_quat("-Z", "Y").to_euler()


def setup_camera(meshes, azimuth_deg, elevation_deg, margin):
    lo, hi = world_bbox(meshes)
    size = hi - lo
    # Looking at the middle of the footprint, low down: the buildings then rise into the upper
    # part of the picture instead of pushing the ground out of its bottom edge.
    target = Vector((lo.x + 0.5 * size.x, lo.y + 0.5 * size.y, lo.z + 0.15 * size.z))
    view_from = from_angles(azimuth_deg, elevation_deg)
    extent = size.length
    cam_data = bpy.data.cameras.new("preview-camera")
    cam_data.lens = 35.0
    cam_data.clip_start = 0.1
    cam_data.clip_end = 10.0 * extent
    cam = bpy.data.objects.new("preview-camera", cam_data)
    bpy.context.scene.collection.objects.link(cam)
    bpy.context.scene.camera = cam
    cam.location = target + extent * view_from
    look_at(cam, target)
    # Blender's own fit: the position, along the view direction, at which every bounding-box
    # corner is just inside the frame (the aspect ratio comes from the render resolution, set
    # before this). Then back off by the margin so nothing touches the edges.
    bpy.context.view_layer.update()
    flat = [x for c in fit_points(meshes) for x in c]
    fitted, _scale = cam.camera_fit_coords(bpy.context.evaluated_depsgraph_get(), flat)
    forward = (target - cam.location).normalized()
    depth = (target - fitted).dot(forward)
    cam.location = fitted - forward * depth * margin
    return cam


def from_angles(azimuth_deg, elevation_deg):
    """Unit vector toward azimuth (degrees from +x toward +y) and elevation above the horizon."""
    azimuth, elevation = math.radians(azimuth_deg), math.radians(elevation_deg)
    return Vector(
        (
            math.cos(elevation) * math.cos(azimuth),
            math.cos(elevation) * math.sin(azimuth),
            math.sin(elevation),
        )
    )


def sun_direction(azimuth_deg, elevation_deg):
    """Direction the light travels, for a sun standing at that azimuth and elevation."""
    return -from_angles(azimuth_deg, elevation_deg)


def setup_light_and_world():
    sun_data = bpy.data.lights.new("preview-sun", type="SUN")
    sun_data.energy = 3.0
    sun_data.angle = math.radians(2.0)
    sun = bpy.data.objects.new("preview-sun", sun_data)
    bpy.context.scene.collection.objects.link(sun)
    # From the west-north-west, 55° high: the west faces the camera sees are lit, the south
    # faces shaded (the buildings read as blocks), and shadows fall east-south-east into the
    # district rather than over the water in the basin and the first streets.
    sun.rotation_euler = sun_direction(160.0, 55.0).to_track_quat("-Z", "Y").to_euler()

    world = bpy.data.worlds.new("preview-world")
    world.use_nodes = True
    bg = world.node_tree.nodes.get("Background")
    bg.inputs["Color"].default_value = (0.55, 0.70, 0.90, 1.0)
    bg.inputs["Strength"].default_value = 0.5
    bpy.context.scene.world = world


def setup_render(args):
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    cycles = scene.cycles
    cycles.device = "CPU"
    cycles.samples = args.samples
    cycles.use_adaptive_sampling = False
    # Few samples: cap the bounces and clamp fireflies from the refractive water.
    cycles.max_bounces = 6
    cycles.transmission_bounces = 4
    cycles.transparent_max_bounces = 8
    cycles.sample_clamp_indirect = 3.0
    cycles.blur_glossy = 1.0
    cycles.caustics_reflective = False
    cycles.caustics_refractive = False
    import _cycles

    denoise = bool(getattr(_cycles, "with_openimagedenoise", False))
    cycles.use_denoising = denoise
    if denoise:
        cycles.denoiser = "OPENIMAGEDENOISE"
    if not denoise:
        smooth_noise(scene)
    scene.render.resolution_x, scene.render.resolution_y = args.resolution
    scene.render.resolution_percentage = 100
    scene.render.film_transparent = False
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.color_mode = "RGB"
    scene.render.image_settings.color_depth = "8"
    scene.render.image_settings.compression = 90
    scene.render.use_file_extension = False
    # No metadata (date, render time, file name, host...) in the PNG: the same frame then gives
    # the same bytes; the pixels already are the same from run to run (fixed sampling seed).
    for name in dir(scene.render):
        if name.startswith("use_stamp"):
            setattr(scene.render, name, False)
    return denoise


def smooth_noise(scene):
    # Without a denoiser a 16-sample image is grainy, and grain is most of a PNG's size. An
    # edge-preserving (bilateral) blur in the compositor, guided by the image itself, smooths
    # the flat walls and the ground but keeps building edges and the water's outline.
    scene.use_nodes = True
    tree = scene.node_tree
    tree.nodes.clear()
    layers = tree.nodes.new("CompositorNodeRLayers")
    blur = tree.nodes.new("CompositorNodeBilateralblur")
    blur.iterations = 2
    blur.sigma_color = 0.15
    blur.sigma_space = 3.0
    out = tree.nodes.new("CompositorNodeComposite")
    tree.links.new(layers.outputs["Image"], blur.inputs["Image"])
    tree.links.new(layers.outputs["Image"], blur.inputs["Determinator"])
    tree.links.new(blur.outputs["Image"], out.inputs["Image"])


def render(path):
    out = os.path.abspath(path)
    tmp = out + ".tmp"
    os.makedirs(os.path.dirname(out), exist_ok=True)
    bpy.context.scene.render.filepath = tmp
    bpy.ops.render.render(write_still=True)
    if not os.path.isfile(tmp):
        fail(f"{path}: Blender rendered but wrote no image", EXIT_RUNTIME)
    os.replace(tmp, out)


def main():
    args = parse_args()
    start = time.monotonic()
    meshes = import_dae(args.dae)
    imported = time.monotonic()
    waters = setup_materials(meshes, args.water_name)
    denoise = setup_render(args)
    setup_camera(meshes, args.azimuth, args.elevation, margin=0.08)
    setup_light_and_world()
    render(args.out)
    done = time.monotonic()
    triangles = sum(len(o.data.polygons) for o in meshes)
    print(
        f"preview: {args.out}: {args.resolution[0]}x{args.resolution[1]}, {args.samples} samples"
        f" (denoising {'on' if denoise else 'off: not in this build'}), {len(meshes)} objects"
        f" ({'with' if waters else 'no'} water), {triangles} faces;"
        f" import {imported - start:.1f} s, render {done - imported:.1f} s",
        flush=True,
    )


main()
