# Nearest-face grid parameters of the box tank scene (see pipelines/scene.mk).
# Band = the collision distance d = support radius h of dam_break.toml; cell = h / 2.
GRID_CELL_SIZE := 0.02
GRID_BAND := 0.04
MESH_UP_AXIS := y
MESH_SCALE := 1
