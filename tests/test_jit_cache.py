"""The JIT compiler's side effects: quiet output, stale cache locks, an unwritable cache.

Issue 20, items 3, 10 and 14 (read-only HOME). Every compile here is of one trivial form
(a constant times dx on a 1-cell interval, well under a second) into a fresh temporary
cache, so the tests cost the same cold or warm; the rest is pure Python.
"""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from dolfinx_cell import jit, logs

ROOT = Path(__file__).resolve().parents[1]

#: compiles one trivial form; ``--interrupt``: SIGINT arrives while the C compiler runs
TINY = """
import sys, time
from mpi4py import MPI
import ufl
from dolfinx import fem, mesh
from dolfinx_cell import compat, logs
logs.quiet()
m = mesh.create_unit_interval(MPI.COMM_SELF, 1)
if "--interrupt" in sys.argv:
    import cffi, signal
    cffi.FFI.compile = lambda self, *a, **k: signal.raise_signal(signal.SIGINT)
t0 = time.perf_counter()
fem.form(fem.Constant(m, 1.0) * ufl.dx(domain=m))
print(f"compiled in {time.perf_counter() - t0:.2f} s into {compat.jit_cache_dir()}")
"""


def _env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != logs.VERBOSE_ENV}
    env.update(PYTHONPATH=str(ROOT), OMPI_ALLOW_RUN_AS_ROOT="1",
               OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1", **extra)
    return env


def _python(code: str, *args: str, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code, *args], env=_env(**env), cwd=ROOT,
                          capture_output=True, text=True, timeout=300)


def _pending(folder: Path) -> list[Path]:
    """Cache locks without their ``.c.cached`` (what an interrupted compile leaves)."""
    return [c for c in folder.glob("*.c") if not c.with_suffix(".c.cached").exists()]


# ------------------------------------------------------------------ item 3: quiet


QUIET_PROBE = """
import logging, sys
logging.basicConfig()  # what FFCx 0.5 does on import: a stderr handler on the root logger
from dolfinx_cell import logs
quiet = logs.quiet()
root = logging.getLogger()
root.setLevel(logging.INFO)  # what distutils does around each compile (cffi)
root.info("x86_64-linux-gnu-gcc -c libffcx_forms_0.c")
for name in ("ffcx", "UFL", "dolfinx"):
    logging.getLogger(name).setLevel(logging.DEBUG)
    logging.getLogger(name).info(f"INFO record of {name}")
root.addHandler(logging.StreamHandler(sys.stdout))  # a handler that appears later
root.info("x86_64-linux-gnu-gcc -shared libffcx_forms_0.o")
logging.getLogger("ffcx").info("INFO record of ffcx, later")
logging.getLogger("ffcx").warning("a real warning")
print("quiet" if quiet else "verbose")
"""


def test_quiet_hides_compiler_lines_and_keeps_warnings():
    r = _python(QUIET_PROBE)
    out = r.stdout + r.stderr
    assert r.returncode == 0, r.stderr
    assert "gcc" not in out and "INFO" not in out, out
    assert "a real warning" in out and r.stdout.splitlines()[-1] == "quiet"


@pytest.mark.parametrize("how", ["env", "argv"])
def test_verbose_keeps_compiler_lines(how):
    """``DOLFINX_CELL_VERBOSE=1``, or ``--verbose`` given to a demo, keeps them (the probe
    above would print them: it is not vacuous)."""
    if how == "env":
        r = _python(QUIET_PROBE, **{logs.VERBOSE_ENV: "1"})
    else:
        probe = QUIET_PROBE.replace("logs.quiet()", "__import__('dolfinx_cell.demo_support')"
                                    ".demo_support.quiet()")
        r = _python(probe, "--verbose")
    out = r.stdout + r.stderr
    assert r.returncode == 0, r.stderr
    assert "gcc -c" in out and "gcc -shared" in out and "INFO record of UFL" in out
    assert r.stdout.splitlines()[-1] == "verbose"


def _calls_quiet(node: ast.AST) -> bool:
    if not (isinstance(node, ast.Expr) and isinstance(node.value, ast.Call)):
        return False
    f = node.value.func
    return (isinstance(f, ast.Name) and f.id == "quiet") or (
        isinstance(f, ast.Attribute) and f.attr == "quiet"
        and isinstance(f.value, ast.Name) and f.value.id == "demo_support")


SCRIPTS = sorted((ROOT / "demos").glob("demo_*.py")) + sorted(
    (ROOT / "benchmarks").glob("bench_*.py"))


