# dolfinx_cell: one entry point. `make run` sets up and runs the main job, `make test` the tests.
# Each target installs what is missing (Debian packages, then a venv that sees them), idempotently.

SHELL := /bin/bash
PY_SYS := /usr/bin/python3
CODENAME := $(shell . /etc/os-release && echo $$VERSION_CODENAME)
VENV ?= .venv-$(CODENAME)
PY := $(VENV)/bin/python
OUT ?= results
DEB_PKGS := python3-dolfinx python3-gmsh python3-pytest python3-pytest-xdist python3-matplotlib \
            python3-scipy python3-h5py python3-venv python3-pip python3-setuptools python3-wheel
# pytest workers (pytest-xdist): one per core by default; TEST_WORKERS=0 runs in one process
TEST_WORKERS ?= auto

# Open MPI refuses root without these; harmless otherwise.
export OMPI_ALLOW_RUN_AS_ROOT := 1
export OMPI_ALLOW_RUN_AS_ROOT_CONFIRM := 1
export OMPI_MCA_rmaps_base_oversubscribe := 1
# a rank waiting in MPI yields its core instead of spinning: the test workers and the
# two-rank runs they start share the machine's cores
export OMPI_MCA_mpi_yield_when_idle := 1

.PHONY: all deps venv run test quick-run lint clean

all: test

deps:
	@missing=""; for p in $(DEB_PKGS); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages:$$missing"; \
	  SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
	  $$SUDO apt-get update -q && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -q --no-install-recommends $$missing; \
	fi

$(VENV)/.installed: pyproject.toml | deps
	@test -x $(PY) || $(PY_SYS) -m venv --system-site-packages $(VENV)
	$(PY) -m pip install -q --no-index --no-deps --no-build-isolation -e .
	@touch $@

venv: deps $(VENV)/.installed

# The main job: the validated sphere, the viscoelastic block, the accuracy-cost sweep, and a
# representative subset of chapters 4 and 5 (the Table 4.2/4.3 fits; the passive pipette).
run: venv
	$(PY) -m dolfinx_cell sphere --n 24 --nu 0.49 --out $(OUT)/sphere
	DOLFINX_CELL_OUT=$(OUT) $(PY) demos/demo_block.py
	DOLFINX_CELL_OUT=$(OUT) $(PY) demos/demo_accuracy_cost.py
	DOLFINX_CELL_OUT=$(OUT) $(PY) demos/demo_stretcher_fig46.py
	$(PY) -m dolfinx_cell pipette --dp 25 --model passive --out $(OUT)/pipette
	@echo "results in $(OUT)/ (open the .xdmf files in ParaView)"

test: venv
	@$(PY) -c "import dolfinx; print('dolfinx', dolfinx.__version__, 'on Debian', open('/etc/debian_version').read().strip())"
	$(PY) -m pytest -q -p no:cacheprovider -n $(TEST_WORKERS)

# Style and type checks (ruff and mypy are not Debian-packaged at the versions used here:
# `$(PY) -m pip install ruff mypy` once, then `make lint`).
lint: venv
	@if $(PY) -m ruff --version >/dev/null 2>&1 && $(PY) -m mypy --version >/dev/null 2>&1; then \
	  $(PY) -m ruff check dolfinx_cell meshes tests demos benchmarks && $(PY) -m mypy dolfinx_cell meshes; \
	else echo "make lint needs ruff and mypy: $(PY) -m pip install ruff mypy"; exit 1; fi

clean:
	rm -rf .venv-* *.egg-info $(OUT)
