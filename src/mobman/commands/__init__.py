"""Subcommands of the mobman CLI: each module has ``register(subparsers)`` (see ``mobman.cli``)."""
