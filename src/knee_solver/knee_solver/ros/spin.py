"""The ``main()`` of an action-serving node: init, spin, clean shutdown.

Every long-work node of the lab (trial workers, laxity and calibration nodes,
the study orchestrator) starts the same way: build the node, spin it on a
multi-threaded executor so its action callbacks run while goals execute, turn
a configuration error into a one-line message and exit status 2, and shut
down quietly on Ctrl-C or an external shutdown.
"""

from __future__ import annotations

import sys
from typing import Callable

import rclpy
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node


def spin_node(make_node: Callable[[], Node], prog: str, *, num_threads: int | None = None,
              config_errors: tuple[type[BaseException], ...] = (ValueError,), args=None) -> None:
    """Run ``make_node()`` until shutdown.

    Parameters
    ----------
    make_node : callable
        Builds the node (after ``rclpy.init``); it reads its parameters and may
        raise one of ``config_errors`` naming the bad parameter or file.
    prog : str
        Executable name, the prefix of the error message.
    num_threads : int, optional
        Executor threads (rclpy's default when None).
    config_errors : tuple of exception types
        Errors reported as ``<prog>: <message>`` with exit status 2.
    """
    rclpy.init(args=args)
    node = None
    executor = None
    try:
        node = make_node()
        executor = MultiThreadedExecutor(num_threads=num_threads)
        executor.add_node(node)
        executor.spin()
    except config_errors as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        raise SystemExit(2)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if executor is not None:
            executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
