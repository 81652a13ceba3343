"""Compiling CasADi functions to C once, cached on disk.

:func:`compile_functions` generates C code for a set of CasADi functions,
compiles it into a shared library with the system C compiler and loads it
back with ``casadi.external``. The library lives in a cache folder under the
user's cache directory (``$INTERACTION_BENCH_CACHE_DIR`` if set, else
``$XDG_CACHE_HOME/interaction_bench/casadi`` or ``~/.cache/...``; never inside
site-packages), named by a SHA-256 of the generated source, the compiler
command and the CasADi version: the same problem definition compiles once per
machine, a changed one gets a new file. Compilation writes to a temporary
name and renames atomically, so parallel sweep workers never load a
half-written library.

Where no C compiler is found (``$CC``, ``cc``, ``gcc``, ``clang`` on PATH) the
functions are returned uncompiled (CasADi's virtual machine: slower, same
results) after one log line.
"""

from __future__ import annotations

import hashlib
import logging
import os
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

LOGGER = logging.getLogger("interaction_bench.controllers.nmpc")
#: flags: -O1 runs the NMPC's functions as fast as -O2/-O3 here (0.37 ms) and compiles
#: in half the time (15 s instead of 31-37 s on a loaded 2-core machine); -march=native
#: would gain 12 % but makes the cached library machine-specific
COMPILE_FLAGS = ("-O1", "-fPIC", "-shared")


@dataclass(frozen=True)
class CompileReport:
    """What :func:`compile_functions` did, for logs and benchmarks."""

    compiled: bool
    cache_hit: bool
    library: str | None
    codegen_s: float
    compile_s: float
    reason: str


def cache_directory() -> Path:
    """Folder of compiled libraries (created on demand): ``cache_root()/casadi``.

    With the project cache switched off (``INTERACTION_BENCH_CACHE_DIR=off``) the libraries go
    to a folder of this process's temporary directory (compiled again by the next process).
    """
    from interaction_bench.compiled import cache_root

    root = cache_root()
    if root is None:
        return Path(tempfile.gettempdir()) / f"interaction_bench_casadi_{os.getpid()}"
    return root / "casadi"


def find_compiler() -> str | None:
    """Path of a C compiler: ``$CC`` if set (and found), else cc, gcc or clang on PATH."""
    requested = os.environ.get("CC")
    if requested:
        return shutil.which(requested)
    for name in ("cc", "gcc", "clang"):
        path = shutil.which(name)
        if path:
            return path
    return None


def compile_functions(name: str, functions: list[ca.Function], mode: str = "auto") -> tuple[dict[str, ca.Function], CompileReport]:
    """Compiled versions of ``functions`` (by name), or the originals if that is not possible.

    ``mode``: ``"auto"`` (compile when a compiler exists, else fall back with a
    log line), ``"never"`` (uncompiled), ``"always"`` (raise without a compiler).
    """
    originals = {f.name(): f for f in functions}
    if mode not in ("auto", "never", "always"):
        raise ValueError(f"compile mode must be 'auto', 'never' or 'always', got {mode!r}")
    if mode == "never":
        return originals, CompileReport(False, False, None, 0.0, 0.0, "compilation switched off")
    compiler = find_compiler()
    if compiler is None:
        if mode == "always":
            raise RuntimeError("no C compiler found (set CC or install gcc) and compile='always'")
        message = f"{name}: no C compiler found; running the uncompiled CasADi functions (slower)"
        LOGGER.warning(message)
        return originals, CompileReport(False, False, None, 0.0, 0.0, "no C compiler")
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as scratch:
        generator = ca.CodeGenerator(f"{name}.c", {"with_header": False})
        for function in functions:
            generator.add(function)
        generator.generate(scratch + os.sep)
        source = Path(scratch, f"{name}.c").read_bytes()
        codegen_s = time.perf_counter() - start
        digest = hashlib.sha256(
            source + repr((compiler, COMPILE_FLAGS, ca.__version__)).encode()
        ).hexdigest()[:20]
        folder = cache_directory()
        library = folder / f"{name}_{digest}.so"
        cache_hit = library.exists()
        compile_s = 0.0
        if not cache_hit:
            folder.mkdir(parents=True, exist_ok=True)
            begin = time.perf_counter()
            fd, partial = tempfile.mkstemp(prefix=f".{name}_", suffix=".so", dir=folder)
            os.close(fd)
            command = [compiler, *COMPILE_FLAGS, str(Path(scratch, f"{name}.c")), "-o", partial, "-lm"]
            result = subprocess.run(command, capture_output=True, text=True)
            if result.returncode != 0:
                os.unlink(partial)
                if mode == "always":
                    raise RuntimeError(f"compiling {name} failed: {result.stderr.strip()[:500]}")
                LOGGER.warning("%s: C compilation failed; running uncompiled (slower): %s", name,
                               result.stderr.strip().splitlines()[-1:] or "")
                return originals, CompileReport(False, False, None, codegen_s, 0.0, "compiler error")
            os.replace(partial, library)
            compile_s = time.perf_counter() - begin
    loaded = {f_name: ca.external(f_name, str(library)) for f_name in originals}
    reason = "loaded from cache" if cache_hit else "compiled"
    return loaded, CompileReport(True, cache_hit, str(library), codegen_s, compile_s, reason)
