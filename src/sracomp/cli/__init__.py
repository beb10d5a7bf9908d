"""The ``sracomp`` command-line interface (an adapter over the core)."""

from sracomp.cli.main import main

__all__ = ["main"]
