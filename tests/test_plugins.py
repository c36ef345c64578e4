"""Method plug-ins: module:factory specs, entry points, bad plug-ins, and the example package
installed with pip and evaluated end to end through the command line."""

import math
import shutil
import subprocess
import sys

import pandas as pd
import pytest

from byo_helpers import EXAMPLES, robot_log_writer, tiny_assets
from inc3d.graph import Box, IncrementalUpdate, Relation, SceneObject
from inc3d.methods import Generator
from inc3d.methods.plugins import PluginError, build_plugin, check_method
from inc3d.vocab import predicate_index
from teleop_sim.evaluate import EvalConfig, SweepConfig, read_results, run_sweep

PLUGIN_SRC = '''
from inc3d.graph import PlacedObject
from inc3d.methods import Generator

SEEN = {}

class Echo(Generator):
    name = "echo"
    def __init__(self, fail_at=None):
        self.fail_at = fail_at
        self.reset()
    def reset(self, scene_id=None):
        self._placed = {}
    def apply(self, update):
        if update.step == self.fail_at:
            raise RuntimeError("exploded on step %d" % update.step)
        return self._keep([PlacedObject(o.id, o.cls, o.box, None) for o in update.new_objects])

def make(*, category, checkpoint_dir):          # takes two of the three keyword arguments
    SEEN["kwargs"] = {"category": category, "checkpoint_dir": checkpoint_dir}
    return Echo()

def make_any(**kwargs):
    SEEN["kwargs"] = sorted(kwargs)
    return Echo()

def make_failing(**kwargs):
    return Echo(fail_at=1)

def not_a_generator(**kwargs):
    return object()

def raising_factory(**kwargs):
    raise OSError("weights file missing")

CONSTANT = 3
'''


