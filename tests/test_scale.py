"""Verify at scale: the iteration search, when a run's verdict is known, and the progress line."""
import io
import math
import os

import pytest

from usdfracture import progress as pg

EXAMPLE = os.path.join(os.path.dirname(__file__), "..", "examples", "cube.usda")


class _Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def test_a_progress_line_says_the_step_how_far_and_what_is_left():
    assert pg.seconds_left(10.0, 1, 4) == pytest.approx(30.0)  # a quarter in 10 s: 30 s to go
    assert pg.seconds_left(10.0, 0, 4) is None  # nothing done: no pace to tell
    text = pg.render("verify", "standing, 50 iterations", 120, 480, 10.0)
    assert text.startswith("verify: standing, 50 iterations [#####")
    assert "25%" in text and "(120/480)" in text and "10 s" in text and "~30 s left" in text
    assert pg.render("build", "saving", 0, 0, 3.2) == "build: saving ... 3 s"  # no total: the time only
    assert pg.format_seconds(185) == "3 min 05 s"


def test_a_progress_line_stays_silent_for_quick_steps_and_ends_each_step_on_its_own_line():
    out, clock = io.StringIO(), _Clock()
    with pg.Line("verify", out, clock) as bar:
        bar(10, 100, "quick")
        clock.t = 0.5
        bar(100, 100, "quick")  # done within SHOW_AFTER: never drawn
        assert out.getvalue() == ""
        bar(0, 100, "slow")
        clock.t = 0.5 + 2 * pg.SHOW_AFTER
        bar(50, 100, "slow")
        assert "verify: slow [" in out.getvalue() and "left" in out.getvalue()
        bar(100, 100, "slow")
    lines = out.getvalue().split("\n")
    assert len(lines) == 2 and lines[1] == ""  # one step shown, ended by one newline
    assert lines[0].split("\r")[-1].startswith("verify: slow [" + "#" * pg.WIDTH + "] 100%")


def test_no_progress_line_off_a_terminal_or_when_quiet():
    assert pg.line(True, "build", io.StringIO()) is None  # not a terminal

    class Tty(io.StringIO):
        def isatty(self):
            return True

    assert pg.line(False, "build", Tty()) is None  # -q
    bar = pg.line(True, "build", Tty())
    assert isinstance(bar, pg.Line)
    bar.close()


def test_the_iteration_search_tries_each_rung_once_and_finds_the_fewest_that_pass():
    from usdfracture.bullet.verify import fewest_passing

    def search(needed, start, rungs=6):
        tried = []

        def stands(i):
            tried.append(i)
            return (i >= needed, f"rung {i}")

        return fewest_passing(stands, start, rungs), tried

    assert search(2, 2) == ((2, (True, "rung 2")), [2, 1])  # started where it ends: two runs
    assert search(2, 4) == ((2, (True, "rung 2")), [4, 3, 2, 1])  # started high: down to the first failure
    assert search(2, 0) == ((2, (True, "rung 2")), [0, 1, 2])  # started low: up to the first pass
    assert search(0, 1) == ((0, (True, "rung 0")), [1, 0])  # the bottom rung passes: nothing below it
    assert search(9, 3) == ((5, (False, "rung 5")), [3, 4, 5])  # none passes: the top is reported


def test_the_search_starts_where_the_bench_says_loose_piles_and_glued_assets_stand():
    from usdfracture.bullet.verify import ITERATION_LADDER, start_rung

    assert ITERATION_LADDER[start_rung(1000, True)] == 10  # the cluster model stands at 10
    assert [ITERATION_LADDER[start_rung(n, False)] for n in (10, 50, 200, 1000)] == [10, 50, 200, 400]


def test_a_run_is_settled_when_what_is_left_cannot_bring_the_drift_near_the_limit():
    from usdfracture.bullet.verify import SETTLED_SHARE, settled

    limit = 5e-3
    assert settled(1e-3, 1e-4, 1.5, limit)  # 1 mm so far, at most 0.15 mm more: inside half the limit
    assert not settled(1e-3, 2e-3, 1.5, limit)  # 3 mm more could take it to 4 mm: not yet told
    assert not settled(SETTLED_SHARE * limit * 1.01, 0.0, 1.0, limit)  # resting, but near the limit already
    assert settled(4.9e-3, 1.0, 0.0, limit)  # nothing left to run


def test_a_drop_ends_once_half_its_energy_is_gone_and_still_going():
    from usdfracture.bullet.verify import dissipating

    e0, released = 1000.0, 100.0
    assert dissipating([940.0, 935.0, 930.0], e0, released)  # 60-70 J of 100 gone, falling
    assert not dissipating([960.0, 955.0, 950.0], e0, released)  # only 40-50 J gone
    assert not dissipating([930.0, 945.0, 935.0], e0, released)  # rose by 15 J on the way: not settled


