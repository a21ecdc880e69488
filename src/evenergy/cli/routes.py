"""The route options shared by ``predict`` and ``plan``: a route file, or ``--router URL --from --to``."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

from evenergy.errors import EvEnergyError


def route_input(
    path,
    router: Optional[str],
    origin: Optional[str],
    destination: Optional[str],
    *,
    speed_kmh: Optional[float] = None,
    dem: Optional[Path] = None,
    timeout_s: float = 30.0,
):
    """The :class:`evenergy.cycles.gpx.GpxTrip` of a GPX/GeoJSON file or of a router's route; None when
    neither is given (or ``path`` is not a route file: a cycle name, a speed-time table)."""
    from evenergy.predict.route import ROUTE_SUFFIXES, read_route

    if router is not None or origin is not None or destination is not None:
        if router is None or origin is None or destination is None:
            raise EvEnergyError("--router: expected --router URL with --from LAT,LON and --to LAT,LON")
        if path is not None:
            raise EvEnergyError("--router: give a route file or --router URL --from --to, not both")
        from evenergy.predict.router import router_trip

        return router_trip(router, origin, destination, speed_kmh=speed_kmh, timeout_s=timeout_s, dem=dem)
    if path is None:
        return None
    p = Path(str(path))
    if p.suffix.lower() in ROUTE_SUFFIXES:
        return read_route(p, speed_kmh=speed_kmh, dem=dem)
    return None


__all__ = ["route_input"]
