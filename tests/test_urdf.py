"""The paper's URDF: generated from its parameter file, physically valid, errors named."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import wmm
from wmm.cli import main
from wmm.files.data import data_dir
from wmm.model.inertia import check_inertia
from wmm.model.params import load_parameters
from wmm.model.urdfgen import paper_urdf_string

URDF = data_dir() / "paper_wmm.urdf"


def test_committed_urdf_equals_generated() -> None:
    assert URDF.read_text() == paper_urdf_string(load_parameters())


def test_cli_generates_the_same_urdf(tmp_path: Path) -> None:
    out = tmp_path / "robot.urdf"
    assert main(["urdf", str(data_dir() / "paper_wmm.toml"), "-o", str(out)]) == 0
    assert out.read_text() == URDF.read_text()


def test_every_symbol_has_a_provenance() -> None:
    symbols = load_parameters().symbols
    assert {name for name, s in symbols.items() if s.source == "paper"} == {
        "m0", "m1", "m2", "l1", "l2", "R"}
    assert all(s.note for s in symbols.values())


def test_urdf_reproduces_the_papers_masses_and_inertias(robot: wmm.Robot) -> None:
    p = robot.params
    model = robot.model
    inertias = {model.names[i]: model.inertias[i] for i in range(1, model.njoints)}
    assert inertias["phi"].mass == p["m0"]
    assert inertias["theta1"].mass == p["m1"] and inertias["theta2"].mass == p["m2"]
    assert inertias["phi"].inertia[2, 2] == pytest.approx(p["J0"], abs=1e-14)
    assert inertias["theta1"].inertia[2, 2] == pytest.approx(p["J1"], abs=1e-14)
    np.testing.assert_allclose(inertias["theta1"].lever, [0, 0, p["r1"]], atol=1e-14)
    np.testing.assert_allclose(inertias["theta2"].lever, [p["r2"], 0, 0], atol=1e-14)
    np.testing.assert_allclose(inertias["theta2"].inertia, p["J2"] * np.eye(3), atol=1e-14)


@pytest.mark.parametrize(("mass", "moments", "message"), [
    (0.0, [1, 1, 1], "mass must be positive"),
    (1.0, [1, 1, 3], "triangle inequality"),
    (1.0, [-1, 1, 1], "negative principal moment"),
])
def test_invalid_inertia_names_the_link(mass: float, moments: list[float], message: str) -> None:
    with pytest.raises(wmm.InputError, match=f"link 'arm'.*{message}"):
        check_inertia("arm", mass, np.diag(moments))


def _edited_urdf(tmp_path: Path, old: str, new: str) -> Path:
    text = URDF.read_text()
    assert old in text
    path = tmp_path / "edited.urdf"
    path.write_text(text.replace(old, new, 1))
    return path


def test_loading_a_urdf_with_invalid_inertia_fails(tmp_path: Path) -> None:
    path = _edited_urdf(tmp_path, 'izz="0.025"', 'izz="100.0"')
    with pytest.raises(wmm.InputError, match="link 'link1'.*triangle inequality"):
        wmm.Robot.from_urdf(path, wmm.DiffDriveBase(wheel_radius=0.15), "ee")


def test_malformed_urdf_and_unknown_frame(tmp_path: Path) -> None:
    broken = _edited_urdf(tmp_path, "</robot>", "")
    with pytest.raises(wmm.InputError, match="malformed URDF"):
        wmm.Robot.from_urdf(broken, wmm.DiffDriveBase(wheel_radius=0.15), "ee")
    with pytest.raises(wmm.InputError, match="unknown end-effector frame 'hand'"):
        wmm.Robot.from_urdf(URDF, wmm.DiffDriveBase(wheel_radius=0.15), "hand")
    with pytest.raises(wmm.InputError, match="unknown wheel frame 'front'"):
        wmm.Robot.from_urdf(URDF, wmm.DiffDriveBase(0.15, right_wheel_frame="front"), "ee")
