# Every target works on a fresh machine with only python3: it makes .venv and installs slung there.
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp
OUT := out

.PHONY: install demo test lint bench docs docs-reference clean

$(STAMP): pyproject.toml setup.py slungcli/sim/_ckernel.c slungcli/slung_api.h slungcli/sim/_crotors.h slungcli/sim/_cwind.h slungcli/sim/_cflight.h slungcli/sim/_cwinch.h
	python3 -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e '.[test]'
	# bytecode for slung's own modules, as pip writes for a normal install (saves ~50 ms per
	# command where PYTHONDONTWRITEBYTECODE is set; Python recompiles any module edited since)
	$(BIN)/python -m compileall -q slungcli
	touch $(STAMP)

install: $(STAMP)

demo: install
	@mkdir -p $(OUT)
	$(BIN)/slung sim --scenario 2 -o $(OUT)/scenario2.mcap
	$(BIN)/slung analyze $(OUT)/scenario2.mcap --plots $(OUT)/scenario2-plots --json $(OUT)/scenario2.json

test: install
	# two workers (pytest-xdist): the suite is CPU-bound and the machines have two cores
	$(BIN)/python -m pytest -q -n 2
	# the pure-Python fallbacks (kernel, log writer and reader) on the fast subset marked for it
	SLUNG_PURE_PYTHON=1 $(BIN)/python -m pytest -q -m fallback

lint: install
	$(BIN)/ruff check .

bench: install
	$(BIN)/python -m compileall -q slungcli
	$(BIN)/python bench/run.py

# the documentation site (MkDocs, mkdocs-material) into site/, as the tests build it
docs: install
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict -d site

# the generated parts of docs/ (the mission key reference, the metric list), from the code
docs-reference: install
	$(BIN)/python -c 'from slungcli.docgen import write_pages; print(*write_pages("docs"))'

clean:
	rm -rf $(VENV) $(OUT) build site *.egg-info
