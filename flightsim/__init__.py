"""Flying planned paths: the JSBSim F450 under a cascaded controller, wind and terrain.

May read a :class:`psoba.scene.Scene` (the terrain under the vehicle), never a psoba optimiser.
"""
