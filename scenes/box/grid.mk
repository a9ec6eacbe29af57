# Nearest-face grid parameters of the box tank scene (see pipelines/scene.mk).
# Band = the collision distance d = support radius h of dam_break.toml; cell = h / 2.
GRID_CELL_SIZE := 0.02
GRID_BAND := 0.04
MESH_UP_AXIS := y
MESH_SCALE := 1
# The boundary volume map for the scene's support radius h = 0.04 m, water inside the tank:
# the grid then serves collision.method = "volume-map" (dam_break_walls.toml) as well as the
# paper's methods, which ignore the map.
GRID_SUPPORT_RADIUS := 0.04
FLUID_SIDE := inside
