"""The optotrak_node process: frames at the frame rate on simulation time, latency, plausible kinematics."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh
import yaml

pytestmark = pytest.mark.ros

LANDMARKS = {
    "femur": {"hip_centre": [0.01, 0.0, 0.42], "medial_epicondyle": [0.0, 0.04, 0.0],
              "lateral_epicondyle": [0.0, -0.04, 0.0]},
    "tibia": {"ankle_centre": [0.0, 0.0, -0.38], "medial_plateau": [0.0, 0.025, -0.005],
              "lateral_plateau": [0.0, -0.025, -0.005]},
    "patella": {"superior_pole": [0.04, 0.0, 0.045], "inferior_pole": [0.04, 0.0, 0.005],
                "medial_border": [0.035, 0.02, 0.025], "lateral_border": [0.035, -0.02, 0.025]},
}
RATE_HZ, LATENCY_S, SAMPLE_HZ, T0_S, DURATION_S = 100.0, 0.02, 500.0, 1.0, 1.0


def write_specimen(root):
    """Smallest specimen load_specimen accepts: box bones, the landmarks above, no ligaments or contact."""
    (root / "meshes").mkdir(parents=True)
    bodies = {}
    for body, centre, extents in (("femur", [0, 0, 0.1], [0.06, 0.08, 0.2]), ("tibia", [0, 0, -0.1], [0.06, 0.08, 0.2]),
                                  ("patella", [0.035, 0, 0.025], [0.02, 0.04, 0.04])):
        mesh = trimesh.creation.box(extents=extents)
        mesh.apply_translation(centre)
        mesh.export(root / "meshes" / f"{body}.stl")
        bodies[body] = {"mesh": f"meshes/{body}.stl", "mass_kg": 1.0, "com_m": centre,
                        "inertia_kg_m2": [[1e-3, 0, 0], [0, 1e-3, 0], [0, 0, 1e-3]], "landmarks_m": LANDMARKS[body]}
    doc = {"format": "kneesim-specimen/1", "name": "box_knee", "side": "right",
           "units": {"length": "m", "force": "N", "angle": "rad", "mass": "kg", "pressure": "Pa"},
           "bodies": bodies, "ligaments": [], "contact_pairs": [],
           "mounting": {"femur_fixture_offset_m": 0.2, "tibia_fixture_offset_m": 0.2, "flexion_at_mounting_rad": 0.26}}
    (root / "specimen.yaml").write_text(yaml.safe_dump(doc))
    return root


def ground_truth(t_s: float):
    """Rig-like motion: flexion sweeping 20 -> 80 deg, with coupled rotations and translations."""
    from knee_solver.core.kinematics import cardan_yxz_matrix
    flex = math.radians(20.0 + 60.0 * (t_s - T0_S) / DURATION_S)

    def T(alpha, beta, gamma, p):
        out = np.eye(4)
        out[:3, :3] = cardan_yxz_matrix(alpha, beta, gamma)
        out[:3, 3] = p
        return out

    Tf = T(-0.5 * flex, 0.0, 0.0, [0.1 * math.sin(0.5 * flex), 0.0, 0.42 - 0.2 * (1 - math.cos(0.5 * flex))])
    Tt = Tf @ T(flex, 0.02 * math.sin(flex), 0.1 * math.sin(flex), [-0.005 * flex, 0.001 * flex, -0.002])
    Tp = Tf @ T(0.7 * flex, 0.03 * flex, -0.05 * flex, [-0.03 * math.sin(0.7 * flex), 0.0, -0.01])
    return {"femur": Tf, "tibia": Tt, "patella": Tp, "quadriceps": Tf}


def body_states(t_s: float):
    from knee_msgs.msg import BodyStates
    from geometry_msgs.msg import Point, Pose, Quaternion, Twist
    from knee_solver.core.spatial import matrix_to_quat
    msg = BodyStates(names=["femur", "tibia", "patella", "quadriceps"])
    ns = int(round(t_s * 1e9))
    msg.header.stamp.sec, msg.header.stamp.nanosec = ns // 10**9, ns % 10**9
    msg.header.frame_id = "world"
    poses = ground_truth(t_s)
    for name in msg.names:
        q = matrix_to_quat(np.ascontiguousarray(poses[name][:3, :3]))
        p = poses[name][:3, 3]
        msg.poses.append(Pose(position=Point(x=p[0], y=p[1], z=p[2]),
                              orientation=Quaternion(w=q[0], x=q[1], y=q[2], z=q[3])))
        msg.twists.append(Twist())
    return msg


def _stamp_ns(stamp) -> int:
    return stamp.sec * 10**9 + stamp.nanosec


def test_node_publishes_frames_at_the_frame_rate_on_sim_time_with_plausible_kinematics(launch, graph, tmp_path):
    from knee_msgs.msg import BodyStates, KneeKinematics, MotionCaptureFrame
    from knee_solver.core.kinematics import anatomical_frames, tibiofemoral_kinematics, patellofemoral_kinematics
    from kks_rig.ros.optotrak_node import BODY_STATES_QOS, OUTPUT_QOS

    specimen = write_specimen(tmp_path / "box_knee")
    node = launch("kks_rig", "optotrak_node", "--ros-args", "-p", f"specimen:={specimen}",
                  "-p", f"latency_s:={LATENCY_S}", "-p", f"frame_rate_hz:={RATE_HZ}")
    frames = graph.collect(MotionCaptureFrame, "/optotrak/frame", OUTPUT_QOS)
    kinematics = graph.collect(KneeKinematics, "/optotrak/kinematics", OUTPUT_QOS)
    publisher = graph.node.create_publisher(BodyStates, "/knee/body_states", BODY_STATES_QOS)
    graph.spin_until(lambda: publisher.get_subscription_count() >= 1, what="optotrak_node subscribed to body states")
    graph.wait_for_publisher("/optotrak/frame")
    graph.wait_for_publisher("/optotrak/kinematics")

    n_samples = int(DURATION_S * SAMPLE_HZ) + 1
    for i in range(n_samples):
        t = T0_S + i / SAMPLE_HZ
        publisher.publish(body_states(t))
        if i % 25 == 24 or i == n_samples - 1:   # pace: wait until every frame due by now has arrived
            due = int(math.floor((t - LATENCY_S - T0_S) * RATE_HZ + 1e-6)) + 1
            graph.spin_until(lambda: len(frames) >= due and len(kinematics) >= due,
                             what=f"{due} frames by t = {t:.3f} s; log:\n{node.output()}")
    graph.spin_for(0.2)   # nothing else may arrive: later frames are still inside their latency

    expected = int(math.floor((DURATION_S - LATENCY_S) * RATE_HZ + 1e-6)) + 1
    assert len(frames) == expected and len(kinematics) == expected
    stamps = np.array([_stamp_ns(f.header.stamp) for f in frames])
    assert stamps[0] == int(T0_S * 1e9)
    assert np.all(np.diff(stamps) == int(1e9 / RATE_HZ))            # 10 ms of simulation time
    numbers = np.array([f.frame_number for f in frames])
    assert numbers[0] == round(T0_S * RATE_HZ) and np.all(np.diff(numbers) == 1)
    assert all(f.header.frame_id == "optotrak" and len(f.markers) == 12 for f in frames)
    assert all(m.visible and math.isfinite(m.position_m.x) for f in frames for m in f.markers)
    assert all(b.valid and b.markers_used == 4 and 0.0 < b.fit_rms_m < 3e-4 for f in frames for b in f.bodies)

    assert [_stamp_ns(k.header.stamp) for k in kinematics] == stamps.tolist()
    assert all(k.valid and k.source == "optotrak" and k.side == KneeKinematics.SIDE_RIGHT for k in kinematics)
    t = stamps * 1e-9
    truth = [ground_truth(x) for x in t]
    frames_anat = anatomical_frames({b: {k: np.array(v) for k, v in d.items()} for b, d in LANDMARKS.items()}, "right")
    tf = tibiofemoral_kinematics(np.array([p["femur"] for p in truth]), np.array([p["tibia"] for p in truth]),
                                 frames_anat)
    pf = patellofemoral_kinematics(np.array([p["femur"] for p in truth]), np.array([p["patella"] for p in truth]),
                                   frames_anat)
    measured = {
        "flexion": [k.tibiofemoral.flexion_rad for k in kinematics],
        "varus": [k.tibiofemoral.varus_rad for k in kinematics],
        "internal": [k.tibiofemoral.internal_rad for k in kinematics],
        "pf_flexion": [k.patellofemoral.flexion_rad for k in kinematics],
        "pf_tilt": [k.patellofemoral.tilt_lateral_rad for k in kinematics],
    }
    reference = {"flexion": tf.flexion_rad, "varus": tf.varus_rad, "internal": tf.internal_rad,
                 "pf_flexion": pf.flexion_rad, "pf_tilt": pf.tilt_lateral_rad}
    for name, values in measured.items():
        error_deg = np.rad2deg(np.sqrt(np.mean((np.array(values) - reference[name]) ** 2)))
        assert error_deg < 1.5, f"{name}: RMS error {error_deg:.2f} deg"
    for name, values, ref in (("medial", [k.tibiofemoral.medial_m for k in kinematics], tf.medial_m),
                              ("anterior", [k.tibiofemoral.anterior_m for k in kinematics], tf.anterior_m),
                              ("superior", [k.tibiofemoral.superior_m for k in kinematics], tf.superior_m)):
        error_mm = 1e3 * np.sqrt(np.mean((np.array(values) - ref) ** 2))
        assert error_mm < 1.5, f"{name}: RMS error {error_mm:.2f} mm"
    assert math.degrees(kinematics[-1].tibiofemoral.flexion_rad) > 70.0   # it followed the motion


def test_node_exits_with_a_clear_error_for_an_unknown_specimen(launch):
    node = launch("kks_rig", "optotrak_node", "--ros-args", "-p", "specimen:=no_such_knee")
    assert node.popen.wait(timeout=30) == 2
    out = node.output()
    assert "no_such_knee" in out and "specimen:=" in out
