"""The solver and every controller composed into one process.

``ros2 run kks_rig composed_rig [--ros-args -p specimen:=...]`` runs the same
node classes as the distributed graph (``knee_solver solver_node`` and one
``kks_rig <channel>_controller`` per actuated channel) in one executor, so
messages between them stay in the process. The lockstep protocol is the
same, so a run gives results identical to the distributed one; only the
wall time differs. The camera, experiment and recorder nodes can still run
as separate processes alongside.
"""

from __future__ import annotations

import sys

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

CHANNELS = ("hip_is", "quadriceps", "ankle_flexion", "ankle_ie", "ankle_ml")


def main(args=None) -> None:
    from knee_solver.core.rig import RigConfigError
    from knee_solver.core.specimen import SpecimenError
    from knee_solver.ros.solver_node import SolverNode
    from .controller_node import ControllerNode

    rclpy.init(args=args)
    nodes = []
    try:
        executor = SingleThreadedExecutor()
        nodes.append(SolverNode())
        nodes += [ControllerNode(default_channel=channel) for channel in CHANNELS]
        for node in nodes:
            executor.add_node(node)
        nodes[0].get_logger().info(f"composed: solver + {len(CHANNELS)} controllers in one process")
        executor.spin()
    except (SpecimenError, RigConfigError, ValueError) as exc:
        print(f"composed_rig: {exc}", file=sys.stderr)
        raise SystemExit(2)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
