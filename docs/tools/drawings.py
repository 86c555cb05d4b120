"""The two drawings of the documentation, written as SVG: the robot seen from above (its frames,
wheel numbering, roller directions and the paper's symbols) and the pipeline of the package's
commands. Plain text, no plotting library, so the files are small and the same on every run.

    python docs/tools/drawings.py docs/figures     # writes robot.svg and pipeline.svg there

The robot follows the package's conventions ([HR2017] (2.5)-(2.8)): body x' forward, y' to the
left, yaw beta counter-clockwise; wheels 1 front-left, 2 front-right, 3 rear-left, 4 rear-right;
a positive wheel rate drives the robot forward. The rollers drawn are the ones touching the
ground, seen from above through the wheel: their axes run front-right on wheels 1 and 4 and
front-left on wheels 2 and 3, which is what the signs of (2.5)-(2.8) require (a wheel rolls
freely across its contact roller's axis).
"""

from __future__ import annotations

import math
import pathlib
import sys

FONT = "font-family:DejaVu Sans,Helvetica,Arial,sans-serif"
MONO = "font-family:DejaVu Sans Mono,Menlo,Consolas,monospace"
INK, BLUE, RED, GREY = "#222", "#1f4eb4", "#b42318", "#888"


def _svg(width: int, height: int, body: list[str], title: str) -> str:
    marker = ('<marker id="{}" viewBox="0 0 10 10" refX="9" refY="5" markerWidth="7" markerHeight="7" '
              'orient="auto-start-reverse"><path d="M0,0 L10,5 L0,10 z" fill="{}"/></marker>')
    defs = "".join(marker.format(name, color) for name, color in (("a", INK), ("b", BLUE), ("r", RED)))
    defs = f"<defs>{defs}</defs>"
    return (f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
            f'viewBox="0 0 {width} {height}" role="img" aria-label="{title}">\n'
            f"<title>{title}</title>\n{defs}\n" + "\n".join(body) + "\n</svg>\n")


def _text(x, y, s, size=15, anchor="middle", color=INK, style=FONT, weight="normal") -> str:
    return (f'<text x="{x:.1f}" y="{y:.1f}" font-size="{size}" text-anchor="{anchor}" fill="{color}" '
            f'font-weight="{weight}" style="{style}">{s}</text>')


def _line(x1, y1, x2, y2, color=INK, width=1.5, marker="", dash="") -> str:
    m = f' marker-end="url(#{marker})"' if marker else ""
    d = f' stroke-dasharray="{dash}"' if dash else ""
    return (f'<line x1="{x1:.1f}" y1="{y1:.1f}" x2="{x2:.1f}" y2="{y2:.1f}" stroke="{color}" '
            f'stroke-width="{width}"{d}{m}/>')


