"""The Meshcat server of ``beobot simulate --meshcat`` / ``--record``, on localhost by default.

Drake's ``StartMeshcat`` (and ``MeshcatParams()``) listens on every interface
(``host="*"``): anyone who can reach the machine could watch the run and
change the scene. The server here binds to ``localhost`` unless the caller
names another address (``--meshcat-host``).
"""

from pydrake.geometry import Meshcat, MeshcatParams

DEFAULT_HOST = "localhost"


def start_meshcat(host: str = DEFAULT_HOST) -> Meshcat:
    """A Meshcat server listening on ``host`` (the first free port from 7000)."""
    return Meshcat(MeshcatParams(host=host))
