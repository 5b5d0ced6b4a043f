#!/usr/bin/env python3
"""Check that an exported VTU file is a valid closed, outward-oriented sphere-like surface.

Usage:
    python scripts/check_mesh.py FILE.vtu [--area A] [--volume V] [--rtol R] [--normals NAME]

The file is read with meshio and the following checks are run, one output line each,
``PASS <check>: <numbers>`` or ``FAIL <check>: <numbers>``:

  read               meshio can read the file
  triangles-only     every cell block is "triangle", and there is at least one triangle
  indices            every triangle index refers to an existing point
  finite-points      all coordinates are finite
  degenerate         no triangle has (near) zero area: area > 1e-12 * diag**2, where diag is
                     the bounding-box diagonal (a repeated vertex index gives exactly zero)
  unused-points      every point is a corner of some triangle
  duplicate-points   no two points coincide within 1e-12 * diag
  closed             every undirected edge is shared by exactly two triangles
  oriented           every directed edge occurs exactly once (consistent orientation)
  vertex-manifold    the triangles around each vertex form a single edge-connected fan
  connected          the surface is one connected piece
  euler              V - E + F = 2 (V: referenced points, E: undirected edges, F: triangles)
  outward-volume     signed volume sum(p0 . (p1 x p2)) / 6 is positive
  normals-unit       (if the point-data vector array exists) | |n| - 1 | <= 1e-9 everywhere
  normals-outward    (same) n . (area-weighted mean of incident triangle normals) > 0 at
                     >= 99 % of the referenced points
  area, volume       (if --area / --volume) polyhedral area / signed volume agree with the
                     expected value within --rtol (relative difference)

Closed + oriented + vertex-manifold + connected + Euler characteristic 2 together mean the
surface is a topological sphere. A final line ``mesh-check: N passed, M failed`` summarises;
the exit status is 0 when every check passed, 1 when any failed (2 for bad arguments).
A missing normals array under the default name "normal" is reported as SKIP and not
counted; a missing array named explicitly with --normals is a failure.

Requires Python >= 3.11, meshio and numpy.
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

DEGENERATE_RTOL = 1e-12  # triangle area relative to diag**2
DUPLICATE_RTOL = 1e-12  # point distance relative to diag
NORMAL_UNIT_TOL = 1e-9
NORMAL_OUTWARD_FRACTION = 0.99
DEFAULT_NORMALS = "normal"


class Report:
    """Collects check results and prints one line per check."""

    def __init__(self) -> None:
        self.passed = 0
        self.failed = 0

    def check(self, name: str, ok: bool, detail: str) -> bool:
        ok = bool(ok)
        print(f"{'PASS' if ok else 'FAIL'} {name}: {detail}", flush=True)
        if ok:
            self.passed += 1
        else:
            self.failed += 1
        return ok

    @staticmethod
    def skip(name: str, detail: str) -> None:
        print(f"SKIP {name}: {detail}", flush=True)

    def finish(self) -> int:
        print(f"mesh-check: {self.passed} passed, {self.failed} failed", flush=True)
        return 0 if self.failed == 0 else 1


def components(n: int, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Connected-component labels of the graph with n nodes and edges (i[k], j[k]).

    Label propagation (each node takes the smallest label among itself and its
    neighbours) with pointer jumping; at the fixed point the label is constant on each
    component and, since labels only ever move within a component, distinct across them.
    """
    labels = np.arange(n)
    if i.size == 0:
        return labels
    while True:
        m = np.minimum(labels[i], labels[j])
        new = labels.copy()
        np.minimum.at(new, i, m)
        np.minimum.at(new, j, m)
        new = new[new]
        if np.array_equal(new, labels):
            return labels
        labels = new