def robot() -> str:
    """The robot from above, to scale (the paper's robot: sx 0.095 m, sy 0.158 m, R + r 0.05 m)."""
    scale = 1300.0  # px per m
    sx, sy, k = 0.095 * scale, 0.158 * scale, 0.05 * scale
    cx, cy = 400.0, 250.0  # S, the platform's centre
    wheel_w = 0.036 * scale
    out = []
    # the platform
    out.append(f'<rect x="{cx - sy + wheel_w:.1f}" y="{cy - sx - 40:.1f}" width="{2 * (sy - wheel_w):.1f}" '
               f'height="{2 * sx + 80:.1f}" rx="8" fill="#eef1f8" stroke="{INK}" stroke-width="2"/>')
    # axles (dashed) between the wheel centres
    for x in (+sx, -sx):
        out.append(_line(cx - sy, cy - x, cx + sy, cy - x, GREY, 1, dash="5 4"))
    wheels = {1: (+sx, +sy, "front-left", +1), 2: (+sx, -sy, "front-right", -1),
              3: (-sx, +sy, "rear-left", -1), 4: (-sx, -sy, "rear-right", +1)}
    for i, (x, y, name, slope) in wheels.items():
        wx, wy = cx - y, cy - x  # robot y' to the left is the drawing's -x; x' forward is up
        out.append(f'<rect x="{wx - wheel_w / 2:.1f}" y="{wy - k:.1f}" width="{wheel_w:.1f}" height="{2 * k:.1f}" '
                   f'rx="6" fill="#d9d9d9" stroke="{INK}" stroke-width="2"/>')
        # the contact rollers' axes: front-right (slope +1: "/" on the drawing) on 1 and 4,
        # front-left ("\") on 2 and 3
        for j in range(-3, 4):
            yy = wy + j * k / 4.5
            h = wheel_w * 0.42
            out.append(_line(wx - h, yy + slope * h, wx + h, yy - slope * h, INK, 1.6))
        # a positive wheel rate drives the robot forward
        side = -1 if y > 0 else +1  # arrows outside the wheels
        ax = wx + side * (wheel_w / 2 + 16)
        out.append(_line(ax, wy + 30, ax, wy - 30, RED, 2, "r"))
        out.append(_text(ax + side * 8, wy + 5, f"φ̇<tspan font-size='11' dy='4'>{i}</tspan>",
                         16, "start" if side > 0 else "end", RED))
        label_x = wx + side * (wheel_w / 2 + 44)
        out.append(_text(label_x, wy - k + 14, f"{i}", 26, "start" if side > 0 else "end", INK, weight="bold"))
        out.append(_text(label_x, wy - k + 34, name, 14, "start" if side > 0 else "end"))
    # the body frame at S
    out.append(f'<circle cx="{cx}" cy="{cy}" r="4" fill="{BLUE}"/>')
    out.append(_text(cx + 10, cy + 20, "S", 16, "start", BLUE, weight="bold"))
    out.append(_line(cx, cy, cx, cy - 95, BLUE, 2.5, "b"))
    out.append(_text(cx + 8, cy - 86, "x′ (v<tspan font-size='11' dy='4'>Sx′</tspan><tspan dy='-4'>)</tspan>",
                     16, "start", BLUE))
    out.append(_line(cx, cy, cx - 95, cy, BLUE, 2.5, "b"))
    out.append(_text(cx - 92, cy - 10, "y′ (v<tspan font-size='11' dy='4'>Sy′</tspan><tspan dy='-4'>)</tspan>",
                     16, "start", BLUE))
    r0 = 38  # the yaw rate, counter-clockwise
    a0, a1 = math.radians(-35), math.radians(65)
    p0 = (cx + r0 * math.cos(a0), cy - r0 * math.sin(a0))
    p1 = (cx + r0 * math.cos(a1), cy - r0 * math.sin(a1))
    out.append(f'<path d="M{p0[0]:.1f},{p0[1]:.1f} A{r0},{r0} 0 0,0 {p1[0]:.1f},{p1[1]:.1f}" fill="none" '
               f'stroke="{BLUE}" stroke-width="2" marker-end="url(#b)"/>')
    out.append(_text(cx + 40, cy - 30, "β̇", 17, "start", BLUE))
    # dimensions: s_x (S to the front axle), s_y (S to a wheel's centre)
    dx = cx + sy + 110
    out.append(_line(dx, cy, dx, cy - sx, INK, 1.2, "a"))
    out.append(_line(dx, cy - sx, dx, cy, INK, 1.2, "a"))
    out.append(_line(cx + 6, cy, dx + 6, cy, GREY, 0.8, dash="3 3"))
    out.append(_text(dx + 8, cy - sx / 2 + 5, "s<tspan font-size='11' dy='4'>x</tspan>", 16, "start"))
    dy = cy + sx + k + 30
    out.append(_line(cx, dy, cx - sy, dy, INK, 1.2, "a"))
    out.append(_line(cx - sy, dy, cx, dy, INK, 1.2, "a"))
    out.append(_line(cx, cy + 6, cx, dy + 6, GREY, 0.8, dash="3 3"))
    out.append(_line(cx - sy, cy + sx + k + 4, cx - sy, dy + 6, GREY, 0.8, dash="3 3"))
    out.append(_text(cx - sy / 2, dy + 20, "s<tspan font-size='11' dy='4'>y</tspan>", 16))
    # the rolling radius, on wheel 2
    wx, wy = cx + sy, cy - sx
    out.append(_line(wx - wheel_w / 2 - 8, wy, wx - wheel_w / 2 - 8, wy - k, INK, 1.2, "a"))
    out.append(_text(wx - wheel_w / 2 - 14, wy - k / 2 + 5, "k = R + r", 14, "end"))
    # the world frame and the heading, bottom left
    ox, oy = 70.0, 510.0
    out.append(_line(ox, oy, ox + 90, oy, INK, 2, "a"))
    out.append(_text(ox + 96, oy + 5, "X", 16, "start"))
    out.append(_line(ox, oy, ox, oy - 90, INK, 2, "a"))
    out.append(_text(ox, oy - 98, "Y", 16))
    beta = math.radians(35)
    out.append(_line(ox, oy, ox + 80 * math.cos(beta), oy - 80 * math.sin(beta), BLUE, 2, "b"))
    out.append(_text(ox + 86 * math.cos(beta) + 4, oy - 86 * math.sin(beta), "x′", 16, "start", BLUE))
    out.append(f'<path d="M{ox + 46:.1f},{oy:.1f} A46,46 0 0,0 {ox + 46 * math.cos(beta):.1f},'
               f'{oy - 46 * math.sin(beta):.1f}" fill="none" stroke="{BLUE}" stroke-width="1.5"/>')
    out.append(_text(ox + 52, oy - 12, "β", 16, "start", BLUE))
    out.append(_text(ox - 20, oy + 30, "world: S at (x<tspan font-size='11' dy='4'>S</tspan><tspan dy='-4'>, "
                     "y</tspan><tspan font-size='11' dy='4'>S</tspan><tspan dy='-4'>), heading β</tspan>", 14, "start"))
    # legend
    lx, ly = 440.0, 470.0
    out.append(_text(lx, ly, "the slanted lines: the axes of the rollers", 14, "start"))
    out.append(_text(lx, ly + 19, "touching the ground, seen from above", 14, "start"))
    out.append(_text(lx, ly + 38, "red: a positive wheel rate drives forward", 14, "start", RED))
    out.append(_text(lx, ly + 57, "blue: the body frame, [HR2017] (2.5)-(2.8)", 14, "start", BLUE))
    return _svg(820, 550, out, "The robot from above: body frame, wheel numbers, roller axes and dimensions")


