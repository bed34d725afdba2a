"""A synthetic right knee of analytic shapes for the model tests and the benchmark fallback.

Two spherical femoral condyles on a flat insert, a spherical trochlea against a
domed patellar button, straight collateral, cruciate and extensor springs.
Landmarks and masses as in ``test_rig.synthetic_rig_data``.
"""

import numpy as np
import trimesh

from knee_solver.core import contact as ct
from knee_solver.core import kinematics as kin
from knee_solver.core import ligament as lg
from knee_solver.core import model as km


def _sphere(centre, radius, subdivisions=4):
    m = trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius)
    m.apply_translation(centre)
    return m


def _box(extents, centre):
    m = trimesh.creation.box(extents=extents)
    m.apply_translation(centre)
    return m


def synthetic_contact_model(cache_dir=None):
    insert = _box((0.06, 0.09, 0.01), (0.0, 0.0, -0.005))
    button = _sphere((0.042, 0.0, 0.03), 0.012, 3)
    law = dict(law="linear", elastic_modulus_pa=6e6, poissons_ratio=0.45, thickness_m=0.004)
    pairs = [
        ct.ContactPairGeometry(name="tf_medial", compartment="medial", master_body="femur",
                               master_mesh=_sphere((0.0, 0.022, 0.02), 0.02), slave_body="tibia", slave_mesh=insert,
                               slave_region={"y_min_m": 0.0, "z_min_m": -0.001}, **law),
        ct.ContactPairGeometry(name="tf_lateral", compartment="lateral", master_body="femur",
                               master_mesh=_sphere((0.0, -0.022, 0.02), 0.02), slave_body="tibia", slave_mesh=insert,
                               slave_region={"y_max_m": 0.0, "z_min_m": -0.001}, **law),
        ct.ContactPairGeometry(name="pf", compartment="patellofemoral", master_body="femur",
                               master_mesh=_sphere((0.0, 0.0, 0.03), 0.03), slave_body="patella", slave_mesh=button,
                               slave_region={"x_max_m": 0.038}, **law),
    ]
    return ct.build_contact_model_from_meshes(pairs, grid_spacing_m=1e-3, band_m=4e-3, cache_dir=cache_dir)


def _bundle(name, a, b, pa, pb, k, ref_strain, transition=0.06, c=0.003):
    return lg.BundleSpec(name=name, origin_body=a, origin_m=np.asarray([pa], float), insertion_body=b,
                         insertion_m=np.asarray([pb], float), linear_stiffness_n_per_strain=k,
                         reference_strain=ref_strain, transition_strain=transition,
                         damping_coefficient_n_s_per_strain=c)


def synthetic_bundles():
    return [
        _bundle("MCL", "femur", "tibia", (0.0, 0.045, 0.02), (0.0, 0.040, -0.06), 2750.0, 0.04),
        _bundle("LCL", "femur", "tibia", (0.0, -0.045, 0.02), (-0.01, -0.045, -0.05), 2000.0, 0.04),
        _bundle("ACL", "femur", "tibia", (-0.01, -0.008, 0.015), (0.015, 0.0, -0.002), 5000.0, 0.02),
        _bundle("PCL", "femur", "tibia", (0.005, 0.008, 0.015), (-0.02, 0.0, -0.005), 9000.0, 0.0),
        _bundle("PT", "patella", "tibia", (0.045, 0.0, 0.012), (0.035, 0.0, -0.04), 18000.0, 0.02),
        _bundle("QT", "quadriceps", "patella", (0.03, 0.0, 0.12), (0.045, 0.0, 0.048), 20000.0, 0.01),
    ]


def synthetic_ligaments():
    """Straight Blankevoort springs (no wrapping) as a ligament.LigamentModel."""
    return lg.build_ligament_model_from_bundles(synthetic_bundles())


