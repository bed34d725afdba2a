"""The solver and every controller composed into one process.

``ros2 run kks_rig composed_rig [--ros-args -p specimen:=...]`` runs the same
node classes as the distributed graph (``knee_solver solver_node`` and one
``kks_rig <channel>_controller`` per actuated channel) on one executor, so
messages between them stay in the process. The lockstep protocol is the
same, so a run gives results identical to the distributed one; only the
wall time differs. The camera, experiment and recorder nodes can still run
as separate processes alongside.
"""

from __future__ import annotations

CHANNELS = ("hip_is", "quadriceps", "ankle_flexion", "ankle_ie", "ankle_ml")


def main(args=None) -> None:
    from knee_solver.core.rig import RigConfigError
    from knee_solver.core.specimen import SpecimenError
    from knee_solver.ros.solver_node import SolverNode
    from knee_solver.ros.spin import spin_lockstep_nodes
    from .controller_node import ControllerNode

    def make_nodes():
        nodes = [SolverNode()] + [ControllerNode(default_channel=channel) for channel in CHANNELS]
        nodes[0].get_logger().info(f"composed: solver + {len(CHANNELS)} controllers in one process")
        return nodes

    spin_lockstep_nodes(make_nodes, "composed_rig", config_errors=(SpecimenError, RigConfigError, ValueError),
                        args=args)
