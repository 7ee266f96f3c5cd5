#!/usr/bin/env python3
"""Draws the growth curves of scripts/bench-growth.sh as SVG, one file a curve.

Reads DATA/<curve>.tsv (sweep, mesh, digitize, study: what bench-growth.sh
writes) and writes OUT/growth-<curve>.svg for each file found: two log-log
panels, time and peak memory, against the curve's size, with a dashed line
of slope 1 through each series' first point (a curve that is linear runs
along it; one that bends away stops being linear there) and each segment's
slope written beside it. Python 3's standard library only; the SVG is
written directly.

    python3 scripts/plot-growth.py                          # the committed figures
    python3 scripts/plot-growth.py --data /tmp/pivotal-growth  # a fresh run's
    python3 scripts/plot-growth.py --check                  # the committed SVGs are what the data draws

Defaults: --data docs/images/growth-data, --out docs/images.
"""
import argparse
import math
import os
import sys
import tempfile
import xml.etree.ElementTree as ET

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DATA = os.path.join(ROOT, "docs", "images", "growth-data")
OUT = os.path.join(ROOT, "docs", "images")

# Each curve: its title, x column and label, and per panel (time, memory) the
# axis label and the series (column, legend).
CURVES = {
    "sweep": {
        "title": "pivotal register against the sweep's size (mesh of {triangles} triangles)",
        "x": ("points", "sweep points"),
        "panels": [
            ("wall time (s)", [("wall_s", "pivotal register, wall time")]),
            ("peak RSS (MB)", [("rss_mb", "pivotal register, peak RSS")]),
        ],
    },
    "mesh": {
        "title": "pivotal register against the mesh's size (sweep of {points} points)",
        "x": ("triangles", "mesh triangles"),
        "panels": [
            ("wall time (s)", [("wall_s", "pivotal register, wall time")]),
            ("peak RSS (MB)", [("rss_mb", "pivotal register, peak RSS")]),
        ],
    },
    "digitize": {
        "title": "Sweep digitizing against the recording's length (bench_digitize)",
        "x": ("frames", "recording length (frames)"),
        "panels": [
            ("CPU time per run (ms)", [("read_ms", "reading the poses"), ("digitize_ms", "sweep digitizing")]),
            ("peak RSS (MB)", [("rss_mb", "the bench process, peak RSS")]),
        ],
    },
    "study": {
        "title": "pivotal run on a study of N subjects",
        "x": ("subjects", "subjects in the study"),
        "panels": [
            ("wall time (s)", [("jobs1_s", "--jobs 1"), ("jobs2_s", "--jobs 2")]),
            ("peak RSS (MB)", [("jobs1_rss_mb", "--jobs 1"), ("jobs2_rss_mb", "--jobs 2")]),
        ],
    },
}

COLOURS = ["#1f5fa8", "#d4562a"]
FONT = "DejaVu Sans, Helvetica, Arial, sans-serif"
W, PW, PH = 860, 300, 230  # the image's width, each panel's plot area
LEFT = [80, 510]  # each panel's left edge
TOP = 72
SUPERSCRIPT = str.maketrans("-0123456789", "\u207b\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076\u2077\u2078\u2079")


def read_tsv(path):
    """The comment line (without '# '), and the rows as dicts of column name to float."""
    note, names, rows = "", None, []
    with open(path, encoding="utf-8") as f:
        for line in f:
            line = line.rstrip("\n")
            if not line:
                continue
            if line.startswith("#"):
                note = note or line.lstrip("# ")
                continue
            cells = line.split("\t")
            if names is None:
                names = cells
                continue
            rows.append({n: float(c) for n, c in zip(names, cells) if c not in ("", "?")})
    return note, rows


def esc(text):
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def decade_label(k, plain):
    """10^k as text: 0.01 to 10 000 as numbers on an axis that stays there, else 10 and a superscript."""
    if plain:
        return ("%g" % 10.0**k) if k < 4 else "{:,}".format(10**k).replace(",", "\u2009")
    return "10" + str(k).translate(SUPERSCRIPT)


