"""The coordinate reference system of a GeoJSON document, and how camtrack reads it.

RFC 7946 GeoJSON is CRS84 longitude / latitude; older (2008) documents may name another
CRS in a ``crs`` member ``{"type": "name", "properties": {"name": ...}}``. camtrack never
reads coordinates silently as something they are not:

- CRS84 / WGS 84 (any spelling pyproj knows as WGS 84, 2D or 3D): longitude / latitude,
  projected to local metres by the importer.
- A projected CRS: its axis unit converted to metres (feet-based CRSs included), and the
  point scale of the projection at the centre of the data checked with pyproj. Within
  :data:`MAX_SCALE_ERROR` of 1 (UTM, national grids such as EPSG:27700) the
  coordinates are metres on the ground and are kept as they are (a planar document in
  ``"m"``). Beyond it (Web Mercator, EPSG:3857: 1.79 at 56 degrees north) they are not:
  they are transformed to WGS 84 longitude / latitude and projected like CRS84 data.
- Anything else is refused with a :class:`SceneError` at ``crs``: a name pyproj does not
  know, a geographic CRS other than WGS 84 (its longitudes and latitudes are not
  WGS 84's), or a CRS that is neither geographic nor projected.

pyproj is imported only when a document names a CRS other than CRS84.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from camtrack.scene.model import SceneError

__all__ = ["LONLAT_CRS_NAMES", "MAX_SCALE_ERROR", "CrsReading", "read_crs"]

#: Names of CRS84 / EPSG:4326 recognised without pyproj (lower case).
LONLAT_CRS_NAMES = frozenset(
    {
        "urn:ogc:def:crs:ogc:1.3:crs84",
        "urn:ogc:def:crs:ogc::crs84",
        "http://www.opengis.net/def/crs/ogc/1.3/crs84",
        "https://www.opengis.net/def/crs/ogc/1.3/crs84",
        "crs84",
        "ogc:crs84",
        "epsg:4326",
        "urn:ogc:def:crs:epsg::4326",
        "urn:ogc:def:crs:epsg:6.6:4326",
        "http://www.opengis.net/def/crs/epsg/0/4326",
        "https://www.opengis.net/def/crs/epsg/0/4326",
        "wgs84",
    }
)
#: Largest relative departure of a projected CRS's point scale from 1 at the data for
#: its coordinates to be taken as ground metres (1 %; transverse Mercator zones and
#: national grids stay well within 0.1 %).
MAX_SCALE_ERROR = 0.01


@dataclass(frozen=True)
class CrsReading:
    """How to read a document's coordinates.

    Attributes
    ----------
    kind : {"lonlat", "planar", "reproject"}
        ``lonlat``: CRS84 degrees (projected by the importer). ``planar``: scene units as
        given times ``scale``. ``reproject``: transform with :meth:`to_lonlat`, then as
        ``lonlat``.
    name : str or None
        The CRS's name as the document gave it (None: no ``crs`` member).
    scale : float
        Metres per coordinate unit (``planar`` from a projected CRS), else 1.
    units : str or None
        The scene unit a ``planar`` reading implies (``"m"`` for a projected CRS), None
        when the document's own ``units`` applies.
    note : str or None
        What was done, for the import summary's warnings.
    """

    kind: str
    name: str | None = None
    scale: float = 1.0
    units: str | None = None
    note: str | None = None
    transformer: Any = None

    def to_lonlat(self, xy: np.ndarray) -> np.ndarray:
        """Coordinates of this CRS, shape (n, 2), to WGS 84 longitude / latitude."""
        lon, lat = self.transformer.transform(xy[:, 0], xy[:, 1])
        return np.column_stack([lon, lat])


def _crs_name(crs: Any) -> str:
    name = None
    if isinstance(crs, dict):
        props = crs.get("properties")
        if isinstance(props, dict):
            name = props.get("name")
    if not isinstance(name, str) or not name.strip():
        raise SceneError("crs", f"expected {{'type': 'name', 'properties': {{'name': ...}}}}, got {crs!r}")
    return name.strip()


def read_crs(crs: Any, sample: np.ndarray | None) -> CrsReading:
    """Decide how to read coordinates given a document's ``crs`` member.

    Parameters
    ----------
    crs : object
        The ``crs`` member (None: none).
    sample : ndarray, shape (n, 2), or None
        Some of the document's coordinates (the polygon vertices), to find the centre at
        which a projected CRS's scale is checked.

    Returns
    -------
    CrsReading

    Raises
    ------
    SceneError
        At ``crs``, for a malformed member or a CRS that cannot be read as metres.
    """
    if crs is None:
        return CrsReading("lonlat")
    name = _crs_name(crs)
    if name.lower() in LONLAT_CRS_NAMES:
        return CrsReading("lonlat", name)
    from pyproj import CRS, Proj, Transformer  # the CRS84 path never needs PROJ
    from pyproj.exceptions import CRSError, ProjError

    try:
        c = CRS.from_user_input(name)
    except (CRSError, ProjError, ValueError, TypeError):
        raise SceneError("crs", f"unknown CRS {name!r}: give a projected CRS in metres or feet (e.g. EPSG:27700), "
                                "or CRS84 longitude / latitude") from None
    if c.is_geographic:
        if c.to_2d().equals(CRS("EPSG:4326"), ignore_axis_order=True):
            return CrsReading("lonlat", name)
        raise SceneError("crs", f"geographic CRS {name!r} ({c.name}) is not WGS 84: its longitudes and latitudes "
                                "cannot be read as CRS84; reproject the document to CRS84 or to a projected CRS")
    if not c.is_projected:
        raise SceneError("crs", f"CRS {name!r} ({c.name}) is neither projected nor geographic: camtrack reads "
                                "only CRS84 and projected CRSs")
    factor = float(c.axis_info[0].unit_conversion_factor or 1.0)
    to_lonlat = Transformer.from_crs(c, CRS("EPSG:4326"), always_xy=True)
    if sample is None or len(sample) == 0:
        return CrsReading("planar", name, factor, "m", None, to_lonlat)
    lo, hi = sample.min(axis=0), sample.max(axis=0)
    lon, lat = to_lonlat.transform((lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0)
    try:
        f = Proj(c).get_factors(lon, lat)
        scale = max((f.meridional_scale, f.parallel_scale), key=lambda v: abs(v - 1.0))
    except (CRSError, ProjError, ValueError):
        scale = math.inf
    if not math.isfinite(lon) or not math.isfinite(lat):
        raise SceneError("crs", f"the coordinates lie outside the area of CRS {name!r} ({c.name})")
    if abs(scale - 1.0) <= MAX_SCALE_ERROR:
        note = None if factor == 1.0 else f"crs {name!r} ({c.name}): coordinates in {c.axis_info[0].unit_name} " \
                                          f"converted to metres (x {factor:.10g})"
        return CrsReading("planar", name, factor, "m", note, to_lonlat)
    note = (f"crs {name!r} ({c.name}) is not in ground metres (scale {scale:.3g} at the data): "
            "reprojected through WGS 84 to local metres")
    return CrsReading("reproject", name, 1.0, "m", note, to_lonlat)
