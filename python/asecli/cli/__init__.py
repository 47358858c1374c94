"""The ``asecli`` command line: a thin layer that parses, validates, calls the library
and writes JSON to stdout, messages and progress to stderr."""
from .app import main

__all__ = ["main"]
