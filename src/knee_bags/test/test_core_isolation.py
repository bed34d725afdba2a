"""Every core module imports in a fresh interpreter without pulling in rclpy."""

import pkgutil
import subprocess
import sys
from pathlib import Path

import knee_bags.core


def test_core_modules_do_not_import_rclpy():
    names = sorted(m.name for m in pkgutil.iter_modules(knee_bags.core.__path__))
    assert 'bagio' in names
    code = (
        'import sys\n'
        + ''.join(f'import knee_bags.core.{n}\n' for n in names)
        + "bad = sorted(m for m in sys.modules if m == 'rclpy' or m.startswith('rclpy.')"
        " or m.endswith('_msgs') or m.split('.')[-1] in ('msg', 'srv') and '_msgs' in m)\n"
        "print(','.join(bad))\n")
    root = Path(knee_bags.core.__file__).resolve().parents[2]
    result = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                            cwd=root, timeout=120, check=True)
    assert result.stdout.strip() == ''
