# SPDX-License-Identifier: BSD-3-Clause
"""Fuzz of the command line with bad input: every subcommand (and the top level) with a few hundred bad
arguments and files, generated from a seed out of tiny valid inputs (bad numbers, booleans and strings in
JSON, missing, unwritable and special paths, corrupt PNG, PCD, JSON and OBJ files).

Each case must end with: no signal, no traceback, exit status 1 or 2, exactly one non-empty line on stderr
that names the problem (the option or the path involved) and is not an internal error, and no file of its
sandbox changed (cases run with their own sandbox as the current folder, which holds a decoy user file and a
decoy user folder; only the outputs a case declares may change).

The cases run as ``python -m catmanip`` does (``runpy`` of ``catmanip.__main__``), each in a child forked
by a driver (this file run as a script), so that a crash is isolated and measured; two drivers share them.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import random
import re
import runpy
import signal
import struct
import subprocess
import sys
import time
import zlib
from collections import Counter
from pathlib import Path
from typing import Any

import pytest

#: The seed of the generated cases (same seed, same cases).
SEED = 9
#: Seconds a case may run before it is killed (and counted as a failure).
CASE_TIMEOUT = 120.0
#: Drivers run side by side (the test machine has two cores).
DRIVERS = 2

DECOY_FILE = "decoy.txt"
DECOY_DIR = "decoy_dir"


@dataclasses.dataclass
class Case:
    """One bad command line.

    Attributes:
        name: Unique, says what is bad.
        argv: The arguments after ``catmanip`` (paths relative to the sandbox, the current folder).
        names: The error line must contain one of these (the option or the path involved).
        files: Files to create in the sandbox: relative path -> bytes, or None for an empty folder.
        copies: Valid inputs copied into the sandbox: (name in the valid fixture folder, relative path).
        outputs: Relative paths in the sandbox that may change (nothing else may).
        valid: A valid command line that the bad ones are compared with: it must exit 0, print nothing on
            stderr and change nothing.
        same_as: The valid case this one may also match instead of failing: a mutant that reads as the
            original (exit 0 and the same output, timings aside) is not bad input.
    """

    name: str
    argv: list[str]
    names: list[str]
    files: dict[str, bytes | None] = dataclasses.field(default_factory=dict)
    copies: list[tuple[str, str]] = dataclasses.field(default_factory=list)
    outputs: list[str] = dataclasses.field(default_factory=list)
    valid: bool = False
    same_as: str | None = None


# ------------------------------------------------------------------------------------------ the driver


def _snapshot(root: Path, allowed: list[str]) -> dict[str, tuple]:
    """Every path under ``root`` (not under an ``allowed`` one) with its kind, size, mtime and sha256."""
    skip = [root / a for a in allowed]
    snap: dict[str, tuple] = {}
    for folder, dirs, files in os.walk(root):
        here = Path(folder)
        for name in dirs + files:
            p = here / name
            if any(p == s or s in p.parents for s in skip):
                continue
            st = p.lstat()
            rel = str(p.relative_to(root))
            if p.is_symlink():
                snap[rel] = ("link", os.readlink(p))
            elif p.is_dir():
                snap[rel] = ("dir",)
            else:
                digest = hashlib.sha256(p.read_bytes()).hexdigest()
                snap[rel] = ("file", st.st_size, st.st_mtime_ns, digest)
    return snap


def _changes(before: dict[str, tuple], after: dict[str, tuple]) -> list[str]:
    changed = [f"removed {p}" for p in sorted(set(before) - set(after))]
    changed += [f"created {p}" for p in sorted(set(after) - set(before))]
    changed += [f"changed {p}" for p in sorted(set(before) & set(after)) if before[p] != after[p]]
    return changed


def _child(argv: list[str], cwd: str, stdout: str, stderr: str) -> None:
    """In the forked child: runs ``python -m catmanip ARGV`` in ``cwd``; never returns."""
    code = 1
    try:
        os.chdir(cwd)
        null = os.open(os.devnull, os.O_RDONLY)
        os.dup2(null, 0)
        for fd, path in ((1, stdout), (2, stderr)):
            os.dup2(os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644), fd)
        sys.argv = ["catmanip", *argv]
        try:
            runpy.run_module("catmanip", run_name="__main__", alter_sys=True)
            code = 0
        except SystemExit as exit_:  # as the interpreter reports it
            if exit_.code is None:
                code = 0
            elif isinstance(exit_.code, int):
                code = exit_.code
            else:
                print(exit_.code, file=sys.stderr)
                code = 1
    except BaseException:  # what the interpreter would print for an uncaught exception
        import traceback

        traceback.print_exc()
        code = 1
    finally:
        try:
            sys.stdout.flush()
            sys.stderr.flush()
        finally:
            os._exit(code & 0xFF)


def _drive(cases_path: str, results_path: str) -> None:
    """Runs each case of ``cases_path`` (JSON lines) in a forked child; writes one JSON line of results each."""
    # What every command imports, once: the children start from here.
    import importlib

    for module in ("numpy", "catmanip.cli", "catmanip.io", "catmanip.perception"):
        importlib.import_module(module)

    with open(cases_path) as f, open(results_path, "w") as out:
        for line in f:
            case = json.loads(line)
            sandbox = Path(case["sandbox"])
            stdout, stderr = str(sandbox.parent / "stdout.txt"), str(sandbox.parent / "stderr.txt")
            before = _snapshot(sandbox, case["outputs"])
            sys.stdout.flush()
            sys.stderr.flush()
            start = time.monotonic()
            pid = os.fork()
            if pid == 0:
                _child(case["argv"], str(sandbox), stdout, stderr)
            timed_out = False
            while True:
                done, status = os.waitpid(pid, os.WNOHANG)
                if done:
                    break
                if time.monotonic() - start > CASE_TIMEOUT:
                    os.kill(pid, signal.SIGKILL)
                    _, status = os.waitpid(pid, 0)
                    timed_out = True
                    break
                time.sleep(0.005)
            wall = time.monotonic() - start
            after = _snapshot(sandbox, case["outputs"])
            result = {
                "name": case["name"],
                "returncode": os.waitstatus_to_exitcode(status),
                "timed_out": timed_out,
                "stdout": Path(stdout).read_text(errors="replace"),
                "stderr": Path(stderr).read_text(errors="replace"),
                "changes": _changes(before, after),
                "wall_s": wall,
            }
            out.write(json.dumps(result) + "\n")
            out.flush()


# ------------------------------------------------------------------------------------------ valid inputs

_CUBE_OBJ = (
    b"v -0.5 -0.5 0\nv 0.5 -0.5 0\nv 0.5 0.5 0\nv -0.5 0.5 0\n"
    b"v -0.5 -0.5 1\nv 0.5 -0.5 1\nv 0.5 0.5 1\nv -0.5 0.5 1\n"
    b"f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n"
)


@pytest.fixture(scope="module")
def valid(tmp_path_factory) -> Path:
    """Tiny valid inputs: a generated test scene and its dataset, a synthetic depth frame with its colour
    image and camera.json, an organized PCD of it, a placement file, an OBJECTS.json with a cube."""
    import numpy as np

    from catmanip.io import DEFAULT_INTRINSICS, write_camera_json, write_color_png, write_depth_png, write_pcd
    from catmanip.perception import depth_to_cloud
    from catmanip.testing import synthetic

    root = tmp_path_factory.mktemp("fuzz_valid")
    dataset = root / "dataset"
    subprocess.run(
        [sys.executable, "-m", "catmanip", "generate", "--task", "stack_large_on_small", "--split", "test"]
        + ["--count", "1", "--no-noise", "--quiet", "--out", str(dataset)],
        check=True,
        capture_output=True,
        timeout=600,
    )
    (root / "scene").symlink_to(dataset / "scene_0000")
    scene = synthetic.default_scene(seed=0, num_objects=2)
    frame = synthetic.render(scene)
    depth_mm = np.clip(np.round(frame.depth * 1000.0), 0, 65535).astype(np.uint16)
    write_depth_png(root / "depth.png", depth_mm)
    write_color_png(root / "color.png", frame.color)
    write_camera_json(root / "camera.json", DEFAULT_INTRINSICS, np.linalg.inv(scene.T_camera_table))
    points = depth_to_cloud(frame.depth, DEFAULT_INTRINSICS)
    write_pcd(root / "cloud.pcd", points, frame.color.reshape(-1, 3))
    write_pcd(root / "cloud_ascii.pcd", points, format="ascii")
    (root / "cube.obj").write_bytes(_CUBE_OBJ)
    (root / "OBJECTS.json").write_text(json.dumps([{"path": "cube.obj", "category": "box", "scale": 0.05}]))
    camera = json.loads((dataset / "scene_0000" / "camera.json").read_text())
    (root / "placement.json").write_text(
        json.dumps(
            {
                "robot": "iiwa14",
                "T_world_base": np.eye(4).tolist(),
                "T_world_camera": camera["T_world_camera"],
            }
        )
    )
    return root


# --------------------------------------------------------------------------------------- the bad cases


def _garbage(rng: random.Random, n: int) -> bytes:
    return bytes(rng.randrange(256) for _ in range(n))


def _png_chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def _bad_pngs(rng: random.Random, valid_png: bytes) -> dict[str, bytes]:
    """Corrupt PNG files by what is wrong with them."""
    header = b"\x89PNG\r\n\x1a\n"
    flipped = bytearray(valid_png)
    for _ in range(8):
        flipped[rng.randrange(60, len(flipped))] ^= 0xFF
    huge_ihdr = header + _png_chunk(b"IHDR", struct.pack(">IIBBBBB", 2**31 - 1, 2**31 - 1, 16, 0, 0, 0, 0))
    return {
        "empty": b"",
        "signature-only": header,
        "truncated-half": valid_png[: len(valid_png) // 2],
        "truncated-header": valid_png[:40],
        "garbage": _garbage(rng, 2000),
        "text": b"this is not an image\n",
        "flipped-bytes": bytes(flipped),
        "huge-ihdr": huge_ihdr + _png_chunk(b"IEND", b""),
    }


def _bad_pcds(rng: random.Random, valid_pcd: bytes, valid_ascii: bytes) -> dict[str, bytes]:
    """Corrupt PCD files: truncated, garbage, and mutations of the header's lines."""
    bad = {
        "empty": b"",
        "garbage": _garbage(rng, 3000),
        "truncated-header": valid_pcd[:60],
        "truncated-data": valid_pcd[: len(valid_pcd) // 2],
        "truncated-ascii": valid_ascii[: len(valid_ascii) // 3],
        "text": b"hello\n",
    }
    end = valid_ascii.index(b"DATA ascii\n") + len(b"DATA ascii\n")
    header, data = valid_ascii[:end].split(b"\n")[:-1], valid_ascii[end:]
    junk = [
        b"FOO bar",
        b"",
        b"  ",
        b"VERSION 0.7",
        b"POINTS -1",
        b"WIDTH 99999999999999999999",
        b"\xff\xfe",
        b"TYPE F F F",
    ]
    for k in range(14):
        lines = list(header)
        op = rng.choice(["insert", "remove", "swap", "duplicate", "replace"])
        i = rng.randrange(len(lines))
        if op == "insert":
            lines.insert(i, rng.choice(junk))
        elif op == "remove":
            del lines[i]
        elif op == "swap":
            j = rng.randrange(len(lines))
            lines[i], lines[j] = lines[j], lines[i]
            if i == j:
                lines.insert(i, lines[i])
        elif op == "duplicate":
            lines.insert(i, lines[i])
        else:
            lines[i] = rng.choice(junk)
        mutated = b"\n".join(lines) + b"\n" + data
        if mutated != valid_ascii:
            bad[f"header-{op}-{k}"] = mutated
    return bad


def _json(value: object) -> bytes:
    return json.dumps(value, allow_nan=True).encode()


def _bad_numbers(kind: str, rng: random.Random) -> list[str]:
    """Bad values for an option: ``pos`` a float > 0, ``posint`` an int > 0, ``nat`` an int >= 0.

    Huge integers (2**64) overflow every native integer; a huge float is only absurd (no bound to state)."""
    common = ["abc", "", "1,5", "0x10", "--", "1e"]
    if kind == "pos":
        values = ["-1", "0", "nan", "inf", "-inf", "1e400", "-0.0", "-1e-300"]
    elif kind == "posint":
        values = ["-1", "0", "1.5", "nan", "inf", str(2**64), "1e3"]
    else:
        values = ["-1", "-5", "1.5", "nan", str(2**64), "1e3"]
    return values + rng.sample(common, 3)


def _cases(valid: Path, rng: random.Random) -> list[Case]:
    cases: list[Case] = []

    def add(name: str, argv: list[object], names: list[object], **kw: Any) -> None:
        cases.append(Case(name, [str(a) for a in argv], [str(n) for n in names], **kw))

    png = (valid / "depth.png").read_bytes()
    color = (valid / "color.png").read_bytes()
    pcd = (valid / "cloud.pcd").read_bytes()
    ascii_pcd = (valid / "cloud_ascii.pcd").read_bytes()
    camera = json.loads((valid / "camera.json").read_text())
    truth = json.loads((valid / "scene" / "truth.json").read_text())
    placement = json.loads((valid / "placement.json").read_text())
    frame = [("depth.png", "depth.png"), ("camera.json", "camera.json")]
    scene = [("scene", "scene")]
    gen = ["generate", "--task", "paint", "--split", "test", "--count", "1", "--no-noise", "--quiet"]
    plan = ["plan", "--scene", "scene", "--truth"]
    a_file = DECOY_FILE

    # ---- top level and argparse
    for argv, names in [
        ([], ["COMMAND"]),
        (["nonsense"], ["nonsense"]),
        (["--no-such-option"], ["--no-such-option", "COMMAND"]),  # argparse names the missing one first
        (["--debug"], ["COMMAND"]),
        (["segment"], ["INPUT"]),
        (["segment", "depth.png", "--threshold"], ["--threshold"]),
        (["segment", "depth.png", "--no-such"], ["--no-such"]),
        (["generate"], ["--task"]),
        (
            ["generate", "--task", "juggle", "--split", "test", "--count", "1", "--out", "o"],
            ["--task", "juggle"],
        ),
        (["generate", "--task", "paint", "--split", "val", "--count", "1", "--out", "o"], ["--split", "val"]),
        (["generate", "--task", "paint", "--split", "test", "--out", "o"], ["--count"]),
        (["generate", "--task", "paint", "--split", "test", "--count", "1"], ["--out"]),
        (["plan"], ["--scene"]),
        (["plan", "--scene", "scene"], ["--truth", "--model"]),
        (["plan", "--scene", "scene", "--truth", "--model", "m.pt"], ["--model", "--truth"]),
        (["plan", "--scene", "scene", "--truth", "--robot", "ur5"], ["--robot", "ur5"]),
        (["frame-demo", "extra"], ["extra"]),
        (["frame-demo", "--objects"], ["--objects"]),
    ]:
        add(f"top:{' '.join(argv) or '(none)'}", argv, names, copies=scene if "scene" in argv else [])

    # ---- bad numbers, per option of each command
    seg_options = [
        ("--threshold", "pos"),
        ("--tolerance", "pos"),
        ("--min-points", "posint"),
        ("--seed", "nat"),
    ]
    for option, kind in seg_options + [("--max-depth", "pos")]:
        values = _bad_numbers(kind, rng)
        if option == "--max-depth":
            values = [v for v in values if v not in ("inf", "1e400")]  # no limit: the default
        for value in values:
            add(
                f"segment-png:{option}={value}",
                ["segment", "depth.png", f"{option}={value}"],
                [option],
                copies=frame,
            )
        for value in rng.sample(values, 3):
            add(f"segment-pcd:{option}={value}", ["segment", "cloud.pcd", f"{option}={value}"], [option],
                copies=[("cloud.pcd", "cloud.pcd")])  # fmt: skip
    for option, kind in [("--objects", "nat"), *seg_options]:
        for value in rng.sample(_bad_numbers(kind, rng), 5):
            add(f"demo:{option}={value}", ["frame-demo", "--out", "out", f"{option}={value}"], [option])
    for option, kind in [
        ("--count", "posint"),
        ("--seed", "nat"),
        ("--workers", "posint"),
        ("--distractors", "nat"),
        ("--same-category", "nat"),
    ]:
        values = _bad_numbers(kind, rng)
        if option == "--distractors":
            values += ["9", "100"]
        if option == "--same-category":
            values += ["5", "100"]
        if option == "--seed":  # any integer >= 0 seeds numpy's generators
            values.remove(str(2**64))
        for value in values:
            argv = [a for a in gen if a not in ("--count", "1")] + ["--count", "1"] * (option != "--count")
            add(f"generate:{option}={value}", [*argv, f"{option}={value}", "--out", "out"], [option])
    for option, kind in [("--frame", "nat"), ("--timeout", "pos"), ("--seed", "nat")]:
        values = _bad_numbers(kind, rng)
        if option == "--frame":
            values += ["1", "7"]  # the scene has one frame
        for value in rng.sample(values, 6):
            add(f"plan:{option}={value}", [*plan, f"{option}={value}"], [option], copies=scene)
    for value in ["Foo", "", "rrtconnect", "RRT Connect"]:
        add(f"plan:--planner={value}", [*plan, f"--planner={value}"], ["--planner"], copies=scene)

    # ---- unwritable and special output paths
    special_out = [
        (a_file, [a_file]),
        (f"{a_file}/sub", [a_file]),
        ("/proc/catmanip-fuzz", ["/proc"]),
        ("/sys/catmanip-fuzz", ["/sys"]),
        ("/dev/null", ["/dev/null"]),
        ("", ["--out"]),
    ]
    for out, names in special_out:
        add(f"demo:--out={out}", ["frame-demo", "--out", out], ["--out", *names])
        add(f"generate:--out={out}", [*gen, "--out", out], ["--out", *names])
    for overwrite in ([], ["--overwrite"]):
        tag = "+overwrite" if overwrite else ""
        for out in (DECOY_DIR, "."):
            where = [out] if out != "." else []
            add(f"demo:--out={out}{tag}", ["frame-demo", "--out", out, *overwrite], ["--out", *where])
            add(f"generate:--out={out}{tag}", [*gen, "--out", out, *overwrite], ["--out", *where])
    # A complete dataset of another request without --overwrite.
    add("generate:--out=dataset-exists", [*gen, "--out", "dataset"], ["--out", "dataset"],
        copies=[("dataset", "dataset")])  # fmt: skip
    special_file = [
        (DECOY_DIR, [DECOY_DIR]),
        (f"{a_file}/x.out", [a_file]),
        ("/proc/catmanip-fuzz.out", ["/proc"]),
        ("/sys/catmanip-fuzz.out", ["/sys"]),
        (".", []),
        ("", []),
        ("missing/folder/x.out", ["missing"]),
    ]
    for option in ("--json", "--csv", "--html"):
        for out, names in special_file:
            if option != "--json" and out == "missing/folder/x.out":
                continue
            add(f"plan:{option}={out}", [*plan, f"{option}={out}"], [option, *names], copies=scene)
    for option in ("--json", "--overlay"):
        for out, names in special_file:
            if out == "missing/folder/x.out":
                continue
            add(
                f"segment:{option}={out}",
                ["segment", "depth.png", f"{option}={out}"],
                [option, *names],
                copies=frame,
            )
    for out, names in [
        (DECOY_DIR, [DECOY_DIR]),
        (f"{a_file}/rec", [a_file]),
        ("/proc/rec", ["/proc"]),
        (".", []),
    ]:
        add(f"plan:--record={out}", [*plan, "--record", out], ["--record", *names], copies=scene)
    # One output unwritable: the other is not written either (outputs together or not at all).
    for first, second in (("--json", "--csv"), ("--csv", "--html"), ("--html", "--json")):
        add(f"plan:{first}-ok+{second}-under-a-file", [*plan, first, "ok.out", second, f"{a_file}/x.out"],
            [second, a_file], copies=scene)  # fmt: skip
    add("segment:--json-ok+--overlay-in-proc", ["segment", "depth.png", "--json", "ok.json", "--overlay",
        "/proc/x.png"], ["--overlay", "/proc"], copies=frame)  # fmt: skip
    add("plan:--model", ["plan", "--scene", "scene", "--model", "m.pt"], ["--model"], copies=scene)

    # ---- segment: inputs
    for path, names in [
        ("missing.png", ["missing.png"]),
        ("missing.pcd", ["missing.pcd"]),
        (DECOY_DIR, [DECOY_DIR]),
        ("folder.pcd", ["folder.pcd"]),
        ("folder.png", ["folder.png"]),
        ("/dev/null", ["/dev/null"]),
        ("", ["INPUT"]),
        (".", ["INPUT"]),
        (a_file, [a_file]),
        ("/proc/version", ["/proc/version"]),
    ]:
        add(f"segment:INPUT={path}", ["segment", path], names, files={"folder.pcd": None, "folder.png": None})
    for what, data in _bad_pngs(rng, png).items():
        add(f"segment:depth-png-{what}", ["segment", "d.png", "--camera", "camera.json"], ["d.png"],
            files={"d.png": data}, copies=[("camera.json", "camera.json")])  # fmt: skip
    add("segment:depth-png-is-color", ["segment", "d.png", "--camera", "camera.json"], ["d.png"],
        files={"d.png": color}, copies=[("camera.json", "camera.json")])  # fmt: skip
    for what, data in rng.sample(sorted(_bad_pngs(rng, color).items()), 5):
        add(f"segment:color-png-{what}", ["segment", "depth.png", "--color", "c.png"], ["c.png", "--color"],
            files={"c.png": data}, copies=frame)  # fmt: skip
    for path, names in [
        ("missing.png", ["missing.png"]),
        (DECOY_DIR, [DECOY_DIR]),
        ("/dev/null", ["/dev/null"]),
    ]:
        add(
            f"segment:--color={path}",
            ["segment", "depth.png", "--color", path],
            ["--color", *names],
            copies=frame,
        )
        add(
            f"segment:--camera={path}",
            ["segment", "depth.png", "--camera", path],
            ["--camera", *names],
            copies=frame,
        )
    add("segment:--camera=", ["segment", "depth.png", "--camera="], ["--camera"], copies=frame)
    add("segment:pcd-with-camera", ["segment", "cloud.pcd", "--camera", "camera.json"], ["--camera"],
        copies=[("cloud.pcd", "cloud.pcd"), ("camera.json", "camera.json")])  # fmt: skip
    add("segment:png-without-camera", ["segment", "d.png"], ["--camera"], files={"d.png": png})
    add("segment:wrong-suffix", ["segment", "cloud.ply"], ["cloud.ply"], files={"cloud.ply": pcd})
    add("valid:segment-ascii-pcd", ["segment", "c.pcd"], [], files={"c.pcd": ascii_pcd}, valid=True)
    for what, data in _bad_pcds(rng, pcd, ascii_pcd).items():
        add(f"segment:pcd-{what}", ["segment", "c.pcd"], ["c.pcd"], files={"c.pcd": data},
            same_as="valid:segment-ascii-pcd" if what.startswith("header-") else None)  # fmt: skip

    # ---- camera.json
    bad_cameras: dict[str, bytes] = {
        "empty": b"",
        "truncated": json.dumps(camera).encode()[:50],
        "garbage": _garbage(rng, 200),
        "list": _json([1, 2, 3]),
        "object-empty": _json({}),
        "null": b"null",
        "string": _json("camera"),
    }
    for key in ("fx", "fy", "cx", "cy", "width", "height", "depth_scale"):
        for value in [True, False, "615", None, -1, 0, float("nan"), float("inf"), 2**64, [1], {}]:
            if key in ("cx", "cy") and value in (0, -1) and not isinstance(value, bool):
                continue  # a principal point may sit anywhere
            if value == 2**64 and key not in ("width", "height"):
                continue  # absurd, but no bound to state
            bad_cameras[f"{key}={json.dumps(value)}"] = _json(camera | {key: value})
        bad_cameras[f"{key}-missing"] = _json({k: v for k, v in camera.items() if k != key})
    bad_cameras["width=1.5"] = _json(camera | {"width": 1.5})
    bad_cameras["size-of-another-image"] = _json(
        camera | {"width": 320, "height": 240, "cx": 159.5, "cy": 119.5}
    )
    bad_cameras["pose-bools"] = _json(camera | {"T_world_camera": [[True] * 4] * 4})
    bad_cameras["pose-strings"] = _json(camera | {"T_world_camera": [["1"] * 4] * 4})
    bad_cameras["pose-3x3"] = _json(camera | {"T_world_camera": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]})
    bad_cameras["pose-nan"] = _json(camera | {"T_world_camera": [[float("nan")] * 4] * 4})
    keys = sorted(bad_cameras)
    for what in rng.sample(keys, min(len(keys), 45)):
        add(f"segment:camera-{what}", ["segment", "depth.png", "--camera", "cam.json"], ["cam.json"],
            files={"cam.json": bad_cameras[what]}, copies=[("depth.png", "depth.png")])  # fmt: skip

    # ---- generate --objects
    cube = {"path": "cube.obj", "category": "box", "scale": 0.05}
    bad_objects: dict[str, tuple[object, dict[str, bytes | None]]] = {
        "list-of-numbers": ([1, 2, 3], {}),
        "object": ({}, {}),
        "frames": ({"frames": []}, {}),
        "null": (None, {}),
        "scale-true": ([cube | {"scale": True}], {}),
        "scale-string": ([cube | {"scale": "0.05"}], {}),
        "scale-negative": ([cube | {"scale": -0.05}], {}),
        "scale-zero": ([cube | {"scale": 0}], {}),
        "scale-nan": ([cube | {"scale": float("nan")}], {}),
        "scale-inf": ([cube | {"scale": float("inf")}], {}),
        "scale-100x-too-small": ([cube | {"scale": 0.0005}], {}),
        "path-missing": ([cube | {"path": "missing.obj"}], {}),
        "path-folder": ([cube | {"path": DECOY_DIR}], {}),
        "path-number": ([cube | {"path": 5}], {}),
        "path-empty": ([cube | {"path": ""}], {}),
        "category-number": ([cube | {"category": 3}], {}),
        "category-missing": ([{"path": "cube.obj", "scale": 0.05}], {}),
        "unknown-key": ([cube | {"mass": 1}], {}),
        "color-strings": ([cube | {"color": ["r", "g", "b"]}], {}),
        "color-bools": ([cube | {"color": [True, False, True]}], {}),
        "color-out-of-range": ([cube | {"color": [300, 0, 0]}], {}),
        "name-twice": ([cube | {"name": "a"}, cube | {"name": "a"}], {}),
        "obj-empty": ([cube | {"path": "bad.obj"}], {"bad.obj": b""}),
        "obj-garbage": ([cube | {"path": "bad.obj"}], {"bad.obj": _garbage(rng, 500)}),
        "obj-truncated": ([cube | {"path": "bad.obj"}], {"bad.obj": _CUBE_OBJ[: len(_CUBE_OBJ) // 2]}),
        "obj-text": ([cube | {"path": "bad.obj"}], {"bad.obj": b"hello world\n"}),
        "obj-bad-index": ([cube | {"path": "bad.obj"}], {"bad.obj": _CUBE_OBJ + b"f 1 2 99\n"}),
        "obj-nan-vertex": (
            [cube | {"path": "bad.obj"}],
            {"bad.obj": _CUBE_OBJ.replace(b"v 0.5 0.5 1", b"v nan 0.5 1")},
        ),
        "obj-flat": (
            [cube | {"path": "bad.obj"}],
            {"bad.obj": b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n"},
        ),
    }
    for what, (entries, extra) in bad_objects.items():
        files: dict[str, bytes | None] = {"OBJECTS.json": _json(entries), **extra}
        mesh = entries[0].get("path") if isinstance(entries, list) and isinstance(entries[0], dict) else None
        names = ["OBJECTS.json", *([mesh] if isinstance(mesh, str) and mesh else [])]
        add(f"generate:objects-{what}", [*gen, "--objects", "OBJECTS.json", "--out", "out"], names,
            files=files, copies=[("cube.obj", "cube.obj")])  # fmt: skip
    for what in ("truncated", "garbage"):
        data = b'[{"path": "cube.obj", "cat' if what == "truncated" else _garbage(rng, 300)
        add(f"generate:objects-json-{what}", [*gen, "--objects", "OBJECTS.json", "--out", "out"], ["OBJECTS.json"],
            files={"OBJECTS.json": data})  # fmt: skip
    for path in ("missing.json", DECOY_DIR, "/dev/null", ""):
        add(
            f"generate:--objects={path}",
            [*gen, "--objects", path, "--out", "out"],
            ["--objects", *([path] if path else [])],
        )
    # A malformed --objects with --overwrite leaves the old dataset alone.
    add("generate:objects-bad+overwrite", [*gen, "--objects", "OBJECTS.json", "--out", "dataset", "--overwrite"],
        ["OBJECTS.json"], files={"OBJECTS.json": _json([1, 2, 3])}, copies=[("dataset", "dataset")])  # fmt: skip

    # ---- label: refused before any demo is labelled or anything written
    label = ["label", "scene", "--quiet"]
    for argv, names in [
        (["label"], ["DEMOS_DIR", "--out"]),
        (["label", "scene"], ["--out"]),
        ([*label, "--out", "out", "--task", "juggle"], ["--task", "juggle"]),
        ([*label, "--out", "out", "--no-such"], ["--no-such"]),
    ]:
        add(f"label:{' '.join(argv[1:])}", argv, names, copies=scene)
    for option in ("--workers", "--points"):
        for value in rng.sample(_bad_numbers("posint", rng), 6) + (
            ["65"] if option == "--workers" else ["70000"]
        ):
            add(
                f"label:{option}={value}",
                [*label, "--out", "out", f"{option}={value}"],
                [option],
                copies=scene,
            )
    for out, names in special_out + [(DECOY_DIR, [DECOY_DIR]), (".", ["--out"]), ("dataset", ["dataset"])]:
        for overwrite in ([], ["--overwrite"]):
            tag = "+overwrite" if overwrite else ""
            add(f"label:--out={out}{tag}", [*label, "--out", out, *overwrite], ["--out", *names],
                copies=[*scene, ("dataset", "dataset")])  # fmt: skip
    for path, names in [
        ("missing", ["missing"]),
        (a_file, [a_file]),
        (DECOY_DIR, [DECOY_DIR, "thesis.tex"]),
        ("/dev/null", ["/dev/null"]),
        ("dataset", ["dataset", "test scenes"]),
        (".", ["DEMOS_DIR"]),
        ("", ["DEMOS_DIR"]),
    ]:
        add(f"label:DEMOS_DIR={path}", ["label", path, "--out", "out", "--quiet"], ["DEMOS_DIR", *names],
            copies=[("dataset", "dataset")])  # fmt: skip

    # ---- plan: scenes and their files
    for path, names in [
        ("missing", ["missing"]),
        (a_file, [a_file]),
        (DECOY_DIR, [DECOY_DIR]),
        ("/dev/null", ["/dev/null"]),
        ("", ["--scene"]),
        (".", ["--scene"]),
    ]:
        add(f"plan:--scene={path}", ["plan", "--scene", path, "--truth"], ["--scene", *names])
    bad_truths: dict[str, object] = {
        "list": [1, 2, 3],
        "object-empty": {},
        "frames-empty": truth | {"frames": []},
        "frames": {"frames": []},
        "objects-empty": truth | {"objects": []},
        "steps-empty": truth | {"steps": []},
        "task-unknown": truth | {"task": "juggle"},
        "task-number": truth | {"task": 5},
        "objects-list-of-numbers": truth | {"objects": [1, 2]},
        "frames-strings": truth | {"frames": ["a"]},
        "camera-list": truth | {"camera": [1, 2]},
        "null": None,
    }
    frame0 = truth["frames"][0]
    if isinstance(frame0, dict):
        for key in list(frame0)[:3]:
            for value in (True, "1", None, [[1, 0], [0, 1]]):
                changed = json.loads(json.dumps(truth))
                changed["frames"][0][key] = value
                bad_truths[f"frame-{key}={json.dumps(value)}"] = changed
    keys = sorted(bad_truths)
    for what in keys:
        add(f"plan:truth-{what}", [*plan], ["truth.json"], copies=scene,
            files={"scene/truth.json": _json(bad_truths[what])})  # fmt: skip
    for what, data in [
        ("truncated", json.dumps(truth).encode()[:100]),
        ("garbage", _garbage(rng, 300)),
        ("empty", b""),
    ]:
        add(
            f"plan:truth-file-{what}", [*plan], ["truth.json"], copies=scene, files={"scene/truth.json": data}
        )
    for what, data in [
        ("truncated", b'{"width": 640, "hei'),
        ("list", _json([1, 2, 3])),
        ("fx=true", _json(camera | {"fx": True})),
    ]:
        add(f"plan:camera-{what}", [*plan], ["camera.json"], copies=scene, files={"scene/camera.json": data})
    for what, data in rng.sample(sorted(_bad_pngs(rng, png).items()), 4):
        add(
            f"plan:depth-{what}",
            [*plan],
            ["000000.png"],
            copies=scene,
            files={"scene/depth/000000.png": data},
        )
    bad_placements: dict[str, bytes] = {
        "list": _json([1, 2, 3]),
        "robot-number": _json(placement | {"robot": 5}),
        "robot-unknown": _json(placement | {"robot": "ur5"}),
        "base-bools": _json(placement | {"T_world_base": [[True] * 4] * 4}),
        "base-strings": _json(placement | {"T_world_base": [["1"] * 4] * 4}),
        "base-not-rigid": _json(
            placement | {"T_world_base": [[2, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]}
        ),
        "base-3x3": _json(placement | {"T_world_base": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}),
        "camera-nan": _json(placement | {"T_world_camera": [[float("nan")] * 4] * 4}),
        "truncated": b'{"robot": "iiwa',
        "garbage": _garbage(rng, 100),
    }
    for what, data in bad_placements.items():
        add(f"plan:placement-{what}", [*plan, "--placement", "p.json"], ["p.json", "--placement"],
            copies=scene, files={"p.json": data})  # fmt: skip
    for path in ("missing.json", DECOY_DIR, "/dev/null"):
        add(f"plan:--placement={path}", [*plan, "--placement", path], ["--placement", path], copies=scene)

    names = [c.name for c in cases]
    assert len(names) == len(set(names)), [n for n, k in Counter(names).items() if k > 1]
    return cases


# -------------------------------------------------------------------------------------------- the test


def _sandbox(case: Case, folder: Path, valid: Path) -> Path:
    import shutil

    sandbox = folder / "cwd"
    sandbox.mkdir(parents=True)
    (sandbox / DECOY_FILE).write_text("the user's own notes\n")
    (sandbox / DECOY_DIR).mkdir()
    (sandbox / DECOY_DIR / "thesis.tex").write_text("\\section{Results}\n")
    for source, rel in case.copies:
        src = (valid / source).resolve()
        if src.is_dir():
            shutil.copytree(src, sandbox / rel)
        else:
            shutil.copy2(src, sandbox / rel)
    for rel, data in case.files.items():
        target = sandbox / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        if data is None:
            target.mkdir(exist_ok=True)
        else:
            target.write_bytes(data)
    return sandbox


def _masked(stdout: str) -> str:
    """``stdout`` without its timings."""
    return re.sub(r"[0-9.]+ ms\b", "_ ms", stdout)


def _verdict(case: Case, result: dict, results: dict[str, dict]) -> str | None:
    """The kind of failure of a case, or None if it passed."""
    rc = result["returncode"]
    lines = [line for line in result["stderr"].splitlines() if line.strip()]
    if result["timed_out"]:
        return "timeout"
    if rc < 0:
        return f"signal {-rc}"
    if "Traceback" in result["stderr"] or "Traceback" in result["stdout"]:
        return "traceback"
    if case.valid:
        if rc != 0 or lines or result["changes"]:
            return "valid input refused"
        return None
    if rc == 0 and case.same_as is not None:
        reference = results[case.same_as]
        if not lines and not result["changes"] and _masked(result["stdout"]) == _masked(reference["stdout"]):
            return None  # read as the original
        return "accepted, read differently"
    if rc == 0:
        return "exit 0 (accepted)"
    if rc not in (1, 2):
        return f"exit {rc}"
    if len(lines) != 1:
        return f"{len(lines)} lines on stderr"
    if "internal error" in lines[0]:
        return "internal error"
    if not any(n and n in lines[0] for n in case.names):
        return "problem not named"
    if result["changes"]:
        return "files changed"
    return None


@pytest.mark.slow
def test_cli_fuzz(valid, tmp_path):
    cases = _cases(valid, random.Random(SEED))
    assert len(cases) >= 300
    batches: list[list[dict]] = [[] for _ in range(DRIVERS)]
    for i, case in enumerate(cases):
        folder = tmp_path / f"case_{i:04d}"
        sandbox = _sandbox(case, folder, valid)
        batches[i % DRIVERS].append(
            {"name": case.name, "argv": case.argv, "sandbox": str(sandbox), "outputs": case.outputs}
        )
    procs = []
    for k, batch in enumerate(batches):
        cases_path, results_path = tmp_path / f"cases_{k}.jsonl", tmp_path / f"results_{k}.jsonl"
        cases_path.write_text("".join(json.dumps(c) + "\n" for c in batch))
        proc = subprocess.Popen(
            [sys.executable, __file__, str(cases_path), str(results_path)],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        procs.append((proc, results_path))
    results: dict[str, dict] = {}
    for proc, results_path in procs:
        out, _ = proc.communicate(timeout=3600)
        assert proc.returncode == 0, out
        for line in results_path.read_text().splitlines():
            r = json.loads(line)
            results[r["name"]] = r
    assert sorted(results) == sorted(c.name for c in cases)
    failures = {}
    for case in cases:
        kind = _verdict(case, results[case.name], results)
        if kind is not None:
            failures[case.name] = kind
    counts = Counter(failures.values())
    slowest = sorted(results.values(), key=lambda r: -r["wall_s"])[:3]
    summary = (
        f"{len(cases)} cases, {len(cases) - len(failures)} passed, {len(failures)} failed"
        + "".join(f"; {n} {kind}" for kind, n in counts.most_common())
        + " (slowest: "
        + ", ".join(f"{r['name']} {r['wall_s']:.1f} s" for r in slowest)
        + ")"
    )
    print(summary)
    details = []
    for name, kind in failures.items():
        r = results[name]
        case = next(c for c in cases if c.name == name)
        tail = r["stderr"].strip().splitlines()[-3:]
        details.append(
            f"- {name} [{kind}] rc={r['returncode']} argv={case.argv} names={case.names}\n"
            + "".join(f"    stderr: {line[:300]}\n" for line in tail)
            + "".join(f"    {change}\n" for change in r["changes"][:5])
        )
    assert not failures, summary + "\n" + "".join(details)


if __name__ == "__main__":
    _drive(sys.argv[1], sys.argv[2])
