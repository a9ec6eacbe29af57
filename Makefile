# floodsph top-level Makefile. `make demo` and `make test` are the quick start (README).
# Every target works from a clean clone; `make test` installs what the tests need itself.

SHELL := /bin/bash
CARGO ?= cargo
VENV := .venv
PYTHON := $(VENV)/bin/python
# Pinned so that a clean clone gets the versions the tests were written against.
PY_PACKAGES := pandas==2.2.3 pyarrow==18.1.0 numpy==2.1.3 trimesh==4.5.3 pycollada==0.8 matplotlib==3.9.2
# Debian tools used by tests (COLLADA schema + DAEValidator, xmllint, assimp; Chromium for
# the viewer test; Slurm and munge for the frame stages on a scheduler, `make slurm-test`;
# Open MPI, with libclang for the bindings of the `mpi` feature, for `make mpi-test`).
APT_PACKAGES := libxml2-utils opencollada-tools assimp-utils chromium slurm-wlm munge \
	openmpi-bin libopenmpi-dev libclang-dev

# `simulate` on MPI ranks (the `mpi` cargo feature) builds in a target directory of its own,
# so that the lean build's binaries in target/release stay as they are.
MPI_TARGET := target/mpi

# npm packages of the glTF tests and the viewer (tools/node/package.json, pinned by its lock).
NODE_DIR := tools/node

.PHONY: all build mpi-build mpi-test test check demo slurm-test bench bench-floodsph bench-splashsurf report report-quick preview viewer venv apt-deps node-deps clean

all: build

build:
	$(CARGO) build --release --bins

# `simulate` for `mpirun -np N` / `srun` (docs/simulate.md): $(MPI_TARGET)/release/simulate.
mpi-build: apt-deps
	$(CARGO) build --release --features mpi --bins --target-dir $(MPI_TARGET)

# The distributed run against one process (tests/distributed.rs): the same bytes at 2 and 3
# ranks (oversubscribed on 2 cores), a rank killed and --resume. About 5 min from clean (the
# second build of the dependencies), 40 s after; part of `make test`.
mpi-test: apt-deps
	$(CARGO) test --release --features mpi --target-dir $(MPI_TARGET) --test distributed

# A stamp file so the venv is made once; delete .venv to rebuild it.
$(VENV)/.stamp:
	python3 -m venv $(VENV)
	$(PYTHON) -m pip install --quiet --disable-pip-version-check $(PY_PACKAGES)
	touch $@

venv: $(VENV)/.stamp

# A stamp, like the venv: `npm ci` once per lock file.
$(NODE_DIR)/node_modules/.stamp: $(NODE_DIR)/package-lock.json
	npm ci --prefix $(NODE_DIR) --no-audit --no-fund --loglevel=error
	touch $@

node-deps: $(NODE_DIR)/node_modules/.stamp

