"""What the data scripts (``collect_demos.py``, ``train_bc.py``, ``dagger.py``, ``train_offline.py``) share: a bad
file or argument ends them with one line on stderr and exit status 2, as argparse ends a bad argument."""

from __future__ import annotations

import argparse
import sys
import zipfile
from typing import NoReturn

from fpgym.policies.bc_policy import one_line

FILE_ERRORS: tuple[type[BaseException], ...] = (ValueError, TypeError, KeyError, IndexError, OSError, EOFError,
                                                zipfile.BadZipFile, AssertionError, NotImplementedError)
"""What a bad file or argument raises, through fpgym, Minari, NumPy, zipfile or json (json's errors are
ValueErrors): each ends a script with exit status 2 and one line on stderr."""


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (``--help`` gives the usage)."""

    def error(self, message: str) -> NoReturn:
        """Prints ``PROG: error: <message>`` on one line and exits 2."""
        print(f"{self.prog}: error: {one_line(message)}", file=sys.stderr)
        sys.exit(2)


def refuse(prog: str, exc: BaseException | str) -> int:
    """Prints ``PROG: error: <exc>`` on one line of stderr and returns the exit status 2."""
    print(f"{prog}: error: {one_line(exc)}", file=sys.stderr)
    return 2


__all__ = ["FILE_ERRORS", "OneLineParser", "refuse"]
