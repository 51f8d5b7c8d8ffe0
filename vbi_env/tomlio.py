"""Reading TOML input files with user-facing errors."""
from __future__ import annotations

import pathlib
import tomllib

from .errors import ScenarioError


def read_toml(path, what: str = "file") -> tuple[dict, str]:
    """Parse the TOML file ``path``; returns ``(data, text)``.

    Missing, unreadable (a folder, no permission), non-UTF-8 (binary, Latin-1)
    or malformed files raise :class:`ScenarioError` naming ``what`` (e.g.
    ``"scenario file"``) and the path.
    """
    path = pathlib.Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise ScenarioError(f"{what} not found: {path}") from None
    except OSError as exc:
        raise ScenarioError(f"{what} {path} cannot be read: {exc.strerror or exc}") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{what} {path}: not a UTF-8 text file (byte {exc.start}: "
                            f"{data[exc.start:exc.start + 1]!r}); TOML files must be UTF-8") from None
    try:
        return tomllib.loads(text), text
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{what} {path}: invalid TOML: {exc}") from None
