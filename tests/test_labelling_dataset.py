# SPDX-License-Identifier: BSD-3-Clause
"""catmanip.labelling.dataset: the labelled dataset folder round-trips DemoLabels exactly (every array equal,
read-only), the same records make the same bytes, and every damaged, truncated, missing or mismatched file is
a DataFileError naming the file and what to do."""

from __future__ import annotations

import hashlib
import json
import zipfile
from pathlib import Path

import numpy as np
import pytest

from catmanip.exceptions import DataFileError, InputError, OutputError
from catmanip.labelling import LabelledStep, LabellingParams
from catmanip.labelling import dataset as ds
from catmanip.labelling.dataset import read_dataset, read_demo, read_index, write_demo
from catmanip.testing.labels import random_demo_labels

SMALL = LabellingParams(points=64, crop_size=16)


def _same_step(a: LabelledStep, b: LabelledStep) -> None:
    for key in ("demo", "task", "step", "frame", "key_frame", "hand", "tool", "target"):
        assert getattr(a, key) == getattr(b, key), key
    for key in ("T_target_tool", "T_camera_plane"):
        x, y = getattr(a, key), getattr(b, key)
        assert x.dtype == y.dtype and np.array_equal(x, y), key
    assert len(a.objects) == len(b.objects)
    for p, q in zip(a.objects, b.objects, strict=True):
        assert (p.track_id, p.num_points, p.is_hand) == (q.track_id, q.num_points, q.is_hand)
        assert type(p.track_id) is int and type(p.num_points) is int and type(p.is_hand) is bool
        for key in ("points", "colors", "crop", "T_camera_object", "extents"):
            x, y = getattr(p, key), getattr(q, key)
            assert x.dtype == y.dtype and x.shape == y.shape and np.array_equal(x, y), key


def _demos():
    return [
        random_demo_labels("demo_0002", "pour", num_objects=5, params=SMALL, seed=2),
        random_demo_labels("demo_0000", "paint", num_objects=3, params=SMALL, seed=0),
        random_demo_labels("demo_0001", None, num_objects=4, num_frames=7, params=SMALL, seed=1),
    ]


def test_round_trip_is_exact_and_read_only(tmp_path):
    out = tmp_path / "labels"
    demos = _demos()
    for labels in demos:
        path = write_demo(out, labels, SMALL)
        assert path == out / f"{labels.demo}.npz" and path.is_file()
    steps = read_dataset(out)
    assert [(s.demo, s.step) for s in steps] == [
        (d, k) for d in ("demo_0000", "demo_0001", "demo_0002") for k in (1, 2)
    ]
    by_name = {d.demo: d for d in demos}
    for s in steps:
        _same_step(s, by_name[s.demo].steps[s.step - 1])
        arrays = [s.T_target_tool, s.T_camera_plane]
        arrays += [
            getattr(o, k)
            for o in s.objects
            for k in ("points", "colors", "crop", "T_camera_object", "extents")
        ]
        assert not any(a.flags.writeable for a in arrays)
        with pytest.raises(ValueError):
            s.objects[0].points[0, 0] = 1.0
    assert steps[2].task is None
    index = read_index(out)
    assert index["complete"] is True and index["schema"] == 1 and index["params"] == SMALL.fingerprint()
    assert [e["demo"] for e in index["demos"]] == ["demo_0000", "demo_0001", "demo_0002"]
    e = index["demos"][1]
    assert (e["file"], e["task"], e["steps"], e["frames"], e["status"]) == (
        "demo_0001.npz",
        None,
        2,
        7,
        "labelled",
    )
    assert (e["grasp_frame"], e["release_frame"]) == (2, 4)
    assert e["sha256"] == hashlib.sha256((out / "demo_0001.npz").read_bytes()).hexdigest()
    assert sorted(p.name for p in out.iterdir()) == [
        "demo_0000.npz",
        "demo_0001.npz",
        "demo_0002.npz",
        "index.json",
    ]


def test_the_npz_is_plain_numpy_without_pickles(tmp_path):
    labels = random_demo_labels(params=SMALL, num_objects=4)
    path = write_demo(tmp_path / "labels", labels, SMALL)
    with np.load(path, allow_pickle=False) as z:
        assert z["step1.points"].shape == (4, 64, 3) and z["step1.points"].dtype == np.float32
        assert z["step2.crops"].shape == (4, 16, 16, 3) and z["step2.crops"].dtype == np.uint8
        assert int(z["step2.tool"]) == 1 and z["step1.is_hand"].tolist() == [True, False, False, False]
        meta = json.loads(str(z["meta"]))
    assert meta["demo"] == "demo_0000" and meta["params"] == SMALL.fingerprint()
    assert (meta["grasp_frame"], meta["release_frame"], meta["num_frames"]) == (13, 26, 40)


