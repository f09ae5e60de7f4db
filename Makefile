# fosc: the two commands of the README are `make demo` and `make test`.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.fosc-installed
SOURCES := pyproject.toml CMakeLists.txt $(shell find solver -name "*.cpp" -o -name "*.hpp" -o -name CMakeLists.txt)

.PHONY: setup demo test test-fast test-cpp bench validate anf-study clean

setup: $(STAMP)

$(STAMP): $(SOURCES)
	./scripts/install-system-deps.sh
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test]'
	$(BIN)/fosc doctor
	touch $(STAMP)

demo: setup
	$(BIN)/fosc demo --study study-demo

test: setup test-cpp
	$(BIN)/python -m pytest -q -ra --durations=10

# C++ unit tests of the solver core (solver/tests), in the development build; a failure fails
# `make test` and prints the failing checks.
CPP_BUILD := build/dev
test-cpp:
	cmake -S . -B $(CPP_BUILD) -DCMAKE_BUILD_TYPE=Release > /dev/null
	cmake --build $(CPP_BUILD) -j2 --target fosc_unit_tests
	ctest --test-dir $(CPP_BUILD) --output-on-failure

test-fast: setup
	$(BIN)/python -m pytest -q -ra -m "not slow"

bench: setup
	$(BIN)/python benchmarks/bench.py

validate: setup
	$(BIN)/python benchmarks/validate.py

# the 13 x 3 ANF study of the reference work (resumable; ANF_STUDY="--level coarse" etc. to vary)
anf-study: setup
	$(BIN)/python benchmarks/anf_study.py $(ANF_STUDY)

clean:
	rm -rf build $(VENV) study study-demo study-anf-*
