"""Loading, validation and API of specimens (core/specimen.py)."""

from __future__ import annotations

import copy
import pathlib
import shutil

import numpy as np
import pytest
import trimesh
import yaml

from knee_solver.core.geometry.stl import write_stl
from knee_solver.core.specimen import (ATTACHMENT_MAX_DEPTH_M, ContactLaw, SpecimenError,
                                       bundled_specimen_path, fibre_offsets, load_specimen,
                                       slave_face_mask, body_mass_properties)

BUNDLED = ("ps_tka", "cr_tka", "natural", "ps_tka_anatomic")


@pytest.fixture(scope="module")
def ps_tka():
    return load_specimen(bundled_specimen_path("ps_tka"))


@pytest.mark.parametrize("name", BUNDLED)
def test_bundled_specimen_loads_with_watertight_masters(name):
    spec = load_specimen(bundled_specimen_path(name))
    assert spec.name == name and spec.side == "right"
    assert set(spec.bodies) == {"femur", "tibia", "patella"}
    for pair in spec.contact_pairs:
        master_body, master = spec.surface(pair.master)
        slave_body, slave = spec.surface(pair.slave)
        assert master.is_watertight and master.is_winding_consistent
        assert master.volume > 0
        assert master_body == pair.master_body != pair.slave_body == slave_body
        assert slave_face_mask(slave, pair.slave_region).sum() > 50
    for component in spec.components.values():
        assert component.mesh.is_watertight, component.name
    for ligament in spec.ligaments:
        assert ligament.origin_m.shape == ligament.insertion_m.shape
        assert ligament.origin_m.shape[1] == 3 and ligament.origin_m.dtype == np.float64
        assert (ligament.reference_strain is None) != (ligament.slack_length_m is None)
        for wrap in ligament.wrap:
            assert wrap in spec.wrapping_surfaces


def test_default_bundled_specimen_is_ps_tka():
    assert bundled_specimen_path() == bundled_specimen_path("ps_tka")
    assert (bundled_specimen_path() / "specimen.yaml").is_file()


def test_unknown_bundled_specimen_lists_known_names():
    with pytest.raises(FileNotFoundError, match="ps_tka"):
        bundled_specimen_path("no_such_knee")


def test_contact_law_foundation_modulus_matches_methods_formula():
    # METHODS sec. 4: K = E (1 - nu) / ((1 + nu)(1 - 2 nu)); UHMWPE 572 MPa, 0.45.
    law = ContactLaw("linear", 5.72e8, 0.45, 0.005)
    assert law.foundation_modulus_pa == pytest.approx(5.72e8 * 0.55 / (1.45 * 0.1), rel=1e-12)


def test_arrays_are_read_only(ps_tka):
    with pytest.raises(ValueError):
        ps_tka.ligaments[0].origin_m[0, 0] = 1.0
    with pytest.raises(TypeError):
        ps_tka.bodies["femur"].landmarks_m["x"] = np.zeros(3)


def test_surface_lookup(ps_tka):
    assert ps_tka.surface("femoral_component")[0] == "femur"
    assert ps_tka.surface("tibia")[0] == "tibia"
    with pytest.raises(KeyError):
        ps_tka.surface("meniscus")


def test_with_ligament_params_replaces_and_keeps_one_strain_definition(ps_tka):
    name = ps_tka.ligaments[0].name
    changed = ps_tka.with_ligament_params(**{name: {"slack_length_m": 0.05}})
    lig = changed.ligament(name)
    assert lig.slack_length_m == 0.05 and lig.reference_strain is None
    back = changed.with_ligament_params(**{name: {"reference_strain": 0.02,
                                                  "linear_stiffness_n_per_strain": 1234.0}})
    assert back.ligament(name).reference_strain == 0.02
    assert back.ligament(name).slack_length_m is None
    assert back.ligament(name).linear_stiffness_n_per_strain == 1234.0
    assert ps_tka.ligament(name).reference_strain is not None      # original untouched
    with pytest.raises(KeyError):
        ps_tka.with_ligament_params(nonexistent={"reference_strain": 0.0})
    with pytest.raises(ValueError, match="unknown field"):
        ps_tka.with_ligament_params(**{name: {"stiffness": 1.0}})
    with pytest.raises(ValueError, match="shape"):
        ps_tka.with_ligament_params(**{name: {"origin_m": np.zeros((2, 3))}})
    with pytest.raises(ValueError, match="linear_stiffness"):
        ps_tka.with_ligament_params(**{name: {"linear_stiffness_n_per_strain": -1.0}})


