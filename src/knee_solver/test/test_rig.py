"""KKS multibody: mass matrix, bias, Jacobians, actuators and the rig config."""

import dataclasses

import numpy as np
import pytest
import yaml

from knee_solver.core import rig as rg
from knee_solver.core.bodies import BODY_INDEX, N_BODIES
from knee_solver.core.rig import CHANNEL_INDEX, N_DOF


def synthetic_rig_data(side: str = "right", flexion_rad: float = 0.26) -> rg.RigSpecimenData:
    """A right (or mirrored left) knee with round-number landmarks and masses."""
    s = 1.0 if side == "right" else -1.0
    femur_lm = {"hip_centre": np.array([0.01, 0.0, 0.42]),
                "medial_epicondyle": np.array([0.0, s * 0.04, 0.0]),
                "lateral_epicondyle": np.array([0.0, -s * 0.04, 0.0])}
    tibia_lm = {"ankle_centre": np.array([-0.01, 0.0, -0.38]),
                "medial_plateau": np.array([0.0, s * 0.022, -0.01]),
                "lateral_plateau": np.array([0.0, -s * 0.022, -0.01])}

    def rod(mass, com, length):
        it = mass * length ** 2 / 12.0
        return rg.MassProperties(mass, np.asarray(com, dtype=float), np.diag([it, it, 0.1 * it]))

    return rg.RigSpecimenData(
        side=side, femur_landmarks_m=femur_lm, tibia_landmarks_m=tibia_lm,
        femur=rod(1.1, [0.0, 0.0, 0.10], 0.2), tibia=rod(0.9, [0.0, 0.0, -0.10], 0.2),
        patella=rg.MassProperties(0.1, np.array([0.045, 0.0, 0.015]), np.diag([1e-5, 2e-5, 2e-5])),
        femur_fixture_offset_m=0.20, tibia_fixture_offset_m=0.20, flexion_at_mounting_rad=flexion_rad)


@pytest.fixture(scope="module")
def mounted():
    return rg.build_rig(synthetic_rig_data(), rg.load_rig_config())


def _state(rig, q, qd):
    R = np.zeros((N_BODIES, 3, 3))
    p = np.zeros((N_BODIES, 3))
    v = np.zeros((N_BODIES, 3))
    w = np.zeros((N_BODIES, 3))
    rg.rig_body_states(rig, q, qd, R, p, v, w)
    return R, p, v, w


def test_mounting_pose_hip_above_ankle_at_mounting_flexion(mounted):
    h = mounted.hip_pivot_world_m
    assert abs(h[0]) < 1e-12 and h[2] > 0.8
    R, p, _, _ = _state(mounted.arrays, np.zeros(N_DOF), np.zeros(N_DOF))
    f, t = BODY_INDEX["femur"], BODY_INDEX["tibia"]
    R_f_t = R[f].T @ R[t]
    assert np.arctan2(R_f_t[0, 2], R_f_t[2, 2]) == pytest.approx(0.26, abs=1e-12)
    np.testing.assert_allclose(p[f], p[t], atol=1e-12)
    np.testing.assert_allclose(R[BODY_INDEX["quadriceps"]], R[f], atol=1e-15)


def test_mass_matrix_symmetric_positive_definite_and_matches_kinetic_energy(mounted):
    rig = mounted.arrays
    rng = np.random.default_rng(0)
    q = rng.uniform(-0.2, 0.2, N_DOF)
    M = np.zeros((N_DOF, N_DOF))
    h = np.zeros(N_DOF)
    rg.rig_dynamics(rig, q, np.zeros(N_DOF), M, h)
    np.testing.assert_allclose(M, M.T, atol=1e-12)
    assert np.all(np.linalg.eigvalsh(M) > 0)
    # reference: kinetic energy from finite-differenced link COM positions and orientations
    qd = rng.normal(size=N_DOF)
    eps = 1e-6
    n = N_DOF
    links = lambda qq: _links(rig, qq)  # noqa: E731
    Rp, pp = links(q + eps * qd)
    Rm, pm = links(q - eps * qd)
    R0, _ = links(q)
    T = 0.0
    for k in range(n):
        cp = pp[k] + Rp[k] @ rig.link_com_m[k]
        cm = pm[k] + Rm[k] @ rig.link_com_m[k]
        vc = (cp - cm) / (2 * eps)
        Wd = (Rp[k] - Rm[k]) / (2 * eps) @ R0[k].T
        wv = np.array([Wd[2, 1], Wd[0, 2], Wd[1, 0]])
        Iw = R0[k] @ rig.link_inertia_kg_m2[k] @ R0[k].T
        T += 0.5 * rig.link_mass_kg[k] * vc @ vc + 0.5 * wv @ Iw @ wv
    assert 0.5 * qd @ M @ qd == pytest.approx(T, rel=1e-7)


