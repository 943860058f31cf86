"""The campus a run uses: spec, topological map and footprint index, loaded once.

DESIGN.md "World": one geometry source (the campus spec) feeds the renderer,
the LRF and the ground truth; the topological map (§3.1) sits beside it as
``topological_map.yaml``.
"""

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from beobot_drake.models import model_path
from beobot_drake.world.campus_spec import Campus, load_campus
from beobot_drake.world.footprint_index import FootprintIndex
from beobot_drake.world.topological_map import Route, TopologicalMap
from beobot_drake.world.topological_map_file import load_topological_map

# The scenario names the shipped campus by its checkout path, models/campus/campus.yaml.
MODELS_DIR = "models"
TOPOLOGICAL_MAP_FILE = "topological_map.yaml"


@dataclass(frozen=True)
class LoadedWorld:
    campus: Campus
    topo: TopologicalMap
    footprints: FootprintIndex
    campus_path: Path

    def route(self, name: str) -> Route:
        """The named route; an unknown name lists the valid ones."""
        if name not in self.topo.routes:
            raise ValueError(f"{self.campus_path.parent / TOPOLOGICAL_MAP_FILE}: unknown route "
                             f"{name!r}; valid routes: {', '.join(sorted(self.topo.routes))}")
        return self.topo.route(name)


def resolve_campus_path(path: str) -> Path:
    """``path`` as given if it exists; a ``models/...`` path otherwise names the campus
    shipped in the package (``beobot_drake.models``), so an installed run finds it."""
    p = Path(path)
    if p.exists() or p.is_absolute() or p.parts[:1] != (MODELS_DIR,):
        return p
    return model_path(*p.parts[1:])


@lru_cache(maxsize=4)
def load_world(campus_path: str) -> LoadedWorld:
    """Load the campus spec, its topological map and the footprint index."""
    path = resolve_campus_path(campus_path)
    campus = load_campus(path)
    topo = load_topological_map(path.parent / TOPOLOGICAL_MAP_FILE)
    return LoadedWorld(campus, topo, FootprintIndex.from_campus(campus), path)
