"""The ``bottomfollow`` command line (:mod:`.main`); subcommands in :mod:`.sim` and
:mod:`.paper`; safe output folders in :mod:`.output`."""

from .main import EXIT_FAILED, EXIT_OK, EXIT_USAGE, build_parser, main

__all__ = ["EXIT_FAILED", "EXIT_OK", "EXIT_USAGE", "build_parser", "main"]
