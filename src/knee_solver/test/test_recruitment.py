"""Cruciate fibres recruited along the passive path: the format field, the slack lengths it
gives, and the bundled natural knee's lengths as the fixed point of their derivation."""

from __future__ import annotations

import numpy as np
import pytest

from knee_solver.core import generate_specimens as gen
from knee_solver.core import ligament as lg
from knee_solver.core import recruitment
from knee_solver.core.specimen import bundled_specimen_path, load_specimen


@pytest.fixture(scope="module")
def natural():
    return load_specimen(bundled_specimen_path("natural"))


def test_reference_strain_holds_at_the_recruitment_lengths_not_at_the_reference_pose():
    origin = np.array([[0.0, 0.0, 0.0], [0.0, 0.01, 0.0]])
    insertion = np.array([[0.0, 0.0, -0.03], [0.0, 0.01, -0.04]])
    common = dict(name="b", origin_body="femur", origin_m=origin, insertion_body="tibia", insertion_m=insertion,
                  linear_stiffness_n_per_strain=1000.0, reference_strain=-0.05)
    plain = lg.build_ligament_model_from_bundles([lg.BundleSpec(**common)])
    recruited = lg.build_ligament_model_from_bundles([lg.BundleSpec(**common,
                                                                    recruitment_length_m=np.array([0.036, 0.041]))])
    np.testing.assert_allclose(plain.fibre_slack_length_m, np.array([0.03, 0.04]) / 0.95, rtol=1e-12)
    np.testing.assert_allclose(recruited.fibre_slack_length_m, np.array([0.036, 0.041]) / 0.95, rtol=1e-12)


def test_bundled_natural_cruciates_carry_the_generators_recruitment_lengths(natural):
    for name, lengths_mm in gen.NATURAL_CRUCIATE_RECRUITMENT_MM.items():
        lig = natural.ligament(name)
        assert lig.recruitment_length_m is not None and lig.reference_strain is not None
        np.testing.assert_allclose(lig.recruitment_length_m * 1e3, lengths_mm, atol=1e-6)


@pytest.mark.slow
def test_recruitment_lengths_are_the_fixed_point_of_the_passive_path(natural):
    """Re-derived on the bundled knee, the lengths come back (one iteration, within 0.01 mm)."""
    lengths, iterations = recruitment.recruitment_lengths(natural, list(gen.NATURAL_CRUCIATE_RECRUITMENT_MM))
    assert iterations == 1
    for name, lengths_mm in gen.NATURAL_CRUCIATE_RECRUITMENT_MM.items():
        np.testing.assert_allclose(lengths[name] * 1e3, lengths_mm, atol=0.01)


@pytest.mark.slow
def test_no_cruciate_fibre_is_beyond_its_bundles_reference_strain_on_the_passive_path(natural):
    names, lengths, converged = recruitment.passive_fibre_lengths(natural)
    assert converged.all()
    for name in gen.NATURAL_CRUCIATE_RECRUITMENT_MM:
        lig = natural.ligament(name)
        cols = [i for i, n in enumerate(names) if n.startswith(name + "[")]
        slack = lig.recruitment_length_m / (1.0 + lig.reference_strain)
        strain = lengths[:, cols] / slack - 1.0
        # 5e-4: the fixed point's 0.01 mm tolerance over a 25-60 mm fibre
        assert strain.max() <= lig.reference_strain + 5e-4, (name, strain.max())
