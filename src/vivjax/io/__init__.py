"""Files a user writes or reads, and the config engine.

- :mod:`~vivjax.io.schema`: the config engine (schemas, validation that reports every
  problem, safe TOML/YAML loading, generated reference tables) used by every config.
- :mod:`~vivjax.io.config`: the model config (the :class:`~vivjax.io.config.Config` type,
  validation, loading, TOML writing), re-exporting its parts: the schema's tables
  (:mod:`~vivjax.io.model_schema`), the rules between keys and the warnings
  (:mod:`~vivjax.io.model_checks`) and the solver keys every config shares
  (:mod:`~vivjax.io.solver_keys`).
- :mod:`~vivjax.io.build`: a validated config to a :class:`vivjax.model.Model` and its run
  settings, from the section per segment (:mod:`~vivjax.io.build_sections`), the
  environment and end motions (:mod:`~vivjax.io.build_environment`), the hydrodynamics and
  lift models (:mod:`~vivjax.io.build_hydrodynamics`) and the files a config names
  (:mod:`~vivjax.io.inputs`).
- :mod:`~vivjax.io.tables`: coefficient table files (HDF5, CSV).
- :mod:`~vivjax.io.records` and :mod:`~vivjax.io.record_csv`: towing-tank records,
  :mod:`~vivjax.io.records` re-exporting its parts: the format's rules and attribute schemas
  (:mod:`~vivjax.io.record_rules`), the types (:mod:`~vivjax.io.record_types`), the
  in-memory file tree (:mod:`~vivjax.io.record_tree`) and its validator
  (:mod:`~vivjax.io.record_checks`);
  :mod:`~vivjax.io.record_import`: a tank's own CSV export (``vivjax record import``),
  re-exporting its parts: the metadata schema and its rules
  (:mod:`~vivjax.io.record_import_schema`), the CSV reader (:mod:`~vivjax.io.tank_csv`),
  the processing steps (:mod:`~vivjax.io.tank_signals`) and the record's layout and
  provenance values (:mod:`~vivjax.io.tank_record`).
- :mod:`~vivjax.io.scatter`: wave scatter diagrams.
- :mod:`~vivjax.io.results_file`: HDF5 result files, written; :mod:`~vivjax.io.results`:
  result files read (:func:`~vivjax.io.results.read_result`); :mod:`~vivjax.io.files`:
  atomic writes, output checks, locks and input digests.

Imports :mod:`vivjax.model` and :mod:`vivjax.physics` (to build models); never solvers,
post or calibration. Importing this package imports none of its modules.
"""
