"""``mpcc view``: the page is self-contained, holds the expected parts, draws the scenario's
compliances where they are (checked against the scenario file, not the code that drew
them), falls back to capsules when the meshes do not load, and renders to a non-blank
picture in a real browser (headless Chromium)."""

from __future__ import annotations

import base64
import json
import os
import re
import shutil
import subprocess
from html.parser import HTMLParser
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from mpcc.cli import main
from mpcc.scenario.load import scenario_from_dict
from tests.cli import run_mpcc

SCENARIO = "baxter-wall"


def _scenario_data() -> dict[str, Any]:
    text = resources.files("mpcc.scenario").joinpath(f"builtins/{SCENARIO}.yaml").read_text()
    return yaml.safe_load(text)


@pytest.fixture(scope="module")
def page(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str, str]:
    out = tmp_path_factory.mktemp("view") / "view.html"
    res = run_mpcc("view", SCENARIO, "--out", str(out), timeout=900)
    assert res.returncode == 0, res.stderr
    return out, out.read_text(encoding="utf-8"), res.stdout


def _array(v: Any) -> np.ndarray:
    """A plotly data array: a list, or a typed array ``{dtype, bdata}`` (base64)."""
    if isinstance(v, dict) and "bdata" in v:
        return np.frombuffer(base64.b64decode(v["bdata"]), dtype=np.dtype(v["dtype"]))
    return np.array([np.nan if x is None else x for x in v], dtype=float)


def _traces(text: str) -> dict[str, dict[str, Any]]:
    """The traces the page hands to ``Plotly.newPlot``, by name."""
    start = text.index("Plotly.newPlot(")
    at = text.index("[", start)
    traces, _ = json.JSONDecoder().raw_decode(text[at:])
    out: dict[str, dict[str, Any]] = {}
    for t in traces:
        out.setdefault(t.get("name", ""), t)
    return out


def _points(t: dict[str, Any]) -> np.ndarray:
    P = np.c_[_array(t["x"]), _array(t["y"]), _array(t["z"])]
    return P[~np.isnan(P[:, 0])]


def _force_and_factor(text: str) -> tuple[float, float]:
    m = re.search(r"under a ([\d.]+) N force .*?magnified ×([\d.]+)", text)
    assert m, "the page states the force and the magnification"
    return float(m.group(1)), float(m.group(2))


class _Tags(HTMLParser):
    """The page's tags and attributes (script bodies are data, not tags)."""

    def __init__(self) -> None:
        super().__init__()
        self.tags: list[tuple[str, dict[str, str | None]]] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.tags.append((tag, dict(attrs)))


def test_the_page_is_self_contained(page: tuple[Path, str, str]) -> None:
    _, text, stdout = page
    parser = _Tags()
    parser.feed(text)
    tags = parser.tags
    scripts = [a for t, a in tags if t == "script"]
    assert scripts and all("src" not in a for a in scripts), scripts
    assert not [t for t, _ in tags if t in ("link", "img", "iframe", "object", "embed")]
    remote = [(t, a) for t, a in tags for v in a.values() if v and re.match(r"\s*(https?:)?//", v)]
    assert not remote, remote
    assert "plotly.js v" in text and len(text) > 3_000_000  # the library itself is inlined
    assert "wrote " in stdout and "×" in stdout


def test_the_page_holds_every_part(page: tuple[Path, str, str]) -> None:
    names = set(_traces(page[1]))
    expected = {
        "arm left (URDF meshes)",
        "arm right (URDF meshes)",
        "robot body (URDF meshes)",
        "object (box 0.2 × 0.3 × 0.2 m)",
        "wall obstacle0",
        "contact left (frictionless)",
        "contact right (rigid)",
        "frame object",
        "frame left_wrist",
        "C* object (desired)",
        "C_true object (realised)",
        "C* left_wrist (desired)",
        "C_true left_wrist (realised)",
    }
    assert expected <= names, expected - names
    assert not any("capsules" in n for n in names)
    assert "link meshes of the URDF" in page[1]


def test_the_ellipsoids_are_the_scenarios_compliances(page: tuple[Path, str, str]) -> None:
    text = page[1]
    traces = _traces(text)
    force, k = _force_and_factor(text)
    data = _scenario_data()
    # the object's frame is world-aligned at its pose: |C_t^-1 (x - p)| = k F on the surface
    p = np.array(data["object"]["pose"][:3])
    Ct = np.diag(data["compliance"]["object"][:3])
    for name in ("C* object (desired)", "C_true object (realised)"):
        d = _points(traces[name]) - p
        r = np.linalg.norm(np.linalg.solve(Ct, d.T), axis=0)
        np.testing.assert_allclose(r, k * force, rtol=2e-3, err_msg=name)
    # the wrist's ellipsoid: centred where the wrist crosses the wall (the left hole's
    # centre, by the scenario's construction), semi-axes k F diag(C*_t) largest first
    X = _points(traces["C* left_wrist (desired)"])
    hole = data["obstacles"][0]["holes"][0]["center"]
    np.testing.assert_allclose(X.mean(axis=0), hole, atol=1e-3)
    spread = np.linalg.svd(X - X.mean(axis=0), compute_uv=False)
    half = np.ptp((X - X.mean(axis=0)) @ np.linalg.svd(X - X.mean(axis=0))[2].T, axis=0) / 2
    axes = k * force * np.sort(data["compliance"]["virtual_objects"]["left_wrist"][:3])[::-1]
    np.testing.assert_allclose(half, axes, rtol=2e-2)
    assert spread[0] > spread[1]


