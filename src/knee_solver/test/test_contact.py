"""Elastic-foundation contact: analytic cases, invariants, kernel vs NumPy reference."""

import numpy as np
import pytest
import trimesh

from knee_solver.core import bodies, contact, sdf
from knee_solver.core.specimen import bundled_specimen_path, load_specimen

FEMUR = bodies.BODY_INDEX["femur"]
TIBIA = bodies.BODY_INDEX["tibia"]
N = bodies.N_BODIES

E_PE = 5.72e8  # UHMWPE, Pa (METHODS 4)
NU_PE = 0.45
H_PE = 0.006  # m

# Tolerances in one place.
TOL_ROUNDOFF = 1e-9  # relative, same computation in another frame / language
TOL_EF_CONSTANT = 0.03  # sphere on plane: F / (pi k R d^2), refined meshes
TOL_EF_EXPONENT = 0.05


def _state(p_femur=(0.0, 0.0, 0.0)):
    R = np.tile(np.eye(3), (N, 1, 1))
    p = np.zeros((N, 3))
    p[FEMUR] = p_femur
    return R, p, np.zeros((N, 3)), np.zeros((N, 3))


def _rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def _slab(size_m, thickness_m=0.004):
    """Slave plate with its top face on z = 0."""
    slab = trimesh.creation.box(extents=[size_m, size_m, thickness_m])
    slab.apply_translation([0.0, 0.0, -thickness_m / 2])
    return slab


def _pair(master, slave, *, law="linear", mu=0.0, region=None, name="tf_medial", compartment="medial",
          thickness_m=H_PE):
    return contact.ContactPairGeometry(
        name=name, compartment=compartment, master_body="femur", master_mesh=master,
        slave_body="tibia", slave_mesh=slave, law=law, elastic_modulus_pa=E_PE,
        poissons_ratio=NU_PE, thickness_m=thickness_m, friction_coefficient=mu,
        slave_region=region if region is not None else {"z_min_m": -1e-4},
    )


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("contact_sdf_cache")


R_SPHERE = 0.010


@pytest.fixture(scope="module")
def sphere_plane(cache_dir):
    """Rigid 10 mm sphere (master, femur) touching a plate (slave, tibia) at the origin."""
    sphere = trimesh.creation.icosphere(subdivisions=6, radius=R_SPHERE)  # edge ~0.19 mm
    sphere.apply_translation([0.0, 0.0, R_SPHERE])
    return contact.build_contact_model_from_meshes(
        [_pair(sphere, _slab(0.012), mu=0.04)], grid_spacing_m=2.5e-4, band_m=1e-3,
        sample_edge_m=1.5e-4, cache_dir=cache_dir,
    )


@pytest.fixture(scope="module")
def coarse_sphere_plane(cache_dir):
    """Small case for the exact (mesh-distance) NumPy reference."""
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=R_SPHERE)
    sphere.apply_translation([0.0, 0.0, R_SPHERE])
    return contact.build_contact_model_from_meshes(
        [_pair(sphere, _slab(0.006), mu=0.04)], grid_spacing_m=2.5e-4, band_m=1e-3,
        sample_edge_m=4e-4, cache_dir=cache_dir,
    )


def k_foundation():
    return contact.foundation_modulus_pa(E_PE, NU_PE) / H_PE


def test_foundation_modulus_matches_the_specimen_law():
    from knee_solver.core.specimen import ContactLaw

    law = ContactLaw(kind="linear", elastic_modulus_pa=E_PE, poissons_ratio=NU_PE, thickness_m=H_PE)
    assert contact.foundation_modulus_pa(E_PE, NU_PE) == pytest.approx(law.foundation_modulus_pa, rel=1e-15)


