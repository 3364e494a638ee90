"""Errors the command line reports as one line (``movrec: error: ...``), shared by commands and their modules."""


class CommandError(Exception):
    """An expected failure with a message for the user."""
