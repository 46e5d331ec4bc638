"""User-facing errors: one clear line, no traceback, non-zero exit from the CLI."""


class UserError(Exception):
    """Bad input (files, names, values) the user can fix; the message says what and where."""
