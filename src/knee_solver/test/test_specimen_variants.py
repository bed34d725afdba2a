import numpy as np

from knee_solver.core.specimen import bundled_specimen_path, load_specimen
from knee_solver.core.specimen_variants import write_perturbed_specimen


def test_as_tested_variant_loads_differs_in_ligaments_only_and_is_a_function_of_the_seed(tmp_path):
    source = bundled_specimen_path("ps_tka")
    a = load_specimen(write_perturbed_specimen(source, tmp_path / "a", seed=3))
    b = load_specimen(write_perturbed_specimen(source, tmp_path / "b", seed=3))
    c = load_specimen(write_perturbed_specimen(source, tmp_path / "c", seed=4))
    base = load_specimen(source)
    assert a.name == "ps_tka_as_tested"
    ka = [l.linear_stiffness_n_per_strain for l in a.ligaments]
    assert ka == [l.linear_stiffness_n_per_strain for l in b.ligaments]
    assert ka != [l.linear_stiffness_n_per_strain for l in c.ligaments]
    assert ka != [l.linear_stiffness_n_per_strain for l in base.ligaments]
    for la, l0 in zip(a.ligaments, base.ligaments):
        assert np.array_equal(la.origin_m, l0.origin_m) and la.name == l0.name
    assert np.array_equal(a.bodies["femur"].mesh.vertices, base.bodies["femur"].mesh.vertices)
