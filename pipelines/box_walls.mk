# The box-tank dam break with the volume-map walls: `make -f pipelines/box_walls.mk`. The same
# grid parameters (and so the same cached grid, map included) as pipelines/box.mk.
SCENE := scenes/box/dam_break_walls.toml
MESH := scenes/box/box.obj
GRID_PARAMS := scenes/box/grid.mk
OUT ?= out/box_walls
include pipelines/scene.mk
