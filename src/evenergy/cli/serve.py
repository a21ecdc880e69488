"""``evenergy serve``: the local web app (FastAPI + uvicorn; the ``web`` extra)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from evenergy.errors import EvEnergyError


def register(app: typer.Typer) -> None:
    """Add the ``serve`` command to ``app``."""

    @app.command("serve")
    def serve_cmd(
        host: str = typer.Option("127.0.0.1", "--host", help="address to listen on (default: this machine only)"),
        port: int = typer.Option(8000, "--port", help="TCP port"),
        max_upload_mb: float = typer.Option(20.0, "--max-upload-mb", help="largest upload (request body), MB"),
        tile_url: Optional[str] = typer.Option(
            None,
            "--tile-url",
            help="map tile URL template ({z}/{x}/{y}); default OpenStreetMap's; 'none' for no tiles (offline)",
        ),
        tmp_dir: Optional[Path] = typer.Option(None, "--tmp-dir", help="folder for the sessions' temporary files"),
        session_ttl_s: float = typer.Option(3600.0, "--session-ttl-s", help="end a session idle this long, s"),
    ) -> None:
        """Serve the web app: upload a log, calibrate, upload a route and chargers, see map, SOC and plan."""
        try:
            import uvicorn

            from evenergy.web import DEFAULT_TILE_URL, WebSettings, create_app
        except ImportError as exc:
            raise EvEnergyError(
                f"serve: the web app needs the 'web' extra ({exc.name} is missing): pip install 'evenergy[web]'"
            ) from None
        if not (0 < port < 65536):
            raise EvEnergyError(f"--port: expected a TCP port in 1..65535, found {port}")
        if not (max_upload_mb > 0 and max_upload_mb < 1e4):
            raise EvEnergyError(f"--max-upload-mb: expected a size in MB > 0 and < 10000, found {max_upload_mb:g}")
        if not (session_ttl_s > 0):
            raise EvEnergyError(f"--session-ttl-s: expected a time > 0 s, found {session_ttl_s:g}")
        if tmp_dir is not None and not tmp_dir.is_dir():
            raise EvEnergyError(f"--tmp-dir {tmp_dir}: expected an existing folder")
        tiles = (
            DEFAULT_TILE_URL if tile_url is None else (None if tile_url.strip().lower() in ("", "none") else tile_url)
        )
        settings = WebSettings(
            host=host,
            port=port,
            max_upload_mb=max_upload_mb,
            tile_url=tiles,
            tmp_dir=tmp_dir,
            session_ttl_s=session_ttl_s,
        )
        if host not in ("127.0.0.1", "localhost", "::1"):
            typer.echo(f"warning: listening on {host}: other machines can reach the app (it has no account)", err=True)
        typer.echo(f"evenergy web app on http://{'[' + host + ']' if ':' in host else host}:{port}/ (Ctrl-C stops it)")
        uvicorn.run(create_app(settings), host=host, port=port, log_level="warning")


__all__ = [
    "register",
]