def synthetic_landmarks():
    return {
        "femur": {"hip_centre": np.array([0.01, 0.0, 0.42]), "medial_epicondyle": np.array([0.0, 0.04, 0.0]),
                  "lateral_epicondyle": np.array([0.0, -0.04, 0.0])},
        "tibia": {"ankle_centre": np.array([-0.01, 0.0, -0.38]), "medial_plateau": np.array([0.0, 0.022, -0.01]),
                  "lateral_plateau": np.array([0.0, -0.022, -0.01])},
        "patella": {"superior_pole": np.array([0.045, 0.0, 0.05]), "inferior_pole": np.array([0.045, 0.0, 0.01]),
                    "medial_border": np.array([0.045, 0.02, 0.03]), "lateral_border": np.array([0.045, -0.02, 0.03])},
    }


def synthetic_knee(rig_config, options=None, cache_dir=None, flexion_rad=0.26):
    import os
    import sys
    sys.path.insert(0, os.path.dirname(__file__))
    from test_rig import synthetic_rig_data
    import dataclasses
    data = synthetic_rig_data("right", flexion_rad)
    data = dataclasses.replace(data, patella=dataclasses.replace(data.patella, com_m=np.array([0.045, 0.0, 0.03])))
    frames = kin.anatomical_frames(synthetic_landmarks(), "right")
    return km.KneeModel(None, rig_config, options, contact_model=synthetic_contact_model(cache_dir),
                        ligaments=synthetic_ligaments(), rig_data=data, frames=frames)


# ---------------------------------------------------------------- deep knee bend protocol

DKB_CONTROL_PERIOD_S = 0.005   # the KKS controllers' 200 Hz tick


def dkb_flexion_target_rad(t_s, duration_s, low_rad=np.radians(10.0), high_rad=np.radians(115.0), hold_s=0.5):
    """Knee flexion profile of a deep knee bend: hold at ``low``, cosine to ``high`` and back."""
    t = np.clip((t_s - hold_s) / (duration_s - 2 * hold_s), 0.0, 1.0)
    return low_rad + (high_rad - low_rad) * 0.5 * (1.0 - np.cos(2.0 * np.pi * t))


