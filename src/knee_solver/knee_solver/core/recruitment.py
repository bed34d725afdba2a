"""Fibre recruitment lengths from the knee's passive flexion path.

A bundle's ``reference_strain`` says how taut its fibres are. Given at the reference pose
(full extension), it fixes every fibre's slack length there, and what the fibres do in
flexion follows from where they attach. For the natural knee's cruciates that gave fibres
20-36 % longer at 90 deg than their slack length with no load on the knee (plACL +36 %,
docs/validation/natural_laxity_corridors.md): the two cruciates pulled against each other
with over a kilonewton and locked the drawer. Intact cruciate fibres are recruited in turn
as the knee flexes and none is stretched beyond its in situ strain on the unloaded passive
path.

So a bundle may give, per fibre, the length at which the fibre has the bundle's
``reference_strain`` (``recruitment_lengths_m`` in the specimen format): here its longest
length along the passive path, the knee flexed from 0 to 90 deg under a small compression
with the other five degrees of freedom free (the corridor protocol's settle).
``reference_strain`` is then the strain of each fibre where it is longest unloaded, and the
bundle is as taut as it gets at the angle where each fibre is recruited.

The passive path depends on the fibres' own slack lengths once they are taut, so the
lengths are found by fixed-point iteration (:func:`recruitment_lengths`).

Run: ``python -m knee_solver.core.recruitment natural amACL plACL alPCL pmPCL``
prints the lengths (mm) for the specimen's current reference strains.
"""

from __future__ import annotations

import argparse
import math
import pathlib
import sys
from collections.abc import Sequence

import numpy as np

#: Passive path: flexion angles (deg), compression (N) and settle of the corridor protocol.
PASSIVE_ANGLES_DEG = (0.0, 15.0, 30.0, 45.0, 60.0, 75.0, 90.0)
PASSIVE_COMPRESSION_N = 50.0
#: Fixed-point iteration: stop when no fibre's recruitment length changes by more than this, m.
TOLERANCE_M = 1.0e-5
MAX_ITERATIONS = 12


def _passive_protocol(angles_deg: Sequence[float], compression_n: float):
    from .protocols import parse_protocol

    return parse_protocol({
        "format": "kneesim-laxity/1", "name": "passive_path", "flexion_deg": [float(a) for a in angles_deg],
        "compression_n": float(compression_n), "gravity": False,
        "settle": {"method": "newton", "approach_step_deg": 30.0, "stall_increments": 10000},
        "tests": [{"name": "ap_force", "load_kind": "ap_force", "flexion_deg": [float(a) for a in angles_deg],
                   "loads": [0.0]}]})


def passive_fibre_lengths(specimen, *, angles_deg: Sequence[float] = PASSIVE_ANGLES_DEG,
                          compression_n: float = PASSIVE_COMPRESSION_N):
    """Fibre path lengths along the unloaded passive flexion path.

    Returns
    -------
    fibre_names : tuple of str
    lengths_m : (n_angles, n_fibres) float64, m, wrapped path lengths as the model computes them
    converged : (n_angles,) bool
    """
    from . import protocols as pr

    protocol = _passive_protocol(angles_deg, compression_n)
    model = pr.build_laxity_model(specimen, protocol)
    lengths, converged = [], []
    names = None
    for angle in (math.radians(a) for a in angles_deg):
        result = pr.settle_unloaded(model, protocol, angle)
        out = model.outputs()["ligaments"]
        names = tuple(out["fibre_names"])
        lengths.append(np.asarray(out["length_m"], dtype=np.float64).copy())
        converged.append(bool(result.converged))
    return names, np.array(lengths), np.array(converged)


def _fibres_of(names: Sequence[str], ligament: str) -> list[int]:
    prefix = ligament + "["
    return [i for i, n in enumerate(names) if n == ligament or n.startswith(prefix)]


def recruitment_lengths(specimen, ligaments: Sequence[str], **path) -> tuple[dict[str, np.ndarray], int]:
    """Per fibre of each named ligament, its longest length along the passive path (fixed point).

    Returns ``({name: (n_fibres,) m}, iterations)``; the specimen's ligaments keep their
    ``reference_strain``, which then holds at these lengths.

    :raises ValueError: a name that is not a ligament with a reference strain, or no convergence.
    """
    by_name = {lig.name: lig for lig in specimen.ligaments}
    for name in ligaments:
        if name not in by_name:
            raise ValueError(f"specimen {specimen.name!r} has no ligament {name!r}")
        if by_name[name].reference_strain is None:
            raise ValueError(f"ligament {name}: defined by its slack length; recruitment needs a reference strain")
    current = {name: by_name[name].recruitment_length_m for name in ligaments}
    for iteration in range(1, MAX_ITERATIONS + 1):
        trial = specimen.with_ligament_params(**{n: {"recruitment_length_m": v} for n, v in current.items()
                                                 if v is not None})
        names, lengths, converged = passive_fibre_lengths(trial, **path)
        if not converged.all():
            bad = [a for a, c in zip(path.get("angles_deg", PASSIVE_ANGLES_DEG), converged) if not c]
            raise ValueError(f"passive path did not settle at {bad} deg")
        new = {n: lengths[:, _fibres_of(names, n)].max(axis=0) for n in ligaments}
        change = max(float(np.max(np.abs(new[n] - current[n]))) if current[n] is not None else math.inf
                     for n in ligaments)
        current = new
        if change <= TOLERANCE_M:
            return current, iteration
    raise ValueError(f"recruitment lengths did not converge in {MAX_ITERATIONS} iterations "
                     f"(last change {change * 1e3:.3f} mm)")


def main(argv: list[str] | None = None) -> int:
    from .specimen import SpecimenError, bundled_specimen_path, load_specimen

    parser = argparse.ArgumentParser(prog="python -m knee_solver.core.recruitment",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("specimen", help="bundled specimen name or directory")
    parser.add_argument("ligaments", nargs="+", help="ligament entries (e.g. amACL plACL alPCL pmPCL)")
    args = parser.parse_args(argv)
    try:
        given = pathlib.Path(args.specimen)
        spec = load_specimen(given.resolve() if given.is_dir() else bundled_specimen_path(args.specimen))
        lengths, iterations = recruitment_lengths(spec, args.ligaments)
    except (SpecimenError, ValueError, OSError) as exc:
        print(f"recruitment: {exc}", file=sys.stderr)
        return 2
    print(f"# {spec.name}: longest fibre lengths along the passive path 0-90 deg, "
          f"{PASSIVE_COMPRESSION_N:.0f} N compression ({iterations} iterations), mm")
    for name, values in lengths.items():
        print(f"{name}: [{', '.join(f'{v * 1e3:.3f}' for v in values)}]")
    return 0


if __name__ == "__main__":
    sys.exit(main())
