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
#   SIM_RUN      put before `simulate`: `SIM_RUN="mpirun -np 4" BIN=target/mpi/release` runs
#                the simulation on 4 MPI ranks (`make mpi-build`; docs/simulate.md)
#
# The nearest-face grid is the expensive, cached artifact: it depends only on the mesh, on
# GRID_PARAMS and on the grid file format (pipelines/grid-format), never on the scene file, so
# changing viscosity or duration does not rebuild it, while changing the mesh or the cell size
# does.

BIN ?= target/release
SIM_RUN ?=
# This file's directory (before the include below adds to the list).
PIPELINES := $(dir $(lastword $(MAKEFILE_LIST)))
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

$(GRID): $(MESH) $(GRID_PARAMS) $(PIPELINES)grid-format
	@mkdir -p $(OUT)
	$(BIN)/preprocess $(MESH) -o $@ --cell-size $(GRID_CELL_SIZE) --band $(GRID_BAND) \
	  --up-axis $(MESH_UP_AXIS) --scale $(MESH_SCALE) \
	  $(if $(GRID_SUPPORT_RADIUS),--support-radius $(GRID_SUPPORT_RADIUS) --fluid-side $(FLUID_SIDE))

# Each stage's directory gets a dot-file stamp once it is complete (pyarrow and the later stages
# ignore dot-files); a failed run removes it first, so Make retries.
$(FRAMES)/.complete: $(SCENE) $(GRID) $(MESH)
	@rm -f $@
	$(SIM_RUN) $(BIN)/simulate $(SCENE) --grid $(GRID) -o $(FRAMES)
	@touch $@

# The frame stages: every frame has its own reconstruct and export target
# (frames/frame_NNNNNN.parquet -> surfaces/surface_NNNNNN.ply -> dae/frame_NNNNNN.dae), so
# `make -j N` runs N frames at once, and RUN, put before each of their recipes, hands them to a
# scheduler: RUN='srun --exact -N1 -n1' makes each one a Slurm job step
# (pipelines/slurm.md). The frames are known only once `simulate` has written them: each stage's
# stamp runs Make again on the frames on disk.
RUN ?=
TOP := $(firstword $(MAKEFILE_LIST))
FRAME_IDS = $(patsubst $(FRAMES)/frame_%.parquet,%,$(wildcard $(FRAMES)/frame_*.parquet))
SURFACE_FILES = $(FRAME_IDS:%=$(SURFACES)/surface_%.ply)
DAE_FILES = $(FRAME_IDS:%=$(DAE)/frame_%.dae)
GLB_FILES = $(FRAME_IDS:%=$(GLB)/frame_%.glb)
EXPORT_MODEL = --model $(MESH) --model-up-axis $(MESH_UP_AXIS) --model-scale $(MESH_SCALE)

.PHONY: surface-files dae-files glb-files
# (`@:`, so that Make does not report "nothing to be done" when every frame is up to date.)
surface-files: $(SURFACE_FILES) ; @:
dae-files: $(DAE_FILES) ; @:
glb-files: $(GLB_FILES) ; @:
# A surface depends on the frames' stamp, not on its frame file: a new simulation rewrites every
# frame, and a frame asked for by name (a Slurm array task, say) needs the simulation first. The
# binaries write through a temporary file, so an interrupted recipe leaves nothing to delete, and
# a surface made on the way to a document is kept.
.PRECIOUS: $(SURFACES)/surface_%.ply
$(SURFACES)/surface_%.ply: $(FRAMES)/.complete $(GRID)
	@mkdir -p $(@D)
	$(RUN) $(BIN)/reconstruct $(FRAMES)/frame_$*.parquet --grid $(GRID) -o $@

$(DAE)/frame_%.dae: $(SURFACES)/surface_%.ply $(MESH)
	@mkdir -p $(@D)
	$(RUN) $(BIN)/export $< $(EXPORT_MODEL) -o $@

$(GLB)/frame_%.glb: $(SURFACES)/surface_%.ply $(MESH)
	@mkdir -p $(@D)
	$(RUN) $(BIN)/export $< $(EXPORT_MODEL) --format gltf -o $@

# The frame stages' stamps, once all their frames are made. Their frames' files are also their
# prerequisites where the frames are already on disk, so that a later `make` remakes a file
# that is missing or stale, alone.
$(SURFACES)/.complete: $(FRAMES)/.complete $(GRID) $(SURFACE_FILES)
	@rm -f $@
	@$(MAKE) --no-print-directory -f $(TOP) surface-files
	@mkdir -p $(@D) && touch $@

$(DAE)/.complete: $(SURFACES)/.complete $(MESH) $(DAE_FILES)
	@rm -f $@
	@$(MAKE) --no-print-directory -f $(TOP) dae-files
	@mkdir -p $(@D) && touch $@

# glTF 2.0 binaries of the same surfaces (`make ... glb`; not part of `all`: COLLADA is the
# default export).
$(GLB)/.complete: $(SURFACES)/.complete $(MESH) $(GLB_FILES)
	@rm -f $@
	@$(MAKE) --no-print-directory -f $(TOP) glb-files
	@mkdir -p $(@D) && touch $@
