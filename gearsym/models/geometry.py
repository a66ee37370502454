"""Involute spur-gear geometry used to fill in model-file defaults."""

from __future__ import annotations

import math


def base_radius(teeth: int, module: float, pressure_angle_deg: float) -> float:
    """Base-circle radius ``r_b = (m z / 2) cos(alpha)`` [m]."""
    return 0.5 * module * teeth * math.cos(math.radians(pressure_angle_deg))


def involute_contact_ratio(
    teeth_a: int, teeth_b: int, module: float, pressure_angle_deg: float, addendum: float = 1.0
) -> float:
    """Transverse contact ratio of two standard external involute spur gears.

    ``eps = (sqrt(ra_tip^2 - ra_b^2) + sqrt(rb_tip^2 - rb_b^2) - a sin(alpha)) / (pi m cos(alpha))``
    with tip radii ``r + addendum*m`` and centre distance ``a = m (za + zb)/2``.

    Examples
    --------
    >>> round(involute_contact_ratio(45, 45, 0.002, 20.0), 3)
    1.736
    """
    alpha = math.radians(pressure_angle_deg)
    total = 0.0
    for z in (teeth_a, teeth_b):
        pitch = 0.5 * module * z
        tip = pitch + addendum * module
        base = pitch * math.cos(alpha)
        total += math.sqrt(tip**2 - base**2)
    centre = 0.5 * module * (teeth_a + teeth_b)
    return (total - centre * math.sin(alpha)) / (math.pi * module * math.cos(alpha))
