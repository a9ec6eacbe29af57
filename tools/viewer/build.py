"""Assembles the flood viewer: a static page in OUT that plays the .glb frames of GLB_DIR.

Usage: build.py OUT GLB_DIR SCENE.toml
Copies index.html and viewer.js (beside this script), the few three.js files they import (from
tools/node/node_modules/three: `make node-deps`) and the frames into OUT, and writes
OUT/frames.json with each frame's file, number and time (frame / the scene's fps). The page then
works offline from any static server (`python3 -m http.server -d OUT`); browsers refuse ES
modules and fetch from file:// pages, so it needs one. Python's standard library only.
"""
import json
import pathlib
import re
import shutil
import sys
import tomllib

here = pathlib.Path(__file__).resolve().parent
three = here.parent / "node" / "node_modules" / "three"
out, glb_dir, scene_path = (pathlib.Path(a) for a in sys.argv[1:4])
if not three.exists():
    sys.exit(f"error: {three} is missing: run `make node-deps`")
files = sorted(p for p in glb_dir.iterdir() if re.fullmatch(r"frame_\d{6,}\.glb", p.name))
if not files:
    sys.exit(f"error: {glb_dir}: no frame_NNNNNN.glb files (made by `export --format gltf`)")
with open(scene_path, "rb") as f:
    fps = tomllib.load(f)["simulation"]["fps"]

out.mkdir(parents=True, exist_ok=True)
for name in ["index.html", "viewer.js"]:
    shutil.copy(here / name, out / name)
for part in [
    "build/three.module.js",
    "build/three.core.js",
    "examples/jsm/loaders/GLTFLoader.js",
    "examples/jsm/controls/OrbitControls.js",
    "examples/jsm/utils/BufferGeometryUtils.js",
    "examples/jsm/utils/SkeletonUtils.js",
]:
    target = out / "three" / part
    target.parent.mkdir(parents=True, exist_ok=True)
    shutil.copy(three / part, target)
shutil.copy(three / "LICENSE", out / "three" / "LICENSE")
frames = []
for path in files:
    shutil.copy(path, out / path.name)
    number = int(path.stem.split("_")[1])
    frames.append({"file": path.name, "frame": number, "time": number / fps})
(out / "frames.json").write_text(json.dumps({"fps": fps, "frames": frames}, indent=1) + "\n")
print(f"viewer: {len(frames)} frames in {out}; serve it with `python3 -m http.server -d {out}` "
      "and open http://localhost:8000/")