def power(v):
    """1000000 as 10 and a superscript 6, 20000 as 2\u00b710\u2074; other numbers as they are."""
    k = int(math.floor(math.log10(v))) if v > 0 else 0
    m = v / 10.0**k
    if v > 0 and k >= 3 and abs(m - round(m)) < 1e-9:
        p = "10" + str(k).translate(SUPERSCRIPT)
        return p if round(m) == 1 else "%d\u00b7%s" % (round(m), p)
    return fmt(v)


def fmt(v):
    return ("%.2f" % v).rstrip("0").rstrip(".")


class Axis:
    """A log10 axis over whole decades around the values, to pixels from lo_px to hi_px."""

    def __init__(self, values, lo_px, hi_px):
        logs = [math.log10(v) for v in values if v > 0]
        self.lo = math.floor(min(logs) + 1e-9)
        self.hi = math.ceil(max(logs) - 1e-9)
        if self.hi <= self.lo:
            self.hi = self.lo + 1
        self.lo_px, self.hi_px = lo_px, hi_px
        self.plain = self.lo >= -2 and self.hi <= 4

    def px(self, log_value):
        return self.lo_px + (log_value - self.lo) / (self.hi - self.lo) * (self.hi_px - self.lo_px)


def panel(out, left, x_values, x_label, y_label, series, names):
    """One log-log panel: grid, ticks, the series with their slope-1 lines, its legend below."""
    right, bottom = left + PW, TOP + PH
    ys = [v for _, vals in series for v in vals]
    ax = Axis(x_values, left, right)
    ay = Axis(ys, bottom, TOP)
    out.append('<g class="panel" data-y="%s">' % esc(y_label))
    out.append('<rect x="%d" y="%d" width="%d" height="%d" fill="#fff" stroke="#444"/>' % (left, TOP, PW, PH))
    # Minor ticks (2..9 of each decade) as faint lines, decades as grid lines with labels.
    for axis, vertical in ((ax, True), (ay, False)):
        for k in range(axis.lo, axis.hi + 1):
            p = axis.px(k)
            if axis.lo < k < axis.hi:
                if vertical:
                    out.append('<line x1="%.1f" y1="%d" x2="%.1f" y2="%d" stroke="#ccc"/>' % (p, TOP, p, bottom))
                else:
                    out.append('<line x1="%d" y1="%.1f" x2="%d" y2="%.1f" stroke="#ccc"/>' % (left, p, right, p))
            label = esc(decade_label(k, axis.plain))
            if vertical:
                out.append('<line x1="%.1f" y1="%d" x2="%.1f" y2="%d" stroke="#444"/>' % (p, bottom, p, bottom + 6))
                out.append('<text x="%.1f" y="%d" text-anchor="middle">%s</text>' % (p, bottom + 22, label))
            else:
                out.append('<line x1="%d" y1="%.1f" x2="%d" y2="%.1f" stroke="#444"/>' % (left - 6, p, left, p))
                out.append('<text x="%d" y="%.1f" text-anchor="end" dominant-baseline="central">%s</text>'
                           % (left - 10, p, label))
            if k == axis.hi:
                break
            for m in range(2, 10):
                q = axis.px(k + math.log10(m))
                if vertical:
                    out.append('<line x1="%.1f" y1="%d" x2="%.1f" y2="%d" stroke="#444"/>' % (q, bottom, q, bottom + 3))
                else:
                    out.append('<line x1="%d" y1="%.1f" x2="%d" y2="%.1f" stroke="#444"/>' % (left - 3, q, left, q))
    out.append('<text x="%.1f" y="%d" text-anchor="middle">%s</text>' % ((left + right) / 2, bottom + 44, esc(x_label)))
    out.append('<text transform="translate(%d %.1f) rotate(-90)" text-anchor="middle">%s</text>'
               % (left - 58, (TOP + bottom) / 2, esc(y_label)))
    means = [sum(math.log10(v) for v in vals) / len(vals) for _, vals in series]
    for i, ((column, vals), name) in enumerate(zip(series, names)):
        colour = COLOURS[i % len(COLOURS)]
        pts = [(math.log10(x), math.log10(y)) for x, y in zip(x_values, vals)]
        # The upper series has its slopes written above its segments, the other below.
        side = 1 if means[i] >= max(means) else -1
        out.append('<g class="series" data-column="%s" data-points="%d">' % (column, len(pts)))
        # Slope 1 through the first point, clipped to the plot area: y - y0 = x - x0 in decades.
        x0, y0 = pts[0]
        x1 = min(ax.hi, x0 + (ay.hi - y0))
        out.append('<line class="slope1" x1="%.1f" y1="%.1f" x2="%.1f" y2="%.1f" stroke="%s" stroke-width="1.3" '
                   'stroke-dasharray="6 4" opacity="0.75"/>'
                   % (ax.px(x0), ay.px(y0), ax.px(x1), ay.px(y0 + x1 - x0), colour))
        out.append('<polyline fill="none" stroke="%s" stroke-width="2" points="%s"/>'
                   % (colour, " ".join("%.1f,%.1f" % (ax.px(x), ay.px(y)) for x, y in pts)))
        # Each segment's slope in decades a decade (1: linear, 0: flat), beside its middle.
        for (xa, ya), (xb, yb) in zip(pts, pts[1:]):
            if xb <= xa:
                continue
            pa, pb = (ax.px(xa), ay.px(ya)), (ax.px(xb), ay.px(yb))
            dx, dy = pb[0] - pa[0], pb[1] - pa[1]
            n = math.hypot(dx, dy)
            cx, cy = (pa[0] + pb[0]) / 2 + side * 15 * dy / n, (pa[1] + pb[1]) / 2 - side * 15 * dx / n
            out.append('<text class="slope" x="%.1f" y="%.1f" text-anchor="middle" dominant-baseline="central" '
                       'font-size="11" fill="%s" stroke="#fff" stroke-width="3" paint-order="stroke">%.2f</text>'
                       % (cx, cy, colour, (yb - ya) / (xb - xa)))
        for (x, y), vx, vy in zip(pts, x_values, vals):
            title = "<title>%s: %s</title>" % (esc(fmt(vx)), esc(fmt(vy)))
            if i % 2 == 0:
                out.append('<circle cx="%.1f" cy="%.1f" r="4" fill="%s">%s</circle>'
                           % (ax.px(x), ay.px(y), colour, title))
            else:
                out.append('<rect x="%.1f" y="%.1f" width="8" height="8" fill="%s">%s</rect>'
                           % (ax.px(x) - 4, ay.px(y) - 4, colour, title))
        out.append("</g>")
    # The legend below the panel: each series, then the dashed line.
    y = bottom + 70
    for i, name in enumerate(names):
        colour = COLOURS[i % len(COLOURS)]
        out.append('<line x1="%d" y1="%d" x2="%d" y2="%d" stroke="%s" stroke-width="2"/>'
                   % (left, y, left + 28, y, colour))
        if i % 2 == 0:
            out.append('<circle cx="%d" cy="%d" r="4" fill="%s"/>' % (left + 14, y, colour))
        else:
            out.append('<rect x="%d" y="%d" width="8" height="8" fill="%s"/>' % (left + 10, y - 4, colour))
        out.append('<text x="%d" y="%d" dominant-baseline="central">%s</text>' % (left + 36, y, esc(name)))
        y += 20
    out.append('<line x1="%d" y1="%d" x2="%d" y2="%d" stroke="#555" stroke-width="1.3" stroke-dasharray="6 4"/>'
               % (left, y, left + 28, y))
    out.append('<text x="%d" y="%d" dominant-baseline="central">slope 1 (linear) through the first point</text>'
               % (left + 36, y))
    y += 20
    out.append('<text x="%d" y="%d" dominant-baseline="central" font-size="11">0.42</text>' % (left + 3, y))
    out.append('<text x="%d" y="%d" dominant-baseline="central">the slope of a segment (1: linear, 0: flat)</text>'
               % (left + 36, y))
    out.append("</g>")
    return y


