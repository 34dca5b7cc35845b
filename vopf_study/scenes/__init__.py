"""Scenes: the ``vopf-scenes/1`` format, the paper's test cases, the procedural families,
the bundled sets. The bottom layer of vopf_study: it imports only vopf_runtime.

``load_barn()`` gives the 200 bundled BARN worlds; ``load_bundled(name)`` any
bundled set by name (``bundled_names()``).
"""

from vopf_study.scenes.bundled import bundled_names, bundled_path, load_barn, load_bundled

__all__ = ["bundled_names", "bundled_path", "load_barn", "load_bundled"]
