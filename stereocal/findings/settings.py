"""The settings behind the study's findings: which rigs, lenses, test points, data sets and methods.

A *synthetic setting* is a scenario of the paper's rig, a set of test points and
the methods judged on it; it is run once per seed. A *real setting* is a data
set (or a split of one) and the methods judged on it by held-out errors. Every
setting has a short key (the prefix of its rows' ids) and a description (the
``setting`` column of ``data/findings.csv``).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["FIELD_METHODS", "METHODS", "BASIS_METHODS", "UncertaintySetting", "UNCERTAINTY", "UNCERTAINTY_CHUNK", "UNCERTAINTY_BLOCK", "SyntheticSetting", "RealSetting", "SYNTHETIC", "REAL", "SELECTION_SPACINGS", "N_SEEDS",
           "seeds_of", "setting_text", "LENSES", "NOISES", "OFF_FACES", "EXTENTS"]

#: Seeds per synthetic setting (the verdict rule resamples them).
N_SEEDS = 30

#: label -> (method, options). ``linear`` is the study's linear model (Hartley's normalised
#: DLT), ``linear_m34`` the paper's (eq. 5, m34 = 1), the linear model of its Fig. 4.
METHODS = {
    "linear": ("linear", {}),
    "linear_m34": ("linear", {"formulation": "m34"}),
    "linear_central": ("linear", {"formulation": "m34", "n_central": 21}),
    "paper": ("paper", {}),
    "paper_printed": ("paper", {"orders": (3, 2, 3, 3)}),
    "paper_iterated": ("paper", {"iterations": 20}),
    "paper_n50": ("paper", {"n_central": 50}),
    "paper_n100": ("paper", {"n_central": 100}),
    "paper_n200": ("paper", {"n_central": 200}),
    "paper_all": ("paper", {"n_central": None}),
    "improved": ("improved", {}),
    "radial": ("radial", {}),
    "soloff": ("soloff", {}),
    "openptv": ("openptv", {}),
    "tsai": ("tsai", {}),
    "opencv": ("opencv", {}),
    "oracle": ("oracle", {}),
}
#: Eq. (7)'s two readings of the basis, in scaled and in raw pixels, at fixed orders P = Q (raw fits
#: with the conditioning guard off, to see what they give).
BASIS_METHODS = {f"paper_{basis}_{scaling}_{p}": ("paper", {"orders": (p,) * 4, "basis": basis, "scaling": scaling,
                                                           "max_condition": float("inf")})
                 for basis in ("tensor", "total") for scaling in ("image", "raw") for p in (2, 3, 4)}
METHODS.update(BASIS_METHODS)
_CORE = ("linear", "paper", "improved", "radial", "tsai", "opencv", "oracle")
_FIG4 = ("linear", "linear_m34", "linear_central", "paper", "paper_printed", "improved", "radial", "tsai", "opencv",
         "oracle")


@dataclass(frozen=True)
class SyntheticSetting:
    """A scenario (``lens`` factor, ``noise`` px, grid ``spacing`` mm, ``n_test`` test points drawn
    from the half-shifted grid, 0 for all of them) and where the test points are (``test``:
    ``"grid"``, ``"off"`` the faces by ``amount`` mm, or ``"extent"``: calibrated within
    ``amount`` mm of the block's corner, tested beyond)."""

    key: str
    methods: tuple
    lens: float = 1.0
    noise: float = 0.3
    spacing: float = 12.5
    n_test: int = 0
    test: str = "grid"
    amount: float = 0.0
    mechanism: bool = False


@dataclass(frozen=True)
class RealSetting:
    """A real data set (``data``: a key of :data:`~stereocal.real.REAL_DATA_SETS`), all of it judged
    by repeated k-fold (``split=None``), or calibrated on part and tested on the rest
    (``"level:<Z>"``: MyPTV's depth level Z held out; ``"border"``: bailus's outer corners);
    ``cameras`` picks some cameras."""

    key: str
    data: str
    split: str | None = None
    cameras: tuple | None = None


#: The field's own tools judged on every real set (issue 29): the Soloff volume polynomial (and OpenPTV).
FIELD_METHODS = ("soloff", "openptv")
LENSES = (0.0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2)
NOISES = (0.0, 0.1, 0.5, 1.0)
OFF_FACES = (10.0, 20.0, 40.0)
EXTENTS = (100.0, 150.0)
SELECTION_SPACINGS = (12.5, 25.0, 40.0)


def _synthetic() -> dict:
    out = {}

    def add(setting):
        out[setting.key] = setting

    add(SyntheticSetting("fig4", _FIG4, n_test=21))
    add(SyntheticSetting("fig4-typical", _FIG4, lens=0.2, n_test=21))
    for lens in LENSES:
        extra = ("paper_iterated", "paper_n50", "paper_n100", "paper_n200", "paper_all", "soloff", "openptv") if lens == 1.0 else ()
        add(SyntheticSetting(f"lens-{lens:g}", _FIG4 + extra, lens=lens, mechanism=lens == 1.0))
    for noise in NOISES:
        add(SyntheticSetting(f"noise-{noise:g}", _CORE, noise=noise))
    for d in OFF_FACES:
        add(SyntheticSetting(f"off-{d:g}", _CORE, test="off", amount=d))
    for e in EXTENTS:
        add(SyntheticSetting(f"extent-{e:g}", _CORE, test="extent", amount=e))
    add(SyntheticSetting("spacing-40", _CORE, spacing=40.0))
    add(SyntheticSetting("basis", tuple(BASIS_METHODS)))
    return out


SYNTHETIC = _synthetic()

REAL = {s.key: s for s in (
    RealSetting("real-bailus", "bailus"),
    RealSetting("real-bailus_dense", "bailus_dense"),
    RealSetting("real-myptv", "myptv"),
    RealSetting("real-heikkila", "heikkila"),
    RealSetting("real-myptv_pair", "myptv", cameras=(0, 1)),
    RealSetting("split-myptv_top", "myptv", split="level:0"),
    RealSetting("split-myptv_middle", "myptv", split="level:-6"),
    RealSetting("split-bailus_border", "bailus_dense", split="border"),
)}


@dataclass(frozen=True)
class UncertaintySetting:
    """A Monte Carlo check of the first-order propagation (:mod:`stereocal.uncertainty`): ``draws``
    calibrations of the rig at lens factor ``lens``, each method at fixed orders 4/4 and its central
    points as it picks them (``n_central`` requested)."""

    key: str
    lens: float
    draws: int
    methods: tuple = ("linear", "paper")
    n_central: int = 21


UNCERTAINTY = {s.key: s for s in (
    UncertaintySetting("unc-lens-0", 0.0, 1000),
    UncertaintySetting("unc-lens-0.2", 0.2, 200),
    UncertaintySetting("unc-lens-0.5", 0.5, 200),
    UncertaintySetting("unc-lens-1", 1.0, 200),
    UncertaintySetting("unc-lens-0-n100", 0.0, 200, ("paper",), 100),
    UncertaintySetting("unc-lens-1-n100", 1.0, 200, ("paper",), 100),
    UncertaintySetting("unc-lens-0-radial", 0.0, 200, ("radial",)),
    UncertaintySetting("unc-lens-1-radial", 1.0, 200, ("radial",)),
)}
#: Draws of an uncertainty setting run together in one task.
UNCERTAINTY_CHUNK = 50
#: Draws summed together in the per-point table; the intervals of the per-point statistics
#: resample these blocks (the test points of one draw share its calibration).
UNCERTAINTY_BLOCK = 10


def seeds_of(master_seed: int, n: int = N_SEEDS) -> list[int]:
    """The scenario seeds of a run: ``1000 * master_seed + k`` for ``k < n`` (disjoint across master seeds)."""
    return [1000 * int(master_seed) + k for k in range(n)]


def setting_text(key: str) -> str:
    """The ``setting`` column: what a row's numbers were measured on, in words."""
    if key.startswith("selection-"):
        n = int(key.split("-")[1])
        spacing = {808: 12.5, 214: 25.0, 90: 40.0}[n]
        return (f"synthetic rig, default lens, noise 0.3 px, {n} calibration points ({spacing:g} mm grid); "
                "orders chosen among 2-4 by each rule; judged on the half-shifted grid (all its points, own noise)")
    if key in UNCERTAINTY:
        u = UNCERTAINTY[key]
        return (f"synthetic rig, lens {u.lens:g}x default, noise 0.3 px, grid 12.5 mm; orders 4/4 fixed, "
                f"{u.n_central} central points requested; {u.draws} draws, each calibrated and propagated; test: every "
                "15th half-shifted grid point")
    if key in SYNTHETIC:
        s = SYNTHETIC[key]
        test = {"grid": ("21 half-shifted grid points (the paper's protocol)" if s.n_test == 21
                         else "every half-shifted grid point"),
                "off": f"grid points {s.amount:g} mm in front of the faces",
                "extent": f"calibrated within {s.amount:g} mm of the block's corner, tested beyond"}[s.test]
        noise = f"noise {s.noise:g} px" if s.noise else "no noise (every seed gives the same numbers)"
        orders = ("the paper's method at fixed orders, raw fits without the conditioning guard" if key == "basis"
                  else "paper's orders by 5-fold CV")
        return (f"synthetic rig, lens {s.lens:g}x default, {noise}, grid {s.spacing:g} mm; {orders}; test: {test}")
    r = REAL[key]
    cams = "" if r.cameras is None else f", cameras {'+'.join(str(c + 1) for c in r.cameras)}"
    split = {None: "every point, held out by the default scheme", "level:0": "calibrated on levels Z = -6, -12, "
             "tested on the top level Z = 0", "level:-6": "calibrated on levels Z = 0, -12, tested on Z = -6",
             "border": "calibrated on the corners within 80 % of the largest distance from the left image's "
                       "centre, tested on the outer ones"}[r.split]
    return f"real data set {r.data}{cams}: {split}"
