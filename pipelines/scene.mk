# One scene through the whole pipeline: preprocess -> simulate -> reconstruct -> export.
#
# Usage (from the repository root; the per-scene makefiles beside this one set the variables):
#   make -f pipelines/scene.mk SCENE=... MESH=... GRID_PARAMS=... OUT=... [target]
#
#   SCENE        the scene file (simulation parameters: physics, time, fluid, collision)
#   MESH         the obstacle mesh (OBJ)
#   GRID_PARAMS  a make fragment setting GRID_CELL_SIZE, GRID_BAND, MESH_UP_AXIS, MESH_SCALE,
#                and, for a scene with collision.method = "volume-map", GRID_SUPPORT_RADIUS (the
#                scene's h: the grid then holds the boundary volume map for it) and FLUID_SIDE
#   OUT          where artifacts go
#   BIN          where the binaries are (default target/release; `make build` makes them)
#
# The nearest-face grid is the expensive, cached artifact: it depends only on the mesh and on
# GRID_PARAMS, never on the scene file, so changing viscosity or duration does not rebuild it,
# while changing the mesh or the cell size does.

BIN ?= target/release
include $(GRID_PARAMS)

GRID := $(OUT)/model.grid
FRAMES := $(OUT)/frames
SURFACES := $(OUT)/surfaces
DAE := $(OUT)/dae
GLB := $(OUT)/glb

.PHONY: all grid frames surfaces dae glb
all: dae
grid: $(GRID)
frames: $(FRAMES)/.complete
surfaces: $(SURFACES)/.complete
dae: $(DAE)/.complete
glb: $(GLB)/.complete

$(GRID): $(MESH) $(GRID_PARAMS)
	@mkdir -p $(OUT)
	$(BIN)/preprocess $(MESH) -o $@ --cell-size $(GRID_CELL_SIZE) --band $(GRID_BAND) \
	  --up-axis $(MESH_UP_AXIS) --scale $(MESH_SCALE) \
	  $(if $(GRID_SUPPORT_RADIUS),--support-radius $(GRID_SUPPORT_RADIUS) --fluid-side $(FLUID_SIDE))

# Each stage's directory gets a dot-file stamp once it is complete (pyarrow and the later stages
# ignore dot-files); a failed run removes it first, so Make retries.
$(FRAMES)/.complete: $(SCENE) $(GRID) $(MESH)
	@rm -f $@
	$(BIN)/simulate $(SCENE) --grid $(GRID) -o $(FRAMES)
	@touch $@

$(SURFACES)/.complete: $(FRAMES)/.complete $(GRID)
	@rm -f $@
	$(BIN)/reconstruct $(FRAMES) --all --grid $(GRID) -o $(SURFACES)
	@touch $@

$(DAE)/.complete: $(SURFACES)/.complete $(MESH)
	@rm -f $@
	$(BIN)/export --frames $(SURFACES) --model $(MESH) --model-up-axis $(MESH_UP_AXIS) \
	  --model-scale $(MESH_SCALE) -o $(DAE)
	@touch $@

# glTF 2.0 binaries of the same surfaces (`make ... glb`; not part of `all`: COLLADA is the
# default export).
$(GLB)/.complete: $(SURFACES)/.complete $(MESH)
	@rm -f $@
	$(BIN)/export --frames $(SURFACES) --model $(MESH) --model-up-axis $(MESH_UP_AXIS) \
	  --model-scale $(MESH_SCALE) --format gltf -o $(GLB)
	@touch $@