def test_elastic_foundation_sphere_on_plane_force_grows_as_pi_k_R_d_squared(sphere_plane):
    # Elastic foundation (Johnson, Contact Mechanics, 1985, sec. 7.2 / Bei & Fregly
    # 2004): a rigid sphere of radius R pressed d into a Winkler layer of modulus
    # k (pressure per unit depth) carries F ~ pi k R d^2 for d << R. With depth
    # measured along the sphere normal and pressure acting along it (this
    # model), integrating exactly gives F_z = pi k d^2 (R - d).
    k = k_foundation()
    depths = np.array([0.05e-3, 0.1e-3, 0.2e-3, 0.4e-3])
    forces = []
    for d in depths:
        R, p, v, w = _state((0.0, 0.0, -d))
        force, _, stats = contact.contact_wrenches(sphere_plane, R, p, v, w)
        forces.append(-force[TIBIA, 2])
        # contact area: pi a^2 with a^2 = 2 R d - d^2 (sphere cap)
        area = np.pi * (2 * R_SPHERE * d - d * d)
        assert stats.area_m2[0] == pytest.approx(area, rel=0.06)
        assert stats.max_penetration_m[0] == pytest.approx(d, abs=2e-6)
        assert stats.peak_pressure_pa[0] == pytest.approx(k * d, rel=0.03)
        np.testing.assert_allclose(stats.cop_m[0], [0.0, 0.0, 0.0], atol=2e-5)
    forces = np.array(forces)
    exact = np.pi * k * depths**2 * (R_SPHERE - depths)
    np.testing.assert_allclose(forces / exact, 1.0, atol=TOL_EF_CONSTANT)
    exponent = np.polyfit(np.log(depths), np.log(forces), 1)[0]
    assert exponent == pytest.approx(2.0, abs=TOL_EF_EXPONENT)
    constant = np.exp(np.mean(np.log(forces) - 2 * np.log(depths)))
    assert constant == pytest.approx(np.pi * k * R_SPHERE, rel=TOL_EF_CONSTANT)


@pytest.mark.parametrize("law", ["linear", "nonlinear"])
def test_flat_punch_uniform_pressure(cache_dir, law):
    # Rigid flat punch on an elastic foundation: uniform pressure p(d) over the
    # whole slave area (Winkler), force p(d) A, centre of pressure at the centroid.
    master = trimesh.creation.box(extents=[0.04, 0.04, 0.02])
    master.apply_translation([0.0, 0.0, 0.01])  # bottom face on z = 0
    plate = _slab(0.01)
    plate.apply_translation([0.002, -0.001, 0.0])
    thickness = 0.003
    model = contact.build_contact_model_from_meshes(
        # band past the deepest case plus the tricubic stencil (2 spacings)
        [_pair(master, plate, law=law, thickness_m=thickness)], grid_spacing_m=5e-4, band_m=4e-3,
        sample_edge_m=1e-3, cache_dir=cache_dir,
    )
    K = contact.foundation_modulus_pa(E_PE, NU_PE)
    area = 1e-4
    cap = model.nonlinear_cap_ratio
    for d in (1e-5, 1e-4, 1.5e-3, 0.92 * thickness):
        R, p, v, w = _state((0.0, 0.0, -d))
        force, moment, stats = contact.contact_wrenches(model, R, p, v, w)
        if law == "linear":
            pressure = K * d / thickness
        elif d / thickness <= cap:
            pressure = -K * np.log(1 - d / thickness)
        else:
            pressure = K * (-np.log(1 - cap) + (d / thickness - cap) / (1 - cap))
        np.testing.assert_allclose(force[TIBIA], [0.0, 0.0, -pressure * area], rtol=1e-9, atol=1e-9 * pressure * area)
        assert stats.area_m2[0] == pytest.approx(area, rel=1e-9)
        assert stats.peak_pressure_pa[0] == pytest.approx(pressure, rel=1e-9)
        assert stats.max_penetration_m[0] == pytest.approx(d, rel=1e-9)
        np.testing.assert_allclose(stats.cop_m[0], [0.002, -0.001, 0.0], atol=1e-12)
        # moment about the tibia origin of a force -F z at (0.002, -0.001, 0)
        np.testing.assert_allclose(
            moment[TIBIA], np.cross([0.002, -0.001, 0.0], force[TIBIA]), atol=1e-9 * pressure * area
        )


