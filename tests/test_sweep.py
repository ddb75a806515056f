"""multiscale sweep: grid/design construction, hashing, real-engine runs on Dask, resume, failures, SIGKILL."""

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from multiscale import registry

from multiscale import sweep
from multiscale.errors import ParameterError

# a cheap cell: 8 particles across the gap, a short measured stage
FAST = {"duration": 0.3}
FAST_SET = {"resolution": 8}


def _cli(*args, timeout=240):
    env = {**os.environ, "PYTHONPATH": str(Path(sweep.__file__).resolve().parents[1])}
    return subprocess.run([sys.executable, "-m", "multiscale", *args], capture_output=True, text=True,
                          timeout=timeout, env=env)


def _sha(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


# ------------------------------------------------------------------ parsing
@pytest.mark.parametrize("spec", ["q1", "q1=", "=1,2", "q1=a,b", "q1=1,,2", "q1=1,1", "q1=-1,2", "q1=nan"])
def test_bad_vary_syntax_is_a_parameter_error(spec):
    with pytest.raises(ParameterError):
        sweep.parse_vary("sph", spec)


def test_aliases_and_unknown_names():
    assert sweep.parse_vary("sph", "U0=1e-3,2e-3") == ("wall_speed", [1e-3, 2e-3])
    assert sweep.parse_vary("sph", "d=0.5e-3")[0] == "gap"
    assert sweep.parse_vary("sph", "h=5e-5")[0] == "spacing"
    assert sweep.parse_vary("sph", "resolution=8,10") == ("resolution", [8, 10])
    assert sweep.parse_vary("dpd", "gamma=3,4.5")[0] == "gamma"
    with pytest.raises(ParameterError, match="unknown sweep parameter 'q2'"):
        sweep.parse_vary("sph", "q2=1")
    with pytest.raises(ParameterError, match="integer"):
        sweep.parse_vary("sph", "resolution=8.5")


def test_cli_bad_input_exits_2_and_writes_nothing(tmp_path):
    for args in (["--vary", "q1"], ["--vary", "zeta=1,2"], ["--vary", "q1=1", "--vary", "q1=2"],
                 ["--design", "control-variables", "--vary", "q1=1"], ["--vary", "h=1e-4", "--vary", "resolution=8"]):
        out = tmp_path / "never"
        proc = _cli("sweep", "sph", *args, "--out", str(out), "--workers", "0")
        assert proc.returncode == 2, (args, proc.stderr)
        assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr
        assert not out.exists()


# ------------------------------------------------------------------ points
def test_grid_is_cartesian_and_hashes_are_stable():
    pts = sweep.grid("sph", [("q1", [5.0, 10.0]), ("c0", [0.2, 0.4, 0.8])])
    assert len(pts) == 6 and len({p.key for p in pts}) == 6
    assert [(p.inputs["q1"], p.inputs["c0"]) for p in pts][:3] == [(5.0, 0.2), (5.0, 0.4), (5.0, 0.8)]
    # the same state point reached by another grid has the same hash; any change moves it
    again = sweep.grid("sph", [("c0", [0.4])], fixed={"q1": 5.0})[0]
    assert again.key == pts[1].key
    assert sweep.grid("sph", [("c0", [0.4])], fixed={"q1": 5.0, "seed": 2})[0].key != pts[1].key
    assert sweep.grid("sph", [("c0", [0.4])], fixed={"q1": 5.0}, run={"duration": 0.5})[0].key != pts[1].key
    # canonical JSON: key order does not matter, the package version is part of it
    assert json.loads(pts[0].canonical_json())["version"]


def test_encoded_parameter_points_carry_the_dimension_into_the_cell():
    """A point of encoded parameters (q1, c0 given, no viscosity) in 3D builds the 3D cell: it used to be
    refused ("dimension are not sph parameters"), so a 3D (q1, N) grid could not be swept."""
    from multiscale.sweep.run import _viscometer
    from multiscale.frameworks.sph import viscosity_model
    from multiscale import viscosity_model as vm

    cells = {}
    for dim in (2, 3):
        p = sweep.grid("sph", [("q1", [5.0])], fixed={"density": 900.0, "c0": 0.545, "dimension": dim,
                                                       "resolution": 8})[0]
        s = _viscometer(p, max_wall_time=None, workdir=None).setup
        cells[dim] = s
        assert s.info["dimension"] == dim
        # the expected viscosity is the dimension's own model at the given parameters
        assert s.nu_expected == pytest.approx(vm.predict(viscosity_model(dim), 5.0, 0.545, 1e-3 / 8), rel=1e-9)
    # the 3D cell is the 2D one extruded over its depth layers
    depth = cells[3].n_particles / cells[2].n_particles
    assert depth == round(depth) and depth >= 3
    # and the CLI can say it: --set dimension=3 (an int), --vary dimension=2,3
    assert sweep.parse_set("sph", "dimension=3") == ("dimension", 3)
    assert sweep.parse_vary("sph", "dimension=2,3") == ("dimension", [2, 3])


def test_control_variables_design_has_31_points_around_the_quick_cell():
    pts = sweep.control_variables("sph")
    assert len(pts) == 31 and len({p.key for p in pts}) == 31
    ref = pts[0].inputs
    assert ref == {**registry.get("sph").sweep.reference}
    assert (ref["q1"], ref["c0"], ref["spacing"], ref["gap"], ref["wall_speed"]) == (10.0, 0.2, 5e-5, 1e-3, 1e-3)
    axes = {p.tags["axis"] for p in pts[1:]}
    assert axes == {"wall_speed", "gap", "q1", "c0", "spacing"}
    for p in pts[1:]:
        changed = {k for k in ref if p.inputs[k] != ref[k]}
        assert changed == {p.tags["axis"]}
        assert p.inputs[p.tags["axis"]] == pytest.approx(ref[p.tags["axis"]] * p.tags["level"], rel=1e-12)
    # the reference point of the design is the reference point of a grid
    assert pts[0].key == sweep.grid("sph", [("q1", [10.0])])[0].key


# ------------------------------------------------------- real-engine sweeps
@pytest.fixture(scope="module")
def small_sweep(tmp_path_factory):
    """Three points on two Dask workers: two that run, one refused (4 particles across the gap)."""
    out = tmp_path_factory.mktemp("sweep")
    pts = sweep.grid("sph", [("resolution", [4, 8, 10])], run=FAST)
    summary = sweep.execute(pts, out, workers=2, log=None)
    return pts, out, summary


def test_sweep_runs_points_records_failures_and_rebuilds_the_table(small_sweep):
    pts, out, summary = small_sweep
    assert summary.n_points == 3 and summary.done == 2 and summary.skipped == 0 and summary.n_failed == 1
    t = sweep.load_table(out / "sweep.h5")["table"]
    assert list(t["hash"]) == [p.key for p in pts]
    assert list(t["status"]) == ["refused", "done", "done"]
    assert "particles across the gap" in t["reason"][0]
    for i in (1, 2):
        assert t["reason"][i] == ""
        # the viscosity emerges from q1 c0 h (~0.17 q1 c0 h in 2D): a generous physics check
        model = 0.17 * t["q1"][i] * t["c0"][i] * t["spacing"][i]
        assert 0.6 * model < t["nu_fit"][i] < 1.5 * model
        assert 0.6 * model < t["nu_half"][i] < 1.5 * model
        assert t["nu_fit_stderr"][i] > 0 and 0 < t["profile_rms"][i] < 0.2
        assert t["reynolds"][i] == pytest.approx(1e-3 * 1e-3 / t["nu_fit"][i], rel=1e-9)
        assert t["mach"][i] == pytest.approx(1e-3 / 0.2)
        assert t["wall_time"][i] > 0 and t["n_steps"][i] > 0
        assert json.loads(t["provenance"][i])["multiscale_version"]
    assert t["spacing"][1] == pytest.approx(1e-3 / 8) and t["spacing"][2] == pytest.approx(1e-4)
    assert (out / "sweep.png").stat().st_size > 10_000
    assert (out / "sweep.csv").read_text().count("\n") == 4
    # the point file holds the profiles behind the numbers
    with h5py.File(out / "points" / f"{pts[1].key}.h5", "r") as f:
        assert f["point"].attrs["status"] == "done"
        us = f["profiles/u_star"][()]
        assert us.shape[0] >= 20 and np.nanmax(us) > 0.5


def test_resume_runs_only_the_missing_point_and_keeps_the_others_bit_identical(small_sweep, tmp_path):
    pts, out, _ = small_sweep
    import shutil

    work = tmp_path / "copy"
    shutil.copytree(out, work)
    before = {p.key: _sha(work / "points" / f"{p.key}.h5") for p in pts}
    t0 = sweep.load_table(work)["table"]
    victim = pts[2].key
    (work / "points" / f"{victim}.h5").unlink()
    summary = sweep.execute(pts, work, workers=2, resume=True, log=None)
    assert [r["hash"] for r in summary.ran] == [victim]
    assert summary.skipped == 2 and summary.done == 1
    for p in pts[:2]:
        assert _sha(work / "points" / f"{p.key}.h5") == before[p.key]
    t1 = sweep.load_table(work)["table"]
    for col, v0 in t0.items():
        for i in (0, 1):
            a, b = v0[i], t1[col][i]
            assert (a == b) or (isinstance(a, float) and np.isnan(a) and np.isnan(b)), col
    # a truncated file is not complete: it is rerun
    (work / "points" / f"{pts[1].key}.h5").write_bytes(b"not hdf5")
    again = sweep.execute(pts, work, workers=0, resume=True, log=None)
    assert [r["hash"] for r in again.ran] == [pts[1].key]


def test_unstable_point_is_recorded_and_the_sweep_goes_on(tmp_path):
    # a forced time step 50x the planner's blows the fluid up: recorded as unstable, the other point runs
    pts = (sweep.grid("sph", [("q1", [10.0])], fixed={"resolution": 8}, run=FAST)
           + sweep.grid("sph", [("dt", [8e-4])], fixed={"resolution": 8}, run=FAST))
    summary = sweep.execute(pts, tmp_path, workers=0, log=None, plot=False)
    t = sweep.load_table(tmp_path)["table"]
    assert t["status"][0] == "done"
    assert t["status"][1] in ("unstable", "failed"), t["reason"][1]
    assert t["reason"][1]
    assert summary.n_failed == 1


def test_cli_sweep_prints_summary_and_exits_0_with_failed_points(tmp_path):
    # U0 = 1 m/s is Mach 5 in the oil encoding: a point only its own cell can refuse (recorded, the sweep goes on)
    args = ["sweep", "sph", "--vary", "U0=1e-3,1", "--set", "resolution=8", "--duration", "0.3", "--workers", "1",
            "--out", str(tmp_path), "--no-plot"]
    proc = _cli(*args)
    assert proc.returncode == 0, proc.stderr
    assert "1 done, 0 skipped by resume, 1 failed or refused" in proc.stdout
    assert "refused" in proc.stdout and "Mach number" in proc.stdout
    proc = _cli(*args, "--resume", "--json")
    s = json.loads(proc.stdout)
    assert s["skipped_resume"] == 2 and s["done"] == 0 and s["ran"] == []
    # the same sweep again without --resume: the earlier one is kept (exit 2, one line), --force replaces it
    again = _cli(*args)
    assert again.returncode == 2 and "--resume continues it" in again.stderr and len(again.stderr.splitlines()) == 1
    forced = _cli(*args, "--force", "--json")
    assert forced.returncode == 0 and json.loads(forced.stdout)["done"] == 1


def test_cli_a_value_the_schema_refuses_is_bad_input_before_any_point_runs(tmp_path):
    """resolution = 4 or dimension = 4 is refused by the framework's option schema for every point: exit 2 before
    the run (they were each point's 'refused' row, the sweep exiting 0); an --out that is a file is exit 2 too."""
    for bad, words in ((["--vary", "resolution=4,8"], "resolution must be"),
                       (["--vary", "q1=5,10", "--set", "dimension=4"], "dimension must be 2 or 3")):
        proc = _cli("sweep", "sph", *bad, "--out", str(tmp_path / "o"), "--workers", "0")
        assert proc.returncode == 2 and words in proc.stderr and len(proc.stderr.splitlines()) == 1, proc.stderr
        assert not (tmp_path / "o").exists()
    (tmp_path / "f").write_text("a user's file")
    proc = _cli("sweep", "sph", "--vary", "q1=5,10", "--out", str(tmp_path / "f"), "--workers", "0")
    assert proc.returncode == 2 and "not a directory" in proc.stderr and "unexpected" not in proc.stderr
    assert (tmp_path / "f").read_text() == "a user's file"


def test_sigkill_midway_then_resume(tmp_path):
    """SIGKILL on the CLI: the LocalCluster's workers die with it; --resume runs only the missing points."""
    import psutil

    args = ["sweep", "sph", "--vary", "q1=4,6,8,10", "--set", "resolution=8", "--duration", "0.3",
            "--workers", "2", "--out", str(tmp_path), "--no-plot"]
    env = {**os.environ, "PYTHONPATH": str(Path(sweep.__file__).resolve().parents[1])}
    proc = subprocess.Popen([sys.executable, "-m", "multiscale", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, env=env)
    points = tmp_path / "points"
    deadline = time.time() + 40
    while time.time() < deadline and not (points.exists() and any(points.glob("*.h5"))):
        time.sleep(0.2)
    children = psutil.Process(proc.pid).children(recursive=True)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    done_before = {p.name: _sha(p) for p in points.glob("*.h5")}
    assert 1 <= len(done_before) < 4
    gone, alive = psutil.wait_procs(children, timeout=15)
    assert not alive, f"worker processes survived the client: {alive}"
    rerun = _cli(*args, "--resume", "--json")
    assert rerun.returncode == 0, rerun.stderr
    s = json.loads(rerun.stdout)
    # points finished between our look and the kill are also skipped: count from the files
    assert s["skipped_resume"] + len(s["ran"]) == 4 and s["skipped_resume"] >= len(done_before)
    for name, digest in done_before.items():
        assert _sha(points / name) == digest
    t = sweep.load_table(tmp_path)["table"]
    assert list(t["status"]) == ["done"] * 4


def test_sweep_on_an_external_scheduler(tmp_path):
    """--scheduler ADDRESS: points run on someone else's cluster (here one started by the test)."""
    import logging

    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None,
                      silence_logs=logging.ERROR) as cluster:
        pts = sweep.grid("sph", [("q1", [10.0])], fixed={"resolution": 8}, run=FAST)
        s = sweep.execute(pts, tmp_path, scheduler=cluster.scheduler_address, log=None, plot=False)
        assert s.done == 1 and s.n_failed == 0
        # the cluster survives the sweep (it is not ours to close), and a second sweep reuses nothing by key
        s2 = sweep.execute(pts, tmp_path, scheduler=cluster.scheduler_address, log=None, plot=False, force=True)
        assert s2.done == 1 and len(cluster.scheduler.workers) == 1
    with pytest.raises(Exception):
        sweep.execute(pts, tmp_path / "x", scheduler="tcp://127.0.0.1:9", log=None)


def test_dry_run_lists_points_and_refusals_without_running(tmp_path):
    proc = _cli("sweep", "sph", "--vary", "U0=1,1e-3", "--out", str(tmp_path / "d"), "--dry-run", "--json")
    assert proc.returncode == 0, proc.stderr
    rows = json.loads(proc.stdout)
    assert [r["hash"] for r in rows] == [p.key for p in sweep.grid("sph", [("wall_speed", [1.0, 1e-3])])]
    assert rows[0]["plan"] == "refused" and "Mach number" in rows[0]["reason"]
    assert rows[1]["plan"].endswith(")") and rows[1]["on_disk"] is None
    assert not (tmp_path / "d").exists()
