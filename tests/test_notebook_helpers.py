"""The helpers the study notebooks call for their conclusions, tables and figures (issue 22, item 2):
each checked against values written out by hand from small hand-made inputs."""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402

from stereocal import findings  # noqa: E402
from stereocal.audit.verdicts import Finding  # noqa: E402
from stereocal.errors import InputError  # noqa: E402
from stereocal.findings.text import field_ids  # noqa: E402
from stereocal.plots import (METHOD_COLORS, is_test, plain_claim, plain_finding_line, plot_coverage_and_bias,  # noqa: E402
                             plot_mean_with_floor, plot_ranking_panels, plot_trust_maps, use_study_style,
                             verdict_word)


def _table() -> pd.DataFrame:
    """Three rows of a findings table: two ratios with verdicts, one measurement without."""
    rows = [
        {"id": "s1:paper/linear", "quantity": "paper / linear", "estimate": 0.4213, "low": 0.3172, "high": 0.5549,
         "verdict": "lower", "n": 30, "scheme": "seeds"},
        {"id": "s1:paper/oracle", "quantity": "paper / oracle", "estimate": 1.4759, "low": 1.3706, "high": 1.6201,
         "verdict": "higher", "n": 30, "scheme": "seeds"},
        {"id": "s2:paper/oracle", "quantity": "paper / oracle", "estimate": 1.0049, "low": 0.9951, "high": 1.0152,
         "verdict": "equivalent", "n": 30, "scheme": "seeds"},
        {"id": "s1:paper.centre_error", "quantity": "centre error (mm)", "estimate": 34.567, "low": 30.01,
         "high": 39.2, "verdict": "", "n": 30, "scheme": "seeds"},
    ]
    t = pd.DataFrame(rows).set_index("id")
    t["draw_low"], t["draw_high"] = np.nan, np.nan
    return t


# --- findings.render's {w:NAME} fields, conclusion, ratio_grid -----------------------------------------------


def test_render_fills_words_of_the_run_beside_rows():
    text = findings.render("{r:s1:paper/linear} ({v:s1:paper/linear|better|worse|same|open}); orders {w:orders}, "
                           "mean {w:mean;.3f} mm of {w:n} values", _table(),
                           words={"orders": "left 4/4", "mean": 0.020149, "n": 63})
    assert text == "0.42 [0.32, 0.55] (better); orders left 4/4, mean 0.020 mm of 63 values"
    assert field_ids("{w:orders} {r:s1:paper/linear}") == ["s1:paper/linear"]
    with pytest.raises(InputError, match="no word 'orders'"):
        findings.render("{w:orders}", _table())
    with pytest.raises(InputError, match="no word 'other'"):
        findings.render("{w:other}", _table(), words={"orders": "x"})


def test_conclusion_renders_each_bullet_on_its_line():
    templates = {"99_test": ["- paper against the floor: {r:s1:paper/oracle} ({v:s1:paper/oracle|below|above|at|open}) it",
                             "- centre {e:s1:paper.centre_error;.1f} mm, {w:word}; elsewhere {v:s2:paper/oracle|a|b|c|d}"]}
    text = findings.conclusion("99_test", _table(), {"word": "seen"}, templates=templates)
    assert text == ("- paper against the floor: 1.48 [1.37, 1.62] (above) it\n"
                    "- centre 34.6 mm, seen; elsewhere c")
    assert findings.conclusion_ids(templates=templates) == {"s1:paper/oracle", "s2:paper/oracle"}
    with pytest.raises(InputError, match="no conclusion for notebook '98_none'"):
        findings.conclusion("98_none", _table(), templates=templates)


def test_every_conclusion_row_exists_and_keeps_its_verdict_in_a_reseeded_run():
    """The conclusions' directions were checked in the notebooks' code (tests/test_findings.py); they are
    held to the same rule here: each {v:ROW|...} row has the same verdict with master seed 1."""
    table, other = findings.load(), findings.load(1)
    cited = {rid for lines in findings.CONCLUSIONS.values() for line in lines for rid in field_ids(line)}
    assert cited and cited <= set(table.index)
    verdicts = findings.conclusion_ids()
    assert {"noise-1:paper/tsai", "real-myptv:paper/linear", "fig4-typical:paper/tsai"} <= verdicts
    assert [rid for rid in sorted(verdicts) if table.loc[rid, "verdict"] != other.loc[rid, "verdict"]] == []


