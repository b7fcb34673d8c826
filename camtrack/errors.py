"""The library's one error base: a field error that names where the problem is.

Every input error of camtrack (a scene document, a parameter, a request, a plan
document, a replan) is a :class:`FieldError` subclass with ``where``, a path into the
document (``"obstacles[3] (id 'press-1').polygon[2]"``, ``"params.l_min"``,
``"waypoints[2]"``) and ``message``, what is wrong in plain words. The service maps any of
them to a 422 naming the field; the command line prints ``where: message`` and exits 2.

Examples
--------
>>> from camtrack.errors import FieldError
>>> e = FieldError("params.l_min", "must be >= 0, got -1.0")
>>> str(e)
'params.l_min: must be >= 0, got -1.0'
>>> e.where, e.message
('params.l_min', 'must be >= 0, got -1.0')
"""

from __future__ import annotations

__all__ = ["FieldError", "GuideError", "ParamsError", "PlanError", "ReplanError", "RequestError", "SceneError",
           "fmt_point", "prefixed"]


class FieldError(ValueError):
    """An input that cannot be used; ``where`` names the field, ``message`` says why.

    Parameters
    ----------
    where : str
        A path into the document ("" for the document as a whole).
    message : str
    """

    def __init__(self, where: str, message: str) -> None:
        self.where = where
        self.message = message
        super().__init__(f"{where}: {message}" if where else message)


def fmt_point(p) -> str:
    """A point for a message: ``fmt_point((1.0, 2.5)) == "[1, 2.5]"``."""
    return f"[{float(p[0]):g}, {float(p[1]):g}]"


def prefixed(prefix: str, where: str) -> str:
    """``where`` inside the field ``prefix``: ``prefixed("scene", "bounds") == "scene.bounds"``."""
    if not prefix:
        return where
    if not where:
        return prefix
    return f"{prefix}{where}" if where.startswith("[") else f"{prefix}.{where}"


class SceneError(FieldError):
    """A scene document, layout map or waypoint that cannot be used, e.g. at
    ``"obstacles[3] (id 'press-1').polygon[2]"``."""


class GuideError(SceneError):
    """The guide's path cannot be planned; ``where`` names the waypoint (``"waypoints[3]"``)
    or the parameter at fault."""


class ParamsError(FieldError):
    """An invalid weight or parameter, e.g. at ``"params.l_min"``."""


class RequestError(FieldError):
    """An invalid plan request, e.g. at ``"waypoints[2]"``."""


class PlanError(FieldError):
    """A plan document that cannot be read, e.g. at ``"samples[12]"``."""


class ReplanError(FieldError):
    """A replan that cannot be made, e.g. at ``"from_t"``."""
