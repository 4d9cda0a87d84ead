"""The projected CRS of a lot: the UTM zone of its fixes, through pyproj."""

from __future__ import annotations

import numpy as np
from pyproj import CRS, Transformer
from pyproj.aoi import AreaOfInterest
from pyproj.database import query_utm_crs_info

WGS84_EPSG = 4326


def utm_epsg(latitude_deg: np.ndarray, longitude_deg: np.ndarray) -> int:
    """EPSG code of the WGS84 UTM zone holding the median fix (326zz north,
    327zz south), as pyproj's UTM zone query finds it."""
    lat = float(np.nanmedian(latitude_deg))
    lon = float(np.nanmedian(longitude_deg))
    info = query_utm_crs_info(datum_name="WGS 84", area_of_interest=AreaOfInterest(
        west_lon_degree=lon, south_lat_degree=lat, east_lon_degree=lon,
        north_lat_degree=lat))
    if info:
        return int(info[0].code)
    zone = int(np.floor((lon + 180.0) / 6.0)) % 60 + 1  # outside the database's areas
    return (32600 if lat >= 0 else 32700) + zone


def crs(epsg: int) -> CRS:
    return CRS.from_epsg(int(epsg))


def to_projected(epsg: int, latitude_deg: np.ndarray,
                 longitude_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Easting and northing (m) in ``epsg`` of WGS84 positions."""
    tr = Transformer.from_crs(WGS84_EPSG, int(epsg), always_xy=True)
    e, n = tr.transform(np.asarray(longitude_deg, float), np.asarray(latitude_deg, float))
    return np.asarray(e, float), np.asarray(n, float)


def to_wgs84(epsg: int, easting_m: np.ndarray,
             northing_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Latitude and longitude (degrees) of projected positions in ``epsg``."""
    tr = Transformer.from_crs(int(epsg), WGS84_EPSG, always_xy=True)
    lon, lat = tr.transform(np.asarray(easting_m, float), np.asarray(northing_m, float))
    return np.asarray(lat, float), np.asarray(lon, float)