def test_the_committed_conclusions_render_from_the_table():
    table = findings.load()
    text = findings.conclusion("07_real_data", table)
    from stereocal.findings.conclusions import CONCLUSIONS

    assert text.count("\n") == len(CONCLUSIONS["07_real_data"]) - 1  # one line per bullet
    assert text.startswith("- Against the linear model, the paper's method: bailus ")
    r = table.loc["real-bailus:paper/linear"]
    assert f"bailus {r['estimate']:.2f} [{r['low']:.2f}, {r['high']:.2f}]," in text
    with pytest.raises(InputError, match="no word"):
        findings.conclusion("04_fig4", table)  # its words come from the notebook's own seed


def test_ratio_grid_reads_the_rows_of_each_setting_and_method():
    table = _table()
    settings = {"first": "s1", "second": "s2"}
    numbers = findings.ratio_grid(table, {"first": "s1"}, ["paper"], reference="linear")
    assert numbers.loc["first", "paper"] == 0.4213 and list(numbers.columns) == ["paper"]
    text = findings.ratio_grid(table, settings, ["paper"], text=True)
    assert text.to_dict() == {"paper": {"first": "1.48 [1.37, 1.62]", "second": "1.005 [0.995, 1.015]"}}  # 3 decimals: 2 would print 1.00 [1.00, 1.02]
    with pytest.raises(InputError, match="no row 's2:paper/linear'"):
        findings.ratio_grid(table, settings, ["paper"], reference="linear", text=True)


# --- seed_curve, seed_ranking ----------------------------------------------------------------------------------


def _seeds() -> pd.DataFrame:
    rows = []
    for setting, shift in (("a", 0.0), ("b", 10.0)):
        for method, scale in (("m1", 1.0), ("m2", 2.0)):
            for seed, x in enumerate((1.0, 2.0, 3.0, 6.0)):
                rows.append({"setting": setting, "method": method, "statistic": "mean_dist", "seed": seed,
                             "value": scale * x + shift})
                rows.append({"setting": setting, "method": method, "statistic": "other", "seed": seed, "value": -1.0})
    return pd.DataFrame(rows)


def test_seed_curve_gives_each_setting_its_parameter_value():
    curve = findings.seed_curve(_seeds(), ["b", "a"], [0.5, 0.1], ["m2"])
    assert list(curve["setting"]) == ["b", "a"] and list(curve["value"]) == [0.5, 0.1]
    assert list(curve["mean"]) == [2 * 3.0 + 10.0, 2 * 3.0]  # the mean of 2, 4, 6, 12 (+10)
    assert (curve["low"] <= curve["mean"]).all() and (curve["mean"] <= curve["high"]).all()
    assert list(curve["n"]) == [4, 4]


def test_seed_ranking_names_methods_and_describes_settings():
    ranking = findings.seed_ranking(_seeds(), {"a": ("few", "strong"), "b": ("all", "weak")},
                                    {"m1": "first method", "m2": "second"}, columns=("protocol", "lens"))
    assert list(ranking["method"]) == ["first method", "second", "first method", "second"]
    assert list(ranking["protocol"]) == ["few", "few", "all", "all"]
    assert list(ranking["lens"]) == ["strong", "strong", "weak", "weak"]
    assert list(ranking["mean"]) == [3.0, 6.0, 13.0, 16.0]


# --- plain English verdicts -------------------------------------------------------------------------------------


def _finding(check, verdict="reproduces", claim="fig4_linear_mean: 均值为 1.868~4~mm", value=1.8649,
             reference=1.8684, tolerance=0.18684, unit="mm") -> Finding:
    return Finding(claim=claim, value=value, verdict=verdict, reference=reference, tolerance=tolerance, unit=unit,
                   check=check, topic="Fig. 4")


def test_plain_claim_translates_the_printed_words_and_drops_internal_keys():
    assert plain_claim("fig4_linear_mean: 均值为 1.868~4~mm") == "the mean is 1.8684 mm"
    assert plain_claim("fig4_corrected_min: 绝对误差分布在-1.0~1.0~mm 之间; order left P: 3 阶; "
                       "order right Q: 均取 3 阶") == ("the absolute error lies between -1.0 and 1.0 mm; "
                                                       "left camera, P: order 3; right camera, Q: order 3 (both directions)")
    tsai = "better than the two-step first-order model of its ref. [11] (Section 4, step 4)"
    assert plain_claim(tsai) == tsai
    with pytest.raises(InputError, match="no English"):
        plain_claim("fig4_other: 未翻译")


