"""The ``main()`` of a node: init, spin, clean shutdown.

Every long-work node of the lab (trial workers, laxity and calibration nodes,
the study orchestrator) starts the same way: build the node, spin it on a
multi-threaded executor so its action callbacks run while goals execute, turn
a configuration error into a one-line message and exit status 2, and shut
down quietly on Ctrl-C or an external shutdown (:func:`spin_node`).

The nodes that take a message every control tick (solver, controllers,
camera, live view, the experiment node's monitor) do no long work in a
callback; they spin on the C++ events executor instead
(:func:`spin_lockstep_nodes`, :func:`lockstep_executor`).
"""

from __future__ import annotations

import os
import sys
from typing import Callable

import rclpy
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor, SingleThreadedExecutor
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
    _run_nodes(lambda: [make_node()], prog, lambda: MultiThreadedExecutor(num_threads=num_threads),
               lambda executor: executor.spin(), config_errors, args)


def _run_nodes(make_nodes, prog, make_executor, spin, config_errors, args) -> None:
    """init; add ``make_nodes()`` to ``make_executor()``; ``spin(executor)``; clean shutdown."""
    rclpy.init(args=args)
    nodes: list[Node] = []
    executor = None
    try:
        executor = make_executor()
        for node in make_nodes():
            nodes.append(node)
            executor.add_node(node)
        spin(executor)
    except (ExecutorChoiceError, *config_errors) as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        raise SystemExit(2)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if executor is not None:
            for node in nodes:
                executor.remove_node(node)
            executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()


#: Environment variable choosing the executor of the lockstep nodes (solver,
#: controllers, camera, live view): ``events`` (default) or ``single_threaded``.
EXECUTOR_ENV = "KNEESIM_EXECUTOR"
EXECUTOR_CHOICES = ("events", "single_threaded")


class ExecutorChoiceError(ValueError):
    """``KNEESIM_EXECUTOR`` names no executor."""


def lockstep_executor(context=None):
    """The executor of a node on the lockstep path, which handles a message every tick.

    rclpy's ``SingleThreadedExecutor`` rebuilds its wait set in Python on every
    wait, at a cost that grows with the node's entities (parameter services,
    QoS event handlers, timers): in the distributed deep knee bend it was 28 %
    of the solver's busy time and 65 % of each controller's. The events
    executor (``rclpy.experimental.EventsExecutor``, in rclpy since Jazzy's
    7.1.4) dispatches in C++. ``KNEESIM_EXECUTOR=single_threaded`` picks the
    Python one; an rclpy without the events executor gets it too.
    """
    choice = os.environ.get(EXECUTOR_ENV, "events") or "events"
    if choice not in EXECUTOR_CHOICES:
        raise ExecutorChoiceError(f"environment variable {EXECUTOR_ENV}: must be one of {', '.join(EXECUTOR_CHOICES)}, "
                         f"got {choice!r}")
    if choice == "events":
        try:
            from rclpy.experimental import EventsExecutor
        except ImportError:
            pass
        else:
            return EventsExecutor(context=context)
    return SingleThreadedExecutor(context=context)


def spin_until_shutdown(executor, context=None, stop=None) -> None:
    """Run ``executor`` until its context shuts down (Ctrl-C, SIGTERM, ``rclpy.shutdown``)
    or ``stop`` (a ``threading.Event``, optional) is set.

    ``spin_once`` in a loop rather than ``spin()``: the events executor's
    ``spin()`` of rclpy 7.1.6 ran none of a node's timers here (a controller's
    registration timer never fired) and ignored SIGINT; its ``spin_once`` runs
    them.
    """
    while rclpy.ok(context=context) and not (stop is not None and stop.is_set()):
        executor.spin_once(timeout_sec=0.1)


def spin_lockstep_nodes(make_nodes: Callable[[], list[Node]], prog: str, *,
                        config_errors: tuple[type[BaseException], ...] = (ValueError,), args=None) -> None:
    """Run the nodes ``make_nodes()`` builds on one :func:`lockstep_executor` until shutdown.

    Configuration errors (``config_errors``, and a bad ``KNEESIM_EXECUTOR``) print
    ``<prog>: <message>`` and exit with status 2; Ctrl-C and an external shutdown
    end quietly.
    """
    _run_nodes(make_nodes, prog, lockstep_executor, spin_until_shutdown, config_errors, args)