def _links(rig, q):
    n = N_DOF
    R = np.empty((n, 3, 3))
    p, w, v, ab, aa, ax, org = (np.empty((n, 3)) for _ in range(7))
    rg.rig_links(rig, q, np.zeros(n), R, p, w, v, ab, aa, ax, org)
    return R, p


def _potential(rig, q):
    R, p = _links(rig, q)
    g = rig.gravity_m_per_s2
    return -sum(rig.link_mass_kg[k] * g @ (p[k] + R[k] @ rig.link_com_m[k]) for k in range(N_DOF))


def test_bias_at_rest_is_the_gravity_gradient(mounted):
    rig = mounted.arrays
    q = np.linspace(-0.1, 0.1, N_DOF)
    M = np.zeros((N_DOF, N_DOF))
    h = np.zeros(N_DOF)
    rg.rig_dynamics(rig, q, np.zeros(N_DOF), M, h)
    eps = 1e-6
    grad = np.array([(_potential(rig, q + eps * e) - _potential(rig, q - eps * e)) / (2 * eps) for e in np.eye(N_DOF)])
    np.testing.assert_allclose(h, grad, rtol=1e-6, atol=1e-6)


def test_velocity_terms_conserve_energy_in_free_motion(mounted):
    """Undamped rig under gravity only: total energy stays put (validates h's velocity products)."""
    rig = mounted.arrays
    q = np.zeros(N_DOF)
    qd = np.array([0.05, 0.8, 0.1, -0.05, -0.6, 0.4, 1.5])
    M = np.zeros((N_DOF, N_DOF))
    h = np.zeros(N_DOF)

    def acc(q, qd):
        rg.rig_dynamics(rig, q, qd, M, h)
        return np.linalg.solve(M, -h), 0.5 * qd @ M @ qd

    e0 = acc(q, qd)[1] + _potential(rig, q)
    dt = 1e-4
    for _ in range(2000):  # RK4 on the exact ODE isolates the model from the integrator
        k1q, k1v = qd, acc(q, qd)[0]
        k2q, k2v = qd + 0.5 * dt * k1v, acc(q + 0.5 * dt * k1q, qd + 0.5 * dt * k1v)[0]
        k3q, k3v = qd + 0.5 * dt * k2v, acc(q + 0.5 * dt * k2q, qd + 0.5 * dt * k2v)[0]
        k4q, k4v = qd + dt * k3v, acc(q + dt * k3q, qd + dt * k3v)[0]
        q = q + dt / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
        qd = qd + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    e1 = acc(q, qd)[1] + _potential(rig, q)
    assert e1 == pytest.approx(e0, rel=1e-8)


def test_body_velocities_and_wrench_projection_match_finite_differences(mounted):
    rig = mounted.arrays
    rng = np.random.default_rng(1)
    q = rng.uniform(-0.2, 0.2, N_DOF)
    qd = rng.normal(size=N_DOF)
    R, p, v, w = _state(rig, q, qd)
    eps = 1e-6
    Rp, pp, _, _ = _state(rig, q + eps * qd, qd)
    Rm, pm, _, _ = _state(rig, q - eps * qd, qd)
    for b in (BODY_INDEX["femur"], BODY_INDEX["tibia"], BODY_INDEX["quadriceps"]):
        np.testing.assert_allclose(v[b], (pp[b] - pm[b]) / (2 * eps), atol=1e-7)
        Wd = (Rp[b] - Rm[b]) / (2 * eps) @ R[b].T
        np.testing.assert_allclose(w[b], [Wd[2, 1], Wd[0, 2], Wd[1, 0]], atol=1e-7)
    # virtual work: Q . qd == sum F . v + M . w
    F = rng.normal(size=(N_BODIES, 3))
    Mo = rng.normal(size=(N_BODIES, 3))
    F[BODY_INDEX["patella"]] = 0.0
    Mo[BODY_INDEX["patella"]] = 0.0
    Q = np.zeros(N_DOF)
    rg.rig_project_wrench(rig, q, F, Mo, p, Q)
    assert Q @ qd == pytest.approx(np.sum(F * v) + np.sum(Mo * w), rel=1e-10)
    J = np.zeros((3, N_DOF))
    x = p[BODY_INDEX["tibia"]] + np.array([0.01, 0.02, -0.03])
    rg.rig_point_jacobian(rig, q, BODY_INDEX["tibia"], x, J)
    np.testing.assert_allclose(J @ qd, v[1] + np.cross(w[1], x - p[1]), atol=1e-12)


