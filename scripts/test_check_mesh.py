#!/usr/bin/env python3
"""Self-test of scripts/check_mesh.py.

Builds good and deliberately broken triangle surfaces with numpy, writes them as VTU files
with meshio into a temporary directory, runs check_mesh.py on each (with the interpreter
running this script) and asserts that exactly the expected checks fail:

  good sphere (with --area/--volume of the exact sphere)   -> all pass, exit 0
  flipped triangle                                          -> oriented
  missing triangle                                          -> closed, euler
  inward normals                                            -> normals-outward
  all triangles reversed                                    -> outward-volume, normals-outward
  ... and further cases (see CASES below).

Usage: python scripts/test_check_mesh.py
Prints one line per case and ``N passed, M failed``; exits 1 if any case failed.
Requires Python >= 3.11, meshio and numpy.
"""

from __future__ import annotations

import math
import re
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import meshio
import numpy as np

CHECK_MESH = Path(__file__).resolve().with_name("check_mesh.py")
RADIUS = 1.5


def icosphere(levels: int, radius: float = RADIUS) -> tuple[np.ndarray, np.ndarray]:
    """Subdivided icosahedron on a sphere; triangles counter-clockwise seen from outside."""
    t = (1.0 + math.sqrt(5.0)) / 2.0
    pts = [
        (-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0),
        (0, -1, t), (0, 1, t), (0, -1, -t), (0, 1, -t),
        (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1),
    ]  # fmt: skip
    pts = [np.array(p, dtype=float) / np.linalg.norm(p) for p in pts]
    tris = [
        (0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11),
        (1, 5, 9), (5, 11, 4), (11, 10, 2), (10, 7, 6), (7, 1, 8),
        (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9),
        (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1),
    ]  # fmt: skip

    def mid(a: int, b: int, midpoints: dict[tuple[int, int], int]) -> int:
        key = (min(a, b), max(a, b))
        if key not in midpoints:
            m = pts[a] + pts[b]
            pts.append(m / np.linalg.norm(m))
            midpoints[key] = len(pts) - 1
        return midpoints[key]

    for _ in range(levels):
        cache: dict[tuple[int, int], int] = {}
        refined = []
        for a, b, c in tris:
            ab, bc, ca = mid(a, b, cache), mid(b, c, cache), mid(c, a, cache)
            refined += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        tris = refined
    return radius * np.array(pts), np.array(tris, dtype=np.int64)


def torus(nu: int = 24, nv: int = 12, big: float = 2.0, small: float = 0.6):
    """Outward-oriented torus grid with its exact unit normals."""
    u = 2 * np.pi * np.arange(nu) / nu
    v = 2 * np.pi * np.arange(nv) / nv
    uu, vv = np.meshgrid(u, v, indexing="ij")
    ring = big + small * np.cos(vv)
    pts = np.stack([ring * np.cos(uu), ring * np.sin(uu), small * np.sin(vv)], -1)
    nrm = np.stack([np.cos(vv) * np.cos(uu), np.cos(vv) * np.sin(uu), np.sin(vv)], -1)

    def idx(i: int, j: int) -> int:
        return (i % nu) * nv + (j % nv)

    tris = []
    for i in range(nu):
        for j in range(nv):
            tris += [(idx(i, j), idx(i + 1, j), idx(i + 1, j + 1))]
            tris += [(idx(i, j), idx(i + 1, j + 1), idx(i, j + 1))]
    return pts.reshape(-1, 3), np.array(tris, dtype=np.int64), nrm.reshape(-1, 3)


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


@dataclass
class Case:
    name: str
    points: np.ndarray | None = None
    cells: list = field(default_factory=list)
    point_data: dict = field(default_factory=dict)
    args: list[str] = field(default_factory=list)
    expect_fail: frozenset[str] = frozenset()
    expect_in_output: str | None = None
    raw_bytes: bytes | None = None  # write these instead of a mesh


