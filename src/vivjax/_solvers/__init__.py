"""Solvers: time integration, statics and modes.

- :mod:`~vivjax._solvers.simulate`: ``solve_dynamics`` (one diffrax solve, jittable,
  vmappable, differentiable) and ``simulate`` (a long run in compiled chunks).
- :mod:`~vivjax._solvers.verlet` and :mod:`~vivjax._solvers.imex`: the constant-step
  solvers (velocity Verlet; IMEX Newmark with the axial springs implicit), and
  :mod:`~vivjax._solvers.fixed_step`, their lean loop with its reverse pass.
- :mod:`~vivjax._solvers.statics`: Newton from a catenary guess with load stepping.
- :mod:`~vivjax._solvers.modes`: natural frequencies and mode shapes about the statics.

Imports :mod:`vivjax._model` and :mod:`vivjax._physics`; never io, post or calibration.
Importing this package imports none of its modules.
"""
