"""Where the FMUs come from: one rule for the whole package.

An FMU path given as an argument is used as it is. Otherwise the first of:

1. the folder in the environment variable ``WEBTENSION_DIST``;
2. the ``dist/`` folder of the source checkout this package runs from (``./build-fmu`` writes it);
3. the FMUs bundled with the installed package (a wheel carries ``WebPlant.fmu``,
   ``TensionController.fmu`` and ``WebTensionSystem.ssp``).

Nothing is searched at import time; :func:`fmu_path` looks when it is called.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from _typeshed import StrPath

NAMES = {"plant": "WebPlant.fmu", "controller": "TensionController.fmu", "ssp": "WebTensionSystem.ssp"}


def bundled() -> Path:
    """The folder of the FMUs bundled with the installed package (present in a wheel)."""
    return Path(__file__).resolve().parent / "fmus"


def checkout_dist() -> Path | None:
    """``dist/`` of the source checkout this package runs from, if it runs from one."""
    top = Path(__file__).resolve().parent.parent.parent
    return top / "dist" if (top / "Cargo.toml").is_file() and (top / "build-fmu").is_file() else None


def dist() -> Path:
    """The folder the FMUs come from when none is given (the module's rule, steps 1-3)."""
    env = os.environ.get("WEBTENSION_DIST")
    if env:
        return Path(env)
    here = checkout_dist()
    if here is not None and (here / NAMES["plant"]).exists():
        return here
    return bundled()


def fmu_path(which: str, given: StrPath | None = None, folder: StrPath | None = None) -> Path:
    """The path of ``which`` ("plant", "controller" or "ssp").

    The rule of this module: ``given`` as it is; else the FMU under its usual name in
    ``folder``; else in the first of ``WEBTENSION_DIST``, a checkout's ``dist/`` and the
    FMUs bundled with the package (:func:`dist`).

    Parameters
    ----------
    which : {"plant", "controller", "ssp"}
        The file: WebPlant.fmu, TensionController.fmu or WebTensionSystem.ssp.
    given : str or os.PathLike, optional
        The file itself: used as it is (not checked).
    folder : str or os.PathLike, optional
        A folder that holds it under its usual name (a ``--dist`` option); else the rule.

    Returns
    -------
    pathlib.Path
        The file's path (``given`` unchanged; else one that exists).

    Raises
    ------
    FileNotFoundError
        Naming where it looked.
    KeyError
        For a ``which`` other than the three (when ``given`` is None).
    """
    if given is not None:
        return Path(given)
    p = (Path(folder) if folder is not None else dist()) / NAMES[which]
    if not p.exists():
        raise FileNotFoundError(
            f"{p} not found: build the FMUs with ./build-fmu in a checkout, set WEBTENSION_DIST, or pass the FMU's path"
        )
    return p


__all__ = ["NAMES", "bundled", "checkout_dist", "dist", "fmu_path"]
