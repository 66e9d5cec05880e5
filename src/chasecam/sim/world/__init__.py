"""The simulated world: terrain, road, trees, actors with motion models or real tracks."""

from chasecam.sim.world.actors import Actor, RecordedPath
from chasecam.sim.world.bodies import Part, body_parts
from chasecam.sim.world.terrain import Road, Terrain
from chasecam.sim.world.world import Tree, World

__all__ = ["Actor", "Part", "RecordedPath", "Road", "Terrain", "Tree", "World", "body_parts"]
