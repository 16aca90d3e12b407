# gearsym: every target creates or reuses its own virtual environment in .venv.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: demo test lint bench clean venv generate check-generated

# pip's and setuptools' chatter goes to $(VENV)/install.log, shown only if the install fails.
$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	@$(BIN)/python -m pip install --quiet --upgrade pip >$(VENV)/install.log 2>&1 \
		|| { cat $(VENV)/install.log; exit 1; }
	@$(BIN)/python -m pip install --quiet -e '.[test,plots,synth]' >>$(VENV)/install.log 2>&1 \
		|| { cat $(VENV)/install.log; exit 1; }
	@echo "installed gearsym into $(VENV) (log: $(VENV)/install.log)"
	@touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(BIN)/gearsym check dct-owc --shift up --speed 65 --accel 1.0
	$(BIN)/gearsym check dct --shift up --speed 65 --accel 1.0
	$(BIN)/gearsym reproduce --out results

test: $(STAMP)
	$(BIN)/ruff check src derive tests bench
	$(BIN)/python -m pytest -q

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
