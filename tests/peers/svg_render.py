"""Renders a `rigmap map --svg` picture with cairosvg and librsvg (rsvg-convert) and checks its
labels as each renderer draws them.

    python3 svg_render.py PICTURE.svg LABELS.json RSVG_CONVERT

LABELS.json lists each label's text and box ({"text", "x0", "y0", "x1", "y1"}), as rigmap laid
it out. For each renderer:
- legible: inside every label's box, the letters are drawn dark on light (a white outline
  drawn over the letters, as cairosvg does with paint-order, leaves no dark pixel);
- where rigmap says: a picture of the label letters alone puts no ink outside the boxes, so
  the boxes the layout kept apart are the ones the renderer fills.
Prints one line per renderer; exits 1 with the reasons when a check fails.
"""

import io
import json
import re
import subprocess
import sys

import cairosvg
from PIL import Image


def render_cairo(svg: bytes) -> Image.Image:
    return Image.open(io.BytesIO(cairosvg.svg2png(bytestring=svg))).convert("L")


def render_rsvg(tool: str, svg: bytes) -> Image.Image:
    png = subprocess.run([tool, "--format=png"], input=svg, capture_output=True, check=True)
    return Image.open(io.BytesIO(png.stdout)).convert("L")


def letters_only(svg: str) -> str:
    """The picture's white background and its label letters, nothing else."""
    head = svg[: svg.index(">") + 1]
    labels = re.findall(r'<text class="label"[^>]*>.*?</text>', svg)
    return head + '<rect width="100%" height="100%" fill="white"/>' + "".join(labels) + "</svg>"


def main() -> int:
    picture, boxes_file, rsvg = sys.argv[1:4]
    svg = open(picture, encoding="utf-8").read()
    boxes = json.load(open(boxes_file, encoding="utf-8"))
    renderers = {
        "cairosvg": lambda s: render_cairo(s.encode()),
        "librsvg": lambda s: render_rsvg(rsvg, s.encode()),
    }
    failures = []
    for name, render in renderers.items():
        full = render(svg)
        px = full.load()
        faint = []
        for b in boxes:
            x0, y0, x1, y1 = (int(round(b[k])) for k in ("x0", "y0", "x1", "y1"))
            dark = sum(
                1
                for y in range(max(y0, 0), min(y1, full.height))
                for x in range(max(x0, 0), min(x1, full.width))
                if px[x, y] < 110
            )
            if dark < 2 * len(b["text"]):
                faint.append(f"{b['text']} ({dark} dark pixels)")
        alone = render(letters_only(svg))
        apx = alone.load()
        grown = [(b["x0"] - 1, b["y0"] - 1, b["x1"] + 1, b["y1"] + 1) for b in boxes]
        ink = stray = 0
        for y in range(alone.height):
            for x in range(alone.width):
                if apx[x, y] < 200:
                    ink += 1
                    if not any(x0 <= x + 0.5 <= x1 and y0 <= y + 0.5 <= y1 for x0, y0, x1, y1 in grown):
                        stray += 1
        print(f"{name}: {len(boxes)} labels, {len(faint)} faint; {ink} ink pixels, {stray} outside the boxes")
        if faint:
            failures.append(f"{name}: labels not legible: {', '.join(faint)}")
        if ink == 0:
            failures.append(f"{name}: drew no letters")
        if stray:
            failures.append(f"{name}: {stray} pixels of letters outside their boxes")
    if failures:
        print("\n".join(failures), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
