"""Where a label goes: inside its region of a chart, as far from the region's boundary as its size allows.

A region's centroid can lie outside it (a crescent between two loci), and
even its deepest cell (the sample point of :func:`gearsym.analysis.chart.regions_of`)
leaves a wide label across a nearby locus or off the axes. :func:`label_cell`
places a label of a given size, in raster cells, where it fits: among the cells
where the label's box, centred there, covers only cells of its region (beyond
the axes counts as outside), the one farthest from the region's boundary, the
distance measured in the label's own half-widths; where it fits nowhere, the
cell whose box covers the most cells of the region (then the farthest from the
boundary), so that it reaches over the boundary least. :func:`place_region_labels`
measures each label of a drawn chart and moves it there.
"""

from __future__ import annotations

import math

import numpy as np


def label_cell(region_map: np.ndarray, region: int, half: tuple[float, float],
               occupied: np.ndarray | None = None) -> tuple[int, int, bool] | None:
    """``(iy, ix, fits)``: the cell of ``region`` in ``region_map`` where a label of half-widths ``half`` (cells
    along x, cells along y) is centred, and whether its box lies on cells of the region only there; ``None`` if the
    region has no cell. Cells ``occupied`` (by the labels placed before) count as outside the region, and a box
    that must reach over the boundary avoids them.

    Examples
    --------
    >>> m = np.full((9, 9), -1); m[:2, :] = 0; m[:, :2] = 0   # an L: its centroid, cell (2, 2), is outside it
    >>> iy, ix, fits = label_cell(m, 0, (2.5, 0.5))          # a label five cells wide and one high
    >>> fits, m[iy, ix - 2:ix + 3].tolist()                   # lies on cells of the region only
    (True, [0, 0, 0, 0, 0])
    >>> label_cell(m, 0, (2.5, 1.5))[2]                      # three high: it fits nowhere
    False
    >>> label_cell(m, 1, (1.0, 1.0)) is None
    True
    """
    from scipy import ndimage

    region_map = np.asarray(region_map)
    mask = region_map == region
    if not mask.any():
        return None
    taken = np.zeros(mask.shape, dtype=bool) if occupied is None else np.asarray(occupied, dtype=bool)
    hx, hy = max(float(half[0]), 0.5), max(float(half[1]), 0.5)
    kx, ky = math.ceil(hx - 0.5), math.ceil(hy - 0.5)   # a box of half-width h about a cell's centre: k cells a side
    rows, cols = np.nonzero(mask)   # the region's bounding box, and every cell a box centred in it can cover
    y0, y1 = max(rows.min() - ky - 1, 0), min(rows.max() + ky + 2, mask.shape[0])
    x0, x1 = max(cols.min() - kx - 1, 0), min(cols.max() + kx + 2, mask.shape[1])
    own = np.pad(mask[y0:y1, x0:x1] & ~taken[y0:y1, x0:x1], 1)   # beyond the map is outside too
    blocked = np.pad(taken[y0:y1, x0:x1], 1).astype(float)
    depth = ndimage.distance_transform_edt(own, sampling=(1.0 / hy, 1.0 / hx))
    window = (2 * ky + 1, 2 * kx + 1)
    n = window[0] * window[1]
    covered = np.rint(ndimage.uniform_filter(own.astype(float), size=window, mode="constant", cval=0.0) * n)
    overlap = np.rint(ndimage.uniform_filter(blocked, size=window, mode="constant", cval=0.0) * n)
    # the most free cells of the region under the box (all of them where it fits), the fewest labels', the deepest
    score = covered - 2.0 * overlap + depth / (depth.max() + 1.0)
    centres = own if own.any() else np.pad(mask[y0:y1, x0:x1], 1)
    score[~centres] = -np.inf
    jy, jx = np.unravel_index(int(np.argmax(score)), score.shape)
    return int(jy - 1 + y0), int(jx - 1 + x0), bool(covered[jy, jx] == n)


def place_region_labels(ax, labels, region_map: np.ndarray, box: tuple[tuple[float, float], tuple[float, float]],
                        *, smallest: float = 6.0):
    """Move each ``(region id, text)`` of ``labels`` to the point of its region where it fits
    (:func:`label_cell`), measured in the axes as drawn now (call it after the layout is done). A label that
    fits nowhere in its region at its size is set a point smaller at a time, down to ``smallest`` points, until
    it fits; if it never does, it is set at ``smallest`` where it reaches over the boundary least. The labels are
    placed in turn, each off the cells of those before it (the first, of the largest region, where it fits).

    ``box``: ``((xlo, xhi), (ylo, yhi))``, the parameter box that ``region_map`` (rows along y from ``ylo``,
    columns along x from ``xlo``) rasterises.
    """
    if not labels or region_map.size == 0:
        return
    fig = ax.figure
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    frame = ax.get_window_extent(renderer)
    ny, nx = region_map.shape
    (xlo, xhi), (ylo, yhi) = box
    cell_w, cell_h = frame.width / nx, frame.height / ny
    occupied = np.zeros(region_map.shape, dtype=bool)   # the cells under the labels placed so far
    for region, text in labels:
        patch = text.get_bbox_patch()
        extent = (patch if patch is not None else text).get_window_extent(renderer)
        size = text.get_fontsize()
        sizes = [size] + [s for s in np.arange(math.ceil(size) - 1, smallest - 0.5, -1.0) if s < size]
        found = None   # (cell, font size): the first size that fits, else the smallest
        for s in sizes:   # the box scales with the type (its padding is a fraction of the font size)
            half = (extent.width * s / size / 2 / cell_w, extent.height * s / size / 2 / cell_h)
            cell = label_cell(region_map, region, half, occupied)
            if cell is None:
                break
            found = (cell, s, half)
            if cell[2]:
                break
        if found is not None:
            (iy, ix, _), s, (hx, hy) = found
            kx, ky = math.ceil(max(hx, 0.5) - 0.5), math.ceil(max(hy, 0.5) - 0.5)
            occupied[max(iy - ky, 0):iy + ky + 1, max(ix - kx, 0):ix + kx + 1] = True
            text.set_fontsize(s)
            text.set_position((xlo + (ix + 0.5) * (xhi - xlo) / nx, ylo + (iy + 0.5) * (yhi - ylo) / ny))


__all__ = ["label_cell", "place_region_labels"]
