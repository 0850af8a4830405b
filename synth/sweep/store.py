"""Crash-safe storage of sweep rows: Parquet part files, compacted atomically.

Every batch of finished points becomes its own part file ``DIR/<name>.parts/part-<run>-<seq>.parquet``,
written to a temporary name and moved into place with :func:`os.replace` (a reader never sees a
half-written file).  :meth:`Store.compact` merges the compacted ``DIR/<name>.parquet`` and the
parts into a new ``DIR/<name>.parquet`` (tmp + rename again) and only then deletes the parts, so
a kill at any moment loses no finished point; rows are keyed by ``(point_key, joint)`` and every
reader drops duplicates, so no moment duplicates one either.  The sweep's fingerprint (base
problem digest, method, simulate, fixed overrides) rides along in the Parquet schema metadata
and in ``parts/manifest.json`` so ``--resume`` can refuse results made by a different sweep.
A damaged file (truncated by a full disk, a copy cut short) is named in one line on stderr, moved
aside to ``<file>.corrupt`` and skipped, so ``--resume`` recomputes its points.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from synth.errors import InputError
from synth.files import atomic_target, write_bytes_atomic
from synth.spec.problem import GAIN_NAMES
from synth.spec.sweep import Sweep

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["META_KEY", "Store"]

META_KEY = b"synth.sweep"


class Store:
    """Part files in ``DIR/<name>.parts/`` and the compacted ``DIR/<name>.parquet``."""

    def __init__(self, out_dir: Path, name: str, run_id: str) -> None:
        self.out_dir, self.name, self.run_id = Path(out_dir), name, run_id
        self.parquet = self.out_dir / f"{name}.parquet"
        self.parts = self.out_dir / f"{name}.parts"
        self.manifest = self.parts / "manifest.json"
        self._seq = 0
        self._written: dict[str, Any] = {}   # part file name -> the table this store wrote there

    # -- state on disk
    def reset(self) -> None:
        """Forget earlier results (a run without ``--resume``)."""
        if self.parts.exists():
            shutil.rmtree(self.parts)
        self.parquet.unlink(missing_ok=True)

    def saved_fingerprint(self) -> dict[str, Any] | None:
        """The fingerprint of the saved results (table metadata, else the manifest), or None."""
        if self.parquet.exists():
            import pyarrow.parquet as pq

            try:
                meta = pq.read_schema(self.parquet).metadata or {}
            except (OSError, ValueError) as exc:  # pyarrow.ArrowInvalid is a ValueError
                self._set_aside(self.parquet, exc)
                meta = {}
            if META_KEY in meta:
                return json.loads(meta[META_KEY])["fingerprint"]
        if self.manifest.exists():
            try:
                return json.loads(self.manifest.read_text(encoding="utf-8"))["fingerprint"]
            except (OSError, ValueError, KeyError, TypeError) as exc:
                self._set_aside(self.manifest, exc)
        return None

    def _read(self, path: Path) -> "pd.DataFrame | None":
        """One saved file, or None (named on stderr and moved aside) when it cannot be read."""
        import pandas as pd

        try:
            return pd.read_parquet(path)
        except (OSError, ValueError) as exc:  # ArrowInvalid (truncated, not Parquet) is a ValueError
            self._set_aside(path, exc)
            return None

    @staticmethod
    def _set_aside(path: Path, exc: BaseException) -> None:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        sys.stderr.write(f"sweep: {path} is damaged ({first}); skipped, its points are recomputed\n")
        try:
            os.replace(path, path.with_name(path.name + ".corrupt"))
        except OSError:
            pass

    def lock(self) -> None:
        """Hold ``DIR/.<name>.lock`` for the life of this process (the kernel drops it on any exit).

        Raises
        ------
        InputError
            When another sweep is writing the same results.
        """
        import fcntl

        self.out_dir.mkdir(parents=True, exist_ok=True)
        path = self.out_dir / f".{self.name}.lock"
        self._lock = open(path, "a+b")  # noqa: SIM115 - held open on purpose
        try:
            fcntl.flock(self._lock.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self._lock.close()
            raise InputError(f"--out: another sweep is writing {self.name} in {self.out_dir}; wait for it to "
                             "finish or choose another --out") from None

    def unlock(self) -> None:
        """Release the lock taken by :meth:`lock`."""
        lock = getattr(self, "_lock", None)
        if lock is not None:
            lock.close()
            self._lock = None

    def begin(self, meta: dict[str, Any]) -> None:
        """Start writing: the parts folder and its manifest.

        Parameters
        ----------
        meta : dict
            The sweep's fingerprint and description, stored in the manifest and the table.
        """
        self.meta = meta
        self.parts.mkdir(parents=True, exist_ok=True)
        write_bytes_atomic(self.manifest, json.dumps(meta, indent=2).encode())

    def part_files(self) -> list[Path]:
        """The part files on disk, in write order (damaged ones moved aside are not listed)."""
        if not self.parts.exists():
            return []
        return sorted(p for p in self.parts.glob("*.parquet") if not p.name.startswith("."))

    def load(self) -> "pd.DataFrame":
        """Every saved row, compacted file first then parts in write order, duplicates dropped."""
        import pandas as pd

        frames = [self._read(self.parquet)] if self.parquet.exists() else []
        # a part this store wrote is taken from memory (the same rows: it was written from that table)
        frames += [self._written[p.name].to_pandas() if p.name in self._written else self._read(p)
                   for p in self.part_files()]
        frames = [f for f in frames if f is not None and len(f)]
        if not frames:
            return pd.DataFrame(columns=["point", "point_key", "joint", "status"])
        df = pd.concat(frames, ignore_index=True)
        done = df["status"] != "lost"
        solved_keys = set(zip(df.loc[done, "point_key"], df.loc[done, "joint"]))
        stale = (~done) & pd.Series([k in solved_keys for k in zip(df["point_key"], df["joint"])], index=df.index)
        return df[~stale].drop_duplicates(subset=["point_key", "joint"], keep="first").reset_index(drop=True)

    # -- writing
    @staticmethod
    def warm_up() -> None:
        """Import the Parquet and table libraries now (while local workers start), not at the first write."""
        import pandas  # noqa: F401
        import pyarrow.parquet  # noqa: F401

    def append(self, rows: list[dict[str, Any]]) -> None:
        """One part file holding ``rows`` (all joints of each point together), atomically.

        Parameters
        ----------
        rows : list of dict
            Result rows, one per point and joint.
        """
        import pyarrow as pa
        import pyarrow.parquet as pq

        if not rows:
            return
        self._seq += 1
        self.parts.mkdir(parents=True, exist_ok=True)
        path = self.parts / f"part-{self.run_id[:12]}-{self._seq:07d}.parquet"
        table = pa.Table.from_pylist(rows)
        with atomic_target(path) as tmp:
            pq.write_table(table, tmp)
        self._written[path.name] = table

    def compact(self, sweep: Sweep) -> "pd.DataFrame":
        """Merge everything saved into ``DIR/<name>.parquet`` (points of ``sweep`` only), then drop the parts.

        Parameters
        ----------
        sweep : Sweep
            The sweep whose points are kept, in its order.

        Returns
        -------
        pandas.DataFrame
            The compacted table.
        """
        import pyarrow as pa
        import pyarrow.parquet as pq

        parts = self.part_files()
        df = self.load()
        order = {p.key: p.index for p in sweep.points}
        joint_order = {j: i for i, j in enumerate(sweep.joints)}
        df = df[df["point_key"].isin(order.keys())].copy()
        df["point"] = df["point_key"].map(order).astype("int64")
        df["_j"] = df["joint"].map(joint_order).fillna(len(joint_order))
        df = _normalise(df.sort_values(["point", "_j"]).drop(columns="_j").reset_index(drop=True), sweep)
        table = pa.Table.from_pandas(df, preserve_index=False)
        meta = dict(table.schema.metadata or {})
        meta[META_KEY] = json.dumps(self.meta).encode()
        table = table.replace_schema_metadata(meta)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        with atomic_target(self.parquet) as tmp:
            pq.write_table(table, tmp)
        for p in parts:  # safe: their rows are in the compacted file now
            p.unlink(missing_ok=True)
            self._written.pop(p.name, None)
        if set(df["point_key"]) >= order.keys():  # complete: the parquet file is the whole state
            shutil.rmtree(self.parts, ignore_errors=True)
        return df


def _normalise(df: "pd.DataFrame", sweep: Sweep) -> "pd.DataFrame":
    """Fixed column order and dtypes (parts written by different runs may infer differently)."""
    import pandas as pd

    for c in (*GAIN_NAMES, "objective", "inertia_cancellation", "min_eta", "worst_frequency_rad_s",
              "t_point_s", "t_solve_s", "t_certify_s", "t_cpu_s", "time_s"):
        if c in df:
            df[c] = pd.to_numeric(df[c], errors="coerce").astype("float64")
    if "absolutely_stable" in df:
        df["absolutely_stable"] = df["absolutely_stable"].astype("boolean")
    if "warm_start" in df:  # rows saved before the column existed were cold solves
        df["warm_start"] = df["warm_start"].astype("boolean").fillna(False).astype(bool)
    for c in ("point_key", "joint", "certificate", "status", "error", "worker", "run_id"):
        if c in df:
            df[c] = df[c].astype("string")
    first = ["point", "point_key", "joint", *sweep.input_columns]
    rest = [c for c in df.columns if c not in first]
    return df[[c for c in first if c in df] + rest]
