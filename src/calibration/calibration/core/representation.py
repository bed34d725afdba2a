"""Ligament representation as the laxity CLI and node take it, in one text field.

``own`` (each bundle's own), ``spring``, ``fibre_reinforced``, or ``NAME=REP,...`` naming
ligaments or bundles (``LCL=fibre_reinforced,sMCL=fibre_reinforced``: the calibration's
phase II model); ``knee_solver.core.ligament.resolve_representations`` applies it.
"""

from __future__ import annotations

REPRESENTATION_HELP = ("ligament representation: own (each bundle's own), spring, fibre_reinforced, or "
                       "NAME=REP,... for the ligaments or bundles named (e.g. LCL=fibre_reinforced,"
                       "sMCL=fibre_reinforced; the rest keep their own)")


def parse_representation_text(text: str, where: str) -> str | dict[str, str] | None:
    """A representation as the laxity CLI and node take it (``REPRESENTATION_HELP``).

    Returns None for ``own``, the name for ``spring`` or ``fibre_reinforced``, else
    ``{ligament or bundle: representation}`` (names are checked against the specimen
    when the model is built). :raises ValueError: naming ``where`` and the bad item.
    """
    text = str(text).strip()
    if text == "own":
        return None
    if text in ("spring", "fibre_reinforced"):
        return text
    out = {}
    for item in text.split(","):
        name, sep, rep = (s.strip() for s in item.partition("="))
        if not sep or not name:
            raise ValueError(f"{where}: {item.strip()!r} is not own, spring, fibre_reinforced or NAME=REP")
        if rep not in ("spring", "fibre_reinforced"):
            raise ValueError(f"{where}: {item.strip()!r}: {rep!r} not spring or fibre_reinforced")
        if name in out:
            raise ValueError(f"{where}: {name!r} named twice")
        out[name] = rep
    return out