def test_actuator_lag_is_first_order_and_saturates(mounted):
    rig = mounted.arrays
    j = CHANNEL_INDEX["hip_is"]
    cmd = np.zeros(N_DOF)
    cmd[j] = -200.0
    state = np.zeros((N_DOF, 2))
    tau = 1.0 / rig.bandwidth_rad_per_s[j]
    for _ in range(1000):
        rg.actuator_update(rig, cmd, state, tau / 1000)
    assert state[j, 0] == pytest.approx(-200.0 * (1 - np.exp(-1.0)), rel=1e-12)
    mode = rig.mode.copy()
    Q = np.zeros(N_DOF)
    load = np.zeros(N_DOF)
    state[j, 0] = -1e6
    rg.actuator_generalized_forces(rig, mode, np.zeros(N_DOF), np.zeros(N_DOF), state, Q, load)
    assert load[j] == -rig.load_limit[j]
    # position servo: quadriceps pulls toward its lagged demand; friction opposes motion
    k = CHANNEL_INDEX["quadriceps"]
    state[:] = 0.0
    state[k, 0] = 0.001
    Q[:] = 0.0
    rg.actuator_generalized_forces(rig, mode, np.zeros(N_DOF), np.zeros(N_DOF), state, Q, load)
    assert load[k] == pytest.approx(rig.servo_stiffness[k] * 0.001)
    qd = np.zeros(N_DOF)
    qd[k] = 1.0
    Q2 = np.zeros(N_DOF)
    rg.actuator_generalized_forces(rig, mode, np.zeros(N_DOF), qd, np.zeros((N_DOF, 2)), Q2, load)
    assert Q2[k] < 0.0
    # end stop beyond travel
    q = np.zeros(N_DOF)
    q[k] = rig.travel_max[k] + 0.001
    Q3 = np.zeros(N_DOF)
    rg.actuator_generalized_forces(rig, np.zeros(N_DOF, dtype=np.int64), q, np.zeros(N_DOF), np.zeros((N_DOF, 2)), Q3, load)
    assert Q3[k] == pytest.approx(-rig.stop_stiffness[k] * 0.001)


def test_load_cell_reads_the_actuator_output_less_friction_damping_and_carriage_inertia(mounted):
    """Hip sled rising at 0.05 m/s, accelerating at 0.5 m/s^2, actuator delivering 100 N."""
    rig, config = mounted.arrays, mounted.config
    j = CHANNEL_INDEX["hip_is"]
    cfg = config.actuators["hip_is"]
    inertia = rg.carriage_inertia(config)
    assert inertia[j] == config.links["hip_sled"].mass_kg
    act = np.zeros((N_DOF, 2))
    act[j, 0] = 100.0
    q, qd, qdd = np.zeros(N_DOF), np.zeros(N_DOF), np.zeros(N_DOF)
    qd[j], qdd[j] = 0.05, 0.5
    cell = rg.load_cell_load(rig, rig.mode, q, qd, qdd, act, inertia)
    expected = (100.0 - cfg.damping * 0.05 - cfg.friction * np.tanh(0.05 / cfg.friction_velocity)
                - config.links["hip_sled"].mass_kg * 0.5)
    assert cell[j] == pytest.approx(expected, rel=1e-12)
    # what the actuator delivers (the kernels' load_out) is 100 N: the cell is not the actuator
    out = np.zeros(N_DOF)
    rg.actuator_generalized_forces(rig, rig.mode, q, qd, act, np.zeros(N_DOF), out)
    assert out[j] == 100.0 and cell[j] < 100.0 - 20.0
    # at rest the cell reads the actuator output, so a cell tared at mounting reads 0 there
    rest = rg.load_cell_load(rig, rig.mode, q, np.zeros(N_DOF), np.zeros(N_DOF), act, inertia)
    assert rest[j] == pytest.approx(100.0, abs=1e-12)
    # free channels have no cell
    assert rest[CHANNEL_INDEX["hip_flexion"]] == 0.0 and rest[CHANNEL_INDEX["ankle_vv"]] == 0.0


