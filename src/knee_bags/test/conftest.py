"""Shared fixtures: the package importable from the source tree, message sources."""

import sys
from pathlib import Path

import pytest

PACKAGE_ROOT = Path(__file__).resolve().parents[1]
SRC_DIR = PACKAGE_ROOT.parent
if str(PACKAGE_ROOT) not in sys.path:
    sys.path.insert(0, str(PACKAGE_ROOT))


@pytest.fixture(scope='session')
def src_dir() -> Path:
    """The workspace ``src`` directory (holds the unbuilt knee_msgs definitions)."""
    return SRC_DIR


@pytest.fixture()
def definitions():
    """Installed definitions plus the workspace's unbuilt interface packages."""
    from knee_bags.core.msgdefs import MessageDefinitions

    return MessageDefinitions(source_dirs=[SRC_DIR])
