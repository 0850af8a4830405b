#!/usr/bin/env python3
"""Thin shim: ``python cli.py VERB ...`` runs :func:`synth.cli.main`."""
import sys

from synth.cli import main

if __name__ == "__main__":
    sys.exit(main())