def test_body_mass_properties_adds_component_mass(ps_tka):
    mass, com, inertia = body_mass_properties(ps_tka, "femur")
    expected = ps_tka.bodies["femur"].mass_kg + ps_tka.components["femoral_component"].mass_kg
    assert mass == pytest.approx(expected)
    assert np.all(np.linalg.eigvalsh(inertia) > 0)
    # The component sits distal to the bone COM, so the combined COM moves down.
    assert com[2] < ps_tka.bodies["femur"].com_m[2]


# ---------------------------------------------------------------- fibres

def test_fibre_offsets_lie_on_a_circle_perpendicular_to_the_line():
    direction = np.array([0.2, -0.1, -1.0])
    offsets = fibre_offsets(direction, 5, 0.003)
    assert offsets.shape == (5, 3)
    np.testing.assert_allclose(np.linalg.norm(offsets, axis=1), 0.003, rtol=1e-12)
    np.testing.assert_allclose(offsets @ direction, 0.0, atol=1e-15)
    np.testing.assert_allclose(offsets.mean(axis=0), 0.0, atol=1e-15)
    np.testing.assert_array_equal(offsets, fibre_offsets(direction, 5, 0.003))
    np.testing.assert_array_equal(fibre_offsets(direction, 1, 0.003), np.zeros((1, 3)))


# ---------------------------------------------------------------- validation

@pytest.fixture
def broken(tmp_path):
    """Copy of the bundled ps_tka specimen plus a writer for modified YAML."""
    root = tmp_path / "ps_tka"
    shutil.copytree(bundled_specimen_path("ps_tka"), root)
    data = yaml.safe_load((root / "specimen.yaml").read_text())

    def write(mutate):
        changed = copy.deepcopy(data)
        mutate(changed, root)
        (root / "specimen.yaml").write_text(yaml.safe_dump(changed, sort_keys=False))
        return root

    return write


def _lig(data, name):
    return next(lig for lig in data["ligaments"] if lig["name"] == name)


def _pair(data, name):
    return next(p for p in data["contact_pairs"] if p["name"] == name)


def _open_mesh(root: pathlib.Path, name: str) -> str:
    mesh = trimesh.creation.icosphere(subdivisions=2, radius=0.02)
    write_stl(root / "meshes" / name, mesh.vertices, mesh.faces[:-3])
    return f"meshes/{name}"


def _set(path, value):
    def mutate(data, root):
        node = data
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value
    return mutate


