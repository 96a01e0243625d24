"""The exception families of vivjax, and what the command line does with each.

- :class:`UserError`: the input is wrong (a config, a table, a record, a command-line
  option, a partial file that cannot be resumed). The message is one or more lines, each
  naming what is wrong, the value and what is allowed. The CLI prints them and exits 2.
- :class:`RunError`: the input is valid but the computation failed (statics that do not
  converge, a time integration that diverges, a fit whose loss is not finite). The message
  says where it failed and the likely causes. The CLI prints it and exits 1.

Every specific error derives from one of them (and from the built-in exception it always
was, ValueError or RuntimeError, so existing ``except`` clauses keep working). Imports
nothing.
"""

from __future__ import annotations


class VivjaxError(Exception):
    """Base of all vivjax errors."""


class UserError(VivjaxError):
    """Bad input: the CLI prints the message and exits with status 2."""


class RunError(VivjaxError):
    """A valid input whose computation failed: the CLI prints the message, exits 1."""
