"""The benchmark (bench/) --quick, run as ``make bench`` runs it (``python -m bench`` from the
repository root): every default case finishes at small sizes and its JSON holds a result for
each of them; and scripts/bench.py, the same from any folder. No time is asserted (speed is
the benchmark's business, docs/REPORT.md); the test checks that the benchmark and the report
keep working."""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCRIPT = os.path.join(ROOT, "scripts", "bench.py")  # ``python -m bench`` from anywhere


def _numbers(x):
    if isinstance(x, dict):
        for v in x.values():
            yield from _numbers(v)
    elif isinstance(x, (list, tuple)):
        for v in x:
            yield from _numbers(v)
    elif isinstance(x, float):
        yield x


# The benchmark runs on Blender 5.0 (the Makefile's BLENDER, docs/REPORT.md's numbers); its quick
# run of every case takes ~5 min of the suite, so the other versions skip it (the add-on's code it
# drives is tested on each version by the rest of the suite).
@pytest.mark.skipif(__import__("bpy").app.version[:2] != (5, 0), reason="the benchmark runs on Blender 5.0")
def test_bench_quick_runs_every_case_and_writes_the_report(tmp_path):
    out, md = tmp_path / "bench.json", tmp_path / "docs" / "REPORT.md"
    r = subprocess.run([sys.executable, "-m", "bench", "--quick", "--json", str(out), "--report", str(md)],
                       capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "Not freed memory" not in r.stdout + r.stderr
    d = json.loads(out.read_text())
    assert d["quick"] and d["repeat"] == 1 and d["size"] == [320, 180]
    expected = [n for n in d["cases"] if n not in d["opt_in"]]
    assert "eevee_baseline" in d["opt_in"] and "frame_sizes" in expected and len(expected) >= 25
    assert list(d["results"]) == expected
    for name, res in d["results"].items():
        assert res["case_s"] >= 0.0, name
        # a case whose GPU work failed silently reads zeros or NaN: every number is finite
        assert all(math.isfinite(v) for v in _numbers(res)), name
    sizes = d["results"]["frame_sizes"]["rows"]
    assert list(sizes) == ["160x90", "320x180", "640x360"] and all(v["ms"] > 0 for v in sizes.values())
    # the report: every section of a case that ran, its plots beside it, the run's JSON with them
    text = md.read_text()
    for title in ("Time against pixel count", "Where the time of a frame goes", "Cube size", "Probe storage",
                  "Anti-aliasing", "Bloom levels and taps", "Irradiance method", "Defaults"):
        assert f"## {title}" in text, title
    plots = sorted(p.name for p in (md.parent / "report").glob("*.png"))
    assert {"frame_sizes.png", "frame_passes.png", "knob_cube_size.png", "aa.png"} <= set(plots)
    for p in plots:
        assert f"](report/{p})" in text and (md.parent / "report" / p).stat().st_size > 5000, p
    assert json.loads((md.parent / "report" / "bench.json").read_text())["results"].keys() == d["results"].keys()


def test_bench_script_runs_the_package_from_another_folder(tmp_path):
    r = subprocess.run([sys.executable, SCRIPT, "--list"], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    names = [line.split()[0] for line in r.stdout.splitlines() if line[:1].strip()]  # not a docstring's next line
    assert "frame_sizes" in names and "eevee_baseline" in names and len(names) >= 25
