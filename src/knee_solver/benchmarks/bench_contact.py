"""Contact benchmark: pair evaluations per second (numba vs NumPy) and SDF build cost.

Run: ``python src/knee_solver/benchmarks/bench_contact.py [--quick]``

Cases
-----
- The bundled ``ps_tka`` specimen, when present: SDF build of its femoral
  component at 0.5 and 0.25 mm, then every contact pair timed on its own
  at the reference pose, separated, touching, and with the femur pressed so
  the two tibiofemoral pairs carry 1000 N and 2500 N in total.
- Otherwise a generated TKA-sized stand-in: a 25 mm radius rigid condyle
  (master, 82k faces) in a 27 mm radius dish (slave, inner cap of a sphere,
  ~0.9 mm faces, 35 deg half-angle), UHMWPE 572 MPa / 0.45 / 6 mm, mu 0.04,
  and a femoral-sized (70 x 65 x 60 mm) ellipsoid for the SDF build.

Each timing is the best of a few repeats of many calls (wall clock, one
core; machine noise shows as spread between runs).
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import tempfile
import time

import numpy as np
import trimesh

from knee_solver.core import bodies, contact, sdf

FEMUR = bodies.BODY_INDEX["femur"]
TIBIA = bodies.BODY_INDEX["tibia"]


def _state(offset_m):
    n = bodies.N_BODIES
    R = np.tile(np.eye(3), (n, 1, 1))
    p = np.zeros((n, 3))
    p[FEMUR] = offset_m
    v = np.zeros((n, 3))
    v[TIBIA] = [0.005, 0.0, 0.0]  # 5 mm/s sliding, friction active
    return R, p, v, np.zeros((n, 3))


def _rate(call, *, min_time_s, repeats=3):
    """Best calls per second over ``repeats`` runs of at least ``min_time_s``."""
    call()
    best = 0.0
    for _ in range(repeats):
        count = 0
        start = time.perf_counter()
        while True:
            call()
            count += 1
            elapsed = time.perf_counter() - start
            if elapsed >= min_time_s:
                break
        best = max(best, count / elapsed)
    return best


def conforming_model(cache_dir, interpolation):
    condyle = trimesh.creation.icosphere(subdivisions=6, radius=0.025)
    condyle.apply_translation([0.0, 0.0, 0.025])
    dish = trimesh.creation.icosphere(subdivisions=5, radius=0.027)
    dish.invert()  # inner surface, normals toward the centre (toward the condyle)
    dish.apply_translation([0.0, 0.0, 0.027])
    pair = contact.ContactPairGeometry(
        name="tf_medial", compartment="medial", master_body="femur", master_mesh=condyle,
        slave_body="tibia", slave_mesh=dish, law="linear", elastic_modulus_pa=5.72e8,
        poissons_ratio=0.45, thickness_m=0.006, friction_coefficient=0.04,
        slave_region={"z_max_m": 0.027 * (1 - np.cos(np.radians(35.0)))},
    )
    return contact.build_contact_model_from_meshes([pair], cache_dir=cache_dir, interpolation=interpolation)


def _depth_for_load(model, load_n):
    lo, hi = 0.0, 1e-3
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        force = contact.contact_wrenches(model, *_state([0.0, 0.0, -mid]))[0]
        if -force[TIBIA, 2] < load_n:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _single_pair_models(specimen, cache_dir):
    """One ContactModel per specimen pair (cubic and linear), for per-pair timing."""

    class _OnePair:
        def __init__(self, pair):
            self.contact_pairs = (pair,)
            self.surface = specimen.surface

    return [
        (pair.name, {interp: contact.build_contact_model(_OnePair(pair), cache_dir=cache_dir, interpolation=interp)
                     for interp in ("cubic", "linear")})
        for pair in specimen.contact_pairs
    ]


def _kernel_rate(model, state, *, min_time_s):
    R, p, v, w = state
    force = np.zeros((bodies.N_BODIES, 3))
    moment = np.zeros((bodies.N_BODIES, 3))
    stats = np.zeros((model.n_pairs, contact.N_STATS))
    return _rate(lambda: contact.accumulate_contact_wrenches(model, R, p, v, w, force, moment, stats),
                 min_time_s=min_time_s, repeats=9)


def bench_pairs(models, poses, *, min_time_s):
    """Rows: (pair, pose, samples, in contact, normal N, cubic/s, linear/s, numpy/s)."""
    rows = []
    for pose_label, offset in poses:
        state = _state(offset)
        for name, by_interp in models:
            cubic = by_interp["cubic"]
            _, _, stats = contact.contact_wrenches(cubic, *state)
            reference = _rate(lambda: contact.contact_wrenches_reference(cubic, *state, distance="grid"),
                              min_time_s=min_time_s, repeats=1)
            rows.append((
                name, pose_label, cubic.n_samples, int(stats.n_samples_in_contact[0]),
                float(stats.normal_force_n[0]), float(stats.area_m2[0] * 1e6),
                _kernel_rate(cubic, state, min_time_s=min_time_s),
                _kernel_rate(by_interp["linear"], state, min_time_s=min_time_s), reference,
            ))
    return rows


def print_pair_rows(rows):
    header = (f"{'pair':<15} {'pose':<18} {'samples':>7} {'in_cont':>7} {'N [N]':>8} {'area mm2':>8} "
              f"{'numba cubic /s':>15} {'numba linear /s':>16} {'numpy ref /s':>13} {'cubic/numpy':>11}")
    print(header)
    print("-" * len(header))
    for name, pose, samples, in_contact, normal, area, cubic, linear, ref in rows:
        print(f"{name:<15} {pose:<18} {samples:>7d} {in_contact:>7d} {normal:>8.1f} {area:>8.1f} "
              f"{cubic:>15,.0f} {linear:>16,.0f} {ref:>13,.1f} {cubic / ref:>11,.0f}")


def _depth_for_total_load(model, load_n, pairs):
    """Femur z offset pressing the named pairs to ``load_n`` in total (bisection)."""
    rows = [model.pair_names.index(name) for name in pairs]
    lo, hi = 0.0, 1e-3
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        _, _, stats = contact.contact_wrenches(model, *_state([0.0, 0.0, -mid]))
        if stats.normal_force_n[rows].sum() < load_n:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def bench_sdf_build(mesh, label, spacings, cache_dir):
    print(f"{'spacing mm':>10} {'grid nodes':>18} {'memory MB':>10} {'cold s':>8} {'cached s':>9}")
    for spacing in spacings:
        start = time.perf_counter()
        cold = sdf.build_sdf_grid(mesh, spacing_m=spacing, cache_dir=cache_dir)
        cold_s = time.perf_counter() - start
        start = time.perf_counter()
        warm = sdf.build_sdf_grid(mesh, spacing_m=spacing, cache_dir=cache_dir)
        warm_s = time.perf_counter() - start
        assert warm.from_cache and not cold.from_cache
        print(f"{spacing * 1e3:>10.2f} {'x'.join(map(str, cold.shape)):>18} {cold.nbytes / 1e6:>10.1f} "
              f"{cold_s:>8.2f} {warm_s:>9.3f}")
    extent = np.ptp(np.asarray(mesh.bounds), axis=0) * 1e3
    print(f"({label}: {len(mesh.faces)} faces, {extent[0]:.0f} x {extent[1]:.0f} x {extent[2]:.0f} mm, "
          f"band 3 mm; cold = built + written, cached = read back)")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="shorter timings")
    args = parser.parse_args(argv)
    min_time_s = 0.05 if args.quick else 0.2
    try:
        from knee_solver.core.specimen import bundled_specimen_path, load_specimen

        specimen = load_specimen(bundled_specimen_path("ps_tka"))
    except (ImportError, FileNotFoundError) as error:
        print(f"(bundled ps_tka specimen not available: {error}; using generated cases)")
        specimen = None
    with tempfile.TemporaryDirectory() as tmp:
        cache_dir = pathlib.Path(tmp)
        print("== SDF build ==")
        if specimen is not None:
            _, femoral = specimen.surface("femoral_component")
            bench_sdf_build(femoral, "ps_tka femoral_component", (5e-4, 2.5e-4), cache_dir)
        else:
            femoral = trimesh.creation.icosphere(subdivisions=6, radius=1.0)
            femoral.apply_scale([0.035, 0.0325, 0.030])
            bench_sdf_build(femoral, "femoral-sized ellipsoid", (5e-4,), cache_dir)
        print()
        print("== contact evaluations per second, one core, one pair per model ==")
        if specimen is not None:
            full = contact.build_contact_model(specimen, cache_dir=cache_dir)
            print(f"ps_tka: {full.n_pairs} pairs, {full.n_samples} samples, {len(full.grids)} grid(s), "
                  f"kernel arrays {full.nbytes / 1e6:.1f} MB")
            tf = [name for name in full.pair_names if name.startswith("tf_")]
            poses = [("separated 5 mm", [0.0, 0.0, 5e-3]), ("touching", [0.0, 0.0, 0.0])]
            for load in (1000.0, 2500.0):
                depth = _depth_for_total_load(full, load, tf)
                poses.append((f"TF {load:.0f} N ({depth * 1e6:.0f} um)", [0.0, 0.0, -depth]))
            models = _single_pair_models(specimen, cache_dir)
        else:
            models = [("conforming", {interp: conforming_model(cache_dir, interp) for interp in ("cubic", "linear")})]
            cubic = models[0][1]["cubic"]
            poses = [("separated 5 mm", [0.0, 0.0, 5e-3]), ("touching", [0.0, 0.0, 0.0])]
            for load in (300.0, 1000.0):
                poses.append((f"~{load:.0f} N", [0.0, 0.0, -_depth_for_load(cubic, load)]))
        print_pair_rows(bench_pairs(models, poses, min_time_s=min_time_s))
        print("(pair-evaluations per second = kernel calls per second on a one-pair model, best of 9;")
        print(" the tibia slides at 5 mm/s so friction is evaluated; numpy ref = same computation, same grid)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
