"""Flying planned paths: a vehicle (JSBSim's F450 or our m300class) under a controller (a
cascade), in wind, turbulence and over terrain.

    parts.py       the Vehicle and FlightController protocols; make_vehicle, default_controller
    sim.py         fly(vehicle, controller, reference, scene, …), fly_scene(scene, reference, …)
    exits.py       how a flight ends: ExitStatus and one test per exit
    log.py         FlightLog, written into preallocated arrays as it flies
    sensors.py     sensor profiles (ideal, standard, rtk, degraded): figures and data sheets
    sensor_models.py  the sensors' error processes, seeded
    ekf.py         the error-state EKF;  nav.py  sensors sampled, delayed fusion, the estimate
    nav_log.py     the log's 1σ and NEES, in batches;  so3.py  the filter's rotations
    vehicles.py    each vehicle as data (model, masses, pack, limits, its cascade's design)
    vehicle.py     a JSBSim quadcopter;  aircraft.py  its files read;  models/  our aircraft
    battery.py     the pack;  turbulence.py  low-altitude Dryden and the wind's profile
    controller.py  the cascade;  tuning.py  its identification and design per vehicle
    atmosphere.py  the air the controller assumes (ISA, offset to the air at the start)
    trajectory.py  curve → timed reference;  frames.py  every frame and unit conversion

May read a :class:`psoba.scene.Scene` (terrain, buildings) and ``psoba.geometry``, never a psoba
optimiser.
"""
