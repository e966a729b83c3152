"""The ground contact in a run's files: arrays, CSV columns, summary.json, the outcome, the
terminal line (wmm.run, wmm.output.contact, wmm.world.outcome).

The paper's scenario tips from t = 2 s on (docs/contact.md): its summary must say so, with the
worst values and times taken from the written arrays themselves, and never "succeeded".
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from wmm.cli import main
from wmm.dynamics.contact import CONTACT_ARRAYS
from wmm.model.robot import Robot
from wmm.output.contact import contact_summary
from wmm.world.outcome import outcome

SHORT = "[simulation]\nt_final = 6.0\nsample_dt = 0.05\n"


def test_paper_run_writes_the_contact_and_is_tipped(tmp_path: Path, capsys) -> None:
    scenario, out = tmp_path / "s.toml", tmp_path / "out"
    scenario.write_text(SHORT)
    assert main(["simulate", str(scenario), "--out", str(out), "--no-replay"]) == 0
    printed = capsys.readouterr().out
    with np.load(out / "results.npz") as npz:
        arrays = {name: npz[name] for name in npz.files}
    assert set(CONTACT_ARRAYS) <= set(arrays)
    assert arrays["normal_load"].shape == (121, 3) and arrays["zmp"].shape == (121, 2)
    text = (out / "summary.json").read_text()
    assert "Infinity" not in text and "NaN" not in text  # strict JSON
    summary = json.loads(text)
    contact, t, margin = summary["contact"], arrays["t"], arrays["tip_margin"]
    assert contact["tipped"] and summary["outcome"] == "tipped"
    assert contact["min_tip_margin_m"] == margin.min() < 0
    assert contact["min_tip_margin_t_s"] == t[margin.argmin()]
    assert contact["min_normal_load_N"]["caster"] == arrays["normal_load"][:, 2].min()
    assert contact["friction_coefficient"] == 0.6
    unloaded = arrays["normal_load"][:, :2].min() <= 0
    assert contact["slipped"] == (unloaded or arrays["friction_use"].max() > 1)
    header = (out / "results.csv").read_text().splitlines()[0].split(",")
    assert {"normal_load_right_wheel", "normal_load_caster", "friction_use_r", "zmp_y",
            "tip_margin", "force_angle", "wheel_force_l_lateral"} <= set(header)
    csv = np.loadtxt(out / "results.csv", delimiter=",", skiprows=1)
    assert np.allclose(csv[:, header.index("wheel_force_l_lateral")],
                       arrays["wheel_force"][:, 1, 1], rtol=1e-9, atol=1e-9)
    assert "max_abs" in summary and not set(CONTACT_ARRAYS) & set(summary["max_abs"])
    assert (out / "ground_contact.png").stat().st_size > 10_000
    assert "TIPPED" in printed and "min tip margin" in printed
    # `wmm view out/` draws the recorded ZMP and the support polygon
    from wmm import load_paper_robot
    from wmm.viewer.command import recorded_contact

    shapes = recorded_contact(out, load_paper_robot(), arrays["q"])
    assert [shape.name for shape in shapes] == ["support_edge0", "support_edge1",
                                                "support_edge2", "zmp"]
    assert np.array_equal(shapes[-1].poses[:, :2, 3], arrays["zmp"])


def test_summary_of_a_gripping_upright_run() -> None:
    t = np.linspace(0.0, 1.0, 5)
    arrays = {"t": t, "tip_margin": np.array([0.05, 0.04, 0.03, 0.04, 0.05]),
              "force_angle": np.array([0.2, 0.1, 0.15, 0.3, 0.2]),
              "friction_use": np.array([[0.1, 0.2], [0.9, 0.3], [0.2, 0.2], [0.1, 0.1],
                                        [0.0, 0.0]]),
              "normal_load": np.full((5, 3), 100.0)}
    contact = contact_summary(arrays, 0.7, ("right wheel", "left wheel", "caster"))["contact"]
    assert (contact["min_tip_margin_m"], contact["min_tip_margin_t_s"]) == (0.03, 0.5)
    assert (contact["max_friction_use"], contact["max_friction_use_t_s"]) == (0.9, 0.25)
    assert (contact["min_force_angle_rad"], contact["min_force_angle_t_s"]) == (0.1, 0.25)
    assert not contact["tipped"] and not contact["slipped"]
    arrays["friction_use"][3, 0] = math.inf  # a wheel without load that must push
    contact = contact_summary(arrays, 0.7, ("right wheel", "left wheel", "caster"))["contact"]
    assert contact["max_friction_use"] is None and contact["slipped"]
    assert contact_summary({"t": t}, 0.7, ()) == {}


def test_tipped_outranks_success_but_not_collision() -> None:
    goal = np.zeros(4)
    arrays = {"t": np.array([0.0, 1.0]), "v": np.zeros((2, 4)), "X": np.zeros((2, 4)),
              "tip_margin": np.array([0.01, -0.001])}
    assert outcome("completed", arrays, goal, 0.01, True) == "tipped"
    assert outcome("completed", {**arrays, "clearance": np.array([0.1, -0.1])}, goal, 0.01,
                   True) == "collided"
    arrays["tip_margin"] = np.array([0.01, 0.0])
    assert outcome("completed", arrays, goal, 0.01, True) == "succeeded"


def test_robot_without_supports_has_no_contact(tmp_path: Path) -> None:
    """A URDF without caster links and no [base] casters: a note, no support, no QP rows, no
    stop at a tip-over."""
    from wmm.errors import InputError
    from wmm.scenario.limits import parse_limits
    from wmm.simulation.simulate import SimulationOptions, simulate

    source = (Path(__file__).parents[1] / "robots" / "paper.toml").read_text()
    lines = [line for line in source.splitlines() if not line.startswith("casters")]
    urdf = (Path(__file__).parents[1] / "urdf" / "paper_wmm.urdf").read_text()
    (tmp_path / "bare.urdf").write_text(urdf.replace("caster", "ball"))
    path = tmp_path / "bare.toml"
    path.write_text("\n".join(lines).replace("../urdf/paper_wmm.urdf", "bare.urdf") + "\n")
    robot = Robot.from_config(path)
    assert robot.support is None
    assert any("no passive supports" in note for note in robot.notes)
    with pytest.raises(InputError, match="need the robot's support polygon"):
        parse_limits({"hold_zmp": True}, robot)
    with pytest.raises(InputError, match="stop_on_tip needs a robot with a support polygon"):
        simulate(robot, None, np.zeros(robot.nq),  # type: ignore[arg-type]
                 options=SimulationOptions(stop_on_tip=True))


@pytest.mark.parametrize("name", ["skid_ur5_reach", "tiago_pro_reach"])
def test_four_wheel_runs_write_every_tyres_contact(name: str, tmp_path: Path) -> None:
    """A skid-steer and an omnidirectional run write the contact of their four tyres: arrays
    per wheel, CSV columns named after the wheel links, the summary's loads per wheel and the
    friction use from the arrays; the plot has the friction panel."""
    from wmm.files.data import robots_dir

    source = (robots_dir() / "scenarios" / f"{name}.toml").read_text()
    scenario, out = tmp_path / f"{name}.toml", tmp_path / "out"
    scenario.write_text(source.replace("t_final = ", "sample_dt = 0.05\nt_final = 2.0 #"))
    assert main(["simulate", str(scenario), "--out", str(out), "--no-replay", "-q"]) == 0
    robot = Robot.from_config(name.rsplit("_", 1)[0])
    wheels = robot.support.names
    assert len(wheels) == robot.support.tyres == 4
    with np.load(out / "results.npz") as npz:
        arrays = {key: npz[key] for key in npz.files}
    assert arrays["wheel_force"].shape == (41, 4, 2) and arrays["friction_use"].shape == (41, 4)
    assert np.isfinite(arrays["friction_use"]).all()
    summary = json.loads((out / "summary.json").read_text())
    contact = summary["contact"]
    assert set(contact["min_normal_load_N"]) == set(wheels)
    assert contact["max_friction_use"] == arrays["friction_use"].max() < 1
    assert not contact["tipped"] and not contact["slipped"] and summary["outcome"] != "tipped"
    assert contact["min_tip_margin_m"] == arrays["tip_margin"].min() > 0.1
    header = (out / "results.csv").read_text().splitlines()[0].split(",")
    for wheel in wheels:
        assert {f"friction_use_{wheel}", f"wheel_force_{wheel}_forward",
                f"wheel_force_{wheel}_lateral", f"normal_load_{wheel}"} <= set(header)
    csv = np.loadtxt(out / "results.csv", delimiter=",", skiprows=1)
    assert np.allclose(csv[:, header.index(f"wheel_force_{wheels[3]}_lateral")],
                       arrays["wheel_force"][:, 3, 1], rtol=1e-9, atol=1e-9)
    assert (out / "ground_contact.png").stat().st_size > 10_000