def test_the_contact_arrows_end_at_the_grasp_points_along_the_normals(
    page: tuple[Path, str, str],
) -> None:
    traces = _traces(page[1])
    data = _scenario_data()
    p = np.array(data["object"]["pose"][:3])  # world-aligned object
    for g in data["grasps"]:
        line = _points(traces[f"contact {g['arm']} ({g['contact']})"])
        np.testing.assert_allclose(line[-1], p + np.array(g["point"]), atol=1e-9)
        direction = (line[-1] - line[0]) / np.linalg.norm(line[-1] - line[0])
        np.testing.assert_allclose(direction, g["normal"], atol=1e-9)


def _chromium_or_skip() -> str:
    exe = shutil.which("chromium")
    if exe is None:
        if os.environ.get("CI") == "true":
            pytest.fail("chromium is missing in CI (.ci/run installs Debian's package)")
        pytest.skip("no chromium on this machine (Debian's package chromium; .ci/run installs it)")
    return exe


def screenshot(exe: str, html: Path, png: Path, *extra: str) -> None:
    """Render ``html`` in headless Chromium (software WebGL) to ``png``, 1200 × 900 px."""
    flags = [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--enable-unsafe-swiftshader",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={png.parent / 'profile'}",
        "--window-size=1200,900",
        "--virtual-time-budget=10000",
        f"--screenshot={png}",
        *extra,
    ]
    res = subprocess.run(
        [exe, *flags, html.resolve().as_uri()], capture_output=True, text=True, timeout=600
    )
    assert res.returncode == 0 and png.is_file(), res.stderr[-2000:]


def blank_signs(png: Path) -> list[str]:
    """What says the picture's 3-D scene is blank (empty: it is drawn)."""
    import matplotlib.image as mpimg

    img = mpimg.imread(png)[:, :, :3]
    assert img.shape[:2] == (900, 1200)
    plot = img[80:700, :950]  # the 3-D scene, below the heading, left of the legend
    r, g, b = plot[..., 0], plot[..., 1], plot[..., 2]
    drawn = (plot.min(axis=2) < 0.9).mean()
    colours = len(np.unique(np.round(plot * 15).reshape(-1, 3), axis=0))
    left = ((b - r > 0.15) & (b - g > 0.05)).mean()  # the left arm, blue
    right = ((g - r > 0.15) & (g - b > 0.1)).mean()  # the right arm, green
    purple = int(((r - g > 0.15) & (b - g > 0.1)).sum())  # the C_true wires
    # Measured on baxter-wall: 31 % drawn, 436 colours, 2.4 % blue, 1.9 % green and 410
    # purple pixels; with WebGL off (plotly's message instead of the scene): 0.35 %, 24,
    # 0.29 % (the message's link), 0 and 0.
    signs = []
    if drawn < 0.08:
        signs.append(f"only {100 * drawn:.2f} % of the scene is drawn")
    if colours < 100:
        signs.append(f"only {colours} distinct colours")
    if left < 0.006 or right < 0.006:
        signs.append(f"arms: {100 * left:.2f} % blue, {100 * right:.2f} % green pixels")
    if purple < 100:
        signs.append(f"ellipsoids: {purple} purple pixels")
    return signs


def test_the_page_renders_in_a_browser(page: tuple[Path, str, str], tmp_path: Path) -> None:
    exe = _chromium_or_skip()
    screenshot(exe, page[0], tmp_path / "view.png")
    assert blank_signs(tmp_path / "view.png") == []


def test_the_blank_check_sees_a_scene_that_did_not_draw(
    page: tuple[Path, str, str], tmp_path: Path
) -> None:
    exe = _chromium_or_skip()  # the control: the same page with WebGL off
    screenshot(exe, page[0], tmp_path / "off.png", "--disable-webgl", "--disable-3d-apis")
    assert len(blank_signs(tmp_path / "off.png")) == 4


def test_arms_without_meshes_are_capsules_and_the_page_says_so(tmp_path: Path) -> None:
    from mpcc.scenario.robot_file import resolve_urdf
    from mpcc.viz.view3d_page import write_view

    urdf = tmp_path / "baxter.urdf"  # alone: its package:// meshes cannot be found
    shutil.copy(resolve_urdf("baxter"), urdf)
    data = _scenario_data()
    data["robot"]["urdf"] = str(urdf)
    result = write_view(scenario_from_dict(data), tmp_path / "v.html", magnify=3)
    text = (tmp_path / "v.html").read_text(encoding="utf-8")
    assert result.scene.capsule_arms == ["left", "right"] and result.magnify == 3
    # the DAE link meshes are missing; the hands' box and cylinder visuals (accelerometer,
    # camera, range sensor: read from the URDF itself) still load, so joint w2's links
    # are drawn and every other segment is a capsule
    for arm in ("left", "right"):
        joints = [n for _, n in result.scene.capsules[arm]]
        assert joints == [f"{arm}_{j}" for j in ("s0", "s1", "e0", "e1", "w0", "w1")]
    names = set(_traces(text))
    assert {"arm left (capsules: no mesh loaded)", "arm right (capsules: no mesh loaded)"} <= names
    assert "drawn as capsules" in text and "visual model not read" in text
    assert "magnified ×3" in text


def test_planar_scenarios_are_refused_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "p.html"
    assert main(["view", "planar-collision-avoidance", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert (
        err.startswith("mpcc: error: kind: mpcc view draws spatial scenarios") and "\n" not in err
    )
    assert not out.exists()


@pytest.mark.parametrize(
    ("args", "field"),
    [
        (["--force", "0"], "--force"),
        (["--magnify", "-2"], "--magnify"),
        (["-m", "nope"], "--method"),
    ],
)
def test_bad_options_name_the_option(
    args: list[str], field: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "p.html"
    assert main(["view", SCENARIO, "--out", str(out), *args]) == 2
    assert capsys.readouterr().err.startswith(f"mpcc: error: {field}: ")
    assert not out.exists()
