# SPDX-License-Identifier: BSD-3-Clause
"""Throws thousands of random arrays (shapes, dtypes, layouts, NaN/inf patterns) at every binding of
the compiled core: each call must return or raise a catmanip error, never crash or raise anything else."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from catmanip import CatmanipError, InputError
from catmanip import _native as native_module

native = native_module.native
DTYPES = [
    np.float32,
    np.float32,
    np.float32,
    np.float64,
    np.int32,
    np.uint8,
    np.uint16,
    np.bool_,
    np.complex64,
]


def random_array(rng: np.random.Generator, trailing3: bool) -> object:
    """A random array, biased toward almost-valid point clouds."""
    kind = rng.integers(0, 10)
    if kind == 0:
        return [1.0, 2.0, 3.0] if rng.integers(2) else None
    if kind == 1 and trailing3:  # a valid cloud: finite float32, (N, 3) or organized (H, W, 3)
        shape = [int(rng.integers(0, 40)) for _ in range(int(rng.integers(1, 3)))] + [3]
        return np.ascontiguousarray(rng.normal(0, 1, shape), dtype=np.float32)
    ndim = int(rng.integers(0, 5))
    shape = [int(rng.integers(0, 40)) for _ in range(ndim)]
    if trailing3 and ndim >= 2 and rng.random() < 0.8:
        shape[-1] = 3
    dtype = DTYPES[int(rng.integers(len(DTYPES)))]
    scale = rng.choice([1e-6, 1, 1e3, 1e30]) if np.dtype(dtype).kind in "fc" else 100
    with np.errstate(invalid="ignore", over="ignore"):
        a = np.asarray((rng.normal(0, 1, shape) * scale).astype(dtype))
    if a.dtype.kind == "f" and a.size:
        pattern = rng.integers(0, 4)
        if pattern == 1:
            a.flat[rng.integers(0, a.size, max(1, a.size // 5))] = np.nan
        elif pattern == 2:
            a.flat[rng.integers(0, a.size, 1)] = np.inf
        elif pattern == 3:
            a[...] = np.nan
    if ndim >= 2 and rng.random() < 0.2:
        a = a[::2]  # non-contiguous
    if ndim >= 2 and rng.random() < 0.1:
        a = np.asfortranarray(a)
    return a


def call(outcomes: dict[str, dict[str, int]], fn, *args) -> None:
    """Calls ``fn``; counts under its name whether it returned ("ok") or raised a catmanip error."""
    counts = outcomes.setdefault(fn.__name__, {"ok": 0, "error": 0})
    try:
        fn(*args)
    except CatmanipError:
        counts["error"] += 1
    else:
        counts["ok"] += 1


def fuzz_cases(seed: int, n: int):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield rng, random_array(rng, trailing3=True)


@pytest.mark.parametrize("seed", range(4))
def test_fuzz_every_binding(seed, tmp_path):
    plane_params = native.PlaneFitParams()
    plane_params.max_iterations = 20
    seg_params = native.SegmentationParams()
    seg_params.min_points = 1
    scene_params = native.SceneParams()
    scene_params.plane.max_iterations = 20
    pca_params = native.PcaParams()
    plane = np.array([0.0, 0.0, -1.0, 1.0])
    outcomes: dict[str, dict[str, int]] = {}
    for rng, a in fuzz_cases(seed, 400):
        b = random_array(rng, trailing3=True)
        k = int(rng.integers(-2, 30))
        shaped = isinstance(a, np.ndarray) and a.ndim == 2  # width, height of a depth image
        call(
            outcomes,
            native.depth_to_cloud,
            a,
            *(a.shape[::-1] if shaped and rng.random() < 0.5 else rng.integers(-1, 40, 2).tolist()),
            100.0,
            100.0,
            10.0,
            10.0,
            float(rng.choice([1000.0, 1.0, 0.0, -1.0])),
        )
        call(
            outcomes,
            native.voxel_grid,
            a,
            b if rng.random() < 0.3 else None,
            float(rng.choice([0.01, 0.0, -1, 1e-9, 0.5])),
        )
        call(outcomes, native.fit_plane, a, plane_params)
        call(outcomes, native.segment_organized, a, plane if rng.random() < 0.8 else b, seg_params)
        call(outcomes, native.euclidean_clusters, a, plane if rng.random() < 0.5 else None, seg_params)
        call(outcomes, native.knn, a, b if rng.random() < 0.5 else a, k)
        call(outcomes, native.knn_self, a, k, bool(rng.integers(2)))
        call(outcomes, native.pca_frame, a, pca_params)
        call(outcomes, native.farthest_point_sampling, a, k)
        call(outcomes, native.random_sampling, int(rng.integers(-3, 50)), k, int(rng.integers(0, 2**63)))
        call(outcomes, native.segment_scene, a, scene_params)
        leaf = float(rng.choice([0.005, 0.0, -1.0]))
        min_points = int(rng.choice([1, 3]))  # PCL's PCA refuses clusters of fewer than 3 points
        call(outcomes, native.stock_pcl_pipeline, a, leaf, 0.01, 0.01, 0.02, min_points)
        path = str(tmp_path / "f.pcd")
        call(outcomes, native.write_pcd, path, a, b if rng.random() < 0.3 else None, "binary_compressed")
    # Every binding was reached with inputs it accepts and with inputs it rejects, so the cases exercise
    # both the computation and the checks (a binding that rejected everything would test nothing else).
    one_sided = {name: counts for name, counts in outcomes.items() if not (counts["ok"] and counts["error"])}
    assert not one_sided, f"bindings only returning or only raising: {one_sided}"


def test_fuzz_pcd_reader(tmp_path):
    """Random bytes, and valid files cut or corrupted at random places, never crash the reader."""
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(20, 30, 3)).astype(np.float32)
    good = tmp_path / "good.pcd"
    outcomes = {"ok": 0, "error": 0}
    for fmt in ("ascii", "binary", "binary_compressed"):
        native.write_pcd(str(good), pts, rng.integers(0, 255, (20, 30, 3), dtype=np.uint8), fmt)
        data = bytearray(good.read_bytes())
        for _ in range(150):
            mutated = bytearray(data)
            op = rng.integers(3)
            if op == 0:
                mutated = mutated[: int(rng.integers(0, len(mutated)))]
            elif op == 1:
                for pos in rng.integers(0, len(mutated), 8):
                    mutated[pos] = int(rng.integers(0, 256))
            else:
                mutated = bytearray(rng.bytes(int(rng.integers(0, 3000))))
            bad = tmp_path / "bad.pcd"
            bad.write_bytes(bytes(mutated))
            try:
                points, _ = native.read_pcd(str(bad))
                assert points.ndim == 3 and points.shape[2] == 3
                outcomes["ok"] += 1
            except CatmanipError:
                outcomes["error"] += 1
    assert outcomes["error"] > 200  # most mutations are caught as errors


# --- PCD header mutations, each read in a child process so that a crash (a signal) is seen ---------------

#: Reads the files listed on stdin ("index<TAB>path<TAB>reference.npy<TAB>check values"), one line of outcome
#: per file on stdout, flushed before the next file is read: the file after the last outcome of a child
#: that died is the one it died on.
_PCD_WORKER = r"""
import sys
import numpy as np
from catmanip.exceptions import DataFileError
from catmanip.io import read_pcd
refs = {}
for line in sys.stdin:
    index, path, ref, check = line.rstrip("\n").split("\t")
    if ref not in refs:
        refs[ref] = np.load(ref)
    want = refs[ref]
    try:
        got = read_pcd(path).points
    except DataFileError:
        print(index, "error", flush=True)
        continue
    except Exception as err:
        print(index, "other", type(err).__name__, str(err)[:200].replace("\n", " "), flush=True)
        continue
    if got.shape != want.shape:
        print(index, "wrong-shape", got.shape, want.shape, flush=True)
    elif check == "1" and not np.array_equal(got, want, equal_nan=True):
        print(index, "wrong-values", flush=True)
    else:
        print(index, "ok", flush=True)
