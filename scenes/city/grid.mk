# Nearest-face grid parameters of the city scene. Kept apart from the scene file so that Make
# rebuilds the grid only when these or the mesh change (see pipelines/scene.mk).
# Band = the collision distance d = support radius h = 1.2 m of flood.toml; cell = h / 2.
# The boundary volume map for that h, water outside the buildings (flood.toml's walls).
GRID_CELL_SIZE := 0.6
GRID_BAND := 1.2
MESH_UP_AXIS := y
MESH_SCALE := 1
GRID_SUPPORT_RADIUS := 1.2
FLUID_SIDE := outside
