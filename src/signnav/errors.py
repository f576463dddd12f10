"""The error a user's mistake raises: the command line prints its message on one line and exits non-zero."""


class SignnavError(Exception):
    """A problem with the user's input (a file, a flag, a folder), with a message that names it."""
