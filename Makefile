# gearsym: every target creates or reuses its own virtual environment in .venv.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: demo test test-full lint bench clean venv generate check-generated

# pip's and setuptools' chatter goes to $(VENV)/install.log, shown only if the install fails.
$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	@$(BIN)/python -m pip install --quiet --upgrade pip >$(VENV)/install.log 2>&1 \
		|| { cat $(VENV)/install.log; exit 1; }
	@$(BIN)/python -m pip install --quiet -e '.[test,plots,ocp,synth]' >>$(VENV)/install.log 2>&1 \
		|| { cat $(VENV)/install.log; exit 1; }
	@echo "installed gearsym into $(VENV) (log: $(VENV)/install.log)"
	@touch $(STAMP)

# The demo needs only the figures' extra (matplotlib), not the test tools (jupyter, dask,
# ruff...): its own stamp, unless the full environment is already there.
DEMO_STAMP := $(VENV)/.installed-demo
$(DEMO_STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	@$(BIN)/python -m pip install --quiet --upgrade pip >$(VENV)/install.log 2>&1 \
		|| { cat $(VENV)/install.log; exit 1; }
	@$(BIN)/python -m pip install --quiet -e '.[plots]' >>$(VENV)/install.log 2>&1 \
		|| { cat $(VENV)/install.log; exit 1; }
	@echo "installed gearsym with its plots extra into $(VENV) (log: $(VENV)/install.log)"
	@touch $(DEMO_STAMP)

venv: $(STAMP)

demo: $(if $(wildcard $(STAMP)),$(STAMP),$(DEMO_STAMP))
	$(BIN)/gearsym check dct-owc --shift up --speed 65 --accel 1.0
	$(BIN)/gearsym check dct --shift up --speed 65 --accel 1.0
	$(BIN)/gearsym reproduce --out results

test: $(STAMP)
	$(BIN)/ruff check src derive tests bench
	$(BIN)/python -m pytest -q -n 2 -m "not full"

# The long checks whole (every cell of the oracle comparisons, every certified cell...): make
# test runs a fixed-seed sample of each.
test-full: $(STAMP)
	$(BIN)/python -m pytest -q -n 2 -m full

lint: $(STAMP)
	$(BIN)/ruff check src derive tests bench

bench: $(STAMP)
	$(BIN)/python bench/bench_derive.py
	$(BIN)/python bench/bench_theorems.py
	$(BIN)/python bench/bench_startup.py
	$(BIN)/python bench/bench_envelope.py

generate: $(STAMP)
	$(BIN)/python derive/generate.py

check-generated: $(STAMP)
	$(BIN)/python derive/generate.py --check

clean:
	rm -rf $(VENV) build dist src/*.egg-info .pytest_cache
