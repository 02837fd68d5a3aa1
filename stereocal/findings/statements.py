"""The study's findings in words: the README's "What the study found" and notebook 09's findings.

Each statement is a title and a template whose numbers and directions are
fields naming rows of ``data/findings.csv`` (:mod:`.text`); nothing here is a
number of its own, except the paper's printed values.
"""

from __future__ import annotations

__all__ = ["STATEMENTS"]

_BETTER = "better than|worse than|indistinguishable from"

STATEMENTS: list[tuple[str, str]] = [
    ("The gain is the lens.",
     "On a rig built from the paper's printed cameras, the paper's method's mean 3-D error on held-out points, as a "
     "multiple of the linear model's, is {r:lens-0:paper/linear} with a perfect lens (it is {v:lens-0:paper/linear|"
     + _BETTER + "} the linear model it corrects), {r:lens-0.2:paper/linear} with a typical lens (a fifth of the "
     "default), {r:lens-0.6:paper/linear} at 0.6 of the default and {r:lens-1:paper/linear} with the default, a "
     "strong barrel lens (30 seeds each; the whole curve is "
     "`05_error_vs_lens`). The default lens was chosen so that one reading of the paper's Fig. 4 matches: the "
     "paper's DLT then has a mean 3-D error of {r:fig4:linear_m34} mm on 21 test points, against the printed "
     "1.8684 mm; read instead as the signed bias of the DLT fitted on the central points (appendix A1), the "
     "printed number matches no lens (that DLT's signed mean is {r:fig4:linear_central.signed_mean} mm)."),
    ("The central claim reproduces with a strong lens, and only partly with a typical one.",
     "On the paper's protocol (21 held-out test points, orders chosen by cross-validation, 30 seeds), with the "
     "default lens the paper's method's error is {r:fig4:paper/linear_m34} times the paper's DLT's "
     "({v:fig4:paper/linear_m34|" + _BETTER + "} it) and {r:fig4:paper/tsai} times Tsai's two-step method's "
     "({v:fig4:paper/tsai|" + _BETTER + "} it), with linear least squares only. Its "
     "printed orders (3/2, 3/3) give {r:fig4:paper_printed/paper} times the error of the cross-validated ones. With "
     "the typical lens it is still {v:fig4-typical:paper/linear_m34|" + _BETTER + "} the DLT "
     "({r:fig4-typical:paper/linear_m34}) but {v:fig4-typical:paper/tsai|" + _BETTER + "} Tsai "
     "({r:fig4-typical:paper/tsai}): the paper's claim over Tsai needs the strong lens."),
    ("Its weak point is its first step, and choosing it by cross-validation repairs most of it.",
     "With its first step fitted to the 21 points nearest the image centre, the method's error is "
     "{r:lens-1:paper/oracle} times the noise floor (the true cameras' error) with the default lens. Fitting it to 50 central points instead gives "
     "{r:lens-1:paper_n50/paper} times the error of 21 ({v:lens-1:paper_n50/paper|" + _BETTER + "} them); 100 are "
     "{v:lens-1:paper_n100/paper_n50|" + _BETTER + "} 50 ({r:lens-1:paper_n100/paper_n50}); iterating the steps "
     "changes little ({r:lens-1:paper_iterated/paper}). The improved variant, whose central points and orders "
     "are chosen by cross-validation, reaches {r:lens-1:improved/oracle;.3f} times the floor with the default lens, "
     "{r:lens-0.2:improved/oracle;.3f} with the typical one and {r:spacing-40:improved/oracle;.3f} with 90 "
     "calibration points; OpenCV, whose lens model is the one the rig was simulated with, "
     "{r:lens-1:opencv/oracle;.3f}."),
    ("Off the calibration surfaces it degrades, because its camera is the first step's.",
     "The refit of eq. (8) moves M by {e:lens-1:paper.refit_change;.1e} (largest relative change): the corrected "
     "points are the projections of the first step's M, so step 3 returns that M, and its camera centre stays "
     "{r:lens-1:paper.centre_error_refit;.1f} mm from the truth (the first step's: "
     "{r:lens-1:paper.centre_error_initial;.1f} mm; OpenCV's: {r:lens-1:opencv.centre_error_refit;.2f} mm). The method is "
     "that pinhole camera plus a 2-D warp onto its image, right on the surfaces the warp was fitted on. As a multiple of "
     "the linear model's error, its error grows from {r:lens-1:paper/linear} on the faces to "
     "{r:off-10:paper/linear} 10 mm in front of them, "
     "{r:off-20:paper/linear} at 20 mm ({v:off-20:paper/linear|" + _BETTER + "} the linear model) and "
     "{r:off-40:paper/linear} at 40 mm ({v:off-40:paper/linear|" + _BETTER + "} it), while OpenCV's physical model "
     "stays at {r:off-40:opencv/oracle;.3f} times the floor. In the image, calibrated within 150 mm of the block's "
     "corner and tested beyond, the paper's method is {v:extent-150:paper/opencv|" + _BETTER + "} OpenCV "
     "({r:extent-150:paper/opencv})."),
    ("On measured cameras the polynomial holds its own.",
     "Held out by repeated 5-fold cross-validation (10 draws of the folds; leave-one-out on bailus's 26 labelled "
     "corners), as the calibrate command does by default: the paper's method's RMS error is "
     "{r:real-bailus:paper/linear} times the linear model's on bailus, {r:real-bailus_dense:paper/linear} on its "
     "211 corners, {r:real-myptv:paper/linear} on MyPTV's three cameras ({v:real-myptv:paper/linear|" + _BETTER
     + "} the linear model) and {r:real-heikkila:paper/linear} on Heikkila's camera (reprojection in the observed "
     "image). The improved variant is {v:real-bailus_dense:improved/opencv|" + _BETTER + "} OpenCV on the dense "
     "bailus corners ({r:real-bailus_dense:improved/opencv}), {v:real-myptv:improved/opencv|" + _BETTER + "} it on "
     "MyPTV ({r:real-myptv:improved/opencv}) and {v:real-heikkila:improved/opencv|" + _BETTER + "} it on "
     "Heikkila's camera ({r:real-heikkila:improved/opencv}). Tsai's two-step method with its principal point at "
     "the image centre is {v:real-bailus_dense:tsai/linear|" + _BETTER + "} the linear model on the dense bailus "
     "corners and {v:real-myptv:tsai/linear|" + _BETTER + "} it on MyPTV."),
    ("Extrapolation in the image: it fails where no calibration point was, but not always worse than OpenCV.",
     "Calibrated on MyPTV's two deeper levels and tested on the top one, whose pixels reach beyond the image region "
     "the calibration covered, the paper's method's RMS error is {r:split-myptv_top:paper/linear;.0f} times the "
     "linear model's. At the border of bailus's strong wide-angle lens (calibrated on the inner corners, tested "
     "on the 19 outer ones), it is {v:split-bailus_border:paper/opencv|" + _BETTER + "} OpenCV "
     "({r:split-bailus_border:paper/opencv}), whose radial terms extrapolate worse there."),
    ("Choosing orders on the calibration points is optimistic only on small sets.",
     "Each rule's own estimate of the RMS error of the orders it picks, divided by those orders' held-out RMS on "
     "the half-shifted grid (30 seeds): the paper's rule (the calibration points themselves) "
     "{r:selection-808:in-sample_estimate/held-out} with 808 points, "
     "{r:selection-214:in-sample_estimate/held-out} with 214 and {r:selection-90:in-sample_estimate/held-out} with "
     "90; 5-fold cross-validation {r:selection-808:cv_estimate/held-out}, {r:selection-214:cv_estimate/held-out} "
     "and {r:selection-90:cv_estimate/held-out} (pessimistic: each fold calibrates on 80 % of the points). Both "
     "rules pick equally good orders with 808 and 214 points; with 90, the paper's rule picks orders "
     "{v:selection-90:in-sample/cv|" + _BETTER + "} cross-validation's ({r:selection-90:in-sample/cv;.3f})."),
    ("Every reconstructed point can carry an error bar, which holds where the model does and misses the lens's bias.",
     "Pixel noise propagated to first order through the linear model's and the paper's least-squares steps "
     "(notebook 08) gives each reconstructed point a covariance. On a lens-free rig the paper's method's 95 % "
     "ellipsoids hold {r:unc-lens-0:paper.coverage95;.3f} of the true points, the linear model's "
     "{r:unc-lens-0:linear.coverage95;.3f} (1,000 draws). With the default lens they hold "
     "{r:unc-lens-1:paper.coverage95;.3f} and {r:unc-lens-1:linear.coverage95;.3f}: what the covariance misses is "
     "bias. The first step's camera-centre error is noise with the paper's few central points "
     "({e:unc-lens-1:paper.centre_error_L;.1f} mm from the truth against a propagated standard deviation of "
     "{e:unc-lens-1:paper.centre_sd_L;.1f} mm) and lens bias with 100 ({e:unc-lens-1-n100:paper.centre_error_L;.1f} "
     "against {e:unc-lens-1-n100:paper.centre_sd_L;.1f} mm)."),
    ("The paper's published numbers are not self-consistent.",
     "Its focal lengths are (nearly) the row norms of its matrices, not their focal lengths, one entry of its "
     "left matrix is misprinted, its coefficient vectors fit no reading of eq. (7), and its Fig. 4 statistics "
     "describe a bias that a least-squares DLT does not produce (appendix A1). Building the rig from the audited "
     "values instead changes neither the ranking of the methods nor the orders chosen (A1)."),
    ("The speed claim is half true.",
     "The per-camera fit at fixed orders is many times faster than `cv2.calibrateCamera`, but the 81-combination "
     "sweep that chooses its orders costs from a fraction of one OpenCV call to a few, growing with the number of "
     "points (appendix A2 measures it on this machine; timings are not in the findings table)."),
]
