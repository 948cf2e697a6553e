"""Completion: starts at the vehicle, no jump, spacing, direction/climb kept, timing, CLI."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from autocomplete3d import cli
from autocomplete3d.complete import complete_motion, completion_error, current_speed
from autocomplete3d.geometry.helices import HelixParams, sample_by_arc_length
from autocomplete3d.logs import write_log
from autocomplete3d.types import Shape


def _orbit(direction=1, climb=0.6, shape=Shape.CYLINDER, arc_deg=250.0, noise=0.03, seed=0):
    kw = dict(radius_m=4.0) if shape is not Shape.BOX else dict(half_sizes_m=(4.0, 3.0),
                                                               corner_radius_m=1.0)
    true = HelixParams(shape, np.eye(3), [2.0, -1.0, 6.0], pitch_m_per_rad=climb / (2 * math.pi),
                       direction=direction, angular_rate_radps=0.3, t_ref_s=0.0, **kw)
    dur = math.radians(arc_deg) / 0.3
    t = np.linspace(-dur, 0.0, 400)
    x = true.positions_at(t) + np.random.default_rng(seed).normal(scale=noise, size=(400, 3))
    return true, t, x


def _turn_sense(points: np.ndarray, centre: np.ndarray) -> np.ndarray:
    r, v = points[:-1, :2] - centre[:2], np.diff(points[:, :2], axis=0)
    return np.sign(r[:, 0] * v[:, 1] - r[:, 1] * v[:, 0])


def test_completion_starts_at_the_vehicle_without_a_jump():
    true, t, x = _orbit()
    here = x[-1] + np.array([0.4, -0.3, 0.2])  # the vehicle is off the fitted curve
    c = complete_motion(t, x, "cylinder", current_position=here)
    np.testing.assert_array_equal(c.positions[0], here)
    gaps = np.linalg.norm(np.diff(c.positions, axis=0), axis=1)
    assert gaps.max() <= 0.1 + 1e-9 and gaps.min() > 0.05
    seg = np.diff(c.positions, axis=0)
    cos = np.sum(seg[1:] * seg[:-1], axis=1) / (gaps[1:] * gaps[:-1])
    assert np.degrees(np.arccos(np.clip(cos, -1, 1))).max() < 3.0  # no kink anywhere
    # After the blend the completion lies on the orbit.
    far = c.positions[len(c.positions) // 3:]
    assert np.abs(np.hypot(far[:, 0] - 2.0, far[:, 1] + 1.0) - 4.0).max() < 0.1


@pytest.mark.parametrize("direction", [1, -1])
@pytest.mark.parametrize("climb", [1.0, 0.0, -1.0])
def test_completion_keeps_the_direction_and_climb(direction, climb):
    true, t, x = _orbit(direction=direction, climb=climb)
    c = complete_motion(t, x, "cylinder")
    assert np.all(_turn_sense(c.positions, true.translation) == direction)
    dz = c.positions[-1, 2] - c.positions[0, 2]
    if climb == 0.0:
        assert abs(dz) < 0.15
    else:
        assert abs(dz - climb) < 0.15
    # One revolution about the axis.
    ang = np.unwrap(np.arctan2(c.positions[:, 1] + 1.0, c.positions[:, 0] - 2.0))
    assert abs(abs(ang[-1] - ang[0]) - 2 * math.pi) < 0.05


def test_more_revolutions_and_box_completion():
    true, t, x = _orbit(shape=Shape.BOX, climb=0.5)
    c = complete_motion(t, x, "box", revolutions=2.0)
    ang = np.unwrap(np.arctan2(c.positions[:, 1] + 1.0, c.positions[:, 0] - 2.0))
    assert abs(abs(ang[-1] - ang[0]) - 4 * math.pi) < 0.1
    intended = sample_by_arc_length(true, 0.0, 4 * math.pi, 0.05)
    assert completion_error(c.positions, intended, true.size_m) < 0.03


def test_timing_follows_the_current_speed():
    true, t, x = _orbit(noise=0.01)
    speed = 4.0 * 0.3  # r omega, plus a little climb
    assert current_speed(t, x) == pytest.approx(math.hypot(speed, 0.6 / (2 * math.pi) * 0.3), rel=0.02)
    c = complete_motion(t, x, "cylinder")
    assert c.t[0] == t[-1]
    assert np.all(np.diff(c.t) > 0)
    np.testing.assert_allclose(np.linalg.norm(c.velocities, axis=1), c.speed_mps)
    gaps = np.linalg.norm(np.diff(c.positions, axis=0), axis=1)
    np.testing.assert_allclose(np.diff(c.t) * c.speed_mps, gaps, rtol=1e-9)
    slow = complete_motion(t, x, "cylinder", speed_mps=0.5)
    assert slow.t[-1] - slow.t[0] == pytest.approx(2 * math.pi * 4.0 / 0.5, rel=0.05)
    # The velocity points along the path.
    assert float(c.velocities[5] @ (c.positions[6] - c.positions[5])) > 0


def test_completion_error_metric():
    a = np.stack([np.cos(np.linspace(0, 6.28, 500)), np.sin(np.linspace(0, 6.28, 500)),
                  np.zeros(500)], axis=1) * 3.0
    assert completion_error(a, a, 3.0) == 0.0
    assert completion_error(a + [0, 0, 0.3], a, 3.0) == pytest.approx(0.1, rel=1e-6)
    with pytest.raises(ValueError, match="radius_m"):
        completion_error(a, a, 0.0)


def test_completion_rejects_bad_arguments():
    _, t, x = _orbit()
    with pytest.raises(ValueError, match="revolutions"):
        complete_motion(t, x, "cylinder", revolutions=0.0)
    with pytest.raises(ValueError, match="spacing_m"):
        complete_motion(t, x, "cylinder", spacing_m=-1.0)
    with pytest.raises(ValueError, match="speed_mps"):
        complete_motion(t, x, "cylinder", speed_mps=float("nan"))
    with pytest.raises(ValueError, match="current_position"):
        complete_motion(t, x, "cylinder", current_position=[0.0, 1.0])
    with pytest.raises(ValueError, match="tilt_prior_rad"):
        complete_motion(t, x, "cylinder", fit_options={"tilt_prior_rad": 0.0})


def test_fit_options_reach_the_fitter():
    _, t, x = _orbit(climb=0.6, noise=0.3, seed=3)
    held = complete_motion(t, x, "cylinder", fit_options={"evidence": 1e6})
    assert held.fit.params.pitch_m_per_rad == 0.0  # an impossible bar: the climb is held
    free = complete_motion(t, x, "cylinder", fit_options={"evidence": 0.0})
    assert free.fit.params.pitch_m_per_rad != 0.0


# ------------------------------------------------------------------ CLI
def test_cli_complete_json_and_errors(tmp_path, capsys):
    _, t, x = _orbit(direction=-1)
    good = tmp_path / "good.csv"
    write_log(good, t - t[0], x, ("t", "x", "y", "z"))
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x,y\n0,1,2\n1,2,3\n")
    line = tmp_path / "line.csv"
    write_log(line, t - t[0], np.outer(t, [1.0, 0.5, 0.0]), ("t", "x", "y", "z"))
    files = [str(good), str(bad), str(tmp_path / "missing.csv"), str(line), str(good)]
    status = cli.main(["complete", "--json", "--shape", "cylinder", *files])
    out = [json.loads(s) for s in capsys.readouterr().out.strip().splitlines()]
    assert status == 1
    assert [o["file"] for o in out] == files
    ok = out[0]
    assert set(ok) == {"file", "shape", "params", "rotation", "translation", "rmse", "reliable",
                       "completion", "orbit_from"}
    assert ok["shape"] == "cylinder" and ok["reliable"] is True and ok["orbit_from"] == 0
    assert ok["params"]["radius_m"] == pytest.approx(4.0, abs=0.05)
    assert np.array(ok["rotation"]).shape == (3, 3) and len(ok["translation"]) == 3
    comp = np.array(ok["completion"])
    assert comp.shape[1] == 3 and np.allclose(comp[0], x[-1], atol=1e-3)
    for o in out[1:4]:
        assert set(o) == {"file", "error"} and "\n" not in o["error"]
    assert "missing column" in out[1]["error"] and "no such file" in out[2]["error"]
    assert "collinear" in out[3]["error"]
    assert out[4] == ok


def test_cli_complete_table(tmp_path, capsys):
    _, t, x = _orbit()
    good = tmp_path / "good.csv"
    write_log(good, t - t[0], x, ("t", "x", "y", "z"))
    assert cli.main(["complete", "--shape", "cylinder", str(good)]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0].split()[:2] == ["file", "shape"] and "cylinder" in lines[1]


def test_cli_stops_quietly_when_the_reader_goes_away(tmp_path):
    """``complete ... | head -1``: the pipe closes after one line; no traceback."""
    import subprocess
    import sys

    _, t, x = _orbit(direction=1)
    good = tmp_path / "good.csv"
    write_log(good, t - t[0], x, ("t", "x", "y", "z"))
    # Each line holds a whole completion (~20 kB): 40 of them overflow any pipe buffer.
    proc = subprocess.Popen([sys.executable, "-m", "autocomplete3d", "complete", "--json",
                             "--shape", "cylinder", *[str(good)] * 40],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    first = proc.stdout.readline()
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 141
    assert json.loads(first)["shape"] == "cylinder"
    assert "Traceback" not in err and "BrokenPipe" not in err, err


def test_cli_complete_axis_centres_the_fit_on_a_known_axis(tmp_path, capsys):
    """``--axis`` says which way the circled object stands: a partial orbit round a tilted
    cylinder is then fitted about that axis."""
    from autocomplete3d.geometry.frames import rotation_from_rotvec
    from autocomplete3d.sim.orbits import random_task
    from autocomplete3d.sim.pilots import PilotParams, Skill
    from autocomplete3d.sim.runner import fly
    from autocomplete3d.sim.world import Cylinder, Pose

    rot = rotation_from_rotvec(np.array([0.18, 0.0, 0.0]))
    axis = rot[:, 2]
    prim = Cylinder(2.0, 8.0, Pose([0.0, 0.0, 0.0], rot))
    f = fly(random_task(np.random.default_rng(2), prim, revolutions=1.0),
            PilotParams.preset(Skill.INTERMEDIATE), seed=2)
    i = int(np.searchsorted(f.orbit_angle, np.radians(200.0)))
    log = tmp_path / "tilted.csv"
    write_log(log, f.t[: i + 1], f.position[: i + 1], ("t", "x", "y", "z"))
    errs = {}
    for name, extra in (("given", ["--axis", ",".join(f"{v:.6f}" for v in axis)]), ("free", [])):
        assert cli.main(["complete", "--json", "--shape", "cylinder", *extra, str(log)]) == 0
        rot_fit = np.array(json.loads(capsys.readouterr().out)["rotation"])
        errs[name] = np.degrees(np.arccos(min(1.0, abs(rot_fit[:, 2] @ axis))))
    assert errs["given"] < 1.0 and errs["free"] > 3.0  # measured: 0.2 and 4.7 deg


@pytest.mark.parametrize("bad", ["0,0,0", "1,2", "a,b,c", "nan,0,1"])
def test_cli_complete_bad_axis_is_one_line(bad, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["complete", "--axis", bad, "x.csv"])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert "--axis" in err[-1] and "Traceback" not in "\n".join(err)


# ------------------------------------------------------------------ shape picked
def _log(tmp_path, name, t, x):
    path = tmp_path / name
    write_log(path, t - t[0], x, ("t", "x", "y", "z"))
    return str(path)


def test_complete_without_a_shape_picks_it_and_says_how_sure(tmp_path, capsys):
    """The headline use: a partial circle and a partial box orbit, no --shape."""
    _, t, x = _orbit(shape=Shape.CYLINDER, climb=0.0)
    _, tb, xb = _orbit(shape=Shape.BOX, climb=0.0)
    files = [_log(tmp_path, "circle.csv", t, x), _log(tmp_path, "box.csv", tb, xb)]
    assert cli.main(["complete", "--json", *files]) == 0
    circle, box = (json.loads(s) for s in capsys.readouterr().out.strip().splitlines())
    for obj in (circle, box):
        assert list(obj)[:3] == ["file", "shape", "shape_probabilities"]
        probs = obj["shape_probabilities"]
        assert set(probs) == {"cylinder", "cone", "box"}
        assert sum(probs.values()) == pytest.approx(1.0, abs=1e-5)
        assert obj["reliable"] is True
    assert circle["shape"] == "cylinder" and circle["params"]["radius_m"] == pytest.approx(4.0,
                                                                                         abs=0.05)
    assert box["shape"] == "box" and max(box["shape_probabilities"],
                                         key=box["shape_probabilities"].get) == "box"
    assert box["params"]["half_size_a_m"] + box["params"]["half_size_b_m"] == pytest.approx(
        7.0, abs=0.2)


def test_a_circle_is_never_a_box(tmp_path, capsys):
    """``--shape box`` on a circle fits a box whose corners are its whole half size: that
    fit is flagged, with the reason in the table; a genuine box is not."""
    from autocomplete3d.complete_logs import is_round_box

    _, t, x = _orbit(shape=Shape.CYLINDER, climb=0.0)
    circle = _log(tmp_path, "circle.csv", t, x)
    _, tb, xb = _orbit(shape=Shape.BOX, climb=0.0)
    box = _log(tmp_path, "box.csv", tb, xb)
    assert cli.main(["complete", "--json", "--shape", "box", circle, box]) == 0
    as_box, real_box = (json.loads(s) for s in capsys.readouterr().out.strip().splitlines())
    p = as_box["params"]
    assert p["corner_radius_m"] == pytest.approx(min(p["half_size_a_m"], p["half_size_b_m"]),
                                                 rel=0.05)
    assert as_box["reliable"] is False and "shape_probabilities" not in as_box
    assert real_box["reliable"] is True
    assert cli.main(["complete", "--shape", "box", circle]) == 0
    row = capsys.readouterr().out.strip().splitlines()[1]
    assert "no: " in row and "the fitted box is a circle" in row
    fit = complete_motion(t, x, "box").fit
    assert is_round_box(fit.params) and not is_round_box(complete_motion(tb, xb, "box").fit.params)
    assert not is_round_box(complete_motion(t, x, "cylinder").fit.params)  # not a box at all


def test_a_picked_box_that_is_a_circle_is_completed_round(tmp_path):
    """Whatever the classifier says, a box pick whose fit is round is completed with the
    round shape of the higher probability."""
    from autocomplete3d.complete_logs import ShapePick, complete_positions

    _, t, x = _orbit(shape=Shape.CYLINDER, climb=0.0)

    class SaysBox:  # sure of the wrong shape (the shipped model is not, on this circle)
        evidence_ = None

        def predict_proba(self, motions):
            return np.tile([0.02, 0.03, 0.95], (len(motions), 1))

    c, pick = complete_positions(t, x, classifier=SaysBox())
    assert isinstance(pick, ShapePick) and pick.shape is Shape.BOX and pick.committed
    assert c.fit.params.shape is Shape.CONE  # cone 0.03 > cylinder 0.02
    assert c.fit.reliable


# ------------------------------------------------------------------ the flight to the object
def _with_approach_positions(t, x, centre_xy, seed=0):
    """A position log: a climb from the ground, a straight transit of 8 m, then ``t``, ``x``."""
    rng = np.random.default_rng(seed)
    dt = float(np.median(np.diff(t)))
    out = (x[0, :2] - centre_xy) / np.linalg.norm(x[0, :2] - centre_xy)
    c, s = math.cos(0.5), math.sin(0.5)
    u = np.array([c * out[0] - s * out[1], s * out[0] + c * out[1], 0.0])
    far = x[0] + 8.0 * u
    transit = far + np.outer(np.arange(int(8.0 / 1.2 / dt)) * 1.2 * dt, -u)
    climb = np.column_stack([np.full(int(far[2] / dt), far[0]), np.full(int(far[2] / dt), far[1]),
                             np.arange(int(far[2] / dt)) * dt])
    legs = np.vstack([climb, transit]) + rng.normal(scale=0.03, size=(len(climb) + len(transit), 3))
    k = len(legs)
    return np.concatenate([t[0] - dt * np.arange(k, 0, -1), t]), np.vstack([legs, x]), k


@pytest.mark.parametrize("shape", [Shape.CYLINDER, Shape.BOX])
def test_complete_leaves_the_approach_out_of_its_fit(shape):
    true, t, x = _orbit(shape=shape, climb=0.4)
    tt, xx, k = _with_approach_positions(t, x, np.array([2.0, -1.0]))
    c = complete_motion(tt, xx, shape)
    assert abs(tt[c.orbit_from] - tt[k]) <= 1.0  # where the orbit begins
    intended = sample_by_arc_length(true, 0.0, 2 * math.pi, 0.05)
    err = completion_error(c.positions, intended, true.size_m)
    everything = complete_motion(tt, xx, shape, orbit_from=0)  # the approach in the fit
    assert everything.orbit_from == 0
    alone = completion_error(complete_motion(t, x, shape).positions, intended, true.size_m)
    assert err < 0.05 and err <= 1.5 * alone + 0.01
    assert err < completion_error(everything.positions, intended, true.size_m)


def test_complete_on_an_orbit_alone_fits_every_sample():
    _, t, x = _orbit()
    c = complete_motion(t, x, "cylinder")
    assert c.orbit_from == 0
    np.testing.assert_array_equal(c.positions, complete_motion(t, x, "cylinder", orbit_from=0).positions)
    for bad in (-1, len(t), 2.5, True):
        with pytest.raises(ValueError, match="orbit_from"):
            complete_motion(t, x, "cylinder", orbit_from=bad)


def test_the_complete_command_says_where_the_orbit_begins(tmp_path, capsys):
    """``complete --json`` on a log with a climb and a transit: ``orbit_from`` is the sample
    where the orbit begins, the fit is the orbit's, every other field as without it."""
    from autocomplete3d.cli import main

    _, t, x = _orbit(shape=Shape.CYLINDER, climb=0.4)
    tt, xx, k = _with_approach_positions(t, x, np.array([2.0, -1.0]))
    path = tmp_path / "approach.csv"
    np.savetxt(path, np.column_stack([tt, xx]), delimiter=",", header="t,x,y,z", comments="")
    assert main(["complete", "--json", "--shape", "cylinder", str(path)]) == 0
    line = json.loads(capsys.readouterr().out)
    assert abs(tt[line["orbit_from"]] - tt[k]) <= 1.0
    assert list(line)[-1] == "orbit_from"
    assert {"file", "shape", "params", "rotation", "translation", "rmse", "reliable",
            "completion"} <= set(line)
    assert line["params"]["radius_m"] == pytest.approx(4.0, rel=0.05)
