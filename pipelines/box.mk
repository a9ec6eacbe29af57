# The paper's cuboid scene, a dam break in the box tank: `make -f pipelines/box.mk`.
SCENE := scenes/box/dam_break.toml
MESH := scenes/box/box.obj
GRID_PARAMS := scenes/box/grid.mk
OUT ?= out/box
include pipelines/scene.mk
