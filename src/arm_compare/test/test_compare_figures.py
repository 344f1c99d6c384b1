"""Figures and report: every figure is written as PNG and SVG, and each axis has a label with
its unit, each figure a title and a legend; the report links the figures and gives numbers.
Also: the embedded MotionComparison definition is the one in arm_interfaces, and the stick
figure's kinematics is bio_arm's."""

import numpy as np
import pytest

from arm_compare import compare_bags
from arm_compare import figures as fg
from arm_compare.bags import planar_points
from arm_compare.synthetic import write_demo

FIGURES = ("stick_figures", "angle_trajectories", "controls_emg", "convergence")


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    d = tmp_path_factory.mktemp("demo")
    pred, trials = write_demo(d / "in", task=7, trials=3)
    return compare_bags(pred, trials, d / "out")


def test_every_figure_in_png_and_svg(demo):
    assert set(demo.figures) == set(FIGURES)
    for name, paths in demo.figures.items():
        png, svg = paths
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000
        assert svg.read_text().lstrip().startswith("<?xml") and "<svg" in svg.read_text()


def _check_axes(fig, need_legend=True):
    axes = [a for a in fig.axes if a.get_label() != "<colorbar>"]
    assert fig.get_suptitle() or any(a.get_title() for a in axes)
    for a in axes:
        if not a.has_data():
            continue
        shared = [b for b in a.get_shared_y_axes().get_siblings(a) if b is not a]
        if not a.get_ylabel() and any(b.get_ylabel() for b in shared):
            continue    # y shared with a labelled axis beside it
        ylabel = a.get_ylabel()
        assert ylabel and "(" in ylabel, f"y axis without unit: {ylabel!r}"
    xlabels = [a.get_xlabel() for a in axes if a.get_xlabel()]
    assert xlabels and all("(" in x or x == "generation" for x in xlabels)   # a count
    if need_legend:
        assert fig.legends or any(a.get_legend() is not None for a in axes)


def test_figures_have_labels_units_titles_legends(demo):
    m = demo.metrics
    tau = np.linspace(0, 1, 101)
    pred = np.column_stack([np.linspace(-1.7, 1.3, 101), np.sin(np.pi * tau) + 0.3])
    info = {"task": 7, "task_name": "vertical_lift", "predicted_time": 0.715,
            "observed_time": 1.318, "time_ratio": 0.54, "trials": 3, "problem": "bio_lift"}
    fig, _ = fg.stick_figures(tau, pred, pred + 0.05, (0.33, 0.28), (0.3257, 0.2845), info)
    _check_axes(fig)
    assert "Fig. 4.6" in fig.get_suptitle() and "task 7" in fig.get_suptitle()
    assert fig.axes[0].get_xlabel() == "anterior x (m)"
    assert fig.axes[0].get_ylabel() == "vertical y (m)"
    cbar = [a for a in fig.axes if a.get_label() == "<colorbar>"]
    assert cbar and "normalised time" in cbar[0].get_ylabel()
    fg.close(fig)
    fig, _ = fg.angle_trajectories(tau, pred, pred, 0 * pred + 0.05, [pred], ["q1", "q2"], info,
                                   m["joints"], m["counter_movement"])
    _check_axes(fig)
    assert "(deg)" in fig.axes[0].get_ylabel() and "RMS" in fig.axes[0].get_title()
    labels = fig.axes[1].get_legend_handles_labels()[1]
    assert {"observed mean", "observed mean ± 1 SD", "prediction"} <= set(labels)
    fg.close(fig)
    acts = m["emg"]["actuators"]
    et = np.linspace(-0.25, 1.25, 151)
    bands = {"biceps_brachii": (et, np.exp(-(et - 0.1) ** 2 / 0.01) * 2e-4, 0 * et + 1e-5, 3)}
    fig, _ = fg.controls_and_emg(tau, np.zeros((101, 5)), list(acts), acts, bands, info)
    _check_axes(fig)
    assert "envelope (mV)" in [a.get_ylabel() for a in fig.axes]   # small volts shown as mV
    fg.close(fig)
    fig, _ = fg.convergence({"generation": np.arange(1, 6), "best_cost": np.array(
        [5, 3, 2, 1.5, 1.4]), "best_final_time": np.array([1, .9, .8, .75, .72])}, info)
    _check_axes(fig)
    assert fig.axes[1].get_ylabel() == "best final time (s)"
    fg.close(fig)


def test_report_ties_figures_and_numbers(demo):
    text = demo.report_path.read_text()
    for name in FIGURES:
        assert f"](figures/{name}.png)" in text
        assert (demo.report_path.parent / "figures" / f"{name}.png").is_file()
    m = demo.metrics
    assert "task 7 (vertical_lift)" in text
    assert f"{m['performance_time']['ratio']:.3f}" in text
    assert "| u2 | biceps | biceps_brachii |" in text
    assert "Counter-movement" in text


def test_stick_figure_kinematics_is_bio_arms():
    from arm_model.model import load_builtin
    model = load_builtin("bio_arm")
    p = model.parameter_values()
    l1, l2 = p["r3"] - p["r2"], p["r5"] - p["r4"]
    from arm_compare.compare import model_segment_lengths
    assert model_segment_lengths("bio_arm") == pytest.approx((l1, l2))
    for q in ([-np.pi / 2, 0.0], [0.3, 0.7], [1.35, 0.35], [-1.745, 0.314]):
        P = model.node_positions(np.array([q]))[0]
        pts = planar_points(q, l1, l2)
        for k, node in enumerate((1, 4, 7)):
            np.testing.assert_allclose(pts[k], P[model.nodes.index(node), :2], atol=1e-12)
