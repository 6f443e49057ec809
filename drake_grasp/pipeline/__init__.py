"""The batch job of ``drake-grasp run``: its typed configuration, one grasp's stages, the run with
its executors and reports, and the thesis tables of ``drake-grasp demo`` (docs/pipeline.md)."""

from drake_grasp._lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(
    __name__,
    {
        "config": ["PipelineConfig"],
        "run": ["run_pipeline"],
        "stages": ["process_grasp"],
        "demo": ["demo_tables"],
    },
)
