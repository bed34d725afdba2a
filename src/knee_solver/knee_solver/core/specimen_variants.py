"""Specimen variants written as specimen directories: the "as tested" cadaver stand-in.

A synthetic experiment needs a knee that differs from the model the way a
cadaver differs from its literature-based model: the same geometry with
perturbed ligament properties. ``write_perturbed_specimen`` copies a specimen
directory and draws, per ligament bundle entry, a reference strain offset
(normal, SD ``strain_sd``) and a relative stiffness change (lognormal with
log-SD ``stiffness_log_sd``) from a seeded generator, and records the draws in
the new ``specimen.yaml``'s description. The result loads like any specimen.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import yaml


def write_perturbed_specimen(source_dir: str | Path, out_dir: str | Path, *, seed: int,
                             strain_sd: float = 0.01, stiffness_log_sd: float = 0.15,
                             name_suffix: str = "_as_tested") -> Path:
    """Copy ``source_dir`` to ``out_dir`` with perturbed ligament properties.

    Parameters
    ----------
    source_dir, out_dir : path
        Specimen directory to copy, and where to write the variant (replaced).
    seed : int
        Seed of the draws (the variant is a function of source and seed).
    strain_sd : float
        SD of the additive change of ``reference_strain`` (1). Entries given by
        ``slack_length`` get the equivalent relative change of slack length.
    stiffness_log_sd : float
        SD of the log of the factor applied to ``linear_stiffness``.

    Returns
    -------
    pathlib.Path
        ``out_dir``.
    """
    if strain_sd < 0 or stiffness_log_sd < 0:
        raise ValueError("strain_sd and stiffness_log_sd must be >= 0")
    source_dir, out_dir = Path(source_dir), Path(out_dir)
    document = yaml.safe_load((source_dir / "specimen.yaml").read_text())
    rng = np.random.default_rng(seed)
    draws = []
    for lig in document.get("ligaments") or []:
        d_strain = float(rng.normal(0.0, strain_sd))
        factor = float(np.exp(rng.normal(0.0, stiffness_log_sd)))
        lig["linear_stiffness"] = round(float(lig["linear_stiffness"]) * factor, 6)
        if "reference_strain" in lig:
            lig["reference_strain"] = round(float(lig["reference_strain"]) + d_strain, 6)
        else:
            lig["slack_length"] = round(float(lig["slack_length"]) / (1.0 + d_strain), 9)
        draws.append(f"{lig['name']}: strain {d_strain:+.4f}, stiffness x{factor:.3f}")
    document["name"] = f"{document['name']}{name_suffix}"
    document["description"] = (f"{document.get('description', '')} Synthetic 'as tested' variant of "
                               f"{source_dir.name} (seed {seed}; strain SD {strain_sd}, stiffness log-SD "
                               f"{stiffness_log_sd}): " + "; ".join(draws))
    if out_dir.exists():
        shutil.rmtree(out_dir)
    shutil.copytree(source_dir, out_dir, ignore=shutil.ignore_patterns("specimen.yaml", "__pycache__"))
    (out_dir / "specimen.yaml").write_text(
        "# Written by knee_solver.core.specimen_variants.write_perturbed_specimen\n"
        + yaml.safe_dump(document, sort_keys=False, width=120))
    return out_dir


def main(argv=None) -> int:
    import argparse
    from .specimen import bundled_specimen_path
    parser = argparse.ArgumentParser(prog="python -m knee_solver.core.specimen_variants",
                                     description="Write an 'as tested' variant of a specimen")
    parser.add_argument("specimen", help="bundled name or directory")
    parser.add_argument("out", help="output directory")
    parser.add_argument("--seed", type=int, required=True)
    parser.add_argument("--strain-sd", type=float, default=0.01)
    parser.add_argument("--stiffness-log-sd", type=float, default=0.15)
    args = parser.parse_args(argv)
    source = Path(args.specimen) if Path(args.specimen).is_dir() else bundled_specimen_path(args.specimen)
    print(write_perturbed_specimen(source, args.out, seed=args.seed, strain_sd=args.strain_sd,
                                   stiffness_log_sd=args.stiffness_log_sd))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
