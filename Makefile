# hdribl: `make demo` renders the demo scene, `make test` runs the test suite.
# Each creates .venv (Python 3.11 + bpy 5.0.1 from requirements.txt) on first use.
PYTHON ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python

.PHONY: demo test bench extension clean

$(PY): requirements.txt
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r requirements.txt
	touch $(PY)

demo: $(PY)
	$(PY) scripts/render.py --scene default --probe courtyard --resolution 1280 720 \
		--output out/demo.png --hdr-output out/demo_hdr.exr --stats out/demo_stats.json

test: $(PY)
	$(PY) -m pytest -q

bench: $(PY)
	$(PY) scripts/bench.py --json out/bench.json

extension: $(PY)
	mkdir -p dist
	$(PY) $$($(PY) -c "import bpy; print(bpy.utils.system_resource('SCRIPTS'))")/addons_core/bl_pkg/cli/blender_ext.py \
		build --source-dir . --output-dir dist

clean:
	rm -rf out dist .pytest_cache
