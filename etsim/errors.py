"""Exceptions that name the input at fault, so a user can fix it without reading a traceback."""


class EtsimError(Exception):
    """Base class of every error etsim raises on purpose."""


class ConfigError(EtsimError, ValueError):
    """A YAML file, a spec field or a command-line value is invalid; the message names it."""