def test_a_check_that_cannot_fail_is_labelled_no_test():
    a = _finding("linear: mean 3-D error equals the printed mean (reading A; set by the study's choice of lens, "
                 "not a test of the method)")
    b = _finding("linear, central points: signed mean error per coordinate equals the printed mean (reading B)",
                 verdict="does not reproduce", value=-6.2293)
    assert not is_test(a) and is_test(b)
    assert verdict_word(a) == "matches" and verdict_word(b) == "does not reproduce"
    assert verdict_word(_finding("x, not a test", verdict="does not reproduce")) == "does not match"
    assert plain_finding_line(a) == ("[NO TEST] linear: mean 3-D error equals the printed mean (reading A; set by the "
                                     "study's choice of lens, not a test of the method): 1.86 mm (against 1.87 "
                                     "+-0.19 mm; the paper: the mean is 1.8684 mm)")
    assert plain_finding_line(b) == ("[DOES NOT REPRODUCE] linear, central points: signed mean error per coordinate "
                                     "equals the printed mean (reading B): -6.23 mm (against 1.87 +-0.19 mm; the "
                                     "paper: the mean is 1.8684 mm)")


def test_fig4_words_take_each_verdict_from_its_check():
    claim = "fig4_linear_min: 绝对误差在 0~3~mm 之间"
    checks = [_finding("paper: every coordinate's error lies in the printed corrected range", claim=claim),
              _finding("paper: signed mean error agrees with the printed mean", verdict="does not reproduce"),
              _finding("paper 3/2, 3/3: every coordinate's error lies in the printed corrected range",
                       verdict="does not reproduce", claim=claim),
              _finding("linear: most reconstructed coordinates are too large", verdict="does not reproduce"),
              _finding("linear: mean 3-D error equals the printed mean (reading A; not a test of the method)"),
              _finding("linear: every coordinate's error lies in the printed linear range", verdict="does not reproduce"),
              _finding("linear, central points: most reconstructed coordinates are too large"),
              _finding("linear, central points: signed mean error per coordinate equals the printed mean"),
              _finding("linear, central points: every coordinate's error lies in the printed linear range",
                       verdict="does not reproduce")]
    summary = pd.DataFrame({"signed mean": [0.0201, -6.2], "SE of mean": [0.0308, 1.0]}, index=["paper", "linear"])
    words = findings.fig4_words(checks, summary, cv_orders="left 4/4, right 4/4", n_coordinates=63)
    assert words == {"corrected_range": "reproduces", "printed_range": "does not reproduce",
                     "corrected_mean": "does not reproduce", "linear_mean": "matches",
                     "linear_too_large": "does not reproduce", "linear_range": "does not reproduce",
                     "central_mean": "reproduces", "central_too_large": "reproduces",
                     "central_range": "does not reproduce", "cv_orders": "left 4/4, right 4/4", "n_coordinates": 63,
                     "signed_mean": 0.0201, "se_of_mean": 0.0308}
    with pytest.raises(InputError, match="no check starts with 'tsai: every coordinate'"):
        findings.fig4_words(checks, summary, cv_orders="", n_coordinates=63, corrected="tsai")


# --- notebook display and figures -------------------------------------------------------------------------------


def test_use_study_style_sets_only_the_display_options_given():
    keys = ("display.precision", "display.width", "display.max_colwidth")
    before = {k: pd.get_option(k) for k in keys}
    try:
        use_study_style(precision=2, width=97)
        assert pd.get_option("display.precision") == 2 and pd.get_option("display.width") == 97
        assert pd.get_option("display.max_colwidth") == before["display.max_colwidth"]
        use_study_style()
        assert pd.get_option("display.precision") == 2  # no option given: none changed
        assert matplotlib.rcParams["svg.hashsalt"] == "stereocal"
    finally:
        for k, v in before.items():
            pd.set_option(k, v)


def test_plot_ranking_panels_draws_one_panel_per_protocol():
    table = pd.DataFrame({"method": ["linear", "paper", "linear", "paper"], "protocol": ["p1", "p1", "p2", "p2"],
                          "mean": [2.0, 0.5, 1.5, 0.4], "low": [1.8, 0.4, 1.4, 0.3], "high": [2.2, 0.6, 1.6, 0.5]})
    fig = plot_ranking_panels(table, panel="protocol", title="best? {}", logx=True, value="mean", low="low",
                              high="high", xlabel="error (mm)")
    try:
        axes = fig.axes
        assert [ax.get_title() for ax in axes] == ["best? p1", "best? p2"]
        assert all(ax.get_xscale() == "log" for ax in axes)
        assert axes[0].xaxis.get_major_formatter()(0.5, 0) == "0.5"
        markers = [line.get_xydata().tolist() for line in axes[1].lines if line.get_marker() not in ("|", "_")]
        assert markers == [[[1.5, 0.0]], [[0.4, 1.0]]]  # each method's mean at its row (caps left out)
    finally:
        plt.close(fig)


