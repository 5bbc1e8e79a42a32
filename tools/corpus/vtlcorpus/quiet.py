"""Silence the VocalTractLab C library, which prints a line on every call.

Only a file-descriptor redirect works (the prints bypass Python's sys.stdout).
"""

from __future__ import annotations

import os
import sys


def silence_c_stdout() -> None:
    """Point fd 1 at /dev/null for the rest of this process (worker processes only)."""
    sys.stdout.flush()
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    os.close(devnull)