def test_nonlinear_law_is_continuous_and_monotone_through_the_cap():
    K, h, cap = 1e6, 0.003, 0.9
    depth = np.linspace(0.0, 1.5 * h, 20001)
    p = np.array([contact._pressure(contact.LAW_NONLINEAR, K, h, cap, d) for d in depth])
    assert np.all(np.isfinite(p)) and np.all(np.diff(p) > 0)
    step = np.max(np.abs(np.diff(p)))
    slope_at_cap = K / (h * (1 - cap))
    assert step <= slope_at_cap * (depth[1] - depth[0]) * (1 + 1e-6)  # no jump, Lipschitz
    np.testing.assert_allclose(
        contact._pressure_numpy(contact.LAW_NONLINEAR, K, h, cap, depth), p, rtol=1e-12
    )


def _random_pose_near_contact(rng, depth):
    R, p, v, w = _state()
    Rf = np.eye(3)
    tilt = rng.normal(size=3) * 0.05
    from knee_solver.core import spatial

    Rf = spatial.rotvec_to_matrix(tilt)
    R[FEMUR] = Rf
    # keep the lowest point of the sphere (centre at R_f @ (0,0,R) + p) at -depth
    centre = Rf @ np.array([0.0, 0.0, R_SPHERE])
    p[FEMUR] = np.array([rng.uniform(-5e-4, 5e-4), rng.uniform(-5e-4, 5e-4), R_SPHERE - depth]) - centre
    v[:] = rng.normal(size=(N, 3)) * 0.01
    w[:] = rng.normal(size=(N, 3)) * 0.2
    return R, p, v, w


def test_kernel_matches_numpy_reference_on_the_same_grid(sphere_plane):
    rng = np.random.default_rng(11)
    for interpolation in ("cubic", "linear"):
        model = sphere_plane if interpolation == "cubic" else _with_interpolation(sphere_plane, "linear")
        for _ in range(3):
            state = _random_pose_near_contact(rng, rng.uniform(2e-5, 2e-4))
            force, moment, stats = contact.contact_wrenches(model, *state)
            force_r, moment_r, stats_r = contact.contact_wrenches_reference(model, *state, distance="grid")
            scale = np.max(np.abs(force_r))
            assert scale > 1.0
            np.testing.assert_allclose(force, force_r, atol=TOL_ROUNDOFF * scale)
            np.testing.assert_allclose(moment, moment_r, atol=TOL_ROUNDOFF * scale * 0.05)
            np.testing.assert_allclose(stats.table, stats_r.table, rtol=TOL_ROUNDOFF, atol=1e-15)


def _with_interpolation(model, interpolation):
    import dataclasses

    fields = {f.name: getattr(model, f.name) for f in dataclasses.fields(model) if f.init}
    fields["interpolation"] = interpolation
    fields["grid_screen_m"] = np.array([contact._grid_screen_m(g) if interpolation == "cubic" else 0.0
                                        for g in model.grids])
    return contact.ContactModel(**fields)


def test_kernel_matches_exact_mesh_distance_reference(coarse_sphere_plane):
    # The grid kernel against brute-force distances to the same (coarse, 1.5 mm
    # facets) mesh: differences come from interpolating across facet kinks.
    rng = np.random.default_rng(12)
    for _ in range(2):
        state = _random_pose_near_contact(rng, rng.uniform(1e-4, 2e-4))
        force, moment, stats = contact.contact_wrenches(coarse_sphere_plane, *state)
        force_r, moment_r, stats_r = contact.contact_wrenches_reference(coarse_sphere_plane, *state, distance="exact")
        scale = np.linalg.norm(force_r[TIBIA])
        assert np.linalg.norm(force[TIBIA] - force_r[TIBIA]) < 0.03 * scale
        assert stats.area_m2[0] == pytest.approx(stats_r.area_m2[0], rel=0.05)
        assert stats.max_penetration_m[0] == pytest.approx(stats_r.max_penetration_m[0], abs=5e-6)
        np.testing.assert_allclose(stats.cop_m[0], stats_r.cop_m[0], atol=5e-5)


def test_newton_third_law_and_moment_balance(sphere_plane):
    rng = np.random.default_rng(13)
    for _ in range(4):
        R, p, v, w = _random_pose_near_contact(rng, 1e-4)
        # move the whole scene away from the world origin so moments differ
        p += rng.normal(size=3) * 0.1
        force, moment, stats = contact.contact_wrenches(sphere_plane, R, p, v, w)
        scale = np.linalg.norm(force[TIBIA])
        assert scale > 1.0
        np.testing.assert_allclose(force[FEMUR], -force[TIBIA], atol=1e-12 * scale)
        np.testing.assert_allclose(stats.force_n[0], force[TIBIA], atol=1e-12 * scale)
        # total moment about the world origin vanishes (forces share their points)
        total = moment.sum(axis=0) + np.cross(p, force).sum(axis=0)
        np.testing.assert_allclose(total, 0.0, atol=1e-12 * scale)
        for body in ("patella", "quadriceps"):
            np.testing.assert_array_equal(force[bodies.BODY_INDEX[body]], 0.0)


