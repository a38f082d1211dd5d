"""Movers: how the moving things of a world move, as pure maths (NumPy, no MuJoCo).

- :mod:`apf_mj.movers.spec`: one mover's motion as a world file stores it, parsed and written.
- :mod:`apf_mj.movers.paths`: scripted motion, a function of time: waypoints with speeds
  (looping or back and forth) and smooth closed curves (DynaBARN-like).
- :mod:`apf_mj.movers.social`: pedestrians by a vectorised social force (Helbing and Molnar).
- :mod:`apf_mj.movers.crowd`: every mover of a world together, advanced one period at a time.

The simulation side (mocap bodies, contacts, scoring) is :mod:`apf_mj.sim.moving`.
"""
