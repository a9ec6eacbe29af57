# Nearest-face grid of the small tank for tests/pipeline_e2e.rs (see pipelines/scene.mk).
# Band = the collision distance d = support radius h = 2 × spacing of tank_dam.toml; cell = h / 4.
GRID_CELL_SIZE := 0.01
GRID_BAND := 0.04
MESH_UP_AXIS := z
MESH_SCALE := 1
