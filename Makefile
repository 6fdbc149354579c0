# Software test bed: `make demo` installs everything and runs the NEDC scenario; `make test` tests.
PYTHON ?= python3
VENV   := .venv
BIN    := $(CURDIR)/$(VENV)/bin
export PATH := $(BIN):$(PATH)

MODELS  := driver ev_powertrain roadload testbed engine_emulator hev_powertrain hcu
FMUS    := fmus/Driver.fmu fmus/EvPowertrain.fmu fmus/RoadLoad.fmu fmus/TestBed.fmu \
           fmus/EngineEmulator.fmu fmus/HevPowertrain.fmu fmus/Hcu.fmu fmus/CEvPowertrain.fmu \
           fmus/CEvPowertrain3.fmu fmus/CanBridge.fmu
# pythonfmu's FMI wrapper rebuilt against this machine's libpython, so that C hosts load the FMUs.
NATIVE  := build/native/libpythonfmu-export.so
SHARED  := models/benchfmu.py $(wildcard src/benchphysics/*.py) $(NATIVE)
CAN     := $(wildcard src/canbridge/*.py) dbc/testbed.dbc

.PHONY: demo test install fmus lint clean bench bench-install

demo: install
	$(MAKE) fmus && orchestrate scenarios/nedc.yaml --overwrite

$(VENV)/.installed: pyproject.toml setup.py src/orchestrator/cosim/_stepper.c
	test -d $(VENV) || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev,dask]'
	touch $@

install: $(VENV)/.installed

fmus: install $(FMUS)

# One FMU per model script; each bundles the shared adapter and the physics package.
fmus/Driver.fmu: models/bench_driver.py $(SHARED)
fmus/EvPowertrain.fmu: models/bench_ev_powertrain.py $(SHARED)
fmus/RoadLoad.fmu: models/bench_roadload.py $(SHARED)
fmus/TestBed.fmu: models/bench_testbed.py $(SHARED)
fmus/EngineEmulator.fmu: models/bench_engine_emulator.py $(SHARED)
fmus/HevPowertrain.fmu: models/bench_hev_powertrain.py $(SHARED)
fmus/Hcu.fmu: models/bench_hcu.py $(SHARED)
# The CAN bridge also bundles the canbridge package and the bench DBC (found in its resources).
fmus/CanBridge.fmu: models/bench_can_bridge.py $(SHARED) $(CAN)
fmus/CanBridge.fmu: EXTRA := src/canbridge dbc/testbed.dbc
fmus/%.fmu:
	@mkdir -p fmus
	PYTHONPATH=src:models pythonfmu build -f $< models/benchfmu.py src/benchphysics $(EXTRA) \
	    -d fmus --no-variable-step >/dev/null
	python native/pythonfmu_native.py relink $(NATIVE) $@
	fmpy validate $@

# The powertrain written in C against the FMI 2.0 headers fmpy ships (c/ev_powertrain).
FMI_HEADERS = $(shell $(BIN)/python -c "import fmpy, os; print(os.path.join(os.path.dirname(fmpy.__file__), 'c-code'))")
CC ?= gcc
fmus/CEvPowertrain.fmu: c/ev_powertrain/ev_powertrain.c c/ev_powertrain/modelDescription.xml
	@mkdir -p build/CEvPowertrain/binaries/linux64 fmus
	$(CC) -std=c99 -O2 -ffp-contract=off -fPIC -shared -Wall -Wextra -I$(FMI_HEADERS) \
	    -o build/CEvPowertrain/binaries/linux64/CEvPowertrain.so $< -lm
	cp c/ev_powertrain/modelDescription.xml build/CEvPowertrain/
	mkdir -p build/CEvPowertrain/sources && cp $< build/CEvPowertrain/sources/
	rm -f $@ && cd build/CEvPowertrain && $(BIN)/python -m zipfile -c $(CURDIR)/$@ \
	    modelDescription.xml binaries sources
	fmpy validate $@

# The same powertrain as an FMI 3.0 FMU against fmpy's FMI 3 headers, its ports named and scaled
# as a supplier's (c/ev_powertrain3, docs/fmi3.md); c/fmi3_stubs.h refuses what it does not do.
FMI3_PLATFORM = x86_64-linux
fmus/CEvPowertrain3.fmu: c/ev_powertrain3/ev_powertrain3.c c/ev_powertrain3/modelDescription.xml \
                         c/fmi3_stubs.h
	@mkdir -p build/CEvPowertrain3/binaries/$(FMI3_PLATFORM) build/CEvPowertrain3/sources fmus
	$(CC) -std=c99 -O2 -ffp-contract=off -fPIC -shared -Wall -Wextra -I$(FMI_HEADERS) -Ic \
	    -o build/CEvPowertrain3/binaries/$(FMI3_PLATFORM)/CEvPowertrain3.so $< -lm
	cp c/ev_powertrain3/modelDescription.xml build/CEvPowertrain3/
	cp $< c/fmi3_stubs.h build/CEvPowertrain3/sources/
	rm -f $@ && cd build/CEvPowertrain3 && $(BIN)/python -m zipfile -c $(CURDIR)/$@ \
	    modelDescription.xml binaries sources
	fmpy validate $@

$(NATIVE): native/pythonfmu_native.py native/CMakeLists.txt | $(VENV)/.installed
	python native/pythonfmu_native.py build build/native

test: fmus
	ruff check src models tests bench
	mypy
	lint-imports
	pytest -q

# lint-imports: the orchestrator's layers import only downward (pyproject.toml, importlinter)
lint: install
	ruff check src models tests bench
	mypy
	lint-imports

# Benchmark (bench/README.md): the peer masters come from the `bench` extra; ecospy needs
# Debian's libtbb12 (installed here when missing and apt-get is at hand) and its binaries +x.
BENCH_ARGS ?=
BENCH_NICE ?= 10
$(VENV)/.bench-installed: $(VENV)/.installed pyproject.toml
	$(BIN)/python -m pip install --quiet -e '.[dev,bench]'
	chmod +x "$$($(BIN)/python -c 'import importlib.util as u, pathlib as p; \
	    print(p.Path(u.find_spec("ecospy").origin).parent / "binaries")')"/*
	touch $@

bench-install: $(VENV)/.bench-installed
	@ldconfig -p | grep -q 'libtbb\.so\.12' || apt-get install -y libtbb12 >/dev/null 2>&1 || \
	    echo "note: ecospy needs Debian's libtbb12 (apt-get install -y libtbb12); its row is skipped"

bench: fmus bench-install
	nice -n $(BENCH_NICE) $(BIN)/python -m bench $(BENCH_ARGS)

clean:
	rm -rf fmus results build *.egg-info src/*.egg-info
