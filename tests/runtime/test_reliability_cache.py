"""The user-robot cache: keyed by content and tool versions, atomic, self-repairing."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import irb140_fast as irb
from irb140_fast import _cache
from irb140_fast.description import load_dh

TWO_LINK = """
name = "two_link"
convention = "standard"
[[link]]
joint = "revolute"
a = 0.4
alpha = 0.0
d = 0.0
qlim = [-3.0, 3.0]
mass = 2.0
com = [-0.2, 0.0, 0.0]
inertia = [0.01, 0.03, 0.03, 0.0, 0.0, 0.0]
[[link]]
joint = "revolute"
a = 0.3
alpha = 0.0
d = 0.0
qlim = [-3.0, 3.0]
mass = 1.0
com = [-0.15, 0.0, 0.0]
inertia = [0.005, 0.01, 0.01, 0.0, 0.0, 0.0]
"""


@pytest.fixture
def cache_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("IRB140_FAST_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(_cache, "_LOADED", {})
    return tmp_path / "cache"


def _entry(cache_dir: Path) -> Path:
    entries = [p for p in cache_dir.iterdir() if p.is_dir()]
    assert len(entries) == 1
    return entries[0]


def test_key_depends_on_content_and_tool_versions(monkeypatch: pytest.MonkeyPatch) -> None:
    chain = load_dh(TWO_LINK)
    key = _cache.cache_key(chain)
    assert key == _cache.cache_key(load_dh(TWO_LINK))
    assert key != _cache.cache_key(load_dh(TWO_LINK.replace("mass = 1.0", "mass = 1.5")))
    import irb140_fast.codegen as codegen
    monkeypatch.setattr(codegen, "GENERATOR_VERSION", "999")
    assert key != _cache.cache_key(chain)


@pytest.mark.parametrize("tool, value", [
    ("sympy", "0.0.1"), ("cffi", "0.0.1"), ("compiler", "cc 0.1 (a different compiler)"),
    ("flags", ["-O0"]),
])
def test_key_covers_each_tool(monkeypatch: pytest.MonkeyPatch, tool: str,
                              value: object) -> None:
    chain = load_dh(TWO_LINK)
    key = _cache.cache_key(chain)
    if tool == "sympy":  # read from sympy's installed metadata, not by importing it
        real = _cache.distribution_version
        monkeypatch.setattr(_cache, "distribution_version",
                            lambda name: value if name == "sympy" else real(name))
    elif tool == "cffi":
        monkeypatch.setattr(_cache.cffi, "__version__", value)
    elif tool == "compiler":
        monkeypatch.setattr(_cache, "_compiler_version", lambda: value)
    else:
        monkeypatch.setattr(_cache, "CFLAGS", value)
    assert _cache.cache_key(chain) != key


def test_compiler_version_names_the_compiler(monkeypatch: pytest.MonkeyPatch) -> None:
    _cache._compiler_version.cache_clear()
    with monkeypatch.context() as m:
        m.setenv("CC", "no-such-compiler-xyz")
        try:
            assert _cache._compiler_version() == "no-such-compiler-xyz (version unknown)"
        finally:
            _cache._compiler_version.cache_clear()  # (computed again with the real CC)
    version = _cache._compiler_version()
    assert version and "unknown" not in version  # the real compiler answers --version


@pytest.mark.parametrize("damage", ["so bytes", "so missing", "entry.json truncated",
                                    "entry.json without so", "entry.json wrong type",
                                    "entry.json missing"])
def test_every_kind_of_damaged_entry_is_invalid(tmp_path: Path, damage: str) -> None:
    entry = tmp_path / "entry"
    entry.mkdir()
    so = entry / "module.so"
    so.write_bytes(b"\x7fELF fake shared object")
    import hashlib
    meta = {"so": so.name, "sha256": hashlib.sha256(so.read_bytes()).hexdigest()}
    (entry / "entry.json").write_text(json.dumps(meta))
    assert _cache._valid(entry)  # the intact entry
    if damage == "so bytes":
        so.write_bytes(b"\x7fELF fake shared objecT")
    elif damage == "so missing":
        so.unlink()
    elif damage == "entry.json truncated":
        (entry / "entry.json").write_text(json.dumps(meta)[:20])
    elif damage == "entry.json without so":
        (entry / "entry.json").write_text(json.dumps({"sha256": meta["sha256"]}))
    elif damage == "entry.json wrong type":
        (entry / "entry.json").write_text(json.dumps([1, 2]))
    else:
        (entry / "entry.json").unlink()
    assert not _cache._valid(entry)


def _gravity_in_subprocess(cache_dir: Path, path: Path) -> str:
    script = ("import sys, irb140_fast as irb; r = irb.Robot.from_dh(sys.argv[1]); "
              "print(repr(r.gravity([0.3, -0.7]).tolist()))")
    env = dict(os.environ, IRB140_FAST_CACHE=str(cache_dir))
    done = subprocess.run([sys.executable, "-c", script, str(path)], env=env,
                          capture_output=True, text=True, timeout=300, check=True)
    return done.stdout


def test_corrupted_entry_is_rebuilt_not_loaded(cache_dir: Path, tmp_path: Path) -> None:
    path = tmp_path / "two_link.toml"
    path.write_text(TWO_LINK)
    expected = _gravity_in_subprocess(cache_dir, path)  # builds the entry elsewhere
    entry = _entry(cache_dir)
    so = entry / json.loads((entry / "entry.json").read_text())["so"]
    so.write_bytes(b"not a shared object")  # (never mapped by this process)
    got = irb.Robot.from_dh(path).gravity(np.array([0.3, -0.7]))
    assert repr(got.tolist()) == expected.strip()
    assert so.read_bytes()[:4] == b"\x7fELF"


def test_two_processes_building_the_same_robot_both_succeed(cache_dir: Path,
                                                            tmp_path: Path) -> None:
    path = tmp_path / "two_link.toml"
    path.write_text(TWO_LINK)
    script = ("import sys, irb140_fast as irb; r = irb.Robot.from_dh(sys.argv[1]); "
              "print(repr(r.gravity([0.3, -0.7]).tolist()))")
    env = dict(os.environ, IRB140_FAST_CACHE=str(cache_dir))
    procs = [subprocess.Popen([sys.executable, "-c", script, str(path)], env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for _ in range(2)]
    outs = [p.communicate(timeout=300) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], [e for _, e in outs]
    assert outs[0][0] == outs[1][0]
    _entry(cache_dir)  # exactly one entry, no leftovers of the loser's build


def test_tool_versions_are_read_without_importing_them() -> None:
    """The key's versions are the installed ones (sympy is imported here only to check)."""
    import cffi
    import sympy

    assert _cache.distribution_version("sympy") == sympy.__version__
    assert _cache.distribution_version("cffi") == cffi.__version__
    assert _cache.distribution_version("no-such-distribution-xyz") == "none"


