"""Errors of the F-curve I/O layer. Their messages are written for the user who will read them."""


class AnimIOError(Exception):
    """Reading or writing animation failed; the message says why in a user's words."""


class NotEditableError(AnimIOError):
    """The action (or object) is linked or otherwise not editable, so nothing was written."""


class InvalidKeysError(AnimIOError, ValueError):
    """Keys handed to a write function are malformed (shape, NaN, frames not increasing...)."""
