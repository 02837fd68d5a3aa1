"""The study's findings in words: the README's "What the study found" and notebook 10's findings.

Each statement is a title and a template whose numbers and directions are
fields naming rows of ``data/findings.csv`` (:mod:`.text`); nothing here is a
number of its own, except the paper's printed values.
"""

from __future__ import annotations

from ..verdict import PHRASES

__all__ = ["STATEMENTS"]

_BETTER = "|".join(PHRASES)

STATEMENTS: list[tuple[str, str]] = [
    ("The gain is the lens.",
     "The paper's method's held-out 3-D error is {r:lens-0:paper/linear} times the linear model's with a "
     "perfect lens ({v:lens-0:paper/linear|" + _BETTER + "} it), {r:lens-0.2:paper/linear} with a typical lens and "
     "{r:lens-1:paper/linear} with the default, strong one (30 seeds). The default lens was chosen to match "
     "Fig. 4 read as a mean error: the DLT's {r:fig4:linear_m34} mm against the printed 1.8684 mm (notebook 04)."),
    ("The central claim reproduces with a strong lens, and only partly with a typical one.",
     "With the default lens, on the paper's protocol, its error is {r:fig4:paper/linear_m34} times the DLT's "
     "({v:fig4:paper/linear_m34|" + _BETTER + "} it) and {r:fig4:paper/tsai} times Tsai's "
     "({v:fig4:paper/tsai|" + _BETTER + "} it); its printed orders give {r:fig4:paper_printed/paper} times the "
     "error of cross-validated ones. With the typical lens it is {v:fig4-typical:paper/linear_m34|" + _BETTER
     + "} the DLT ({r:fig4-typical:paper/linear_m34}) but {v:fig4-typical:paper/tsai|" + _BETTER + "} Tsai "
     "({r:fig4-typical:paper/tsai})."),
    ("Its weak point is its first step, and choosing it by cross-validation repairs most of it.",
     "With the default lens and 21 central points its error is {r:lens-1:paper/oracle} times the noise floor "
     "(the true cameras'); 50 give {r:lens-1:paper_n50/paper} times that ({v:lens-1:paper_n50/paper|" + _BETTER
     + "} 21). Choosing central points and orders by cross-validation, the improved variant reaches "
     "{r:lens-1:improved/oracle;.3f}, and {r:spacing-40:improved/oracle;.3f} with 90 calibration points; OpenCV, "
     "whose lens model simulated the rig, {r:lens-1:opencv/oracle;.3f}."),
    ("Off the calibration surfaces it degrades, because its camera is the first step's.",
     "With the default lens the refit of eq. (8) changes M by a relative {e:lens-1:paper.refit_change;.1e}, so "
     "its camera centre stays {r:lens-1:paper.centre_error_refit;.1f} mm from the truth. Its error ratio to the "
     "linear model grows from {r:lens-1:paper/linear} on the faces to {r:off-20:paper/linear} 20 mm in front "
     "({v:off-20:paper/linear|" + _BETTER + "} it) and {r:off-40:paper/linear} at 40 mm "
     "({v:off-40:paper/linear|" + _BETTER + "} it); OpenCV stays at {r:off-40:opencv/oracle;.3f} times the floor."),
    ("A first step from every point, still linear, repairs the camera.",
     "Tsai's radial alignment constraint in linear form (the method radial, notebook 06) puts the first step's "
     "camera centre {r:lens-1:radial.centre_error_initial;.1f} mm from the truth, against the paper's "
     "{r:lens-1:paper.centre_error_initial;.1f} mm. On the faces its error is {r:lens-1:radial/oracle;.3f} times the "
     "noise floor ({v:lens-1:radial/improved|" + _BETTER + "} the improved variant, {r:lens-1:radial/improved;.3f}); "
     "20 mm in front {r:off-20:radial/oracle} times and at 40 mm {r:off-40:radial/oracle} (the paper's method "
     "{r:off-20:paper/oracle} and {r:off-40:paper/oracle}), still {v:off-40:radial/opencv|" + _BETTER + "} OpenCV "
     "({r:off-40:radial/opencv}), whose lens model generated the data. With no lens it is "
     "{r:lens-0:radial/linear;.3f} times the linear model's error. On measured cameras it is "
     "{v:real-myptv:radial/paper|" + _BETTER + "} the paper's method on MyPTV ({r:real-myptv:radial/paper}) but "
     "{v:real-bailus_dense:radial/paper|" + _BETTER + "} it on bailus's 211 corners "
     "({r:real-bailus_dense:radial/paper}) and {v:real-heikkila:radial/paper|" + _BETTER + "} it on Heikkila's "
     "({r:real-heikkila:radial/paper}), so it is offered beside calibrate's default methods, not in their place."),
    ("On measured cameras the polynomial helps where the lens is strong, and not on MyPTV's mild one.",
     "Held out by repeated 5-fold cross-validation, its RMS error is {r:real-bailus_dense:paper/linear} times the "
     "linear model's on bailus's 211 corners, {r:real-myptv:paper/linear} on MyPTV ({v:real-myptv:paper/linear|"
     + _BETTER + "} it) and {r:real-heikkila:paper/linear} on Heikkila's camera (in reprojection). On MyPTV it is "
     "{v:real-myptv:paper/opencv|" + _BETTER + "} OpenCV ({r:real-myptv:paper/opencv}), and with two of its three "
     "cameras {v:real-myptv_pair:paper/linear|" + _BETTER + "} the linear model ({r:real-myptv_pair:paper/linear}). "
     "The improved "
     "variant is {v:real-bailus_dense:improved/opencv|" + _BETTER + "} OpenCV on bailus "
     "({r:real-bailus_dense:improved/opencv}), {v:real-myptv:improved/opencv|" + _BETTER + "} it on MyPTV "
     "({r:real-myptv:improved/opencv}) and {v:real-heikkila:improved/opencv|" + _BETTER + "} it on Heikkila's "
     "({r:real-heikkila:improved/opencv})."),
    ("The field's own tools: OpenPTV's camera is no better than OpenCV's, and the Soloff polynomial needs a target "
     "with depth.",
     "OpenPTV's model, run by its own library (optv), is {v:lens-1:openptv/opencv|" + _BETTER + "} OpenCV on the "
     "synthetic rig ({r:lens-1:openptv/opencv;.4f}) and {v:real-myptv_pair:openptv/opencv|" + _BETTER + "} it on two "
     "of MyPTV's cameras ({r:real-myptv_pair:openptv/opencv}), but {v:real-myptv:openptv/opencv|" + _BETTER +
     "} it with all three ({r:real-myptv:openptv/opencv}) and {v:real-bailus_dense:openptv/opencv|" + _BETTER +
     "} it on bailus's 211 corners ({r:real-bailus_dense:openptv/opencv}). The Soloff polynomial of PIV and proPTV (19 terms in X, Y, Z) is {v:real-myptv:soloff/paper|" + _BETTER +
     "} the paper's method on MyPTV's three planes ({r:real-myptv:soloff/paper}), which determine all its terms, "
     "but {v:real-bailus_dense:soloff/paper|" + _BETTER + "} it on bailus's two planes "
     "({r:real-bailus_dense:soloff/paper}, 4 terms undetermined) and on Heikkila's ({r:real-heikkila:soloff/paper}); "
     "on the synthetic cube, whose X*Y*Z term vanishes, it is {r:lens-1:soloff/oracle} times the noise floor."),
    ("Extrapolation in the image: it fails where no calibration point was, but not always worse than OpenCV.",
     "Tested beyond the calibrated image region, its RMS error is "
     "{r:split-myptv_top:paper/linear;.0f} times the linear model's on MyPTV's top level; it is "
     "{v:extent-150:paper/opencv|" + _BETTER + "} OpenCV beyond a synthetic target within 150 mm of the block's "
     "corner ({r:extent-150:paper/opencv}) but {v:split-bailus_border:paper/opencv|" + _BETTER + "} it on "
     "bailus's outer corners ({r:split-bailus_border:paper/opencv})."),
    ("Choosing orders on the calibration points is optimistic only on small sets.",
     "A rule's estimate of its orders' RMS error, divided by their held-out RMS, is "
     "{r:selection-808:in-sample_estimate/held-out} with 808 points and {r:selection-90:in-sample_estimate/held-out} "
     "with 90 for the paper's rule (the calibration points themselves), {r:selection-808:cv_estimate/held-out} and "
     "{r:selection-90:cv_estimate/held-out} for 5-fold cross-validation (pessimistic). With 90 points the paper's "
     "rule picks orders {v:selection-90:in-sample/cv|" + _BETTER + "} cross-validation's "
     "({r:selection-90:in-sample/cv;.3f})."),
    ("Every reconstructed point can carry an error bar, which holds where the model does and misses the lens's bias.",
     "With pixel noise propagated to first order (notebook 09), a lens-free rig's 95 % ellipsoids hold "
     "{r:unc-lens-0:paper.coverage95;.3f} of the true points (the paper's method) and "
     "{r:unc-lens-0:linear.coverage95;.3f} (the linear model); with the default lens they hold "
     "{r:unc-lens-1:paper.coverage95;.3f} and {r:unc-lens-1:linear.coverage95;.3f}."),
    ("The paper's published numbers are not self-consistent.",
     "Its focal lengths are (nearly) its matrices' row norms, one entry is misprinted, its coefficients fit no "
     "reading of eq. (7), and Fig. 4 describes a bias no least-squares DLT produces; the audited values change "
     "neither the methods' ranking nor the orders chosen (appendix A1)."),
    ("The speed claim is half true.",
     "A fit at fixed orders costs a fraction of one `cv2.calibrateCamera` call (the fraction depends on the "
     "machine and on the number of points: appendix A2 prints its run's), but the 81-combination sweep choosing "
     "the orders costs from a fraction of one OpenCV call to a few, more with more points (timed on one machine in "
     "appendix A2, not in the table)."),
]