"""

_UNKNOWN_LINES = [
    b"FOO bar",
    b"COLOR 1 2 3",
    b"WIDTHS 30",
    b"COLUMNS x y z",
    b"DATAFILE x",
    b"VERSIONS 0.7",
    b"x y z",
    b"1 2 3",
    b"nan nan nan",
    b"",
    b" ",
    b"\t",
    b"\r",
    b" \t \r",
    b"\x0b",
    b"\x0c",
    b"\x00",
    b"# a comment",
    b"#",
    b"  # an indented comment",
    b"# \xff\xfe\xc3\xa9 non-ASCII comment",
    b"\xef\xbb\xbfVERSION 0.7",
    b"\xc3\xa9\xff",
    b"DATA",
    b"DATA ascii",
    b"DATA binary",
    b"POINTS",
    b"WIDTH",
    b"FIELDS",
    b"SIZE",
    b"VIEWPOINT 0 0 0",
    b"VIEWPOINT 0 0 0 1 0 0 0",
    b"VERSION",
]
_NUMBERS = [
    b"-1",
    b"0",
    b"-0",
    b"+4",
    b"1",
    b"2",
    b"8",
    b"030",
    b"4294967295",
    b"4294967296",
    b"2147483648",
    b"18446744073709551615",
    b"18446744073709551616",
    b"99999999999999999999999",
    b"268435457",
    b"1073741824",
    b"1e9",
    b"3.5",
    b"nan",
    b"inf",
    b"0x10",
    b"",
    b"1 2",
    b"\xd9\xa3",
    b"\xff",
]


def _header_lines(data: bytes) -> tuple[list[bytes], bytes]:
    """The header's lines up to and including DATA (without their newlines), and the data after it."""
    lines, pos = [], 0
    while True:
        end = data.index(b"\n", pos)
        lines.append(data[pos:end])
        pos = end + 1
        if lines[-1].startswith(b"DATA"):
            return lines, data[pos:]


