# Rotation Doctor: development tasks (see README.md and DEVELOPERS.md).
#
#   make demo        a short demo of the core (creates .venv on first use)
#   make test        the whole suite on bpy 4.2.23, 5.0.1 and 5.3.0, the Blender tests on the LTS 4.5.18
#                    and 5.2.6 (5.2 and 5.3 need root; SKIP_53=1 skips them)
#   make test-quick  the whole suite on bpy 5.0.1 only
#   make bench       the speed scripts in benchmarks/
#   make build       Blender's validator, then the installable zip in dist/
#
# Variables: SHARED (the shared/ folder, default ../shared), PYTHON311 (default python3.11),
# PYTEST_ARGS (extra pytest arguments), SKIP_53=1, FULL_LTS=1 (the whole suite on 4.5 and 5.2 too).

SHELL := /bin/bash
SHARED ?= ../shared
PYTHON311 ?= python3.11
PYTEST_ARGS ?=
VENV := .venv
export SHARED PYTHON311 PYTEST_ARGS SKIP_53 FULL_LTS

.PHONY: help venv demo test test-quick bench build clean

help:
	@sed -n '2,/^$$/p' Makefile | sed 's/^# \{0,1\}//'

venv:
	@bash tools/setup_venv.sh $(VENV) $(PYTHON311) tools/requirements-5.0.txt

demo: venv
	@$(VENV)/bin/python tools/demo.py

test:
	@bash tools/run_tests.sh 4.2 4.5 5.0 5.2 5.3 binary

test-quick:
	@bash tools/run_tests.sh 5.0

bench: venv
	@shopt -s nullglob; scripts=(benchmarks/bench_*.py); \
	if [ $${#scripts[@]} -eq 0 ]; then echo "No benchmarks yet (benchmarks/bench_*.py)."; fi; \
	failed=(); for script in "$${scripts[@]}"; do \
		echo "== $$script =="; $(VENV)/bin/python "$$script" || failed+=("$$script"); \
	done; \
	if [ $${#failed[@]} -gt 0 ]; then echo "== missed a goal or failed: $${failed[*]} =="; exit 1; fi

build: venv
	@cli="$$(find $(VENV)/lib -path '*/site-packages/bpy/*/scripts/addons_core/bl_pkg/cli/blender_ext.py' | head -n 1)"; \
	[ -n "$$cli" ] || { echo "Blender's blender_ext.py not found in $(VENV)"; exit 1; }; \
	set -e; \
	$(VENV)/bin/python "$$cli" validate "$(CURDIR)"; \
	mkdir -p dist; rm -f dist/rotation_doctor-*.zip; \
	$(VENV)/bin/python "$$cli" build --source-dir "$(CURDIR)" --output-dir "$(CURDIR)/dist"; \
	$(VENV)/bin/python -m zipfile -l dist/rotation_doctor-*.zip

clean:
	rm -rf dist .pytest_cache .hypothesis
	find . -name __pycache__ -not -path './.venv*' -prune -exec rm -rf {} +
