# bt_probe: `make demo` walks the robot across the default testbed; `make test` runs the suite.
# Both create or update the virtual environment first.

PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp
OUT    ?= runs/demo

INSTALLED := build/installed

.PHONY: venv sysdeps browser demo test lint format bench experiments campaigns campaigns-stress clean \
	installed lint-imports \
	typecheck docs test-pytrees-low

$(STAMP): pyproject.toml
	@command -v $(PYTHON) >/dev/null || { echo "make: install Python 3.11+ ($(PYTHON) not found)"; exit 1; }
	@$(PYTHON) -c 'import sys; sys.exit(sys.version_info < (3, 11))' || { echo "make: bt_probe needs Python 3.11 or newer"; exit 1; }
	@test -x $(PY) || $(PYTHON) -m venv $(VENV) || { echo "make: cannot create a venv; install python3-venv"; exit 1; }
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	@touch $(STAMP)

venv: $(STAMP)

# System programs, installed with apt-get where we are root, else one line says what to
# install: graphviz's `dot` draws trees; Debian's chromium and chromedriver run the report's
# browser test (nothing downloads a browser).
APT_NEED = command -v $(1) >/dev/null 2>&1 || { \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    echo "make: installing $(2) with apt-get"; \
	    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $(2) >/dev/null) \
	      || { echo "make: apt-get could not install $(2); install it (it provides $(1))"; exit 1; }; \
	  else echo "make: install $(2) (it provides $(1)), e.g. sudo apt-get install $(2)"; exit 1; fi; }

sysdeps:
	@$(call APT_NEED,dot,graphviz)

browser:
	@$(call APT_NEED,chromium,chromium)
	@$(call APT_NEED,chromedriver,chromium-driver)

demo: venv sysdeps
	$(VENV)/bin/bt-probe run probe_walk --backend kinematic --testbed experiment-a --seed 0 --out $(OUT) --force
	@echo "demo: the walk's result is in $(OUT)/result.json (details in $(OUT)/record.json)"

# The suite runs twice, on both ends of the py_trees range pyproject.toml declares: in .venv
# on the newest release, then in test-pytrees-low's environment on the oldest.
# --verbosity=0 (over pyproject's -q) shows pytest's header, which names the py_trees run;
# --durations lists the slowest tests, to keep the suite within its time.
test: venv sysdeps browser lint-imports typecheck
	$(VENV)/bin/ruff check .
	BT_PROBE_REQUIRE_BROWSER=1 $(PY) -m pytest --verbosity=0 --durations=15
	@$(MAKE) --no-print-directory test-pytrees-low

# The second environment: the oldest py_trees bt_probe supports (PY_TREES_LOW, the oldest that
# ROS 2 Humble or Jazzy shipped; bt_probe/bt/py_trees_compat.py says what differs), made by uv
# from the package index in build/ and remade when pyproject.toml changes (--seed: with pip, as
# the tests that build wheels expect); its own numba cache.
# It runs every test module but PY_TREES_LOW_SKIP, which lists the ones that do not depend on
# the py_trees release: modules that never import py_trees (kinematics, geometry, posing,
# kernels, models, the collapse detector), and the slow PyBullet, servo-emulator, Dask campaign,
# experiment, browser and wheel modules, whose trees are the shipped walks the kept modules
# already tick on the kinematic robot (test_walk, test_cli, test_behaviours, ...). Everything
# that builds, ticks, draws, exports or records a tree stays: the BT.CPP nodes and gtest cases,
# the loader, scripting and pre-conditions, behaviours, walks, CLI, render, Groot2, btlog.
PY_TREES_LOW      ?= 2.2.1
PY_TREES_LOW_VENV := build/venv-py_trees-$(PY_TREES_LOW)
PY_TREES_LOW_SKIP := \
	tests/test_force_model.py tests/test_geometry.py tests/test_gravity_comp.py \
	tests/test_kinematics.py tests/test_leg_kernels.py tests/test_motion.py tests/test_posing.py \
	tests/test_posing_kernel.py tests/test_robot_model.py tests/test_testbed.py \
	tests/test_urdf.py tests/test_foot_contact.py tests/test_collapse_svm.py tests/test_partial_support.py \
	tests/test_pybullet_backend.py tests/test_dxl_emulator.py tests/test_dxl_physics.py \
	tests/test_servo_backend.py tests/test_hil.py \
	tests/test_groot2.py::test_a_client_polls_a_walk_on_the_servo_backend \
	tests/test_campaign.py tests/test_experiments.py tests/test_report.py tests/test_wheel.py