def _random_line(rng: np.random.Generator, header: list[bytes]) -> bytes:
    kind = rng.integers(5)
    if kind == 0:
        return _UNKNOWN_LINES[int(rng.integers(len(_UNKNOWN_LINES)))]
    if kind == 1:  # printable garbage
        return bytes(rng.integers(32, 127, int(rng.integers(1, 40))).astype(np.uint8))
    if kind == 2:  # any bytes but a newline
        raw = rng.integers(0, 256, int(rng.integers(1, 20))).astype(np.uint8)
        return bytes(raw[raw != 10])
    if kind == 3:  # a copy of a header line (a duplicated key)
        return header[int(rng.integers(len(header)))]
    key = header[int(rng.integers(len(header)))].split(b" ")[0]  # a known key with random values
    return (
        key + b" " + b" ".join(_NUMBERS[int(i)] for i in rng.integers(0, len(_NUMBERS), rng.integers(0, 5)))
    )


def _mutate(rng: np.random.Generator, lines: list[bytes]) -> tuple[list[bytes], str]:
    """One mutation of the header's lines; returns (lines, what was done)."""
    lines = list(lines)
    n = len(lines)
    op = int(rng.integers(8))
    if op == 0:  # insert a line before DATA, or right after it (the data then starts with it)
        at = int(rng.integers(0, n + 1))
        line = _random_line(rng, lines)
        lines.insert(at, line)
        return lines, f"insert {line!r} at {at}"
    if op == 1:
        at = int(rng.integers(n))
        return lines[:at] + lines[at + 1 :], f"remove line {at}"
    if op == 2:
        a, b = (int(i) for i in rng.integers(0, n, 2))
        lines[a], lines[b] = lines[b], lines[a]
        return lines, f"swap lines {a} and {b}"
    if op == 3:
        a, b = int(rng.integers(n)), int(rng.integers(n))
        lines.insert(b, lines.pop(a))
        return lines, f"move line {a} to {b}"
    if op == 4:
        a, b = int(rng.integers(n)), int(rng.integers(n + 1))
        lines.insert(b, lines[a])
        return lines, f"duplicate line {a} at {b}"
    if op == 5:  # a number out of range, negative, huge or not a number
        numeric = [i for i, ln in enumerate(lines) if any(t.isdigit() for t in ln.split(b" ")[1:])]
        at = numeric[int(rng.integers(len(numeric)))]
        tokens = lines[at].split(b" ")
        slots = [j for j, t in enumerate(tokens) if j and t.isdigit()]
        j = slots[int(rng.integers(len(slots)))]
        tokens[j] = _NUMBERS[int(rng.integers(len(_NUMBERS)))]
        lines[at] = b" ".join(tokens)
        return lines, f"line {at} -> {lines[at]!r}"
    if op == 6:  # a non-ASCII or control byte inside a line
        at = int(rng.integers(n))
        ln = bytearray(lines[at])
        byte = int(rng.choice([0, 9, 11, 12, 13, 0x80, 0xA0, 0xC3, 0xFF]))
        ln.insert(int(rng.integers(len(ln) + 1)), byte)
        lines[at] = bytes(ln)
        return lines, f"byte {byte:#x} into line {at}"
    # whitespace: CRLF, leading blanks, tabs between tokens, trailing blanks, a line cut short
    at = int(rng.integers(n))
    style = int(rng.integers(5))
    ln = lines[at]
    lines[at] = [
        ln + b"\r",
        b"  " + ln,
        ln.replace(b" ", b"\t"),
        ln + b"  ",
        ln[: int(rng.integers(len(ln) + 1))],
    ][style]
    return lines, f"line {at} -> {lines[at]!r}"


