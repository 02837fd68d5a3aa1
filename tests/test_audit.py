"""Tests of the audit of the paper's printed numbers (stereocal.audit, data/paper_values.csv).

Every finding is checked twice: on the transcription as it is, and on a copy
changed so that its verdict must flip (the verdicts are computed, not written).
"""

from __future__ import annotations

import csv
import dataclasses
import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from stereocal import audit
from stereocal.camera import Intrinsics, projection_matrix, rotation_from_axis_angle
from stereocal.polynomial import n_terms
from stereocal.errors import DataFileError, InputError
from stereocal.evaluation import error_statistics
from stereocal.plots import finding_line, findings_for_display, format_quantity
from stereocal.scene import (PAPER_INTRINSICS_LEFT, PAPER_INTRINSICS_RIGHT, PAPER_M_LEFT, PAPER_M_RIGHT,
                             Scenario)

VALUES = Path(__file__).resolve().parents[1] / "data" / audit.VALUES_FILE
#: A coarse block so that the synthetic checks stay fast.
SMALL = Scenario(spacing=25.0)
VERDICT_WORDS = {*audit.CONSISTENCY, *audit.REPRODUCTION, *audit.RESOLUTION}


@pytest.fixture(scope="module")
def values():
    return audit.load_paper_values(VALUES)


