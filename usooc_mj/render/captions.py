"""The captions of a frame and where they go: the title block (the title, the time, the deviations'
magnification, a time bar with the disturbance's onset) and the legend.

Each block is lines drawn by `mjr_label` in rectangles of known size (MuJoCo's font metrics,
`MjrContext.charWidth`/`charHeight`), so the box it covers is known in pixels. The blocks sit in
the picture's corners; `choose` picks, from the projected bodies that move over the whole replay,
the first arrangement in PREFERENCE order whose boxes (grown by CLEARANCE) touch none of them.
Where every arrangement does, the picture is zoomed out about its centre (a wider field of view)
by the least factor of ZOOMS that frees one, so the framing leaves a margin for the captions.
Boxes are (left, top, right, bottom) pixels, row 0 at the top, right and bottom exclusive: the
convention of `Renderer.project`.
"""

from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence, Tuple

import mujoco
import numpy as np

from .settings import CALM_RGB, STRUCK_RGB

Box = Tuple[int, int, int, int]
CORNERS = ("top left", "top right", "bottom left", "bottom right")
EDGE = 4                 # px between a block and the picture's edge, or between two blocks in one corner
CLEARANCE = 4            # px kept free between a block's box and any moving body
ZOOMS = tuple(float(z) for z in np.round(np.arange(1.0, 0.495, -0.05), 2))  # zooms tried, largest first
CAPTION_RGBA = (0.12, 0.12, 0.12, 0.6)   # the title block: white text on dark
LEGEND_RGBA = (1.0, 1.0, 1.0, 0.75)      # the legend and the onset label: coloured text on white
TEXT_RGB = (1.0, 1.0, 1.0)


@dataclass(frozen=True)
class Layout:
    """Where the blocks go: the title block's and the legend's corners (of CORNERS; one corner
    stacks them, the title block first), the zoom (≤ 1) the view needs for them, and whether they
    are clear of the moving bodies there (False: no arrangement was, at any zoom tried)."""

    caption: str = "top left"
    legend: str = "top right"
    zoom: float = 1.0
    clear: bool = True


# the default first (title block top left, legend top right), then those that move one block, then both
PREFERENCE = tuple(sorted((Layout(c, g) for c in CORNERS for g in CORNERS),
                          key=lambda a: (a.caption != "top left") + (a.legend != "top right")))


def font_scale(height: int) -> int:
    """The MuJoCo font scale (mjtFontScale; 100 is its smallest) for a picture `height` px tall:
    100 up to 720 px, 150 up to 1080, then 200."""
    for limit, scale in ((720, 100), (1080, 150)):
        if height <= limit:
            return scale
    return 200


def text_width(con: mujoco.MjrContext, text: str) -> int:
    """Width in px of `text` in MuJoCo's normal font (characters outside ASCII as '?')."""
    widths = con.charWidth
    return int(sum(widths[ord(c)] if 32 <= ord(c) < 127 else widths[ord("?")] for c in text))


def caption_lines(title: str, tf: float, slowmo: float, spread: float) -> List[str]:
    """The title block's text: the title, the time (and slow motion), the deviations' magnification."""
    lines = [title, f"t = {tf:.3f} s"]
    if slowmo != 1:
        lines[-1] += f"   ({slowmo:g}x slower)"
    if spread != 1:
        lines.append(f"deviations x{spread:g}")
    return lines


def legend_lines(struck: np.ndarray) -> List[str]:
    """The legend: the mean, and how many trials ξ struck and did not."""
    lines = ["mean: solid"]
    if len(struck):
        n = int(np.sum(struck))
        lines += [f"xi struck: {n}", f"xi not struck: {len(struck) - n}"]
    return lines


def onset_text(onset: float, acting: bool) -> str:
    """The onset's label under the time bar."""
    return f"xi onset {onset:.2f} s" + (" - acting" if acting else "")


@dataclass(frozen=True)
class Sizes:
    """What the blocks need, px, for the whole clip: the title block's width and its text lines,
    whether it has an onset label, the legend's width and lines, a line's height and the time
    bar's height (its tick's)."""

    caption_width: int
    caption_lines: int
    onset: bool
    legend_width: int
    legend_lines: int
    line: int
    bar: int

    @property
    def caption_height(self) -> int:
        return (self.caption_lines + self.onset) * self.line + self.bar

    @property
    def legend_height(self) -> int:
        return self.legend_lines * self.line


def _pad(con) -> int:
    return 2 * int(con.charWidth[ord("x")])


