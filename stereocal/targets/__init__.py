"""Images of a calibration target in, calibration points out (``stereocal points``).

:mod:`.files` reads a target (``id,X,Y,Z``) and anchors (``id,camera,u,v``); :mod:`.dots` finds
bright or dark dots, :mod:`.saddles` checkerboard corners near predicted pixels (refined as
:mod:`stereocal.corners` refines the bailus corners); :mod:`.labelling` gives each detection its
target id from the anchors, by a DLT and then the paper's correction as the labelled set grows;
:mod:`.command` is the command. Pixels: the centre of the top-left pixel at ``(0, 0)``.
"""

from .agreement import *  # noqa: F401,F403
from .command import *  # noqa: F401,F403
from .dots import *  # noqa: F401,F403
from .files import *  # noqa: F401,F403
from .labelling import *  # noqa: F401,F403
from .saddles import *  # noqa: F401,F403
from . import agreement as _agreement, command as _command, dots as _dots, files as _files, labelling as _labelling, saddles as _saddles

__all__ = [*_agreement.__all__, *_command.__all__, *_dots.__all__, *_files.__all__, *_labelling.__all__, *_saddles.__all__]
