"""The 3-D view's geometry: compliance ellipsoids against their quadratic form, mesh thinning,
capsules, and a URDF's visuals placed as its ``<origin>`` says (a hand-written URDF with a
binary STL, a box and a cylinder)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mpcc.viz.ellipsoid import (
    ellipsoid_surface,
    magnification,
    nice_factor,
    principal_circles,
    semi_axes,
    translational_block,
)
from mpcc.viz.meshes import load_visuals, thin_mesh
from mpcc.viz.primitives import capsule, uv_sphere
from mpcc.viz.urdf_visuals import read_stl


def _spd(seed: int) -> np.ndarray:
    g = np.random.default_rng(seed)
    A = g.normal(size=(6, 6)) * 1e-3
    return A @ A.T + 1e-5 * np.eye(6)


@given(st.integers(0, 10_000), st.floats(0.5, 50.0), st.floats(0.1, 100.0))
def test_ellipsoid_points_are_the_displacements_under_a_force_of_that_size(
    seed: int, force: float, k: float
) -> None:
    # Independent route: x = k R C_t f + p with |f| = F  <=>  |C_t^-1 R^T (x - p)| = k F.
    C = _spd(seed)
    Ct = translational_block(C)
    g = np.random.default_rng(seed + 1)
    frame = pin.SE3(np.asarray(pin.exp3(g.normal(size=3))), g.normal(size=3))
    V, _ = uv_sphere()
    X = ellipsoid_surface(Ct, force, k, frame, V)
    body = (X - frame.translation) @ np.asarray(frame.rotation)
    np.testing.assert_allclose(
        np.linalg.norm(np.linalg.solve(Ct, body.T), axis=0), k * force, rtol=1e-9
    )
    # the block is the displacement under a pure force: C [f; 0] restricted to translation
    f = g.normal(size=3)
    np.testing.assert_allclose(Ct @ f, (C @ np.r_[f, 0, 0, 0])[:3], rtol=1e-12, atol=1e-18)


def test_semi_axes_are_the_longest_and_shortest_displacements(rng: np.random.Generator) -> None:
    Ct = translational_block(_spd(7))
    u = rng.normal(size=(20000, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    lengths = np.linalg.norm(ellipsoid_surface(Ct, 10.0, 1.0, pin.SE3.Identity(), u), axis=1)
    axes = semi_axes(Ct, 10.0)
    assert axes[0] >= axes[1] >= axes[2] > 0
    np.testing.assert_allclose([lengths.max(), lengths.min()], axes[[0, 2]], rtol=2e-2)
    assert lengths.max() <= axes[0] * (1 + 1e-12) and lengths.min() >= axes[2] * (1 - 1e-12)


def test_principal_circles_map_to_the_ellipses_through_the_semi_axes() -> None:
    Ct = translational_block(_spd(3))
    U = principal_circles(Ct)
    rows = U[~np.isnan(U[:, 0])]
    np.testing.assert_allclose(np.linalg.norm(rows, axis=1), 1.0, rtol=1e-12)
    assert np.isnan(U[:, 0]).sum() == 3
    X = ellipsoid_surface(Ct, 10.0, 1.0, pin.SE3.Identity(), rows)
    lam, vecs = np.linalg.eigh(Ct)
    for k in range(3):  # each semi-axis end ±10 λ_k v_k is on two of the three ellipses
        for sign in (1.0, -1.0):
            d = np.linalg.norm(X - sign * 10.0 * lam[k] * vecs[:, k], axis=1)
            assert np.sum(d < 1e-12 * lam.max()) >= 2, (k, sign)


@given(st.floats(1e-9, 1e9))
def test_nice_factor_is_a_round_number_just_below(x: float) -> None:
    f = nice_factor(x)
    mantissa = f / 10.0 ** np.floor(np.log10(f) + 1e-12)
    assert min(abs(mantissa - m) for m in (1, 2, 5)) < 1e-9
    assert x / 2.5 - 1e-12 * x <= f <= x * (1 + 1e-12)


def test_magnification_draws_the_largest_at_most_the_target() -> None:
    assert magnification(0.05, 0.26) == 5.0
    assert magnification(2.0, 0.3) == pytest.approx(0.1)
    assert magnification(0.0, 0.3) == 1.0
    with pytest.raises(ValueError, match="positive"):
        nice_factor(-1.0)


def test_thinning_keeps_the_shape_to_within_a_cell() -> None:
    r, cell = 0.1, 0.02
    V, F = uv_sphere(60, 100)
    V2, F2 = thin_mesh(r * V, F, cell)
    assert len(F2) < len(F) / 10
    # cluster means lie within a cell's diagonal of the surface
    assert np.abs(np.linalg.norm(V2, axis=1) - r).max() < np.sqrt(3) * cell
    np.testing.assert_allclose(V2.min(axis=0), -r, atol=np.sqrt(3) * cell)
    assert F2.min() == 0 and F2.max() == len(V2) - 1  # every vertex used
    assert np.all((F2[:, 0] != F2[:, 1]) & (F2[:, 1] != F2[:, 2]) & (F2[:, 0] != F2[:, 2]))
    assert len(np.unique(np.sort(F2, axis=1), axis=0)) == len(F2)


def test_capsule_surface_is_at_its_radius_from_the_segment(rng: np.random.Generator) -> None:
    a, b, r = rng.normal(size=3), rng.normal(size=3), 0.04
    V, F = capsule(a, b, r)
    t = np.clip((V - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
    dist = np.linalg.norm(V - (a + t[:, None] * (b - a)), axis=1)
    np.testing.assert_allclose(dist, r, rtol=1e-9)
    assert F.max() == len(V) - 1


def _write_stl(path: Path, V: np.ndarray, F: np.ndarray) -> None:
    rec = np.zeros(len(F), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    rec["v"] = V[F]
    path.write_bytes(b"\0" * 80 + np.uint32(len(F)).tobytes() + rec.tobytes())


URDF = """<robot name="t">
  <link name="base"/>
  <link name="arm">
    <visual><origin xyz="0.1 0.2 0.3" rpy="0.3 -0.2 0.5"/>
      <geometry><mesh filename="{stl}"/></geometry></visual>
    <visual><origin xyz="0 0 0.5"/><geometry><box size="0.2 0.4 0.6"/></geometry></visual>
    <visual><geometry><cylinder radius="0.05" length="0.3"/></geometry></visual>
  </link>
  <joint name="j" type="revolute"><parent link="base"/><child link="arm"/>
    <origin xyz="0 0 1"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
  <link name="tool">
    <visual><origin xyz="0 0 0.1"/><geometry><box size="0.02 0.02 0.02"/></geometry></visual>
  </link>
  <joint name="fix" type="fixed"><parent link="arm"/><child link="tool"/>
    <origin xyz="0.3 0 0" rpy="0 0 1"/></joint>
