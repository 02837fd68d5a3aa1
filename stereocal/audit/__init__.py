"""Audit of the paper's published numbers: do they agree with each other?

Guo, Jiang & Wu (2008) print, in Section 4, two projection matrices ``M_l`` and
``M_r`` (step 3), the intrinsics decomposed from them, four vectors of
correction coefficients ``A1, B1, A2, B2`` of eq. (7) for the chosen orders
(step 2), and the statistics of their Fig. 4 (step 4). This package checks these
numbers against each other and against the equations they come from:

* :mod:`~stereocal.audit.transcription`: the printed values, read from
  ``data/paper_values.csv`` (a token-by-token transcription of the
  machine-extracted text with the doubtful tokens flagged) and the rounding of
  each printed number;
* :mod:`~stereocal.audit.matrices`: eq. (4), ``M = M1 M2``: the printed M
  decomposed by the closed form the paper cites (its ref. [9]) must give back
  the printed intrinsics and an orthonormal R; the doubtful entries solved for;
* :mod:`~stereocal.audit.coefficients`: eq. (7): the number and the sizes of the
  printed coefficients;
* :mod:`~stereocal.audit.fig4`: the Fig. 4 statistics, and the study's own
  errors held against them;
* :mod:`~stereocal.audit.simulations`: the printed numbers against the study's
  synthetic scene (DLT fits, the calibration block, the rig);
* :mod:`~stereocal.audit.verdicts` and :mod:`~stereocal.audit.findings`: one
  :class:`Finding` per checked claim, with a verdict computed from the data.

Every function is pure: it takes the loaded table (a :class:`pandas.DataFrame`)
and returns plain numbers, dicts, DataFrames or Findings. The figures are in
:mod:`stereocal.plots` (``plot_m13_scan``, ``plot_block_in_image``,
``plot_term_sizes``).
"""

from . import coefficients as _coefficients
from . import fig4 as _fig4
from . import findings as _findings
from . import matrices as _matrices
from . import simulations as _simulations
from . import transcription as _transcription
from . import verdicts as _verdicts
from .coefficients import *  # noqa: F401,F403
from .fig4 import *  # noqa: F401,F403
from .findings import *  # noqa: F401,F403
from .matrices import *  # noqa: F401,F403
from .simulations import *  # noqa: F401,F403
from .transcription import *  # noqa: F401,F403
from .verdicts import *  # noqa: F401,F403

__all__ = [*_transcription.__all__, *_matrices.__all__, *_coefficients.__all__, *_fig4.__all__,
           *_simulations.__all__, *_verdicts.__all__, *_findings.__all__]
