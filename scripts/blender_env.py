"""One venv per supported Blender, and the test suite run on each of them.

    python3 scripts/blender_env.py test [--versions 4.5,5.0,5.3] [--jobs N] [-- PYTEST_ARGS]
    python3 scripts/blender_env.py run VERSION SCRIPT [ARGS]   (e.g. run 5.0 scripts/render.py ...)
    python3 scripts/blender_env.py run VERSION -m MODULE [ARGS] (e.g. run 5.0 -m bench; from the root)
    python3 scripts/blender_env.py python VERSION              (prints the venv's interpreter)

Each version gets ``.venv-<version>`` with the interpreter its bpy wheel is built for
(requirements/blender-<version>.txt), created on first use and re-created when that file
changes. ``test`` runs pytest in each venv, prints a table (result and time per version) and
ends with one line ``matrix: N passed, N failed``; it exits 1 if any version failed. A version
whose Python is not on the machine is skipped with a loud message, and is a failure under CI
(``CI`` set). Runs with any Python 3.8+ (standard library only).
"""
from __future__ import annotations

import argparse
import hashlib
import os
import re
import shutil
import subprocess
import sys
import threading
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
REQ_DIR = os.path.join(ROOT, "requirements")
# Blender version -> Python minor version its bpy wheel needs (PLATFORM facts, docs/platform.md)
VERSIONS = {"4.5": "3.11", "5.0": "3.11", "5.3": "3.13"}
STAMP = ".hdribl-requirements"


class EnvError(Exception):
    pass