def sizes(con: mujoco.MjrContext, titles: Sequence[str], struck: Sequence[np.ndarray],
          onsets: Sequence[Optional[float]], total: float, slowmo: float, spread: float) -> Sizes:
    """The blocks' sizes for panels titled `titles`, with their trials' ξ `struck` and onsets, over a
    clip up to `total` s (its time string at its widest: each digit as the widest digit)."""
    digit = max("0123456789", key=lambda c: con.charWidth[ord(c)])
    widest_t = "".join(digit if c.isdigit() else c for c in f"{total:.3f}")
    texts = [line.replace("0.000", widest_t) if k == 1 else line
             for title in titles for k, line in enumerate(caption_lines(title, 0.0, slowmo, spread))]
    texts += [onset_text(o, True) for o in onsets if o is not None]
    legends = [legend_lines(np.asarray(s, bool)) for s in struck]
    line = int(con.charHeight) + 4
    return Sizes(max(text_width(con, t) for t in texts) + _pad(con), len(caption_lines("", 0.0, slowmo, spread)),
                 any(o is not None for o in onsets),
                 max(text_width(con, t) for legend in legends for t in legend) + _pad(con),
                 max(len(g) for g in legends), line, 3 * max(3, line // 6))


def block_boxes(layout: Layout, s: Sizes, width: int, height: int) -> Dict[str, Box]:
    """The boxes the blocks take under `layout`: "caption" (the title block) and "legend"."""
    boxes, filled = {}, {corner: 0 for corner in CORNERS}  # px taken in each corner by a block before
    for name, corner, w, h in (("caption", layout.caption, s.caption_width, s.caption_height),
                               ("legend", layout.legend, s.legend_width, s.legend_height)):
        left = EDGE if corner.endswith("left") else width - EDGE - w
        if corner.startswith("top"):
            top = EDGE + filled[corner]
        else:
            top = height - EDGE - filled[corner] - h
        boxes[name] = (left, top, left + w, top + h)
        filled[corner] += h + EDGE
    return boxes


# the 12 edges of a box whose 8 corners run over the signs (x, y, z) ∈ {-1, 1}³, z fastest (framing)
BOX_EDGES = tuple((a, b) for a in range(8) for b in range(a + 1, 8) if bin(a ^ b).count("1") == 1)


class Outlines:
    """Convex outlines in the picture (N, P, 2 px: the convex hull of each one's P points), zoomed
    about `centre` (2,) px; `hits(box, zoom)` says which come within CLEARANCE of a box by a
    separating-axis test over the box's axes and the normals of `edges` (pairs of point indices that
    hold every edge of each hull: by default every pair; for the 8 projected corners of a box, its
    12 edges BOX_EDGES, among which lie those of its outline). Uniform zoom leaves the normals as they
    are, so they and the outlines' extents along them are found once."""

    def __init__(self, points: np.ndarray, centre, edges: Optional[Sequence[Tuple[int, int]]] = None):
        points = np.asarray(points, float)
        self.points = points.reshape(-1, points.shape[-2], 2)
        self.centre = np.asarray(centre, float)
        i, j = np.array(edges).T if edges is not None else np.triu_indices(self.points.shape[1], 1)
        edge = self.points[:, j] - self.points[:, i]
        self.normals = np.stack([-edge[..., 1], edge[..., 0]], axis=-1)           # (N, pairs, 2)
        own = np.einsum("nkd,npd->nkp", self.normals, self.points)
        self.low, self.high = own.min(axis=-1), own.max(axis=-1)                   # (N, pairs)
        self.at_centre = self.normals @ self.centre                               # (N, pairs)
        self.lo, self.hi = self.points.min(axis=1), self.points.max(axis=1)        # (N, 2)

    def __len__(self) -> int:
        return len(self.points)

    def hits(self, box: Box, zoom: float = 1.0, clearance: int = CLEARANCE) -> np.ndarray:
        """(N,) bool: which outlines, zoomed by `zoom`, come within `clearance` px of `box`."""
        l, t, r, b = box[0] - clearance, box[1] - clearance, box[2] + clearance, box[3] + clearance
        lo, hi = self.centre + zoom * (self.lo - self.centre), self.centre + zoom * (self.hi - self.centre)
        near = (lo[:, 0] < r) & (hi[:, 0] > l) & (lo[:, 1] < b) & (hi[:, 1] > t)
        if not near.any():
            return near
        shift = (1 - zoom) * self.at_centre[near]
        low, high = shift + zoom * self.low[near], shift + zoom * self.high[near]
        theirs = self.normals[near] @ np.array([[l, r, l, r], [t, t, b, b]], float)  # (M, pairs, 4)
        apart = (high < theirs.min(axis=-1)) | (theirs.max(axis=-1) < low)
        out = near.copy()
        out[near] = ~apart.any(axis=1)
        return out


def _fits(boxes: Dict[str, Box], width: int, height: int) -> bool:
    """Whether the blocks' boxes lie inside the picture and clear of one another."""
    items = list(boxes.values())
    inside = all(b[0] >= 0 and b[1] >= 0 and b[2] <= width and b[3] <= height for b in items)
    return inside and not any(a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]
                              for k, a in enumerate(items) for b in items[k + 1:])


def choose(outlines: Outlines, s: Sizes, width: int, height: int, zooms: Sequence[float] = ZOOMS) -> Layout:
    """The first arrangement of PREFERENCE whose boxes fit the picture clear of one another and keep
    CLEARANCE from every one of `outlines` (the projected moving bodies over the replay); where none
    does, the one that does at the largest of `zooms` (about the outlines' centre), with that zoom;
    where none does at any, the one with the fewest outlines under its boxes at full size (zoom 1,
    clear False: zooming out would not free them, a picture too small for its captions)."""
    layouts = [(a, block_boxes(a, s, width, height)) for a in PREFERENCE]
    layouts = [(a, boxes) for a, boxes in layouts if _fits(boxes, width, height)] or layouts

    def first_free(zoom) -> Optional[Layout]:
        free: Dict[Box, bool] = {}
        for layout, boxes in layouts:
            if all(free.setdefault(box, not outlines.hits(box, zoom).any()) for box in boxes.values()):
                return Layout(layout.caption, layout.legend, float(zoom))
        return None

    coarse = list(zooms[::2])  # every other zoom first, then the one between the last two tried
    for k, zoom in enumerate(coarse):
        found = first_free(zoom)
        if found is not None:
            between = zooms[2 * k - 1] if k else None
            return (first_free(between) if between is not None else None) or found
    if len(zooms) % 2 == 0:
        found = first_free(zooms[-1])
        if found is not None:
            return found
    best, _ = min(layouts, key=lambda lb: sum(int(outlines.hits(box).sum()) for box in lb[1].values()))
    return Layout(best.caption, best.legend, 1.0, clear=False)


def draw(con: mujoco.MjrContext, layout: Layout, s: Sizes, width: int, height: int, lines: Sequence[str],
         struck: np.ndarray, t0: float, tf: float, total: float, onset: Optional[float]) -> Dict[str, Box]:
    """Draw the title block (`lines`, then the time bar: elapsed part from t0 to tf of [t0, total] s,
    the onset's tick, and its label) and the legend where `layout` puts them; returns the box each
    was drawn in (the union of its rectangles), px, row 0 at the top."""
    font = mujoco.mjtFont.mjFONT_NORMAL
    boxes = block_boxes(layout, s, width, height)
    drawn: Dict[str, Box] = {}

    def grow(name: str, box: Box):
        old = drawn.get(name)
        drawn[name] = box if old is None else (min(old[0], box[0]), min(old[1], box[1]),
                                               max(old[2], box[2]), max(old[3], box[3]))

    def label(name: str, box: Box, text: str, rgba, rgb):
        l, t, r, b = box
        mujoco.mjr_label(mujoco.MjrRect(l, height - b, r - l, b - t), font, text, *rgba, *rgb, con)
        grow(name, box)

    def rectangle(box: Box, *rgba):
        l, t, r, b = box
        mujoco.mjr_rectangle(mujoco.MjrRect(l, height - b, r - l, b - t), *rgba)
        grow("caption", box)

    l, y, r, _ = boxes["caption"]
    for text in lines:
        w = text_width(con, text) + _pad(con)
        left = l if layout.caption.endswith("left") else r - w
        label("caption", (left, y, left + w, y + s.line), text, CAPTION_RGBA, TEXT_RGB)
        y += s.line
    # the time bar, the block's width: elapsed part, onset tick, and a label that turns red once ξ may act
    bh = s.bar // 3
    span = max(total - t0, 1e-12)
    rectangle((l, y + bh, r, y + 2 * bh), 0.75, 0.75, 0.75, 0.9)
    done = int(round((r - l) * np.clip((tf - t0) / span, 0, 1)))
    if done:
        rectangle((l, y + bh, l + done, y + 2 * bh), 0.3, 0.3, 0.3, 1)
    if onset is not None and t0 <= onset <= total:
        xo = l + int(round((r - l) * (onset - t0) / span))
        rectangle((max(l, xo - 2), y, min(r, xo + 2), y + s.bar), 0.85, 0.1, 0.1, 1)
        on = tf >= onset
        text = onset_text(onset, on)
        tw = text_width(con, text) + _pad(con)
        lx = int(np.clip(xo - tw // 2, l, r - tw))
        label("caption", (lx, y + s.bar, lx + tw, y + s.bar + s.line), text, LEGEND_RGBA,
              (0.85, 0.05, 0.05) if on else (0.3, 0.3, 0.3))
    l, y, r, _ = boxes["legend"]
    for text, rgb in zip(legend_lines(struck), [(0.1, 0.1, 0.1), STRUCK_RGB, CALM_RGB]):
        label("legend", (l, y, r, y + s.line), text, LEGEND_RGBA, rgb)
        y += s.line
    return drawn
