"""A stability chart's regions (step 3 of :mod:`gearsym.analysis.chart`): the box rasterised, the cells a
locus passes through as walls, the connected sets of the other cells as regions."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from gearsym.analysis.chart import ChartLocus


def _walls(loci: Sequence[ChartLocus], box, resolution: int) -> np.ndarray:
    """The raster cells that a locus passes through (every segment sampled at a quarter cell)."""
    (x0, x1), (y0, y1) = box
    wall = np.zeros((resolution, resolution), dtype=bool)
    for L in loci:
        xy = L.xy
        if len(xy) == 0:
            continue
        u = (xy[:, 0] - x0) / (x1 - x0) * resolution
        v = (xy[:, 1] - y0) / (y1 - y0) * resolution
        pts = [np.array([[u[0], v[0]]])]
        for k in range(len(u) - 1):
            n = max(2, int(math.ceil(4 * max(abs(u[k + 1] - u[k]), abs(v[k + 1] - v[k])))) + 1)
            s = np.linspace(0.0, 1.0, n)
            pts.append(np.column_stack([u[k] + s * (u[k + 1] - u[k]), v[k] + s * (v[k + 1] - v[k])]))
        P = np.vstack(pts)
        ix = np.clip(np.floor(P[:, 0]).astype(int), 0, resolution - 1)
        iy = np.clip(np.floor(P[:, 1]).astype(int), 0, resolution - 1)
        inside = (P[:, 0] >= 0) & (P[:, 0] <= resolution) & (P[:, 1] >= 0) & (P[:, 1] <= resolution)
        wall[iy[inside], ix[inside]] = True
    return wall


def regions_of(loci: Sequence[ChartLocus], box, *, resolution: int, min_region: float):
    """``(region_map, samples)``: the region id of each raster cell and each region's ``(x, y, cells)``.

    Regions are numbered by size, largest first; cells of walls and of
    regions below ``min_region`` of the box are ``-1``.
    """
    from scipy import ndimage

    (x0, x1), (y0, y1) = box
    wall = _walls(loci, box, resolution)
    labels, count = ndimage.label(~wall)
    sizes = np.bincount(labels.ravel(), minlength=count + 1)
    keep = [k for k in range(1, count + 1) if sizes[k] >= min_region * resolution * resolution]
    keep.sort(key=lambda k: -sizes[k])
    out = np.full(labels.shape, -1, dtype=int)
    samples = []
    boxes = ndimage.find_objects(labels)
    for rid, k in enumerate(keep):
        sy, sx = boxes[k - 1]
        mask = labels[sy, sx] == k   # the region's bounding box only: cheap for many small regions
        out[sy, sx][mask] = rid
        depth = ndimage.distance_transform_edt(np.pad(mask, 1))[1:-1, 1:-1]
        jy, jx = np.unravel_index(int(np.argmax(depth)), depth.shape)
        iy, ix = jy + sy.start, jx + sx.start
        samples.append((x0 + (ix + 0.5) * (x1 - x0) / resolution, y0 + (iy + 0.5) * (y1 - y0) / resolution,
                        int(sizes[k])))
    return out, samples


__all__ = ["regions_of"]
