"""Renders the last frame of a `calibrate measure ucs ... --vtk DIR` series as the README's picture.

Usage: python3 docs/figures/render_ucs.py DIR/ucs.pvd docs/figures/ucs_breaks.png

The balls (cells of kind 0) behind the specimen's axial plane y = 0 are drawn as spheres of their radius in
grey, seen from the front, so the cut face shows; every bond break (kind 2) is drawn in front of them as a
dot, red for tension and blue for shear.
Needs pyvista (pip install pyvista); renders off screen.
"""

import re
import sys
from pathlib import Path

import numpy as np
import pyvista as pv

pv.OFF_SCREEN = True
series, out = Path(sys.argv[1]), sys.argv[2]
last = re.findall(r'file="([^"]+)"', series.read_text())[-1]
grid = pv.read(series.parent / last)
kind = np.asarray(grid.cell_data["kind"])
# The balls are the first points, one vertex cell each; each break adds a point after them (see src/vtk.rs).
n = int(np.sum(kind == 0))
balls = np.arange(n)
breaks = n + np.arange(int(np.sum(kind == 2)))
mode = np.asarray(grid.cell_data["break_mode"])[kind == 2]

points = np.asarray(grid.points)
radius = np.asarray(grid.point_data["radius"])
back = balls[points[balls, 1] > 0.0]
cloud = pv.PolyData(points[back])
cloud["radius"] = radius[back]
spheres = cloud.glyph(geom=pv.Sphere(theta_resolution=10, phi_resolution=10, radius=1.0),
                      scale="radius", orient=False)

plot = pv.Plotter(off_screen=True, window_size=(760, 1000))
plot.set_background("white")
plot.add_mesh(spheres, color="#c8c8c8", smooth_shading=True)
for m, colour, label in [(0, "#d62728", "tension"), (1, "#1f77b4", "shear")]:
    chosen = breaks[mode == m]
    if len(chosen):
        plot.add_points(points[chosen], color=colour, point_size=8, render_points_as_spheres=True,
                        label=f"{label} ({len(chosen)})")
plot.add_legend(bcolor="white", face="circle", size=(0.36, 0.1), loc="upper left")
plot.camera_position = [(0.0, -0.30, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0)]
plot.screenshot(out)
print(f"{last}: {len(balls)} balls, {len(breaks)} breaks -> {out}")
