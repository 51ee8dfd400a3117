"""magrec_plot.py's PDF markers (_install_fast_pdf_markers) against matplotlib's own draw_markers:
the same marker XObjects placed at the same points, read back from the decompressed page of a
figure with several marker curves (NaN gaps, a curve partly outside its axes, one with few
points that matplotlib draws its own way)."""
import pathlib
import re
import sys
import zlib

import numpy as np
import pytest

matplotlib = pytest.importorskip("matplotlib")
matplotlib.use("Agg")
from matplotlib.backends import backend_pdf  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))
import magrec_plot  # noqa: E402

TOKEN = re.compile(rb"[^\s]+")


def marker_placements(pdf_bytes):
    """(marker name, x, y) of every XObject drawn, in page order: a tiny interpreter of the
    content streams' q / Q / cm / Do operators (translation only, as the markers use)."""
    placed = []
    for stream in re.findall(rb"stream\r?\n(.*?)\r?\nendstream", pdf_bytes, re.S):
        try:
            text = zlib.decompress(stream)
        except zlib.error:
            continue
        stack, offset, operands = [], np.zeros(2), []
        for token in TOKEN.findall(text):
            if token == b"q":
                stack.append(offset.copy())
            elif token == b"Q":
                offset = stack.pop() if stack else np.zeros(2)
            elif token == b"cm":
                a, b, c, d, e, f = (float(x) for x in operands[-6:])
                if (a, b, c, d) == (1.0, 0.0, 0.0, 1.0):
                    offset = offset + (e, f)
            elif token == b"Do" and operands[-1].startswith(b"/M"):  # not the glyphs' XObjects
                placed.append((operands[-1].decode(), offset[0], offset[1]))
            if token in (b"q", b"Q", b"cm", b"Do") or token.isalpha():
                operands = []
            else:
                operands.append(token)
    return placed


def figure():
    fig = Figure(figsize=(6, 4), dpi=100)
    ax = fig.add_subplot(1, 1, 1)
    t = np.linspace(0.0, 10.0, 3001)
    y = np.sin(t) + 0.05 * np.cos(37 * t)
    y[500:520] = np.nan
    ax.plot(t, y, linestyle="none", marker=".", markersize=2.0)
    ax.plot(t, 0.5 * y, color="0.4", linewidth=0.6, marker="o", markersize=1.8, markerfacecolor="none")
    ax.plot(t, 3.0 * y, linestyle="none", marker=".", markersize=2.0)  # partly beyond the y limits
    ax.plot([1.0, 2.0], [0.2, 0.3], linestyle="none", marker="s")  # few points: matplotlib's path
    ax.set_ylim(-1.5, 1.5)
    FigureCanvasAgg(fig)
    return fig


def render(tmp_path, name):
    path = tmp_path / name
    figure().savefig(path, format="pdf")
    return path.read_bytes()


def test_fast_markers_place_the_same_markers_as_matplotlib(tmp_path, monkeypatch):
    original = backend_pdf.RendererPdf.draw_markers
    monkeypatch.setattr(backend_pdf.RendererPdf, "draw_markers", original)
    monkeypatch.setattr(backend_pdf.RendererPdf, "_magrec_fast_markers", False, raising=False)
    reference = marker_placements(render(tmp_path, "matplotlib.pdf"))
    magrec_plot._install_fast_pdf_markers()
    assert backend_pdf.RendererPdf.draw_markers is not original
    fast = marker_placements(render(tmp_path, "fast.pdf"))

    assert len(fast) == len(reference)
    # every finite sample of the first two curves, and the third's inside the page
    assert 2 * (3001 - 20) + 1000 < len(reference) < 3 * (3001 - 20)
    assert [name for name, _, _ in fast] == [name for name, _, _ in reference]
    error = max(max(abs(a[1] - b[1]), abs(a[2] - b[2])) for a, b in zip(fast, reference))
    assert error < 1e-3  # points (1/72 in)
