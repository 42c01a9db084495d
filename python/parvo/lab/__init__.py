"""`parvo lab`: a local web page that renders a scene live with parvo, for
seeing what filtering does: two filters side by side (or one against the
supersampled reference, with PSNR), and any pixel's footprint, probes and
texels from ``Texture.explain``.

    parvo lab                       # the built-in plane; prints parvo lab: http://127.0.0.1:8737/
    parvo lab scene.gltf --no-browser

The HTTP API (``/api/frame``, ``/api/pixel`` ...) and the WebSocket protocol
are in docs/lab.md. Needs starlette, uvicorn and Pillow
(``pip install 'parvo[lab]'``); ``parvo.lab.params`` and ``parvo.lab.engine``
work without the web framework.
"""

from __future__ import annotations

from .params import LabError, View, parse_view

__all__ = ["LabError", "View", "parse_view"]
