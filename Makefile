# `make demo` runs the main job, `make test` the lint, type check, docs build and tests.
# Both install the virtual environment from uv.lock (every package, runtime and dev, at
# the locked version and hash) when it is missing or older than pyproject.toml or the lock,
# and say how long that took apart from the job itself.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
UV := $(VENV)/bin/uv
STAMP := $(VENV)/.installed
# Material for MkDocs prints a banner about MkDocs 2 on every build; it is not a warning.
export NO_MKDOCS_2_WARNING := 1

.PHONY: demo test sync lock docs videos bench maps sweeps stress laws clean

# uv installs the lock and is locked in it: a new environment gets that uv from pip, each
# file checked against the lock's hashes, then loses the packages venv seeds it with
# (which uv sync leaves), so that it holds the lock's packages and nothing else.
BOOTSTRAP := { [ -x $(UV) ] || { $(PYTHON) -m venv $(VENV) && \
	$(PYTHON) tests/locked.py uv > $(VENV)/uv-requirement.txt && \
	$(PY) -m pip install --quiet --require-hashes --no-deps -r $(VENV)/uv-requirement.txt && \
	$(UV) pip uninstall --quiet --python $(PY) pip setuptools; }; }

# A lock that no longer matches pyproject.toml stops here, in one line with uv's reason.
LOCK_CHECK := { $(UV) lock --check --quiet 2> $(VENV)/lock-check.txt || { \
	echo "uv.lock does not match pyproject.toml ($$(grep -m1 -o 'cause: .*' \
	$(VENV)/lock-check.txt || head -n1 $(VENV)/lock-check.txt)); allowed: the lock of this \
	pyproject.toml (.venv/bin/uv lock adds what changed, make lock upgrades all)" >&2; \
	exit 1; }; }

$(STAMP): pyproject.toml uv.lock
	@start=$$(date +%s); \
	$(BOOTSTRAP) && $(LOCK_CHECK) && $(UV) sync --locked --extra dev --quiet && \
	touch $(STAMP) && echo "virtual environment: $$(( $$(date +%s) - start )) s"

# The environment made the lock's again (after a package was installed by hand).
sync:
	@$(BOOTSTRAP) && $(LOCK_CHECK) && $(UV) sync --locked --extra dev && touch $(STAMP)

# Every package re-resolved to its newest version allowed by pyproject.toml, into uv.lock;
# then `make test` and `make demo` (docs/development.md, upgrading).
lock:
	@$(BOOTSTRAP) && $(UV) lock --upgrade

demo: $(STAMP)
	$(VENV)/bin/lyapunov-arm demo