CASES = [
    ("missing mesh file", _set(("bodies", "femur", "mesh"), "meshes/nope.stl"),
     "meshes/nope.stl", "bodies.femur.mesh", "not found"),
    ("unreadable mesh",
     lambda d, r: ((r / "meshes" / "bad.stl").write_bytes(b"solid x\nnot an stl at all"),
                   d["bodies"]["patella"].__setitem__("mesh", "meshes/bad.stl")),
     "meshes/bad.stl", "bodies.patella.mesh", "unreadable mesh"),
    ("non-watertight master",
     lambda d, r: d["components"]["femoral_component"].__setitem__(
         "mesh", _open_mesh(r, "open.stl")),
     "specimen.yaml", "contact_pairs[tf_medial].master", "not watertight"),
    ("negative stiffness", lambda d, r: _lig(d, "PFL").__setitem__("linear_stiffness", -5.0),
     "specimen.yaml", "ligaments[PFL].linear_stiffness", "must be > 0"),
    ("zero stiffness", lambda d, r: _lig(d, "PFL").__setitem__("linear_stiffness", 0),
     "specimen.yaml", "ligaments[PFL].linear_stiffness", "must be > 0"),
    ("zero mass", _set(("bodies", "tibia", "mass_kg"), 0.0),
     "specimen.yaml", "bodies.tibia.mass_kg", "must be > 0"),
    ("negative component mass", _set(("components", "tibial_insert", "mass_kg"), -0.1),
     "specimen.yaml", "components.tibial_insert.mass_kg", "must be > 0"),
    ("zero thickness", lambda d, r: _pair(d, "tf_lateral")["law"].__setitem__("thickness", 0.0),
     "specimen.yaml", "contact_pairs[tf_lateral].law.thickness", "must be > 0"),
    ("negative modulus",
     lambda d, r: _pair(d, "patellofemoral")["law"].__setitem__("elastic_modulus", -1e6),
     "specimen.yaml", "contact_pairs[patellofemoral].law.elastic_modulus", "must be > 0"),
    ("material modulus", _set(("components", "femoral_component", "material",
                               "elastic_modulus"), 0.0),
     "specimen.yaml", "components.femoral_component.material.elastic_modulus", "must be > 0"),
    ("Poisson 0.5", lambda d, r: _pair(d, "tf_medial")["law"].__setitem__("poissons_ratio", 0.5),
     "specimen.yaml", "contact_pairs[tf_medial].law.poissons_ratio", "(0.0, 0.5)"),
    ("Poisson 0", _set(("components", "tibial_insert", "material", "poissons_ratio"), 0.0),
     "specimen.yaml", "components.tibial_insert.material.poissons_ratio", "(0.0, 0.5)"),
    ("unknown units", _set(("units", "length"), "mm"),
     "specimen.yaml", "units", "unknown units"),
    ("unknown ligament body", lambda d, r: _lig(d, "PFL")["insertion"].__setitem__("body",
                                                                                  "fibula"),
     "specimen.yaml", "ligaments[PFL].insertion.body", "must be one of"),
    ("unknown contact surface", lambda d, r: _pair(d, "tf_medial").__setitem__("slave",
                                                                               "tibial_insrt"),
     "specimen.yaml", "contact_pairs[tf_medial].slave", "unknown surface 'tibial_insrt'"),
    ("unknown wrap", lambda d, r: _lig(d, "PT").__setitem__("wrap", ["femur_trochleaa"]),
     "specimen.yaml", "ligaments[PT].wrap", "unknown wrapping surface 'femur_trochleaa'"),
    ("both strain definitions", lambda d, r: _lig(d, "PFL").__setitem__("slack_length", 0.04),
     "specimen.yaml", "ligaments[PFL].reference_strain", "both given"),
    ("neither strain definition", lambda d, r: _lig(d, "PFL").pop("reference_strain"),
     "specimen.yaml", "ligaments[PFL].reference_strain", "neither given"),
    ("attachment inside bone",
     lambda d, r: _lig(d, "PFL")["origin"].__setitem__("point_m", [0.0, 0.0, 0.1]),
     "specimen.yaml", "ligaments[PFL].origin", "inside the femur bone mesh"),
    ("ligament key typo", lambda d, r: _lig(d, "PFL").__setitem__(
        "linear_stifness", _lig(d, "PFL")["linear_stiffness"]),
     "specimen.yaml", "ligaments[PFL].linear_stifness", "unknown key 'linear_stifness'"),
    ("top-level key typo", lambda d, r: d.__setitem__("wrapping_surface", []),
     "specimen.yaml", "<top>.wrapping_surface", "unknown key"),
    ("law key typo", lambda d, r: _pair(d, "tf_medial")["law"].__setitem__("thicknes", 0.005),
     "specimen.yaml", "contact_pairs[tf_medial].law.thicknes", "unknown key"),
    ("slave region key typo", lambda d, r: _pair(d, "tf_medial")["slave_region"].__setitem__(
        "normal_z_minimum", 0.3),
     "specimen.yaml", "contact_pairs[tf_medial].slave_region.normal_z_minimum", "unknown key"),
    ("empty slave region", lambda d, r: _pair(d, "tf_medial")["slave_region"].__setitem__(
        "z_min_m", 1.0),
     "specimen.yaml", "contact_pairs[tf_medial].slave_region", "selects no slave faces"),
    ("wrong format", _set(("format",), "kneesim-specimen/0"),
     "specimen.yaml", "format", "must be"),
    ("bad side", _set(("side",), "middle"), "specimen.yaml", "side", "must be one of"),
    ("missing landmark", lambda d, r: d["bodies"]["femur"]["landmarks_m"].pop("hip_centre"),
     "specimen.yaml", "bodies.femur.landmarks_m.hip_centre", "missing required landmark"),
    ("inertia not positive definite", _set(("bodies", "patella", "inertia_kg_m2"),
                                           [[1e-6, 0, 0], [0, -1e-6, 0], [0, 0, 1e-6]]),
     "specimen.yaml", "bodies.patella.inertia_kg_m2", "positive definite"),
    ("points_m rows", lambda d, r: _lig(d, "ALC")["origin"].__setitem__(
        "points_m", _lig(d, "ALC")["origin"]["points_m"][:2]),
     "specimen.yaml", "ligaments[ALC].origin.points_m", "has 2 rows but fibres is 3"),
    ("cylinder without axis", lambda d, r: next(
        w for w in d["wrapping_surfaces"] if w["name"] == "femur_trochlea").pop("axis"),
     "specimen.yaml", "wrapping_surfaces[femur_trochlea].axis", "required for a cylinder"),
    ("negative fixture offset", _set(("mounting", "femur_fixture_offset_m"), -0.2),
     "specimen.yaml", "mounting.femur_fixture_offset_m", "must be > 0"),
    ("patella mass in grams", _set(("bodies", "patella", "mass_kg"), 25.0e3),
     "specimen.yaml", "bodies.patella.mass_kg", "is not plausible for a bone's mass"),
    ("reference strain as a percentage", lambda d, r: _lig(d, "PFL").__setitem__("reference_strain", 50.0),
     "specimen.yaml", "ligaments[PFL].reference_strain", "is not plausible for a strain"),
    ("stiffness 1e12", lambda d, r: _lig(d, "PFL").__setitem__("linear_stiffness", 1.0e12),
     "specimen.yaml", "ligaments[PFL].linear_stiffness", "is not plausible for a ligament bundle's stiffness"),
    ("attachment in millimetres", lambda d, r: _lig(d, "PFL")["origin"].__setitem__(
        "point_m", [1e3 * x for x in _lig(d, "PFL")["origin"]["point_m"]]),
     "specimen.yaml", "ligaments[PFL].origin", "outside the femur bone mesh's bounding box"),
    ("recruitment lengths in millimetres", lambda d, r: _lig(d, "PFL").__setitem__("recruitment_lengths_m", [45.0]),
     "specimen.yaml", "ligaments[PFL].recruitment_lengths_m", "a knee ligament's length (millimetres?)"),
    ("recruitment lengths not one per fibre", lambda d, r: _lig(d, "PFL").__setitem__(
        "recruitment_lengths_m", [0.045, 0.046]),
     "specimen.yaml", "ligaments[PFL].recruitment_lengths_m", "must have shape (1,)"),
    ("recruitment lengths with a slack length", lambda d, r: (
        _lig(d, "PFL").__setitem__("slack_length", 0.04), _lig(d, "PFL").pop("reference_strain"),
        _lig(d, "PFL").__setitem__("recruitment_lengths_m", [0.045])),
     "specimen.yaml", "ligaments[PFL].recruitment_lengths_m", "needs reference_strain"),
    ("articular mesh off the component", lambda d, r: d["components"]["femoral_component"].__setitem__(
        "articular_mesh", _open_mesh(r, "elsewhere.stl")),
     "specimen.yaml", "components.femoral_component.articular_mesh",
     "are not faces of the component's mesh"),
]


