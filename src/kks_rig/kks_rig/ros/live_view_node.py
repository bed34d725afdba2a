"""Live view of the virtual rig for RViz or Foxglove, live and in replay.

Subscribes
    /knee/body_states (knee_msgs/BodyStates), /knee/ligaments (knee_msgs/LigamentState),
    /knee/contact (knee_msgs/ContactState).
Publishes
    /knee/markers (visualization_msgs/MarkerArray) in frame "world", at most
    ``rate_hz`` per wall second: bone and component meshes (MESH_RESOURCE,
    file:// URIs of the specimen's meshes), ligament fibres coloured by strain
    (LINE_LIST), and a sphere per loaded contact compartment at its centre of
    pressure, sized by force.

Works the same against ``ros2 bag play`` of a recorded run.
"""

from __future__ import annotations

import time

import numpy as np
from geometry_msgs.msg import Point, Pose
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from knee_msgs.msg import BodyStates, ContactState, LigamentState
from knee_solver.ros.spin import spin_lockstep_nodes

from ..core.live_view import contact_marker_scale_m, fibre_segments_world, strain_colour

STATE_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
                       history=HistoryPolicy.KEEP_LAST, depth=10)
BONE = ColorRGBA(r=0.93, g=0.90, b=0.80, a=1.0)
METAL = ColorRGBA(r=0.75, g=0.77, b=0.80, a=1.0)
POLY = ColorRGBA(r=0.95, g=0.95, b=1.0, a=0.9)


