"""Datasets: SG-FRONT JSON import/export, incremental sequence construction, fake scenes.

Submodules (imported explicitly, so that importing the package stays cheap):

- :mod:`inc3d.datasets.sgfront`: ``read_sgfront``, ``write_sgfront``, ``load_split``.
- :mod:`inc3d.datasets.sequences`: ``SequenceConfig``, ``plan_sequence``, ``build_sequence``,
  ``local_indices``.
- :mod:`inc3d.datasets.fake`: ``fake_scene``, ``fake_scenes`` (random scenes for tests).
"""
