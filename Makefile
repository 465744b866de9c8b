# bt_probe: `make demo` walks the robot across the default testbed; `make test` runs the suite.
# Both create or update the virtual environment first.

PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp
OUT    ?= runs/demo

INSTALLED := build/installed

.PHONY: venv sysdeps browser demo test lint format bench experiments campaigns clean installed lint-imports \
	typecheck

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

test: venv sysdeps browser lint-imports typecheck
	$(VENV)/bin/ruff check .
	BT_PROBE_REQUIRE_BROWSER=1 $(PY) -m pytest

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

# The shipped walk over random terrain (docs/experiments/random.md): 1,000 kinematic and 100
# PyBullet terrains. Interrupted, it resumes where it stopped.
campaigns: venv
	$(VENV)/bin/bt-probe campaign --terrains random:1000:7 --backend kinematic --workers $(WORKERS) --out runs/campaigns/random-kinematic
	$(VENV)/bin/bt-probe campaign --terrains random:100:7 --backend pybullet --workers $(WORKERS) --out runs/campaigns/random-pybullet

clean:
	rm -rf runs build .pytest_cache .ruff_cache .mypy_cache .hypothesis