def test_the_same_records_make_the_same_bytes(tmp_path):
    labels = random_demo_labels(params=SMALL, seed=4)
    a = write_demo(tmp_path / "a", labels, SMALL).read_bytes()
    b = write_demo(tmp_path / "b", random_demo_labels(params=SMALL, seed=4), SMALL).read_bytes()
    assert a == b
    assert write_demo(tmp_path / "c", random_demo_labels(params=SMALL, seed=5), SMALL).read_bytes() != a


def test_a_demo_written_again_replaces_its_entry(tmp_path):
    out = tmp_path / "labels"
    write_demo(out, random_demo_labels(params=SMALL, seed=1), SMALL)
    write_demo(out, random_demo_labels(params=SMALL, seed=2, num_objects=6), SMALL)
    steps = read_dataset(out)
    assert len(steps) == 2 and len(steps[0].objects) == 6
    assert len(read_index(out)["demos"]) == 1


def test_nested_names_and_a_name_given(tmp_path):
    out = tmp_path / "labels"
    write_demo(out, random_demo_labels("demo_0000", "pour", params=SMALL), SMALL, name="pour/demo_0000")
    write_demo(out, random_demo_labels("demo_0000", "paint", params=SMALL), SMALL, name="paint/demo_0000")
    assert (out / "pour" / "demo_0000.npz").is_file() and (out / "paint" / "demo_0000.npz").is_file()
    assert [e["file"] for e in read_index(out)["demos"]] == ["paint/demo_0000.npz", "pour/demo_0000.npz"]
    assert [(s.task, s.step) for s in read_dataset(out)] == [
        ("paint", 1),
        ("paint", 2),
        ("pour", 1),
        ("pour", 2),
    ]
    for bad in ("", "../up", "/abs", "a/./b", ".hidden", "a//b", "a\\b"):
        with pytest.raises(InputError, match="demo name"):
            write_demo(out, random_demo_labels(params=SMALL), SMALL, name=bad)


# --------------------------------------------------------------------------------------- bad records


def _bad(labels, what: str, *, params=SMALL, tmp_path: Path) -> None:
    out = tmp_path / "bad"
    with pytest.raises(InputError) as err:
        write_demo(out, labels, params)
    assert what in str(err.value), str(err.value)
    assert not out.exists()  # checked before the folder is made


def test_records_that_do_not_match_the_layout_are_refused_before_writing(tmp_path):
    from dataclasses import replace

    labels = random_demo_labels(params=SMALL)
    s1, s2 = labels.steps
    o = s1.objects[1]
    cases = [
        (
            replace(o, points=o.points.astype(np.float64)),
            "objects[1].points: expected float32 (64, 3), got float64",
        ),
        (replace(o, points=o.points[:10]), "objects[1].points: expected float32 (64, 3)"),
        (replace(o, crop=o.crop[:8, :8]), "objects[1].crop: expected uint8 (16, 16, 3)"),
        (replace(o, T_camera_object=np.full((4, 4), np.nan)), "objects[1].T_camera_object: expected finite"),
        (replace(o, extents=o.extents[:2]), "objects[1].extents"),
        (replace(o, track_id=-1), "objects[1].track_id"),
    ]
    for obj, what in cases:
        objects = (s1.objects[0], obj, *s1.objects[2:])
        _bad(replace(labels, steps=(replace(s1, objects=objects), s2)), what, tmp_path=tmp_path)
    for step, what in [
        (replace(s1, step=2), "expected step 1"),
        (replace(s1, demo="other"), "of demo 'demo_0000'"),
        (replace(s1, hand=1), "steps[0].hand: object 1 is not marked is_hand"),
        (replace(s1, target=0), "the tool and the target are the same object"),
        (replace(s1, target=9), "steps[0].target: expected an integer in 0..3"),
        (replace(s1, key_frame=99), "steps[0].key_frame: expected an integer in 0..39"),
        (replace(s1, objects=()), "at least one object"),
    ]:
        _bad(replace(labels, steps=(step, s2)), what, tmp_path=tmp_path)
    _bad(replace(labels, steps=(s1,)), "two steps", tmp_path=tmp_path)
    _bad(labels, "points: expected float32 (1024, 3)", params=LabellingParams(), tmp_path=tmp_path)


def test_labelling_params_are_checked():
    assert LabellingParams(points=np.int64(512)).points == 512
    for kwargs, what in [
        ({"points": 0}, "points"),
        ({"points": 1.5}, "points"),
        ({"points": True}, "points"),
        ({"crop_size": 5000}, "crop_size"),
        ({"min_height": float("nan")}, "min_height"),
        ({"min_height": -0.01}, "min_height"),
        ({"min_height": "0.005"}, "min_height"),
        ({"seed": -1}, "seed"),
    ]:
        with pytest.raises(InputError, match=f"LabellingParams.{what}"):
            LabellingParams(**kwargs)


