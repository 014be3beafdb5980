# Two entry points: `make demo` runs the main job, `make test` runs the whole suite.
# Each creates its own virtual environment on first use.
PYTHON ?= python3.11
VENV := .venv
STAMP := $(VENV)/.installed

.PHONY: demo test paper mismatch campaigns bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install --quiet --upgrade pip
	$(VENV)/bin/pip install --quiet -e '.[test]'
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/taxitest run scenarios/klaf_mpc_crosswind_obstacles.toml --out results/demo

test: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/python -m pytest -q

paper: $(STAMP)
	$(VENV)/bin/taxitest batch scenarios/klaf_*.toml scenarios/runway_*.toml --out results/paper

mismatch: $(STAMP)
	$(VENV)/bin/taxitest mismatch $(foreach c,none obstacles crosswind crosswind_obstacles,scenarios/jsbsim/klaf_c172p_mpc_$(c).toml) --out results/mismatch

campaigns: $(STAMP)
	# exit 1 means some sample failed (the campaigns' findings); only 2 (bad input) stops make
	$(VENV)/bin/taxitest sweep campaigns/paper_crosswind_map.toml || [ $$? -eq 1 ]
	$(VENV)/bin/taxitest sweep campaigns/c172p_wind_obstacles.toml || [ $$? -eq 1 ]
	$(VENV)/bin/taxitest falsify campaigns/falsify_crosswind_obstacles.toml --budget 24 --seeds 0,1,2 --stop-at-violation || [ $$? -eq 1 ]

bench: $(STAMP)
	for b in benchmarks/*.py; do $(VENV)/bin/python $$b || exit 1; done

clean:
	rm -rf $(VENV) results