def pipeline() -> str:
    """The package's commands, from a robot's log to a used model."""
    out = []
    w, h = 170, 64
    row1 = [("a robot's log", "MCAP, rosbag2, .bag"), ("read", "log-info"), ("identify", "A, B, C, f"),
            ("validate", "--validate HELD"), ]
    xs = [20 + i * 200 for i in range(len(row1))]
    y1 = 40
    for (name, cmd), x in zip(row1, xs, strict=True):
        out.append(f'<rect x="{x}" y="{y1}" width="{w}" height="{h}" rx="10" fill="#eef1f8" stroke="{BLUE}" '
                   'stroke-width="2"/>')
        out.append(_text(x + w / 2, y1 + 27, name, 17, weight="bold"))
        out.append(_text(x + w / 2, y1 + 49, cmd, 13, style=MONO))
    for a, b in zip(xs[:-1], xs[1:], strict=True):
        out.append(_line(a + w + 2, y1 + h / 2, b - 4, y1 + h / 2, INK, 2, "a"))
    row2 = [("design a run", "excite", 20), ("export", "export --mjcf", 410), ("Monte Carlo", "montecarlo", 610)]
    y2 = 190
    for name, cmd, x in row2:
        out.append(f'<rect x="{x}" y="{y2}" width="{w}" height="{h}" rx="10" fill="#fdf3e7" stroke="#b8650b" '
                   'stroke-width="2"/>')
        out.append(_text(x + w / 2, y2 + 27, name, 17, weight="bold"))
        out.append(_text(x + w / 2, y2 + 49, cmd, 13, style=MONO))
    vx = xs[3] + w / 2  # validate -> export, validate -> Monte Carlo
    out.append(_line(vx - 30, y1 + h + 2, 410 + w / 2, y2 - 4, INK, 2, "a"))
    out.append(_line(vx + 30, y1 + h + 2, 610 + w / 2, y2 - 4, INK, 2, "a"))
    ix = xs[2] + w / 2  # identify -> design (the next run, from what this one left uncertain)
    out.append(_line(ix - 20, y1 + h + 2, 20 + w - 10, y2 - 4, INK, 2, "a"))
    out.append(_line(20 + w / 2, y2 - 2, xs[0] + w / 2, y1 + h + 4, RED, 2, "r", dash="6 4"))
    out.append(_text(20 + w / 2 + 8, y1 + h + 52, "record", 14, "start", RED))
    out.append(_text(20 + w / 2 + 8, y1 + h + 70, "the next run", 14, "start", RED))
    out.append(_text(400, y2 + h + 34, "identify: the parameters and what the log determines; "
                     "validate: a run the fit has not seen;", 13))
    out.append(_text(400, y2 + h + 53, "export: MuJoCo, URDF, SDF, ros2_control; Monte Carlo: thousands of identified "
                     "robots in closed loop", 13))
    return _svg(800, 310, out, "The pipeline: log, read, identify, validate, then export, design and Monte Carlo")


def main(argv: list[str]) -> int:
    folder = pathlib.Path(argv[0] if argv else "docs/figures")
    folder.mkdir(parents=True, exist_ok=True)
    for name, make in (("robot.svg", robot), ("pipeline.svg", pipeline)):
        (folder / name).write_text(make())
        print(f"wrote {folder / name}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