</robot>
"""


def test_visuals_are_placed_in_their_link_frame(tmp_path: Path) -> None:
    tet = np.array([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.1]])
    _write_stl(tmp_path / "tet.stl", tet, np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]))
    (tmp_path / "t.urdf").write_text(URDF.format(stl="tet.stl"))
    vis = load_visuals(tmp_path / "t.urdf", cell=1e-4)
    assert vis.error is None and vis.skipped == []
    assert [m.link for m in vis.meshes] == ["arm"] * 3 + ["tool"]
    stl, bx, cyl, tool = vis.meshes
    # a link on a fixed joint (merged into its parent's joint): still in its own frame
    np.testing.assert_allclose(tool.vertices.mean(axis=0), [0, 0, 0.1], atol=1e-12)
    origin = pin.SE3(np.asarray(pin.rpy.rpyToMatrix(0.3, -0.2, 0.5)), np.array([0.1, 0.2, 0.3]))
    expected = tet @ np.asarray(origin.rotation).T + origin.translation
    got = stl.vertices[np.lexsort(stl.vertices.T[::-1])]
    np.testing.assert_allclose(got, expected[np.lexsort(expected.T[::-1])], atol=1e-6)
    np.testing.assert_allclose(bx.vertices.min(axis=0), [-0.1, -0.2, 0.2], atol=1e-12)
    np.testing.assert_allclose(bx.vertices.max(axis=0), [0.1, 0.2, 0.8], atol=1e-12)
    np.testing.assert_allclose(np.abs(cyl.vertices[:, 2]).max(), 0.15, atol=1e-12)
    assert stl.source.endswith("tet.stl") and bx.source == "Box"


def test_without_pinocchios_loader_stl_and_primitives_are_read_from_the_file(
    tmp_path: Path,
) -> None:
    # one missing mesh makes Pinocchio refuse the whole visual model; the URDF's own
    # reading keeps the rest, placed as Pinocchio places them
    tet = np.array([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.1]])
    _write_stl(tmp_path / "tet.stl", tet, np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]))
    (tmp_path / "t.urdf").write_text(URDF.format(stl="tet.stl"))
    full = load_visuals(tmp_path / "t.urdf", cell=1e-4)
    broken = URDF.format(stl="tet.stl").replace(
        '<link name="base"/>',
        '<link name="base"><visual><geometry><mesh filename="package://gone/x.dae"/>'
        "</geometry></visual></link>",
    )
    (tmp_path / "b.urdf").write_text(broken)
    vis = load_visuals(tmp_path / "b.urdf", cell=1e-4)
    assert vis.error is not None and "x.dae" in vis.error
    assert vis.skipped == ["base_0 (mesh package://gone/x.dae not found)"]
    assert [m.link for m in vis.meshes] == [m.link for m in full.meshes]
    for a, b in zip(vis.meshes, full.meshes, strict=True):
        key_a, key_b = np.lexsort(a.vertices.T[::-1]), np.lexsort(b.vertices.T[::-1])
        np.testing.assert_allclose(a.vertices[key_a], b.vertices[key_b], atol=1e-6)
        assert len(a.faces) == len(b.faces)


def test_ascii_stl_reads_as_binary(tmp_path: Path) -> None:
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)
    F = np.array([[0, 2, 1], [0, 1, 3]])
    _write_stl(tmp_path / "b.stl", V, F)
    facets = "".join(
        "facet normal 0 0 0\nouter loop\n"
        + "".join(f"vertex {x} {y} {z}\n" for x, y, z in V[f])
        + "endloop\nendfacet\n"
        for f in F
    )
    (tmp_path / "a.stl").write_text(f"solid t\n{facets}endsolid t\n")
    for name in ("a.stl", "b.stl"):
        Vs, Fs = read_stl(tmp_path / name)
        np.testing.assert_allclose(Vs[Fs], V[F], atol=1e-7)
    (tmp_path / "c.stl").write_text("not a mesh")
    with pytest.raises(ValueError, match="not an STL"):
        read_stl(tmp_path / "c.stl")


def test_a_missing_mesh_is_reported_not_dropped(tmp_path: Path) -> None:
    (tmp_path / "t.urdf").write_text(URDF.format(stl="missing.stl"))
    vis = load_visuals(tmp_path / "t.urdf")
    assert vis.error is not None and "missing.stl" in vis.error
    assert vis.skipped == ["arm_0 (mesh missing.stl not found)"]
    assert [m.source for m in vis.meshes] == ["Box", "Cylinder", "Box"]


@pytest.mark.parametrize("diag", [(5e-3, 2e-4, 2e-4), (1e-3, 1e-3, 1e-3), (2e-3, 0.0, 0.0)])
def test_the_default_magnification_is_the_largest_round_factor_within_both_limits(
    diag: tuple[float, float, float],
) -> None:
    from mpcc.viz.view3d import auto_magnification, scene_size
    from mpcc.viz.view3d_scene import PointCompliance, Scene3D

    chain = np.array([[0.0, 0.0, 0.0], [0.6, 0.4, 0.3], [0.9, 0.0, 0.5]])
    C = np.diag(diag)
    pt = PointCompliance("object", pin.SE3.Identity(), C, 0.5 * C, None)
    scene = Scene3D("s", "exact", ["a"], [chain], [], {}, pin.SE3.Identity(), None, [], [pt], [])
    k, size, F = auto_magnification(scene, 10.0), scene_size(scene), 10.0
    a = F * np.array(diag)

    def fits(m: float) -> bool:
        return m * a.max() <= 0.25 * size and m * np.prod(a) ** (1 / 3) <= 0.06 * size

    assert fits(k)
    bigger = [m * 10.0**e for e in range(-3, 6) for m in (1, 2, 5) if m * 10.0**e > k * 1.0001]
    assert not fits(min(bigger))