def test_verify_reports_its_steps_and_stops_runs_whose_verdict_is_known(tmp_path):
    pytest.importorskip("pybullet")
    import usdfracture as uf
    from usdfracture.bullet.verify import verify

    out = tmp_path / "c.usdc"
    uf.build(EXAMPLE, 12, out=str(out), seed=1)  # glued: the cluster model, one body
    seen = []
    report = verify(str(out), progress=lambda done, total, what: seen.append((what, done, total)))
    assert report["ok"], report
    steps = [w for w, _, _ in seen]
    for what in ("loading, overlaps", "zero-g drift", "standing, 10 iterations", "sliding at friction 0.5", "drop"):
        assert what in steps
    assert all(0 <= done <= total for _, done, total in seen)
    checks = {c["name"]: c for c in report["checks"]}
    # an intact piece floating or standing does not move: known after REST_SECONDS, not 2 s
    assert "verdict known at 0.225 s" in checks["zero-g drift m"]["note"]
    assert "verdict known" in checks["standing drift m"]["note"]
    assert max(done for w, done, _ in seen if w == "zero-g drift") < 0.2 * 480


def test_the_loader_shows_the_bodies_each_its_own_before_the_glue_joins_them(tmp_path):
    pytest.importorskip("pybullet")
    import usdfracture as uf
    from usdfracture.bullet import load

    out = tmp_path / "c.usdc"
    uf.build(EXAMPLE, 12, out=str(out), seed=1)
    seen = {}

    def inspect(scene):
        seen["bodies"] = len({b.body_id for b in scene.dynamic})
        seen["glue"] = scene.glue

    with load(str(out), inspect=inspect) as scene:
        assert seen == {"bodies": 12, "glue": None}  # twelve bodies, nothing joined yet
        assert len({b.body_id for b in scene.dynamic}) == 1  # then one intact piece carries them all


@pytest.mark.parametrize("glued", [False, True])
def test_an_asset_that_stands_at_no_setting_fails_and_its_sliding_is_not_run(tmp_path, glued):
    """Two unit cubes stacked and tilted 30 degrees onto an edge, their centre of mass beside it:
    they topple at any solver setting, so every rung is tried up to the top one, and nothing runs
    at friction 0.5 (a glued pair, one FixedJoint, then fails sliding too)."""
    pytest.importorskip("pybullet")
    from pxr import UsdPhysics
    from physics_stages import body, stage

    from usdfracture.bullet.verify import verify

    s = stage(tmp_path / "tilted.usda", scene=False)
    tilt = math.radians(30.0)
    a = body(s, "/World/A", translate=(0, 0, 0), rotate=(30, 0, 0))
    b = body(s, "/World/B", translate=(0, -math.sin(tilt), math.cos(tilt)), rotate=(30, 0, 0))
    if glued:
        joint = UsdPhysics.FixedJoint.Define(s, "/World/Glue")
        joint.CreateBody0Rel().SetTargets([a.GetPath()])
        joint.CreateBody1Rel().SetTargets([b.GetPath()])
        joint.CreateLocalPos0Attr((0, 0, 0.5))
        joint.CreateLocalPos1Attr((0, 0, -0.5))
        joint.CreateBreakForceAttr(1e12)
        joint.CreateBreakTorqueAttr(1e12)
    s.Save()
    seen = []
    report = verify(str(tmp_path / "tilted.usda"), progress=lambda done, total, what: seen.append(what))
    by_name = {c["name"]: c for c in report["checks"]}
    assert not report["ok"] and not by_name["standing drift m"]["ok"]
    assert "400 solver iterations" in by_name["standing drift m"]["note"]
    tried = [int(w.split()[1]) for w in dict.fromkeys(seen) if w.startswith("standing, ")]
    assert tried == [10, 25, 50, 100, 200, 400]  # from the bottom rung (two bodies) up to the top
    assert "sliding at friction 0.5" not in seen and "drop" not in seen
    slide = by_name["sliding drift m (friction 0.5)"]
    assert slide["value"] is None and "not run" in slide["note"]
    assert slide["ok"] is (not glued)  # a glued asset must stand there too: it fails
    assert ("bonds" in by_name) is glued


def test_a_glued_asset_loaded_loose_is_free_bodies_not_multibodies(tmp_path):
    """With its joints ignored a shard is a free body (maximal coordinates): as a multibody base
    1 000 of them stepped 20x slower."""
    pytest.importorskip("pybullet")
    import pybullet as pb

    import usdfracture as uf
    from usdfracture.bullet import load

    out = tmp_path / "c.usdc"
    uf.build(EXAMPLE, 12, out=str(out), seed=1)
    kinds = {}
    for glue in ("none", "joints"):
        with load(str(out), glue_model=glue) as scene:
            kinds[glue] = {pb.getDynamicsInfo(b.body_id, -1, physicsClientId=scene.client)[10] for b in scene.dynamic}
    assert kinds == {"none": {1}, "joints": {2}}  # 1: rigid body, 2: multibody (PyBullet's body types)
