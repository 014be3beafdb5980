"""Errors that reach the user as one line and an exit code, never a traceback.

Exit codes of every command: 0 success (a run reached its goal safely); 1 a run that failed, was
unsafe, stopped early (timeout, plant stopped, a value not finite, an OS error such as a full disk,
Ctrl-C or SIGTERM) or a fault outside the run; 2 bad input (a file, key, value or argument; one line
naming it).
"""

import errno

EXIT_OK = 0
EXIT_RUN_FAILED = 1
EXIT_BAD_INPUT = 2

# OS errors that are faults of the machine (a full disk, a quota, a failing device), not of what the user typed
FAULT_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EIO, errno.EFBIG, errno.ENOMEM})


class InputError(Exception):
    """Bad input from a file or the command line.

    The message is one line that names the file, key, line or value and says what was expected.
    The CLI prints it and exits with EXIT_BAD_INPUT.
    """

    def __init__(self, message: str):
        super().__init__(" ".join(str(message).split()))


class InputWarning(UserWarning):
    """Input accepted after a repair or a choice the user should know about (a merged node, a bare word
    that named two things). The CLI prints it as one line `taxitest: warning: ...`."""


def warn_input(message: str) -> None:
    """Issue an InputWarning (one line) from library code; callers may turn it into an error."""
    import warnings

    warnings.warn(" ".join(str(message).split()), InputWarning, stacklevel=2)


class RunFault(Exception):
    """A fault that is not the user's input, outside the loop (e.g. metrics.json cannot be written
    on a full disk). One line naming the file; the CLI exits with EXIT_RUN_FAILED."""

    def __init__(self, message: str):
        super().__init__(" ".join(str(message).split()))


def nearest_choice(word: str, choices) -> str | None:
    """The choice closest to a mistyped word, or None when nothing is close."""
    import difflib

    found = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.6)
    return found[0] if found else None
