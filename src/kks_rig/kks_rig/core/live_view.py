"""Geometry of the live view (RViz / Foxglove markers), without ROS.

Ligaments are drawn as straight fibre lines between their attachments, in the
world frame, coloured by strain: slack fibres grey, then blue through green
to red at ``strain_full_scale`` (default 0.08, beyond the toe region where
ligament damage begins to be reported). Contact is drawn at the centre of
pressure, sized by force.
"""

from __future__ import annotations

import numpy as np

SLACK_GREY = (0.55, 0.55, 0.55)


def strain_colour(strain: float, *, strain_full_scale: float = 0.08) -> tuple[float, float, float]:
    """RGB in [0, 1] for a fibre strain (1): grey when slack, blue -> green -> red as it stretches."""
    if not np.isfinite(strain) or strain <= 0.0:
        return SLACK_GREY
    x = min(strain / strain_full_scale, 1.0)
    if x < 0.5:
        return (0.0, 2.0 * x, 1.0 - 2.0 * x)
    return (2.0 * (x - 0.5), 1.0 - 2.0 * (x - 0.5), 0.0)


def fibre_segments_world(T_world_origin_body: np.ndarray, origin_m: np.ndarray,
                         T_world_insertion_body: np.ndarray, insertion_m: np.ndarray) -> np.ndarray:
    """Fibre end points in the world frame.

    Parameters
    ----------
    T_world_origin_body, T_world_insertion_body : (4, 4) float64
    origin_m, insertion_m : (n_fibres, 3) float64, m, body frames

    Returns
    -------
    (n_fibres, 2, 3) float64, m: origin and insertion of each fibre.
    """
    a = origin_m @ T_world_origin_body[:3, :3].T + T_world_origin_body[:3, 3]
    b = insertion_m @ T_world_insertion_body[:3, :3].T + T_world_insertion_body[:3, 3]
    return np.stack([a, b], axis=1)


def contact_marker_scale_m(force_n: float, *, newton_per_mm3: float = 50.0) -> float:
    """Diameter of the centre-of-pressure sphere: volume proportional to force (m)."""
    return 1e-3 * float(np.cbrt(max(force_n, 0.0) / newton_per_mm3)) + 1e-3
