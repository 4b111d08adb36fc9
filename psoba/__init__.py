"""Planning police-drone paths over terrain: scenes, cost, optimisers, B-spline smoothing.

Implements J. Xue, Z. Tan, N. Dai, G. Lei, C. He, "Particle Swarm Optimization Bat Algorithm Path
Automatically Planning Research for Police Drones in Hilly Cities", Journal of Systems Science and
Information 12(1):125–144, 2024 (doi 10.21078/JSSI-2023-0055). Imports nothing from flightsim or
validation.
"""

from .errors import DemError, InputError, SceneError
from .scene import Scene, load_scene
from .terrain import Terrain

__all__ = ["DemError", "InputError", "Scene", "SceneError", "Terrain", "load_scene"]
