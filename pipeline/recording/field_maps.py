"""Space–time fields as pictures a reviewer reads: η(z, t) and v_z(r, t) at mid-tube over the
judged part, drawn with their axes in physical units (time in seconds of the cycle, z and r in
mm) and a colour scale with its unit; their title is the name of the view that shows them.

Rerun's tensor view shows a field's values on hover but no axis values and no colour scale;
the recording keeps the tensors (``/fields/...``) for that and adds these pictures
(``/field_maps/...``), which its blueprint shows first.
"""

from __future__ import annotations

import functools

import numpy as np

from ..runfolder import SimulatedRun

__all__ = ["FIELD_MAPS", "field_map"]

#: entity name -> (title (of the view that shows the picture), colour-bar label, factor from SI,
#: what is down the y axis)
FIELD_MAPS = {
    "eta_zt": ("wall displacement η(z, t)", "η [mm]", 1e3, "z [mm]"),
    "vz_rt": ("axial velocity v_z(r, t) at mid-tube", "v_z [m/s]", 1.0, "r [mm]"),
}


def field_map(
    sim: SimulatedRun, judged: np.ndarray, name: str, width_px: int = 560, height_px: int = 360
) -> np.ndarray:
    """One field of ``sim`` over its judged part as an RGB picture.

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
    _, bar, factor, ylabel = FIELD_MAPS[name]
    t = sim.time_s[judged]
    t = t - t[0]
    if name == "eta_zt":
        values, y = sim.eta_zt_m[judged] * factor, sim.z_m * 1e3
    else:
        values, y = sim.vz_mid_m_s[judged] * factor, sim.r_m * 1e3
    canvas, ax, colorbar = _canvas(width_px, height_px)
    for old in list(ax.collections):
        old.remove()
    ax.ignore_existing_data_limits = True  # the limits of this field only, as on a new figure
    # rows of the picture: y (z or r) up; columns: time across, as the time series
    mesh = ax.pcolormesh(t, y, values.T, shading="nearest", cmap="viridis")
    colorbar.update_normal(mesh)
    colorbar.set_label(bar)
    ax.set_xlabel("time in the judged cycle [s]")
    ax.set_ylabel(ylabel)
    canvas.draw()
    rgba = np.asarray(canvas.buffer_rgba())
    return np.array(rgba[..., :3])  # a copy: the next picture draws into the same buffer


@functools.cache
def _canvas(width_px: int, height_px: int):
    """One figure of this size for every picture of the process, as (canvas, axes, colour
    bar): its axes, colour bar and tick artists are made once and each picture replaces only
    the field and the texts (about 60 % of the processor time of a new figure; the picture is
    the same, tests/test_recording.py)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    dpi = 100
    fig = Figure(figsize=(width_px / dpi, height_px / dpi), dpi=dpi)
    ax = fig.subplots()
    first = ax.pcolormesh([0.0, 1.0], [0.0, 1.0], np.zeros((2, 2)), shading="nearest", cmap="viridis")
    colorbar = fig.colorbar(first, ax=ax, pad=0.02)
    # no title: the view that shows the picture is named with it (rerun_writer.blueprint), and
    # drawing it cost a tenth of the picture's processor time; the field takes its room
    fig.subplots_adjust(left=0.13, right=0.97, bottom=0.15, top=0.96)
    return FigureCanvasAgg(fig), ax, colorbar
