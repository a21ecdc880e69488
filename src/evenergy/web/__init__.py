"""The local web app (``evenergy serve``): upload a log, calibrate or pick a preset, upload a route and
chargers, see the prediction on a map with the SOC profile, the charging plan and the cost, download
the results. FastAPI and uvicorn come with the ``web`` extra (``pip install evenergy[web]``).

:func:`create_app` builds the app (:mod:`evenergy.web.app`, with its security rules), the
computations are in :mod:`evenergy.web.compute`, the sessions in :mod:`evenergy.web.sessions`.
"""

from evenergy.web.app import DEFAULT_TILE_URL, WebSettings, create_app

__all__ = [
    "DEFAULT_TILE_URL",
    "WebSettings",
    "create_app",
]