$(PY_TREES_LOW_VENV)/.installed-stamp: pyproject.toml $(STAMP)
	rm -rf $(PY_TREES_LOW_VENV)
	$(VENV)/bin/uv venv --quiet --seed --python $(PYTHON) $(PY_TREES_LOW_VENV)
	$(VENV)/bin/uv pip install --quiet --python $(PY_TREES_LOW_VENV)/bin/python \
	  -e '.[dev]' 'py_trees==$(PY_TREES_LOW)'
	@touch $@

test-pytrees-low: $(PY_TREES_LOW_VENV)/.installed-stamp sysdeps
	NUMBA_CACHE_DIR=$(CURDIR)/$(PY_TREES_LOW_VENV)/numba-cache $(PY_TREES_LOW_VENV)/bin/python \
	  -m pytest --verbosity=0 --durations=15 $(foreach t,$(PY_TREES_LOW_SKIP),$(if $(findstring ::,$(t)),--deselect,--ignore)=$(t))

# The package laid out as a wheel installs it (behaviours/ and backends/ inside bt_probe/),
# for the tools that read the files rather than import them: import-linter and mypy.
installed: venv
	@rm -rf $(INSTALLED) && mkdir -p build
	@$(PY) -m pip install --no-deps --no-build-isolation --no-index --target $(INSTALLED) . \
	  > build/installed.log 2>&1 || { cat build/installed.log; exit 1; }

# The layers of docs/architecture.md (contracts in pyproject.toml).
lint-imports: installed
	cd $(INSTALLED) && $(CURDIR)/$(VENV)/bin/lint-imports --no-cache $(CURDIR)/pyproject.toml

# mypy at the strictness pyproject.toml states; paths are shown as in the checkout.
typecheck: installed
	@$(VENV)/bin/mypy $(INSTALLED)/bt_probe > build/mypy.log; status=$$?; \
	  sed 's|$(INSTALLED)/bt_probe/behaviours/|behaviours/|; s|$(INSTALLED)/bt_probe/backends/|backends/|; s|$(INSTALLED)/||' build/mypy.log; \
	  exit $$status

lint: venv
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

format: venv
	$(VENV)/bin/ruff format .
	$(VENV)/bin/ruff check --fix .

# The docs site (mkdocs.yml) into build/site. --strict: any warning (a broken link, a page
# left out of the nav, a docstring mkdocstrings cannot read) fails the build. `make test`
# builds it too (tests/test_docs_site.py). NO_MKDOCS_2_WARNING: mkdocs-material's banner.
docs: venv
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict --clean

bench: venv
	$(PY) bench/bench_geometry.py
	$(PY) bench/bench_walk.py
	$(PY) bench/bench_tree.py
	$(PY) bench/bench_svm.py
	$(PY) bench/bench_pybullet.py
	$(PY) bench/bench_servo_bus.py

# Campaigns and experiments walk on Dask workers (the optional extra bt_probe[dask]; the dev
# extra that `make test` installs has it too).
WORKERS ?= 2

