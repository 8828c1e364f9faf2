"""Element shapes, one small class per YAML ``type``, each registered in :data:`SURFACE_TYPES`.

``quadric``: the paper's plane, sphere, cylinder and paraboloid (closed-form intersections);
``toroid``: the grazing-incidence torus (a quartic, solved by safeguarded Newton);
``conic``: ellipsoids, elliptic cylinders and paraboloids given as beamline people give them
(source distance p, image distance q, grazing angle); ``slit``: an opening that only blocks light.
A mirror's measured or generated height errors wrap any of them (:mod:`optics_twin.slope_errors`).
"""

from optics_twin.surfaces.base import SURFACE_TYPES, Surface, _dot, register
from optics_twin.surfaces.conic import Ellipsoid, EllipticCylinder, Paraboloidal
from optics_twin.surfaces.quadric import Cylinder, Paraboloid, Plane, Sphere
from optics_twin.surfaces.slit import Slit
from optics_twin.surfaces.toroid import Toroid

__all__ = [
    "SURFACE_TYPES",
    "Cylinder",
    "Ellipsoid",
    "EllipticCylinder",
    "Paraboloid",
    "Paraboloidal",
    "Plane",
    "Slit",
    "Sphere",
    "Surface",
    "Toroid",
    "_dot",
    "register",
]