@pytest.mark.parametrize("label, mutate, file, field, reason", CASES,
                         ids=[case[0] for case in CASES])
def test_validation_error_names_file_field_and_reason(broken, label, mutate, file, field, reason):
    root = broken(mutate)
    with pytest.raises(SpecimenError) as info:
        load_specimen(root)
    issues = info.value.issues
    matches = [i for i in issues if i.file == file and i.field == field and reason in i.reason]
    assert matches, f"{label}: expected ({file}, {field}, ...{reason}...) in\n{info.value}"
    assert f"{file}: {field}: " in str(info.value)


def test_all_problems_are_collected_in_one_error(broken):
    def mutate(data, root):
        data["units"]["force"] = "kN"
        _lig(data, "PFL")["linear_stiffness"] = -1.0
        _pair(data, "tf_medial")["law"]["poissons_ratio"] = 0.7
        data["bodies"]["tibia"]["mesh"] = "meshes/missing.stl"
    with pytest.raises(SpecimenError) as info:
        load_specimen(broken(mutate))
    fields = {issue.field for issue in info.value.issues}
    assert {"units", "ligaments[PFL].linear_stiffness",
            "contact_pairs[tf_medial].law.poissons_ratio", "bodies.tibia.mesh"} <= fields
    assert len(str(info.value).splitlines()) >= 5


