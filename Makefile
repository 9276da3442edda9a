# mocapshape: every target makes and uses a local virtual environment (.venv) with only python3 present.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
BLENDER_VENV ?= .venv-blender
OUT ?= out
FIX := data/fixtures

.PHONY: install demo test lint test-blender bench fuzz mutate clean

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet -e '.[test,dask]'
	touch $@

install: $(VENV)/.installed

MS := $(VENV)/bin/mocapshape
WALK := $(FIX)/cmu_131_01_walk.bvh
HOP := $(FIX)/cmu_131_03_hop.bvh

demo: install
	mkdir -p $(OUT)
	$(MS) info $(WALK)
	$(MS) convert $(FIX)/cmu_12_01_walk.bvh --frames 1: -o $(OUT)/walk_positions.csv
	$(MS) distance $(WALK) $(HOP) --frames 1:
	$(MS) align $(WALK) $(HOP) --frames 1: -o $(OUT)/hop_on_walk.bvh --warp $(OUT)/hop_on_walk_warp.json --force
	$(MS) blend $(WALK) $(HOP) --range 1: -w 0.25 -w 0.5 -w 0.75 -o $(OUT)/walk_hop_{w}.bvh --force
	$(MS) close $(FIX)/cmu_12_01_walk.bvh --range 1: -o $(OUT)/walk_loop.bvh --report $(OUT)/walk_loop.json \
		--plot $(OUT)/walk_loop.png --force
	$(MS) render $(WALK) --compare $(OUT)/walk_hop_0.5.bvh --compare $(HOP) --frames 1:480 --size 960x360 \
		-o $(OUT)/walk_blend_hop.gif --force
	$(MS) contacts $(FIX)/cmu_12_01_walk.bvh --frames 1: --plot $(OUT)/walk_contacts.png
	$(MS) blend $(WALK) $(HOP) --range 1: -w 0.5 -o $(OUT)/plain_SRV_blend.bvh --no-footplants --force
	$(MS) blend $(WALK) $(HOP) --range 1: -w 0.5 -o $(OUT)/landmarks_and_footplants.bvh \
		--report $(OUT)/walk_hop_feet.json --force
	$(MS) render $(OUT)/plain_SRV_blend.bvh --compare $(OUT)/landmarks_and_footplants.bvh --frames 240:480 \
		--size 800x250 -o $(OUT)/footplants_before_after.png --force
	$(MS) blend $(WALK) $(HOP) --range 1:400 --transition 1:0.5 -o $(OUT)/walk_into_hop.bvh --force
	@echo "demo outputs are in $(OUT)/"

test: install
	$(PY) -m pytest -q -rs -n 2 --dist loadfile  # -rs: why each test skipped; -n 2: two processes, a file in each

# seeded mutation fuzzer of every command (tests/fuzz/); CI runs 200 cases of each within make test
N ?= 1000
fuzz: install
	$(PY) tests/fuzz/run.py --cases $(N)

$(VENV)/.installed-dev: $(VENV)/.installed
	$(PY) -m pip install --quiet -e '.[test,dask,dev]'
	touch $@

lint: $(VENV)/.installed-dev
	$(VENV)/bin/ruff check mocapshape tests bench
	$(VENV)/bin/ruff format --check mocapshape tests bench
	$(VENV)/bin/mypy

# mutation testing (mutmut) of the core modules, each with its own fast tests; prints each module's score and the
# surviving mutants with file:line (bench/mutate.py). Slow (about an hour on 2 cores), so not part of `make test` or
# CI. MODULES=srv heading picks some; results are kept in build/mutate/ and re-used by the next run.
MODULES ?=
mutate: $(VENV)/.installed-dev
	$(PY) bench/mutate.py $(MODULES)

# Blender's importer lives in its own environment (bpy pins its own numpy); tests call it as a subprocess.
$(BLENDER_VENV)/.installed:
	$(PYTHON) -m venv $(BLENDER_VENV)
	$(BLENDER_VENV)/bin/python -m pip install --quiet bpy
	touch $@

test-blender: install $(BLENDER_VENV)/.installed
	MOCAPSHAPE_BLENDER_PYTHON=$(BLENDER_VENV)/bin/python $(PY) -m pytest -q -m blender

bench: install
	$(PY) -m pip install --quiet -e '.[test,dask,bench]'
	$(PY) bench/bench_startup.py
	$(PY) bench/bench_parse.py
	$(PY) bench/bench_align.py
	$(PY) bench/bench_heading.py
	$(PY) bench/bench_close.py
	$(PY) bench/bench_footplants.py
	$(PY) bench/bench_blend_feet.py
	$(PY) bench/bench_blend_feet.py --geometry directions
	$(PY) bench/bench_batch.py
	$(PY) bench/bench_search.py --dtai
	$(PY) bench/bench_search.py --speed --dtai
	$(PY) bench/bench_render.py

clean:
	rm -rf $(VENV) $(BLENDER_VENV) $(OUT) .pytest_cache
