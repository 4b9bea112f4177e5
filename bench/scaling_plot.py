"""Fits and plots bench/scaling.sh's runs: time per step against balls (log-log, one thread), the two-thread
speed-up, and peak memory per ball.

    python3 bench/scaling_plot.py scaling.json scaling.svg
"""

import json
import math
import sys


def fit_line(xs, ys):
    """Least-squares slope and intercept of y on x."""
    n = len(xs)
    mx, my = sum(xs) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs)
    slope = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx
    return slope, my - slope * mx


def memory_per_ball(runs):
    """Slope and intercept of peak RSS against balls. The block's bonds and contacts grow in step with its balls
    (about 5 bonds and 3.4 touching contacts per ball), so only their sum per ball can be told apart from the
    process's base."""
    return fit_line([r["balls"] for r in runs], [r["peak_rss_bytes"] for r in runs])


def svg(points, slope, intercept, path):
    w, h, pad = 640, 420, 60
    xs = [math.log10(p[0]) for p in points]
    ys = [math.log10(p[1]) for p in points]
    x0, x1 = math.floor(min(xs)), math.ceil(max(xs))
    y0, y1 = math.floor(min(ys)), math.ceil(max(ys))
    px = lambda x: pad + (x - x0) / (x1 - x0) * (w - 2 * pad)
    py = lambda y: h - pad - (y - y0) / (y1 - y0) * (h - 2 * pad)
    parts = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" '
        f'font-size="12">',
        f'<rect width="{w}" height="{h}" fill="white"/>',
        f'<line x1="{pad}" y1="{h - pad}" x2="{w - pad}" y2="{h - pad}" stroke="black"/>',
        f'<line x1="{pad}" y1="{pad}" x2="{pad}" y2="{h - pad}" stroke="black"/>',
    ]
    for e in range(x0, x1 + 1):
        parts.append(f'<text x="{px(e)}" y="{h - pad + 18}" text-anchor="middle">1e{e}</text>')
    for e in range(y0, y1 + 1):
        parts.append(f'<text x="{pad - 8}" y="{py(e) + 4}" text-anchor="end">1e{e}</text>')
    parts.append(f'<text x="{w / 2}" y="{h - 15}" text-anchor="middle">balls</text>')
    parts.append(
        f'<text x="18" y="{h / 2}" text-anchor="middle" transform="rotate(-90 18 {h / 2})">'
        "seconds per step (1 thread)</text>"
    )
    fx = [x0, x1]
    parts.append(
        f'<line x1="{px(fx[0])}" y1="{py(slope * fx[0] + intercept)}" x2="{px(fx[1])}" '
        f'y2="{py(slope * fx[1] + intercept)}" stroke="#888" stroke-dasharray="4 3"/>'
    )
    for x, y in zip(xs, ys):
        parts.append(f'<circle cx="{px(x)}" cy="{py(y)}" r="4" fill="#1f77b4"/>')
    parts.append(
        f'<text x="{pad + 10}" y="{pad + 10}">bonded FCC block: time per step ~ balls^{slope:.3f}</text>'
    )
    parts.append("</svg>")
    with open(path, "w") as f:
        f.write("\n".join(parts) + "\n")


def main():
    runs = [json.loads(line) for line in open(sys.argv[1]) if line.strip()]
    single = [r for r in runs if r["threads"] == 1]
    points = [(r["balls"], r["wall_seconds"] / r["steps"]) for r in single]
    slope, intercept = fit_line([math.log10(b) for b, _ in points], [math.log10(t) for _, t in points])
    svg(points, slope, intercept, sys.argv[2])
    print("balls  bonds  contacts  steps  s/step  particle-steps/s  contact-steps/s  peak RSS [MiB]")
    for r in runs:
        print(
            f'{r["balls"]} {r["bonds"]} {r["contacts"]} {r["steps"]} {r["wall_seconds"] / r["steps"]:.4e} '
            f'{r["particle_steps_per_s"]:.4e} {r["contact_steps_per_s"]:.4e} '
            f'{r["peak_rss_bytes"] / 2**20:.1f}  ({r["threads"]} thread{"s" if r["threads"] > 1 else ""})'
        )
    print(f"log-log fit of seconds per step against balls (1 thread): exponent {slope:.3f}")
    two = [r for r in runs if r["threads"] == 2]
    one = [r for r in single if two and r["balls"] == two[0]["balls"]]
    if one and two:
        speedup = (one[0]["wall_seconds"] / one[0]["steps"]) / (two[0]["wall_seconds"] / two[0]["steps"])
        print(f'2 threads against 1 at {two[0]["balls"]} balls: {speedup:.2f}x')
    per_ball, base = memory_per_ball(single)
    big = max(single, key=lambda r: r["balls"])
    print(
        f"peak RSS fit: {base / 2**20:.1f} MiB + {per_ball:.0f} B per ball, with its share of the bonds "
        f'({big["bonds"] / big["balls"]:.2f} per ball) and touching contacts '
        f'({big["contacts"] / big["balls"]:.2f} per ball)'
    )


main()