def test_attachment_check_is_skipped_for_open_bone_mesh(broken):
    def mutate(data, root):
        data["bodies"]["femur"]["mesh"] = _open_mesh(root, "open_femur.stl")
        _lig(data, "PFL")["origin"]["point_m"] = [0.0, 0.0, 0.0]    # centre of the sphere
    spec = load_specimen(broken(mutate))
    np.testing.assert_array_equal(spec.ligament("PFL").origin_m, [[0.0, 0.0, 0.0]])


def test_attachment_within_tolerance_of_surface_is_accepted(broken):
    # A point 0.5 mm inside the bone (less than the 1 mm limit) is fine.
    spec = load_specimen(bundled_specimen_path("ps_tka"))
    mesh = spec.bodies["femur"].mesh
    point = np.array([0.0, 0.0, 0.1])
    closest = trimesh.triangles.closest_point(
        mesh.triangles, np.repeat(point[None], len(mesh.faces), 0))
    nearest = closest[np.argmin(np.linalg.norm(closest - point, axis=1))]
    inward = (point - nearest) / np.linalg.norm(point - nearest)
    shallow = nearest + 0.5 * ATTACHMENT_MAX_DEPTH_M * inward

    def mutate(data, root):
        _lig(data, "PFL")["origin"]["point_m"] = shallow.tolist()
    loaded = load_specimen(broken(mutate))
    np.testing.assert_allclose(loaded.ligament("PFL").origin_m[0], shallow)


def test_spread_fibres_from_single_point(broken):
    def mutate(data, root):
        lig = _lig(data, "ALC")
        lig["origin"] = {"body": "femur", "point_m": lig["origin"]["points_m"][0]}
        lig["insertion"] = {"body": "tibia", "point_m": lig["insertion"]["points_m"][0]}
        lig["spread_m"] = 0.0005
    spec = load_specimen(broken(mutate))
    lig = spec.ligament("ALC")
    assert lig.origin_m.shape == (3, 3)
    np.testing.assert_allclose(lig.origin_m - lig.origin_m.mean(0),
                               lig.insertion_m - lig.insertion_m.mean(0), atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(lig.origin_m - lig.origin_m.mean(0), axis=1),
                               0.0005, rtol=1e-9)


def test_missing_yaml_file_is_reported(tmp_path):
    with pytest.raises(SpecimenError, match="file not found"):
        load_specimen(tmp_path)


def test_articular_mesh_marks_a_subset_of_the_components_faces(broken):
    def mutate(data, root):
        mesh = trimesh.load_mesh(root / "meshes" / "femoral_component.stl")
        chosen = np.flatnonzero(mesh.face_normals[:, 2] < -0.5)      # the distal, downward faces
        write_stl(root / "meshes" / "femoral_articular.stl", mesh.vertices, mesh.faces[chosen[::-1]])
        data["components"]["femoral_component"]["articular_mesh"] = "meshes/femoral_articular.stl"
        mutate.chosen = chosen
    spec = load_specimen(broken(mutate))
    np.testing.assert_array_equal(spec.backed_faces("femoral_component"), mutate.chosen)
    assert spec.backed_faces("tibial_insert") is None and spec.backed_faces("femur") is None


def test_numbers_in_exponent_form_load_as_docs_write_them(broken):
    # "2.1e11" (YAML 1.2 float; PyYAML's 1.1 rules read it as a string) is the form
    # docs/specimen_format.md uses for a CoCr modulus.
    root = broken(lambda data, root: None)
    text = (root / "specimen.yaml").read_text()
    assert "elastic_modulus: 210000000000.0" in text
    (root / "specimen.yaml").write_text(text.replace("elastic_modulus: 210000000000.0", "elastic_modulus: 2.1e11"))
    spec = load_specimen(root)
    assert spec.components["femoral_component"].material["elastic_modulus"] == 2.1e11