# ---------------------------------------------------------------------------------------- bad folders


def test_write_demo_refuses_folders_it_may_not_write(tmp_path):
    user = tmp_path / "user"
    user.mkdir()
    (user / "thesis.tex").write_text("x")
    with pytest.raises(OutputError, match="catmanip did not write"):
        write_demo(user, random_demo_labels(params=SMALL), SMALL)
    demos = tmp_path / "demos"
    demos.mkdir()
    (demos / "index.json").write_text(json.dumps({"task": "pour", "split": "train", "count": 1, "items": []}))
    with pytest.raises(OutputError, match="dataset of demonstrations or scenes"):
        write_demo(demos, random_demo_labels(params=SMALL), SMALL)
    out = tmp_path / "labels"
    write_demo(out, random_demo_labels(params=SMALL), SMALL)
    with pytest.raises(OutputError, match="labelled with other settings"):
        write_demo(out, random_demo_labels(params=LabellingParams(points=64, crop_size=16, seed=3)),
                   LabellingParams(points=64, crop_size=16, seed=3))  # fmt: skip
    assert sorted(p.name for p in user.iterdir()) == ["thesis.tex"]
    assert len(read_dataset(out)) == 2


# --------------------------------------------------------------------------------------- damaged files


@pytest.fixture
def dataset(tmp_path) -> Path:
    out = tmp_path / "labels"
    for labels in _demos():
        write_demo(out, labels, SMALL)
    return out


def _raises(folder: Path, *expected: str, **kwargs) -> str:
    with pytest.raises(DataFileError) as err:
        read_dataset(folder, **kwargs)
    message = str(err.value)
    for e in expected:
        assert e in message, f"{e!r} not in: {message}"
    return message


def _edit_index(folder: Path, change) -> None:
    index = json.loads((folder / "index.json").read_text())
    change(index)
    (folder / "index.json").write_text(json.dumps(index))


def _rewrite(folder: Path, name: str, change) -> Path:
    """Rewrites demo ``name``'s npz with ``change(arrays)`` applied and its digest put in the index (so that
    what is checked is the content, not the digest)."""
    path = folder / f"{name}.npz"
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    change(arrays)
    ds._write_npz(path, arrays)
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    _edit_index(folder, lambda i: [e.update(sha256=digest) for e in i["demos"] if e["demo"] == name])
    return path


def test_truncated_garbage_and_missing_npz_name_the_file(dataset):
    path = dataset / "demo_0001.npz"
    data = path.read_bytes()
    for damaged in (data[: len(data) // 2], data[:100], b"", b"PK\x03\x04" + bytes(300)):
        path.write_bytes(damaged)
        _edit_index(dataset, lambda i, d=damaged: [e.update(sha256=hashlib.sha256(d).hexdigest()) for e in i["demos"] if e["demo"] == "demo_0001"])  # fmt: skip
        _raises(dataset, str(path), "not a readable npz", "label the demos again")
    path.unlink()
    _raises(dataset, str(path), "records are missing", "label the demos again")


def test_a_changed_npz_is_refused_by_its_digest(dataset):
    path = dataset / "demo_0002.npz"
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))
    _raises(dataset, str(path), "changed since it was written")


def test_damaged_member_data_is_refused(dataset):
    # A flipped byte inside a compressed member, with the digest updated: zlib or the zip CRC catch it.
    path = dataset / "demo_0000.npz"
    with zipfile.ZipFile(path) as zf:
        info = zf.getinfo("step1.points.npy")
    data = bytearray(path.read_bytes())
    data[info.header_offset + 30 + len(info.filename) + 40] ^= 0xFF
    path.write_bytes(bytes(data))
    digest = hashlib.sha256(bytes(data)).hexdigest()
    _edit_index(dataset, lambda i: [e.update(sha256=digest) for e in i["demos"] if e["demo"] == "demo_0000"])
    _raises(dataset, str(path), "not a readable npz")


