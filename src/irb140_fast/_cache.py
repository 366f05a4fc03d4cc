"""Generate and compile user robots on first use, into a per-user cache.

The key is the chain's content hash plus every version that changes the bytes or the
binary (generator, sympy, cffi, Python ABI, the C compiler and its flags). An entry is
built in a private temporary directory and moved into place with an atomic rename, so two
processes building the same robot both succeed; a file lock avoids building twice. An entry
whose recorded checksum does not match its shared object is treated as corrupt and rebuilt.
"""

from __future__ import annotations

import fcntl
import functools
import hashlib
import importlib.machinery
import importlib.util
import json
import os
import shlex
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path
from types import ModuleType

import cffi

from ._cffi_build import CFLAGS, make_builder
from .model import Chain

_LOADED: dict[str, ModuleType] = {}


def cache_root() -> Path:
    """``$IRB140_FAST_CACHE``, else ``$XDG_CACHE_HOME/irb140_fast``, else ``~/.cache/...``."""
    env = os.environ.get("IRB140_FAST_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "irb140_fast"


def cache_key(chain: Chain) -> str:
    """Hash of the description and of every tool version that affects the build."""
    try:
        import sympy
    except ImportError:  # pragma: no cover - reported by _generate
        sympy_version = "none"
    else:
        sympy_version = sympy.__version__
    from .codegen import GENERATOR_VERSION

    parts = [chain.content_hash(), GENERATOR_VERSION, sympy_version, cffi.__version__,
             sys.implementation.cache_tag, sysconfig.get_config_var("EXT_SUFFIX") or "",
             " ".join(CFLAGS), _compiler_version(), _csrc_digest()]
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:24]


@functools.lru_cache(maxsize=1)
def _compiler_version() -> str:
    """The C compiler setuptools will run ($CC, else Python's) and its ``--version`` line."""
    cc = os.environ.get("CC") or sysconfig.get_config_var("CC") or "cc"
    try:
        done = subprocess.run([*shlex.split(cc), "--version"], capture_output=True, text=True,
                              timeout=30)
    except (OSError, ValueError, subprocess.SubprocessError):
        return f"{cc} (version unknown)"
    return f"{cc} {(done.stdout.splitlines() or [''])[0]}"


def _csrc_digest() -> str:
    """Digest of the shared C and of the compiler's own source (so an edited generator
    never reuses an entry built by the old one, whatever its version string says)."""
    from ._cffi_build import CSRC

    codegen = Path(__file__).resolve().parent / "codegen"
    files = sorted(CSRC.glob("*.[ch]")) + sorted(codegen.rglob("*.py")) \
        + sorted(codegen.rglob("*.in"))
    h = hashlib.sha256()
    for p in files:
        h.update(p.name.encode() + p.read_bytes())
    return h.hexdigest()


def compiled_module(chain: Chain) -> tuple[ModuleType, str]:
    """The extension module for ``chain`` (built if needed) and its C prefix."""
    key = cache_key(chain)
    prefix = f"r{key[:12]}"
    if key in _LOADED:
        return _LOADED[key], prefix
    entry = cache_root() / key
    if not _valid(entry):
        _build_locked(chain, entry, prefix)
    module = _load(entry, f"_irbf_{key}")
    _LOADED[key] = module
    return module, prefix


def _valid(entry: Path) -> bool:
    meta = entry / "entry.json"
    try:
        info = json.loads(meta.read_text())
        so = entry / info["so"]
        return hashlib.sha256(so.read_bytes()).hexdigest() == info["sha256"]
    except (OSError, ValueError, KeyError, TypeError):
        return False


def _build_locked(chain: Chain, entry: Path, prefix: str) -> None:
    entry.parent.mkdir(parents=True, exist_ok=True)
    with open(entry.parent / f"{entry.name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            if not _valid(entry):
                _build(chain, entry, prefix)
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def _build(chain: Chain, entry: Path, prefix: str) -> None:
    try:
        from .codegen.emit import write
    except ImportError as exc:
        raise ImportError("generating code for a new robot needs sympy: "
                          "pip install 'irb140-fast[codegen]'") from exc
    tmp = Path(tempfile.mkdtemp(prefix=f".{entry.name}.", dir=entry.parent))
    try:
        write(chain, tmp / "gen", prefix)
        module = f"_irbf_{entry.name}"
        so = make_builder(module, tmp / "gen").compile(tmpdir=str(tmp / "build"))
        so_name = Path(so).name
        shutil.copy2(so, tmp / so_name)
        shutil.rmtree(tmp / "build", ignore_errors=True)
        digest = hashlib.sha256((tmp / so_name).read_bytes()).hexdigest()
        (tmp / "entry.json").write_text(json.dumps({"so": so_name, "sha256": digest,
                                                    "robot": chain.name}))
        if entry.exists():
            shutil.rmtree(entry, ignore_errors=True)  # corrupt entry: replace it
        os.replace(tmp, entry)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _load(entry: Path, module: str) -> ModuleType:
    info = json.loads((entry / "entry.json").read_text())
    loader = importlib.machinery.ExtensionFileLoader(module, str(entry / info["so"]))
    spec = importlib.util.spec_from_file_location(module, entry / info["so"], loader=loader)
    assert spec is not None  # a file location with a loader always gives a spec
    mod = importlib.util.module_from_spec(spec)
    loader.exec_module(mod)
    return mod
