"""Errors of the bag tools. Every message says what is wrong and what to do about it, on one line.

The nodes print ``str(error)`` as their one error line and exit non-zero, so the text must stand alone.
"""

from __future__ import annotations


class BagError(Exception):
    """Base of every error of :mod:`hadamard_contact_ros.bag`."""


class BagNotFoundError(BagError):
    """The bag path does not exist."""


class NotABagError(BagError):
    """The path exists but is not a rosbag2 bag (no metadata.yaml, or a foreign file)."""


class BagCorruptError(BagError):
    """The bag is truncated or its files are damaged."""


class MessageDecodeError(BagError):
    """One message inside a sound file does not decode as its type (garbage bytes a publisher sent, or a
    type mismatch); the file itself reads, and the messages around it are good."""


class UnknownStorageError(BagError):
    """The bag uses a storage plugin or compression this package cannot read or write."""


class BagExistsError(BagError):
    """A writer was asked to create a bag where something already exists."""


class UnknownTypeError(BagError):
    """A message type is not in the Jazzy typestore and no definition was given."""


class BagWriteError(BagError):
    """Writing failed: bad arguments (unknown connection, closed writer) or an I/O error."""
