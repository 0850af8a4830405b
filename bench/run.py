"""Run every ``bench/bench_*.py`` in turn (``make bench``); each prints its figures, also saved to ``bench/out/``.

Benchmarks compare against a baseline run in the same process (brute-force search, a dense
grid, scipy's solve_ivp) and print ratios; they are not tests and assert nothing.  They import
the installed ``synth`` (``make bench`` installs it editable into ``.venv/``) and use its public
names only.  ``bench/out/`` is not tracked: the README quotes the figures of a run.

``bench_end_to_end.py`` times ``cli.py solve`` as subprocesses (start-up and imports included)
against ``python -c "import numpy"`` run alongside.

Usage: ``python bench/run.py [NAME ...]`` with names such as ``certify``, ``end_to_end`` or ``bench_solve``.
"""

from __future__ import annotations

import contextlib
import importlib.util
import io
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main(argv: list[str]) -> int:
    """Run the benchmarks named in ``argv`` (all if empty); returns the exit code.

    Parameters
    ----------
    argv : list of str
        Benchmark names, with or without the ``bench_`` prefix.
    """
    try:
        import synth
    except ImportError:
        print("synth is not installed: run `make bench`, or `pip install -e .` in your environment",
              file=sys.stderr)
        return 2
    print(f"synth {synth.__version__} from {Path(synth.__file__).parent}", flush=True)
    out_dir = HERE / "out"
    out_dir.mkdir(exist_ok=True)
    only = set(argv)
    for path in sorted(HERE.glob("bench_*.py")):
        if only and path.stem not in only and path.stem.removeprefix("bench_") not in only:
            continue
        spec = importlib.util.spec_from_file_location(path.stem, path)
        assert spec and spec.loader
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        buf = io.StringIO()

        class Tee(io.TextIOBase):
            def write(self, s: str) -> int:
                sys.__stdout__.write(s)
                sys.__stdout__.flush()
                return buf.write(s)

        print(f"== {path.stem} ==", flush=True)
        with contextlib.redirect_stdout(Tee()):
            mod.main()
        (out_dir / f"{path.stem}.txt").write_text(buf.getvalue(), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
