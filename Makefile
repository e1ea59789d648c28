# hdribl: `make demo` renders the demo scene, `make test` runs the test suite on every
# supported Blender (4.5 LTS, 5.0, 5.3). scripts/blender_env.py creates one venv per version
# (.venv-<version>, from requirements/blender-<version>.txt) on first use.
PYTHON ?= python3
# the Blender the demo, the benchmark and the extension build use (4.5, 5.0 or 5.3)
BLENDER ?= 5.0
ENV := $(PYTHON) scripts/blender_env.py

.PHONY: demo test test-4.5 test-5.0 test-5.3 mutate bench extension clean

demo:
	$(ENV) run $(BLENDER) scripts/render.py --scene default --probe courtyard --resolution 1280 720 \
		--set use_ssr_refraction=True --output out/demo.png --hdr-output out/demo_hdr.exr --stats out/demo_stats.json

# the three versions at once: a test session keeps about one core busy (measured: 20 min of CPU
# in 21 min of wall time for 5.3 alone), so on two cores they finish in about half the time
test:
	$(ENV) test --jobs 3

test-4.5 test-5.0 test-5.3:
	$(ENV) test --versions $(subst test-,,$@)

# the mutation check (tools/mutate.py): every mutant of its list must be killed by the tests
mutate:
	$(ENV) run $(BLENDER) -m tools.mutate

# the benchmark (bench/, python -m bench; docs/REPORT.md: python -m bench --report)
bench:
	$(ENV) run $(BLENDER) -m bench --json out/bench.json

extension:
	mkdir -p dist
	PY=$$($(ENV) python $(BLENDER)) && $$PY $$($$PY -c "import bpy; print(bpy.utils.system_resource('SCRIPTS'))")/addons_core/bl_pkg/cli/blender_ext.py \
		build --source-dir . --output-dir dist

clean:
	rm -rf out dist .pytest_cache
