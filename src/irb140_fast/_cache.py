"""Generate and compile user robots on first use, into a per-user cache.

The key is the chain's content hash plus every version that changes the bytes or the
binary (generator, sympy, cffi, Python ABI, the C compiler and its flags). Computing it
must stay cheap, since every load of a cached robot does it: sympy's version is read from
its installed metadata (importing sympy costs ~0.2 s), and the compiler's ``--version``
line is remembered in the cache directory per compiler binary (path, size, mtime), so it
is run once per compiler install rather than once per process. An entry is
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
import sys
import sysconfig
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
    from .codegen import GENERATOR_VERSION

    parts = [chain.content_hash(), GENERATOR_VERSION, distribution_version("sympy"),
             cffi.__version__,
             sys.implementation.cache_tag, sysconfig.get_config_var("EXT_SUFFIX") or "",
             " ".join(CFLAGS), _compiler_version(), _csrc_digest()]
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:24]


def distribution_version(name: str) -> str:
    """Installed version of distribution ``name`` ("none" if absent), without importing it.

    Reads the ``NAME-VERSION.dist-info`` directory name on ``sys.path`` in path order (what
    ``importlib.metadata`` finds first); ``importlib.metadata`` itself costs ~30 ms to
    import, so it is only the fallback for other layouts (eggs, editable installs).
    """
    prefix = f"{name.lower()}-"
    for entry in sys.path:
        try:
            with os.scandir(entry or ".") as it:
                for item in it:
                    low = item.name.lower()
                    if low.startswith(prefix) and low.endswith(".dist-info"):
                        return item.name[len(prefix):-len(".dist-info")]
        except OSError:  # not a directory (a zip file, a missing entry)
            continue
    import importlib.metadata  # heavy; only reached for unusual installs

    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return "none"


@functools.lru_cache(maxsize=1)
def _compiler_version() -> str:
    """The C compiler setuptools will run ($CC, else Python's) and its ``--version`` line.

    The line is kept in ``compilers.json`` in the cache root, keyed by the compiler binary's
    resolved path, size and mtime: a reinstalled or switched compiler is asked again.
    """
    cc = os.environ.get("CC") or sysconfig.get_config_var("CC") or "cc"
    try:
        argv = shlex.split(cc)
        exe = _which(argv[0]) if argv else None
        if exe is None:
            return f"{cc} (version unknown)"
        real = os.path.realpath(exe)
        st = os.stat(real)
    except (OSError, ValueError):
        return f"{cc} (version unknown)"
    stamp = f"{cc}\0{real}\0{st.st_size}\0{st.st_mtime_ns}"
    notes = _read_notes()
    if stamp in notes:
        return notes[stamp]
    # Imported here, not at the top: subprocess costs ~20 ms, and loading a cached robot
    # (which reaches this line only once per compiler install) must stay within a few ms.
    import subprocess

    try:
        done = subprocess.run([*argv, "--version"], capture_output=True, text=True, timeout=30)
    except (OSError, ValueError, subprocess.SubprocessError):
        return f"{cc} (version unknown)"
    version = f"{cc} {(done.stdout.splitlines() or [''])[0]}"
    if done.returncode == 0:
        _write_notes({**notes, stamp: version})
    return version


def _which(name: str) -> str | None:
    """``shutil.which`` without importing shutil (~10 ms, with bz2 and lzma)."""
    if os.sep in name:
        return name if os.access(name, os.X_OK) else None
    for d in os.environ.get("PATH", os.defpath).split(os.pathsep):
        candidate = os.path.join(d or ".", name)
        if os.path.isfile(candidate) and os.access(candidate, os.X_OK):
            return candidate
    return None


def _read_notes(name: str = "compilers.json") -> dict:
    """A memo file in the cache root ({} if missing or unreadable)."""
    try:
        notes = json.loads((cache_root() / name).read_text())
    except (OSError, ValueError):
        return {}
    return notes if isinstance(notes, dict) else {}


def _write_notes(notes: dict, name: str = "compilers.json") -> None:
    """Atomic replace, so a concurrent reader sees the old or the new file, never half."""
    root = cache_root()
    tmp = root / f".{name}.{os.getpid()}"
    try:
        root.mkdir(parents=True, exist_ok=True)
        tmp.write_text(json.dumps(notes))
        os.replace(tmp, root / name)
    except OSError:  # an unwritable cache only costs the recomputation next time
        tmp.unlink(missing_ok=True)


@functools.lru_cache(maxsize=1)
def _csrc_digest() -> str:
    """Digest of the shared C and of the compiler's own source (so an edited generator
    never reuses an entry built by the old one, whatever its version string says).

    Remembered in ``sources.json`` keyed by every file's path, size and mtime, so a load
    stats the files instead of reading them; any edit changes the stamp.
    """
    from ._cffi_build import CSRC

    here = Path(__file__).resolve().parent
    codegen = here / "codegen"
    # regroup.py and parameters.py decide theta's derived block, which the C reads
    files = sorted(CSRC.glob("*.[ch]")) + sorted(codegen.rglob("*.py")) \
        + sorted(codegen.rglob("*.in")) + [here / "regroup.py", here / "parameters.py"]
    stats = [(p, p.stat()) for p in files]
    stamp = hashlib.sha256("\n".join(f"{p}\0{st.st_size}\0{st.st_mtime_ns}"
                                      for p, st in stats).encode()).hexdigest()
    notes = _read_notes("sources.json")
    if stamp in notes:
        return notes[stamp]
    h = hashlib.sha256()
    for p in files:
        h.update(p.name.encode() + p.read_bytes())
    _write_notes({stamp: h.hexdigest()}, "sources.json")  # only today's sources matter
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
    # Build-only modules are imported here: a cached robot's load never needs them.
    import shutil
    import tempfile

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