def test_invariance_under_a_global_rigid_motion(sphere_plane):
    rng = np.random.default_rng(14)
    R, p, v, w = _random_pose_near_contact(rng, 1.5e-4)
    force, moment, stats = contact.contact_wrenches(sphere_plane, R, p, v, w)
    for _ in range(5):
        Q = _rotation(rng)
        t = rng.normal(size=3) * 0.5
        R2 = np.einsum("ij,njk->nik", Q, R)
        p2 = p @ Q.T + t
        # rigid motion of the whole scene: velocities rotate with it
        force2, moment2, stats2 = contact.contact_wrenches(sphere_plane, R2, p2, v @ Q.T, w @ Q.T)
        scale = np.max(np.abs(force))
        np.testing.assert_allclose(force2, force @ Q.T, atol=TOL_ROUNDOFF * scale)
        np.testing.assert_allclose(moment2, moment @ Q.T, atol=TOL_ROUNDOFF * scale * 0.02)
        for name in ("normal_force_n", "area_m2", "peak_pressure_pa", "max_penetration_m"):
            np.testing.assert_allclose(getattr(stats2, name), getattr(stats, name), rtol=TOL_ROUNDOFF)
        np.testing.assert_array_equal(stats2.n_samples_in_contact, stats.n_samples_in_contact)
        np.testing.assert_allclose(stats2.cop_m, stats.cop_m @ Q.T + t, atol=1e-12)


def test_concave_bowl_master_conforming_sphere(cache_dir):
    # Ball of radius Rb (slave, elastic layer) in a spherical socket of radius
    # Ri > Rb (concave master): the gap is r^2/2 (1/Rb - 1/Ri), so the elastic-
    # foundation result holds with R_eff = Rb Ri / (Ri - Rb).
    rb, ri = 0.010, 0.012
    socket = _bowl(ri, ri + 0.004, np.radians(60))
    ball = trimesh.creation.icosphere(subdivisions=6, radius=rb)  # edge ~0.19 mm
    ball.apply_translation([0.0, 0.0, -(ri - rb)])  # touching at the socket bottom
    pair = _pair(socket, ball, region={"z_max_m": -0.007})
    model = contact.build_contact_model_from_meshes(
        [pair], grid_spacing_m=2.5e-4, band_m=1e-3, cache_dir=cache_dir,
    )
    k = k_foundation()
    r_eff = rb * ri / (ri - rb)
    R, p, v, w = _state()
    ratios = []
    for d in (2e-5, 4e-5):
        p[TIBIA] = [0.0, 0.0, -d]  # ball pressed into the socket
        force, _, stats = contact.contact_wrenches(model, R, p, v, w)
        ratios.append(force[TIBIA, 2] / (np.pi * k * r_eff * d * d))
        np.testing.assert_allclose(force[TIBIA, :2], 0.0, atol=1e-2 * abs(force[TIBIA, 2]))
        assert stats.area_m2[0] == pytest.approx(np.pi * 2 * r_eff * d, rel=0.1)
    # the socket pushes the ball up (+z) with the conforming EF force
    np.testing.assert_allclose(ratios, 1.0, atol=0.08)


