"""Subcommands of the `vaora` command."""
