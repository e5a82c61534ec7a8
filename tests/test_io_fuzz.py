"""Fuzzing the readers: mutated GLB bytes, mutated glTF JSON, mangled MD5 lines.

Only two outcomes are allowed: the file loads (into a consistent asset), or a coursekit error
(a CourseKitError subclass) is raised. Never IndexError, KeyError, struct.error, TypeError, a hang.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import coursekit as ck
from coursekit.errors import CourseKitError
from coursekit.io import load_gltf, load_md5, save_gltf

FUZZ = settings(max_examples=40, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck))
ROBOT = Path("md5/Robot_nitro-engine")


def _small_asset():
    h = ck.Hierarchy(["root", "a", "b", "mesh"], [-1, 0, 1, -1])
    rng = np.random.default_rng(3)
    pose = ck.Pose(rng.normal(size=(4, 3)), ck.quat_from_axis_angle([[0, 0, 1]] * 4, [0.1, 0.2, 0.3, 0]))
    K = ck.forward_kinematics(h, pose.matrices())
    skin = ck.assets.Skin("s", np.array([0, 1, 2]), np.linalg.inv(K[:3]))
    w = rng.uniform(0.1, 1, (12, 4))
    prim = ck.assets.Primitive("p", 3, 0, rng.normal(size=(12, 3)), rng.integers(0, 12, (6, 3)),
                               rng.integers(0, 3, (12, 4)), w / w.sum(1, keepdims=True), normals=rng.normal(size=(12, 3)))
    tr = [ck.assets.Track(1, "rotation", np.array([0.0, 1.0]), ck.quat_from_axis_angle([1, 0, 0], [0.0, 1.0])),
          ck.assets.Track(2, "translation", np.array([0.0, 0.5, 1.0]), rng.normal(size=(3, 3, 3)), "CUBICSPLINE")]
    return ck.assets.SkinnedAsset("fuzz", h, pose, [skin], [prim], [ck.assets.Clip("c", tr, 1.0)])


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("fuzz")
    glb = save_gltf(_small_asset(), d / "small.glb").read_bytes()
    doc = json.loads(save_gltf(_small_asset(), d / "small.gltf").read_text())
    return d, glb, doc


def _check(load, path):
    try:
        asset = load(path)
    except CourseKitError as e:
        assert str(e)  # a message, naming the file
        assert path.name in str(e) or str(path) in str(e), str(e)
        return
    # success: the asset must be consistent
    n = len(asset.hierarchy)
    for p in asset.primitives:
        assert p.faces.size == 0 or (p.faces.min() >= 0 and p.faces.max() < len(p.positions))
        assert p.joints.min() >= 0 and p.joints.max() < len(asset.skins[p.skin].joints)
        assert np.all(np.isfinite(p.positions))
    for s in asset.skins:
        assert s.joints.max() < n
    for c in asset.animations:
        for t in c.tracks:
            assert 0 <= t.node < n


@FUZZ
@given(data=st.data())
def test_glb_bytes_flipped_or_truncated(files, data):
    d, glb, _ = files
    b = bytearray(glb)
    kind = data.draw(st.sampled_from(["flip", "truncate", "header", "insert"]))
    if kind == "flip":
        for _ in range(data.draw(st.integers(1, 8))):
            i = data.draw(st.integers(0, len(b) - 1))
            b[i] ^= data.draw(st.integers(1, 255))
    elif kind == "truncate":
        b = b[: data.draw(st.integers(0, len(b) - 1))]
    elif kind == "header":  # the 12-byte header and the first chunk header
        i = data.draw(st.integers(0, 19))
        b[i] = data.draw(st.integers(0, 255))
    else:
        i = data.draw(st.integers(0, len(b)))
        b[i:i] = data.draw(st.binary(min_size=1, max_size=16))
    p = d / "m.glb"
    p.write_bytes(bytes(b))
    _check(load_gltf, p)


_VALUES = st.one_of(
    st.none(), st.booleans(), st.integers(-3, 40), st.sampled_from([10**9, -(10**12), 2**31]), st.floats(allow_nan=True),
    st.text(max_size=5), st.lists(st.integers(-2, 30), max_size=4), st.just({}), st.just([[1, 2], "x"]),
)


def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            if k != "uri":
                yield from _paths(v, prefix + (k,))
    elif isinstance(node, list) and len(node) < 64:
        for i, v in enumerate(node):
            yield from _paths(v, prefix + (i,))


@FUZZ
@given(data=st.data())
def test_gltf_json_fields_deleted_or_changed(files, data):
    d, _, doc = files
    doc = copy.deepcopy(doc)
    paths = [p for p in _paths(doc) if p]
    for _ in range(data.draw(st.integers(1, 3))):
        path = data.draw(st.sampled_from(paths))
        parent = doc
        try:
            for k in path[:-1]:
                parent = parent[k]
            if data.draw(st.booleans()):
                del parent[path[-1]]
            else:
                parent[path[-1]] = data.draw(_VALUES)
        except (KeyError, IndexError, TypeError):
            continue  # an earlier mutation removed this path
    p = d / "m.gltf"
    p.write_text(json.dumps(doc))
    _check(load_gltf, p)


@pytest.fixture(scope="module")
def md5_texts(shared_data):
    d = shared_data / ROBOT
    if not (d / "Robot.md5mesh").is_file():
        pytest.skip(f"{d} not found")
    return (d / "Robot.md5mesh").read_text().splitlines(), (d / "Bow.md5anim").read_text().splitlines()


def _mangle(lines, data):
    lines = list(lines)
    for _ in range(data.draw(st.integers(1, 3))):
        i = data.draw(st.integers(0, len(lines) - 1))
        kind = data.draw(st.sampled_from(["delete", "duplicate", "token", "truncate", "swap"]))
        if kind == "delete":
            del lines[i]
        elif kind == "duplicate":
            lines.insert(i, lines[i])
        elif kind == "token":
            toks = lines[i].split()
            if toks:
                toks[data.draw(st.integers(0, len(toks) - 1))] = data.draw(
                    st.sampled_from(["-1", "99999", "x", '"', "(", ")", "{", "}", "nan", "1e400", "0", "63", "-0.5", "17"]))
                lines[i] = " ".join(toks)
        elif kind == "truncate":
            lines[i] = lines[i][: data.draw(st.integers(0, max(len(lines[i]) - 1, 0)))]
        else:
            j = data.draw(st.integers(0, len(lines) - 1))
            lines[i], lines[j] = lines[j], lines[i]
    return "\n".join(lines) + "\n"


@FUZZ
@given(data=st.data())
def test_md5_lines_mangled(files, md5_texts, data):
    d = files[0]
    mesh, anim = md5_texts
    target = data.draw(st.sampled_from(["mesh", "anim"]))
    (d / "r.md5mesh").write_text(_mangle(mesh, data) if target == "mesh" else "\n".join(mesh))
    (d / "r.md5anim").write_text(_mangle(anim, data) if target == "anim" else "\n".join(anim))
    bad = d / ("r.md5mesh" if target == "mesh" else "r.md5anim")
    _check(lambda p: load_md5(d / "r.md5mesh", [d / "r.md5anim"]), bad)
