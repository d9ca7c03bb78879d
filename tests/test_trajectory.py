# SPDX-License-Identifier: BSD-3-Clause
"""catmanip.robot.trajectory.JointTrajectory: validation, gripper commands, JSON/CSV files, concatenate, hold."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import numpy as np
import pytest

from catmanip.exceptions import DataFileError, InputError
from catmanip.robot.trajectory import MAX_FILE_DT, JointTrajectory, sample_times

NAMES = ("j1", "j2", "j3")


def _traj(m: int = 11, dt: float = 0.01, q0: float = 0.0, gripper: float = 0.0) -> JointTrajectory:
    t = np.arange(m) * dt
    q = q0 + np.outer(t, [1.0, -0.5, 0.25])
    qd = np.tile([1.0, -0.5, 0.25], (m, 1))
    return JointTrajectory(t, q, qd, np.zeros_like(q), NAMES, np.full(m, gripper))


def test_defaults_positional_and_read_only():
    t = np.linspace(0.0, 1.0, 5)
    q = np.ones((5, 7))
    traj = JointTrajectory(t, q, q, q)
    assert traj.joint_names == ()
    np.testing.assert_array_equal(traj.gripper, np.zeros(5))
    assert traj.duration == 1.0 and traj.n_joints == 7
    q[0, 0] = 5.0  # copied on construction
    assert traj.q[0, 0] == 1.0
    for a in (traj.t, traj.q, traj.qd, traj.qdd, traj.gripper):
        with pytest.raises(ValueError, match="read-only"):
            a[0] = 2.0
    one = JointTrajectory([0.0], np.zeros((1, 2)), np.zeros((1, 2)), np.zeros((1, 2)))
    assert one.duration == 0.0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"t": [0.0, 0.1]}, r"q: expected shape \(2, n\)"),
        ({"t": [0.1, 0.2, 0.3]}, r"t\[0\] == 0"),
        ({"t": [0.0, 0.2, 0.2]}, "strictly increasing"),
        ({"t": [0.0, 0.2, 0.1]}, "strictly increasing"),
        ({"t": [[0.0, 0.1, 0.2]]}, r"t: expected shape \(M,\)"),
        ({"t": [0.0, np.nan, 0.2]}, "finite"),
        ({"qd": np.zeros((3, 2))}, r"qd: expected shape \(3, 3\)"),
        ({"qdd": np.zeros(3)}, r"qdd: expected shape \(3, 3\)"),
        ({"gripper": [0.0, 0.5]}, r"gripper: expected shape \(3,\)"),
        ({"gripper": [0.0, 1.5, 1.0]}, r"\[0, 1\]"),
        ({"joint_names": ("a", "b")}, "3 distinct names"),
        ({"joint_names": ("a", "a", "b")}, "3 distinct names"),
        ({"joint_names": "abc"}, "sequence of strings"),
        ({"q": [["x", 1, 2]] * 3}, "array of numbers"),
    ],
)
def test_invalid_constructions(kwargs, match):
    args = {"t": [0.0, 0.1, 0.2], "q": np.zeros((3, 3)), "qd": np.zeros((3, 3)), "qdd": np.zeros((3, 3))}
    args.update(kwargs)
    with pytest.raises(InputError, match=match):
        JointTrajectory(**args)


def test_at_interpolates_linearly_and_clamps():
    traj = _traj()
    np.testing.assert_allclose(traj.at(0.055), 0.055 * np.array([1.0, -0.5, 0.25]))
    np.testing.assert_allclose(traj.at(-1.0), traj.q[0])
    np.testing.assert_allclose(traj.at(99.0), traj.q[-1])
    qs = traj.sample(np.array([0.0, 0.025, 0.1]))
    assert qs.shape == (3, 3)
    np.testing.assert_allclose(qs[:, 0], [0.0, 0.025, 0.1])
    with pytest.raises(InputError):
        traj.at(np.nan)


def test_json_round_trip(tmp_path):
    traj = _traj(gripper=0.0)
    g = np.linspace(0.0, 1.0, 11)
    traj = JointTrajectory(traj.t, traj.q, traj.qd, traj.qdd, NAMES, g)
    path = traj.to_json(tmp_path / "traj.json")
    data = json.loads(path.read_text())
    assert list(data) == ["joint_names", "t", "q", "qd", "qdd", "gripper"]
    assert data["joint_names"] == list(NAMES) and len(data["q"]) == 11 and len(data["q"][0]) == 3
    back = JointTrajectory.from_json(path)
    assert back.joint_names == NAMES
    for name in ("t", "q", "qd", "qdd", "gripper"):
        np.testing.assert_allclose(getattr(back, name), getattr(traj, name), rtol=0, atol=1e-15)
    assert not list(tmp_path.glob(".*tmp"))  # no temporary file left behind
    assert traj.to_dict() == data


def test_file_spacing_limit(tmp_path):
    sparse = _traj(m=4, dt=0.05)
    for write in (sparse.to_json, sparse.to_csv):
        with pytest.raises(InputError, match=r"20 ms apart, got 50 ms.*resample"):
            write(tmp_path / "x")
    assert not (tmp_path / "x").exists()
    dense = sparse.resample(0.01)
    assert np.max(np.diff(dense.t)) <= MAX_FILE_DT
    assert dense.duration == pytest.approx(0.15) and len(dense.t) == 16
    np.testing.assert_allclose(dense.at(0.07), sparse.at(0.07), atol=1e-12)
    dense.to_json(tmp_path / "ok.json")
    assert len(JointTrajectory.from_json(tmp_path / "ok.json").t) == 16


def test_csv_header_and_rows(tmp_path):
    traj = _traj(m=7, gripper=1.0)
    path = traj.to_csv(tmp_path / "traj.csv")
    with path.open(newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == [
        "time_from_start",
        "j1",
        "j2",
        "j3",
        "j1_velocity",
        "j2_velocity",
        "j3_velocity",
        "j1_acceleration",
        "j2_acceleration",
        "j3_acceleration",
        "gripper",
    ]
    assert len(rows) == 1 + 7
    body = np.array(rows[1:], dtype=np.float64)
    np.testing.assert_array_equal(body[:, 0], traj.t)
    np.testing.assert_array_equal(body[:, 1:4], traj.q)
    np.testing.assert_array_equal(body[:, 4:7], traj.qd)
    np.testing.assert_array_equal(body[:, -1], np.ones(7))
    unnamed = JointTrajectory(traj.t, traj.q, traj.qd, traj.qdd)
    assert unnamed.csv_header()[1:3] == ["joint_1", "joint_2"]


def test_bad_json_files_raise_data_file_error(tmp_path):
    good = _traj().to_dict()
    with pytest.raises(DataFileError, match="no such trajectory file"):
        JointTrajectory.from_json(tmp_path / "missing.json")
    (tmp_path / "garbage.json").write_text("{not json")
    with pytest.raises(DataFileError, match="not valid JSON"):
        JointTrajectory.from_json(tmp_path / "garbage.json")
    (tmp_path / "list.json").write_text("[1, 2]")
    with pytest.raises(DataFileError, match="JSON object"):
        JointTrajectory.from_json(tmp_path / "list.json")
    (tmp_path / "nokey.json").write_text(json.dumps({k: v for k, v in good.items() if k != "qd"}))
    with pytest.raises(DataFileError, match=r"missing keys \['qd'\]"):
        JointTrajectory.from_json(tmp_path / "nokey.json")
    (tmp_path / "shape.json").write_text(json.dumps({**good, "qdd": good["qdd"][:-1]}))
    with pytest.raises(DataFileError, match=r"qdd: expected shape \(11, 3\)"):
        JointTrajectory.from_json(tmp_path / "shape.json")
    for key, value, match in [
        ("t", [0.0, "0.1", *good["t"][2:]], r't\[1\]: expected a number, got "0.1" \(a string\)'),
        ("q", [[True, 0.0, 0.0], *good["q"][1:]], r"q\[0\]\[0\]: expected a number, got true \(a boolean\)"),
        ("gripper", [None] * len(good["t"]), r"gripper\[0\]: expected a number, got null"),
    ]:
        (tmp_path / "strings.json").write_text(json.dumps({**good, key: value}))
        with pytest.raises(DataFileError, match=match):
            JointTrajectory.from_json(tmp_path / "strings.json")
    (tmp_path / "ragged.json").write_text(json.dumps({**good, "q": [[0.0]] + good["q"][1:]}))
    with pytest.raises(DataFileError, match="q"):
        JointTrajectory.from_json(tmp_path / "ragged.json")
    (tmp_path / "names.json").write_text(json.dumps({**good, "joint_names": [1, 2, 3]}))
    with pytest.raises(DataFileError, match="joint_names"):
        JointTrajectory.from_json(tmp_path / "names.json")
    with pytest.raises(DataFileError):
        JointTrajectory.from_json(tmp_path)  # a folder


def test_hold():
    q = np.array([0.1, 0.2, 0.3])
    h = JointTrajectory.hold(q, 0.5, gripper=1.0, joint_names=NAMES)
    assert len(h.t) == 51 and h.duration == pytest.approx(0.5)
    np.testing.assert_array_equal(h.q, np.tile(q, (51, 1)))
    assert not h.qd.any() and not h.qdd.any()
    np.testing.assert_array_equal(h.gripper, np.ones(51))
    odd = JointTrajectory.hold(q, 0.025, gripper=0.0, dt=0.01)
    np.testing.assert_allclose(odd.t, [0.0, 0.01, 0.02, 0.025])
    assert len(JointTrajectory.hold(q, 0.0, gripper=0.0).t) == 1
    for kw in ({"duration": -1.0, "gripper": 0.0}, {"duration": 1.0, "gripper": 2.0}):
        with pytest.raises(InputError):
            JointTrajectory.hold(q, **kw)


def test_concatenate_pick_sequence():
    approach = _traj(m=11)  # 0.1 s, ends at q = 0.1 * [1, -0.5, 0.25]
    close = JointTrajectory.hold(approach.q[-1], 0.3, gripper=1.0, joint_names=NAMES)
    lift = _traj(m=6, q0=0.0, gripper=1.0)
    lift = JointTrajectory(lift.t, lift.q + approach.q[-1], lift.qd, lift.qdd, NAMES, lift.gripper)
    whole = JointTrajectory.concatenate([approach, close, lift])
    assert len(whole.t) == 11 + 30 + 5
    assert whole.duration == pytest.approx(0.1 + 0.3 + 0.05)
    assert np.all(np.diff(whole.t) > 0) and np.max(np.diff(whole.t)) <= 0.01 + 1e-12
    assert whole.joint_names == NAMES and whole.q.shape == (46, 3)
    np.testing.assert_array_equal(whole.gripper[:11], 0.0)
    np.testing.assert_array_equal(whole.gripper[11:], 1.0)
    np.testing.assert_allclose(whole.q[-1], approach.q[-1] + lift.q[-1] - lift.q[0])
    np.testing.assert_allclose(whole.at(0.25), approach.q[-1])
    single = JointTrajectory.concatenate([approach])
    np.testing.assert_array_equal(single.q, approach.q)


def test_concatenate_rejects_parts_that_do_not_meet():
    a = _traj()
    b = _traj(q0=0.5)
    with pytest.raises(InputError, match=r"junction 2.*differ by 0.55 rad at joint 1"):
        JointTrajectory.concatenate([a, JointTrajectory.hold(a.q[-1], 0.1, gripper=1.0), b])
    with pytest.raises(InputError):
        JointTrajectory.concatenate([])
    other = JointTrajectory(a.t, a.q, a.qd, a.qdd, ("x", "y", "z"))
    with pytest.raises(InputError, match="named"):
        JointTrajectory.concatenate([a, other])


def test_written_files_have_an_ordinary_mode(tmp_path):
    import os
    import stat

    traj = JointTrajectory.hold(np.zeros(7), 0.1, gripper=0.0)
    umask = os.umask(0o022)
    try:
        for p in (traj.to_json(tmp_path / "t.json"), traj.to_csv(tmp_path / "t.csv")):
            assert stat.S_IMODE(p.stat().st_mode) == 0o644
    finally:
        os.umask(umask)


def test_sample_times_every_dt_plus_the_exact_end():
    np.testing.assert_allclose(sample_times(0.25, 0.1), [0.0, 0.1, 0.2, 0.25])
    np.testing.assert_allclose(sample_times(0.3, 0.1), [0.0, 0.1, 0.2, 0.3])
    np.testing.assert_array_equal(sample_times(0.0, 0.1), [0.0])


def test_importing_the_trajectory_loads_no_planner_and_no_robot_model():
    # a reader of trajectory files (the simulator, a preview, a learning package) needs numpy only
    code = (
        "import sys\n"
        "from catmanip.robot.trajectory import JointTrajectory\n"
        "from catmanip.robot import JointTrajectory as same\n"
        "assert same is JointTrajectory\n"
        "print(' '.join(sorted({m.split('.')[0] for m in sys.modules})))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    loaded = set(out.split())
    assert "numpy" in loaded and "catmanip" in loaded
    assert not loaded & {"ompl", "toppra", "pinocchio", "coal", "hppfcl", "placo"}
