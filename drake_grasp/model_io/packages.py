"""Where model files are: ``package://`` URLs, ``file://`` URLs and paths, and the parser setup.

Two packages resolve:

* ``package://drake_grasp/...``: this project's ``models/`` folder (installed as
  ``drake_grasp.models``, found with ``importlib.resources`` so a wheel works too);
* ``package://drake_models/...``: Drake's model package: the folder named by the environment
  variable ``DRAKE_MODELS_PATH`` (``package.xml`` at its top: offline, or to pin a copy),
  else Drake's own ``PackageMap`` entry, which downloads it into the user's cache on first
  use (a connected machine); when both fail, GraspInputError says to set the variable.

A package URL must name a file inside its package (no leading ``/``, no ``..``, no symbolic
link out of it). :func:`configure_parser` gives a Drake ``Parser`` the same two packages, so
that what :func:`resolve_url` reads is what Drake loads.
"""

from __future__ import annotations

import importlib.resources
import os
from pathlib import Path

from drake_grasp._validation import MAX_PATH_LENGTH, is_file, short
from drake_grasp.errors import GraspInputError

PACKAGE_NAME = "drake_grasp"
DRAKE_MODELS = "drake_models"
DRAKE_MODELS_ENV = "DRAKE_MODELS_PATH"


def models_directory() -> Path:
    """The folder holding drake_grasp's ``package.xml`` and models (checkout or wheel)."""
    return Path(str(importlib.resources.files("drake_grasp.models")))


def drake_models_directory() -> Path | None:
    """The local ``drake_models`` folder named by ``DRAKE_MODELS_PATH``, or None if unset.

    Raises GraspInputError when the variable names a folder without ``package.xml``."""
    value = os.environ.get(DRAKE_MODELS_ENV)
    if not value:
        return None
    path = Path(value).expanduser()
    if not (path / "package.xml").is_file():
        raise GraspInputError(
            f"{DRAKE_MODELS_ENV}={value!r} is not a drake_models folder (no package.xml there)"
        )
    return path.resolve()


def drake_package_map():
    """Drake's default ``PackageMap``: its ``drake_models`` entry is a remote archive that
    Drake downloads into the user's cache (``$XDG_CACHE_HOME/drake/package_map``) on first
    use, at the version this Drake pins."""
    from pydrake.multibody.parsing import PackageMap

    return PackageMap()


def _drake_models_from_drake(text: str) -> Path:
    """The ``drake_models`` folder from Drake's own ``PackageMap`` entry
    (:func:`drake_package_map`); GraspInputError saying how to work offline when that
    fails."""
    import logging

    package_map = drake_package_map()
    logger = logging.getLogger("drake")
    level = logger.level
    logger.setLevel(logging.WARNING)  # not Drake's "Downloading ..." line on a CLI's stderr
    try:
        return Path(package_map.GetPath(DRAKE_MODELS))
    except RuntimeError as exc:
        reason = " ".join(str(exc).split())
        raise GraspInputError(
            f"{short(text)!r}: package {DRAKE_MODELS!r} is not available offline: "
            f"{DRAKE_MODELS_ENV} is not set and Drake could not fetch it ({short(reason, 160)}); "
            f"set {DRAKE_MODELS_ENV} to a local copy (or pass --models-path)"
        ) from None
    finally:
        logger.setLevel(level)


def package_root(package: str, text: str = "") -> Path:
    """The folder of package ``package`` (``drake_grasp`` or ``drake_models``)."""
    if package == PACKAGE_NAME:
        return models_directory()
    if package == DRAKE_MODELS:
        root = drake_models_directory()
        return root if root is not None else _drake_models_from_drake(text)
    raise GraspInputError(f"{short(text)!r}: unknown package {package!r}")


def _inside_package(text: str) -> Path:
    """The file a ``package://NAME/RELATIVE`` URL names, refused unless it lies inside the
    package: RELATIVE must be a relative path without ``..`` (``package://drake_models//x``
    and ``package://drake_models/../x`` name files outside it, and Drake resolves the first
    differently), and the file, symbolic links followed, must be inside the package folder."""
    package, _, relative = text[len("package://") :].partition("/")
    parts = relative.split("/")
    if not relative or relative.startswith("/") or "\\" in relative or ".." in parts:
        raise GraspInputError(
            f"{short(text)!r}: a package URL must name a file inside its package "
            "(a relative path, no leading '/', no '..')"
        )
    root = package_root(package, text).resolve()
    path = root / relative
    try:
        inside = path.resolve().is_relative_to(root)
    except OSError as exc:
        raise GraspInputError(f"cannot read {short(text)!r}: {exc.strerror or exc}") from None
    if not inside:
        raise GraspInputError(f"{short(text)!r} leads outside package {package!r} ({root})")
    return path


def resolve_url(url: str) -> Path:
    """The local file of a ``package://`` URL, a ``file://`` URL or a path.

    Raises GraspInputError naming the URL when its package is unknown, it leads outside its
    package, it is longer than :data:`MAX_PATH_LENGTH` or the file is missing."""
    text = str(url)
    if len(text) > MAX_PATH_LENGTH:
        raise GraspInputError(
            f"path or URL of {len(text)} characters (at most {MAX_PATH_LENGTH}): {short(text)!r}"
        )
    if text.startswith("package://"):
        path = _inside_package(text)
    elif text.startswith("file://"):
        path = Path(text[len("file://") :])
    else:
        path = Path(text).expanduser()
    if not is_file(path, text):
        raise GraspInputError(f"model file not found: {short(text)!r} ({short(str(path))})")
    return path


def resolve_relative(uri: str, model_path: Path) -> Path:
    """A geometry URI of a model file as a local path (package URLs, or relative to the
    model file's folder)."""
    if uri.startswith(("package://", "file://")):
        return resolve_url(uri)
    path = (model_path.parent / uri).resolve()
    if not path.is_file():
        raise GraspInputError(f"{model_path}: mesh {uri!r} not found ({path})")
    return path


def configure_parser(parser):
    """Register package ``drake_grasp`` (so ``package://drake_grasp/cube.sdf`` resolves) and,
    when ``DRAKE_MODELS_PATH`` is set, Drake's ``drake_models`` from that folder, on a Drake
    ``Parser``; returns the parser.

    Works from a source checkout and from an installed wheel (the models are found with
    ``importlib.resources``). Drake's built-in ``drake_models`` entry is a remote download;
    with ``DRAKE_MODELS_PATH`` it is replaced by the local folder (``Remove`` first: ``Add``
    refuses a known name), without it it stays, and Drake fetches the package into the same
    cache :func:`resolve_url` reads it from.
    """
    package_map = parser.package_map()
    directory = models_directory()
    if not (directory / "package.xml").is_file():
        raise GraspInputError(f"drake_grasp models not found: no package.xml in {directory}")
    try:
        drake_models = drake_models_directory()
    except GraspInputError:  # a wrong DRAKE_MODELS_PATH: said when a drake_models URL is used
        drake_models = None
    for name, path in ((PACKAGE_NAME, directory), (DRAKE_MODELS, drake_models)):
        if path is None:
            continue
        if package_map.Contains(name):
            package_map.Remove(name)
        package_map.Add(name, str(path))
    return parser
