# Two commands do everything (see README.md):
#   make reproduce   create .venv, install the pins, execute every notebook in order,
#                    regenerating data/ and figures/
#   make test        same environment; unit tests plus nbval over every notebook
PYTHON ?= python3.11
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

# The study's matrices are small (at most a few thousand rows): BLAS threads only
# add overhead on a 2-core machine (4-5x slower fits), so every target runs
# single-threaded. Results do not depend on it beyond the last bits, which the
# notebooks' rounding absorbs.
export OPENBLAS_NUM_THREADS := 1
export OMP_NUM_THREADS := 1
export MKL_NUM_THREADS := 1

# The same instructions on every x86-64 machine, so that a rerun on another processor prints
# the same digits (nbval compares them): OpenBLAS's AVX2 kernels even where AVX-512 exists
# (its kernels differ in the order of their sums), and NumPy's AVX2 loops for the same reason.
# Both are read when the libraries load, so the notebooks' kernels inherit them.
ifeq ($(shell uname -m),x86_64)
export OPENBLAS_CORETYPE := Haswell
export NPY_DISABLE_CPU_FEATURES := X86_V4 AVX512_ICL AVX512_SPR
endif

.PHONY: reproduce test env bench lab corners clean html html-student findings mutation

$(STAMP): environment.txt pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -r environment.txt
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-deps -e .
	touch $(STAMP)

env: $(STAMP)

reproduce: $(STAMP)
	$(BIN)/python tools/run_notebooks.py notebooks notebooks/solutions

# The notebooks run under nbval write their tables and figures to a temporary folder
# (STEREOCAL_OUTPUT_DIR), so that the tests change no tracked file; they still read the committed ones.
test: $(STAMP)
	out=$$(mktemp -d) && STEREOCAL_OUTPUT_DIR=$$out $(BIN)/python -m pytest -n 2 --dist loadscope tests notebooks \
		--nbval -p no:cacheprovider; status=$$?; rm -rf $$out; exit $$status

# The canonical results table data/findings.csv (and the per-seed, per-point and per-draw values
# it rests on), then the same with master seed 1 (data/findings_master1.csv: which verdicts survive
# a new draw), then the README's findings from the table. About 12 minutes on two cores.
findings: $(STAMP)
	$(BIN)/python tools/findings.py --master-seed 0
	$(BIN)/python tools/findings.py --master-seed 1
	$(BIN)/python tools/findings.py --compare 1
	$(BIN)/python tools/findings.py --readme

# Every checkerboard corner of the bailus stereo images -> data/real/bailus_shoot1/corners.csv
# (committed; the notebooks read the CSV, they do not rerun the extraction).
corners: $(STAMP)
	$(BIN)/python tools/extract_corners.py --write

bench: $(STAMP)
	$(BIN)/python -m stereocal bench

# Static HTML of the executed notebooks, their solutions and the glossary (nothing re-executed):
# open build/html/index.html in a browser.
html: $(STAMP)
	$(BIN)/python tools/build_html.py build/html

# The student pages of a course: the same, without the solutions.
html-student: $(STAMP)
	$(BIN)/python tools/build_html.py --student build/html-student

lab: $(STAMP)
	$(BIN)/jupyter lab notebooks

clean:
	rm -rf $(VENV)

# Mutation testing of the four core modules (linear, polynomial, correction, triangulation) by
# mutmut, configured in pyproject.toml; not part of `make test`. About half an hour on two cores.
mutation: $(STAMP)
	rm -rf mutants
	$(BIN)/mutmut run --max-children 2 > /dev/null || true
	$(BIN)/python tools/mutation_report.py $(BIN)/mutmut
