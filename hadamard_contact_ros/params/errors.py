"""Errors of parameter handling."""


class ParameterError(ValueError):
    """A parameter value is out of its declared range, of the wrong type, or unknown.

    The message names the parameter, the value and what would be accepted, on one line.
    """