def _python_version(exe: str) -> str | None:
    try:
        out = subprocess.run([exe, "-c", "import sys; print('%d.%d' % sys.version_info[:2])"],
                             capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def _candidates(minor: str):
    env = os.environ.get("PYTHON" + minor.replace(".", ""))  # e.g. PYTHON313=/opt/py/bin/python3.13
    if env:
        yield env
    exe = shutil.which("python" + minor)
    if exe:
        yield exe
    pyenv = shutil.which("pyenv")
    if pyenv:  # pyenv's shim runs python3.13 only when that version is selected: ask pyenv itself
        out = subprocess.run([pyenv, "versions", "--bare"], capture_output=True, text=True)
        names = [v.strip() for v in out.stdout.split() if re.fullmatch(re.escape(minor) + r"\.\d+", v.strip())]
        names.sort(key=lambda v: tuple(int(x) for x in v.split(".")))
        root = subprocess.run([pyenv, "root"], capture_output=True, text=True).stdout.strip()
        for name in reversed(names):
            yield os.path.join(root, "versions", name, "bin", "python" + minor)
    for d in ("/usr/local/bin", "/usr/bin"):
        yield os.path.join(d, "python" + minor)


def find_python(minor: str) -> str | None:
    """An interpreter of Python ``minor`` (e.g. '3.13') on this machine, or None."""
    for exe in _candidates(minor):
        if os.path.isfile(exe) and _python_version(exe) == minor:
            return exe
    return None


def _req_digest(version: str) -> str:
    h = hashlib.sha256()
    for name in (f"blender-{version}.txt", "common.txt"):
        with open(os.path.join(REQ_DIR, name), "rb") as f:
            h.update(f.read())
    return h.hexdigest()


def venv_python(version: str) -> str:
    """The interpreter of ``.venv-<version>``, creating or updating the venv if needed."""
    if version not in VERSIONS:
        raise EnvError(f"unknown Blender version {version!r} (supported: {', '.join(VERSIONS)})")
    venv = os.path.join(ROOT, f".venv-{version}")
    py = os.path.join(venv, "bin", "python")
    stamp = os.path.join(venv, STAMP)
    digest = _req_digest(version)
    if os.path.isfile(py) and os.path.isfile(stamp) and open(stamp).read().strip() == digest:
        return py
    base = find_python(VERSIONS[version])
    if base is None:
        raise EnvError(f"Python {VERSIONS[version]} not found (bpy for Blender {version} needs it; "
                       f"set PYTHON{VERSIONS[version].replace('.', '')}=/path/to/python{VERSIONS[version]})")
    print(f"blender_env: creating {os.path.relpath(venv, ROOT)} with {base} "
          f"(requirements/blender-{version}.txt, about 1 GB)", flush=True)
    if os.path.isdir(venv):
        shutil.rmtree(venv)
    subprocess.run([base, "-m", "venv", venv], check=True)
    subprocess.run([py, "-m", "pip", "install", "--quiet", "--upgrade", "pip"], check=True)
    subprocess.run([py, "-m", "pip", "install", "--quiet", "-r",
                    os.path.join(REQ_DIR, f"blender-{version}.txt")], check=True)
    with open(stamp, "w") as f:
        f.write(digest + "\n")
    return py


_PRINT = threading.Lock()
_COUNT = re.compile(r"(\d+) (passed|failed|errors?|skipped|xfailed|xpassed)")


def _run_pytest(version: str, pytest_args: list[str], live: bool = True) -> dict:
    """pytest in one version's venv. ``live``: its output as it comes; else (versions run at
    once) all of it in one block when it ends, so the versions' logs do not interleave."""
    py = venv_python(version)
    head = f"\n===== Blender {version}: pytest {' '.join(pytest_args)} =====\n"
    if live:
        print(head, end="", flush=True)
    else:
        with _PRINT:  # one line each (threads' prints would interleave)
            sys.stdout.write(f"Blender {version}: started\n")
            sys.stdout.flush()
    t0 = time.monotonic()
    proc = subprocess.Popen([py, "-m", "pytest", *pytest_args], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT)
    last = ""
    out = [head]
    for raw in proc.stdout:
        line = raw.decode("utf-8", "replace").replace("\0", "")
        if live:
            sys.stdout.write(line)
        else:
            out.append(line)
        if _COUNT.search(line) and " in " in line:
            last = line
    proc.wait()
    if not live:
        with _PRINT:
            sys.stdout.write("".join(out))
            sys.stdout.flush()
    counts = {"passed": 0, "failed": 0, "errors": 0, "skipped": 0}
    for n, kind in _COUNT.findall(last):
        kind = "errors" if kind.startswith("error") else kind
        if kind in counts:
            counts[kind] += int(n)
    ok = proc.returncode == 0
    return dict(version=version, ok=ok, rc=proc.returncode, seconds=time.monotonic() - t0, **counts)


def cmd_test(versions: list[str], pytest_args: list[str], jobs: int = 1) -> int:
    """pytest on each version, ``jobs`` versions at once (their venvs set up first, one by one):
    a test session leaves a core idle much of the time (Python between the GPU and Cycles
    passes), so two sessions on two cores finish sooner than one after the other."""
    import concurrent.futures

    results, skipped, broken = [], [], []
    ready = []
    for v in versions:
        try:
            venv_python(v)
            ready.append(v)
        except EnvError as exc:
            print("\n" + "!" * 78 + f"\n!! Blender {v} SKIPPED: {exc}\n" + "!" * 78, flush=True)
            skipped.append(v)
        except subprocess.CalledProcessError as exc:
            print(f"\n!! Blender {v}: setting up its venv failed: {exc}", flush=True)
            broken.append(v)
    t0 = time.monotonic()
    jobs = max(1, min(int(jobs), len(ready) or 1))
    with concurrent.futures.ThreadPoolExecutor(max_workers=jobs) as pool:
        results = list(pool.map(lambda v: _run_pytest(v, pytest_args or ["-q"], live=jobs == 1), ready))
    wall = time.monotonic() - t0
    print("\n===== hdribl test matrix =====")
    for r in results:
        status = "ok" if r["ok"] else f"FAILED (pytest exit {r['rc']})"
        print(f"Blender {r['version']:4s}  {r['passed']:4d} passed  {r['failed'] + r['errors']:3d} failed  "
              f"{r['skipped']:3d} skipped  {r['seconds']:6.0f} s  {status}")
    for v in skipped:
        print(f"Blender {v:4s}  SKIPPED (its Python is missing)")
    for v in broken:
        print(f"Blender {v:4s}  FAILED (venv set-up)")
    passed = sum(r["passed"] for r in results)
    failed = sum(r["failed"] + r["errors"] for r in results) + len(broken)
    if jobs > 1:
        print(f"wall {wall:.0f} s for {len(results)} versions, {jobs} at a time")
    print(f"matrix: {passed} passed, {failed} failed")
    bad = broken or any(not r["ok"] for r in results) or (skipped and os.environ.get("CI"))
    return 1 if bad else 0


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="blender_env.py", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    t = sub.add_parser("test", help="run the test suite on each supported Blender")
    t.add_argument("--versions", default=",".join(VERSIONS), help="comma list (default: all)")
    t.add_argument("--jobs", type=int, default=int(os.environ.get("HDRIBL_TEST_JOBS", "1")),
                   help="versions tested at once (default 1, or HDRIBL_TEST_JOBS)")
    t.add_argument("pytest_args", nargs=argparse.REMAINDER, help="after --: arguments for pytest")
    r = sub.add_parser("run", help="run a script (or -m MODULE) with one version's venv")
    r.add_argument("version")
    r.add_argument("args", nargs=argparse.REMAINDER)
    q = sub.add_parser("python", help="print one version's venv interpreter")
    q.add_argument("version")
    a = p.parse_args(argv)
    try:
        if a.cmd == "test":
            extra = a.pytest_args[1:] if a.pytest_args[:1] == ["--"] else a.pytest_args
            return cmd_test([v.strip() for v in a.versions.split(",") if v.strip()], extra, a.jobs)
        py = venv_python(a.version)
        if a.cmd == "python":
            print(py)
            return 0
        return subprocess.run([py, *a.args], cwd=os.getcwd()).returncode
    except EnvError as exc:
        print(f"blender_env.py: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
