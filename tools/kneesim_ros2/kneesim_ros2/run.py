"""`ros2 run <pkg> <exe>`: resolve the executable through the ament index as ros2run does."""

from __future__ import annotations

import os
import sys
from pathlib import Path


class RunError(RuntimeError):
    pass


def package_prefix(package: str) -> Path:
    """Prefix of ``package`` from the ament resource index (``share/ament_index/resource_index/packages``)."""
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix and (Path(prefix) / "share" / "ament_index" / "resource_index" / "packages" / package).is_file():
            return Path(prefix)
    raise RunError("Package not found")


def package_executables(package: str) -> list[Path]:
    """Executables in ``<prefix>/lib/<package>``, as ros2run's ``get_executable_paths``."""
    base = package_prefix(package) / "lib" / package
    if not base.is_dir():
        return []
    found = []
    for dirpath, dirnames, filenames in os.walk(base):
        dirnames[:] = [d for d in dirnames if not d.startswith(".") and d != "__pycache__"]
        for name in filenames:
            path = Path(dirpath) / name
            if os.access(path, os.X_OK):
                found.append(path)
    return sorted(found)


def resolve_executable(package: str, executable: str) -> Path:
    matches = [p for p in package_executables(package) if p.name == executable]
    if not matches:
        raise RunError("No executable found")
    if len(matches) > 1:
        raise RunError("Multiple executables found:\n" + "\n".join(f"- {m}" for m in matches))
    return matches[0]


def main(argv: list[str]) -> int:
    import argparse

    parser = argparse.ArgumentParser(prog="ros2 run", description="Run a package specific executable")
    parser.add_argument("--prefix", help="Prefix command, which should go before the executable (e.g. 'gdb -ex run --args')")
    parser.add_argument("package_name", help="Name of the ROS package")
    parser.add_argument("executable_name", help="Name of the executable")
    parser.add_argument("argv", nargs="...", help="Pass arbitrary arguments to the executable")
    args = parser.parse_args(argv)
    try:
        path = resolve_executable(args.package_name, args.executable_name)
    except RunError as exc:
        return str(exc)  # type: ignore[return-value]  # printed by sys.exit, exit code 1
    command = [str(path), *args.argv]
    if args.prefix:
        import shlex
        command = shlex.split(args.prefix) + command
    sys.stdout.flush()
    sys.stderr.flush()
    # Replace this process so signals (Ctrl-C, SIGTERM from a test) reach the node directly.
    os.execvp(command[0], command)
    return 0  # not reached
