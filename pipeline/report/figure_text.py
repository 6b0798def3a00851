"""Texts of the report's matplotlib figures placed and written without the costly parts of
matplotlib's text: what a reader sees is the same (the recordings' field maps draw theirs
with Pillow, :mod:`pipeline.recording.field_maps`).

matplotlib 3.11 lays out and renders every text glyph by glyph in Python; two of its habits
cost a picture more than they show (measured on the shipped runs, issue 22):

* before drawing a titled axes it lays out the y tick labels of that axes and its twins once
  more, only to move the title up should an offset text ("1e-5", "+1.76e1") stand under it —
  10-30 % of a figure's processor time: :func:`fix_titles` leaves the title where it stands
  (where matplotlib leaves it too) unless the figure has such an offset text;
* a log axis labels its decades in mathtext (``$\\mathdefault{10^{-4}}$``), parsed by a
  grammar for each label: :func:`plain_log_labels` writes the same labels as plain text with
  Unicode superscripts (10⁻⁴, 2×10⁻²), about 15 % of the error panel.

Neither imports matplotlib at module level: the report imports this module only to draw.
"""

from __future__ import annotations

import functools
import re

__all__ = ["fix_titles", "plain_log_labels", "plain_math"]

#: superscript digits and signs of Unicode (DejaVu Sans, matplotlib's font, has them all)
_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def fix_titles(fig) -> None:
    """Keep every title of ``fig`` at the top of its axes (plus its pad) at the next draw,
    without the check that measures the axes' tick labels again (:mod:`pipeline.report.figure_text`).

    The check only moves a title above an x axis drawn at the top or a y axis's offset text.
    The pictures here have their x axes at the bottom; the offset text of each y axis is
    found without drawing (its formatter on the ticks the axis will draw), and a figure that
    has one keeps matplotlib's placement for all its titles.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure, its data drawn and its limits set (call right before saving or drawing).
    """
    offset = False
    for ax in fig.axes:
        formatter = ax.yaxis.get_major_formatter()
        formatter.set_locs(ax.yaxis.get_majorticklocs())
        offset = offset or (ax.yaxis.offsetText.get_visible() and bool(formatter.get_offset()))
    for ax in fig.axes:
        # matplotlib's own switch (set_title(..., y=...) sets it off; None is "place it")
        ax._autotitlepos = None if offset else False


def plain_math(label: str) -> str:
    """A log formatter's mathtext label as plain text: ``$\\mathdefault{2\\times10^{-2}}$``
    -> ``2×10⁻²``, ``$\\mathdefault{10^{3}}$`` -> ``10³``, ``$\\mathdefault{0.1}$`` -> ``0.1``
    (minus signs as U+2212, as mathtext draws them); any other text unchanged."""
    m = re.fullmatch(r"\$\\mathdefault\{(.*)\}\$", label)
    if m is None:
        return label
    body = m.group(1).replace(r"\times", "×")
    body = re.sub(r"\^\{(-?\d+)\}", lambda e: e.group(1).translate(_SUPERSCRIPT), body)
    return body.replace("-", "−")


@functools.cache
def _log_labels_class():
    from matplotlib.ticker import LogFormatterSciNotation

    class LogLabels(LogFormatterSciNotation):
        """matplotlib's labels of a log axis (the same ticks labelled) as plain text
        (:func:`plain_math`)."""

        def __call__(self, x, pos=None):
            return plain_math(super().__call__(x, pos))

    return LogLabels


def plain_log_labels(axis) -> None:
    """Label the log axis ``axis`` (``ax.xaxis`` after ``set_xscale("log")``) as its scale
    does by default (``LogFormatterSciNotation`` on the major and minor ticks), in plain
    text (:func:`plain_math`) instead of mathtext."""
    labels = _log_labels_class()
    axis.set_major_formatter(labels(10))
    axis.set_minor_formatter(labels(10, labelOnlyBase=False))
