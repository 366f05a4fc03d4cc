"""Per-chunk checkpoints under the output directory, so a sweep resumes where it stopped.

    DIR/sweep.json                    the sweep (its token: what the checkpoints belong to)
    DIR/chunks/runs-<first>-<id>.parquet   one file per completed chunk (written by the driver,
                                      atomically: a temporary name, then a rename)
    DIR/traces/run-<index>.npz        kept time series (``keep=``)
    DIR/runs.parquet                  every run, by run index (when the sweep is complete)

A chunk is written once, when its result reaches the driver: a worker killed mid-chunk has
written nothing, and the scheduler runs that chunk again. Resuming reads the run indices
already on disk and runs the others; a run found twice (a crash between two writes of the
same chunk cannot make one, but a copied file could) is kept once.
"""

from __future__ import annotations

import json
import os
import uuid
from pathlib import Path

import numpy as np
import pandas as pd

from .spec import Sweep


class CheckpointError(ValueError):
    """The output directory holds another sweep, or a partial one without --resume."""


class Checkpoint:
    """The checkpoint directory ``out`` of ``sweep``."""

    def __init__(self, out: str | Path, sweep: Sweep, resume: bool = False) -> None:
        self.out = Path(out)
        self.chunks = self.out / "chunks"
        self.traces = self.out / "traces"
        self.sweep = sweep
        meta = self.out / "sweep.json"
        if meta.exists():
            token = json.loads(meta.read_text()).get("token")
            if token != sweep.token:
                raise CheckpointError(f"{self.out}: holds checkpoints of another sweep "
                                      f"(token {token}, this one {sweep.token}); choose "
                                      "another --out")
            if not resume and any(self.chunks.glob("*.parquet")):
                raise CheckpointError(f"{self.out}: holds a partial or finished run of this "
                                      "sweep; pass --resume (resume=True) to run only the "
                                      "missing runs, or choose another --out")
        self.chunks.mkdir(parents=True, exist_ok=True)
        if not meta.exists():
            _atomic_text(meta, json.dumps({"token": sweep.token, "sweep": sweep.describe()},
                                          indent=1, default=str))

    def done(self) -> set[int]:
        """Run indices already checkpointed."""
        out: set[int] = set()
        for path in sorted(self.chunks.glob("*.parquet")):
            out.update(pd.read_parquet(path, columns=["run"])["run"].tolist())
        return out

    def write(self, frame: pd.DataFrame, traces: dict[int, dict]) -> Path:
        """Checkpoint one completed chunk (its traces first: a chunk on disk is whole)."""
        for index, arrays in traces.items():
            self.traces.mkdir(exist_ok=True)
            path = self.traces / f"run-{index:09d}.npz"
            tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:8]}.tmp.npz")
            np.savez(tmp, **arrays)
            os.replace(tmp, path)
        first = int(frame["run"].iloc[0]) if len(frame) else 0
        path = self.chunks / f"runs-{first:09d}-{uuid.uuid4().hex[:8]}.parquet"
        tmp = path.with_name(f".{path.name}.tmp")
        frame.to_parquet(tmp, index=False)
        os.replace(tmp, path)
        return path

    def load(self) -> pd.DataFrame:
        """Every checkpointed run, sorted by run index, each once."""
        parts = [pd.read_parquet(p) for p in sorted(self.chunks.glob("*.parquet"))]
        if not parts:
            return pd.DataFrame()
        table = pd.concat(parts, ignore_index=True)
        table = table.drop_duplicates(subset="run", keep="first")
        return table.sort_values("run", kind="stable").reset_index(drop=True)

    def load_traces(self, runs: list[int]) -> dict[int, dict]:
        out = {}
        for index in runs:
            path = self.traces / f"run-{index:09d}.npz"
            if path.exists():
                with np.load(path) as data:
                    out[index] = {k: data[k] for k in data.files}
        return out


def _atomic_text(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:8]}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)
