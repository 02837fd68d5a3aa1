"""Tests of the audit of the paper's printed numbers (stereocal.audit, data/paper_values.csv)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from stereocal import audit
from stereocal.camera import Intrinsics, projection_matrix, rotation_from_axis_angle
from stereocal.correction import n_terms
from stereocal.errors import DataFileError
from stereocal.scene import (PAPER_INTRINSICS_LEFT, PAPER_INTRINSICS_RIGHT, PAPER_M_LEFT, PAPER_M_RIGHT,
                             Scenario)

VALUES = Path(__file__).resolve().parents[1] / "data" / audit.VALUES_FILE
#: A coarse block so that the synthetic checks stay fast.
SMALL = Scenario(spacing=25.0)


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
    assert ry["row_norm_diff_px"] == pytest.approx(-0.394, abs=1e-3)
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


def test_row_norm_findings_follow_the_rounding_rule(values):
    table = audit.findings(values, SMALL)
    rn = table[table["finding"].str.contains("is the row norm")]
    assert len(rn) == 3
    assert rn["finding"].str[:3].tolist() == ["M_l", "M_r", "M_r"]
    assert rn["verdict"].tolist() == ["consistent", "inconsistent", "inconsistent"]
    assert rn["finding"].str.contains("marginal").tolist() == [False, True, False]
    # the m21 that makes |m2| the printed alpha_y of M_r breaks v0, so m21 does not explain the gap
    assert "does not account" in rn["finding"].iloc[2]
    cond = audit.entry_conditions(values, "right", "m21")
    root = cond[cond["condition"].str.startswith("|m2| = printed") & (cond["m21"] < 0)].iloc[0]
    v0 = audit.intrinsics_comparison(values).query("camera == 'right' and parameter == 'v0'").iloc[0]
    assert abs(root["v0"] - v0["printed"]) > v0["rounding_px"]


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
    assert closed.loc["M_l as printed", "angle_r1_r2_deg"] == pytest.approx(103.91, abs=0.01)
    assert closed.loc["M_r as printed", "angle_r1_r2_deg"] == pytest.approx(90.12, abs=0.01)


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


def test_findings_have_verdicts(values):
    table = audit.findings(values, SMALL)
    assert set(table["verdict"]) <= {"consistent", "inconsistent", "undetermined"}
    assert {"consistent", "inconsistent"} <= set(table["verdict"])
    assert table["numbers"].str.len().min() > 0
