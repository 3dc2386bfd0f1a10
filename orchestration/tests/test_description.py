"""The robot description the orchestration reads from the `robot-description` binary."""

import pytest

from orchestration import description


def test_contact_geometry_comes_from_the_urdf():
    d = description.description()
    c = d["contact"]
    assert c["contact_z"] == pytest.approx(-0.0105)  # dynamics/README.md, "Contact plane"
    (lx, ly), (rx, ry) = description.sole_support(0), description.sole_support(1)
    assert lx == rx and ly == (-ry[1], -ry[0])  # right sole mirrors the left in y
    common = c["common_support"]
    assert common["x"] == [max(lx[0], rx[0]), min(lx[1], rx[1])]
    assert common["y"] == [max(ly[0], ry[0]), min(ly[1], ry[1])]
    assert len(d["walking_joints"]) == 23 and d["total_mass"] == pytest.approx(33.06, abs=0.01)


def test_a_missing_binary_is_named(monkeypatch, tmp_path):
    monkeypatch.setenv("ROBOT_DESCRIPTION", str(tmp_path / "nope"))
    with pytest.raises(description.MissingComponent, match="nope"):
        description.description(build=False)
