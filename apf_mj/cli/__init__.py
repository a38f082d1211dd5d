"""The command line: ``apf-mj COMMAND``."""

from apf_mj.cli.main import main

__all__ = ["main"]
