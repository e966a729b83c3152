"""``wmm check`` through wmm.cli.main: the table's numbers, its verdict and its input errors.

Thresholds: 1e-10 for "agrees" (entries O(100), round-off ~1e-13); > 0.1 for "differs" (the
errata are O(1) at the paper's start state, docs/errata.md). The table prints 3 significant
digits, so expected sizes are compared with a relative tolerance of 5e-3.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from wmm import load_paper_robot
from wmm.cli import main
from wmm.verification.check import MATRICES, paper_symbols

AGREE = 1e-10
DIFFER = 0.1
URDF = load_paper_robot().urdf_path


def _number(token: str) -> float | None:
    return None if token == "n/a" else float(token)


def _check(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, dict]:
    code = main(["check", *argv])
    out = capsys.readouterr().out
    table: dict[str, list[float | None]] = {}
    for line in out.splitlines():
        tokens = line.split()
        if len(tokens) == 4 and tokens[0] in MATRICES:
            table[tokens[0]] = [_number(t) for t in tokens[1:]]
        elif line.startswith("  max |N + N^T|"):
            table["skew"] = [_number(t) for t in line.split()[-4:]]
    return code, out, table


def _edited_urdf(tmp_path: Path, old: str, new: str) -> Path:
    text = URDF.read_text()
    assert text.count(old) == 1
    path = tmp_path / "edited.urdf"
    path.write_text(text.replace(old, new))
    return path


def test_paper_urdf_at_start_state(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, table = _check(capsys)
    assert code == 0
    assert "agrees with the symbolic and corrected" in out
    for matrix in MATRICES:
        symbolic, corrected, printed = table[matrix]
        assert symbolic <= AGREE and corrected <= AGREE, matrix
        if matrix in ("M", "C", "J", "B"):
            assert printed > DIFFER, matrix  # the errata
        else:
            assert printed <= AGREE, matrix  # S and G are printed correctly
    pinocchio, symbolic, corrected, printed = table["skew"]
    assert max(pinocchio, symbolic, corrected) <= AGREE and printed > 1.0


def test_paper_urdf_at_random_states(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, table = _check(capsys, "--random", "8", "--seed", "3")
    assert code == 0 and "8 state(s)" in out
    assert max(max(table[m][:2]) for m in MATRICES) <= AGREE


def test_given_state(capsys: pytest.CaptureFixture[str]) -> None:
    """Angles on the command line are degrees (README, "Units")."""
    code, out, table = _check(capsys, "--q", "0.1", "0.2", "20", "70", "30",
                              "--qd", "1", "-1", "30", "10", "-20")
    assert code == 0 and "q  = [0.1, 0.2, 20.0, 70.0, 30.0]  (m, deg)" in out
    assert table["J"][2] > DIFFER  # J24 as printed


@pytest.mark.parametrize("argv, message", [
    (["--q", "1", "2", "3"], "--q needs 5 finite numbers"),
    (["--q", "0", "0", "0", "nan", "0"], "--q needs 5 finite numbers"),
    (["--qd", "0", "0", "0", "0", "inf"], "--qd needs 5 finite numbers"),
    (["--random", "0"], "--random needs N >= 1"),
    (["--random", "2", "--q", "0", "0", "0", "0", "0"], "not allowed with argument"),
    (["--paper-params"], "need --urdf"),
    (["--urdf", "/nonexistent.urdf"], "no such URDF file"),
])
def test_bad_input_exits_2(capsys: pytest.CaptureFixture[str], argv: list[str],
                           message: str) -> None:
    assert main(["check", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("wmm: error:") and message in err and len(err.splitlines()) == 1


def test_paper_symbols_read_off_the_paper_urdf() -> None:
    robot = load_paper_robot()
    symbols, broken = paper_symbols(robot)
    assert broken == []
    for name, value in robot.params.items():
        assert symbols[name] == pytest.approx(value, rel=1e-14, abs=1e-14), name


def test_modified_link2_mass(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """m2 = 12 instead of 10: read off the URDF, everything agrees; with the paper's m2 = 10,
    M is off by exactly the mass difference times the paper's M entries' m2 factors."""
    path = _edited_urdf(tmp_path, '<mass value="10.0"/>', '<mass value="12.0"/>')
    code, out, table = _check(capsys, "--urdf", str(path))
    assert code == 0 and "m2=12," in out
    assert max(max(table[m][:2]) for m in MATRICES) <= AGREE

    code, out, table = _check(capsys, "--urdf", str(path), "--paper-params")
    assert code == 1 and "DISAGREES" in out and "m2=10," in out
    # At q_s the largest M difference is M11 = m0 + m1 + m2 (and M55 = J2 + m2 r2², r2 = 1): 2.
    assert table["M"][0] == pytest.approx(2.0, rel=5e-3)
    assert table["G"][0] == pytest.approx(2.0 * 9.81 * np.cos(np.pi / 3), rel=5e-3)
    for matrix in ("S", "J", "B"):  # kinematics and inputs do not depend on m2
        assert table[matrix][0] <= AGREE


def test_anisotropic_link2_is_reported(capsys: pytest.CaptureFixture[str],
                                       tmp_path: Path) -> None:
    old = ('<inertia ixx="3.3333333333333335" ixy="0.0" ixz="0.0" iyy="3.3333333333333335" '
           'iyz="0.0" izz="3.3333333333333335"/>')
    new = ('<inertia ixx="0.01" ixy="0.0" ixz="0.0" iyy="3.3333333333333335" '
           'iyz="0.0" izz="3.3333333333333335"/>')
    code, out, table = _check(capsys, "--urdf", str(_edited_urdf(tmp_path, old, new)))
    assert code == 1
    assert "breaks the paper's assumption: link 2's inertia is isotropic" in out
    assert table["M"][0] > DIFFER


def test_without_sympy_the_symbolic_column_says_so(capsys: pytest.CaptureFixture[str],
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "wmm.verification.symbolic", None)  # import raises ImportError
    code, out, table = _check(capsys)
    assert code == 0 and "SymPy is not installed" in out
    assert "agrees with the corrected paper model" in out and "agrees with the symbolic" not in out
    assert "Skipped: the comparison with the independent SymPy derivation" in out
    assert all(table[m][0] is None and table[m][1] <= AGREE for m in MATRICES)
