"""Reads a floodsph frames directory with pandas/pyarrow as a user would, and checks it.

Usage: check_frames.py OUT FRAMES PARTICLES SCENE_HASH
Checks: the directory reads as one table (dot/underscore files ignored) with the documented
dtypes, sorted by frame then id; one frame reads alone by file and by filter; the metadata holds
the scene JSON, its hash and the units. Prints `frame <i> <rows> <max x repr>` per frame for the
Rust side to compare with its own values.
"""
import json
import pathlib
import sys

import pandas as pd
import pyarrow.parquet as pq

out = pathlib.Path(sys.argv[1])
frames, particles, scene_hash = int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]

df = pd.read_parquet(out)
expected = {
    "frame": "uint32", "time": "float64", "id": "uint32",
    "x": "float32", "y": "float32", "z": "float32",
    "vx": "float32", "vy": "float32", "vz": "float32",
    "density": "float32", "pressure": "float32",
}
assert list(df.columns) == list(expected), list(df.columns)
for column, dtype in expected.items():
    assert str(df[column].dtype) == dtype, (column, df[column].dtype)
assert len(df) == frames * particles, (len(df), frames, particles)
assert sorted(df.frame.unique().tolist()) == list(range(frames))
# File names sort in frame order, and rows within a file are sorted by id.
assert df.frame.is_monotonic_increasing, "frames out of order"
for frame, group in df.groupby("frame"):
    assert group.id.is_monotonic_increasing and group.id.is_unique, frame
    assert group.time.nunique() == 1, frame

last = frames - 1
alone = pd.read_parquet(out / f"frame_{last:06d}.parquet")
filtered = pd.read_parquet(out, filters=[("frame", "==", last)])
whole = df[df.frame == last].reset_index(drop=True)
pd.testing.assert_frame_equal(alone, whole)
pd.testing.assert_frame_equal(filtered.reset_index(drop=True), whole)

metadata = pq.read_schema(out / "frame_000000.parquet").metadata
scene = json.loads(metadata[b"floodsph.scene"])
assert scene["particle_spacing"] > 0 and "physics" in scene, scene.keys()
assert metadata[b"floodsph.scene_hash"].decode() == scene_hash
assert metadata[b"floodsph.format_version"] == b"1"
units = json.loads(metadata[b"floodsph.units"])
assert units["x"] == "m" and units["vx"] == "m/s" and units["pressure"] == "Pa", units

for frame, group in df.groupby("frame"):
    print("frame", frame, len(group), repr(float(group.x.max())))
