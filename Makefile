# HMAC book: build, test and run.
#
#   make book        run every chapter (full mode) and build the HTML book into book/_build/html
#   make test        run the test suite
#   make quick-book  the same book with HMAC_QUICK=1 (every chapter shrunk to seconds)
#   make chapters    run every chapter as a plain script
#   make bench       time the hot paths (python -m hmac_mini.bench)
#   make serve       serve the built book on http://127.0.0.1:8000 (the recordings viewer needs HTTP)
#   make clean       remove build outputs (never the virtual environment)
#   make distclean   clean, and remove the virtual environment too
#
# Every target that runs Python first sets up $(VENV) from environment.txt (`make venv`): it is
# created when missing and reinstalled only when environment.txt is newer than its stamp.
# VENV can be overridden, e.g. `make VENV=/tmp/venvcheck test` to check an install from nothing.

SHELL := bash
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.hmac-environment.stamp
BOOK_PORT ?= 8000

# control imports matplotlib (a dependency of it, never used for pictures here): keep it headless.
export MPLBACKEND ?= Agg

.PHONY: venv test book quick-book chapters bench serve clean distclean

venv: $(STAMP)

# 1. find a Python 3.11 (python3.11, else python3 if it is 3.11); 2. create the venv if missing;
# 3. install the exact pins (hiding pip's notes about local index folders that lack a package);
# 4. put the repository root on the venv's path (a .pth file), so that
# `$(PY) chapters/NN_slug.py` and the notebook kernels import hmac_mini from this checkout.
$(STAMP): environment.txt
	@set -eo pipefail; \
	if [ -x "$(PY)" ]; then \
	  if ! "$(PY)" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' 2>/dev/null; then \
	    echo "error: $(VENV) exists but is not a working Python 3.11 environment." >&2; \
	    echo "       Remove it (make distclean) and run make again." >&2; \
	    exit 1; \
	  fi; \
	else \
	  base=""; \
	  for cand in python3.11 python3; do \
	    if command -v "$$cand" >/dev/null 2>&1 && \
	       "$$cand" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' 2>/dev/null; then \
	      base="$$cand"; break; \
	    fi; \
	  done; \
	  if [ -z "$$base" ]; then \
	    echo "error: no Python 3.11 found (tried python3.11, then python3)." >&2; \
	    echo "       This project needs CPython 3.11 (environment.txt pins wheels built for it)." >&2; \
	    echo "       Install it (e.g. apt-get install python3.11 python3.11-venv, or pyenv install 3.11)" >&2; \
	    echo "       and make sure python3.11 is on PATH." >&2; \
	    exit 1; \
	  fi; \
	  echo "Creating $(VENV) with $$(command -v $$base) ($$($$base --version 2>&1))"; \
	  "$$base" -m venv "$(VENV)"; \
	fi; \
	echo "Installing environment.txt into $(VENV) ..."; \
	"$(PY)" -m pip install --disable-pip-version-check --no-input --progress-bar off -q \
	  -r environment.txt 2>&1 | { grep -v 'is ignored: it is neither a file nor a directory' || true; }; \
	site=$$("$(PY)" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])'); \
	echo "$(CURDIR)" > "$$site/hmac_book_repo.pth"; \
	touch "$@"; \
	echo "$(VENV) is ready."

test: venv
	"$(PY)" -m pytest -q tests

book: venv
	"$(PY)" book/build.py

quick-book: venv
	HMAC_QUICK=1 "$(PY)" book/build.py

chapters: venv
	@set -e; found=0; \
	for f in chapters/[0-9][0-9]_*.py; do \
	  [ -e "$$f" ] || continue; found=1; \
	  echo "=== $$f"; \
	  "$(PY)" "$$f"; \
	done; \
	[ "$$found" = 1 ] || echo "No chapters/NN_slug.py yet."

bench: venv
	"$(PY)" -m hmac_mini.bench

serve:
	@test -f book/_build/html/index.html || { echo "error: no book yet; run make book first." >&2; exit 1; }
	@echo "Serving book/_build/html on http://127.0.0.1:$(BOOK_PORT)/ (Ctrl-C to stop)"
	"$(PY)" -m http.server --bind 127.0.0.1 --directory book/_build/html $(BOOK_PORT)

clean:
	rm -rf book/_build build .pytest_cache
	find . -path ./$(VENV) -prune -o -name __pycache__ -type d -prune -exec rm -rf {} +

distclean: clean
	rm -rf "$(VENV)"
