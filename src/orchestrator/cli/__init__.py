"""The ``orchestrate`` command: one module per subcommand, ``main`` the entry point."""

from orchestrator.cli.main import main

__all__ = ["main"]
