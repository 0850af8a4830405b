#!/usr/bin/env python3
"""Thin shim: ``python cli.py VERB ...`` runs :func:`synth.cli.run`."""
from synth.cli import run

if __name__ == "__main__":
    run()
