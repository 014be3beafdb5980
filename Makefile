# Two entry points: `make demo` runs the main job, `make test` runs the whole suite.
# Each creates its own virtual environment on first use.
PYTHON ?= python3.11
VENV := .venv
STAMP := $(VENV)/.installed

.PHONY: demo test paper mismatch campaigns bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install --quiet --upgrade pip
	$(VENV)/bin/pip install --quiet -e '.[test,nlp]'
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/taxitest run scenarios/klaf_mpc_crosswind_obstacles.toml --out results/demo

test: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/python -m pytest -q

# The paper table (README "Results"): each MPC condition at N = 20 and 60, one linearisation, SQP to
# convergence and IPOPT (scenarios/paper/ holds the variants of each base file), then PID-CBF and the runway
# pair. Exits 0 when every run's outcome is the one its scenario expects.
PAPER_MPC := none obstacles crosswind crosswind_obstacles crosswind_no_observer crosswind_obstacles_no_observer \
	crosswind_paper_bounds crosswind_no_ref_cbf
PAPER_ROWS := $(foreach c,$(PAPER_MPC),scenarios/klaf_mpc_$(c).toml \
	$(foreach v,sqp ipopt n60 n60_sqp n60_ipopt,scenarios/paper/klaf_mpc_$(c)_$(v).toml)) \
	$(wildcard scenarios/klaf_pid_*.toml) $(wildcard scenarios/runway_*.toml)

paper: $(STAMP)
	$(VENV)/bin/taxitest batch $(PAPER_ROWS) --out results/paper

mismatch: $(STAMP)
	$(VENV)/bin/taxitest mismatch $(foreach c,none obstacles crosswind crosswind_obstacles,scenarios/jsbsim/klaf_c172p_mpc_$(c).toml) --out results/mismatch

campaigns: $(STAMP)
	# exit 1 means some sample failed (the campaigns' findings); only 2 (bad input) stops make
	$(VENV)/bin/taxitest sweep campaigns/paper_crosswind_map.toml || [ $$? -eq 1 ]
	$(VENV)/bin/taxitest sweep campaigns/c172p_wind_obstacles.toml || [ $$? -eq 1 ]
	$(VENV)/bin/taxitest falsify campaigns/falsify_crosswind_obstacles.toml --budget 24 --seeds 0,1,2 --stop-at-violation || [ $$? -eq 1 ]

bench: $(STAMP)
	# every benchmark runs; the exit code says whether any missed its target (or failed)
	status=0; for b in benchmarks/*.py; do $(VENV)/bin/python $$b || status=1; done; exit $$status

clean:
	rm -rf $(VENV) results
