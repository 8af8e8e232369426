"""Compiled NLP functions: CasADi-generated C for one OCP shape, compiled once, cached on disk.

IPOPT calls five functions of the NLP per iteration (objective, constraints, their derivatives,
the Lagrangian's Hessian). ``Libraries`` writes them as C (``generate_dependencies``), compiles
them with the machine's C compiler into a shared library in a per-user cache folder and hands
out its path; ``nlpsol`` then loads the functions from there instead of interpreting them.

The file name is a digest of everything the compiled code depends on: the NLP's expression graph
(so the shape, the equations and the vehicle's constants), the CasADi version, the compiler's
version and the flags. A later run, or another process, finds the library and loads it.

Modes (``PlannerSettings.codegen``):

- ``"off"``: interpreted functions (CasADi's SX virtual machine);
- ``"on"``: a missing library is compiled before it is used, synchronously (batch runs; the
  planner's ``warm_up`` compiles every shape it warms up, before the run starts);
- ``"background"``: a missing library is compiled by a separate low-priority process while the
  interpreted functions serve; later solves load it (the web app).

Compiled and interpreted functions run the same floating-point operations in the same order;
on the reference machine their IPOPT iterates were bitwise equal (docs/performance.md), so which
of them served a solve does not change the plan. Without a compiler (or when compiling fails)
everything stays interpreted, and one line says so.

The cache folder is ``$AGV_MPC_CACHE``, else ``$XDG_CACHE_HOME/agv-mpc``, else
``~/.cache/agv-mpc``. ``$AGV_MPC_CC`` names the compiler ("none": no compiler).
"""

from __future__ import annotations

import contextlib
import ctypes
import hashlib
import logging
import os
import shutil
import signal
import subprocess
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Literal

import casadi as ca

Codegen = Literal["off", "on", "background"]
CODEGEN_MODES: tuple[Codegen, ...] = ("off", "on", "background")
FLAGS = ("-O1", "-fPIC", "-shared")  # no -march, no -ffast-math: same arithmetic as the VM
COMPILE_TIMEOUT_S = 1800.0
LOG = logging.getLogger("agv_core.codegen")
PR_SET_PDEATHSIG = 1  # prctl(2): the signal this process gets when its parent dies


