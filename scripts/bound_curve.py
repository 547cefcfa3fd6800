"""Draw the anytime curve of `redplan bound --json` reports as an SVG (standard library only).

    python3 scripts/bound_curve.py OUT.svg LABEL=REPORT.json[:CERTIFIED] ...
"""

import json
import sys


def main() -> None:
    out = sys.argv[1]
    series = []
    for arg in sys.argv[2:]:
        label, rest = arg.split("=", 1)
        path, _, certified = rest.partition(":")
        with open(path) as f:
            report = json.load(f)
        points = [(p["time_s"], p["bound"]) for p in report["history"]]
        series.append((label, points, float(certified) if certified else None))
    w, h, m = 640, 400, 60
    tmax = max([t for _, pts, _ in series for t, _ in pts] + [1.0]) * 1.05
    vals = [b for _, pts, _ in series for _, b in pts] + [c for _, _, c in series if c]
    vmax = max(vals + [1.0]) * 1.1
    x = lambda t: m + (w - 2 * m) * t / tmax
    y = lambda v: h - m - (h - 2 * m) * v / vmax
    colours = ["#1f77b4", "#ff7f0e", "#d62728", "#2ca02c", "#9467bd", "#8c564b", "#17becf"]
    svg = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12">']
    svg.append(f'<rect width="{w}" height="{h}" fill="white"/>')
    svg.append(f'<line x1="{m}" y1="{h-m}" x2="{w-m}" y2="{h-m}" stroke="black"/>')
    svg.append(f'<line x1="{m}" y1="{m}" x2="{m}" y2="{h-m}" stroke="black"/>')
    for i in range(6):
        t = tmax * i / 5
        v = vmax * i / 5
        svg.append(f'<text x="{x(t):.1f}" y="{h-m+16}" text-anchor="middle">{t:.0f}</text>')
        svg.append(f'<text x="{m-6}" y="{y(v)+4:.1f}" text-anchor="end">{v:.1f}</text>')
    svg.append(f'<text x="{w/2}" y="{h-16}" text-anchor="middle">wall time (s)</text>')
    svg.append(f'<text x="16" y="{h/2}" text-anchor="middle" transform="rotate(-90 16 {h/2})">proven bound (m/s)</text>')
    for k, (label, pts, certified) in enumerate(series):
        c = colours[k % len(colours)]
        if pts:
            d = [f"M {x(pts[0][0]):.1f} {y(pts[0][1]):.1f}"]
            for (t0, b0), (t1, b1) in zip(pts, pts[1:]):
                d.append(f"H {x(t1):.1f} V {y(b1):.1f}")
            svg.append(f'<path d="{" ".join(d)}" fill="none" stroke="{c}" stroke-width="2"/>')
        if certified:
            svg.append(f'<line x1="{m}" y1="{y(certified):.1f}" x2="{w-m}" y2="{y(certified):.1f}" stroke="{c}" stroke-dasharray="4 4"/>')
        note = f" (dashed: certified {certified} m/s)" if certified else ""
        svg.append(f'<text x="{w-m-4}" y="{m+16*(k+1)}" text-anchor="end" fill="{c}">{label}{note}</text>')
    svg.append("</svg>")
    with open(out, "w") as f:
        f.write("\n".join(svg) + "\n")


if __name__ == "__main__":
    main()
