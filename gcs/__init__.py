"""skyloop ground station: MAVLink links, service clients, files, scripting API and CLI.

Talks to vehicles only through MAVLink. Entry points: `gcs.api.connect` (blocking
scripts), `gcs.api.connect_async` (asyncio) and the ``gcs`` command (`gcs.cli`).
"""

__all__ = []
