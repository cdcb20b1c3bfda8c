"""The one error type bad input raises; the CLI turns it into `hybridnest: error: ...`, exit 2."""


class InputError(ValueError):
    """Bad input: the message says what and where (file, item, ring, vertex)."""
