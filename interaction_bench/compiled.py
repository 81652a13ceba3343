"""Optional compiled paths (numba), shared by every task and controller.

The hot loops of the tasks (per-physics-step contact and friction laws) and
of some controllers (the PCAC step) have a readable NumPy/Python reference
implementation and a numba-compiled twin that tests hold equal to it. This
module is the one place that decides whether the compiled twins are used:

* :data:`numba` is the numba module, or ``None`` when numba is not
  installed or ``INTERACTION_BENCH_NO_NUMBA=1`` is set (then every area
  runs its reference path);
* :func:`jit` compiles a function with numba's on-disk cache (or returns it
  unchanged without numba);
* :func:`mj_step_address` and :data:`call_mj_step` let a compiled loop call
  MuJoCo's C ``mj_step(m, d)`` directly (through the address of the function
  in the ``libmujoco`` the Python bindings loaded, and the ``_address`` of
  the ``MjModel``/``MjData``), so one control period of physics with a
  task's own per-step laws is one compiled call instead of a Python loop.
  MuJoCo still counts warnings (divergences) in ``data.warning``. A fatal
  MuJoCo error inside such a loop aborts the process rather than raising
  (sweeps run episodes in worker processes, so that costs one run);
* :func:`note_fallback` logs, once per area and process, that the reference
  path runs and what it costs.

Compilation happens on first use and is cached on disk, so later processes
load it; the benchmarks time that first call separately. Every disk cache of
the project (numba's, the NMPC's compiled CasADi libraries, the robust LMI
designs) lives under :func:`cache_root`: ``$INTERACTION_BENCH_CACHE_DIR``, else
``$XDG_CACHE_HOME/interaction_bench`` or ``~/.cache/interaction_bench`` —
never inside the installed package (a non-editable install then leaves no
files behind on uninstall, and a read-only site-packages works). For numba
this sets ``NUMBA_CACHE_DIR`` to ``cache_root()/numba`` when it is importing
numba first, the folder is writable and you have not set it yourself; it is a
process-wide numba setting, so numba functions of your own in the same
process cache there too.
"""

from __future__ import annotations

import ctypes
import glob
import logging
import os
import sys
from pathlib import Path

LOGGER = logging.getLogger("interaction_bench.compiled")

#: set to 1 to run every area's pure-Python / NumPy reference path
DISABLE_ENV = "INTERACTION_BENCH_NO_NUMBA"


#: names that switch the project's disk caches off (``INTERACTION_BENCH_CACHE_DIR=off``)
CACHE_OFF = ("0", "off", "none", "false")


def cache_root() -> Path | None:
    """The project's cache folder (see the module docstring); None if switched off."""
    configured = os.environ.get("INTERACTION_BENCH_CACHE_DIR")
    if configured is not None and configured.strip().lower() in CACHE_OFF + ("",):
        return None
    if configured:
        return Path(configured).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "interaction_bench"


def _writable_folder(folder: Path) -> bool:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / f".write-test-{os.getpid()}"
        probe.write_text("")
        probe.unlink()
        return True
    except OSError:
        return False


def _point_numba_cache_to_the_project_cache() -> None:
    if "NUMBA_CACHE_DIR" in os.environ or "numba" in sys.modules:
        return  # the user chose, or numba already read its configuration
    root = cache_root()
    if root is not None and _writable_folder(root / "numba"):
        os.environ["NUMBA_CACHE_DIR"] = str(root / "numba")


def _load_numba():
    if os.environ.get(DISABLE_ENV, "").strip() not in ("", "0"):
        return None
    _point_numba_cache_to_the_project_cache()
    try:
        import numba as module
    except ImportError:  # pragma: no cover - numba is a dependency; kept for minimal installs
        return None
    return module


numba = _load_numba()
AVAILABLE = numba is not None


def jit(function=None, **options):
    """``numba.njit(cache=True, **options)`` when numba is available, else the function itself.

    Usable as ``jit(f)``, ``@jit`` or ``@jit(nogil=True)``.
    """

    def decorate(f):
        if numba is None:
            return f
        return numba.njit(cache=True, **options)(f)

    return decorate(function) if function is not None else decorate


def inlinable(function):
    """A helper callable from compiled kernels and from their Python references alike.

    With numba: ``numba.extending.register_jitable`` (compiled into each kernel that
    calls it; plain Python when called from Python); without numba the function itself.
    """
    if numba is None:
        return function
    from numba.extending import register_jitable

    return register_jitable(function)


def mj_step_address() -> int | None:
    """Address of the C function ``mj_step`` in the libmujoco the Python bindings loaded (None if not found)."""
    import mujoco

    folder = os.path.dirname(mujoco.__file__)
    for pattern in ("libmujoco.so*", "libmujoco*.dylib", "mujoco.dll"):
        for path in sorted(glob.glob(os.path.join(folder, pattern))):
            try:
                return int(ctypes.cast(ctypes.CDLL(path).mj_step, ctypes.c_void_p).value)
            except (OSError, AttributeError):
                continue
    return None


def _build_call_mj_step():
    from llvmlite import ir
    from numba.extending import intrinsic

    @intrinsic
    def call_mj_step(typingctx, function, model, data):
        """``mj_step(model, data)`` through integer addresses, inside compiled code."""
        from numba import types

        signature = types.void(function, model, data)

        def codegen(context, builder, sig, args):
            pointer = ir.IntType(8).as_pointer()
            function_type = ir.FunctionType(ir.VoidType(), [pointer, pointer])
            callee = builder.inttoptr(args[0], function_type.as_pointer())
            builder.call(callee, [builder.inttoptr(args[1], pointer), builder.inttoptr(args[2], pointer)])
            return context.get_dummy_value()

        return signature, codegen

    return call_mj_step


#: numba intrinsic ``call_mj_step(function_address, model_address, data_address)`` (None without numba)
call_mj_step = _build_call_mj_step() if numba is not None else None

_NOTED: set[str] = set()


def note_fallback(area: str, consequence: str) -> None:
    """One log line per area and process: the compiled path is not available here."""
    if area in _NOTED:
        return
    _NOTED.add(area)
    reason = f"{DISABLE_ENV} is set" if os.environ.get(DISABLE_ENV, "").strip() not in ("", "0") else "numba is not installed"
    LOGGER.warning("%s: %s, running the reference implementation (%s)", area, reason, consequence)
