"""Shared test settings.

Hypothesis draws its examples from a fixed seed (``derandomize``) so that a green run on a
developer machine is the same run CI makes; property tests still search widely, and a new
example set comes with every change of a test's strategy. Set ``HYPOTHESIS_PROFILE=explore``
to draw fresh random examples locally.
"""

from __future__ import annotations

import os
from pathlib import Path

from hypothesis import settings

# Drake's model package offline: tests read the local copy named by DRAKE_MODELS_PATH, by
# default ../shared/drake_models next to the repository (never copied in); tests that need it
# skip where there is none (a clone without shared/ beside it).
_DRAKE_MODELS = Path(__file__).resolve().parents[2] / "shared" / "drake_models"
if "DRAKE_MODELS_PATH" not in os.environ and (_DRAKE_MODELS / "package.xml").is_file():
    os.environ["DRAKE_MODELS_PATH"] = str(_DRAKE_MODELS)

settings.register_profile("deterministic", derandomize=True, print_blob=True)
settings.register_profile("explore", derandomize=False, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "deterministic"))


import pytest  # noqa: E402


@pytest.fixture()
def drake_models_path() -> Path:
    """The offline drake_models folder (tests that need it skip without one)."""
    value = os.environ.get("DRAKE_MODELS_PATH")
    if not value:
        pytest.skip("no drake_models folder (set DRAKE_MODELS_PATH)")
    return Path(value).resolve()