def draw(curve, path):
    """The SVG of one curve's TSV file, as text."""
    spec = CURVES[curve]
    note, rows = read_tsv(path)
    x_column, x_label = spec["x"]
    rows = [r for r in rows if r.get(x_column, 0) > 0]
    if not rows:
        raise SystemExit("%s: no rows" % path)
    x_values = [r[x_column] for r in rows]
    # The curve's fixed size (the mesh of the sweep curve, the sweep of the mesh curve) from its first row.
    title = spec["title"].format(**{k: power(v) for k, v in rows[0].items()})
    body, bottom = [], 0
    for left, (y_label, columns) in zip(LEFT, spec["panels"]):
        series = [(c, [r[c] for r in rows]) for c, _ in columns]
        bottom = max(bottom, panel(body, left, x_values, x_label, y_label, series, [n for _, n in columns]))
    height = bottom + 20
    head = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        '<svg xmlns="http://www.w3.org/2000/svg" width="%d" height="%d" viewBox="0 0 %d %d" '
        'font-family="%s" font-size="13" fill="#222">' % (W, height, W, height, FONT),
        "<title>%s</title>" % esc(title),
        '<rect width="100%" height="100%" fill="#fff"/>',
        '<text x="%d" y="28" text-anchor="middle" font-size="17" font-weight="bold">%s</text>' % (W // 2, esc(title)),
        '<text x="%d" y="50" text-anchor="middle" font-size="12" fill="#555">%s</text>'
        % (W // 2, esc("scripts/bench-growth.sh " + note.replace(": ", " \u00b7 ", 1).replace(", ", " \u00b7 "))),
    ]
    return "\n".join(head + body + ["</svg>", ""])


def plot(data, out):
    """Writes out/growth-<curve>.svg for each data/<curve>.tsv; returns the paths written."""
    os.makedirs(out, exist_ok=True)
    written = []
    for curve in CURVES:
        path = os.path.join(data, curve + ".tsv")
        if not os.path.exists(path):
            continue
        target = os.path.join(out, "growth-%s.svg" % curve)
        with open(target, "w", encoding="utf-8") as f:
            f.write(draw(curve, path))
        written.append(target)
    return written


def check(data, committed):
    """Draws the committed data into a temporary folder: each SVG parses as XML, has its
    series with one marker a row, and is byte for byte the committed one."""
    problems = []
    with tempfile.TemporaryDirectory() as tmp:
        written = plot(data, tmp)
        if len(written) != len(CURVES):
            problems.append("%d of %d curves' data in %s" % (len(written), len(CURVES), data))
        for path in written:
            name = os.path.basename(path)
            curve = name[len("growth-"):-len(".svg")]
            rows = read_tsv(os.path.join(data, curve + ".tsv"))[1]
            root = ET.parse(path).getroot()
            ns = "{http://www.w3.org/2000/svg}"
            series = [g for g in root.iter(ns + "g") if g.get("class") == "series"]
            want = [c for _, columns in CURVES[curve]["panels"] for c, _ in columns]
            got = [g.get("data-column") for g in series]
            if got != want:
                problems.append("%s: series %s, not %s" % (name, got, want))
            for g in series:
                markers = [e for e in g if e.tag in (ns + "circle", ns + "rect")]
                slope = [e for e in g if e.get("class") == "slope1"]
                if len(markers) != len(rows) or len(slope) != 1:
                    problems.append("%s: %s has %d markers for %d rows and %d slope-1 lines"
                                    % (name, g.get("data-column"), len(markers), len(rows), len(slope)))
            mine = os.path.join(committed, name)
            if not os.path.exists(mine):
                problems.append("%s: not in %s" % (name, committed))
            elif open(mine, encoding="utf-8").read() != open(path, encoding="utf-8").read():
                problems.append("%s differs from what %s draws (python3 scripts/plot-growth.py)" % (mine, data))
    for p in problems:
        print("plot-growth: " + p, file=sys.stderr)
    if not problems:
        print("plot-growth: %d SVGs as the data draws them" % len(CURVES))
    return 1 if problems else 0


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--data", default=DATA, help="the folder of <curve>.tsv files (default %(default)s)")
    parser.add_argument("--out", default=OUT, help="where growth-<curve>.svg go (default %(default)s)")
    parser.add_argument("--check", action="store_true", help="check the SVGs in --out against --data, write nothing")
    args = parser.parse_args()
    if args.check:
        return check(args.data, args.out)
    written = plot(args.data, args.out)
    if not written:
        print("plot-growth: no <curve>.tsv in %s (scripts/bench-growth.sh --data DIR writes them)" % args.data,
              file=sys.stderr)
        return 1
    for path in written:
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
