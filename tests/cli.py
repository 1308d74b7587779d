"""Running the installed command as a user would: ``python -m mpcc`` in a subprocess."""

from __future__ import annotations

import os
import subprocess
import sys


def run_mpcc(*args: str, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    """``python -m mpcc ARGS`` with its output captured, ``MPCC_DEBUG`` unset (so errors are
    the one-line form) and a wide terminal for the tables."""
    env = {k: v for k, v in os.environ.items() if k != "MPCC_DEBUG"}
    env["COLUMNS"] = "200"
    return subprocess.run(
        [sys.executable, "-m", "mpcc", *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=timeout,
    )