def test_load_cell_measures_the_force_that_accelerates_the_specimen_side(mounted):
    """Only the hip sled moves (every other joint locked): the tared cell reads the specimen-side mass
    (femur link with the bone and the quadriceps carriage) times the acceleration, from the rig's own
    mass matrix and gravity terms."""
    rig, config = mounted.arrays, mounted.config
    j = CHANNEL_INDEX["hip_is"]
    inertia = rg.carriage_inertia(config)
    M = np.zeros((N_DOF, N_DOF))
    h = np.zeros(N_DOF)
    q, qd = np.zeros(N_DOF), np.zeros(N_DOF)
    mode = rig.mode.copy()
    act = np.zeros((N_DOF, 2))
    rg.rig_dynamics(rig, q, qd, M, h)
    tare = h[j]
    downstream_kg = rig.link_mass_kg[1] + rig.link_mass_kg[2]
    dt = 1e-3
    for k in range(200):
        act[j, 0] = tare + 300.0 * np.sin(2.0 * np.pi * 2.0 * k * dt)
        rg.rig_dynamics(rig, q, qd, M, h)
        Qa, Ql, out = np.zeros(N_DOF), np.zeros(N_DOF), np.zeros(N_DOF)
        rg.actuator_split_forces(rig, mode, q, qd, act, Qa, Ql, out)
        qdd = np.zeros(N_DOF)
        qdd[j] = (Qa[j] + Ql[j] - h[j]) / M[j, j]
        cell = rg.load_cell_load(rig, mode, q, qd, qdd, act, inertia)
        assert cell[j] - tare == pytest.approx(downstream_kg * qdd[j], rel=1e-9, abs=1e-9)
        qd[j] += dt * qdd[j]
        q[j] += dt * qd[j]
    assert abs(qd[j]) > 0.01


def test_config_errors_name_the_field(tmp_path):
    raw = yaml.safe_load(rg.default_rig_config_path().read_text())
    raw["actuators"]["ankle_ie"]["load_limit_n"] = 5.0  # prismatic unit on a revolute channel
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(raw))
    with pytest.raises(rg.RigConfigError, match=r"actuators\.ankle_ie.*load_limit_n"):
        rg.load_rig_config(path)
    raw = yaml.safe_load(rg.default_rig_config_path().read_text())
    raw["links"]["hip_sled"]["mass_kg"] = -1.0
    path.write_text(yaml.safe_dump(raw))
    with pytest.raises(rg.RigConfigError, match=r"links\.hip_sled\.mass_kg: must be > 0"):
        rg.load_rig_config(path)
    raw = yaml.safe_load(rg.default_rig_config_path().read_text())
    raw["actuators"]["hip_is"]["mode"] = "torque"
    path.write_text(yaml.safe_dump(raw))
    with pytest.raises(rg.RigConfigError, match=r"bad\.yaml: actuators\.hip_is\.mode"):
        rg.load_rig_config(path)


def test_config_is_frozen_and_modes_switch():
    cfg = rg.load_rig_config()
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.femur_fixture_length_m = 1.0
    assert cfg.actuators["hip_flexion"].mode == "free"
    fifth = cfg.with_modes(hip_flexion="load")
    assert fifth.actuators["hip_flexion"].mode == "load" and cfg.actuators["hip_flexion"].mode == "free"
    with pytest.raises(rg.RigConfigError, match="hip_flex"):
        cfg.with_modes(hip_flex="load")
