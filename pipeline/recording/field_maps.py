"""Space–time fields as pictures a reviewer reads: η(z, t) and v_z(r, t) at mid-tube over the
judged part, drawn with their axes in physical units (time in seconds of the cycle, z and r in
mm) and a colour scale with its unit; their title is the name of the view that shows them.

Rerun's tensor view shows a field's values on hover but no axis values and no colour scale;
the recording keeps the tensors (``/fields/...``) for that and adds these pictures
(``/field_maps/...``), which its blueprint shows first.

The pictures are drawn with NumPy (the field, each pixel the colour of the sample nearest its
centre, as matplotlib's ``pcolormesh(shading="nearest")``; axes, ticks, colour bar) and Pillow
(the texts, in matplotlib's DejaVu Sans), not on a matplotlib figure: a figure laid out and
drew its ~25 texts glyph by glyph in Python, about 0.13 s of processor time a picture (the
shipped runs have 34), and its import about 0.5 s more in the recording's worker; a picture
here takes under 0.02 s (issue 22).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from ..runfolder import SimulatedRun
from .network_view import colour_scale

__all__ = ["FIELD_MAPS", "field_map", "nice_ticks", "plot_box"]

#: entity name -> (title (of the view that shows the picture), colour-bar label, factor from SI,
#: what is down the y axis)
FIELD_MAPS = {
    "eta_zt": ("wall displacement η(z, t)", "η [mm]", 1e3, "z [mm]"),
    "vz_rt": ("axial velocity v_z(r, t) at mid-tube", "v_z [m/s]", 1.0, "r [mm]"),
}

#: the text's size [px] (matplotlib's 10 pt at 100 dpi), the ticks' length and their labels'
#: distance from them [px]
FONT_PX, TICK_PX, PAD_PX = 14, 5, 4
INK, PAPER = (0, 0, 0), (255, 255, 255)


def nice_ticks(lo: float, hi: float, most: int) -> tuple[np.ndarray, list[str]]:
    """At most ``most`` + 1 round values inside [lo, hi] (steps 1, 2, 2.5 or 5 times a power
    of ten) and their labels with the decimals the step needs (minus signs as U+2212)."""
    raw = (hi - lo) / most
    mag = 10.0 ** math.floor(math.log10(raw))
    step = next(m * mag for m in (1.0, 2.0, 2.5, 5.0, 10.0) if m * mag >= raw * (1 - 1e-9))
    ticks = np.arange(math.ceil(lo / step - 1e-9), math.floor(hi / step + 1e-9) + 1) * step
    decimals = max(0, -math.floor(math.log10(step) + 1e-9)) + (1 if round(step / mag, 6) == 2.5 else 0)
    labels = [f"{v:.{decimals}f}".replace("-", "−") for v in ticks + 0.0]  # + 0.0: no "−0"
    return ticks, [s if s.strip("−0.") else s.lstrip("−") for s in labels]


def plot_box(width_px: int, height_px: int) -> tuple[int, int, int, int]:
    """Where a picture of this size [px] draws its field: left, top, right, bottom [px] (right
    and bottom excluded, the frame drawn on them); the margins hold the ticks' and axes' labels
    and the colour bar."""
    return round(0.13 * width_px), round(0.04 * height_px), width_px - 120, height_px - 54


def _edges(centres: np.ndarray) -> tuple[float, float, np.ndarray]:
    """The range of cells centred on ``centres`` (increasing) and their inner edges (midway)."""
    c = np.asarray(centres, float)
    if c.size == 1:
        return float(c[0] - 0.5), float(c[0] + 0.5), np.zeros(0)
    mid = 0.5 * (c[1:] + c[:-1])
    return float(c[0] - (mid[0] - c[0])), float(c[-1] + (c[-1] - mid[-1])), mid


def _nearest(edges: np.ndarray, lo: float, hi: float, n: int) -> np.ndarray:
    """The index of the cell under each of ``n`` pixel centres spread over [lo, hi]."""
    centres = lo + (np.arange(n) + 0.5) * (hi - lo) / n
    return np.searchsorted(edges, centres)


@functools.cache
def _font():
    """matplotlib's DejaVu Sans at :data:`FONT_PX` (the figures' font: the pictures alike)."""
    from pathlib import Path

    import matplotlib
    from PIL import ImageFont

    return ImageFont.truetype(str(Path(matplotlib.get_data_path()) / "fonts" / "ttf" / "DejaVuSans.ttf"), FONT_PX)


def _text(picture, xy: tuple[float, float], text: str, anchor: str, vertical: bool = False) -> None:
    """Write ``text`` on the Pillow picture at ``xy`` (Pillow's anchors: "rm" right-middle,
    "mt" middle-top, ...); ``vertical``: turned a quarter left, reading upwards, centred on xy."""
    from PIL import Image, ImageDraw

    if not vertical:
        ImageDraw.Draw(picture).text(xy, text, font=_font(), fill=INK, anchor=anchor)
        return
    x0, y0, x1, y1 = _font().getbbox(text, anchor="lt")
    mask = Image.new("L", (x1, y1))
    ImageDraw.Draw(mask).text((0, 0), text, font=_font(), fill=255, anchor="lt")
    mask = mask.transpose(Image.Transpose.ROTATE_90)
    picture.paste(INK, (round(xy[0] - mask.width / 2), round(xy[1] - mask.height / 2)), mask)


def field_map(
    sim: SimulatedRun, judged: np.ndarray, name: str, width_px: int = 560, height_px: int = 360
) -> np.ndarray:
    """One field of ``sim`` over its judged part as an RGB picture: the field over time
    (across) and z or r (up) on its value's colour scale (viridis over its range), the axes
    ticked in s and mm and labelled, the colour bar beside it ticked and labelled with its unit.

    Parameters
    ----------
    sim : SimulatedRun
        The simulation (its ``eta_zt_m`` (n_t, n_z + 1) on ``z_m``, and ``vz_mid_m_s``
        (n_t, n_r) on ``r_m``).
    judged : ndarray of bool
        The output times of the judged part (the last cycle, or the whole of a transient run).
    name : {"eta_zt", "vz_rt"}
        Which field (:data:`FIELD_MAPS`).
    width_px, height_px : int
        The picture's size [pixels].

    Returns
    -------
    ndarray of uint8, shape (height_px, width_px, 3)
    """
    from PIL import Image

    _, bar_label, factor, ylabel = FIELD_MAPS[name]
    t = sim.time_s[judged]
    t = t - t[0]
    if name == "eta_zt":
        values, y = sim.eta_zt_m[judged] * factor, sim.z_m * 1e3
    else:
        values, y = sim.vz_mid_m_s[judged] * factor, sim.r_m * 1e3
    lo, hi = float(np.min(values)), float(np.max(values))
    left, top, right, bottom = plot_box(width_px, height_px)
    bar_left, bar_right = right + 14, right + 30  # the colour bar's columns
    x_lo, x_hi, x_edges = _edges(t)
    y_lo, y_hi, y_edges = _edges(y)
    picture = np.full((height_px, width_px, 3), PAPER, dtype=np.uint8)
    # each pixel the colour of the sample nearest its centre (rows: y upwards)
    rows = _nearest(y_edges, y_lo, y_hi, bottom - top)[::-1]
    cols = _nearest(x_edges, x_lo, x_hi, right - left)
    picture[top:bottom, left:right] = colour_scale(values[np.ix_(cols, rows)].T, lo, hi)
    c_lo, c_hi = (lo, hi) if hi > lo else (lo - max(abs(lo), 1.0) * 0.05, hi + max(abs(hi), 1.0) * 0.05)
    shades = c_hi - (np.arange(bottom - top) + 0.5) * (c_hi - c_lo) / (bottom - top)
    picture[top:bottom, bar_left:bar_right] = colour_scale(shades, lo, hi)[:, None, :]
    for x0, x1 in ((left, right), (bar_left, bar_right)):  # the frames
        picture[[top - 1, bottom], x0 - 1 : x1 + 1] = INK
        picture[top - 1 : bottom + 1, [x0 - 1, x1]] = INK
    # as many ticks as matplotlib's default locator puts on such axes: two (y) or three (x) label
    # heights [pt] apart, at 100 dpi
    most_x, most_y = max(1, int((right - left) * 0.72 / 30)), max(1, int((bottom - top) * 0.72 / 20))
    marks = []  # (x, y of the text's anchor, label, anchor)
    for v, label in zip(*nice_ticks(x_lo, x_hi, most_x), strict=True):
        x = left + round((v - x_lo) / (x_hi - x_lo) * (right - left))
        picture[bottom : bottom + TICK_PX, x] = INK
        marks.append((x, bottom + TICK_PX + PAD_PX, label, "mt"))
    for v, label in zip(*nice_ticks(y_lo, y_hi, most_y), strict=True):
        yy = bottom - round((v - y_lo) / (y_hi - y_lo) * (bottom - top))
        picture[yy, left - TICK_PX : left] = INK
        marks.append((left - TICK_PX - PAD_PX, yy, label, "rm"))
    for v, label in zip(*nice_ticks(c_lo, c_hi, most_y), strict=True):
        yy = bottom - round((v - c_lo) / (c_hi - c_lo) * (bottom - top))
        picture[yy, bar_right : bar_right + TICK_PX] = INK
        marks.append((bar_right + TICK_PX + PAD_PX, yy, label, "lm"))
    out = Image.fromarray(picture)
    for x, yy, label, anchor in marks:
        _text(out, (x, yy), label, anchor)
    _text(out, ((left + right) / 2, bottom + TICK_PX + PAD_PX + FONT_PX + 6), "time in the judged cycle [s]", "mt")
    # the y axes' labels beside their widest tick label, as matplotlib places them (4 pt apart)
    widest = {a: max((_font().getlength(m[2]) for m in marks if m[3] == a), default=0.0) for a in ("rm", "lm")}
    reach = TICK_PX + PAD_PX + 6 + FONT_PX / 2
    _text(out, (left - reach - widest["rm"], (top + bottom) / 2), ylabel, "", vertical=True)
    _text(out, (bar_right + reach + widest["lm"], (top + bottom) / 2), bar_label, "", vertical=True)
    return np.asarray(out)