def _matrix(pose) -> np.ndarray:
    q = pose.orientation
    w, x, y, z = q.w, q.x, q.y, q.z
    T = np.eye(4)
    T[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                 [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                 [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]]
    T[:3, 3] = [pose.position.x, pose.position.y, pose.position.z]
    return T


class LiveViewNode(Node):
    def __init__(self):
        super().__init__("live_view")
        self.declare_parameter("specimen", "ps_tka", ParameterDescriptor(
            description="Bundled specimen name or directory (meshes and ligament attachments)", read_only=True))
        self.declare_parameter("rate_hz", 30.0, ParameterDescriptor(description="Largest marker rate [1/s]",
                                                                    read_only=True))
        from knee_solver.core.kinematics import anatomical_frames_from_specimen
        from knee_solver.core.specimen import load_specimen
        from knee_solver.ros.solver_node import resolve_specimen_path
        self.specimen = load_specimen(resolve_specimen_path(self.get_parameter("specimen").value))
        self.frames = anatomical_frames_from_specimen(self.specimen)
        self.period_s = 1.0 / float(self.get_parameter("rate_hz").value)
        self.poses: dict[str, np.ndarray] = {}
        self.ligaments: LigamentState | None = None
        self.contact: ContactState | None = None
        self.last_wall = 0.0
        self.publisher = self.create_publisher(MarkerArray, "/knee/markers", QoSProfile(
            reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
            history=HistoryPolicy.KEEP_LAST, depth=2))
        self.create_subscription(BodyStates, "/knee/body_states", self.body_states_callback, STATE_QOS)
        self.create_subscription(LigamentState, "/knee/ligaments", self.ligaments_callback, STATE_QOS)
        self.create_subscription(ContactState, "/knee/contact", self.contact_callback, STATE_QOS)
        self.meshes = [(name, body.body if hasattr(body, "body") else name, body.mesh)
                       for name, body in list(self.specimen.bodies.items()) + list(self.specimen.components.items())]
        self.get_logger().info(f"live view of '{self.specimen.name}' on /knee/markers")

    def ligaments_callback(self, msg: LigamentState) -> None:
        self.ligaments = msg

    def contact_callback(self, msg: ContactState) -> None:
        self.contact = msg

    def body_states_callback(self, msg: BodyStates) -> None:
        self.poses = {name: _matrix(pose) for name, pose in zip(msg.names, msg.poses)}
        now = time.monotonic()  # wall-time throttle of a display, not of the physics
        if now - self.last_wall < self.period_s:
            return
        self.last_wall = now
        self.publisher.publish(self.markers(msg.header.stamp))

    def markers(self, stamp) -> MarkerArray:
        out = MarkerArray()
        index = 0

        def marker(ns: str, kind: int) -> Marker:
            nonlocal index
            m = Marker(ns=ns, id=index, type=kind, action=Marker.ADD)
            m.header.stamp = stamp
            m.header.frame_id = "world"
            index += 1
            return m

        root = self.specimen.root
        for name, body, _mesh in self.meshes:
            if body not in self.poses:
                continue
            m = marker("meshes", Marker.MESH_RESOURCE)
            mesh_file = self._mesh_file(name)
            if mesh_file is None:
                continue
            m.mesh_resource = f"file://{(root / mesh_file).resolve()}"
            m.pose = self._pose(self.poses[body])
            m.scale.x = m.scale.y = m.scale.z = 1.0
            m.color = BONE if name in self.specimen.bodies else (POLY if "insert" in name or "button" in name else METAL)
            out.markers.append(m)
        strains = {}
        if self.ligaments is not None:
            for b in self.ligaments.bundles:
                strains[b.name] = list(b.fibre_strain)
        lines = marker("ligaments", Marker.LINE_LIST)
        lines.scale.x = 0.0015
        lines.pose.orientation.w = 1.0
        for lig in self.specimen.ligaments:
            if lig.origin_body not in self.poses or lig.insertion_body not in self.poses:
                continue
            seg = fibre_segments_world(self.poses[lig.origin_body], np.asarray(lig.origin_m),
                                       self.poses[lig.insertion_body], np.asarray(lig.insertion_m))
            fibre_strains = strains.get(lig.name) or strains.get(lig.bundle) or []
            for i in range(seg.shape[0]):
                r, g, b = strain_colour(fibre_strains[i] if i < len(fibre_strains) else float("nan"))
                colour = ColorRGBA(r=r, g=g, b=b, a=1.0)
                for point in seg[i]:
                    lines.points.append(Point(x=float(point[0]), y=float(point[1]), z=float(point[2])))
                    lines.colors.append(colour)
        out.markers.append(lines)
        if self.contact is not None and "femur" in self.poses:
            T = self.poses["femur"] @ self.frames.T_femur_anat
            for c in self.contact.compartments:
                if not c.in_contact:
                    continue
                cop = T[:3, :3] @ np.array([c.center_of_pressure_m.x, c.center_of_pressure_m.y,
                                            c.center_of_pressure_m.z]) + T[:3, 3]
                force = float(np.linalg.norm([c.force_n.x, c.force_n.y, c.force_n.z]))
                s = marker("contact", Marker.SPHERE)
                s.pose.position = Point(x=float(cop[0]), y=float(cop[1]), z=float(cop[2]))
                s.pose.orientation.w = 1.0
                s.scale.x = s.scale.y = s.scale.z = contact_marker_scale_m(force)
                s.color = ColorRGBA(r=1.0, g=0.3, b=0.1, a=0.9)
                s.text = c.name
                out.markers.append(s)
        return out

    def _mesh_file(self, name: str):
        import yaml
        if not hasattr(self, "_mesh_paths"):
            doc = yaml.safe_load((self.specimen.root / "specimen.yaml").read_text())
            self._mesh_paths = {**{k: v["mesh"] for k, v in (doc.get("bodies") or {}).items()},
                                **{k: v["mesh"] for k, v in (doc.get("components") or {}).items()}}
        return self._mesh_paths.get(name)

    @staticmethod
    def _pose(T: np.ndarray) -> Pose:
        from knee_solver.ros.convert import pose_msg
        return pose_msg(T)


def main(args=None) -> None:
    # 200 body states a simulated second: the events executor, as the other tick-rate nodes
    spin_lockstep_nodes(lambda: [LiveViewNode()], "live_view", config_errors=(ValueError, OSError), args=args)
