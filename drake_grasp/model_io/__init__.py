"""Model files: what they say and where they are.

* :mod:`~drake_grasp.model_io.facts`: the facts of a model file as plain data
  (:class:`~drake_grasp.model_io.facts.ModelFacts`), the checks every number read passes, and
  what follows from them (bounding points of a geometry, a link's one friction coefficient);
* :mod:`~drake_grasp.model_io.sdf` and :mod:`~drake_grasp.model_io.urdf`: the two readers
  (:func:`~drake_grasp.model_io.sdf.read_sdf` reads either, once per file);
* :mod:`~drake_grasp.model_io.packages`: ``package://`` resolution (``drake_grasp``'s models,
  Drake's ``drake_models`` from ``DRAKE_MODELS_PATH`` or Drake's ``PackageMap``) and
  :func:`~drake_grasp.model_io.packages.configure_parser`, the one place a Drake ``Parser`` is
  given the same packages.

Nothing here imports the simulation or the pipeline: objects and hands read their facts here.
"""
