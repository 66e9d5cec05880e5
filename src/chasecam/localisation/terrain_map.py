"""The companion's terrain map: a height grid from a file, as a user would give it (a DEM).

File format (``.npz``, written by :func:`write_terrain_map`, read by :meth:`TerrainMap.load`):

- ``height_amsl_m``: float array, shape (rows, cols): ground height above mean sea level,
  m; row ``i`` lies ``i·spacing_m`` north of the origin, column ``j`` ``j·spacing_m`` east
  (row 0 is the southern edge, column 0 the western edge);
- ``origin_lat_deg``, ``origin_lon_deg``: WGS84 position of sample (0, 0), degrees;
- ``spacing_m``: grid step, m (the same north and east), in the local tangent plane of
  the origin.

Any DEM (SRTM, a lidar survey, a GeoTIFF) becomes one with a few lines of numpy. Heights
between samples are bilinear; outside the grid the edge value continues (the planner
must not fly off the map, the fence keeps it on). Local coordinates are NED about home:
the origin is placed with pymap3d once home is known (:meth:`TerrainMap.set_home`); the
Earth's curvature (8 cm at 1 km) is below any DEM's accuracy and is ignored.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pymap3d
from numpy.typing import NDArray

from chasecam.localisation.ground import Terrain
from chasecam.schema import ConfigError

KEYS = ("height_amsl_m", "origin_lat_deg", "origin_lon_deg", "spacing_m")


def write_terrain_map(
    path: str | Path,
    height_amsl_m: NDArray[np.float64],
    origin_lat_deg: float,
    origin_lon_deg: float,
    spacing_m: float,
) -> Path:
    """Write a terrain map file (see the module docstring); returns its path."""
    p = Path(path)
    np.savez_compressed(
        p,
        height_amsl_m=np.asarray(height_amsl_m, dtype=np.float32),
        origin_lat_deg=np.float64(origin_lat_deg),
        origin_lon_deg=np.float64(origin_lon_deg),
        spacing_m=np.float64(spacing_m),
    )
    return p if p.suffix == ".npz" else p.with_name(p.name + ".npz")


class TerrainMap:
    """A height grid placed about home; :meth:`height_m` is vectorised.

    Parameters
    ----------
    height_amsl_m : ndarray, shape (rows, cols)
        Ground heights AMSL, m (rows northward, columns eastward).
    origin_lat_deg, origin_lon_deg : float
        Position of sample (0, 0).
    spacing_m : float
        Grid step, m.
    """

    def __init__(
        self,
        height_amsl_m: NDArray[np.float64],
        origin_lat_deg: float,
        origin_lon_deg: float,
        spacing_m: float,
        name: str = "terrain map",
    ) -> None:
        h = np.asarray(height_amsl_m, dtype=float)
        if h.ndim != 2 or h.shape[0] < 2 or h.shape[1] < 2:
            raise ConfigError(f"{name}: height_amsl_m must be a 2-D grid of at least 2×2")
        if not np.all(np.isfinite(h)):
            raise ConfigError(f"{name}: height_amsl_m has non-finite values (fill the voids)")
        if not (math.isfinite(spacing_m) and 0.01 <= spacing_m <= 10000):
            raise ConfigError(f"{name}: spacing_m must be in [0.01, 10000] m, got {spacing_m}")
        if not (-90 <= origin_lat_deg <= 90 and -180 <= origin_lon_deg <= 180):
            raise ConfigError(f"{name}: origin latitude/longitude out of range")
        self.h_amsl = h
        self.origin = (float(origin_lat_deg), float(origin_lon_deg))
        self.spacing_m = float(spacing_m)
        self.name = name
        self._n0 = math.nan
        self._e0 = math.nan
        self._alt0 = math.nan

    @classmethod
    def load(cls, path: str | Path) -> TerrainMap:
        """Read a terrain map file; ConfigError naming the file and what is wrong."""
        p = Path(path)
        if not p.is_file():
            raise ConfigError(f"terrain map {p}: no such file")
        try:
            with np.load(p, allow_pickle=False) as z:
                missing = [k for k in KEYS if k not in z.files]
                if missing:
                    raise ConfigError(
                        f"terrain map {p}: missing {', '.join(missing)} "
                        f"(needs {', '.join(KEYS)}; see chasecam.localisation.terrain_map)"
                    )
                return cls(
                    z["height_amsl_m"],
                    float(z["origin_lat_deg"]),
                    float(z["origin_lon_deg"]),
                    float(z["spacing_m"]),
                    f"terrain map {p}",
                )
        except (OSError, ValueError) as exc:
            if isinstance(exc, ConfigError):
                raise
            raise ConfigError(f"terrain map {p}: not a readable .npz file: {exc}") from exc

    @property
    def has_home(self) -> bool:
        """Whether the map has been placed about home."""
        return math.isfinite(self._alt0)

    def set_home(self, lat_deg: float, lon_deg: float, alt_amsl_m: float) -> None:
        """Place the grid in local NED about home (lat, lon, alt AMSL)."""
        n, e, _ = pymap3d.geodetic2ned(
            self.origin[0], self.origin[1], alt_amsl_m, lat_deg, lon_deg, alt_amsl_m
        )
        self._n0, self._e0, self._alt0 = float(n), float(e), float(alt_amsl_m)

    def height_m(
        self, n_m: NDArray[np.float64] | float, e_m: NDArray[np.float64] | float
    ) -> NDArray[np.float64]:
        """Ground height above home (up, m) at local (north, east); NaN before home."""
        n = np.asarray(n_m, dtype=float)
        e = np.asarray(e_m, dtype=float)
        if not self.has_home:
            return np.full(np.broadcast(n, e).shape, np.nan)
        rows, cols = self.h_amsl.shape
        fi = np.clip((n - self._n0) / self.spacing_m, 0.0, rows - 1.000001)
        fj = np.clip((e - self._e0) / self.spacing_m, 0.0, cols - 1.000001)
        i = np.floor(fi).astype(int)
        j = np.floor(fj).astype(int)
        a, b = fi - i, fj - j
        h = self.h_amsl
        out = (1 - a) * ((1 - b) * h[i, j] + b * h[i, j + 1]) + a * (
            (1 - b) * h[i + 1, j] + b * h[i + 1, j + 1]
        )
        return out - self._alt0

    def height_at(self, n_m: float, e_m: float) -> float:
        """Scalar :meth:`height_m`."""
        return float(self.height_m(n_m, e_m))

    def terrain(self, sigma_m: float) -> Terrain:
        """The localiser's ground model with the map's one-sigma height error."""
        return Terrain(self.height_m, sigma_m)
