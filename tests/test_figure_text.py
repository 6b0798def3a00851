"""The texts of the pictures placed and written without matplotlib's costly paths
(pipeline.report.figure_text): the same picture where the text is the same, plain text for mathtext."""

from __future__ import annotations

import io

import numpy as np
import pytest

from pipeline.report.figure_text import fix_titles, plain_log_labels, plain_math


def _figure(y):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(4, 3), dpi=80)
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    ax.plot(np.linspace(0, 1, 20), y)
    ax.set_title("a title as wide as the axes are, nearly", fontsize=10)
    return fig, ax


def _pixels(fig) -> np.ndarray:
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba()).copy()


@pytest.mark.parametrize(
    "y",
    [np.linspace(80.0, 120.0, 20), 1e6 + np.linspace(0.0, 1e-3, 20)],  # no offset text; one ("+1e6")
    ids=["no-offset", "offset"],
)
def test_fixed_titles_stand_where_matplotlib_places_them(y):
    """A title kept fixed (fix_titles) is drawn where matplotlib's own placement puts it: at
    the top of the axes when the y axis has no offset text, and (placement kept) above the
    offset text when it has one."""
    auto, _ = _figure(y)
    fixed, ax = _figure(y)
    fix_titles(fixed)
    assert ax._autotitlepos is (None if y[0] > 1e5 else False)
    assert np.array_equal(_pixels(auto), _pixels(fixed))


def test_an_offset_text_under_the_title_moves_it():
    """The case fix_titles guards: with an offset text on the y axis, matplotlib moves the title
    up (a fixed title would stand on it)."""
    fig, ax = _figure(1e6 + np.linspace(0.0, 1e-3, 20))
    fig.canvas.draw()
    moved = ax.title.get_position()[1]
    ax._autotitlepos = False
    ax.title.set_y(1.0)
    fig.canvas.draw()
    assert ax.yaxis.offsetText.get_text() and moved > 1.0 == ax.title.get_position()[1]


@pytest.mark.parametrize(
    "mathtext, plain",
    [
        (r"$\mathdefault{10^{-4}}$", "10⁻⁴"),
        (r"$\mathdefault{10^{3}}$", "10³"),
        (r"$\mathdefault{2\times10^{-2}}$", "2×10⁻²"),
        (r"$\mathdefault{0.1}$", "0.1"),
        (r"$\mathdefault{-10^{12}}$", "−10¹²"),
        ("", ""),
        ("not math", "not math"),
    ],
)
def test_log_labels_in_plain_text(mathtext, plain):
    assert plain_math(mathtext) == plain


def test_plain_log_labels_label_the_same_ticks():
    """A log axis labelled in plain text has its labels on the ticks matplotlib's default
    formatter labels, each the plain form of that label."""
    labels = {}
    for plain in (False, True):
        fig, ax = _figure(np.geomspace(1e-3, 30.0, 20))
        ax.set_yscale("log")
        if plain:
            plain_log_labels(ax.yaxis)
        fig.canvas.draw()
        labels[plain] = [
            (t.get_position()[1], t.get_text()) for t in ax.yaxis.get_ticklabels(which="both") if t.get_text()
        ]
        fig.savefig(io.BytesIO(), format="png")
    assert len(labels[False]) >= 4
    assert labels[True] == [(y, plain_math(s)) for y, s in labels[False]]