@pytest.mark.parametrize("script", SCRIPTS, ids=[s.stem for s in SCRIPTS])
def test_every_demo_and_benchmark_quiets_before_computing(script: Path):
    """A demo's first statement after its imports, a benchmark's first in ``main()``, is
    ``quiet()`` from :mod:`dolfinx_cell.demo_support` (as the CLI does before it runs)."""
    tree = ast.parse(script.read_text(encoding="utf-8"))
    body = tree.body
    mains = [n for n in body if isinstance(n, ast.FunctionDef) and n.name == "main"]
    if mains:
        body = [n for n in mains[0].body if not (isinstance(n, ast.Expr)
                                                 and isinstance(n.value, ast.Constant))]
    code = [n for n in body if not isinstance(n, (ast.Import, ast.ImportFrom))
            and not (isinstance(n, ast.Expr) and isinstance(n.value, ast.Constant))]
    assert code and _calls_quiet(code[0]), f"{script.name}: quiet() is not called first"
    imported = {a.name for n in tree.body if isinstance(n, ast.ImportFrom)
                and n.module in ("dolfinx_cell.demo_support", "dolfinx_cell") for a in n.names}
    assert imported & {"quiet", "demo_support"}, script.name


# ------------------------------------------------------------ item 10: stale locks


def test_interrupted_compile_leaves_the_cache_usable(tmp_path):
    """SIGINT during the C compile leaves ``<module>.c`` without ``.c.cached`` (FFCx's
    clean-up catches Exception only); the next run removes that lock at once, since its
    process is gone, and compiles, quietly (before: TimeoutError after 10 s, every run)."""
    cache = tmp_path / "fenics"
    first = _python(TINY, "--interrupt", XDG_CACHE_HOME=str(tmp_path))
    assert first.returncode != 0 and "KeyboardInterrupt" in first.stderr, first.stderr
    stale = _pending(cache)
    assert len(stale) == 1, sorted(p.name for p in cache.iterdir())

    second = _python(TINY, XDG_CACHE_HOME=str(tmp_path))
    assert second.returncode == 0, second.stderr[-3000:]
    lines = second.stderr.splitlines()
    assert len(lines) == 1 and "removed the stale JIT lock" in lines[0], second.stderr
    assert str(stale[0]) in lines[0] and "its compiling process is gone" in lines[0]
    assert "INFO" not in second.stdout + second.stderr  # a cold compile, quiet (item 3)
    assert not _pending(cache) and stale[0].with_suffix(".c.cached").exists()
    assert not list(cache.glob("*.owner"))  # owner records go once the module is done


def _lock(folder: Path, age: float = 0.0) -> Path:
    c = folder / "libffcx_forms_0123.c"
    c.write_text("")
    if age:
        t = time.time() - age
        os.utime(c, (t, t))
    return c


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def test_stale_reason_tells_live_from_gone(tmp_path):
    """A lock is stale when its owner is gone (or is this very process, which abandoned
    it), or, with no owner known, when it is older than FFCx's timeout; never while its
    owner lives, however old."""
    c = _lock(tmp_path)
    assert jit.stale_reason(c, timeout=10) == ""  # unknown owner, young: maybe compiling
    old = _lock(tmp_path, age=60)
    assert "60 s old" in jit.stale_reason(old, timeout=10)
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)"])
    try:
        time.sleep(0.2)
        jit.write_owner(old, sleeper.pid)
        assert jit.stale_reason(old, timeout=10) == ""  # live owner: waited for
        rec = json.loads(old.with_name("libffcx_forms_0123.c.owner").read_text())
        rec["start"] = "1"  # the same pid, another process (a reused pid)
        old.with_name("libffcx_forms_0123.c.owner").write_text(json.dumps(rec))
        assert jit.stale_reason(old, timeout=10) == "its compiling process is gone"
    finally:
        sleeper.kill()
        sleeper.wait()
    young = _lock(tmp_path)
    jit.write_owner(young, _dead_pid())
    assert jit.stale_reason(young, timeout=10) == "its compiling process is gone"
    jit.write_owner(young)  # this process: a compile it abandoned (an interrupt it caught)
    assert jit.stale_reason(young, timeout=10) == "its compiling process is gone"
    young.with_suffix(".c.cached").write_text("")
    assert jit.stale_reason(young, timeout=10) == ""  # finished