def _read_in_children(manifest: list[str], batch: int = 400) -> tuple[dict[int, str], list[tuple[int, int]]]:
    """Outcome per file index, and (index, signal) of each file a child died on (checked alone again)."""
    outcomes: dict[int, str] = {}
    crashes: list[tuple[int, int]] = []

    def run(rows: list[str]) -> tuple[int, list[str]]:
        proc = subprocess.run(
            [sys.executable, "-c", _PCD_WORKER],
            input="".join(rows),
            capture_output=True,
            text=True,
            timeout=600,
        )
        return proc.returncode, proc.stdout.splitlines()

    pending = list(manifest)
    while pending:
        rows, pending = pending[:batch], pending[batch:]
        rc, out = run(rows)
        for line in out:
            index, outcome = line.split(" ", 1)
            outcomes[int(index)] = outcome
        if rc == 0 and len(out) == len(rows):
            continue
        culprit = rows[len(out)]
        alone_rc, _ = run([culprit])
        crashes.append((int(culprit.split("\t")[0]), alone_rc if alone_rc < 0 else rc))
        outcomes[int(culprit.split("\t")[0])] = f"died (rc {rc}, alone {alone_rc})"
        pending = rows[len(out) + 1 :] + pending
    return outcomes, crashes


def pcd_header_mutants(folder: Path, per_base: int, seed: int = 0) -> tuple[list[str], dict[int, str]]:
    """Writes the mutants of 12 valid files (3 formats, with and without colour, organized and not) under
    ``folder``; returns the worker's manifest rows and what was done to each file."""
    rng = np.random.default_rng(seed)
    rows, what = [], {}
    for shape in ((20, 30), (1, 50)):
        pts = rng.normal(size=(*shape, 3)).astype(np.float32)
        pts[rng.random(shape) < 0.1] = np.nan
        cols = rng.integers(0, 256, (*shape, 3), dtype=np.uint8)
        for fmt in ("ascii", "binary", "binary_compressed"):
            for colors in (cols, None):
                base = folder / f"base_{shape[0]}_{fmt}_{colors is not None}.pcd"
                native.write_pcd(str(base), pts, colors, fmt)
                ref = base.with_suffix(".npy")
                np.save(ref, native.read_pcd(str(base))[0])
                lines, body = _header_lines(base.read_bytes())
                for _ in range(per_base):
                    mutated, done = lines, []
                    for _ in range(int(rng.integers(1, 3))):
                        mutated, step = _mutate(rng, mutated)
                        done.append(step)
                    index = len(rows)
                    path = folder / f"m{index:05d}.pcd"
                    path.write_bytes(b"\n".join(mutated) + b"\n" + body)
                    # Where the header still ends with its one DATA line, the data starts where it did:
                    # the values must be the original ones (always for ascii, whose lines are checked).
                    ends_as_before = (
                        mutated[-1].split() == lines[-1].split()
                        and [ln.split()[:1] for ln in mutated].count([b"DATA"]) == 1
                    )
                    check = ends_as_before or fmt == "ascii"
                    rows.append(f"{index}\t{path}\t{ref}\t{int(check)}\n")
                    what[index] = f"{base.name}: " + "; ".join(done)
    return rows, what