def test_friction_opposes_sliding_and_is_bounded_by_mu_n(sphere_plane):
    mu = 0.04
    R, p, v, w = _state((0.0, 0.0, -1e-4))
    force0, _, stats0 = contact.contact_wrenches(sphere_plane, R, p, v, w)
    normal = stats0.normal_force_n[0]
    direction = np.array([0.6, 0.8, 0.0])
    for speed, expected_fraction in ((0.01, 1.0), (1e-4, np.tanh(1.0)), (1e-6, np.tanh(0.01))):
        v = np.zeros((N, 3))
        v[TIBIA] = speed * direction  # slave slides under the fixed master
        force, _, stats = contact.contact_wrenches(sphere_plane, R, p, v, w)
        tangential = (force - force0)[TIBIA, :2]  # friction part
        assert np.dot(tangential, direction[:2]) < 0  # opposes the slave's sliding
        np.testing.assert_allclose((force - force0)[TIBIA, 2], 0.0, atol=1e-9 * normal)
        # parallel to the sliding up to the (tiny) asymmetry of the sampled patch
        np.testing.assert_allclose(np.cross(np.append(tangential, 0), direction)[2], 0.0, atol=1e-5 * normal)
        magnitude = np.linalg.norm(tangential)
        assert magnitude <= mu * normal * (1 + 1e-12)
        # slip directions tilt with the sphere normal over the patch: ~0.2% shortfall
        assert magnitude == pytest.approx(mu * normal * expected_fraction, rel=5e-3)
        assert stats.normal_force_n[0] == pytest.approx(normal, rel=1e-12)
    # normal approach velocity: no tangential force; same for frictionless pairs
    v = np.zeros((N, 3))
    v[TIBIA] = [0.0, 0.0, 0.01]
    force, _, _ = contact.contact_wrenches(sphere_plane, R, p, v, w)
    np.testing.assert_allclose(force[TIBIA, :2], 0.0, atol=1e-9 * normal)


def test_broad_phase_returns_exact_zero_when_separated(sphere_plane):
    for gap in (1e-6, 5e-4, 5e-3, 0.5):
        R, p, v, w = _state((0.0, 0.0, gap))
        force, moment, stats = contact.contact_wrenches(sphere_plane, R, p, v, w)
        np.testing.assert_array_equal(force, 0.0)
        np.testing.assert_array_equal(moment, 0.0)
        np.testing.assert_array_equal(stats.table, 0.0)
        assert np.all(np.isnan(stats.cop_m))
    # far apart sideways, and the master rotated away
    R, p, v, w = _state((0.2, -0.3, 0.0))
    force, _, stats = contact.contact_wrenches(sphere_plane, R, p, v, w)
    np.testing.assert_array_equal(force, 0.0)
    # the reference (no broad phase) agrees that nothing touches
    force_r, _, _ = contact.contact_wrenches_reference(sphere_plane, *_state((0.0, 0.0, 5e-4)), distance="grid")
    np.testing.assert_array_equal(force_r, 0.0)


def test_accumulate_adds_into_existing_wrenches(sphere_plane):
    R, p, v, w = _state((0.0, 0.0, -1e-4))
    force, moment, _ = contact.contact_wrenches(sphere_plane, R, p, v, w)
    acc_f = np.ones((N, 3))
    acc_m = np.full((N, 3), 2.0)
    stats = np.full((sphere_plane.n_pairs, contact.N_STATS), np.nan)
    contact.accumulate_contact_wrenches(sphere_plane, R, p, v, w, acc_f, acc_m, stats)
    np.testing.assert_allclose(acc_f, force + 1.0, rtol=1e-14)
    np.testing.assert_allclose(acc_m, moment + 2.0, rtol=1e-14)
    assert np.all(np.isfinite(stats))


def test_stiffness_estimate_matches_the_flat_punch_slope(cache_dir):
    master = trimesh.creation.box(extents=[0.04, 0.04, 0.02])
    master.apply_translation([0.0, 0.0, 0.01])
    pairs = [_pair(master, _slab(0.01), law=law, name=f"punch_{law}", thickness_m=0.003)
             for law in ("linear", "nonlinear")]
    model = contact.build_contact_model_from_meshes(
        pairs, grid_spacing_m=5e-4, band_m=3e-3, sample_edge_m=1e-3, cache_dir=cache_dir,
    )
    R, p, v, w = _state()
    depth, step = 1e-3, 1e-7
    slopes = []
    for sign in (-1, 1):
        p[FEMUR] = [0.0, 0.0, -(depth + sign * step)]
        slopes.append(contact.contact_wrenches(model, R, p, v, w)[2].normal_force_n)
    fd = (slopes[1] - slopes[0]) / (2 * step)
    estimate = contact.contact_stiffness_estimate(model, penetration_m=depth)
    np.testing.assert_allclose(estimate, fd, rtol=1e-5)  # default area = all samples = plate
    K = contact.foundation_modulus_pa(E_PE, NU_PE)
    np.testing.assert_allclose(
        contact.contact_stiffness_estimate(model, contact_area_m2=2e-4), K / 0.003 * 2e-4, rtol=1e-12
    )
    damping = contact.friction_damping_estimate(model, 100.0)
    np.testing.assert_allclose(damping, 0.0)  # frictionless pairs


