"""Subcommands of the ``nlhinf`` command, one module each exposing ``add_parser(subparsers)``."""