def deep_knee_bend(model, *, duration_s=10.0, hip_load_n=-200.0, low_deg=10.0, high_deg=115.0,
                   record_every_ticks=10, max_ticks=None, moment_arm_m=0.04, on_tick=None):
    """Run a KKS deep knee bend with load channels under PI control at a 5 ms tick.

    ``hip_load_n`` (negative: compressive) is the total vertical load at the hip: the hip
    actuator carries the weight of the sled, femoral fixture and femur (its set point is
    ``hip_load_n`` plus that weight), as a counterbalanced KKS sled does. The knee is first
    settled at ``low_deg`` under that load with the quadriceps on a 150 N load and flexion
    held; then the quadriceps servo holds that travel and the activity starts. Ankle
    flexion torque, I-E torque and M-L load are held at zero; the quadriceps travel is
    driven by a PI loop on knee flexion (set point ``dkb_flexion_target_rad``), as the
    KKS's flexion controller does through the quadriceps position channel. Each tick is
    one ``model.step`` call (one njit call); ``on_tick(model)``, if given, runs after it.

    Returns
    -------
    dict of (n_records,) arrays: t_s, flexion_rad, target_rad, load (n, 7) load cells,
    q (n, 7), contact normal force per compartment (n, 4) [medial, lateral, pf, post_cam],
    energy balance error J, kinetic J; and 'ticks', 'wall_s', 'steps'.
    """
    import time

    from kks_rig.core.pid import PidGains, PidState, pid_update

    from knee_solver.core import rig as rg

    ch = rg.CHANNEL_INDEX
    Mm = np.zeros((7, 7))
    h = np.zeros(7)
    rg.rig_dynamics(model.rig, np.zeros(7), np.zeros(7), Mm, h)
    hip_set = hip_load_n + float(h[ch["hip_is"]])      # h: generalized gravity (+ = weight to carry)
    n_sub = max(1, int(round(DKB_CONTROL_PERIOD_S / model.dt_s)))
    model.dt_s = DKB_CONTROL_PERIOD_S / n_sub
    dt_c = DKB_CONTROL_PERIOD_S
    load_gains = {"hip_is": PidGains(kp=0.3, ki=8.0, output_min=-3000.0, output_max=3000.0,
                                     rate_limit_per_s=20000.0, integral_limit=500.0),
                  "ankle_flexion": PidGains(kp=0.2, ki=5.0, output_min=-100.0, output_max=100.0, integral_limit=20.0),
                  "ankle_ie": PidGains(kp=0.3, ki=10.0, output_min=-30.0, output_max=30.0, integral_limit=10.0),
                  "ankle_ml": PidGains(kp=0.3, ki=10.0, output_min=-500.0, output_max=500.0, integral_limit=100.0)}
    states = {name: PidState() for name in load_gains}
    # flexion loop: quadriceps travel rate from the flexion error (+ travel extends the knee)
    # start: settled at the low flexion under the hip load, quadriceps on a load, flexion held
    t_settle = time.perf_counter()
    res = model.settle(modes={"quadriceps": "load"}, loads={"hip_is": hip_set, "quadriceps": 150.0,
                                                           "ankle_flexion": 0.0, "ankle_ie": 0.0, "ankle_ml": 0.0},
                       hold_flexion_rad=np.radians(low_deg), force_tol_n=0.5, moment_tol_nm=0.05,
                       kinetic_energy_tol_j=1e-4, max_iterations=40000)
    t_settle = time.perf_counter() - t_settle
    model.reset_work()     # energy balance of the dynamic activity only
    jq = ch["quadriceps"]
    model.act[jq] = (model.q[jq], 0.0)       # quadriceps servo takes over at the settled travel
    model.command[jq] = model.q[jq]
    flex_gains = PidGains(kp=0.01, ki=0.1, feedforward=0.0, output_min=-0.1, output_max=0.1,
                          integral_limit=0.1)
    q_quad0 = float(model.q[jq])
    flex_state = PidState()
    target0 = np.radians(low_deg)
    t_start = model.clock[0]
    n_ticks = int(round(duration_s / dt_c)) if max_ticks is None else int(max_ticks)
    cmd = model.command.copy()
    rec = {k: [] for k in ("t_s", "flexion_rad", "target_rad", "load", "q", "contact_n", "balance_j", "kinetic_j")}
    steps = 0
    wall = 0.0
    comps = ("medial", "lateral", "patellofemoral", "post_cam")
    for i in range(n_ticks):
        t = model.clock[0] - t_start
        flex = float(model.tibiofemoral().flexion_rad[0])
        target = float(dkb_flexion_target_rad(t, duration_s, np.radians(low_deg), np.radians(high_deg)))
        # measured load cells: the actuator outputs
        load = np.clip(model.act[:, 0], -model.rig.load_limit, model.rig.load_limit)
        setpoints = {"hip_is": hip_set, "ankle_flexion": 0.0, "ankle_ie": 0.0,
                     "ankle_ml": 0.0}
        for name, gains in load_gains.items():
            cmd[ch[name]], states[name] = pid_update(gains, states[name], setpoints[name], float(load[ch[name]]), dt_c)
        u, flex_state = pid_update(flex_gains, flex_state, -target, -flex, dt_c)
        # feedforward: the tendon excursion of the target flexion over a patellar moment arm
        cmd[jq] = float(np.clip(q_quad0 - moment_arm_m * (target - target0) + u, -0.12, 0.06))
        t0 = time.perf_counter()
        model.step(n_sub, cmd)
        wall += time.perf_counter() - t0
        steps += n_sub
        if not np.all(np.isfinite(model.q)):
            break
        if on_tick is not None:
            on_tick(model)
        if i % record_every_ticks == 0:
            out = model.outputs()
            rec["t_s"].append(t)
            rec["flexion_rad"].append(out["tibiofemoral"].flexion_rad[0])
            rec["target_rad"].append(target)
            rec["load"].append([a["load"] for a in out["actuators"].values()])
            rec["q"].append(model.q.copy())
            rec["contact_n"].append([out["contact"][c].normal_force_n if c in out["contact"] else 0.0 for c in comps])
            rec["balance_j"].append(out["energy_j"]["balance_error"])
            rec["kinetic_j"].append(out["energy_j"]["kinetic"])
    result = {k: np.asarray(v) for k, v in rec.items()}
    result.update(ticks=i + 1, wall_s=wall, steps=steps, settle=res, settle_wall_s=t_settle)
    return result