@pytest.fixture
def plugin_module(tmp_path, monkeypatch):
    (tmp_path / "byo_echo_plugin.py").write_text(PLUGIN_SRC)
    (tmp_path / "byo_broken_plugin.py").write_text("import numpy\nraise ImportError('needs cupy')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    yield tmp_path
    for m in ("byo_echo_plugin", "byo_broken_plugin"):
        sys.modules.pop(m, None)


def test_module_factory_gets_only_the_keywords_it_accepts(plugin_module):
    import byo_echo_plugin as p
    gen = build_plugin("byo_echo_plugin:make", assets="DB", checkpoint_dir="ck", category="bedroom")
    assert isinstance(gen, Generator) and p.SEEN["kwargs"] == {"category": "bedroom", "checkpoint_dir": "ck"}
    build_plugin("byo_echo_plugin:make_any", assets=None, checkpoint_dir="ck", category="all")
    assert p.SEEN["kwargs"] == ["assets", "category", "checkpoint_dir"]


@pytest.mark.parametrize("spec, match", [
    ("byo_broken_plugin:make", r"method 'byo_broken_plugin:make': cannot import module 'byo_broken_plugin' "
                               r"\(ImportError: needs cupy\)"),
    ("byo_echo_plugin:nope", r"module 'byo_echo_plugin' has no attribute 'nope'"),
    ("byo_echo_plugin:CONSTANT", r"'byo_echo_plugin:CONSTANT' is a int, not a callable factory"),
    ("byo_echo_plugin:not_a_generator", r"returned a object, not a Generator \(no callable reset, apply, scene"),
    ("byo_echo_plugin:raising_factory", r"its factory raised OSError: weights file missing"),
    ("no_such_module_xyz:make", r"cannot import module 'no_such_module_xyz' \(ModuleNotFoundError"),
    (":make", r"expected 'module:factory', got ':make'"),
    ("snap_heuristic_not_installed", r"unknown method 'snap_heuristic_not_installed'; expected one of: "
                                     r"incremental3d, .*passthrough \(or module:factory"),
])
def test_bad_plugins_are_named(plugin_module, spec, match):
    with pytest.raises(PluginError, match=match):
        build_plugin(spec, assets=None, checkpoint_dir="ck", category="all")


def test_check_method_accepts_built_ins_and_fails_early_on_bad_specs(plugin_module):
    check_method("passthrough")
    check_method("byo_echo_plugin:make")
    with pytest.raises(PluginError, match="needs cupy"):
        check_method("byo_broken_plugin:x")


def _session():
    from teleop_sim.evaluate import Arrival, SessionData
    from inc3d.graph import Scene
    objs = [SceneObject(12, "dining_table", Box([2.0, 1.5, 0.375], [1.6, 0.9, 0.75], 0.0), None, "dining_table-3"),
            SceneObject(3, "dining_chair", Box([2.0, 0.8, 0.45], [0.5, 0.5, 0.9], 1.5), None, "dining_chair-4"),
            SceneObject(7, "dining_chair", Box([2.0, 2.2, 0.45], [0.5, 0.5, 0.9], -1.5), None, "dining_chair-3")]
    gt = Scene("room-p", "diningroom", objs, [Relation(3, 4, 12)], [0, 0, 4, 3])
    ups = [IncrementalUpdate("room-p", 0, objs[:2], [Relation(3, 4, 12)]), IncrementalUpdate("room-p", 1, objs[2:], [])]
    arr = [Arrival(u, i * 10_000_000, i * 10_000_000 + 5_000_000, i, 200) for i, u in enumerate(ups)]
    return SessionData("sess-p", gt, arr, {"category": "diningroom", "link": "ideal"}, sent=2)


def test_plugin_raising_in_apply_fails_its_units_only_and_names_it(plugin_module, tmp_path):
    adir = str(tiny_assets().save(tmp_path / "assets"))
    res = run_sweep(SweepConfig([_session()], ["byo_echo_plugin:make_failing", "byo_echo_plugin:make"],
                                tmp_path / "res", workers=0, eval=EvalConfig(n_points=20), assets_dir=adir))
    assert list(res.failed) == ["sess-p__byo_echo_plugin_make_failing__none__realtime"]
    assert "method 'byo_echo_plugin:make_failing' failed on sess-p: RuntimeError: exploded on step 1" in \
        next(iter(res.failed.values()))
    s = read_results(tmp_path / "res")["sessions"]
    assert list(s["method"]) == ["byo_echo_plugin:make"] and s["e_pos_cm"].iloc[0] == 0.0 and s["n_missing"].iloc[0] == 0


def test_cli_refuses_a_bad_plugin_before_reading_logs(plugin_module, tmp_path, capsys):
    from teleop_sim.cli import main
    rc = main(["evaluate", str(tmp_path / "absent.mcap"), "--methods", "passthrough,byo_broken_plugin:make",
               "--out", str(tmp_path / "r"), "--workers", "0"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "cannot import module 'byo_broken_plugin'" in err[0]
    assert not (tmp_path / "r").exists()


# -- the example package ---------------------------------------------------------------------------
@pytest.fixture
def snap(monkeypatch):
    monkeypatch.syspath_prepend(str(EXAMPLES / "snap_heuristic"))
    import snap_heuristic
    yield snap_heuristic
    sys.modules.pop("snap_heuristic", None)


def test_snap_heuristic_snaps_to_support_or_floor_and_squares_yaw(snap):
    on = predicate_index("standing on")
    assert snap.square_yaw(math.radians(44)) == 0.0 and snap.square_yaw(math.radians(46)) == pytest.approx(math.pi / 2)
    assert snap.square_yaw(math.radians(-100)) == pytest.approx(-math.pi / 2)
    assert snap.square_yaw(math.radians(179)) == pytest.approx(-math.pi)  # wrapped to [-pi, pi)
    gen = snap.make_generator(assets=tiny_assets(), checkpoint_dir="unused", category="all")
    gen.reset("r")
    # the lamp (id 8) stands on the table (id 21) sent in the same update, listed after it
    u0 = IncrementalUpdate("r", 0, [SceneObject(8, "pendant_lamp", Box([1, 1, 1.7], [0.4, 0.4, 0.5], 0.3)),
                                    SceneObject(21, "dining_table", Box([1, 1, 0.41], [1.6, 0.9, 0.74], 0.1)),
                                    SceneObject(5, "dining_chair", Box([2, 1, 0.5], [0.5, 0.5, 0.9], 1.2))],
                           [Relation(8, on, 21)])
    out = {p.id: p for p in gen.apply(u0)}
    assert [p.id for p in gen.apply(IncrementalUpdate("r", 1, [], []))] == []
    assert out[21].box.bottom == 0.0 and out[21].box.yaw == 0.0
    assert out[8].box.centre[2] == 1.7  # a pendant lamp keeps the height it was sent with
    assert out[5].box.bottom == pytest.approx(0.0) and out[5].box.yaw == pytest.approx(math.pi / 2)
    # a later object standing on an earlier one; x, y and size unchanged
    u1 = IncrementalUpdate("r", 2, [SceneObject(40, "dining_chair", Box([1.2, 0.9, 3.0], [0.3, 0.2, 0.25], -0.2))],
                           [Relation(40, on, 21)])
    p = gen.apply(u1)[0]
    assert p.box.bottom == pytest.approx(0.74) and list(p.box.centre[:2]) == [1.2, 0.9]
    assert list(p.box.size) == [0.3, 0.2, 0.25] and p.asset_id in {"dining_chair-3", "dining_chair-4"}
    assert sorted(gen.scene()) == [5, 8, 21, 40]


def test_example_package_installed_with_pip_and_evaluated_end_to_end(tmp_path, monkeypatch):
    """pip installs examples/snap_heuristic into a target dir; with that dir on the path (as a
    site directory), `teleop-sim evaluate --methods snap_heuristic` finds it by its entry point and
    `teleop-sim report` lists it (the command line in this process: one torch import, not three)."""
    pytest.importorskip("setuptools", reason="building the example offline (--no-build-isolation) needs setuptools")
    from teleop_sim.cli import main as cli
    src = tmp_path / "src"
    shutil.copytree(EXAMPLES / "snap_heuristic", src, ignore=shutil.ignore_patterns("build", "*.egg-info",
                                                                                    "__pycache__"))
    target = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation",
                    "--no-index", "--disable-pip-version-check", "-t", str(target), str(src)],
                   check=True, capture_output=True, timeout=120)
    assert (target / "inc3d_snap_heuristic-0.1.0.dist-info" / "entry_points.txt").read_text().split() == \
        ["[inc3d.methods]", "snap_heuristic", "=", "snap_heuristic:make_generator"]
    monkeypatch.syspath_prepend(str(target))
    monkeypatch.delitem(sys.modules, "snap_heuristic", raising=False)
    from inc3d.methods.plugins import installed_methods
    assert installed_methods() == {"snap_heuristic": "snap_heuristic:make_generator"}
    w = robot_log_writer()
    log = tmp_path / "logs" / "demo.mcap"
    log.parent.mkdir()
    w.write_robot_log(str(log), "demo", "diningroom", *w.demo_session(True))
    adir = tiny_assets().save(tmp_path / "assets")
    out = tmp_path / "res"
    assert cli(["evaluate", str(log.parent), "--methods", "snap_heuristic,passthrough", "--out", str(out),
                "--assets", str(adir), "--workers", "0", "--points", "50"]) == 0
    import snap_heuristic
    assert str(target) in snap_heuristic.__file__  # the installed copy, not the source tree
    s = read_results(out)["sessions"].set_index("method")
    assert sorted(s.index) == ["passthrough", "snap_heuristic"]
    assert s.loc["snap_heuristic", "n_updates"] == 3 and s.loc["snap_heuristic", "n_missing"] == 0
    # the demo robot's yaw errors are 0.04-0.1 rad; squared to the walls they vanish (chairs at +-90 deg)
    assert s.loc["snap_heuristic", "e_ang_deg"] == pytest.approx(0.0, abs=1e-9)
    assert s.loc["passthrough", "e_ang_deg"] > 2.0
    objs = pd.read_parquet(out / "objects.parquet")
    table = objs[(objs["method"] == "snap_heuristic") & (objs["object_id"] == 17)].iloc[0]
    assert table["pred_cz"] == pytest.approx(0.37)  # 0.74 m high table on the floor
    assert cli(["report", str(out), "--name", "byo", "--reports", str(tmp_path / "reports")]) == 0
    assert "snap_heuristic" in (tmp_path / "reports" / "byo" / "README.md").read_text()
