"""Figures of the study. Every figure states its question in its title and has axes with
units; every comparison uses the colour-blind-safe palette of :mod:`.style` with one marker
per method. Submodules: :mod:`.style` (palette, style, saving), :mod:`.images` (the rig and
the image plane), :mod:`.overlay` (labelled target points over an image), :mod:`.results` (scans, ratios, signed errors, costs), :mod:`.audit_figures`
(the audit of the printed numbers).
"""

from .audit_figures import *  # noqa: F401,F403
from .images import *  # noqa: F401,F403
from .overlay import *  # noqa: F401,F403
from .results import *  # noqa: F401,F403
from .style import *  # noqa: F401,F403
from . import audit_figures as _audit, images as _images, overlay as _overlay, results as _results, style as _style

__all__ = [*_style.__all__, *_images.__all__, *_overlay.__all__, *_results.__all__, *_audit.__all__]
