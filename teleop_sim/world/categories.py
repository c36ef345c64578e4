"""Names of the room categories and dataset splits (no dependencies: the command line's choices).

:mod:`teleop_sim.world.rooms` generates the rooms; it re-exports these names.
"""

#: Room categories; ``all`` mixes the three others.
CATEGORIES = ("bedroom", "livingroom", "diningroom", "all")

#: Dataset splits, disjoint for one seed.
SPLITS = ("train", "val", "test")
