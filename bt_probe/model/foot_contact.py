"""How the robot's foot, a rigid sphere, meets the ground near an edge.

The URDF's foot is a sphere of radius FOOT_RADIUS. On flat ground it touches at the point
under its centre, so a foot stands on the region that holds that point. Within a radius of
an edge the sphere also reaches the ground across it once it has sunk by the edge drop
r - sqrt(r^2 - d^2) (d: from the centre to the edge): a foot on a soft patch beside the
panel leans on the panel's corner too, and the two share the load. Over a hole (a collapsed
patch, or past the platform's edge) the sphere stays on the corner only within EDGE_CATCH of
it; further in, it slides into the hole. PyBullet does this with the sphere itself; the
kinematic robot's contact model (`backends.kinematic_contact.ground`) uses these numbers.
"""

from __future__ import annotations

import math

from bt_probe.model.urdf import FOOT_RADIUS

#: How far over a hole (m, from its edge) a pushed foot still rests on the edge's corner.
#: Measured in PyBullet with the hexapod's sphere on wood, pushed down at the probe speed after
#: a styrofoam tile broke under it: held at 3 mm (28 N), in the hole at 5 mm. Friction alone
#: (mu 0.6: the normal may lean 31 degrees, r sin 31 deg = 7.7 mm) would hold it further in,
#: but the leg gives sideways.
EDGE_CATCH = 0.004


def edge_drop(distance: float, radius: float = FOOT_RADIUS) -> float:
    """How far (m) the sphere sinks below the surface before it touches ground whose edge is
    `distance` away horizontally from its centre: r - sqrt(r^2 - d^2); r at d >= r."""
    d = min(abs(distance), radius)
    return radius - math.sqrt(radius * radius - d * d)
