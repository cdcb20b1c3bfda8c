"""The one error type bad input raises; the CLI turns it into `hybridnest: error: ...`, exit 2."""


class InputError(ValueError):
    """Bad input: the message says what and where (file, item, ring, vertex)."""


class SolutionMismatch(InputError):
    """A well-formed solution that does not fit its instance (unknown item, wrong number of
    copies): `verify` reports it as an invalid solution (exit 1), not as bad input."""