def build_cases() -> list[Case]:
    pts, tris = icosphere(3)
    nrm = unit(pts)
    exact = [
        "--area", repr(4 * math.pi * RADIUS**2),
        "--volume", repr(4 / 3 * math.pi * RADIUS**3),
    ]  # fmt: skip
    cases = []

    def sphere_case(name, expect=(), points=pts, triangles=tris, normals=nrm, **kw):
        pd = {} if normals is None else {"normal": normals}
        return Case(
            name,
            points,
            [("triangle", triangles)],
            pd,
            expect_fail=frozenset(expect),
            **kw,
        )

    cases.append(sphere_case("good sphere", args=exact))
    cases.append(sphere_case("good sphere, no normals array (SKIP)", normals=None,
                             expect_in_output="SKIP normals"))  # fmt: skip

    flipped = tris.copy()
    flipped[17] = flipped[17][[0, 2, 1]]
    cases.append(sphere_case("flipped triangle", ["oriented"], triangles=flipped))

    cases.append(
        sphere_case("missing triangle", ["closed", "euler"], triangles=tris[1:])
    )

    cases.append(sphere_case("inward normals", ["normals-outward"], normals=-nrm))

    cases.append(
        sphere_case(
            "all triangles reversed",
            ["outward-volume", "normals-outward"],
            triangles=tris[:, [0, 2, 1]],
        )
    )

    off = nrm.copy()
    off[5] *= 1 + 1e-6
    cases.append(sphere_case("non-unit normal", ["normals-unit"], normals=off))

    cases.append(
        sphere_case(
            "explicit --normals name missing",
            ["normals"],
            args=["--normals", "velocity"],
        )
    )

    wrong = ["--volume", repr(1.1 * 4 / 3 * math.pi * RADIUS**3)]
    cases.append(sphere_case("volume 10 % off", ["volume"], args=wrong))
    cases.append(
        sphere_case("volume 10 % off, --rtol 0.2", args=wrong + ["--rtol", "0.2"])
    )

    cases.append(
        sphere_case(
            "unused point",
            ["unused-points"],
            points=np.vstack([pts, [0.0, 0.0, 0.0]]),
            normals=np.vstack([nrm, [0.0, 0.0, 1.0]]),
        )
    )

    # Point 0 duplicated; one triangle through point 0 uses the copy instead.
    dup_tris = tris.copy()
    k = int(np.nonzero((tris == 0).any(axis=1))[0][0])
    dup_tris[k][dup_tris[k] == 0] = len(pts)
    cases.append(
        sphere_case(
            "duplicate point",
            ["duplicate-points", "closed", "euler"],
            points=np.vstack([pts, pts[:1]]),
            triangles=dup_tris,
            normals=np.vstack([nrm, nrm[:1]]),
        )
    )

    # Zero-area sliver in an otherwise valid closed surface: split triangle (a, b, c) at
    # the midpoint m of ab into (a, m, c), (m, b, c) and close the gap with (a, b, m).
    a, b, c = tris[0]
    m = len(pts)
    sliver = np.vstack([tris[1:], [(a, m, c), (m, b, c), (a, b, m)]])
    cases.append(
        sphere_case(
            "zero-area triangle",
            ["degenerate"],
            points=np.vstack([pts, 0.5 * (pts[a] + pts[b])]),
            triangles=sliver,
            normals=np.vstack([nrm, unit(pts[a] + pts[b])]),
        )
    )

    cases.append(
        Case(
            "line cell besides triangles",
            pts,
            [("triangle", tris), ("line", np.array([[0, 1]]))],
            {"normal": nrm},
            expect_fail=frozenset(["triangles-only"]),
        )
    )

    shift = np.array([4 * RADIUS, 0.0, 0.0])
    cases.append(
        sphere_case(
            "two disjoint spheres",
            ["connected", "euler"],
            points=np.vstack([pts, pts + shift]),
            triangles=np.vstack([tris, tris + len(pts)]),
            normals=np.vstack([nrm, nrm]),
        )
    )

    # Two spheres touching at one shared vertex: the +x pole of the first is the -x pole
    # of the second (the icosphere is point-symmetric).
    i, j = int(np.argmax(pts[:, 0])), int(np.argmin(pts[:, 0]))
    second = pts + (pts[i] - pts[j])
    keep = np.arange(len(pts)) != j
    remap = np.empty(len(pts), dtype=np.int64)
    remap[keep] = len(pts) + np.arange(len(pts) - 1)
    remap[j] = i
    cases.append(
        sphere_case(
            "two spheres sharing a vertex",
            ["vertex-manifold", "euler"],
            points=np.vstack([pts, second[keep]]),
            triangles=np.vstack([tris, remap[tris]]),
            normals=np.vstack([nrm, nrm[keep]]),
        )
    )

    tp, tt, tn = torus()
    cases.append(Case("torus", tp, [("triangle", tt)], {"normal": tn},
                      expect_fail=frozenset(["euler"])))  # fmt: skip

    cases.append(Case("unreadable file", raw_bytes=b"<VTKFile this is not a mesh",
                      expect_fail=frozenset(["read"])))  # fmt: skip
    return cases