def test_compiler_is_asked_once_per_binary(cache_dir: Path,
                                           monkeypatch: pytest.MonkeyPatch) -> None:
    """``--version`` runs once; later processes read the note keyed by the binary's stat."""
    _cache._compiler_version.cache_clear()
    try:
        first = _cache._compiler_version()
        assert "unknown" not in first and (cache_dir / "compilers.json").is_file()
        _cache._compiler_version.cache_clear()  # as in a new process
        with monkeypatch.context() as m:
            m.setattr(subprocess, "run", _no_subprocess)
            assert _cache._compiler_version() == first
        notes = json.loads((cache_dir / "compilers.json").read_text())
        (stamp,) = notes
        _cache._compiler_version.cache_clear()
        (cache_dir / "compilers.json").write_text(json.dumps({stamp + "0": "cc stale"}))
        assert _cache._compiler_version() == first  # a stamp that no longer matches: asked
    finally:
        _cache._compiler_version.cache_clear()


def _no_subprocess(*args: object, **kwargs: object) -> None:
    raise AssertionError(f"the compiler was run again: {args}")


def test_loading_a_cached_robot_imports_no_sympy(cache_dir: Path, tmp_path: Path) -> None:
    """Issue 10 item 6: a cached robot loads without sympy (its import alone is ~0.2 s)
    and without running the compiler; the load time itself is measured in benchmarks."""
    path = tmp_path / "two_link.toml"
    path.write_text(TWO_LINK)
    _gravity_in_subprocess(cache_dir, path)  # builds the entry (and the compiler note)
    script = ("import sys, subprocess, irb140_fast as irb\n"
              "def spawn(*a, **k): raise SystemExit(f'spawned {a}')\n"
              "subprocess.Popen = spawn\n"
              "r = irb.Robot.from_dh(sys.argv[1])\n"
              "print('sympy' in sys.modules, r.gravity([0.3, -0.7]).shape)")
    env = dict(os.environ, IRB140_FAST_CACHE=str(cache_dir))
    done = subprocess.run([sys.executable, "-c", script, str(path)], env=env,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["False", "(2,)"]