apt-deps:
	@missing=""; for p in $(APT_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages:$$missing"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing >/dev/null; \
	fi

# Tests run in release mode: the physics tests need it, and one profile builds once.
test: venv apt-deps node-deps
	$(CARGO) test --release --all-targets
	$(MAKE) --no-print-directory report-quick
	$(MAKE) --no-print-directory slurm-test
	$(MAKE) --no-print-directory mpi-test

# The frame stages as Slurm job steps (pipelines/slurm.md), on a Slurm started on this machine
# alone for the test and stopped after it (tools/slurm_local.sh): the same bytes as plain make;
# then the batch script's simulation on 2 MPI ranks in the allocation: the one-process frames.
# About 25 s after the builds; part of `make test`.
slurm-test: build mpi-build apt-deps
	tools/slurm_local.sh target/release $(MPI_TARGET)/release

# What CI would complain about: formatting, lints, then the tests.
check: apt-deps
	$(CARGO) fmt --check
	$(CARGO) clippy --release --all-targets -- -D warnings
	$(CARGO) clippy --release --all-targets --features mpi --target-dir $(MPI_TARGET) -- -D warnings
	$(MAKE) test

# The whole pipeline on the default scene (the city flood), then where to look. DEMO_EXPORT
# chooses the files written: dae (COLLADA, the default), glb (glTF) or both ("dae glb": +8.5 s
# and +460 MB on the demo). The simulation runs alone (its progress bar on the terminal), then
# JOBS frames at a time through reconstruct and export.
DEMO_EXPORT ?= dae
JOBS ?= $(shell nproc)
demo: build
	$(MAKE) --no-print-directory -f pipelines/city.mk frames
	$(MAKE) --no-print-directory -f pipelines/city.mk -j $(JOBS) $(DEMO_EXPORT)
	@echo
	@echo "demo: COLLADA files of the city flood, one per frame: out/city/dae/frame_NNNNNN.dae"
	@echo "      (particles: out/city/frames/*.parquet, surfaces: out/city/surfaces/*.ply)"
	@echo "      gauges and loads: out/city/frames/_gauges.parquet, _loads.parquet; plots:"
	@echo "      make venv && .venv/bin/python examples/pandas/flood_analysis.py out/city/frames out/city/plots"
	@echo "      Blender: File > Import > Collada (.dae), pick e.g. out/city/dae/frame_000030.dae;"
	@echo "      or headless: make preview"
	@echo "      In a browser: make viewer, then open out/city/viewer/index.html"
	@echo "      (or serve it: python3 -m http.server -d out/city/viewer)"

# The flood in a browser: the demo's surfaces as glTF (out/city/glb/) and a static page that
# plays them (out/city/viewer/: three.js bundled beside it, so it needs no network; it opens
# from disk or from any static server).
viewer: build node-deps
	$(MAKE) --no-print-directory -f pipelines/city.mk -j $(JOBS) glb
	python3 tools/viewer/build.py out/city/viewer out/city/glb scenes/city/flood.toml

# Headless Blender renders of a few demo frames (tools/preview.py: Cycles on the CPU). Runs the
# demo first if its COLLADA files are missing, and installs Debian's blender (about 650 MB) if it
# is not there: only here, never for `make test`.
BLENDER ?= blender
PREVIEW_FRAMES ?= 10 30 60
PREVIEW_SAMPLES ?= 16
PREVIEW_RESOLUTION ?= 960 540
PREVIEW_DAE ?= out/city/dae
PREVIEW_DIR ?= out/city/preview

preview:
	@[ -f $(PREVIEW_DAE)/.complete ] || $(MAKE) --no-print-directory demo
	@if ! command -v $(BLENDER) >/dev/null 2>&1; then \
	  echo "installing Debian package: blender (about 650 MB)"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq blender >/dev/null; \
	fi
	@mkdir -p $(PREVIEW_DIR)
	@start=$$(date +%s.%N); n=0; \
	for f in $(PREVIEW_FRAMES); do \
	  name=frame_$$(printf '%06d' $$f); log=$(PREVIEW_DIR)/$$name.log; t0=$$(date +%s.%N); \
	  if ! $(BLENDER) --background --factory-startup --python-exit-code 2 \
	      --python tools/preview.py -- --dae $(PREVIEW_DAE)/$$name.dae \
	      --out $(PREVIEW_DIR)/$$name.png --samples $(PREVIEW_SAMPLES) \
	      --resolution $(PREVIEW_RESOLUTION) >$$log 2>&1; then \
	    grep -m1 '^error: ' $$log \
	      || { echo "error: blender failed on frame $$f:"; tail -n 5 $$log; }; \
	    echo "(Blender's log: $$log)"; exit 2; \
	  fi; \
	  grep '^preview:' $$log; \
	  awk -v a=$$t0 -v b=$$(date +%s.%N) \
	    'BEGIN { printf "  (%.1f s with Blender start-up)\n", b - a }'; \
	  n=$$((n + 1)); \
	done; \
	echo; \
	[ $$n -gt 0 ] \
	  || { echo "error: PREVIEW_FRAMES is empty (expected frame numbers, e.g. 10 30 60)"; exit 2; }; \
	awk -v a=$$start -v b=$$(date +%s.%N) -v n=$$n -v dir=$(PREVIEW_DIR) 'BEGIN { \
	  printf "preview: %d frames in %s/ (frame_NNNNNN.png, Blender logs beside them),", n, dir; \
	  printf " %.1f s per frame\n", (b - a) / n }'

# Benchmarks: floodsph's own (`cargo bench`), then the surface comparison with splashsurf.
# One after the other, even under `make -j`: two benchmarks sharing the cores time each other.
bench:
	$(MAKE) --no-print-directory bench-floodsph
	$(MAKE) --no-print-directory bench-splashsurf

bench-floodsph: build
	$(CARGO) bench

# splashsurf, pinned, is installed outside the repo (a cache shared by clones); never committed.
SPLASHSURF_VERSION := 0.14.1
SPLASHSURF_ROOT ?= $(HOME)/.cache/floodsph-bench/splashsurf
SPLASHSURF := $(SPLASHSURF_ROOT)/bin/splashsurf

$(SPLASHSURF):
	$(CARGO) install splashsurf --version $(SPLASHSURF_VERSION) --locked --root $(SPLASHSURF_ROOT)

# The same particles through floodsph and splashsurf: times, triangles, sphere errors
# (benches/splashsurf.rs). FLOODSPH_BENCH_QUICK=1: only the 100 k cases.
bench-splashsurf: $(SPLASHSURF)
	FLOODSPH_SPLASHSURF=$(SPLASHSURF) $(CARGO) bench --bench splashsurf

# The validation report: docs/report.md, its PNG plots and the CSV behind each
# (examples/report/: the cases; tools/report_plots.py: the plots). 35 minutes of cases on an idle
# 2-core AMD EPYC (2 084 s, of which lobovsky 483 s and the city flood at four spacings 483 s),
# plus the first build of splashsurf. Run it on an otherwise idle machine, since its wall times
# are published.
report: build venv $(SPLASHSURF) mpi-build
	FLOODSPH_SPLASHSURF=$(SPLASHSURF) FLOODSPH_MPI_SIMULATE=$(MPI_TARGET)/release/simulate \
		$(CARGO) run --release --example report -- --out docs
	$(PYTHON) tools/report_plots.py docs/report/figures.json

# The same cases at CI size (out/report-quick.md, out/report-quick/): run by `make test`, so that
# the report's code and plots cannot rot. Its numbers are not the published ones.
report-quick: venv
	$(CARGO) run --release --example report -- --quick --out out
	$(PYTHON) tools/report_plots.py out/report-quick/figures.json

clean:
	$(CARGO) clean
	rm -rf out
