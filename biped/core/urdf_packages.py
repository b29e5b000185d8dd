"""Mesh files a URDF names as ROS packages (``package://NAME/path``), found without ROS.

A vendor's URDF names its meshes ``package://NAME/meshes/part.STL``: relative to the folder of the ROS
package ``NAME``. Without a ROS workspace the folder is looked for, in order,

1. in each of the config's ``package_paths`` (``robot.toml``, relative to it): ``P/NAME/path``, or ``P/path``
   where ``P`` is itself the package (its name is ``NAME``, or its ``package.xml`` says so);
2. from the URDF's folder upward: each ancestor that is the package, or holds it as ``NAME/``;

3. in the environment: each folder of ``$ROS_PACKAGE_PATH``, then the ``share/`` folder of every
   ``cmeel.prefix`` in the Python environment (where registry packages such as ``example-robot-data``
   install their robots);

and the first existing file wins. ``file://`` URIs are plain paths. The vendor's files are never edited:
the working URDF (:mod:`biped.core.robot_urdf`) gets the absolute paths. The same search finds a config's
``urdf = "package://…"`` (:func:`resolve_package_file`, from the config's folder).
"""

from __future__ import annotations

import os
import sys
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

__all__ = ["PackageNotFound", "environment_package_paths", "resolve_mesh", "resolve_meshes", "resolve_package_file"]

_PACKAGE = "package://"
_FILE = "file://"


class PackageNotFound(ValueError):
    """A ``package://`` mesh that no searched folder holds: one line naming it and where it was looked for."""


def _package_name(folder: Path) -> str | None:
    """The ``<name>`` of ``folder/package.xml`` (None: no readable manifest)."""
    manifest = folder / "package.xml"
    if not manifest.is_file() or manifest.stat().st_size > 1_000_000:
        return None
    try:
        name = ET.parse(manifest).getroot().findtext("name")
    except ET.ParseError:
        return None
    return name.strip() if name else None


def _is_package(folder: Path, name: str) -> bool:
    return folder.name == name or _package_name(folder) == name


def environment_package_paths() -> list[Path]:
    """Folders that may hold ROS packages: ``$ROS_PACKAGE_PATH``'s, then each ``cmeel.prefix/share`` on ``sys.path``."""
    ros = [Path(p) for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]
    cmeel = [Path(p) / "cmeel.prefix" / "share" for p in sys.path if p]
    return [p for p in dict.fromkeys(ros + cmeel) if p.is_dir()]


def resolve_package_file(filename: str, base_dir: Path, package_paths: Sequence[Path] = ()) -> Path:
    """A file named as a mesh is (:func:`resolve_mesh`), the search starting from ``base_dir``."""
    return resolve_mesh(filename, base_dir, package_paths)


def resolve_mesh(filename: str, urdf_dir: Path, package_paths: Sequence[Path] = ()) -> Path:
    """The absolute path of a URDF mesh ``filename`` (relative to ``urdf_dir``, ``file://`` or ``package://``).

    Raises:
        PackageNotFound: A ``package://`` mesh that no folder of the search holds (one line).
        ValueError: A ``package://`` URI without a package name or a path (one line).
    """
    if filename.startswith(_FILE):
        return Path(filename[len(_FILE):]).resolve()
    if not filename.startswith(_PACKAGE):
        return (urdf_dir / filename).resolve()
    name, _, rest = filename[len(_PACKAGE):].partition("/")
    if not name or not rest:
        raise ValueError(f"mesh '{filename}': a package URI is package://NAME/path")
    searched: list[str] = []
    candidates: list[Path] = []
    for folder in package_paths:
        candidates += [folder / name / rest] + ([folder / rest] if _is_package(folder, name) else [])
        searched.append(str(folder))
    for folder in [Path(urdf_dir).resolve(), *Path(urdf_dir).resolve().parents]:
        candidates += ([folder / rest] if _is_package(folder, name) else []) + [folder / name / rest]
    searched.append(f"{Path(urdf_dir).resolve()} and its parents")
    for folder in environment_package_paths():
        candidates += [folder / name / rest] + ([folder / rest] if _is_package(folder, name) else [])
    searched.append("$ROS_PACKAGE_PATH and the Python environment's cmeel.prefix/share")
    for path in candidates:
        if path.is_file():
            return path.resolve()
    raise PackageNotFound(f"mesh '{filename}': no package '{name}' holding '{rest}' in {'; '.join(searched)}; "
                          "add the folder that holds it to package_paths in robot.toml")


def resolve_meshes(root: ET.Element, urdf_dir: Path, package_paths: Sequence[Path] = ()) -> None:
    """Make every ``<mesh filename>`` of a parsed URDF absolute, in place (:func:`resolve_mesh`).

    Raises:
        ValueError: A mesh that cannot be found (one line).
    """
    for mesh in root.iter("mesh"):
        filename = mesh.get("filename", "")
        if filename:
            mesh.set("filename", str(resolve_mesh(filename, urdf_dir, package_paths)))
