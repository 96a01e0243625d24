"""Files a user writes or reads, and the config engine.

- :mod:`~vivjax._io.schema`: the config engine (schemas, validation that reports every
  problem, safe TOML/YAML loading, generated reference tables) used by every config.
- :mod:`~vivjax._io.config`: the model config (the :class:`~vivjax._io.config.Config` type,
  validation, loading, TOML writing), re-exporting its parts: the schema's tables
  (:mod:`~vivjax._io.model_schema`), the rules between keys and the warnings
  (:mod:`~vivjax._io.model_checks`) and the solver keys every config shares
  (:mod:`~vivjax._io.solver_keys`).
- :mod:`~vivjax._io.build`: a validated config to a :class:`vivjax._model.Model` and its run
  settings, from the section per segment (:mod:`~vivjax._io.build_sections`), the
  environment and end motions (:mod:`~vivjax._io.build_environment`), the hydrodynamics and
  lift models (:mod:`~vivjax._io.build_hydrodynamics`) and the files a config names
  (:mod:`~vivjax._io.inputs`).
- :mod:`~vivjax._io.tables`: coefficient table files (HDF5, CSV).
- :mod:`~vivjax._io.records` and :mod:`~vivjax._io.record_csv`: towing-tank records,
  :mod:`~vivjax._io.records` re-exporting its parts: the format's rules and attribute schemas
  (:mod:`~vivjax._io.record_rules`), the types (:mod:`~vivjax._io.record_types`), the
  in-memory file tree (:mod:`~vivjax._io.record_tree`) and its validator
  (:mod:`~vivjax._io.record_checks`);
  :mod:`~vivjax._io.record_import`: a tank's own CSV export (``vivjax record import``),
  re-exporting its parts: the metadata schema and its rules
  (:mod:`~vivjax._io.record_import_schema`), the CSV reader (:mod:`~vivjax._io.tank_csv`),
  the processing steps (:mod:`~vivjax._io.tank_signals`) and the record's layout and
  provenance values (:mod:`~vivjax._io.tank_record`).
- :mod:`~vivjax._io.scatter`: wave scatter diagrams.
- :mod:`~vivjax._io.results_file`: HDF5 result files, written; :mod:`~vivjax._io.results`:
  result files read (:func:`~vivjax._io.results.read_result`); :mod:`~vivjax._io.files`:
  atomic writes, output checks, locks and input digests.

Imports :mod:`vivjax._model` and :mod:`vivjax._physics` (to build models); never solvers,
post or calibration. Importing this package imports none of its modules.
"""
