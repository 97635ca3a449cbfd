"""Errors that commands report as one clear line (exit code 2) instead of a traceback."""


class UserError(Exception):
    """An expected failure: bad input, a missing or corrupt file, an unavailable feature."""
