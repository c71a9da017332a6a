"""Twin room: the `twin` command line (`twin.cli.main`), one module per command group."""

from twin.cli.main import build_parser, main

__all__ = ["build_parser", "main"]