def test_plot_mean_with_floor_draws_the_means_their_ticks_and_the_floor():
    summary = pd.DataFrame({"mean": [0.5, 0.4, 0.45], "low": [0.45, 0.38, 0.43], "high": [0.6, 0.42, 0.47]})
    fig = plot_mean_with_floor(summary, ["21", "50", "all"], 0.2, label="paper", xlabel="points", title="how many?")
    try:
        ax = fig.axes[0]
        line, floor = ax.lines[0], ax.lines[-1]
        assert line.get_ydata().tolist() == [0.5, 0.4, 0.45] and line.get_color() == METHOD_COLORS["paper"]
        assert list(floor.get_ydata()) == [0.2, 0.2] and floor.get_linestyle() == "--"
        assert [t.get_text() for t in ax.get_xticklabels()] == ["21", "50", "all"]
        assert ax.get_title() == "how many?" and ax.get_ylabel() == "mean 3-D error (mm)"
    finally:
        plt.close(fig)


def test_plot_coverage_and_bias_draws_coverage_and_the_floored_bias():
    split = pd.DataFrame({"lens": [0.0, 1.0], "method": ["paper", "paper"], "coverage95": [0.95, 0.81],
                          "low": [0.94, 0.80], "high": [0.96, 0.82], "variance (mm^2)": [0.15, 0.13],
                          "bias^2 (mm^2)": [-0.001, 0.03]})
    fig = plot_coverage_and_bias(split, methods=("paper",), coverage_title="holds?", split_title="noise or bias?")
    try:
        ax_c, ax_s = fig.axes
        assert ax_c.lines[0].get_ydata().tolist() == [0.95, 0.81]
        assert [line.get_ydata().tolist() for line in ax_s.lines] == [[0.15, 0.13], [1e-5, 0.03]]
        assert ax_s.get_yscale() == "log" and (ax_c.get_title(), ax_s.get_title()) == ("holds?", "noise or bias?")
    finally:
        plt.close(fig)


def test_plot_trust_maps_draws_every_panel_and_the_calibrated_outline():
    square = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0], [5.0, 5.0]])
    t = pd.DataFrame({"u": [1.0, 2.0], "v": [3.0, 4.0], "sigma": [0.1, 0.2], "rms": [0.3, 5.0]})
    maps = {(m, d): t for m in ("linear", "paper") for d in (0.0, 20.0)}
    fig = plot_trust_maps(maps, square, title="trust?")
    try:
        panels, colorbar = fig.axes[:8], fig.axes[8:]
        assert len(colorbar) == 1 and fig._suptitle.get_text() == "trust?"
        assert panels[0].get_title() == "linear: propagated sigma (mm)"
        assert panels[7].get_title() == "paper: actual, 20 mm off (mm)"
        outline = panels[0].lines[1].get_xydata()
        assert len(outline) == 5 and (outline[0] == outline[-1]).all()  # the hull's 4 corners, closed
        assert {tuple(p) for p in outline} == {(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)}
        assert panels[3].collections[0].get_array().tolist() == [0.3, 5.0]  # the rms column, 20 mm off
        assert panels[0].yaxis_inverted()
        assert math.isclose(panels[0].collections[0].norm.vmin, 0.05)
    finally:
        plt.close(fig)


def test_a_ratio_is_printed_with_the_digits_its_interval_needs():
    """Two decimals, more for a ratio below 0.1 (two significant digits) and where two decimals would print the
    interval's ends as the estimate (issue 32: 0.0593 [0.0551, 0.0637] was printed 0.06 [0.06, 0.06])."""
    rows = pd.DataFrame([
        {"id": f"s:{k}", "quantity": "a / b", "estimate": e, "low": lo, "high": hi, "verdict": "lower", "n": 30,
         "scheme": "seeds", "draw_low": np.nan, "draw_high": np.nan}
        for k, (e, lo, hi) in enumerate([(0.0593, 0.0551, 0.0637), (0.42, 0.32, 0.55), (1.004, 1.003, 1.005),
                                         (0.99962, 0.99891, 1.00043), (0.0081, 0.0072, 0.0093)])]).set_index("id")
    text = [findings.render("{r:s:%d}" % k, rows) for k in range(5)]
    assert text == ["0.059 [0.055, 0.064]", "0.42 [0.32, 0.55]", "1.004 [1.003, 1.005]", "0.9996 [0.9989, 1.0004]",
                    "0.0081 [0.0072, 0.0093]"]
    assert findings.render("{r:s:0;.2f}", rows) == "0.06 [0.06, 0.06]"  # an explicit spec is kept
