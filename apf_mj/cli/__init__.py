"""The command line: ``apf-mj COMMAND``, one module per command."""

from apf_mj.cli.main import build_parser, main

__all__ = ["build_parser", "main"]