def test_fuzz_pcd_header_lines(tmp_path):
    """Lines of a valid header inserted (unknown keys, garbage, empty, blank, comments, non-ASCII), removed,
    reordered, duplicated, or with numbers out of range: each file, read in a child process, either reads
    with the original shape (and values, where the data cannot have moved) or raises DataFileError; no
    signal, no other exception."""
    rows, what = pcd_header_mutants(tmp_path, per_base=125)
    outcomes, crashes = _read_in_children(rows)
    assert len(outcomes) == len(rows) == 1500
    bad = {i: o for i, o in outcomes.items() if o not in ("ok", "error")}
    report = "\n".join(f"{what[i]} -> {o}" for i, o in sorted(bad.items())[:30])
    assert not crashes and not bad, f"{len(crashes)} signals, {len(bad)} bad outcomes:\n{report}"
    counts = {k: sum(o == k for o in outcomes.values()) for k in ("ok", "error")}
    assert counts["ok"] > 150 and counts["error"] > 600, counts  # both paths are exercised


def test_cli_segment_pcd_with_an_unknown_first_line(tmp_path):
    """The crash of the issue, through the command line: an error and a non-zero exit, not a signal."""
    pts = np.random.default_rng(1).normal(size=(20, 30, 3)).astype(np.float32)
    good = tmp_path / "good.pcd"
    native.write_pcd(str(good), pts, None, "binary")
    lines, body = _header_lines(good.read_bytes())
    bad = tmp_path / "bad.pcd"
    bad.write_bytes(b"\n".join([lines[0], b"FOO bar", *lines[1:]]) + b"\n" + body)
    proc = subprocess.run(
        [sys.executable, "-m", "catmanip", "segment", str(bad)], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode > 0, proc.returncode
    assert "FOO bar" in proc.stderr and "line 2" in proc.stderr, proc.stderr


# --- numbers handed to the wrappers: extremes of every integer and float argument -------------------------

_INTS = {
    "max_iterations",
    "seed",
    "max_samples",
    "min_points",
    "max_points",
    "max_pixel_gap",
    "bridge_radius",
}
_INTS |= {"k", "count", "num_points"}
_SEED64 = {"random_sampling", "resample fps", "resample random"}  # 64-bit seeds: 2**40 is one
_EXTREMES: list[object] = [
    2**40,
    2**63,
    2**64,
    -(2**40),
    -1,
    0,
    1,
    True,
    False,
    5.7,
    -0.0,
    1e300,
    float("nan"),
    float("inf"),
    -float("inf"),
    np.int64(2**40),
    np.float32("nan"),
    np.uint8(3),
    np.bool_(True),
    "3",
    None,
    [1],
    1j,
]


def _wrappers() -> dict[str, tuple[object, list[str]]]:
    """Each wrapper bound to valid data, and the names of its number arguments."""
    import catmanip.perception as P
    from catmanip.io import DEFAULT_INTRINSICS

    rng = np.random.default_rng(0)
    flat = rng.normal(size=(300, 3)).astype(np.float32)
    table = np.zeros((30, 40, 3), np.float32)
    v, u = np.mgrid[0:30, 0:40]
    table[..., 0], table[..., 1], table[..., 2] = (u - 20) * 0.01, (v - 15) * 0.01, 1.0
    table[10:20, 10:20, 2] = 0.95  # a box on the table
    depth = np.full((480, 640), 800, np.uint16)
    plane = np.array([0.0, 0.0, -1.0, 1.0])
    scene_fields = [f for f in P.SceneParams.__dataclass_fields__ if f != "plane_axis"]
    return {
        "depth_to_cloud": (
            lambda **kw: P.depth_to_cloud(depth, DEFAULT_INTRINSICS, **kw),
            ["min_depth", "max_depth"],
        ),
        "voxel_grid": (lambda leaf_size=0.05: P.voxel_grid(flat, leaf_size), ["leaf_size"]),
        "fit_plane": (
            lambda **kw: P.fit_plane(table, **kw),
            [
                "distance_threshold",
                "max_iterations",
                "seed",
                "eps_angle",
                "min_inlier_fraction",
                "max_samples",
            ],
        ),
        "fit_plane with axis": (
            lambda **kw: P.fit_plane(table, axis=(0, 0, 1), **kw),
            ["eps_angle"],
        ),
        "segment_objects": (
            lambda **kw: P.segment_objects(table, plane, **kw),
            [
                "min_height",
                "max_height",
                "cluster_tolerance",
                "min_points",
                "max_points",
                "max_extent",
                "max_depth",
                "max_pixel_gap",
                "bridge_radius",
            ],
        ),
        "euclidean_clusters": (
            lambda **kw: P.euclidean_clusters(flat, **kw),
            [
                "min_height",
                "max_height",
                "cluster_tolerance",
                "min_points",
                "max_points",
                "max_extent",
                "max_depth",
            ],
        ),
        "knn": (lambda k=5: P.knn(flat, k), ["k"]),
        "pca_frame": (
            lambda **kw: P.pca_frame(flat, **kw),
            ["up_threshold", "skew_threshold", "view_threshold", "reference_threshold"],
        ),
        "farthest_point_sampling": (lambda count=10: P.farthest_point_sampling(flat, count), ["count"]),
        "random_sampling": (
            lambda num_points=300, count=10, seed=0: P.random_sampling(num_points, count, seed),
            ["num_points", "count", "seed"],
        ),
        "resample fps": (lambda **kw: P.resample(flat, **{"count": 10, **kw}), ["count", "seed"]),
        "resample random": (
            lambda **kw: P.resample(flat, **{"count": 10, "method": "random", **kw}),
            ["count", "seed"],
        ),
        "observe_scene": (lambda **kw: P.observe_scene(table, params=P.SceneParams(**kw)), scene_fields),
    }


def test_wrapper_numbers_are_checked():
    """Every number argument of every wrapper, given each extreme (2**40, -1, bools, NaN, inf, 5.7, a
    string, None, ...): the call returns or raises InputError, never a pybind TypeError, an OverflowError
    or a silently truncated count; what is never valid (a bool, a string, NaN, a fraction for a count, an
    integer beyond a C int) is an InputError that names the argument."""
    leaks, silent = [], []
    outcomes = {"ok": 0, "error": 0}
    for wrapper, (fn, names) in _wrappers().items():
        for name in names:
            for value in _EXTREMES:
                never_valid = (
                    isinstance(value, bool | np.bool_ | str | list | complex)
                    or value is None
                    or (isinstance(value, float | np.floating) and np.isnan(value))
                    or (name in _INTS and isinstance(value, float) and not float(value).is_integer())
                    or (name in _INTS and isinstance(value, int | np.integer) and abs(int(value)) >= 2**40)
                ) and not (
                    wrapper in _SEED64
                    and name == "seed"
                    and isinstance(value, int | np.integer)
                    and not isinstance(value, bool)
                    and 0 <= int(value) < 2**64
                )
                try:
                    fn(**{name: value})
                except CatmanipError as err:
                    outcomes["error"] += 1
                    if never_valid and name not in str(err):
                        silent.append(f"{wrapper}({name}={value!r}): message does not name it: {err}")
                except Exception as err:  # any other exception is the finding
                    leaks.append(f"{wrapper}({name}={value!r}): {type(err).__name__}: {err}")
                else:
                    outcomes["ok"] += 1
                    if never_valid:
                        silent.append(f"{wrapper}({name}={value!r}) was accepted")
    assert not leaks, "\n".join(leaks[:30])
    assert not silent, "\n".join(silent[:30])
    assert outcomes["ok"] > 50 and outcomes["error"] > 500, outcomes


@pytest.mark.parametrize("seed", range(2))
def test_fuzz_wrappers_with_random_numbers(seed):
    """Random combinations of the extremes over all of a wrapper's number arguments at once."""
    rng = np.random.default_rng(seed)
    leaks = []
    for wrapper, (fn, names) in _wrappers().items():
        for _ in range(25):
            kwargs = {n: _EXTREMES[int(rng.integers(len(_EXTREMES)))] for n in names if rng.random() < 0.5}
            try:
                fn(**kwargs)
            except CatmanipError:
                pass
            except Exception as err:  # any other exception is the finding
                leaks.append(f"{wrapper}(**{kwargs!r}): {type(err).__name__}: {err}")
    assert not leaks, "\n".join(leaks[:30])


def test_pcd_paths_are_checked(tmp_path):
    from catmanip.io import read_pcd, write_pcd

    pts = np.zeros((2, 3), np.float32)
    for bad in (123, None, b"x.pcd", "a\x00b.pcd", 1.5, True):
        with pytest.raises(InputError, match="path"):
            read_pcd(bad)
        with pytest.raises(InputError, match="path"):
            write_pcd(bad, pts)
    for fmt in (None, 1, ["ascii"]):
        with pytest.raises(InputError, match="format"):
            write_pcd(tmp_path / "x.pcd", pts, format=fmt)
