# tabletop-toolkit: set up, demo, tests, benchmarks. Every target sets up what it needs first.
#   make demo        set up + generate a small TO-Scene dataset on built-in defaults (out/demo)
#   make test        set up + run the test suite (one process per core, at most 4; about 11 minutes on 2 cores)
#   make check-full  set up + the slow checks too
#   make bench       set up + run every benchmark in benchmarks/

SHELL := /bin/bash
.SHELLFLAGS := -eo pipefail -c
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
TORCH_VERSION := 2.13.0
# Shared libraries open3d (EGL, GL, X11, usb) and headless GL rendering (OSMesa, Xrender) load.
SYSTEM_LIBS := libEGL.so.1 libGL.so.1 libOSMesa.so libusb-1.0.so.0 libX11.so.6 libXrender.so.1
SYSTEM_PKGS := libegl1 libgl1 libosmesa6 libusb-1.0-0 libx11-6 libxrender1
# pip's complaint about missing local mirror folders of this machine's pip config (harmless)
PIP_NOISE := is ignored: it is neither a file nor a directory

.PHONY: setup system-deps demo test check-full bench lint clean fuzz

setup: $(STAMP)

system-deps:
	@missing=""; for lib in $(SYSTEM_LIBS); do ldconfig -p | grep -q "$$lib" || missing="$$missing $$lib"; done; \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = "0" ] && command -v apt-get >/dev/null; then \
	    echo "installing system libraries for:$$missing"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $(SYSTEM_PKGS) >/dev/null; \
	  else \
	    echo "missing system libraries:$$missing -- install (Debian/Ubuntu): sudo apt-get install $(SYSTEM_PKGS)" >&2; exit 1; \
	  fi; \
	fi

$(STAMP): pyproject.toml | system-deps
	@test -n "$(PYTHON)" || { echo "Python 3.11 is needed (python3.11 or python3 on PATH)" >&2; exit 1; }
	@$(PYTHON) -c 'import sys; assert sys.version_info >= (3, 11), "Python >= 3.11 is needed"'
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	# torch first, pinned: a range that this version satisfies then installs nothing more.
	$(BIN)/python -m pip install -q torch==$(TORCH_VERSION) 2>&1 | { grep -v "$(PIP_NOISE)" || true; }
	$(BIN)/python -m pip install -q -e '.[cpu,dev,gl,distributed,tensorboard,ycb]' 2>&1 | { grep -v "$(PIP_NOISE)" || true; }
	# pyrender pins PyOpenGL 3.1.0, which breaks its own OSMesa mode and MuJoCo's EGL; 3.1.10 fixes both.
	$(BIN)/python -m pip install -q --no-deps PyOpenGL==3.1.10 2>&1 | { grep -v "$(PIP_NOISE)" || true; }
	# numba kernels compiled once here, not in a new user's first scene
	$(BIN)/python -m scene_gen.precompile
	touch $(STAMP)

demo: setup
	$(BIN)/tabletop generate --out out/demo --num-scenes 5 --seed 0
	@echo "demo dataset: out/demo (TO-vanilla/{train,val}/id<N>.npz, meta_data/, sidecar/)"

# one test process per core (at most 4): the suite is mostly single-threaded work
test: setup
	$(BIN)/python -m pytest -q -m "not slow" -n auto --maxprocesses 4

check-full: setup
	$(BIN)/python -m pytest -q -n auto --maxprocesses 4
	$(BIN)/ruff check toolkit scene_gen loaders training tests benchmarks

bench: setup
	@for b in benchmarks/bench_*.py; do echo "== $$b"; $(BIN)/python $$b; done

fuzz: setup
	OMP_NUM_THREADS=1 $(BIN)/python tests/loaders/fuzz_npz.py --count $${FUZZ_COUNT:-1000} --seed $${FUZZ_SEED:-0}

lint: setup
	$(BIN)/ruff check toolkit scene_gen loaders training tests benchmarks

clean:
	rm -rf $(VENV) out .pytest_cache
