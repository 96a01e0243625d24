"""The physics of the riser: force terms, the flow around it, and the equations of motion.

- Force terms per segment or joint: :mod:`~vivjax._physics.structure` (axial and bending
  springs and dampers from a strain energy and a dissipation function, pressure),
  :mod:`~vivjax._physics.hydrodynamics` (Morison drag and added mass from the relative
  velocity at segment midpoints), :mod:`~vivjax._physics.lift` (vortex-induced lift and
  fluctuating drag models with their per-segment states),
  :mod:`~vivjax._physics.internal_flow` (a steady flow of contents), seabed contact and
  supports in :mod:`~vivjax._physics.dynamics`.
- The environment: :mod:`~vivjax._physics.current`, :mod:`~vivjax._physics.waves` (regular),
  :mod:`~vivjax._physics.irregular_waves` (spectra, random seas),
  :mod:`~vivjax._physics.motion` (prescribed end motion).
- Coefficients: :mod:`~vivjax._physics.coefficients` (constant and tabulated CD, CL, CM, St,
  CD'), :mod:`~vivjax._physics.interpolation` (their kernels),
  :mod:`~vivjax._physics.builtin_tables` (published tables).
- :mod:`~vivjax._physics.dynamics`: node forces, mass matrices
  (:mod:`~vivjax._physics.node_mass`) and the right-hand side; :mod:`~vivjax._physics.stencils`:
  node-to-segment sums.

Imports: the leaf modules (current, waves, irregular_waves, motion, lift, coefficients,
interpolation, stencils, node_mass) import nothing from vivjax but each other; the force terms and
dynamics import :mod:`vivjax._model`. Nothing here imports solvers, io, post or calibration.
Importing this package imports none of its modules.
"""
