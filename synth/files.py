"""Every file operation of synth, in one place: reading text and YAML, writing atomically,
hashing, recording versions and making values JSON-safe.

* Reading: :func:`read_bytes_file` and :func:`read_text_file` (bounded, one :class:`~synth.errors.InputError` sentence for
  every way a file can be wrong), :func:`load_yaml` (a ``yaml.SafeLoader`` that also reads
  ``1e3`` as a number) and :func:`read_yaml` (both together); :func:`yaml_text` writes a value
  as YAML text that :func:`load_yaml` reads back exactly.
* Writing: :func:`write_bytes_atomic`, :func:`write_json_atomic` and :func:`atomic_target`
  (a temporary file in the same folder, then :func:`os.replace`: a reader never sees a
  half-written file).
* Reproducibility: :func:`sha256` of a file and :func:`versions` of the packages used.
* JSON: :func:`jsonable` (numpy scalars and arrays to Python, non-finite floats to ``None``).

This module imports neither numpy nor pandas: ``python cli.py --help`` stays light.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import platform
import re
import signal
import stat
import sys
import tempfile
import threading
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import yaml

from synth.errors import InputError

__all__ = ["MAX_INPUT_BYTES", "SOLVE_PACKAGES", "atomic_target", "jsonable", "load_yaml", "read_bytes_file", "read_text_file", "read_yaml", "sha256",
           "signals_held", "versions", "write_bytes_atomic", "write_json_atomic", "yaml_text"]

SOLVE_PACKAGES: tuple[str, ...] = ("synth", "numpy", "scipy", "casadi", "cvxpy", "clarabel", "pydantic")
"""The packages whose versions ``result.json`` records."""

MAX_INPUT_BYTES = 1 << 20
"""Largest input file synth reads (1 MiB: problem, sweep, result.json, recorded trajectory), checked before parsing."""


# --------------------------------------------------------------------------------------------
# reading


class _SafeLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that also reads ``1e3`` as a number (YAML 1.2; PyYAML's 1.1 rules
    need ``1.0e+3`` and would turn ``k: 1e3`` into the string ``'1e3'``), and refuses aliases
    (``*name``): an alias bomb of a few hundred bytes expands to billions of nodes."""

    def compose_node(self, parent: Any, index: Any) -> Any:  # noqa: D102 - PyYAML hook
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise yaml.composer.ComposerError(
                None, None, f"aliases (*{str(event.anchor)[:40]}) are not accepted; write the value out",
                event.start_mark)
        return super().compose_node(parent, index)


_SafeLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float", re.compile(r"^[-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"), list("-+0123456789"))


def load_yaml(text: str) -> Any:
    """Parse YAML ``text`` safely (no Python tags), reading ``1e3`` as the number 1000.0.

    Parameters
    ----------
    text : str
        The YAML document.

    Returns
    -------
    Any
        The parsed value (``None`` for an empty document).

    Raises
    ------
    yaml.YAMLError
        On invalid syntax, an unsafe tag or an alias (``*name``).
    """
    return yaml.load(text, Loader=_SafeLoader)  # noqa: S506 - a SafeLoader subclass


def read_bytes_file(path: Path, expected: str, missing: str = "no such file") -> bytes:
    """The bytes of ``path`` (at most :data:`MAX_INPUT_BYTES`), or an :class:`InputError` sentence.

    Every input file synth reads goes through here (problems, sweeps, result.json, recorded
    trajectories): the size is checked before reading and the read itself is bounded.

    Parameters
    ----------
    path : Path
        The file to read.
    expected : str
        What the file should be, for the sentence (``"a trajectory file"``).
    missing : str
        The sentence's end when the path does not exist.

    Returns
    -------
    bytes
        The whole content.

    Raises
    ------
    InputError
        Missing, a directory, not a regular file (a device such as ``/dev/zero``, a FIFO, a
        socket: refused before reading), larger than :data:`MAX_INPUT_BYTES` or unreadable;
        the sentence starts with the path.
    """
    path = Path(path)
    try:
        info = path.stat()
    except FileNotFoundError:
        raise InputError(f"{path}: {missing}") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot be read ({exc.strerror})") from None
    if stat.S_ISDIR(info.st_mode):
        raise InputError(f"{path}: is a directory, expected {expected}")
    if not stat.S_ISREG(info.st_mode):
        raise InputError(f"{path}: is not a regular file (a device, FIFO or socket), expected {expected}")
    limit = f"more than the {MAX_INPUT_BYTES // (1 << 20)} MiB ({MAX_INPUT_BYTES} bytes) an input file may hold"
    if info.st_size > MAX_INPUT_BYTES:
        raise InputError(f"{path}: is {info.st_size} bytes, {limit}")
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_INPUT_BYTES + 1)
    except OSError as exc:
        raise InputError(f"{path}: cannot be read ({exc.strerror})") from None
    if len(data) > MAX_INPUT_BYTES:  # grew after stat
        raise InputError(f"{path}: is over {MAX_INPUT_BYTES} bytes, {limit}")
    return data


