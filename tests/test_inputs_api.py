"""The Python API as strict as the command line (issue 22): every public entry point
validates its arguments with the parsers the CLI uses and raises InvalidInputError (or
ModelFileError) naming the argument — or accepts a hand name where a Hand is expected."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner import GraspAnalysis, InvalidInputError, ModelFileError, load_hand
from planner.maps.global_index import global_index
from planner.maps.poses import solve_poses
from planner.model.objects import check_polygon
from planner.studies.studyfile import parse_study


@pytest.mark.parametrize("hand", [None, 3, "", b"paper-2f", ["paper-2f"]])
def test_load_hand_takes_names_and_paths_only(hand):
    with pytest.raises(InvalidInputError, match="hand must be a bundled model name"):
        load_hand(hand)


def test_a_hand_name_is_a_hand():
    a = GraspAnalysis.at("paper-2f", [-0.02, 0.07])
    b = GraspAnalysis.at(load_hand("paper-2f"), [-0.02, 0.07])
    np.testing.assert_array_equal(a.reduction.Gamma_B, b.reduction.Gamma_B)
    r = solve_poses("paper-2f", [[-0.02, 0.07]], methods="full")
    assert r.results["full"][0].status == "optimal"


@pytest.mark.parametrize("kw,needle", [
    (dict(directions=[1.0, 2.0, 3.0]), "directions must have 1 components, got 3"),
    (dict(directions=[float("nan")]), "directions[0] must be a finite number"),
    (dict(directions=[0.0]), "directions must not be zero"),
    (dict(directions=[[1.0], [1.0]]), "directions: 2 rows for 1 poses"),
    (dict(methods="fast"), "method must be one of basis, full; got 'fast'"),
    (dict(methods=[]), "methods must be a list of basis / full"),
    (dict(options="x"), "options must be a SearchOptions"),
])
def test_solve_poses_arguments(kw, needle):
    with pytest.raises(InvalidInputError) as err:
        solve_poses("paper-2f", [[-0.02, 0.07]], **kw)
    assert needle in str(err.value)


@pytest.mark.parametrize("angle", [1e20, 1e300, -70.0])
def test_planar_angles_are_bounded_as_orientations_are(angle):
    with pytest.raises(InvalidInputError, match=r"object angle must lie in"):
        GraspAnalysis.at("paper-2f", [-0.02, 0.07], angle)


@pytest.mark.parametrize("pos", [[1e300, 0.07], [-0.02, 1e7], "0 0.07"])
def test_positions_are_physical(pos):
    with pytest.raises(InvalidInputError, match="object position"):
        GraspAnalysis.at("paper-2f", pos)


def test_a_pentagram_is_not_a_convex_polygon():
    pent = [(0.03 * math.cos(2 * math.pi * i / 5), 0.03 * math.sin(2 * math.pi * i / 5))
            for i in range(5)]
    check_polygon(pent, "x")
    with pytest.raises(ModelFileError, match="wind 2 times"):
        check_polygon([pent[i] for i in (0, 2, 4, 1, 3)], "object")


def test_an_explicit_normal_must_be_the_surface_normal(tmp_path):
    """A normal 37° off a box face's normal is refused (tolerance 1°), 0.5° is kept."""
    src = load_hand("trifinger").spec.path.read_text()
    for deg, ok in ((37.0, False), (0.5, True)):
        a = math.radians(deg)
        spec = src.replace('contacts = ["-x", "+y", "-y"]', (
            'contacts = [{point = [-0.0325, 0.0, 0.0], normal = '
            f'[{math.cos(a)!r}, {math.sin(a)!r}, 0.0]}}, "+y", "-y"]'))
        (tmp_path / "h.toml").write_text(spec)
        if ok:
            load_hand(tmp_path / "h.toml", object="cube")
            continue
        with pytest.raises(ModelFileError, match="is 37° off the surface's inward normal"):
            load_hand(tmp_path / "h.toml", object="cube")


def test_a_nan_joint_limit_in_a_urdf_is_one_line(tmp_path, capfd):
    src = load_hand("paper-2f").spec
    urdf = src.urdf.read_text()
    lower = urdf.index('lower="') + len('lower="')
    (tmp_path / src.urdf.name).write_text(urdf[:lower] + "nan" + urdf[urdf.index('"', lower):])
    (tmp_path / "hand.toml").write_text(src.path.read_text())
    with pytest.raises(ModelFileError, match="limit lower must be a finite number"):
        load_hand(tmp_path / "hand.toml")
    assert capfd.readouterr().err == ""  # no urdfdom messages before the error


def test_global_index_measure_and_empty_study_file():
    with pytest.raises(InvalidInputError, match="measure must lie in"):
        global_index(load_hand("paper-2f"), [[-0.02, 0.07]], measure=-1.0)
    with pytest.raises(ModelFileError, match="grid is missing"):
        parse_study("", "s.toml")
