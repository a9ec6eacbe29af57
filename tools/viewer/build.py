"""Assembles the flood viewer: a static page in OUT that plays the .glb frames of GLB_DIR.

Usage: build.py OUT GLB_DIR SCENE.toml
Writes into OUT: index.html (beside this script); viewer.bundle.js, viewer.js and three.js
bundled into one classic script by esbuild (tools/node: `make node-deps`), with three.js's
licence beside it; frames.js, the list of frames with each one's number and time (frame / the
scene's fps); each frame's .glb (a hard link to GLB_DIR's where the file system allows, else a
copy), which the page fetches when served over HTTP; and each frame as frame_NNNNNN.glb.js, its
.glb in base64 inside a script call, which the page loads when opened from disk (file://),
where browsers refuse fetch and ES modules but not classic scripts (a third more bytes than the
.glb). The page works offline either way.
"""
import base64
import json
import os
import pathlib
import re
import shutil
import subprocess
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
shutil.copy(here / "index.html", out / "index.html")
esbuild = here.parent / "node" / "node_modules" / ".bin" / "esbuild"
subprocess.run(
    [str(esbuild), str(here / "viewer.js"), "--bundle", "--format=iife", "--minify",
     "--log-level=warning", f"--outfile={out / 'viewer.bundle.js'}"],
    check=True,
    env={**os.environ, "NODE_PATH": str(three.parent)},
)
shutil.copy(three / "LICENSE", out / "three-LICENSE.txt")
frames = []
for path in files:
    target = out / path.name
    target.unlink(missing_ok=True)
    try:
        os.link(path, target)
    except OSError:
        shutil.copy(path, target)
    script = path.name + ".js"
    encoded = base64.b64encode(path.read_bytes()).decode("ascii")
    (out / script).write_text(f'floodsphFrame("{script}","{encoded}");\n')
    number = int(path.stem.split("_")[1])
    frames.append({"file": path.name, "script": script, "frame": number, "time": number / fps})
manifest = json.dumps({"fps": fps, "frames": frames}, indent=1)
(out / "frames.js").write_text(f"window.floodsphManifest = {manifest};\n")
print(f"viewer: {len(frames)} frames in {out}: open {out / 'index.html'} in a browser, or serve "
      f"the folder (python3 -m http.server -d {out}) and open http://localhost:8000/")