def test_compartment_summary_combines_pairs(cache_dir):
    master = trimesh.creation.box(extents=[0.04, 0.04, 0.02])
    master.apply_translation([0.0, 0.0, 0.01])
    left, right, pf = _slab(0.006), _slab(0.006), _slab(0.004)
    left.apply_translation([0.0, 0.01, 0.0])
    right.apply_translation([0.0, -0.01, 0.0])
    pf.apply_translation([0.01, 0.0, 0.0])
    pairs = [_pair(master, left, name="a", compartment="medial"),
             _pair(master, right, name="b", compartment="medial"),
             _pair(master, pf, name="c", compartment="lateral")]
    model = contact.build_contact_model_from_meshes(pairs, grid_spacing_m=5e-4, band_m=3e-3, cache_dir=cache_dir)
    assert model.compartment_names == ("medial", "lateral")
    assert len(model.grids) == 1  # one master grid shared by the three pairs
    R, p, v, w = _state((0.0, 0.0, -1e-4))
    _, _, stats = contact.contact_wrenches(model, R, p, v, w)
    summary = stats.by_compartment()
    medial = summary["medial"]
    assert medial.area_m2 == pytest.approx(2 * 36e-6, rel=1e-9)
    np.testing.assert_allclose(medial.force_n, stats.force_n[0] + stats.force_n[1])
    np.testing.assert_allclose(medial.cop_m, [0.0, 0.0, 0.0], atol=1e-12)
    assert summary["lateral"].area_m2 == pytest.approx(16e-6, rel=1e-9)
    assert stats.pair("c").area_m2 == summary["lateral"].area_m2
    # a one-pair compartment is that pair's row
    lateral = summary["lateral"]
    np.testing.assert_array_equal(lateral.force_n, stats.force_n[2])
    assert lateral.normal_force_n == stats.normal_force_n[2] > 0.0
    assert lateral.peak_pressure_pa == stats.peak_pressure_pa[2]
    assert lateral.n_samples_in_contact == stats.n_samples_in_contact[2] > 0
    np.testing.assert_allclose(lateral.cop_m, stats.cop_m[2], rtol=0.0, atol=1e-15)


def test_bad_input_names_the_field(sphere_plane, cache_dir):
    R, p, v, w = _state()
    with pytest.raises(ValueError, match="R_world_body"):
        contact.contact_wrenches(sphere_plane, R[:2], p, v, w)
    with pytest.raises(ValueError, match="v_world_body_m_per_s"):
        contact.contact_wrenches(sphere_plane, R, p, v[:, :2], w)
    bad_p = p.copy()
    bad_p[0, 0] = np.nan
    with pytest.raises(ValueError, match="p_world_body_m"):
        contact.contact_wrenches(sphere_plane, R, bad_p, v, w)
    sphere = trimesh.creation.icosphere(subdivisions=2, radius=R_SPHERE)
    sphere.apply_translation([0, 0, R_SPHERE])
    import dataclasses

    good = _pair(sphere, _slab(0.01))
    for change, message in (
        ({"slave_body": "pelvis"}, "slave_body 'pelvis'"),
        ({"slave_body": "femur"}, "same body"),
        ({"law": "cubic"}, "law 'cubic'"),
        ({"poissons_ratio": 0.5}, "poissons_ratio"),
        ({"slave_region": {"w_min_m": 0.0}}, "unknown keys"),
        ({"slave_region": {"z_min_m": 0.01}}, "selects no faces"),
    ):
        with pytest.raises(ValueError, match=message):
            contact.build_contact_model_from_meshes(
                [dataclasses.replace(good, **change)], grid_spacing_m=1e-3, cache_dir=cache_dir
            )