def test_a_live_compile_is_waited_for_then_a_dead_one_is_taken_over(tmp_path, monkeypatch):
    """Through FFCx's own ``get_cached_module`` (wrapped on import of compat): another live
    process's lock stays in place while it is waited for; once that process is gone the
    lock is removed (one warning) and this process takes it."""
    import ffcx.codegeneration.jit as ffcx_jit

    from dolfinx_cell import compat  # noqa: F401  (installs the wrapper)

    monkeypatch.setattr(jit, "LIVE_WAIT_S", 0.5)
    c = _lock(tmp_path, age=60)
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)"])
    try:
        time.sleep(0.2)
        jit.write_owner(c, sleeper.pid)
        with pytest.raises(TimeoutError):
            ffcx_jit.get_cached_module(c.stem, [], tmp_path, 1)
        assert c.exists() and json.loads(c.with_suffix(".c.owner").read_text())["pid"] \
            == sleeper.pid
    finally:
        sleeper.kill()
        sleeper.wait()
    with pytest.warns(jit.CacheWarning, match="its compiling process is gone"):
        assert ffcx_jit.get_cached_module(c.stem, [], tmp_path, 1) == (None, None)
    assert c.exists() and json.loads(c.with_suffix(".c.owner").read_text())["pid"] \
        == os.getpid()


# ------------------------------------------------- item 14: an unwritable cache folder


def test_plan_cache(tmp_path):
    """A writable folder is kept; an unwritable one is replaced by a private folder under
    the temporary folder (not one that others may write); with none, no folder."""
    assert jit.plan_cache(tmp_path / "ok") == jit.CachePlan(tmp_path / "ok", tmp_path / "ok")
    (tmp_path / "file").write_text("")
    bad = tmp_path / "file" / "cache" / "fenics"
    plan = jit.plan_cache(bad, tmp_root=tmp_path)
    shared = tmp_path / f"dolfinx_cell-jit-{os.getuid()}"
    assert plan.folder == shared and (shared.stat().st_mode & 0o777) == 0o700
    msg = plan.message()
    assert "\n" not in msg and str(bad) in msg and str(shared) in msg
    assert "XDG_CACHE_HOME" in msg and "NotADirectoryError" in msg
    shared.chmod(0o777)  # someone else could plant modules there: not used
    other = jit.plan_cache(bad, tmp_root=tmp_path).folder
    assert other is not None and other != shared and other.parent == tmp_path
    assert (other.stat().st_mode & 0o077) == 0
    none = jit.plan_cache(bad, tmp_root=tmp_path / "file" / "tmp")
    assert none.folder is None and "XDG_CACHE_HOME" in none.message()


def test_unwritable_cache_runs_with_one_warning(tmp_path):
    """XDG_CACHE_HOME under a file (as a read-only HOME, even for root): the compile goes
    to the private temporary folder and stderr has one line (before: a 54-line
    traceback)."""
    (tmp_path / "file").write_text("")
    (tmp_path / "tmp").mkdir()
    r = _python(TINY, XDG_CACHE_HOME=str(tmp_path / "file" / "cache"),
                TMPDIR=str(tmp_path / "tmp"))
    assert r.returncode == 0, r.stderr[-3000:]
    fallback = tmp_path / "tmp" / f"dolfinx_cell-jit-{os.getuid()}"
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("dolfinx_cell: warning: CacheWarning:")
    assert str(tmp_path / "file" / "cache" / "fenics") in lines[0]
    assert str(fallback) in lines[0] and "XDG_CACHE_HOME" in lines[0]
    assert str(fallback) in r.stdout and list(fallback.glob("*.c.cached"))


def test_no_writable_cache_is_one_line_exit_2(tmp_path):
    """No cache folder can be written at all: the CLI says so in one line, exit 2, at its
    first compile (before anything is solved)."""
    (tmp_path / "file").write_text("")
    code = ("import sys, tempfile\n"
            f"tempfile.tempdir = {str(tmp_path / 'file' / 'tmp')!r}\n"
            "from dolfinx_cell.cli import main\n"
            "sys.exit(main(['sphere', '--n', '2', '--h', '0.5']))\n")
    r = _python(code, XDG_CACHE_HOME=str(tmp_path / "file" / "cache"))
    assert r.returncode == 2, r.stderr[-3000:]
    assert r.stdout == ""
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("dolfinx_cell: error: the JIT cache folder")
    assert str(tmp_path / "file" / "cache" / "fenics") in lines[0]
    assert "XDG_CACHE_HOME" in lines[0]