@pytest.mark.parametrize(
    ("change", "expected"),
    [
        (lambda a: a.update({"step1.points": a["step1.points"][:, :10]}), "'step1.points' is float32 (5, 10, 3), expected float32 (5, 64, 3)"),
        (lambda a: a.update({"step2.crops": a["step2.crops"].astype(np.float32)}), "'step2.crops' is float32"),
        (lambda a: a.update({"step1.extents": a["step1.extents"][:3]}), "'step1.extents' is float64 (3, 3)"),
        (lambda a: a.pop("step2.T_target_tool"), "no array 'step2.T_target_tool'"),
        (lambda a: a.update({"step1.target": np.array(7, np.int64)}), "step 1: hand, tool or target"),
        (lambda a: a.update({"step2.key_frame": np.array(50, np.int64)}), "step 2: frame"),
        (lambda a: a.update({"meta": np.array("not json")}), "'meta' is not a JSON object"),
        (lambda a: a.pop("meta"), "no 'meta'"),
        (lambda a: a.update({"meta": np.array(json.dumps({**json.loads(str(a["meta"])), "schema": 2}))}), "of schema 2, this catmanip reads schema 1"),
        (lambda a: a.update({"meta": np.array(json.dumps({**json.loads(str(a["meta"])), "params": {"points": 32, "crop_size": 16}}))}), "labelled with other settings"),
    ],
    ids=["points-shape", "crops-dtype", "extents-count", "missing-array", "target-range", "key-frame", "meta-text", "no-meta", "schema", "settings"],
)  # fmt: skip
def test_wrong_arrays_are_named(dataset, change, expected):
    path = _rewrite(dataset, "demo_0002", change)
    message = _raises(dataset, str(path), expected)
    assert "label the demos again" in message


def test_object_arrays_are_never_unpickled(dataset):
    path = dataset / "demo_0000.npz"
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["step1.points"] = np.array([object()] * 3, dtype=object)
    np.savez_compressed(path, **arrays)  # allow_pickle is numpy's default when writing
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    _edit_index(dataset, lambda i: [e.update(sha256=digest) for e in i["demos"] if e["demo"] == "demo_0000"])
    _raises(dataset, str(path), "not a readable npz", "allow_pickle=False")


def test_index_problems_name_the_index(dataset):
    index = dataset / "index.json"
    text = index.read_text()
    index.write_text(text[: len(text) // 2])
    _raises(dataset, str(index), "not JSON")
    index.write_text(json.dumps([1, 2]))
    _raises(dataset, str(index), '"format"')
    index.unlink()
    _raises(dataset, str(dataset), "has no index.json", "not a labelled dataset")
    _raises(dataset / "missing", "does not exist")


@pytest.mark.parametrize(
    ("change", "expected"),
    [
        (lambda i: i.update(schema=2), "dataset schema 2; this catmanip reads schema 1"),
        (lambda i: i.update(params={"points": 0}), "LabellingParams.points"),
        (lambda i: i.update(settings="0" * 16), '"settings" does not name "params"'),
        (lambda i: i["demos"][0].update(file="../../etc/passwd.npz"), '"file": "demo_0000.npz"'),
        (lambda i: i["demos"][0].update(demo="../x", file="../x.npz"), "demo name"),
        (lambda i: i["demos"][1].update(status="done"), '"status" one of'),
        (lambda i: i["demos"].append(dict(i["demos"][0])), "listed twice"),
        (lambda i: i.update(demos={}), '"demos" is not a list'),
    ],
    ids=["schema", "params", "settings", "path-escape", "name-escape", "status", "twice", "demos"],
)
def test_a_malformed_index_is_refused(dataset, change, expected):
    _edit_index(dataset, change)
    _raises(dataset, str(dataset / "index.json"), expected)


def test_unfinished_and_mixed_datasets(dataset):
    _edit_index(dataset, lambda i: i.update(complete=False))
    _raises(dataset, "stopped before the end", "allow_unfinished=True")
    assert len(read_dataset(dataset, allow_unfinished=True)) == 6
    _edit_index(dataset, lambda i: i["demos"][1].update(status="pending"))
    assert [s.demo for s in read_dataset(dataset, allow_unfinished=True)] == ["demo_0000"] * 2 + [
        "demo_0002"
    ] * 2
    _edit_index(dataset, lambda i: i.update(complete=True) or i["demos"][2].update(settings="1" * 16))
    _raises(dataset, str(dataset / "demo_0002.npz"), "other settings than the rest")


def test_read_demo_alone(dataset):
    one, two = read_demo(dataset / "demo_0000.npz")
    assert (one.step, two.step, one.demo, one.task) == (1, 2, "demo_0000", "paint")
    with pytest.raises(DataFileError, match="other settings"):
        read_demo(dataset / "demo_0000.npz", LabellingParams())


def test_remove_temporaries(dataset):
    (dataset / ".demo_0003.npz.abc123.tmp").write_bytes(b"half")
    (dataset / "pour").mkdir()
    (dataset / "pour" / ".demo_0000.npz.x.tmp").write_bytes(b"half")
    (dataset / "notes.tmp").write_text("the user's")
    removed = ds.remove_temporaries(dataset, ["pour/demo_0000"])
    assert sorted(removed) == [".demo_0003.npz.abc123.tmp", "pour/.demo_0000.npz.x.tmp"]
    assert (dataset / "notes.tmp").is_file() and len(read_dataset(dataset)) == 6