def test_back_faces_are_not_selected_and_cannot_stick(cache_dir):
    # Without a region filter every slave face is considered: the plate's
    # bottom and sides face away from the sphere at the reference pose and are
    # dropped, so the samples are the top face only.
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=R_SPHERE)
    sphere.apply_translation([0, 0, R_SPHERE])
    pair = _pair(sphere, _slab(0.01), region={})
    model = contact.build_contact_model_from_meshes(
        [pair], grid_spacing_m=5e-4, band_m=2e-3, sample_edge_m=1e-3, cache_dir=cache_dir
    )
    np.testing.assert_allclose(model.sample_normal, np.tile([0.0, 0.0, 1.0], (model.n_samples, 1)))
    assert model.sample_area_m2.sum() == pytest.approx(1e-4, rel=1e-12)


def _bowl(r_in, r_out, half_angle_rad, *, rings=64, sections=128):
    """Closed spherical shell cap (see test_sdf.bowl_mesh), concave inner radius r_in."""
    t = np.linspace(0.0, half_angle_rad, rings + 1)[1:]
    phi = np.linspace(0.0, 2 * np.pi, sections, endpoint=False)

    def ring_points(r):
        s = (r * np.sin(t))[:, None]
        return np.stack(
            [s * np.cos(phi)[None, :], s * np.sin(phi)[None, :],
             np.broadcast_to((-r * np.cos(t))[:, None], (rings, sections))],
            axis=-1,
        ).reshape(-1, 3)

    vertices = np.concatenate([[[0, 0, -r_out]], ring_points(r_out), [[0, 0, -r_in]], ring_points(r_in)])
    inner0 = 1 + rings * sections

    def idx(base, i, j):
        return base + 1 + i * sections + (j % sections)

    faces = []
    for base in (0, inner0):
        faces += [[base, idx(base, 0, j + 1), idx(base, 0, j)] for j in range(sections)]
        for i in range(rings - 1):
            for j in range(sections):
                a, b = idx(base, i, j), idx(base, i, j + 1)
                c, d = idx(base, i + 1, j + 1), idx(base, i + 1, j)
                faces += [[a, b, c], [a, c, d]]
    for j in range(sections):
        a, b = idx(0, rings - 1, j), idx(0, rings - 1, j + 1)
        c, d = idx(inner0, rings - 1, j + 1), idx(inner0, rings - 1, j)
        faces += [[a, c, b], [a, d, c]]
    faces = np.array(faces)
    tri = vertices[faces]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    centre = tri.mean(axis=1)
    radius = np.linalg.norm(centre, axis=1)
    radial = centre / radius[:, None]
    expected = np.where((radius > 0.5 * (r_in + r_out))[:, None], radial, -radial)
    expected[len(faces) - 2 * sections:] = [0.0, 0.0, 1.0]
    flip = np.sum(normal * expected, axis=1) < 0
    faces[flip] = faces[flip][:, ::-1]
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    assert mesh.is_watertight and mesh.volume > 0
    return mesh


def _bundled_ps_tka():
    try:
        path = bundled_specimen_path("ps_tka")
    except Exception:
        return None
    return path if (path / "specimen.yaml").is_file() else None


@pytest.mark.skipif(_bundled_ps_tka() is None, reason="bundled ps_tka specimen not present yet")
def test_bundled_ps_tka_contact_model_builds_and_loads(cache_dir):
    specimen = load_specimen(_bundled_ps_tka())
    model = contact.build_contact_model(specimen, cache_dir=cache_dir)
    assert model.n_pairs == len(specimen.contact_pairs) > 0
    assert set(model.compartment_names) <= {"medial", "lateral", "patellofemoral", "post_cam", "other"}
    R, p, v, w = _state()
    # press the femur 0.1 mm into the tibia at the reference pose
    p[FEMUR] = [0.0, 0.0, -1e-4]
    force, moment, stats = contact.contact_wrenches(model, R, p, v, w)
    summary = stats.by_compartment()
    tf = [name for name in ("medial", "lateral") if name in summary]
    assert tf, "the PS specimen has tibiofemoral compartments"
    for name in tf:
        assert summary[name].normal_force_n > 0.0
        assert summary[name].force_n[2] < 0.0  # the femur pushes the insert down
    np.testing.assert_allclose(force.sum(axis=0), 0.0, atol=1e-9 * np.abs(force).max())