# The viewer's test opens a window in a virtual X server (Xvfb and Mesa's software GL),
# the browser viewer's tests drive Debian's headless Chromium: each installed here where
# apt-get runs as root (a fresh CI machine); never a failure, the tests say they skipped.
APT_INSTALL := DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends
test: $(STAMP)
	@command -v Xvfb >/dev/null || { [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null \
		&& apt-get update -qq >/dev/null && $(APT_INSTALL) xvfb libgl1 libglx-mesa0 \
		libgl1-mesa-dri x11-utils >/dev/null; } || echo "Xvfb not found and not installable: the viewer test will be skipped"
	@command -v chromium >/dev/null || { [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null \
		&& apt-get update -qq >/dev/null && $(APT_INSTALL) chromium >/dev/null; } \
		|| echo "chromium not found and not installable: the browser tests will be skipped"
	@$(PY) tests/locked.py check
	@start=$$(date +%s); \
	$(PY) -m ruff check . && $(PY) -m ruff format --check . && $(PY) -m mypy && \
	$(VENV)/bin/mkdocs build --strict --quiet --site-dir site && \
	echo "lint, format, types and docs: $$(( $$(date +%s) - start )) s"
	$(PY) -m pytest -q

# The documentation site, into site/ (ignored by git).
docs: $(STAMP)
	$(VENV)/bin/mkdocs build --strict --site-dir site

# The side-by-side videos: Scenario 2's two avoidance variants, and its two laws.
videos: $(STAMP)
	$(VENV)/bin/lyapunov-arm render scenario2 --compare paper,clearance --ghost --quiet
	$(VENV)/bin/lyapunov-arm render scenario2 --avoidance clearance --compare lyapunov,cbf \
		--ghost --quiet

bench: $(STAMP)
	$(PY) -m benchmarks --json renders/bench.json
	$(PY) -m benchmarks --laws --json renders/bench-laws.json
	$(PY) -m benchmarks --kernels --json renders/bench-kernels.json
	$(PY) -m benchmarks --obstacles --json renders/bench-obstacles.json
	$(PY) -m benchmarks --map --json renders/scenario2-paper-lyapunov-bench-map.json
	$(PY) -m benchmarks --physics-map --avoidance clearance --grid 50 \
		--json renders/scenario2-clearance-lyapunov-bench-physics-map.json
	$(PY) -m benchmarks --sizing --json renders/bench-sizing.json
	$(PY) -m benchmarks --viewer --json renders/bench-viewer.json

# Physics maps: every cell of a 50 x 50 map of Scenario 2 as a 40 s MuJoCo run, both
# variants and the trapped example (about 3 minutes on 2 cores), Scenario 3's and the
# five-link example's (about 3 minutes more), the pillar example's and the table
# example's (about 3 minutes more each), and the CBF law's (a QP a step in Python: about
# 20 minutes more), beside the kinematic map of the same cells.
maps: $(STAMP)
	$(PY) -m sim sweep scenario2 --mode dynamic --grid 50
	$(PY) -m sim sweep scenario2 --mode dynamic --grid 50 --avoidance clearance
	$(PY) -m sim sweep models/examples/scenario2-trapped.toml --mode dynamic --grid 50
	$(PY) -m sim sweep scenario3 --mode dynamic --grid 50 --avoidance clearance
	$(PY) -m sim sweep models/examples/scenario2-five-links.toml --mode dynamic --grid 50 \
		--avoidance clearance
	$(PY) -m sim sweep models/examples/scenario2-pillar.toml --mode dynamic --grid 50 \
		--avoidance clearance
	$(PY) -m sim sweep models/examples/scenario3-table.toml --mode dynamic --grid 50 \
		--avoidance clearance
	$(PY) -m sim sweep scenario2 --mode dynamic --grid 50 --avoidance clearance --law cbf

# The kinematic maps and parameter sweeps (a few minutes on 2 cores).
sweeps: $(STAMP)
	$(PY) -m sim sweep scenario1
	$(PY) -m sim sweep scenario2
	$(PY) -m sim sweep scenario2 --avoidance clearance
	$(PY) -m sim sweep scenario2 --avoidance clearance --law cbf --only roa
	$(PY) -m sim sweep models/examples/scenario2-trapped.toml --only roa

# Physics under stress: each axis from the scenarios' own starts, then torque limit x
# noise crossed over 21 starts of Scenario 2, 40 s runs (a few minutes on 2 cores).
stress: $(STAMP)
	$(PY) -m sim stress scenario1 --t-final 20 --tolerance 0.05 --quiet
	$(PY) -m sim stress scenario2 --avoidance clearance --quiet
	$(PY) -m sim stress scenario2 --avoidance clearance --quiet --starts 20 --t-final 40 \
		--cross torque_limit=2000,5000,10000,20000 --cross noise=0,1e-5,1e-4

# Every registered law on the same physics (ideal, torque limits, noise), both scenarios,
# and the CBF filter's kinematic-against-dynamic comparison; then the obstacle examples
# (docs/obstacles.md): each law, mode and variant, a run report each (about 3 minutes on
# 2 cores, most of it the CBF law's QPs on MuJoCo). A run that stops early exits 1 and
# still writes its report; any other failure stops the target.
OBSTACLE_EXAMPLES := scenario2-pillar scenario2-crossing open-space-discs \
	scenario2-shelf scenario3-table scenario2-crate
laws: $(STAMP)
	$(PY) -m sim compare-laws scenario2 --avoidance clearance --quiet
	$(PY) -m sim compare-laws scenario1 --quiet
	$(PY) -m sim compare scenario2 --avoidance clearance --law cbf --no-convergence
	@for name in $(OBSTACLE_EXAMPLES); do for law in lyapunov cbf apf; do \
		for variant in paper clearance; do for mode in kinematic dynamic; do \
		$(PY) -m sim run models/examples/$$name.toml --law $$law --avoidance $$variant \
			--mode $$mode --json renders/$$name-$$variant-$$law-$$mode.json \
			|| [ $$? = 1 ] || exit 1; \
		done; done; done; done
	@for mode in kinematic dynamic; do \
		$(PY) -m sim run models/examples/scenario2-pillar-trapped.toml --mode $$mode \
			--json renders/scenario2-pillar-trapped-paper-lyapunov-$$mode.json \
			|| [ $$? = 1 ] || exit 1; \
	done

# numba's cache files too: an index that names a module since moved fails to load.
clean:
	rm -rf $(VENV) site .pytest_cache .mypy_cache .ruff_cache *.egg-info
	find controller sim benchmarks tests models -name '*.nb[ic]' -delete
