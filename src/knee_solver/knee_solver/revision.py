"""The revision of the code a run used, for the provenance of bags, studies and calibrations.

Not part of ``knee_solver.core`` on purpose: the model revision that keys trial
results hashes the core's files, and this helper has no say in the physics.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

_HERE = Path(__file__).resolve().parent


def git_revision() -> str:
    """HEAD of the checkout this code runs from, with ``-dirty`` if tracked files differ from it;
    ``unknown`` outside a git checkout (an installed copy). Take it when a run starts: a commit
    made while the run goes on is not the code it ran."""
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5, cwd=_HERE)
        if head.returncode != 0 or not head.stdout.strip():
            return "unknown"
        status = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True,
                                text=True, timeout=10, cwd=_HERE)
        return head.stdout.strip() + ("-dirty" if status.returncode == 0 and status.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"