@pytest.mark.parametrize("force_n", [1000.0, 2000.0])
def test_bundled_domed_button_on_a_flat_has_the_hertz_contact_area(cache_dir, force_n):
    """The bundled PF law is not too stiff for the seed's material.

    The seed modelled the patellar button as linear-elastic UHMWPE (E = 572 MPa,
    nu = 0.45, ch. 5). For a domed button (a sphere of radius R) on a rigid flat,
    that continuum has Hertz's contact area pi a^2, a^3 = 3 F R / (4 E*),
    E* = E / (1 - nu^2), and peak pressure 3 F / (2 pi a^2). The bundled 5 mm
    elastic foundation gives nearly the same area at patellofemoral loads of a
    squat; its pressure is a paraboloid (peak 2 F / area), so its peak is about
    4/3 of Hertz's.
    """
    specimen = load_specimen(bundled_specimen_path("ps_tka"))
    pf = next(p for p in specimen.contact_pairs if p.name == "patellofemoral")
    button = specimen.components[pf.slave].mesh.copy()
    apex_x = float(button.vertices[:, 0].min())
    rim_radius = 0.5 * float(np.ptp(button.vertices[:, 1]))
    dome = float(np.ptp(button.vertices[:, 0])) - 1e-3  # the dome above its 1 mm rim
    radius = (rim_radius ** 2 + dome ** 2) / (2 * dome)
    flat = trimesh.creation.box(extents=[0.02, 0.06, 0.06])
    flat.apply_translation([apex_x - 0.01, 0.0, 0.012])  # rigid flat, face on x = apex
    law = pf.law
    pair = contact.ContactPairGeometry(
        name="pf", compartment="patellofemoral", master_body="femur", master_mesh=flat, slave_body="tibia",
        slave_mesh=button, law=law.kind, elastic_modulus_pa=law.elastic_modulus_pa,
        poissons_ratio=law.poissons_ratio, thickness_m=law.thickness_m, friction_coefficient=0.0,
        slave_region=pf.slave_region)
    model = contact.build_contact_model_from_meshes([pair], grid_spacing_m=2.5e-4, band_m=1.5e-3,
                                                    sample_edge_m=2.5e-4, cache_dir=cache_dir)

    def press(depth_m):
        R, p, v, w = _state((depth_m, 0.0, 0.0))
        force, _, stats = contact.contact_wrenches(model, R, p, v, w)
        return -force[FEMUR, 0], stats

    lo, hi = 0.0, 1e-3
    for _ in range(40):  # bisect for the depth that carries force_n
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if press(mid)[0] < force_n else (lo, mid)
    carried, stats = press(0.5 * (lo + hi))
    assert carried == pytest.approx(force_n, rel=1e-3)
    e_star = law.elastic_modulus_pa / (1 - law.poissons_ratio ** 2)
    a_hertz = (3 * force_n * radius / (4 * e_star)) ** (1 / 3)
    area_hertz = np.pi * a_hertz ** 2
    assert stats.area_m2[0] == pytest.approx(area_hertz, rel=0.15)
    assert stats.peak_pressure_pa[0] == pytest.approx(4 / 3 * 1.5 * force_n / area_hertz, rel=0.2)


def test_kernel_is_callable_from_a_jitted_solver_step(sphere_plane):
    from numba import njit

    @njit
    def step(kernel_args, R, p, v, w, force, moment, stats):
        force[:] = 0.0
        moment[:] = 0.0
        contact.contact_kernel(*kernel_args, R, p, v, w, force, moment, stats)

    R, p, v, w = _state((0.0, 0.0, -1e-4))
    force = np.zeros((N, 3))
    moment = np.zeros((N, 3))
    stats = np.zeros((sphere_plane.n_pairs, contact.N_STATS))
    step(sphere_plane.kernel_args, R, p, v, w, force, moment, stats)
    expected_force, expected_moment, expected_stats = contact.contact_wrenches(sphere_plane, R, p, v, w)
    np.testing.assert_array_equal(force, expected_force)
    np.testing.assert_array_equal(moment, expected_moment)
    np.testing.assert_array_equal(stats, expected_stats.table)
