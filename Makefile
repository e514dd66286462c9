# Every target creates .venv and installs what it needs, so a fresh clone needs only `make demo`
# or `make test`.
PY ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test test-all test-plugins lint bench venv clean

$(STAMP): pyproject.toml constraints.txt
	@command -v $(PY) >/dev/null 2>&1 || { echo "need $(PY) on PATH"; exit 1; }
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	# torch first and pinned: the CPU build on this disk; any other spec pulls a CUDA build.
	$(BIN)/pip install -q torch==2.13.0
	# constraints.txt: the versions the README's numbers come from.
	$(BIN)/pip install -q -c constraints.txt -e '.[dev]'
	# trackeval's declared deps pull GUI OpenCV; it only needs numpy/scipy which we have.
	$(BIN)/pip install -q --no-deps trackeval==1.3.0
	touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(BIN)/eyeinsky run

test: $(STAMP)
	$(BIN)/python -m pytest -q -n 2

test-all: $(STAMP)
	$(BIN)/python -m pytest -q -n 2 -m ''

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

bench: $(STAMP)
	$(BIN)/eyeinsky bench all

# RF-DETR / open_clip plug-in paths: their own venv (torch 2.14.1 + torchvision 0.29.1).
PLUG := .venv-plugins
$(PLUG)/.installed: pyproject.toml
	test -x $(PLUG)/bin/python || $(PY) -m venv $(PLUG)
	$(PLUG)/bin/pip install -q --upgrade pip
	$(PLUG)/bin/pip install -q torch==2.14.1 torchvision==0.29.1
	$(PLUG)/bin/pip install -q -e '.[plugins]' pytest pytest-timeout
	touch $(PLUG)/.installed

test-plugins: $(PLUG)/.installed
	$(PLUG)/bin/python -m pytest -q -m plugins tests/plugins

clean:
	rm -rf $(VENV) $(PLUG) runs