def cache_folder() -> Path:
    """The per-user folder of compiled libraries."""
    if os.environ.get("AGV_MPC_CACHE"):
        return Path(os.environ["AGV_MPC_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "agv-mpc"


def find_compiler() -> str | None:
    """``$AGV_MPC_CC`` ("none": no compiler), else gcc or cc on the PATH, else None."""
    named = os.environ.get("AGV_MPC_CC")
    if named is not None:
        return None if named.lower() in ("", "none") else shutil.which(named)
    return shutil.which("gcc") or shutil.which("cc")


def _compiler_version(compiler: str) -> str:
    try:
        out = subprocess.run(
            [compiler, "--version"], capture_output=True, text=True, timeout=30, check=True
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.stdout.splitlines()[0] if out.stdout else "unknown"


def nlp_digest(nlp: dict) -> str:
    """A digest of the NLP's expression graph (x, p -> f, g)."""
    function = ca.Function("nlp", [nlp["x"], nlp["p"]], [nlp["f"], nlp["g"]])
    return hashlib.sha256(function.serialize().encode()).hexdigest()


class Libraries:
    """Compiled NLP libraries of one cache folder; thread-safe, never raises on a failed compile.

    ``path_of(name, nlp)`` is where the library of an NLP lives; ``ready`` tells whether it is
    there; ``compile_now`` makes it (the C source is generated in the calling thread, CasADi
    not being thread-safe; the compiler runs on all cores). The background path runs
    ``compile_now`` in a separate, low-priority process (``detach``; the OCPs':
    ``agv_core.planning.background``, the plant's step: ``agv_core.plant.background``).
    """

    def __init__(
        self,
        folder: Path | None = None,
        compiler: str | None = None,
        flags: tuple[str, ...] = FLAGS,
        find: bool = True,
    ) -> None:
        self.folder = folder or cache_folder()
        self.compiler = compiler if compiler is not None or not find else find_compiler()
        self.flags = flags
        self._version = _compiler_version(self.compiler) if self.compiler else ""
        self._lock = threading.Lock()
        self._failed: set[Path] = set()
        self._said_no_compiler = False

    @property
    def available(self) -> bool:
        """Whether there is a compiler (an existing library loads without one)."""
        if self.compiler is None and not self._said_no_compiler:
            self._said_no_compiler = True
            LOG.warning(
                "agv-mpc: no C compiler found (gcc, cc or $AGV_MPC_CC): the NLP functions are "
                "interpreted"
            )
        return self.compiler is not None

    def path_of(self, name: str, nlp: dict) -> Path:
        """Where the library of this NLP's functions lives."""
        return self._path(name, nlp_digest(nlp))

    def path_of_function(self, function: ca.Function) -> Path:
        """Where the library of one plain function lives."""
        digest = hashlib.sha256(function.serialize().encode()).hexdigest()
        return self._path(function.name(), digest)

    def _path(self, name: str, digest: str) -> Path:
        key = "\n".join((digest, ca.__version__, self._version, " ".join(self.flags)))
        return self.folder / f"{name}-{hashlib.sha256(key.encode()).hexdigest()[:20]}.so"

    def ready(self, path: Path) -> bool:
        return path.is_file()

    def failed(self, path: Path) -> bool:
        return path in self._failed

    def compile_now(
        self, libraries: list[tuple[Path, list[ca.Function]]], workers: int | None = None
    ) -> None:
        """Compile the missing libraries of these (path, functions in it), by default on all
        cores (``nlp_functions`` gives an nlpsol's)."""
        jobs = self._sources(libraries)
        if not jobs:
            return
        workers = max(1, min(len(jobs), workers or os.cpu_count() or 1))
        with ThreadPoolExecutor(workers) as pool:
            list(pool.map(lambda job: self._compile(*job), jobs))

    def _sources(self, libraries: list[tuple[Path, list[ca.Function]]]) -> list[tuple[Path, Path]]:
        """Generate the C source of every library not there, not failed and not queued."""
        if not self.available:
            return []
        jobs: list[tuple[Path, Path]] = []
        self.folder.mkdir(parents=True, exist_ok=True)
        _sweep(self.folder)
        for path, functions in libraries:
            with self._lock:
                skip = self.ready(path) or path in self._failed
            if skip or any(path == queued for queued, _ in jobs):
                continue
            stem = f"src_{os.getpid()}_{threading.get_ident()}_{path.stem.replace('-', '_')}"
            generator = ca.CodeGenerator(stem, {"with_header": False})
            for function in functions:
                generator.add(function)
            source = Path(generator.generate(str(self.folder) + os.sep))
            jobs.append((path, source))
        return jobs

    def _compile(self, path: Path, source: Path) -> None:
        partial = source.with_suffix(".so")
        command = [str(self.compiler), *self.flags, str(source), "-o", str(partial), "-lm"]
        try:
            subprocess.run(command, capture_output=True, check=True, timeout=COMPILE_TIMEOUT_S)
            os.replace(partial, path)  # atomic: another process sees all of it or nothing
        except (OSError, subprocess.SubprocessError) as error:
            with self._lock:
                self._failed.add(path)
            LOG.warning("agv-mpc: compiling %s failed (%s): interpreted", path.name, error)
        finally:
            source.unlink(missing_ok=True)
            partial.unlink(missing_ok=True)


def detach() -> None:
    """Make this process a background compiler: run at the lowest priority, hold none of the
    parent's terminal or pipes (a caller that reads the parent's output to its end must not wait
    for a compile), and die with the parent (Linux; elsewhere the process ends when its compile
    does)."""
    with contextlib.suppress(OSError):
        os.nice(19)
    devnull = os.open(os.devnull, os.O_RDWR)
    for fd in (0, 1, 2):
        os.dup2(devnull, fd)
    os.close(devnull)
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL))


def nlp_functions(solver: ca.Function) -> list[ca.Function]:
    """What ``nlpsol`` loads from a library: the NLP (its oracle) and the functions it made."""
    return [solver.oracle(), *(solver.get_function(name) for name in solver.get_function())]


def _sweep(folder: Path) -> None:
    """Remove the sources and partial libraries of compiling processes that ended early."""
    for leftover in folder.glob("src_*"):
        try:
            os.kill(int(leftover.name.split("_")[1]), 0)
        except ProcessLookupError:
            leftover.unlink(missing_ok=True)
        except (ValueError, IndexError, OSError):
            continue


def cache_size(folder: Path | None = None) -> tuple[int, int]:
    """Number of libraries and their bytes in the cache folder."""
    folder = folder or cache_folder()
    files = list(folder.glob("*.so")) if folder.is_dir() else []
    return len(files), sum(f.stat().st_size for f in files)
