"""The project's disk caches live under one folder, never inside the installed package.

A numba cache written next to the modules of a non-editable install stays behind when pip
uninstalls it (pip removes only the files it installed), and the leftover folder then shadows
an editable install of the same package as an empty namespace package.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from interaction_bench.compiled import cache_root


def test_cache_root_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("INTERACTION_BENCH_CACHE_DIR", str(tmp_path / "mine"))
    assert cache_root() == tmp_path / "mine"
    monkeypatch.setenv("INTERACTION_BENCH_CACHE_DIR", "off")
    assert cache_root() is None
    monkeypatch.delenv("INTERACTION_BENCH_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_root() == tmp_path / "xdg" / "interaction_bench"


def _numba_cache_dir(env: dict[str, str]) -> str:
    code = "import interaction_bench.compiled, numba.core.config as c; print(c.CACHE_DIR)"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    return out.stdout.strip()


def test_numba_caches_under_the_project_cache_not_next_to_the_package(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "INTERACTION_BENCH_NO_NUMBA")}
    env["INTERACTION_BENCH_CACHE_DIR"] = str(tmp_path / "cache")
    assert Path(_numba_cache_dir(env)) == tmp_path / "cache" / "numba"
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "users_choice")  # a user's own setting wins
    assert Path(_numba_cache_dir(env)) == tmp_path / "users_choice"


def test_the_robust_design_and_nmpc_caches_share_the_root(monkeypatch, tmp_path):
    from interaction_bench.controllers.aerial.nmpc.compiled import cache_directory as nmpc_cache
    from interaction_bench.controllers.spacecraft.robust_lmi import cache_directory as design_cache

    monkeypatch.setenv("INTERACTION_BENCH_CACHE_DIR", str(tmp_path))
    assert nmpc_cache() == tmp_path / "casadi" and design_cache() == tmp_path / "robust_lmi"
    monkeypatch.setenv("INTERACTION_BENCH_CACHE_DIR", "off")
    assert design_cache() is None and nmpc_cache().parent == Path(__import__("tempfile").gettempdir())