def count_duplicate_points(points: np.ndarray, tol: float) -> tuple[int, float]:
    """Number of point pairs closer than tol (Euclidean), and the smallest such distance.

    Sort along the axis of largest extent, then compare each point with its k-th
    successor for k = 1, 2, ... while some successor is within tol along that axis.
    """
    n = len(points)
    if n < 2:
        return 0, math.inf
    axis = int(np.argmax(np.ptp(points, axis=0)))
    order = np.argsort(points[:, axis], kind="stable")
    p = points[order]
    x = p[:, axis]
    pairs = 0
    closest = math.inf
    for k in range(1, n):
        window = x[k:] - x[:-k] <= tol
        if not window.any():
            break
        idx = np.nonzero(window)[0]
        d = np.linalg.norm(p[idx + k] - p[idx], axis=1)
        close = d <= tol
        if close.any():
            pairs += int(close.sum())
            closest = min(closest, float(d[close].min()))
    return pairs, closest


def rel_diff(measured: float, expected: float) -> float:
    return abs(measured - expected) / abs(expected)


def check_mesh(args: argparse.Namespace) -> int:
    import meshio  # imported here so that --help works without meshio

    rep = Report()
    try:
        mesh = meshio.read(args.file)
    except SystemExit:
        # meshio reports some failures on stderr and calls sys.exit itself.
        rep.check(
            "read",
            False,
            f"meshio could not read {args.file} (its message is on stderr)",
        )
        return rep.finish()
    except Exception as exc:  # noqa: BLE001 -- meshio raises many types; all mean unreadable
        rep.check(
            "read",
            False,
            f"meshio could not read {args.file}: {type(exc).__name__}: {exc}",
        )
        return rep.finish()
    rep.check("read", True, f"{args.file}")

    points = np.asarray(mesh.points, dtype=float)
    if points.ndim != 2 or points.shape[1] not in (2, 3):
        rep.check("triangles-only", False, f"points array has shape {points.shape}")
        return rep.finish()
    if points.shape[1] == 2:
        points = np.column_stack([points, np.zeros(len(points))])
    npts = len(points)

    tri_blocks = [np.asarray(c.data) for c in mesh.cells if c.type == "triangle"]
    other = {}
    for c in mesh.cells:
        if c.type != "triangle":
            other[c.type] = other.get(c.type, 0) + len(c.data)
    tris = (
        np.concatenate(tri_blocks).astype(np.int64)
        if tri_blocks
        else np.zeros((0, 3), dtype=np.int64)
    )
    ntri = len(tris)
    other_txt = ", ".join(f"{v} {k}" for k, v in sorted(other.items())) or "none"
    rep.check(
        "triangles-only",
        ntri > 0 and not other,
        f"{ntri} triangle cells; other cells: {other_txt}",
    )
    if ntri == 0:
        return rep.finish()

    bad = (tris < 0) | (tris >= npts)
    if not rep.check(
        "indices",
        not bad.any(),
        f"{int(bad.sum())} of {tris.size} triangle indices outside [0, {npts})",
    ):
        return rep.finish()

    finite = np.isfinite(points).all(axis=1)
    if not rep.check(
        "finite-points",
        finite.all(),
        f"{int((~finite).sum())} of {npts} points non-finite",
    ):
        return rep.finish()

    lo, hi = points.min(axis=0), points.max(axis=0)
    diag = float(np.linalg.norm(hi - lo))
    # Centre the coordinates: same areas and (for closed surfaces) same volume, but
    # better-conditioned triple products.
    pc = points - 0.5 * (lo + hi)
    p0, p1, p2 = pc[tris[:, 0]], pc[tris[:, 1]], pc[tris[:, 2]]
    # 2 * area * unit normal, oriented by the vertex order.
    cross = np.cross(p1 - p0, p2 - p0)
    areas = 0.5 * np.linalg.norm(cross, axis=1)
    area = float(areas.sum())
    volume = float(np.einsum("ij,ij->i", p0, np.cross(p1, p2)).sum() / 6.0)
    print(
        f"info: {npts} points, {ntri} triangles, bounding-box diagonal {diag:.6g}, "
        f"area {area:.12g}, volume {volume:.12g}"
    )

    repeated = (
        (tris[:, 0] == tris[:, 1])
        | (tris[:, 1] == tris[:, 2])
        | (tris[:, 2] == tris[:, 0])
    )
    degenerate = (areas <= DEGENERATE_RTOL * diag**2) | repeated
    rep.check(
        "degenerate",
        not degenerate.any(),
        f"{int(degenerate.sum())} degenerate triangles ({int(repeated.sum())} with a "
        f"repeated vertex); min area {areas.min():.6g} "
        f"(threshold {DEGENERATE_RTOL:g} * diag^2 = {DEGENERATE_RTOL * diag**2:.3g})",
    )

    used = np.zeros(npts, dtype=bool)
    used[tris.ravel()] = True
    nused = int(used.sum())
    rep.check("unused-points", nused == npts, f"{npts - nused} of {npts} points unused")

    tol = DUPLICATE_RTOL * diag
    pairs, closest = count_duplicate_points(points, tol)
    rep.check(
        "duplicate-points",
        pairs == 0,
        f"{pairs} coincident point pairs within {tol:.3g} (1e-12 * diag)"
        + (f", closest {closest:.3g}" if pairs else ""),
    )

    # Half-edges: triangle t, local corner k, from tris[t, k] to tris[t, (k + 1) % 3].
    src = tris.ravel()
    dst = tris[:, [1, 2, 0]].ravel()
    directed = np.stack([src, dst], axis=1)
    undirected = np.sort(directed, axis=1)

    ukeys, uinv, ucount = np.unique(
        undirected, axis=0, return_inverse=True, return_counts=True
    )
    uinv = uinv.ravel()
    nedges = len(ukeys)
    boundary = int((ucount == 1).sum())
    nonmanifold = int((ucount > 2).sum())
    rep.check(
        "closed",
        boundary == 0 and nonmanifold == 0,
        f"{nedges} edges: {boundary} in one triangle only (boundary), "
        f"{nonmanifold} in more than two",
    )

    _, dcount = np.unique(directed, axis=0, return_counts=True)
    repeated_dir = int((dcount > 1).sum())
    rep.check(
        "oriented",
        repeated_dir == 0,
        f"{repeated_dir} directed edges occur more than once",
    )

    # Vertex fans: nodes are corners 3 t + k; two corners of the same vertex are joined
    # when their triangles share an edge through that vertex. Half-edges of the same
    # undirected edge are chained in sorted order.
    h = np.arange(3 * ntri)
    t = h // 3
    k = h % 3
    corner_src = 3 * t + k
    corner_dst = 3 * t + (k + 1) % 3
    src_is_lo = src <= dst
    corner_lo = np.where(src_is_lo, corner_src, corner_dst)
    corner_hi = np.where(src_is_lo, corner_dst, corner_src)
    order = np.argsort(uinv, kind="stable")
    same = uinv[order[1:]] == uinv[order[:-1]]
    a, b = order[:-1][same], order[1:][same]
    corner_i = np.concatenate([corner_lo[a], corner_hi[a]])
    corner_j = np.concatenate([corner_lo[b], corner_hi[b]])
    fan = components(3 * ntri, corner_i, corner_j)
    corner_vertex = tris.ravel()
    nfans = len(np.unique(np.stack([corner_vertex, fan], axis=1), axis=0))
    pinched = nfans - nused
    rep.check(
        "vertex-manifold",
        pinched == 0,
        f"{nfans} vertex fans for {nused} vertices ({pinched} extra fans at pinched vertices)",
    )

    labels = components(npts, ukeys[:, 0], ukeys[:, 1])
    npieces = len(np.unique(labels[used]))
    rep.check("connected", npieces == 1, f"{npieces} connected pieces")

    euler = nused - nedges + ntri
    rep.check(
        "euler",
        euler == 2,
        f"V - E + F = {nused} - {nedges} + {ntri} = {euler} (sphere: 2)",
    )

    rep.check("outward-volume", volume > 0, f"signed volume {volume:.12g}")

    normals_name = args.normals if args.normals is not None else DEFAULT_NORMALS
    pdata = mesh.point_data or {}
    if normals_name not in pdata:
        available = ", ".join(sorted(pdata)) or "none"
        if args.normals is None:
            rep.skip(
                "normals",
                f"no point-data array '{normals_name}' (available: {available})",
            )
        else:
            rep.check(
                "normals",
                False,
                f"no point-data array '{normals_name}' (available: {available})",
            )
    else:
        normals = np.asarray(pdata[normals_name], dtype=float)
        if normals.shape != (npts, 3):
            rep.check(
                "normals",
                False,
                f"'{normals_name}' has shape {normals.shape}, expected ({npts}, 3)",
            )
        else:
            dev = np.abs(np.linalg.norm(normals, axis=1) - 1.0)
            max_dev = float(np.nanmax(dev)) if np.isfinite(dev).any() else math.nan
            nonfinite = int((~np.isfinite(dev)).sum())
            rep.check(
                "normals-unit",
                bool(np.all(dev <= NORMAL_UNIT_TOL)),
                f"'{normals_name}': max | |n| - 1 | = {max_dev:.3g} (tol {NORMAL_UNIT_TOL:g}), "
                f"{int((dev > NORMAL_UNIT_TOL).sum()) + nonfinite} of {npts} off",
            )
            vertex_normal = np.zeros((npts, 3))
            for c in range(3):
                np.add.at(vertex_normal, tris[:, c], cross)
            dots = np.einsum("ij,ij->i", normals, vertex_normal)[used]
            positive = int((dots > 0).sum())
            frac = positive / nused
            rep.check(
                "normals-outward",
                frac >= NORMAL_OUTWARD_FRACTION,
                f"'{normals_name}' . (area-weighted triangle normal) > 0 at {positive} of "
                f"{nused} referenced points ({100 * frac:.2f} %, need >= "
                f"{100 * NORMAL_OUTWARD_FRACTION:g} %)",
            )

    if args.area is not None:
        d = rel_diff(area, args.area)
        rep.check(
            "area",
            d <= args.rtol,
            f"measured {area:.12g}, expected {args.area:.12g}, "
            f"relative difference {d:.3e} (rtol {args.rtol:g})",
        )
    if args.volume is not None:
        d = rel_diff(volume, args.volume)
        rep.check(
            "volume",
            d <= args.rtol,
            f"measured {volume:.12g}, expected {args.volume:.12g}, "
            f"relative difference {d:.3e} (rtol {args.rtol:g})",
        )

    return rep.finish()


def positive_float(text: str) -> float:
    value = float(text)
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text}")
    return value


def nonnegative_float(text: str) -> float:
    value = float(text)
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"expected a finite number >= 0, got {text}")
    return value


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description="Check that a VTU triangle surface is a closed, consistently and "
        "outward oriented topological sphere; optionally compare its area and volume.",
    )
    parser.add_argument("file", help="the .vtu file to check")
    parser.add_argument("--area", type=positive_float, help="expected surface area")
    parser.add_argument(
        "--volume", type=positive_float, help="expected enclosed volume"
    )
    parser.add_argument(
        "--rtol",
        type=nonnegative_float,
        default=1e-2,
        help="relative tolerance for --area and --volume (default 1e-2)",
    )
    parser.add_argument(
        "--normals",
        default=None,
        help=f"point-data vector array holding unit outward normals (default "
        f"'{DEFAULT_NORMALS}', checked only if present; an explicit name must exist)",
    )
    args = parser.parse_args(argv)
    return check_mesh(args)


if __name__ == "__main__":
    sys.exit(main())
