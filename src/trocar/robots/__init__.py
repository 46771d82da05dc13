"""Robot, instrument and scene models: constants and MJCF assets.

The MJCF files live in ``trocar/robots/assets`` and use primitive geometry only, so that nothing
is downloaded at run time. :func:`asset_path` is the one way to locate them.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path
from typing import Final, Literal, get_args

from trocar.errors import ModelError, UnknownNameError

AssetName = Literal["iiwa14", "bh282", "instrument", "scene"]
ASSET_NAMES: Final[tuple[str, ...]] = get_args(AssetName)


def asset_path(name: str) -> Path:
    """Return the path of the MJCF file of a model.

    Args:
        name: One of ``"iiwa14"`` (the arm), ``"bh282"`` (the Barrett hand), ``"instrument"``
            (one laparoscopic instrument) or ``"scene"`` (the operating room with arm, hand,
            instruments, tool table and abdomen phantom).

    Returns:
        Absolute path of the ``.xml`` file.

    Raises:
        UnknownNameError: ``name`` is not one of the names above.
        ModelError: The file is missing from the installed package.
    """
    if name not in ASSET_NAMES:
        allowed = ", ".join(repr(n) for n in ASSET_NAMES)
        raise UnknownNameError(f"unknown asset {name!r}; allowed: {allowed}")
    path = Path(str(files("trocar.robots") / "assets" / f"{name}.xml"))
    if not path.is_file():
        raise ModelError(f"asset {name!r} is missing: {path} does not exist")
    return path


__all__ = ["ASSET_NAMES", "AssetName", "asset_path"]