SUMMARY = re.compile(r"^mesh-check: (\d+) passed, (\d+) failed$")


def run_case(case: Case, tmp: Path, index: int) -> str | None:
    """Runs check_mesh.py on the case; returns None on success, else the reason."""
    path = tmp / f"case{index:02d}.vtu"
    if case.raw_bytes is not None:
        path.write_bytes(case.raw_bytes)
    else:
        meshio.write(
            path,
            meshio.Mesh(case.points, case.cells, point_data=case.point_data),
        )
    proc = subprocess.run(
        [sys.executable, str(CHECK_MESH), str(path), *case.args],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    lines = proc.stdout.splitlines()
    failed = {ln.split()[1].rstrip(":") for ln in lines if ln.startswith("FAIL ")}
    npass = sum(ln.startswith("PASS ") for ln in lines)
    summaries = [SUMMARY.match(ln) for ln in lines if SUMMARY.match(ln)]
    expected_rc = 1 if case.expect_fail else 0

    problems = []
    if proc.returncode != expected_rc:
        problems.append(f"exit status {proc.returncode}, expected {expected_rc}")
    if failed != case.expect_fail:
        problems.append(
            f"failed checks {sorted(failed)}, expected {sorted(case.expect_fail)}"
        )
    if len(summaries) != 1 or lines[-1] != summaries[0].group(0):
        problems.append("no single final 'mesh-check: N passed, M failed' line")
    elif (int(summaries[0].group(1)), int(summaries[0].group(2))) != (
        npass,
        len(failed),
    ):
        problems.append("summary counts disagree with the PASS/FAIL lines")
    if case.expect_in_output and case.expect_in_output not in proc.stdout:
        problems.append(f"output lacks {case.expect_in_output!r}")
    if not problems:
        return None
    return (
        "; ".join(problems)
        + "\n--- stdout\n"
        + proc.stdout
        + "--- stderr\n"
        + proc.stderr
    )


def main() -> int:
    if not CHECK_MESH.is_file():
        print(f"cannot find {CHECK_MESH}")
        print("0 passed, 1 failed")
        return 1
    cases = build_cases()
    passed = failed = 0
    with tempfile.TemporaryDirectory(prefix="check_mesh_test_") as tmp:
        for index, case in enumerate(cases):
            reason = run_case(case, Path(tmp), index)
            if reason is None:
                passed += 1
                expect = ", ".join(sorted(case.expect_fail)) or "none"
                print(f"ok   {case.name} (failing checks: {expect})")
            else:
                failed += 1
                print(f"FAIL {case.name}: {reason}")
    print(f"{passed} passed, {failed} failed")
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
