"""The brain's errors. Every error the project raises on purpose derives from
:class:`MhmapError`, so a command catches that one class (``mhmap/cli.py``) and reports it as one
clear line with exit code 2 instead of a traceback. Errors that are also a bad value keep
``ValueError`` as a second base, so callers that catch ``ValueError`` still do."""


class MhmapError(Exception):
    """Base of every expected mhmap failure (bad input, a corrupt file, a refused fit...)."""


class UserError(MhmapError):
    """An expected failure of a command: bad input, a missing or corrupt file, an unavailable feature."""
