# The city flood (the default scene): `make -f pipelines/city.mk` from the repository root.
SCENE := scenes/city/flood.toml
MESH := scenes/city/city.obj
GRID_PARAMS := scenes/city/grid.mk
OUT ?= out/city
include pipelines/scene.mk