def _rows():
    with VALUES.open(newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def _write(path, rows):
    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=list(audit.COLUMNS), lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    return path


def _change(rows, changes, drop=(), add=()):
    """``rows`` with ``changes`` applied: ``(quantity, camera, index)`` -> a number (written as
    both value and printed text) or a dict of fields; keys in ``drop`` removed; ``add`` appended."""
    out = []
    for r in rows:
        key = (r["quantity"], r["camera"], r["index"])
        if key in drop:
            continue
        new = changes.get(key)
        if new is not None:
            r = {**r, **(new if isinstance(new, dict) else {"value": str(new), "printed_text": str(new)})}
        out.append(r)
    return out + [dict(a) for a in add]


@pytest.fixture()
def changed(tmp_path):
    """A loader of the transcription with some rows changed (:func:`_change`)."""
    names = (tmp_path / f"changed{i}.csv" for i in itertools.count())

    def load(changes=None, *, drop=(), add=()):
        return audit.load_paper_values(_write(next(names), _change(_rows(), changes or {}, drop, add)))
    return load


def _camera_values(tmp_path, K, R, t, *, decimals=3, corrupt=None):
    """The transcription with both cameras replaced by one consistent camera K [R | t].

    M is scaled to |m3| = 1 and written with ``decimals`` decimals, the
    intrinsics likewise; ``corrupt`` = ``{entry: value}`` overwrites entries of
    the left M after rounding.
    """
    M = projection_matrix(K, R, t)
    M = M / np.linalg.norm(M[2, :3])
    Mr = np.round(M, decimals)
    for name, x in (corrupt or {}).items():
        Mr[int(name[1]) - 1, int(name[2]) - 1] = x
    intr = {"alpha_x": K[0, 0], "alpha_y": K[1, 1], "u0": K[0, 2], "v0": K[1, 2]}
    rows = _rows()
    for r in rows:
        if r["quantity"] == "M":
            i, j = int(r["index"][1]) - 1, int(r["index"][2]) - 1
            M_use = Mr if r["camera"] == "left" else np.round(M, decimals)
            r["value"] = r["printed_text"] = f"{M_use[i, j]:.{decimals}f}"
        elif r["quantity"] in intr:
            r["value"] = r["printed_text"] = f"{intr[r['quantity']]:.{decimals}f}"
    return audit.load_paper_values(_write(tmp_path / "camera.csv", rows))


@pytest.fixture()
def camera():
    K = np.array([[3300.0, 0.0, 1510.0], [0.0, 3280.0, 1080.0], [0.0, 0.0, 1.0]])
    R = rotation_from_axis_angle([0.4, -0.6, 0.2])
    t = np.array([-10.0, 15.0, 430.0])
    return K, R, t


# ---------------------------------------------------------------- the transcription

def test_transcription_has_every_quantity(values):
    keys = set(zip(values["quantity"], values["camera"], values["index"]))
    assert set(audit.REQUIRED_QUANTITIES) <= keys
    assert values.attrs["path"].endswith("paper_values.csv")


def test_transcription_agrees_with_scene_constants(values):
    assert np.array_equal(audit.printed_matrix(values, "left"), PAPER_M_LEFT)
    assert np.array_equal(audit.printed_matrix(values, "right"), PAPER_M_RIGHT)
    assert audit.printed_intrinsics(values, "left") == PAPER_INTRINSICS_LEFT
    assert audit.printed_intrinsics(values, "right") == PAPER_INTRINSICS_RIGHT


def test_transcription_coefficients_and_orders(values):
    lengths = {n: len(audit.printed_coefficients(values, n)) for n in audit.COEFFICIENT_VECTORS}
    assert lengths == {"A1": 14, "B1": 9, "A2": 14, "B2": 14}
    assert audit.printed_orders(values) == {"left": {"P": 3, "Q": 2}, "right": {"P": 3, "Q": 3}}
    assert audit.coefficient_multiplier(values, "A1") == 1e-8
    assert audit.coefficient_multiplier(values, "B2") == 1e-4
    a1 = audit.printed_coefficients(values, "A1")
    assert a1[2] == -2841.157 and a1[5] == 5329.452 and a1[0] == 0.329
    a2 = audit.printed_coefficients(values, "A2")
    assert a2[7] == -0.0123 and a2[-1] == 0.0
    assert audit.printed_value(values, "fig4_linear_mean") == 1.8684
    assert audit.printed_value(values, "n_central_points") == 21
    assert audit.printed_value(values, "n_test_points") == 21
    assert audit.printed_value(values, "n_correction_parameters", "", "abstract") == 10


def test_transcription_flags_known_doubtful_tokens(values):
    flagged = audit.uncertain_tokens(values)
    keys = set(zip(flagged["quantity"], flagged["camera"], flagged["index"]))
    for key in [("M", "left", "m13"), ("M", "right", "m21"), ("A1", "left", "3"), ("A1", "left", "6"),
                ("B1", "left", "1"), ("A2", "right", "6"), ("B2", "right", "6"), ("B2", "right", "9"),
                ("fig4_corrected_mean", "", ""), ("working_distance", "", "")]:
        assert key in keys, key
    assert ("M", "left", "m23") not in keys
    m21 = flagged[(flagged["quantity"] == "M") & (flagged["camera"] == "right")].iloc[0]
    assert m21["printed_text"] == "-1 & 82.061" and m21["value"] == -182.061
    assert -1082.061 in m21["alternatives"]
    assert all(flagged["note"].str.len() > 0)


@pytest.mark.parametrize("change, message", [
    (lambda rows: rows.pop(0), "lacks required"),
    (lambda rows: rows[0].update(value="2 877.773"), "not a number"),
    (lambda rows: rows[0].update(value="inf"), "not a finite number"),
    (lambda rows: rows[0].update(uncertain="maybe"), "not true or false"),
    (lambda rows: rows[1].update(uncertain="true", note=""), "needs a note"),
    (lambda rows: rows.append(dict(rows[0])), "both define"),
    (lambda rows: [r.update(index="15") for r in rows if r["quantity"] == "A1" and r["index"] == "14"],
     "not numbered"),
    (lambda rows: rows[0].update(value=""), "needs a numeric value"),
])
def test_loader_rejects_bad_files(tmp_path, change, message):
    rows = _rows()
    change(rows)
    with pytest.raises(DataFileError, match=message):
        audit.load_paper_values(_write(tmp_path / "bad.csv", rows))


def test_loader_rejects_missing_file_and_columns(tmp_path):
    with pytest.raises(DataFileError, match="not found"):
        audit.load_paper_values(tmp_path / "none.csv")
    (tmp_path / "cols.csv").write_text("quantity,value\nM,1\n", encoding="utf-8")
    with pytest.raises(DataFileError, match="header lacks"):
        audit.load_paper_values(tmp_path / "cols.csv")


# ---------------------------------------------------------------- rounding helpers

def test_half_unit():
    assert audit.half_unit("2 & 877. & 773") == pytest.approx(5e-4)
    assert audit.half_unit("-0.012.3") == pytest.approx(5e-5)
    assert audit.half_unit("0") == 0.5
    assert audit.half_unit("\\alpha_x = 3586.967".split("=")[-1]) == pytest.approx(5e-4)


def test_rounding_spread_of_an_entry_is_its_half_unit():
    M = PAPER_M_RIGHT
    assert audit.rounding_spread(lambda A: A[0, 0], M, 5e-4) == pytest.approx(5e-4)
    assert audit.rounding_spread(lambda A: A[0, 0] - A[1, 1], M, 5e-4) == pytest.approx(1e-3)
    assert audit.rounding_spread(lambda A: A[0, 0], M, 5e-4, skip=("m11",)) == 0.0
    # several quantities from one evaluation: one spread each
    assert audit.rounding_spread(lambda A: [A[0, 0], A[0, 0] - A[1, 1]], M, 5e-4) == pytest.approx([5e-4, 1e-3])


# ---------------------------------------------------------------- a consistent camera

def test_consistent_camera_decomposes_to_its_intrinsics_and_a_rotation(camera):
    K, R, t = camera
    M = 7.3 * projection_matrix(K, R, t)
    cf = audit.closed_form_intrinsics(M)
    assert [cf[k] for k in ("alpha_x", "alpha_y", "u0", "v0")] == pytest.approx([3300, 3280, 1510, 1080])
    for intr in (None, Intrinsics.from_K(K)):
        r = audit.rotation_consistency(M, intr)
        assert r["max_dev"] < 1e-9
        assert r["angle_r1_r2_deg"] == pytest.approx(90.0)
        assert r["det"] == pytest.approx(1.0)
    rn = audit.row_norm_intrinsics(M / np.linalg.norm(M[2, :3]))
    assert rn["alpha_x"] == pytest.approx(np.hypot(3300, 1510))
    assert rn["alpha_y"] == pytest.approx(np.hypot(3280, 1080))


def test_audit_reports_no_inconsistency_for_a_consistent_camera(tmp_path, camera):
    values = _camera_values(tmp_path, *camera)
    table = audit.intrinsics_comparison(values)
    assert table["closed_form_consistent"].all()
    assert table["diff_px"].abs().max() < table["rounding_px"].min()
    rot = audit.rotation_table(values)
    assert rot["max_dev"].max() < 1e-3
    assert (rot["angle_r1_r2_deg"] - 90).abs().max() < rot["angle_rounding_deg"].max()
    assert audit.m3_norms(values)["unit_within_rounding"].all()


def test_entry_conditions_recover_a_corrupted_entry(tmp_path, camera):
    K, R, t = camera
    M = projection_matrix(K, R, t)
    M = M / np.linalg.norm(M[2, :3])
    true_m13 = M[0, 2]
    values = _camera_values(tmp_path, K, R, t, decimals=9, corrupt={"m13": M[1, 2]})
    assert audit.closed_form_intrinsics(audit.printed_matrix(values, "left"))["u0"] != pytest.approx(1510, abs=1)
    cond = audit.entry_conditions(values, "left", "m13")
    for label in ("r1.r3 = 0", "zero skew", "r1.r2 = 0 with"):
        row = cond[cond["condition"].str.contains(label, regex=False)]
        assert len(row) == 1 and row["m13"].iloc[0] == pytest.approx(true_m13, abs=1e-4), label
    for label in ("|r1| = 1", "closed-form alpha"):
        roots = cond[cond["condition"].str.startswith(label)]["m13"]
        assert len(roots) == 2 and np.min(np.abs(roots - true_m13)) < 1e-4, label
    assert audit.plausible_m13(values) == pytest.approx(true_m13, abs=1e-4)
    fixed = audit.intrinsics_comparison(values, replace={"left": {"m13": true_m13}})
    assert fixed["closed_form_consistent"].all()


# ---------------------------------------------------------------- the paper's numbers

def test_printed_intrinsics_are_row_norms_not_closed_form(values):
    table = audit.intrinsics_comparison(values)
    right = table[table["camera"] == "right"].set_index("parameter")
    assert right.loc["alpha_x", "rel_diff"] == pytest.approx(-0.0947, abs=1e-3)
    assert not right.loc["alpha_x", "closed_form_consistent"]
    assert right.loc[["u0", "v0"], "closed_form_consistent"].all()
    # the row norms: within rounding for alpha_y of M_l; just outside it for alpha_x of M_r;
    # 0.39 px (hundreds of times the rounding) for alpha_y of M_r
    left = table[table["camera"] == "left"].set_index("parameter")
    assert left.loc["alpha_y", "row_norm_consistent"]
    assert abs(left.loc["alpha_y", "row_norm_diff_px"]) < left.loc["alpha_y", "row_norm_rounding_px"]
    rx, ry = right.loc["alpha_x"], right.loc["alpha_y"]
    assert not rx["row_norm_consistent"]
    assert 1 < abs(rx["row_norm_diff_px"]) / rx["row_norm_rounding_px"] < 1.5
    assert not ry["row_norm_consistent"]
    # |m2| of M_r written out from the printed entries (data/paper_values.csv: m21 = -182.061,
    # m22 = 3398.451, m23 = -72.017) minus the printed alpha_y = 3404.480: -0.3939 px. Both sides use
    # the same printed numbers, so they agree to round-off (1e-9 px on a 3404 px norm).
    by_hand = math.sqrt(182.061**2 + 3398.451**2 + 72.017**2) - 3404.480
    assert ry["row_norm_diff_px"] == pytest.approx(by_hand, abs=1e-9)
    assert abs(ry["row_norm_diff_px"]) > 100 * ry["row_norm_rounding_px"]
    # still far closer than the closed form
    assert abs(ry["row_norm_diff_px"]) < abs(ry["diff_px"]) / 100
    fl = audit.focal_length_hypothesis(values)
    assert fl["rel_diff"].abs().max() < 2e-3
    assert 4e-4 < fl["rel_diff"].abs().min() and fl["rel_diff"].abs().max() < 1e-3


def test_printed_focal_lengths_relative_to_the_closed_form(values):
    right = audit.intrinsics_comparison(values).query("camera == 'right'").set_index("parameter")
    # relative to the printed value (rel_diff) and relative to the closed form
    assert right.loc[["alpha_x", "alpha_y"], "rel_diff"].tolist() == pytest.approx([-0.0947, -0.0527], abs=1e-4)
    over = (right["printed"] - right["closed_form"]) / right["closed_form"]
    assert over[["alpha_x", "alpha_y"]].tolist() == pytest.approx([0.1046, 0.0556], abs=1e-4)


def test_row_norms_printed_as_alphas_pass_the_rounding_rule(tmp_path, camera):
    # a camera whose "printed" alpha are the row norms of its rounded M, themselves rounded:
    # the row-norm test must call every one of them consistent (the spread is not too tight)
    values = _camera_values(tmp_path, *camera)
    rows = _rows()
    for cam in ("left", "right"):
        M = audit.printed_matrix(values, cam)
        for name, i in (("alpha_x", 0), ("alpha_y", 1)):
            r = next(r for r in rows if r["quantity"] == name and r["camera"] == cam)
            r["value"] = r["printed_text"] = f"{np.linalg.norm(M[i, :3]):.3f}"
        for r in rows:
            if r["camera"] == cam and r["quantity"] in ("M", "u0", "v0"):
                same = values[(values["quantity"] == r["quantity"]) & (values["camera"] == cam)
                              & (values["index"] == r["index"])].iloc[0]
                r["value"] = r["printed_text"] = same["printed_text"]
    table = audit.intrinsics_comparison(audit.load_paper_values(_write(tmp_path / "rn.csv", rows)))
    alphas = table[table["parameter"].isin(["alpha_x", "alpha_y"])]
    assert alphas["row_norm_consistent"].all()
    assert not alphas["closed_form_consistent"].any()


def test_m13_of_the_left_matrix(values):
    m13 = audit.plausible_m13(values)
    assert -2095 < m13 < -2080
    cond = audit.entry_conditions(values, "left", "m13")
    unit = cond[cond["condition"].str.startswith("|r1| = 1")]
    assert len(unit) == 2
    # neither root of |r1| = 1 (printed intrinsics) restores orthogonality
    assert ((unit["angle_r1_r2_deg"] - 90).abs() > 1).all()
    assert (unit["printed_K_r1.r3"].abs() > 0.01).all()
    rot = audit.rotation_table(values)
    closed = rot[rot["R from"] == "closed form (M alone)"].set_index("reading")
    # The closed-form r1, r2 (ref. [9]) are m1, m2 with their m3 component removed
    # (u0 = m1.m3/|m3|^2): their angle, written out on the printed rows, is 103.91 deg for M_l
    # (its doubtful m13) and 90.12 deg for M_r. Same numbers both sides: equal to round-off.
    for reading, M in (("M_l as printed", PAPER_M_LEFT), ("M_r as printed", PAPER_M_RIGHT)):
        m1, m2, m3 = M[0, :3], M[1, :3], M[2, :3]
        r1, r2 = m1 - (m1 @ m3) / (m3 @ m3) * m3, m2 - (m2 @ m3) / (m3 @ m3) * m3
        angle = math.degrees(math.acos(r1 @ r2 / (np.linalg.norm(r1) * np.linalg.norm(r2))))
        assert closed.loc[reading, "angle_r1_r2_deg"] == pytest.approx(angle, abs=1e-9), reading
    # M_l is off by ~14 deg, hundreds of times what the printed rounding can move it (0.06 deg)
    left = closed.loc["M_l as printed"]
    assert abs(left["angle_r1_r2_deg"] - 90) > 100 * left["angle_rounding_deg"]


def test_m21_readings(values):
    table = audit.reading_table(values, "right", "m21")
    assert list(table["m21"]) == [-182.061, -1082.061, -1182.061]
    assert abs(table["v0"][0] - 1082.27) < 1
    assert (abs(table["v0"][1:] - 1082.27) > 400).all()


def test_coefficient_counts_equal_the_file(values):
    counts = audit.coefficient_counts(values).set_index("vector")
    for name in audit.COEFFICIENT_VECTORS:
        assert counts.loc[name, "printed"] == len(audit.printed_coefficients(values, name))
    assert counts.loc["A1", "tensor"] == n_terms(3, "tensor") == 16
    assert counts.loc["B1", "total"] == n_terms(2, "total") == 6
    assert counts.loc["B1", "fits_tensor"] and not counts.loc["A1", "fits_tensor"]
    assert counts.loc["all four", "printed"] == 51
    assert not counts["fits_abstract"].any()


def test_term_sizes(values):
    scaled = audit.term_sizes(values, "A2", coordinates="scaled")
    c = audit.printed_coefficients(values, "A2")[:len(scaled)] * 1e-8
    assert np.allclose(scaled["term_px"], np.abs(c))  # every monomial is 1 at the corner
    raw = audit.term_sizes(values, "B1", point=(2.0, 3.0), assignment="loops")
    assert list(zip(raw["i"], raw["k"]))[:4] == [(0, 0), (0, 1), (0, 2), (1, 0)]
    assert raw["monomial"][1] == 3.0 and raw["monomial"][3] == 2.0
    for name in audit.COEFFICIENT_VECTORS:
        study = audit.term_sizes(values, name)
        fav = audit.term_sizes(values, name, assignment="favourable")
        assert fav["term_px"].max() <= study["term_px"].max() * (1 + 1e-12)
        assert sorted(fav["position"]) == sorted(study["position"])  # same numbers, other monomials
    total = audit.term_sizes(values, "A1", basis="total")
    assert len(total) == 10 and total.attrs["n_unassigned"] == 4
    mags = audit.coefficient_magnitudes(values)
    raw_t = mags[(mags["basis"] == "tensor") & (mags["coordinates"] == "raw")]
    assert raw_t["too_coarse"].all()
    sc = mags[(mags["basis"] == "tensor") & (mags["coordinates"] == "scaled")].set_index("vector")
    assert sc.loc["A1", "negligible"] and sc.loc["A2", "negligible"]
    assert not sc.loc["B1", "negligible"]


def test_coefficient_profiles(values):
    prof = audit.coefficient_profiles(values).set_index("pair")
    assert "A1 vs B1" not in prof.index  # different lengths
    assert prof.loc["A2 vs B2", "log_correlation"] > 0.95
    assert prof.loc["A2 vs B2", "multiplier_ratio"] == pytest.approx(1e4)


def test_fig4_checks(values):
    checks = audit.fig4_checks(values).set_index("check")
    assert checks.loc["corrected: range reaches negative values", "holds"]
    assert checks.loc["linear: mean / upper end", "value"] == pytest.approx(1.8684 / 3)
    assert checks.loc["linear mean / |corrected mean|", "value"] == pytest.approx(1.8684 / 0.000546)
    chance = audit.fig4_mean_plausibility(values)
    assert (chance["chance"] < 0.01).all()
    assert chance["standard_error_mm"].iloc[0] == pytest.approx(1 / np.sqrt(3) / np.sqrt(21))


def test_least_squares_bias_is_small_on_the_fitted_points():
    table = audit.least_squares_bias(SMALL).set_index(["fitted on", "evaluated on"])
    own = table.loc[("all calibration points", "calibration points")]
    assert abs(own["mean_signed"]) < 0.1 * own["mean_distance"]
    assert abs(table.loc[("central points", "calibration points"), "mean_signed"]) > 10 * abs(own["mean_signed"])


def test_block_projection(values, camera):
    K, R, t = camera
    M = projection_matrix(K, R, t)
    p = audit.block_projection(M, SMALL)
    origin = np.flatnonzero(np.all(p["world"] == 0, axis=1))[0]
    assert np.allclose(p["uv"][origin], M[:2, 3] / M[2, 3])
    assert p["depth"][origin] == pytest.approx(430.0)
    table = audit.block_reprojection_table(values, SMALL)
    assert (table["inside_share"] > 0.9).all()
    assert table["origin_u"][0] == pytest.approx(664759.257 / 427.447)


# ---------------------------------------------------------------- findings: verdicts and how they are computed

def test_within_and_judge():
    assert audit.within(1.0004, 1.0, 5e-4) and not audit.within(1.0006, 1.0, 5e-4)
    assert audit.within((-0.5, 0.4), (-1.0, 1.0)) and not audit.within((-0.5, 1.2), (-1.0, 1.0))
    assert audit.within(0.95, audit.at_least(0.9)) and not audit.within(0.85, audit.at_least(0.9))
    assert audit.within(-3.0, audit.at_most(1.0)) and not audit.within(1.5, audit.at_most(1.0), 0.4)
    assert not audit.within(float("nan"), audit.at_least(0.0))
    assert audit.judge(2.0, 1.0, 0.5, audit.REPRODUCTION) == "does not reproduce"
    f = audit.compare(claim="c", value=np.float64(2.0), reference=(np.float64(1.0), math.inf), unit="px")
    assert f.verdict == "consistent" and type(f.value) is float and f.reference == (1.0, math.inf)
    with pytest.raises(dataclasses.FrozenInstanceError):
        f.verdict = "inconsistent"


#: (finding on the transcription, changes that must flip its verdict, its verdict as printed).
#: Readings: m13 = -2087.603 is the value the printed u0 implies; -1082.061 the first
#: alternative of m21; 3247.413 and 3404.086 the closed form and row norm of M_r.
FLIPS = {
    "scale": (lambda v: audit.scale_finding(v, "left"), {("M", "left", "m33"): 0.482}, "consistent"),
    "closed-form alpha_x": (lambda v: audit.intrinsic_finding(v, "right", "alpha_x"),
                            {("alpha_x", "right", ""): 3247.413}, "inconsistent"),
    "closed-form u0": (lambda v: audit.intrinsic_finding(v, "right", "u0"), {("u0", "right", ""): 1530.0},
                       "consistent"),
    "row-norm alpha_y of M_r": (lambda v: audit.intrinsic_finding(v, "right", "alpha_y", "row_norm"),
                                {("alpha_y", "right", ""): 3404.086}, "inconsistent"),
    "row-norm alpha_y of M_l": (lambda v: audit.intrinsic_finding(v, "left", "alpha_y", "row_norm"),
                                {("alpha_y", "left", ""): 3446.52}, "consistent"),
    "m21 accounts for the gap": (audit.m21_gap_finding, {("v0", "right", ""): 1078.5}, "inconsistent"),
    "focal lengths": (lambda v: audit.focal_length_finding(v, "left", "x"), {("alpha_x", "left", ""): 3620.0},
                      "consistent"),
    "skew of M_r": (lambda v: audit.skew_finding(v, "right", SMALL), {("M", "right", "m21"): -1082.061},
                    "consistent"),
    "skew of M_l": (lambda v: audit.skew_finding(v, "left", SMALL), {("M", "left", "m13"): -2087.603},
                    "inconsistent"),
    "m13 as printed": (lambda v: audit.entry_finding(v, "left", "m13"), {("M", "left", "m13"): -2087.603},
                       "inconsistent"),
    "m21 as printed": (lambda v: audit.entry_finding(v, "right", "m21"), {("M", "right", "m21"): -1082.061},
                       "consistent"),
    "m21 alternative": (lambda v: audit.entry_finding(v, "right", "m21", -1082.061), {("v0", "right", ""): 544.602},
                        "inconsistent"),
    "tensor counts": (lambda v: audit.basis_count_finding(v, "tensor"),
                      {"add": [{"quantity": n, "camera": c, "index": str(i), "printed_text": "0.001", "value": "0.001",
                                "unit": "", "uncertain": "false", "note": "", "alternatives": ""}
                               for n, c in (("A1", "left"), ("A2", "right"), ("B2", "right")) for i in (15, 16)]},
                      "inconsistent"),
    "total-degree counts": (lambda v: audit.basis_count_finding(v, "total"),
                            {"drop": [(n, c, str(i)) for n, c, keep in (("A1", "left", 10), ("B1", "left", 6),
                                                                        ("A2", "right", 10), ("B2", "right", 10))
                                      for i in range(keep + 1, 15)]}, "inconsistent"),
    "abstract count": (audit.abstract_count_finding, {("n_correction_parameters", "", "abstract"): 51},
                       "inconsistent"),
    "rounding": (audit.rounding_finding, {("multiplier", audit.COEFFICIENT_VECTORS[n][0], n): 1e-20
                                          for n in audit.COEFFICIENT_VECTORS}, "inconsistent"),
    "favourable terms": (audit.favourable_finding, {("multiplier", audit.COEFFICIENT_VECTORS[n][0], n): 1e-12
                                                    for n in audit.COEFFICIENT_VECTORS}, "inconsistent"),
    "scaled u correction": (audit.scaled_u_finding, {("multiplier", "left", "A1"): 1e-4,
                                                     ("multiplier", "right", "A2"): 1e-4}, "inconsistent"),
    "multipliers": (audit.multiplier_finding, {("multiplier", "right", "B2"): 1e-8}, "inconsistent"),
    "magnitude error": (audit.magnitude_error_finding, {("fig4_corrected_min", "", ""): 0.0}, "inconsistent"),
    "bias share": (audit.bias_share_finding, {("fig4_linear_mean", "", ""): 1.0}, "consistent"),
    "central bias": (lambda v: audit.central_bias_finding(v, SMALL), {("n_central_points", "", ""): 100000},
                     "consistent"),
    "mean resolution": (audit.mean_resolution_finding, {("fig4_corrected_mean", "", ""): -546.0}, "not resolvable"),
    "block inside": (lambda v: audit.block_inside_finding(v, "right", SMALL), {("M", "right", "m14"): 1625891.06},
                     "consistent"),
    "block size, printed m13": (lambda v: audit.block_size_finding(v, SMALL), {("M", "left", "m13"): -2087.603},
                                "inconsistent"),
    "block size, corrected m13": (lambda v: audit.block_size_finding(v, SMALL, corrected_m13=True),
                                  {("M", "right", "m11"): 6754.926}, "consistent"),
    "rig rotation": (lambda v: audit.rig_rotation_finding(v, "right"), {("M", "right", "m31"): 0.7}, "consistent"),
}
_OTHER = {"consistent": "inconsistent", "inconsistent": "consistent", "not resolvable": "resolvable"}


@pytest.mark.parametrize("name", FLIPS)
def test_each_finding_flips_when_its_data_changes(values, changed, name):
    check, change, verdict = FLIPS[name]
    assert check(values).verdict == verdict
    kwargs = change if {"add", "drop"} & set(change) else {"changes": change}
    assert check(changed(**kwargs)).verdict == _OTHER[verdict]


def test_findings_of_the_orthogonality_roots_flip_for_a_consistent_camera(tmp_path, camera, values):
    K, R, t = camera
    M = projection_matrix(K, R, t)
    consistent = _camera_values(tmp_path, K, R, t, decimals=9, corrupt={"m13": M[1, 2] / np.linalg.norm(M[2, :3])})
    for check in (audit.unit_root_finding, audit.alpha_centre_finding, lambda v: audit.unit_rows_finding(v, "left")):
        assert check(values).verdict == "inconsistent"
        assert check(consistent).verdict == "consistent"


def test_findings_hold_the_numbers_they_judge(values):
    m13 = audit.entry_finding(values, "left", "m13")
    assert m13.value == pytest.approx(audit.plausible_m13(values)) and m13.reference == -197.312
    assert m13.claim == "M left m13: -197. & 312" and m13.unit == "px"
    rx = audit.intrinsic_finding(values, "right", "alpha_x", "row_norm")
    assert rx.reference == 3586.967 and rx.value == pytest.approx(3586.9657, abs=1e-4)
    assert 1 < abs(rx.value - rx.reference) / rx.tolerance < 1.5  # just outside the rounding: marginal
    ry = audit.intrinsic_finding(values, "right", "alpha_y", "row_norm")
    assert ry.value - ry.reference == pytest.approx(-0.394, abs=1e-3) and abs(ry.value - ry.reference) > 100 * ry.tolerance
    gap = audit.m21_gap_finding(values)
    # by hand: |m2| = alpha_y (3404.480) gives m21 = +-sqrt(3404.480^2 - 3398.451^2 - 72.017^2) = +-189.284;
    # the closed-form v0 = m2.m3/|m3|^2 with m3 = (0.598, 0.366, 0.714) is 1303.84 for the positive root
    # and 1077.76 for the negative one, the nearer the printed v0 = 1082.27 (the reference)
    m3 = PAPER_M_RIGHT[2, :3]
    v0 = {s: np.array([s * math.sqrt(3404.480**2 - 3398.451**2 - 72.017**2), 3398.451, -72.017]) @ m3 / (m3 @ m3)
          for s in (1.0, -1.0)}
    nearest = min(v0.values(), key=lambda x: abs(x - 1082.27))
    assert gap.value == pytest.approx(nearest, abs=1e-6) and gap.reference == 1082.27
    assert abs(gap.value - gap.reference) > gap.tolerance and gap.verdict == "inconsistent"
    counts = audit.basis_count_finding(values, "tensor")
    assert (counts.value, counts.reference, counts.unit) == (1.0, 4.0, "vectors")
    assert audit.abstract_count_finding(values).value == 51
    assert audit.multiplier_finding(values).value == pytest.approx(1e4)
    resolution = audit.mean_resolution_finding(values)
    assert resolution.value == pytest.approx(audit.fig4_mean_plausibility(values)["mean_over_se"].max())
    # The block [0, 200]^3 seen as its three faces at the origin: their convex hull has the seven corners
    # other than (200, 200, 200) as vertices, and with every corner in front of the camera u = m1.X / m3.X
    # takes its extremes on them; the pixel width is the u-range of those corners (0.567 for the printed M_l)
    corners = np.array([c for c in itertools.product((0.0, SMALL.cube_size), repeat=3) if min(c) == 0.0])

    def width(M):
        p = np.column_stack([corners, np.ones(len(corners))]) @ M.T
        assert (p[:, 2] > 0).all()
        return np.ptp(p[:, 0] / p[:, 2])
    assert audit.block_size_finding(values, SMALL).value == pytest.approx(width(PAPER_M_LEFT) / width(PAPER_M_RIGHT),
                                                                          rel=1e-12)
    with pytest.raises(InputError, match="hypothesis"):
        audit.intrinsic_finding(values, "right", "u0", "row_norm")


@pytest.fixture(scope="module")
def findings_table(values):
    return audit.findings(values, SMALL)


def test_findings_table_collects_computed_verdicts(values, findings_table):
    t = findings_table
    # one row per check of audit.findings: scale 2, closed-form intrinsics 2 x 4, row norms 3, m21 gap 1,
    # focal lengths 2 x 2, skew 2, unit rows 2, m13 3, m21 readings 1 + its alternatives in the file,
    # basis counts 2, abstract count 1, coefficient magnitudes 4, Fig. 4 4, block inside 3, block size 2,
    # rig rotation 2 (46 with the two alternatives of m21)
    alternatives = len(audit.printed_row(values, "M", "right", "m21")["alternatives"])
    assert alternatives == 2
    assert list(t.columns) == audit.FINDING_COLUMNS
    assert len(t) == 2 + 8 + 3 + 1 + 4 + 2 + 2 + 3 + (1 + alternatives) + 2 + 1 + 4 + 4 + 3 + 2 + 2
    assert set(t["verdict"]) <= VERDICT_WORDS
    # the table's verdicts are those each finding gives alone: every check of FLIPS, whose verdicts on the
    # transcription the flip test establishes, is a row of the table with that verdict
    key = list(zip(t["topic"], t["check"], t["reference"].map(repr)))
    assert len(set(key)) == len(t)
    by_check = dict(zip(key, t["verdict"]))
    for name, (check, _, verdict) in FLIPS.items():
        f = check(values)
        assert by_check[(f.topic, f.check, repr(f.reference))] == verdict, name
    # only the resolution check speaks of resolvability, and FLIPS has it "not resolvable"
    assert (t["verdict"].isin(audit.RESOLUTION)).sum() == 1
    # every claim quotes printed tokens of the transcription
    texts = [x for x in values["printed_text"] if x]
    assert all(any(x in claim for x in texts) for claim in t["claim"])
    m21 = t[t["topic"] == "m21 of M_r"]
    assert m21["reference"].tolist()[1:] == [-182.061, -1082.061, -1182.061]
    assert m21["verdict"].tolist() == ["inconsistent", "consistent", "inconsistent", "inconsistent"]
    assert t.iloc[0].to_dict() == {k: v for k, v in dataclasses.asdict(audit.scale_finding(values, "left")).items()
                                   if k in audit.FINDING_COLUMNS}


# ---------------------------------------------------------------- Fig. 4: the printed values and the study's

def test_paper_fig4_is_read_from_the_transcription(values, changed):
    paper = audit.paper_fig4(values)
    assert paper.loc["linear", ["min", "max", "mean"]].tolist() == [0.0, 3.0, 1.8684]
    assert paper.loc["paper", ["min", "max"]].tolist() == [-1.0, 1.0]
    assert paper.loc["paper", "mean"] == pytest.approx(-0.546e-3)  # printed in um
    mm = changed({("fig4_corrected_mean", "", ""): {"unit": "mm"}, ("fig4_linear_max", "", ""): 2.5})
    assert audit.paper_fig4(mm).loc["paper", "mean"] == -0.546 and audit.paper_fig4(mm).loc["linear", "max"] == 2.5


def test_fig4_summary_definitions():
    e = {"a": np.array([[1.0, -2.0, 0.5], [0.5, 0.5, 0.5], [np.nan, 0.0, 0.0]])}
    s = audit.fig4_summary(e).loc["a"]
    assert np.isclose(s["signed mean"], 1.0 / 6) and np.isclose(s["share too large"], 5 / 6)
    assert s["min"] == -2.0 and s["max"] == 1.0
    assert np.isclose(s["SE of mean"], np.std([1.0, -2.0, 0.5, 0.5, 0.5, 0.5], ddof=1) / np.sqrt(6))
    stats = error_statistics(e["a"][:2], np.zeros((2, 3)))
    assert s["mean 3-D"] == pytest.approx(np.mean(np.linalg.norm(e["a"][:2], axis=1)))
    assert s["RMS 3-D"] == pytest.approx(stats["rms_dist"]) and s["mean |e|"] == pytest.approx(5 / 6)


@pytest.fixture(scope="module")
def paper_like():
    """Errors (mm) of 21 points that satisfy every printed claim, except the printed-orders fit."""
    rng = np.random.default_rng(4)
    corrected = rng.uniform(-0.3, 0.3, (21, 3))
    corrected -= corrected.mean()
    return {"linear": np.full((21, 3), 1.8684 / np.sqrt(3)) + rng.uniform(-0.05, 0.05, (21, 3)),
            "paper": corrected, "paper 3/2, 3/3": rng.uniform(-1.5, 1.5, (21, 3)), "tsai": 2 * corrected}


def test_fig4_verdict_on_errors_that_match_the_paper(values, paper_like):
    found = audit.fig4_verdict(audit.fig4_summary(paper_like), values, printed_orders="paper 3/2, 3/3")
    assert [f.verdict for f in found] == ["reproduces"] * 6 + ["does not reproduce", "reproduces"]
    assert all(isinstance(f, audit.Finding) and f.topic == "Fig. 4" for f in found)
    too_large, mean, linear_range, corrected_range, corrected_mean, better, orders, tsai = found
    assert too_large.value == 1.0 and too_large.reference == (0.5, math.inf)
    assert "线性模型下重建的坐标大部分比实际坐标偏大" in too_large.claim
    assert mean.reference == 1.8684 and mean.tolerance == pytest.approx(0.18684)
    assert linear_range.reference == (0.0, 3.0) and corrected_range.reference == (-1.0, 1.0)
    assert corrected_range.value == (paper_like["paper"].min(), paper_like["paper"].max())
    s = audit.fig4_summary(paper_like).loc["paper"]
    assert corrected_mean.reference == pytest.approx(-0.546e-3) and corrected_mean.tolerance == 2 * s["SE of mean"]
    assert better.value == pytest.approx(audit.fig4_summary(paper_like).loc["linear", "mean 3-D"] / s["mean 3-D"])
    assert "3 阶" in orders.claim and orders.value[1] > 1.0
    assert tsai.value == pytest.approx(2.0) and "[11]" in tsai.claim
    assert len(audit.fig4_verdict(audit.fig4_summary({k: paper_like[k] for k in ("linear", "paper")}), values)) == 6


def test_fig4_verdict_reads_the_central_points_model_as_a_signed_bias(values, paper_like):
    """Reading B: a row whose every coordinate is 1.87 mm too large matches the printed mean as a
    signed mean; the same errors with two coordinates in three flipped do not."""
    biased = {**paper_like, "central": np.full((21, 3), 1.8684) + np.linspace(-0.5, 0.5, 63).reshape(21, 3)}
    found = audit.fig4_verdict(audit.fig4_summary(biased), values, central="central")
    too_large, mean, linear_range = found[-3:]
    assert [f.verdict for f in found[-3:]] == ["reproduces"] * 3
    assert mean.value == pytest.approx(1.8684) and "reading B" in mean.check
    flipped = biased["central"] * np.where(np.arange(63).reshape(21, 3) % 3, -1.0, 1.0)  # two in three too small
    found = audit.fig4_verdict(audit.fig4_summary({**biased, "central": flipped}), values, central="central")
    assert all(f.verdict == "does not reproduce" for f in found[-3:])


@pytest.mark.parametrize("check, method, change", [
    (lambda s, v: audit.too_large_finding(s, v), "linear", lambda e: -e),
    (lambda s, v: audit.linear_mean_finding(s, v), "linear", lambda e: 2 * e),
    (lambda s, v: audit.range_finding(s, v, "linear", "linear"), "linear", lambda e: e + 2.5),
    (lambda s, v: audit.range_finding(s, v, "paper", "corrected"), "paper", lambda e: 4 * e),
    (lambda s, v: audit.corrected_mean_finding(s, v), "paper", lambda e: e + 0.2),
    (lambda s, v: audit.better_than_finding(s, v), "paper", lambda e: 10 * e),
], ids=["too large", "linear mean", "linear range", "corrected range", "corrected mean", "better than linear"])
def test_each_fig4_finding_flips_with_the_errors(values, paper_like, check, method, change):
    assert check(audit.fig4_summary(paper_like), values).verdict == "reproduces"
    worse = {**paper_like, method: change(paper_like[method])}
    assert check(audit.fig4_summary(worse), values).verdict == "does not reproduce"


def test_fig4_findings_flip_with_the_printed_values(values, changed, paper_like):
    s = audit.fig4_summary(paper_like)
    other = changed({("fig4_linear_max", "", ""): 1.0, ("fig4_linear_mean", "", ""): 3.0})
    assert audit.range_finding(s, other, "linear", "linear").verdict == "does not reproduce"
    assert audit.linear_mean_finding(s, other).verdict == "does not reproduce"


def test_the_study_linear_model_does_not_make_most_coordinates_too_large(default_data, values):
    from stereocal.experiments import fit_methods

    model = fit_methods(default_data, ["linear"])["linear"]
    errors = {"linear": model.reconstruct_points(default_data.test) - default_data.test.world}
    found = audit.too_large_finding(audit.fig4_summary(errors), values)
    assert found.verdict == "does not reproduce" and 0.2 < found.value < 0.45  # notebook 04: 32 %


# ---------------------------------------------------------------- showing findings (stereocal.plots)

def test_findings_are_formatted_only_for_display(findings_table):
    assert format_quantity(1.000456, 8.3e-4) == "1.00046" and format_quantity(2399.94, 2.35) == "2399.9"
    assert format_quantity((88.8047, 90.271), 1.0) == "88.8 to 90.3"
    assert format_quantity(audit.at_least(0.9)) == ">= 0.9" and format_quantity(audit.at_most(1.0)) == "<= 1"
    shown = findings_for_display(findings_table)
    assert shown.loc[0, "value"] == "1.00046" and shown.loc[0, "tolerance"] == "+-0.00083"
    assert isinstance(findings_table.loc[0, "value"], float)  # the table itself keeps numbers
    f = audit.entry_finding(audit.load_paper_values(VALUES), "left", "m13")
    assert finding_line(f) == ("[INCONSISTENT] " + f.check + ": -2087.6 px (against -197.3 +-4.9 px; the paper: "
                               "M left m13: -197. & 312)")
