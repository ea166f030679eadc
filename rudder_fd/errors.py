"""Domain errors of rudder_fd. The CLI prints them as one ``ERROR: ...`` line."""
from __future__ import annotations


class RudderFdError(Exception):
    """Base of every error rudder_fd raises on purpose (bad input, bad file)."""


class ScenarioError(RudderFdError, ValueError):
    """A scenario name, file, field or ``--fault`` spec is invalid; the message names the field."""


class VehicleError(RudderFdError, ValueError):
    """A vehicle file is missing, malformed or out of range; the message names the field.

    ``errors`` holds one line per problem found (``key: why``), for ``rudder-fd vehicle check``.
    """

    def __init__(self, message: str, errors: tuple[str, ...] = ()) -> None:
        super().__init__(message)
        self.errors = tuple(errors) or (message,)

    def __reduce__(self):  # keep ``errors`` across processes (evaluation workers)
        return (type(self), (str(self), self.errors))


class BagError(RudderFdError):
    """A bag cannot be written or read (exists already, wrong layout, missing topic)."""


class ModelError(RudderFdError):
    """A model file is missing, unreadable, or its metadata does not match what is asked of it."""