# The paper's three experiments (Sec. VII) on PyBullet, on $(WORKERS) workers; each writes
# summary.json and summary.md beside its runs (--force: they replace the last results). A runs
# once from the paper's fixed start and once jittered (the default); B draws 20 k per region.
# A-jitter and B walk both the region-aware probe_walk and the paper's paper_walk, side by side.
experiments: venv
	$(VENV)/bin/bt-probe experiment A --backend pybullet --runs 5 --jitter 0 --workers $(WORKERS) --out runs/experiments/A --force
	$(VENV)/bin/bt-probe experiment A --backend pybullet --runs 20 --jitter 0.02 --tree probe_walk,paper_walk --workers $(WORKERS) --out runs/experiments/A-jitter --force
	$(VENV)/bin/bt-probe experiment B --backend pybullet --runs 20 --tree probe_walk,paper_walk --workers $(WORKERS) --out runs/experiments/B --force
	$(VENV)/bin/bt-probe experiment C --backend pybullet --runs 5 --workers $(WORKERS) --out runs/experiments/C --force

# Both walks over random terrain (docs/experiments/random.md): 1,000 kinematic and 100
# PyBullet terrains each, about two hours on 2 cores. Interrupted, it resumes where it stopped.
campaigns: venv
	$(VENV)/bin/bt-probe campaign probe_walk --terrains random:1000:7 --backend kinematic --workers $(WORKERS) --reports failed --out runs/campaigns/random-kinematic
	$(VENV)/bin/bt-probe campaign paper_walk --terrains random:1000:7 --backend kinematic --workers $(WORKERS) --reports failed --out runs/campaigns/random-kinematic-paper_walk
	$(VENV)/bin/bt-probe campaign probe_walk --terrains random:100:7 --backend pybullet --workers $(WORKERS) --reports failed --out runs/campaigns/random-pybullet
	$(VENV)/bin/bt-probe campaign paper_walk --terrains random:100:7 --backend pybullet --workers $(WORKERS) --reports failed --out runs/campaigns/random-pybullet-paper_walk

# Terrains of other kinds than random:N:7 (docs/experiments/random.md, "Other terrains"):
# crowded (up to 12 patches, sides from 2 cm), and mixed (up to 8 patches, ground that gives
# but holds among the collapsible kinds). `--n 100` is the first 100 of the same set.
STRESS = runs/campaigns/stress
MIXED = styrofoam,balsa,peat,thin_ice,hard_ice,sand,gravel
campaigns-stress: venv
	$(VENV)/bin/bt-probe terrain random --n 300 --seed 11 --max-patches 12 --min-size 0.02 --force --out $(STRESS)/crowded
	$(VENV)/bin/bt-probe terrain random --n 100 --seed 11 --max-patches 12 --min-size 0.02 --force --out $(STRESS)/crowded100
	$(VENV)/bin/bt-probe terrain random --n 200 --seed 12 --max-patches 8 --materials $(MIXED) --force --out $(STRESS)/mixed
	for tree in probe_walk paper_walk; do \
	  $(VENV)/bin/bt-probe campaign $$tree --terrains $(STRESS)/crowded --workers $(WORKERS) --reports failed --out $(STRESS)/crowded-kinematic-$$tree && \
	  $(VENV)/bin/bt-probe campaign $$tree --terrains $(STRESS)/mixed --workers $(WORKERS) --reports failed --out $(STRESS)/mixed-kinematic-$$tree && \
	  $(VENV)/bin/bt-probe campaign $$tree --terrains $(STRESS)/crowded100 --backend pybullet --workers $(WORKERS) --reports failed --out $(STRESS)/crowded-pybullet-$$tree || exit 1; \
	done

# The release: sdist and wheel in dist/. `python -m build` builds the wheel from the sdist, in
# an isolated environment of its own (setuptools from the package index), so a file the sdist
# lacks fails here; tests/test_wheel.py installs a wheel alone and walks it.
.PHONY: dist
dist: venv
	rm -rf dist
	$(PY) -m build --outdir dist .
	@ls -l dist

clean:
	rm -rf runs build .pytest_cache .ruff_cache .mypy_cache .hypothesis
