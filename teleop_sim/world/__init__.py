"""The synthetic world: procedural rooms and the procedural asset library.

Modules: :mod:`~teleop_sim.world.asset_library` (parametric meshes -> asset database),
:mod:`~teleop_sim.world.meshes` (the furniture families); rooms, relations and drawing live in
their own modules. Import them directly; this package imports nothing heavy on its own.
"""
