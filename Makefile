# Every target works as the first command on a fresh clone: the virtual environment at
# .venv is created from the project's own pyproject.toml when it is missing.
PY      := .venv/bin/python
STAMP   := .venv/.installed

.PHONY: test test-hpc test-wheel lint bench fracture-map max-stress-curve paper-figures clean venv docs tutorial

# WARM: the kernels compiled into numba's cache (python -m sweep.warm, ~25-75 s once, ~2 s when
# warm), so that a user's first `scene`, `run` or test starts solving at once.  Numba's cache
# directory is keyed by a hash of kernels/*.py (kernels/__init__.py), so the stamp depends on them.
WARM    := .numba-cache/.warm-stamp

venv: $(STAMP) $(WARM)

$(STAMP): pyproject.toml
	test -x $(PY) || python3 -m venv .venv
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

$(WARM): $(STAMP) $(wildcard kernels/*.py kernels/*/*.py)
	$(PY) -m sweep.warm
	mkdir -p $(dir $(WARM)) && touch $(WARM)

test: $(STAMP) $(WARM)
	$(PY) -m pytest -q

# The real-queue tests (tests/hpc/, marker hpc): tests/hpc/slurm starts a one-node SLURM on
# 127.0.0.1 in a temporary directory (installing slurm-wlm and munge with apt-get if missing;
# root), runs them with SLURM_CONF set, and stops every daemon it started, also on failure.
test-hpc: $(STAMP) $(WARM)
	tests/hpc/slurm run $(PY) -m pytest -q -m hpc tests/hpc

# The wheel built from this tree, installed into a fresh virtual environment and run from an empty
# directory (tests/test_wheel.py: its file list, gelsweep --version/warm/scene/studies/run, numba's
# cache outside site-packages); slow (a venv, a cold compile), so not part of `make test`.
test-wheel: $(STAMP) $(WARM)
	$(PY) -m pytest -q -s -m wheel tests/test_wheel.py

# DOCS: the tools of the `docs` extra (pdoc, nbclient) on top of the test install.
DOCS_STAMP := .venv/.installed-docs
$(DOCS_STAMP): $(STAMP)
	$(PY) -m pip install --quiet -e '.[test,docs]'
	touch $(DOCS_STAMP)

# The API reference from the docstrings (pdoc) into build/api/ (git-ignored): open build/api/index.html.
# A docstring pdoc cannot parse or a module it cannot import is an error, not a warning.
docs: $(DOCS_STAMP)
	rm -rf build/api
	$(PY) -W error::UserWarning -W error::RuntimeWarning -m pdoc --docformat numpy -o build/api kernels solver sweep

# The tutorial notebook executed top to bottom (nbclient); any error fails.  The executed copy goes
# to build/tutorial.ipynb: the notebook in docs/ keeps no outputs.
tutorial: $(DOCS_STAMP) $(WARM)
	$(PY) docs/run_notebook.py docs/tutorial.ipynb build/tutorial.ipynb

# ruff (configured in pyproject.toml): lint, and the formatting checked (`ruff format .` applies it)
lint: $(STAMP)
	$(PY) -m ruff check .
	$(PY) -m ruff format --check .

bench: $(STAMP) $(WARM)
	$(PY) -m bench.run

fracture-map: $(STAMP) $(WARM)
	$(PY) -m sweep run studies/fracture_map.toml --out results/fracture_map.nc --resume
	$(PY) -m sweep plot results/fracture_map.nc --out results/fracture_map.png

max-stress-curve: $(STAMP) $(WARM)
	$(PY) -m sweep run studies/max_stress_curve.toml --out results/max_stress_curve.nc --resume
	$(PY) -m sweep run studies/max_stress_curve_paper.toml --out results/max_stress_curve_paper.nc --resume
	$(PY) -m sweep plot results/max_stress_curve.nc --compare results/max_stress_curve_paper.nc \
		--out results/max_stress_curve.png

# Every model figure of the paper (docs/figures.md: each, its parameters, what the paper says, and
# whether we reproduce it); each scene computed once; ~2 min on 2 cores.
FIG := docs/figures
paper-figures: $(STAMP) $(WARM)
	$(PY) -m sweep fields --mu0 -5e3 --mu 0 --log-times 1e-6,1e-1,6 --out $(FIG)/free_swelling.nc
	$(PY) -m sweep plot $(FIG)/free_swelling.nc --out $(FIG)/free_swelling.png
	$(PY) -m sweep fields --mu0 0 --mu -5e3 --log-times 1e-12,1e-3,10 --out $(FIG)/free_drying.nc
	$(PY) -m sweep plot $(FIG)/free_drying.nc --out $(FIG)/free_drying.png
	$(PY) -m sweep fields --mu0 0 --mu -5e3 --fd-star 1e4 --log-times 1e-6,1e-2,5 --out $(FIG)/limited_drying_1e4.nc
	$(PY) -m sweep plot $(FIG)/limited_drying_1e4.nc --out $(FIG)/limited_drying_1e4.png
	$(PY) -m sweep.paper_figures family $(FIG)/limited_drying_family.png
	$(PY) -m sweep.paper_figures powerlaw $(FIG)/swelling_power_law.png
	$(PY) -m sweep.paper_figures quasistatic $(FIG)/quasi_static_fd1.png
	$(PY) -m sweep run studies/max_stress_curve.toml --out $(FIG)/max_stress_curve.nc --resume
	$(PY) -m sweep run studies/max_stress_curve_paper.toml --out $(FIG)/max_stress_curve_paper.nc --resume
	$(PY) -m sweep plot $(FIG)/max_stress_curve.nc --compare $(FIG)/max_stress_curve_paper.nc --out $(FIG)/max_stress_curve.png
	$(PY) -m sweep.paper_figures max_stress $(FIG)/max_stress_curve.nc
	$(PY) -m sweep.paper_figures drysize $(FIG)/drysize.png
	$(PY) -m sweep fields --mu0 -5e3 --mu -4.3e3 --log-times 1e-9,1e-4,6 --out $(FIG)/small_swelling.nc
	$(PY) -m sweep plot $(FIG)/small_swelling.nc --out $(FIG)/small_swelling.png
	$(PY) -m sweep fields --mu0 -4.3e3 --mu -5e3 --log-times 1e-9,1e-4,6 --out $(FIG)/small_drying.nc
	$(PY) -m sweep plot $(FIG)/small_drying.nc --out $(FIG)/small_drying.png
	$(PY) -m sweep.paper_figures mirror $(FIG)/mirror.png
	$(PY) -m sweep.paper_figures swelling_experiment $(FIG)/swelling_experiment.png
	$(PY) -m sweep.paper_figures drying_experiment $(FIG)/drying_experiment.png
	$(PY) -m sweep.paper_figures free_drying_experiment $(FIG)/free_drying_experiment.png
	$(PY) -m sweep.paper_figures swelling_maps $(FIG)
	$(PY) -m sweep.paper_figures schedule $(FIG)/schedule.png
	$(PY) -m sweep.paper_figures speedup $(FIG)/speedup.png
	rm -f $(FIG)/*.nc

# Drops the numba caches too: edits in one kernel file can leave a stale cached caller.
clean:
	find . -path ./.venv -prune -o -name __pycache__ -type d -print | xargs rm -rf
	rm -rf results .pytest_cache .numba-cache