def read_text_file(path: Path, expected: str, missing: str = "no such file") -> str:
    """The UTF-8 text of ``path``, or an :class:`InputError` sentence saying what is wrong.

    Parameters
    ----------
    path : Path
        The file to read.
    expected : str
        What the file should be, for the sentence (``"a problem YAML file"``).
    missing : str
        The sentence's end when the path does not exist.

    Returns
    -------
    str
        The whole text.

    Raises
    ------
    InputError
        Missing, a directory, not a regular file (a device such as ``/dev/zero``, a FIFO, a
        socket: refused before reading), larger than :data:`MAX_INPUT_BYTES`, unreadable, not
        UTF-8 or holding NUL bytes (:func:`read_bytes_file`, then the decoding).
    """
    path = Path(path)
    data = read_bytes_file(path, expected, missing)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a text file (expected {expected} in UTF-8)") from None
    if "\x00" in text:
        raise InputError(f"{path}: not a text file (expected {expected} in UTF-8)")
    return text


def read_yaml(path: Path, expected: str, missing: str = "no such file") -> Any:
    """Read and parse a YAML file with :func:`read_text_file` and :func:`load_yaml`.

    Parameters
    ----------
    path : Path
        The file to read.
    expected : str
        What the file should be, for error sentences (``"a sweep YAML file"``).
    missing : str
        The sentence's end when the path does not exist.

    Returns
    -------
    Any
        The parsed document (``None`` when empty); the caller checks its shape.

    Raises
    ------
    InputError
        As :func:`read_text_file`, or ``"<path>: not valid YAML at line N (reason)"``.
    """
    path = Path(path)
    text = read_text_file(path, expected, missing)
    try:
        return load_yaml(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        problem = str(getattr(exc, "problem", None) or "invalid syntax")[:160]
        raise InputError(f"{path}: not valid YAML{where} ({problem})") from None


def yaml_text(value: Any) -> str:
    """``value`` as one line of YAML text that :func:`load_yaml` reads back exactly.

    Parameters
    ----------
    value : Any
        A number, string, bool, list or mapping.

    Returns
    -------
    str
        One line of flow-style YAML, e.g. ``[0.5, 1.0]`` or ``1.0e-05`` (a string holding a
        line break as a double-quoted ``"a\\nb"``).
    """
    lines = yaml.safe_dump(value, default_flow_style=True, width=float("inf")).strip().splitlines()
    if len(lines) > 1 and lines[-1] == "...":  # the document-end marker of a bare scalar
        lines = lines[:-1]
    if len(lines) > 1:  # a string holding a line break, which YAML spreads over lines: use JSON
        return json.dumps(value)  # (a JSON double-quoted string is YAML with the same escapes)
    return lines[0]


# --------------------------------------------------------------------------------------------
# writing


@contextlib.contextmanager
def atomic_target(path: Path, mode: int = 0o644) -> Iterator[Path]:
    """A temporary path beside ``path``; on a clean exit it replaces ``path`` in one rename.

    Parameters
    ----------
    path : Path
        The final file; its folder is created.
    mode : int
        Permission bits of the final file (``mkstemp`` creates 0600; results are shared).

    Yields
    ------
    Path
        Where to write (e.g. ``pq.write_table(table, tmp)``); removed if the block raises.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp: Path | None = None
    try:
        # an interrupt while the temporary file is created but not yet named would leave it
        # behind: SIGINT/SIGTERM wait until its name is known (then the clean-up removes it)
        with signals_held():
            fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
            os.close(fd)
            tmp = Path(name)
        yield tmp
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        if tmp is not None:
            tmp.unlink(missing_ok=True)
        raise


@contextlib.contextmanager
def signals_held() -> Iterator[None]:
    """SIGINT and SIGTERM held for the block: a sequence of renames that must land together, or
    a file created and named, is not cut short; a signal that came meanwhile is raised again on
    leaving it, to the handler that was in place.

    The Python-level handlers are swapped for one that records the signal (masking the signal
    in this thread would not do: the C-level handler runs in whichever thread the kernel picks,
    and BLAS or numba threads do not mask it).  Outside the main thread, where handlers cannot
    be set, or with a handler installed outside Python (it could not be put back), the block
    runs as it is.

    Yields
    ------
    None
    """
    held = (signal.SIGINT, signal.SIGTERM)
    if threading.current_thread() is not threading.main_thread() or any(signal.getsignal(s) is None for s in held):
        yield          # no handlers to swap here (or one set outside Python, that could not be put back)
        return
    pending: list[int] = []
    old = {s: signal.signal(s, lambda signum, frame: pending.append(signum)) for s in held}
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
        for s in dict.fromkeys(pending):
            signal.raise_signal(s)


def write_bytes_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and a rename (never half-written).

    Parameters
    ----------
    path : Path
        The file to write; its folder is created.
    data : bytes
        The whole content.
    """
    with atomic_target(path) as tmp:
        tmp.write_bytes(data)


def write_json_atomic(path: Path, data: Any) -> None:
    """Write ``data`` as indented JSON (and a final newline) to ``path``, atomically.

    Parameters
    ----------
    path : Path
        The file to write; its folder is created.
    data : Any
        JSON-ready data (see :func:`jsonable`); NaN or infinity is an error, not invalid JSON.

    Raises
    ------
    ValueError
        When ``data`` holds a non-finite float (nothing is written).
    """
    text = json.dumps(data, indent=2, allow_nan=False) + "\n"
    write_bytes_atomic(path, text.encode("utf-8"))


# --------------------------------------------------------------------------------------------
# reproducibility


def sha256(path: Path) -> str:
    """SHA-256 of a file's bytes, 64 hex digits.

    Parameters
    ----------
    path : Path
        The file to hash.

    Returns
    -------
    str
        The hex digest.
    """
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def versions(packages: Sequence[str] = SOLVE_PACKAGES) -> dict[str, str]:
    """Versions of Python, the platform and ``packages`` (``"not installed"`` when missing).

    Parameters
    ----------
    packages : sequence of str
        Distribution names; default :data:`SOLVE_PACKAGES`.

    Returns
    -------
    dict
        ``{"python": ..., "platform": ..., <package>: <version>, ...}``.
    """
    from importlib import metadata

    out = {"python": platform.python_version(), "platform": sys.platform}
    for pkg in packages:
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "not installed"
    return out


# --------------------------------------------------------------------------------------------
# JSON


def jsonable(obj: Any) -> Any:
    """``obj`` made JSON-safe, recursively.

    Mappings get string keys, tuples and arrays become lists, numpy scalars become Python
    scalars, NaN and ±inf (and pandas ``NA``/``NaT``) become ``None``, objects with
    ``to_json()`` (records) or ``as_dict()`` (gains) are converted through it, paths become
    strings; anything else becomes its ``str``.

    Parameters
    ----------
    obj : Any
        A value, e.g. a metrics dict holding numpy floats.

    Returns
    -------
    Any
        Built of dict, list, str, int, float (finite), bool and None only.
    """
    if obj is None or isinstance(obj, (str, bool)):
        return obj
    if isinstance(obj, int):
        return int(obj)
    if isinstance(obj, float):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    np = sys.modules.get("numpy")  # no numpy object can exist unless numpy was imported
    if np is not None:
        if isinstance(obj, np.bool_):
            return bool(obj)
        if isinstance(obj, np.integer):
            return int(obj)
        if isinstance(obj, np.floating):
            return float(obj) if math.isfinite(obj) else None
        if isinstance(obj, np.ndarray):
            return jsonable(obj.tolist())
    pd = sys.modules.get("pandas")
    if pd is not None and (obj is pd.NA or obj is pd.NaT):
        return None
    if hasattr(obj, "to_json") and callable(obj.to_json):
        return jsonable(obj.to_json())
    if hasattr(obj, "as_dict") and callable(obj.as_dict):
        return jsonable(obj.as_dict())
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    return str(obj)
