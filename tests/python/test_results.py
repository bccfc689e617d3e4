"""slidewave-run end to end: a case file in, an HDF5 result read with h5py."""

import fcntl
import json
import shutil
import os
import resource
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

from slidewave import Result

SMALL_DAMBREAK = {
    "name": "small",
    "domain": {"lower": {"x": 0, "z": 0}, "upper": {"x": 0.4, "z": 0.3},
               "left": "WALL_FREE_SLIP", "right": "WALL_FREE_SLIP",
               "bottom": "WALL_FREE_SLIP", "top": "WALL_OPEN"},
    "materials": [{"name": "water", "density": 1000, "viscosity": 0.001}],
    "fluids": [{"rectangle": {"lower": {"x": 0, "z": 0}, "upper": {"x": 0.1, "z": 0.2}}}],
    "numerics": {"dx": 0.005, "duration": 0.2},
    "output": {"snapshot_interval": 0.05, "probe_interval": 0.01},
    "probes": {"gauges": [{"x": 0.05, "name": "back"}, {"x": 0.35}],
               "crests": [{"x": 0.3, "name": "weir"}]},
}


def write_case(tmp_path, case, name="case.json"):
    p = tmp_path / name
    p.write_text(json.dumps(case))
    return p


@pytest.fixture(scope="module")
def result_file(run_binary, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("run")
    case = write_case(tmp, SMALL_DAMBREAK)
    out = tmp / "small.h5"
    p = subprocess.run([run_binary, case, "--out", out, "--quiet"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr + p.stdout
    assert "small completed" in p.stdout
    return out


def test_layout_is_readable_with_h5py(result_file):
    with h5py.File(result_file, "r") as f:
        assert f.attrs["format"] == b"slidewave-result"
        assert json.loads(f.attrs["scenario_json"])["name"] == "small"
        t = f["series/time"][:]
        assert t[0] == 0.0 and np.all(np.diff(t) > 0)
        assert abs(t[-1] - 0.2) < 1e-12
        assert f["series/gauges"].shape == (len(t), 2)
        assert f["series/kinetic_energy"].shape == (len(t), 1)
        snaps = sorted(f["snapshots"])
        assert len(snaps) == 5  # t = 0, 0.05, 0.1, 0.15, 0.2
        first, last = f["snapshots"][snaps[0]], f["snapshots"][snaps[-1]]
        assert first["position"].shape == (800, 2)  # 20 x 40 particles
        # Mass is carried by the particles and never changes.
        assert np.array_equal(np.sort(first["mass"][:]), np.sort(last["mass"][:]))
        assert f["summary"].attrs["status"] == b"completed"
        assert (result_file.with_suffix(".xdmf")).exists()


def test_result_reader(result_file):
    with Result(result_file) as r:
        s0, s1 = r.snapshot(0), r.snapshot(-1)
        assert s0.time == 0.0 and abs(s1.time - 0.2) < 1e-12
        # The column collapses: the front advances and potential energy is released.
        assert r.front[-1] > r.front[0] + 0.1
        assert r.potential_energy[-1, 0] < r.potential_energy[0, 0]
        # Energy is not created: kinetic gain below potential loss.
        gain = r.kinetic_energy[-1, 0] - r.kinetic_energy[0, 0]
        loss = r.potential_energy[0, 0] - r.potential_energy[-1, 0]
        assert 0 < gain < loss
        # The elastic energy of the hydrostatic start is there, and with it
        # the budget still shows no energy made: kinetic and internal
        # gained at every sample under the potential released.
        assert r.internal_energy.shape == r.kinetic_energy.shape
        assert np.all(r.internal_energy >= 0) and r.internal_energy[0, 0] > 0
        total = r.kinetic_energy[:, 0] + r.internal_energy[:, 0] + r.potential_energy[:, 0]
        assert np.all(total[1:] < total[0])
        # Gauge near the back wall starts at the column height.
        assert abs(r.gauges[0, 0] - 0.2) < 0.005
        assert np.isnan(r.gauges[0, 1])  # x = 0.35 is dry at t = 0
        assert r.parameters["dx"] == 0.005


def test_a_result_written_before_the_internal_energy_reads_it_as_nan(result_file, tmp_path):
    old = tmp_path / "old.h5"
    shutil.copy(result_file, old)
    with h5py.File(old, "a") as f:
        del f["series/internal_energy"]
    with Result(old) as r:
        assert r.internal_energy.shape == r.kinetic_energy.shape
        assert np.all(np.isnan(r.internal_energy))
        # slidewave series: the column is there, empty (NaN) throughout.
        from slidewave.results import series_table
        names, table = series_table(r)
        assert np.all(np.isnan(table[:, names.index("internal_energy water J/m")]))
        assert not np.any(np.isnan(table[:, names.index("potential_energy water J/m")]))


@pytest.mark.parametrize("series, phrase", [
    ("reset_energy", "densities set outside eq. (8)"),  # since 2026-12-25, thirteenth session
    ("wall_work", "the boundaries' pressure"),  # since its fourteenth session
])
def test_a_result_written_before_an_energy_count_reads_it_as_nan(result_file, tmp_path, series,
                                                                  phrase):
    # Older files lack /series/<series>: they read NaN, their series column is
    # empty, and the energy budget is the one without it.
    from slidewave.results import _energy_lines, series_table

    with Result(result_file) as r:
        assert getattr(r, series).shape == r.kinetic_energy.shape
        assert np.all(np.isfinite(getattr(r, series)))
        line_new, = _energy_lines(r)
        counted = np.any(getattr(r, series))
    old = tmp_path / "old.h5"
    shutil.copy(result_file, old)
    with h5py.File(old, "a") as f:
        del f[f"series/{series}"]
    with Result(old) as r:
        assert np.all(np.isnan(getattr(r, series)))
        names, table = series_table(r)
        assert np.all(np.isnan(table[:, names.index(f"{series} water J/m")]))
        line_old, = _energy_lines(r)
    assert phrase not in line_old
    if not counted:  # the small dam break (mirror walls) has none of either: the same line
        assert line_old == line_new


def test_the_summary_gives_the_fluids_energy_budget(result_file, tmp_path):
    # What the potential energy released became: kinetic and internal at the
    # end, the rest gone; and the largest rise of the total between samples.
    from types import SimpleNamespace

    from slidewave.results import _energy_lines

    t = np.arange(4.0)
    def budget(pe, ke, ie, bodies=0):
        return _energy_lines(SimpleNamespace(
            time=t, kinetic_energy=np.array(ke)[:, None], potential_energy=np.array(pe)[:, None],
            internal_energy=np.array(ie)[:, None], removed=np.array([0, 0, 1, 2]),
            bodies=np.zeros((4, bodies, 9))))
    # Released 10 J/m; at the end 6 kinetic + 1 internal (0.5 at the start):
    # 3.5 J/m gone; the total 10.5, 9.5, 10.0, 7.0: a rise of 0.5 (5 %).
    line, = budget([10.0, 4.0, 2.0, 0.0], [0.0, 5.0, 7.0, 6.0], [0.5, 0.5, 1.0, 1.0])
    assert line == ("  energy: 10 J/m of potential energy released; at the end kinetic 6 and "
                    "internal 1 J/m (0.5 at the start); 3.5 J/m (35 %) dissipated or carried "
                    "out (2 particles removed); the total rose from one sample to the next by "
                    "at most 5 % of the release"), line
    line, = budget([10.0, 4.0, 2.0, 0.0], [0.0, 5.0, 6.0, 6.0], [0.5, 0.5, 1.0, 1.0])
    assert line.endswith("the total never rose from one sample to the next"), line
    assert budget([10.0, 4.0, 2.0, 0.0], [0.0, 5.0, 6.0, 6.0], [np.nan] * 4) == []  # an old file
    assert budget([0.0, 1.0, 2.0, 3.0], [0.0] * 4, [0.5] * 4) == []  # nothing fell
    # The first case's rise of 0.5 J/m, put in by densities set outside
    # eq. (8) (their count, reset_energy), or by the boundaries' pressure
    # (wall_work): out of the total (10.5, 9.5, 9.5, 6.5 J/m less it), it
    # rises no more; 4 J/m dissipated.
    for series, by in [("reset_energy", "densities set outside eq. (8) (pressure floor, spray, "
                                        "lone particles)"),
                       ("wall_work", "the boundaries' pressure (wall and body particles)")]:
        line, = _energy_lines(SimpleNamespace(
            time=t, kinetic_energy=np.array([0.0, 5.0, 7.0, 6.0])[:, None],
            potential_energy=np.array([10.0, 4.0, 2.0, 0.0])[:, None],
            internal_energy=np.array([0.5, 0.5, 1.0, 1.0])[:, None],
            removed=np.array([0, 0, 1, 2]), bodies=np.zeros((4, 0, 9)),
            **{series: np.array([0.0, 0.0, 0.5, 0.5])[:, None]}))
        assert (f"internal 1 J/m (0.5 at the start); 0.5 J/m (5 %) put in by {by}; 4 J/m (40 %) "
                "dissipated or carried out") in line, line
        assert line.endswith("the total never rose from one sample to the next"), line
    # The 2 particles removed took 2 J/m of kinetic and internal energy with
    # them (removed_energy) and had 1 J/m of potential energy where they
    # left (removed_potential_energy): the release is 10 - (0 + 1) = 9 J/m,
    # the total 10.5, 9.5, 10.0, 10.0 J/m, and 0.5 J/m are dissipated.
    line, = _energy_lines(SimpleNamespace(
        time=t, kinetic_energy=np.array([0.0, 5.0, 7.0, 6.0])[:, None],
        potential_energy=np.array([10.0, 4.0, 2.0, 0.0])[:, None],
        internal_energy=np.array([0.5, 0.5, 1.0, 1.0])[:, None],
        removed_energy=np.array([0.0, 0.0, 0.0, 2.0])[:, None],
        removed_potential_energy=np.array([0.0, 0.0, 0.0, 1.0])[:, None],
        removed=np.array([0, 0, 1, 2]), bodies=np.zeros((4, 0, 9))))
    assert line.startswith("  energy: 9 J/m of potential energy released;"), line
    assert ("internal 1 J/m (0.5 at the start); 2 J/m (22.2 %) carried out by the 2 particles "
            "removed; 0.5 J/m (5.56 %) dissipated; the total rose from one sample to the next "
            "by at most 5.6 % of the release") in line, line
    # The small dam break's own line, from its series.
    with Result(result_file) as r:
        line, = _energy_lines(r)
        released = r.potential_energy[0, 0] - r.potential_energy[-1, 0]
        assert line.startswith(f"  energy: {released:.4g} J/m of potential energy released"), line


def test_the_energy_budget_counts_the_bodies_and_their_contact_work():
    # A body of 2 kg/m falls 1 m (gravity 10 here: 20 J/m) and raises the
    # water by 1 J/m; its contacts take 17 J/m (friction, the impact), the
    # water 2 J/m: total - work 30.5, 28.5, 28.5, 28.5.
    from types import SimpleNamespace

    from slidewave.results import _energy_lines

    def budget(body_ke, work, mass=(2.0,)):
        bodies = np.zeros((4, 1, 9))
        bodies[:, 0, 1] = [1.0, 0.5, 0.0, 0.0]  # z of its centre
        return _energy_lines(SimpleNamespace(
            time=np.arange(4.0), kinetic_energy=np.array([[0.0], [3.0], [2.0], [0.0]]),
            potential_energy=np.array([[10.0], [10.0], [11.0], [11.0]]),
            internal_energy=np.full((4, 1), 0.5), removed=np.array([0, 0, 1, 2]),
            bodies=bodies, body_kinetic_energy=np.array(body_ke, dtype=float)[:, None],
            body_contact_work=np.array(work, dtype=float)[:, None],
            parameters={"body_mass": np.array(mass)},
            scenario={"numerics": {"gravity": {"z": -10.0}}}))
    line, = budget([0.0, 5.0, 0.0, 0.0], [0.0, 0.0, -15.0, -17.0])
    assert line == ("  energy: 19 J/m of potential energy released; at the end kinetic 0 and "
                    "internal 0.5 J/m (0.5 at the start); 17 J/m (89.5 %) taken by the bodies' "
                    "contacts; 2 J/m (10.5 %) dissipated or carried out (2 particles removed); "
                    "the total never rose from one sample to the next"), line
    # Thrown in with 4 J/m: the shares are of the 23 J/m put in.
    line, = budget([4.0, 5.0, 0.0, 0.0], [0.0, 0.0, -15.0, -17.0])
    assert ("19 J/m of potential energy released and 4 J/m of kinetic energy at the start; "
            "at the end kinetic 0") in line, line
    assert "17 J/m (73.9 %) taken by the bodies' contacts; 6 J/m (26.1 %) dissipated" in line, line
    # Contacts said to take more than the body lost: the total less their
    # work rises (31.5 at the end, 3 J/m over 28.5: 16 % of the release).
    line, = budget([0.0, 5.0, 0.0, 0.0], [0.0, 0.0, -15.0, -20.0])
    assert line.endswith("the total rose from one sample to the next by at most 16 % of the "
                         "release"), line
    # A file with bodies from before the contact work (NaN), or without masses: no line.
    assert budget([0.0, 5.0, 0.0, 0.0], [np.nan] * 4) == []
    assert budget([0.0, 5.0, 0.0, 0.0], [0.0, 0.0, -15.0, -17.0], mass=()) == []


def test_summary_command(result_file, capsys):
    from slidewave.results import main

    assert main([str(result_file), "--martin-moyce", "0.1"]) == 0
    out = capsys.readouterr().out
    # The front against Martin & Moyce, and against Koshizuka & Oka's MPS
    # where it has points (T <= 2.943): its Z interpolated, at T = 0.832
    # between (0.778, 1.351) and (0.958, 1.512).
    rows = [line.split() for line in out.splitlines() if line.startswith("   0.832")]
    assert len(rows) == 1 and len(rows[0]) == 6, out
    assert rows[0][4] == f"{1.351 + (0.832 - 0.778) / (0.958 - 0.778) * (1.512 - 1.351):.3f}"
    # Probes by their names; an unnamed one by kind and index.
    assert "back (gauge at x = 0.05 m): max elevation 0.2" in out
    assert "gauge1 (gauge at x = 0.35 m): max elevation" in out
    assert "overtopping past weir: " in out
    with h5py.File(result_file, "r") as f:
        assert f["parameters"].attrs["gauge_names"] == b"back,gauge1"
        assert f["parameters"].attrs["crest_names"] == b"weir"


def test_bad_case_names_the_field(run_binary, tmp_path):
    bad = json.loads(json.dumps(SMALL_DAMBREAK))
    bad["numerics"]["dx"] = -0.01
    bad["fluids"][0]["rectangle"]["upper"]["x"] = 2.0
    p = subprocess.run([run_binary, write_case(tmp_path, bad), "--out", tmp_path / "x.h5"],
                       capture_output=True, text=True)
    assert p.returncode == 2
    assert "numerics.dx" in p.stderr and "(0, 1000]" in p.stderr
    assert "fluids[0].rectangle" in p.stderr
    assert not (tmp_path / "x.h5").exists()


def test_an_unwritable_result_path_is_refused_before_the_run(run_binary, tmp_path):
    case = write_case(tmp_path, SMALL_DAMBREAK)
    for out, says in [(tmp_path / "missing" / "x.h5", "does not exist"),
                      (tmp_path, "is a directory")]:
        p = subprocess.run([run_binary, case, "--out", out, "--quiet"],
                           capture_output=True, text=True)
        assert p.returncode == 2, p.stderr
        assert p.stderr.startswith("slidewave-run: --out:") and says in p.stderr, p.stderr


def test_a_full_disk_stops_the_run_and_resume_reaches_the_same_end(run_binary, tmp_path):
    # A full disk for the run alone: it may not write a file over 1.5 MiB
    # (RLIMIT_FSIZE; SIGXFSZ ignored, so writes fail instead of killing it).
    case_json = json.loads(json.dumps(SMALL_DAMBREAK))
    case_json["output"] = {"snapshot_interval": 0.002, "probe_interval": 0.01,
                           "checkpoint_interval": 0.02}  # 56 KB snapshots
    case = write_case(tmp_path, case_json)
    whole = tmp_path / "whole.h5"
    p = subprocess.run([run_binary, case, "--out", whole, "--quiet"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr

    def full_disk():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (1536 * 1024, resource.RLIM_INFINITY))

    out = tmp_path / "full.h5"
    p = subprocess.run([run_binary, case, "--out", out, "--quiet"], capture_output=True,
                       text=True, preexec_fn=full_disk)
    assert p.returncode == 75, p.stderr  # EX_TEMPFAIL: not failed, to be resumed
    assert "no room for" in p.stderr and "continue with --resume" in p.stderr, p.stderr
    assert out.stat().st_size <= 1536 * 1024
    p = subprocess.run([run_binary, case, "--out", out, "--quiet", "--resume"],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    with Result(out) as a, Result(whole) as b:
        assert len(a.time) == len(b.time) and a.snapshot_count == b.snapshot_count
        sa, sb = a.snapshot(-1), b.snapshot(-1)
        ia, ib = np.argsort(sa.id), np.argsort(sb.id)
        assert np.array_equal(sa.position[ia], sb.position[ib])


def test_interrupt_then_resume_reaches_the_same_end(run_binary, tmp_path):
    # Long enough (several seconds of wall time) that the interrupt lands mid-run.
    long_case = json.loads(json.dumps(SMALL_DAMBREAK))
    long_case["numerics"]["duration"] = 1.0
    case = write_case(tmp_path, long_case)
    whole = tmp_path / "whole.h5"
    p = subprocess.run([run_binary, case, "--out", whole, "--quiet"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    out = tmp_path / "resumed.h5"
    proc = subprocess.Popen([run_binary, case, "--out", out, "--quiet", "--threads", "1"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    assert "--resume" in stderr
    # Another case cannot continue this run's checkpoint (it silently did: the
    # old particles went on under the new dx); the file is left as it was.
    other = json.loads(json.dumps(long_case))
    other["numerics"]["dx"] *= 2
    before = out.read_bytes()
    p = subprocess.run([run_binary, write_case(tmp_path, other, "other.json"), "--out", out, "--quiet",
                        "--resume"], capture_output=True, text=True)
    assert p.returncode == 2, p.stderr
    assert "is not the case" in p.stderr and "numerics.dx" in p.stderr, p.stderr
    assert out.read_bytes() == before
    # The same case written out otherwise, with another description, does.
    same = json.loads(json.dumps(long_case))
    same["description"] = "the same run, described anew"
    relaid = tmp_path / "relaid.json"
    relaid.write_text(json.dumps(same, indent=7, sort_keys=True))
    p = subprocess.run([run_binary, relaid, "--out", out, "--quiet", "--resume"],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    with Result(out) as a, Result(whole) as b:
        assert len(a.time) == len(b.time)
        assert a.snapshot_count == b.snapshot_count
        sa, sb = a.snapshot(-1), b.snapshot(-1)
        ia, ib = np.argsort(sa.id), np.argsort(sb.id)
        # Same physics whatever the thread count and the interruption: the
        # solver sums in a fixed order, so the states agree bit for bit.
        assert np.array_equal(sa.position[ia], sb.position[ib])


def test_a_result_records_the_options_its_run_used_and_an_extension_keeps_them(
        run_binary, tmp_path):
    # The result records the scenario with every numerics option the case left
    # out written out as this build's default. A run whose record says
    # alpha 0.3 (as one of a build with that default would), extended with a
    # case file that leaves alpha out, runs on at 0.3, not at this build's 0.2:
    # its steps equal those of a run straight to the end at 0.3 (within the
    # one step the first run's cut end adds); at 0.2 it would take 1.5 times
    # as many after 0.05 s (measured: 325 steps to 0.05 s, 667 to 0.1 s; at 0.2, 513 after
    # 0.05 s, 838 in all).
    case = json.loads(json.dumps(SMALL_DAMBREAK))
    case["numerics"].update(duration=0.05, alpha=0.3)
    first = write_case(tmp_path, case, "first.json")
    case["numerics"]["duration"] = 0.1
    straight_case = write_case(tmp_path, case, "straight.json")
    del case["numerics"]["alpha"]
    longer = write_case(tmp_path, case, "longer.json")
    out, straight = tmp_path / "run.h5", tmp_path / "straight.h5"
    for c, o in ((first, out), (straight_case, straight)):
        p = subprocess.run([run_binary, c, "--out", o, "--quiet"], capture_output=True, text=True)
        assert p.returncode == 0, p.stderr
    with Result(out) as a:
        n = a.scenario["numerics"]
        assert n["alpha"] == 0.3 and n["h_over_dx"] == 1.5 and n["delta"] == 0.1, n
        assert n["lone_particles_take_ambient_pressure"] is True, n
        assert n["density_diffusion"] == "DIFFUSION_FOURTAKAS", n
        assert "implicit_viscosity" not in n, n  # left out: "where it pays", not a default
        steps_first = a.summary["steps"]
    p = subprocess.run([run_binary, longer, "--out", out, "--quiet", "--extend"],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    with Result(out) as a, Result(straight) as b:
        assert a.scenario["numerics"]["alpha"] == 0.3
        assert a.scenario["numerics"]["duration"] == 0.1
        assert abs(a.summary["steps"] - b.summary["steps"]) <= 1, (a.summary, b.summary)
        assert b.summary["steps"] - steps_first > 150, (steps_first, b.summary["steps"])
    # Set otherwise in the case, the option is a difference, named.
    case["numerics"].update(alpha=0.2, duration=0.2)
    p = subprocess.run([run_binary, write_case(tmp_path, case, "other.json"), "--out", out,
                        "--quiet", "--extend"], capture_output=True, text=True)
    assert p.returncode == 2 and "numerics.alpha" in p.stderr, p.stderr


def test_a_result_records_the_build_that_started_it_and_those_that_ran_it_on(
        run_binary, tmp_path):
    p = subprocess.run([run_binary, "--version"], capture_output=True, text=True)
    assert p.returncode == 0 and p.stdout.startswith("slidewave-run 0."), p.stdout
    build = p.stdout.split()[1]
    case = json.loads(json.dumps(SMALL_DAMBREAK))
    case["numerics"]["duration"] = 0.02
    out = tmp_path / "run.h5"
    p = subprocess.run([run_binary, write_case(tmp_path, case), "--out", out, "--quiet"],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    with h5py.File(out, "r") as f:
        assert f.attrs["slidewave_build"].decode() == build
        assert "continued_by_builds" not in f.attrs
    # Extended by the same build: nothing to say. Then as if another build had
    # started it: the continuation says so, and records this build, once.
    for k, duration in enumerate((0.03, 0.04, 0.05)):
        if k == 1:
            with h5py.File(out, "r+") as f:
                f.attrs["slidewave_build"] = np.bytes_("0.0.1+g0123456789ab")
        case["numerics"]["duration"] = duration
        p = subprocess.run([run_binary, write_case(tmp_path, case), "--out", out, "--quiet",
                            "--extend"], capture_output=True, text=True)
        assert p.returncode == 0, p.stderr
        assert ("was started by build 0.0.1+g0123456789ab" in p.stderr) == (k >= 1), p.stderr
        with h5py.File(out, "r") as f:
            got = f.attrs.get("continued_by_builds")
            assert (got.decode() if got is not None else None) == (build if k >= 1 else None)
    with Result(out) as r:
        assert r.build == "0.0.1+g0123456789ab" and r.continued_by_builds == [build]
    p = subprocess.run([sys.executable, "-m", "slidewave", "summary", str(out)],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert f"written by build 0.0.1+g0123456789ab, run on by {build}" in p.stdout, p.stdout
    # A result from before builds were recorded: the note says what the options are.
    with h5py.File(out, "r+") as f:
        del f.attrs["slidewave_build"]
    case["numerics"]["duration"] = 0.06
    p = subprocess.run([run_binary, write_case(tmp_path, case), "--out", out, "--quiet",
                        "--extend"], capture_output=True, text=True)
    assert p.returncode == 0 and "from before 2026-12-23" in p.stderr, p.stderr


def test_extend_runs_a_finished_result_on_to_a_longer_duration(run_binary, tmp_path):
    # A run to 0.05 s, extended to 0.12 s, against a run straight to 0.12 s
    # (before the front reaches the far wall, so that nothing chaotic splits
    # them). They differ by one step: the first run's last step was cut to
    # land on 0.05 s. Measured: particles 0.004 dx apart at most, the front
    # 5e-4 dx; a lost, repeated or restarted step moves them v dt ~ 0.04 dx.
    case = json.loads(json.dumps(SMALL_DAMBREAK))
    del case["output"]["probe_interval"]  # default: the duration / 200
    case["numerics"]["duration"] = 0.05
    short = write_case(tmp_path, case, "short.json")
    case["numerics"]["duration"] = 0.12
    longer = write_case(tmp_path, case, "longer.json")
    out, straight = tmp_path / "extended.h5", tmp_path / "straight.h5"
    for c, o in ((short, out), (longer, straight)):
        p = subprocess.run([run_binary, c, "--out", o, "--quiet"], capture_output=True, text=True)
        assert p.returncode == 0, p.stderr
    # --resume does not take a longer case, but says what does.
    before = out.read_bytes()
    p = subprocess.run([run_binary, longer, "--out", out, "--quiet", "--resume"],
                       capture_output=True, text=True)
    assert p.returncode == 2 and "use --extend" in p.stderr, p.stderr
    # Nor does --extend take another case, or one no longer; the file stays.
    for bad, said in ((dict(case, numerics=dict(case["numerics"], dx=0.01)), "numerics.dx"),
                      (dict(case, numerics=dict(case["numerics"], duration=0.05)),
                       "must be longer than the run's 0.05 s")):
        p = subprocess.run([run_binary, write_case(tmp_path, bad, "bad.json"), "--out", out,
                            "--quiet", "--extend"], capture_output=True, text=True)
        assert p.returncode == 2 and said in p.stderr, p.stderr
        assert out.read_bytes() == before
    # The extension dies halfway through its checkpoint at the end (as under
    # kill -9): the file no longer says "completed" (it did, at 0.05 s, over
    # samples to 0.12 s), and it holds the longer case, so --resume takes it.
    p = subprocess.run([run_binary, longer, "--out", out, "--quiet", "--extend"],
                       capture_output=True, text=True,
                       env=dict(os.environ, SLIDEWAVE_FAILPOINT="checkpoint:1"))
    assert p.returncode == 86, p.stderr
    assert "extending" in p.stderr and "to 0.12 s" in p.stderr, p.stderr
    with Result(out) as a:
        assert a.summary == {}
    p = subprocess.run([run_binary, longer, "--out", out, "--quiet", "--resume"],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    with Result(out) as a, Result(straight) as b:
        assert a.summary["status"] == "completed" and a.summary["time"] == 0.12
        assert abs(a.summary["steps"] - b.summary["steps"]) <= 1
        assert a.scenario["numerics"]["duration"] == 0.12  # what a later --resume compares
        assert a.parameters["t_end"] == 0.12
        # One series from 0 to the end, at the first run's spacing (0.05 / 200)
        # all through: samples at the first step at or after each multiple.
        t = a.time
        assert t[0] == 0.0 and t[-1] == 0.12
        gaps = np.diff(t)
        dt_max = a.summary["dt_max"]
        assert gaps.min() > 0.00025 - dt_max and gaps[:-1].max() < 0.00025 + dt_max, gaps
        assert len(a.front) == len(t) and len(a.step) == len(t)
        assert np.all(np.diff(a.step) > 0)
        # Snapshots 0, 0.05 (the first run's end), 0.10 and the end.
        assert a.snapshot_count == b.snapshot_count == 4
        assert [round(a.snapshot(i).time, 3) for i in range(4)] == [0.0, 0.05, 0.1, 0.12]
        sa, sb = a.snapshot(-1), b.snapshot(-1)
        ia, ib = np.argsort(sa.id), np.argsort(sb.id)
        assert np.array_equal(sa.id[ia], sb.id[ib])
        dx = case["numerics"]["dx"]
        gap = np.linalg.norm(sa.position[ia] - sb.position[ib], axis=1).max()
        assert gap < 0.02 * dx, gap / dx
        assert abs(a.front[-1] - b.front[-1]) < 0.005 * dx
        # The straight run samples at 0.12 / 200: the same front at 0.1 s.
        fa, fb = np.interp(0.1, t, a.front), np.interp(0.1, b.time, b.front)
        assert abs(fa - fb) < 0.05 * dx


def test_a_run_onto_a_result_another_program_holds_leaves_it_alone(run_binary, tmp_path):
    # A second run with the same --out emptied the file of the run writing it
    # (HDF5's create truncated before it took the lock). The held file stands
    # for that run, or for a reader such as h5py or ParaView.
    case = write_case(tmp_path, SMALL_DAMBREAK)
    out = tmp_path / "held.h5"
    p = subprocess.run([run_binary, case, "--out", out, "--quiet"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    before = out.read_bytes()
    with open(out, "rb") as f:
        fcntl.flock(f, fcntl.LOCK_SH | fcntl.LOCK_NB)
        for extra in ([], ["--resume"], ["--extend"]):
            p = subprocess.run([run_binary, case, "--out", out, "--quiet", *extra],
                               capture_output=True, text=True)
            assert p.returncode == 2, p.stderr
            assert "is open in another program" in p.stderr
            assert out.read_bytes() == before
    p = subprocess.run([run_binary, case, "--out", out, "--quiet"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr  # let go: written anew


def test_a_run_does_not_overwrite_a_file_that_is_not_a_result(run_binary, tmp_path):
    # `--out case.json` replaced the case file with the HDF5 result.
    case = write_case(tmp_path, SMALL_DAMBREAK)
    text = case.read_text()
    p = subprocess.run([run_binary, case, "--out", case, "--quiet"], capture_output=True, text=True)
    assert p.returncode == 2, p.stderr
    assert "exists and is not an HDF5 file" in p.stderr
    assert case.read_text() == text
    empty = tmp_path / "empty.h5"
    empty.write_bytes(b"")  # an empty file, or an earlier result, may be replaced
    for _ in range(2):
        p = subprocess.run([run_binary, case, "--out", empty, "--quiet"], capture_output=True,
                           text=True)
        assert p.returncode == 0, p.stderr


def test_summary_says_since_when_a_material_has_been_at_rest():
    # The Pontesei deposit swings with the seiche between 1 and 10 % of its
    # peak energy; a reading of the last sample alone called it at rest.
    from types import SimpleNamespace

    from slidewave.results import _rest_lines
    t = np.linspace(0.0, 150.0, 1501)
    swing = 0.1 * np.exp(-t / 40.0) * (0.55 + 0.45 * np.cos(2 * np.pi * t / 14.0))
    slide = np.where(t < 9.0, t / 9.0, swing + 0.9 * np.exp(-(t - 9.0)))
    water = np.full_like(t, 5.0)
    def lines(n):
        r = SimpleNamespace(parameters={"materials": "water,slide"}, time=t[:n],
                            kinetic_energy=np.column_stack([water, slide])[:n])
        return _rest_lines(r)
    water_line, slide_line = lines(len(t))
    assert water_line.startswith("  kinetic energy of water: peak 5 J/m")
    assert "not at rest at the end (1e+02 % of the peak" in water_line, water_line
    first = t[np.nonzero(slide >= 0.01)[0][-1] + 1]
    assert f"below 1 % of it from t = {first:.4g} s to the end" in slide_line, slide_line
    assert "last tenth" not in slide_line and 60 < first < 140
    # Cut at a trough shortly after the slide first dips below 1 %: told as
    # the run's last tenth, not as rest.
    dip = int(np.nonzero((slide < 0.009) & (t > 9.0))[0][0])
    assert t[dip] > 15  # a trough of the swing, long after the peak
    cut = lines(dip + 1)[1]
    assert "only the run's last tenth" in cut and "--extend" in cut, cut
    # One material: nothing to add (the front and energies say it).
    r = SimpleNamespace(parameters={"materials": "water"}, time=t,
                        kinetic_energy=water[:, None])
    assert _rest_lines(r) == []


def test_the_summary_says_whether_the_bulk_fills_the_area_its_volumes_say(result_file, capsys):
    # The volume line: per material, the median Shepard sum at the last
    # snapshot over the particles with 3/4 of a full kernel of neighbours,
    # floor(0.75 pi (2h/dx)^2) = 21 at h = 1.5 dx: not the free surface or the
    # walls. The small dam
    # break collapses for 0.2 s at lab scale, where nothing clips the density:
    # the bulk stays within 1 % of the lattice's 1.005 (measured 1.005).
    from slidewave.results import _volume_lines, main

    assert main([str(result_file)]) == 0
    out = capsys.readouterr().out
    line = next(x for x in out.splitlines() if "volume at t = 0.2 s" in x)
    with Result(result_file) as r:
        sums, near = r._kernel_sums(r.snapshot_count - 1)
        s = r.snapshot(r.snapshot_count - 1)
        # The neighbour count is the brute-force one.
        pos = s.position
        d = np.hypot(*(pos[s.fluid][:, None, :] - pos[None, :, :]).transpose(2, 0, 1))
        assert np.array_equal(near, (d < 2.0 * float(r.parameters["h"])).sum(axis=1) - 1)
        bulk = near >= 21
        assert 50 < bulk.sum() < len(near)  # the surface and the walls are left out
        median = float(np.median(sums[bulk]))
        assert abs(median - 1.005) < 0.01
        assert f"median Shepard sum in the bulk {median:.3f} (water, {bulk.sum()})" in line
        assert _volume_lines(r) == [line]


def test_the_shepard_sum_is_the_brute_force_sum_and_one_on_the_starting_lattice(result_file):
    # Result.shepard(i): sum_j (m_j / rho_j) W(r_ij) over the snapshot's
    # particles within 2h of each fluid particle, by cells; against every pair.
    with Result(result_file) as r:
        h = float(r.parameters["h"])
        for i in (0, -1):
            s = r.snapshot(i)
            got = r.shepard(i)
            pos, vol = s.position, s.mass / s.density
            d = np.hypot(*(pos[s.fluid][:, None, :] - pos[None, :, :]).transpose(2, 0, 1))
            q = d / h
            w = 7.0 / (4.0 * np.pi * h * h) * np.clip(1.0 - 0.5 * q, 0.0, None) ** 4 * (2.0 * q + 1.0)
            w[q >= 2.0] = 0.0
            assert np.allclose(got, (w * vol[None, :]).sum(axis=1), rtol=1e-12, atol=0.0)
        # At t = 0, away from the box walls (their images are not in the
        # snapshot) and the free surface: the kernel's quadrature on the
        # lattice, within 1 % of 1.
        s = r.snapshot(0)
        x, z = s.position[s.fluid].T
        inner = (x > 2 * h) & (x < 0.1 - 2 * h) & (z > 2 * h) & (z < 0.2 - 2 * h)
        assert inner.sum() > 100
        assert np.all(np.abs(r.shepard(0)[inner] - 1.0) < 0.01)


def test_a_run_up_at_the_top_of_its_bank_is_said_to_be_capped_there():
    # The probe reads the top of the highest particle (dx/2 over its centre):
    # a run-up within half a spacing of the bank's top, or above it, is the
    # bank's, a lower bound of the wave's (slidewave status, run, summary).
    from slidewave.safety import over_the_top, over_the_top_text
    assert over_the_top(95.8682, 93.0, 2.0)  # Pontesei at 787 m: the 880 m rim
    assert over_the_top(92.1, 93.0, 2.0)  # half a spacing short of it
    assert not over_the_top(91.9, 93.0, 2.0)
    assert not over_the_top(79.2, 100.0, 2.0)  # 1e6 m3 at 780 m (the sweep): below the rim
    assert not over_the_top(float("-inf"), 93.0, 2.0)  # dry
    assert not over_the_top(95.0, None, 2.0)  # a bank whose top the scenario does not say
    assert "top of the bank (93 m above still water)" in over_the_top_text(93.0)


def test_paraview_reads_the_result_and_renders_its_last_snapshot(run_binary, tmp_path):
    # ParaView 5.11, as an analyst opens a result: Debian's pvpython (installed
    # by scripts/setup) under xvfb-run on a headless machine, XDMFReader on the
    # .xdmf written beside the HDF5 (tests/python/paraview_read.py). It sees
    # every snapshot at its time, as an unstructured grid of one vertex cell
    # per particle carrying every particle array, the positions those of the
    # HDF5 file to the bit; and it renders the last one (not a blank image).
    # Before 2026-12-23 (third session) this was checked by hand only
    # (docs/output-format.md).
    import shutil

    from matplotlib.image import imread

    pvpython, xvfb = shutil.which("pvpython"), shutil.which("xvfb-run")
    if not pvpython or not xvfb:
        pytest.fail("pvpython or xvfb-run is missing: run scripts/setup (it installs ParaView)")
    out = tmp_path / "run.h5"
    p = subprocess.run([run_binary, write_case(tmp_path, SMALL_DAMBREAK), "--out", out, "--quiet"],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    png = tmp_path / "last.png"
    helper = os.path.join(os.path.dirname(__file__), "paraview_read.py")
    pv = subprocess.run([xvfb, "-a", "-s", "-screen 0 1280x1024x24 -noreset", pvpython, helper,
                         str(tmp_path / "run.xdmf"), str(png)],
                        capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert pv.returncode == 0, pv.stdout[-2000:] + pv.stderr[-2000:]
    seen = json.loads(pv.stdout.strip().splitlines()[-1])
    with Result(out) as r:
        snaps = [r.snapshot(i) for i in range(r.snapshot_count)]
    assert len(snaps) == 5  # every 0.05 s of 0.2 s
    assert seen["times"] == [s.time for s in snaps]
    for s, v in zip(snaps, seen["steps"]):
        n = len(s.position)
        assert v["type"] == "vtkUnstructuredGrid" and v["points"] == n and v["cells"] == n
        assert v["arrays"] == {"velocity": 3, "density": 1, "pressure": 1, "mass": 1,
                               "material": 1, "kind": 1, "id": 1}
        assert v["position"] == [list(s.position[k]) for k in (0, n // 2, n - 1)]
        assert v["material"] == [int(s.material[k]) for k in (0, n // 2, n - 1)]
    assert seen["steps"][-1]["position"] != seen["steps"][0]["position"]  # the column fell
    image = imread(png)[..., :3]
    assert image.shape[:2] == (320, 480)
    background = image[0, 0]
    drawn = np.any(np.abs(image - background) > 0.05, axis=-1)
    assert 0.005 < drawn.mean() < 0.5, drawn.mean()  # the particles, and not only them


def test_slidewave_xdmf_rewrites_the_xdmf_of_a_renamed_result(result_file, tmp_path):
    # The XDMF file points into the HDF5 file by its name: a renamed result
    # gets a new one from `slidewave xdmf`, the text slidewave-run wrote (its
    # C++ writer) with the new name, byte for byte; anything but a slidewave
    # result is refused naming the file (exit 2), and no XDMF is left.
    import shutil

    renamed = tmp_path / "renamed.h5"
    shutil.copy(result_file, renamed)
    p = subprocess.run([sys.executable, "-m", "slidewave", "xdmf", str(renamed)],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert p.stdout.startswith(f"{tmp_path / 'renamed.xdmf'} (5 snapshots of {renamed})"), p.stdout
    written = result_file.with_suffix(".xdmf").read_text()
    name = result_file.name
    assert f">{name}:/snapshots/000004/id<" in written
    assert (tmp_path / "renamed.xdmf").read_text() == written.replace(f">{name}:/", ">renamed.h5:/")
    case = tmp_path / "case.json"
    case.write_text("{}")
    p = subprocess.run([sys.executable, "-m", "slidewave", "xdmf", str(case)],
                       capture_output=True, text=True)
    assert p.returncode == 2 and p.stderr.startswith(f"slidewave xdmf: {case}: "), p.stderr
    assert not (tmp_path / "case.xdmf").exists()


def test_slidewave_series_writes_the_probe_series_as_csv(result_file, tmp_path):
    # `slidewave series RESULT.h5 --out FILE.csv`: one row per probe sample,
    # the file's doubles to the bit (shortest round-trip text), the probes
    # under their names, a dry gauge as an empty cell; an --out that is not a
    # .csv is refused before anything is written (it would replace a case file).
    import csv

    out = tmp_path / "s.csv"
    p = subprocess.run([sys.executable, "-m", "slidewave", "series", str(result_file), "--out",
                        str(out)], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    rows = list(csv.reader(open(out)))
    assert rows[0] == ["time_s", "step", "dt_s", "front_m", "gauge back m", "gauge gauge1 m",
                       "overtopping weir m2/m", "kinetic_energy water J/m",
                       "potential_energy water J/m", "internal_energy water J/m",
                       "reset_energy water J/m", "wall_work water J/m", "removed_energy water J/m",
                       "removed_potential_energy water J/m", "removed"]
    with Result(result_file) as r:
        assert len(rows) == 1 + len(r.time)
        assert p.stdout.startswith(f"{out} ({len(r.time)} samples of {result_file})")
        want = [r.time, r.step, r.dt, r.front, r.gauges[:, 0], r.gauges[:, 1],
                r.overtopping[:, 0], r.kinetic_energy[:, 0], r.potential_energy[:, 0],
                r.internal_energy[:, 0], r.reset_energy[:, 0], r.wall_work[:, 0],
                r.removed_energy[:, 0],
                r.removed_potential_energy[:, 0], r.removed]
    for k, column in enumerate(want):
        got = np.array([float(row[k]) if row[k] else np.nan for row in rows[1:]])
        np.testing.assert_array_equal(got, np.asarray(column, dtype=float))
    assert all(row[1].isdigit() for row in rows[1:])  # the step as an integer
    # The far gauge is dry at the start (the column stands at x < 0.1 m): empty there.
    assert rows[1][5] == ""
    case = tmp_path / "case.json"
    case.write_text("{}")
    p = subprocess.run([sys.executable, "-m", "slidewave", "series", str(result_file), "--out",
                        str(case)], capture_output=True, text=True)
    assert p.returncode == 2 and "--out" in p.stderr and "must end in .csv" in p.stderr
    assert case.read_text() == "{}"


def test_slidewave_series_has_the_rigid_bodies_columns(tmp_path):
    # A result with a body: its path, speeds, kinetic energy and contact work,
    # under its name, before `removed`.
    from types import SimpleNamespace

    from slidewave.results import series_table

    n = 3
    bodies = np.arange(n * 9, dtype=float).reshape(n, 1, 9)
    r = SimpleNamespace(
        time=np.arange(n, dtype=float), step=np.arange(n), dt=np.ones(n), front=np.zeros(n),
        gauges=np.zeros((n, 0)), runup=np.zeros((n, 0)), overtopping=np.zeros((n, 0)),
        kinetic_energy=np.zeros((n, 1)), potential_energy=np.zeros((n, 1)),
        internal_energy=np.zeros((n, 1)), removed=np.zeros(n), bodies=bodies,
        body_kinetic_energy=np.array([[1.0], [2.0], [3.0]]),
        body_contact_work=np.array([[0.0], [-1.0], [-2.5]]),
        parameters={"materials": "water", "bodies": "slab"})
    names, table = series_table(r)
    cols = ["x m", "z m", "angle rad", "vx m/s", "vz m/s", "omega rad/s", "kinetic_energy J/m",
            "contact_work J/m"]
    assert names[-9:] == [f"body slab {c}" for c in cols] + ["removed"]
    np.testing.assert_array_equal(table[:, names.index("body slab vz m/s")], bodies[:, 0, 4])
    np.testing.assert_array_equal(table[:, names.index("body slab contact_work J/m")], [0, -1, -2.5])


def test_put_backs_say_how_many_particles_they_are():
    # One particle held at the terrain guard's plane counts at every step
    # (ground_returns) and once among the particles (since 2026-12-24).
    from slidewave.results import _by_particles

    assert _by_particles(4, 4949) == " (by 4 particles)"
    assert _by_particles(1, 30) == " (by 1 particle)"
    assert _by_particles(20, 20) == ""  # each once: nothing to add
    assert _by_particles(0, 155) == ""  # a result written before it was counted


def test_slidewave_envelope_reads_the_highest_water_at_any_x(run_binary, tmp_path):
    # The envelope (/envelope) of the Pontesei section scaled down 100 times:
    # per column of dx, the highest top of a water particle with neighbours
    # over the run. At x it agrees with what the probes placed there read: the
    # gauge's highest surface (a kernel fraction, not a particle's top) within
    # dx/2, and over the opposite bank at least the run-up's elevation where the
    # run-up was read. `--at X` reads it with the ground before the event and
    # the depth; --out writes every column; --plot a figure; before the slide
    # arrives the lake's columns stand at the filling level.
    import csv

    from test_client import TINY_RESERVOIR

    case = json.loads(json.dumps(TINY_RESERVOIR))
    case["probes"]["gauges"] = [{"name": "lake", "x": 3.2}, {"name": "shore", "x": 3.8}]
    out = tmp_path / "tiny.h5"
    p = subprocess.run([run_binary, write_case(tmp_path, case), "--out", out, "--quiet"],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr + p.stdout
    with Result(out) as r:
        e = r.envelope
        dx = 0.05
        assert e.dx == dx and e.material == "water" and e.since == 0.0
        assert np.allclose(np.diff(e.x), dx) and e.x[0] == pytest.approx(
            float(r.parameters["domain_lo"][0]) + dx / 2)
        for k, x in enumerate(np.atleast_1d(r.parameters["gauge_x"])):
            z, _ = e.at(float(x))
            assert abs(z - np.nanmax(r.gauges[:, k])) <= dx / 2, (x, z, np.nanmax(r.gauges[:, k]))
        reached = float(np.atleast_1d(r.parameters["still_water_level"])[0]) + r.runup[:, 0].max()
        bank = (e.x > 3.4) & (e.x < 5.6)
        assert np.nanmax(e.elevation[bank]) >= reached - 1e-9
        # Nowhere below the filling level where the lake was.
        lake = (e.x > 2.1) & (e.x < 4.1)  # the lake at 7.87 m: x = 1.99 to 4.24 m
        assert np.all(e.elevation[lake] >= 7.87 - dx / 2)
        ground = r.ground(e.x)
        top, x_top, t_top = e.highest()
        assert top == np.nanmax(e.elevation)
    p = subprocess.run([sys.executable, "-m", "slidewave", "envelope", str(out), "--at", "3.8",
                        "--at", "99", "--out", str(tmp_path / "e.csv"), "--plot",
                        str(tmp_path / "e.png"), "--json"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    j = json.loads(p.stdout)
    assert j["highest"] == {"elevation": top, "x": x_top, "time": t_top}
    at = j["at"][0]
    k = int(np.floor((3.8 - (e.x[0] - dx / 2)) / dx))
    assert (at["elevation"], at["time"]) == (e.elevation[k], e.time[k])
    assert at["ground"] == pytest.approx(7.3 + (3.8 - 3.4) * 1.5 / 2.2)
    assert at["depth"] == pytest.approx(at["elevation"] - at["ground"])
    assert j["at"][1] == {"x": 99.0, "elevation": None, "time": None, "ground": None,
                          "depth": None}
    rows = list(csv.reader(open(tmp_path / "e.csv")))
    assert rows[0] == ["x", "elevation", "time", "ground", "depth"]
    assert len(rows) == 1 + len(e.x)
    got = np.array([float(v) if v else np.nan for v in (row[1] for row in rows[1:])])
    np.testing.assert_array_equal(got, e.elevation)
    np.testing.assert_array_equal(np.array([float(v) if v else np.nan
                                            for v in (row[3] for row in rows[1:])]), ground)
    assert (tmp_path / "e.png").stat().st_size > 1000
    text = subprocess.run([sys.executable, "-m", "slidewave", "envelope", str(out), "--at", "3.8",
                           "--at", "99"], capture_output=True, text=True).stdout
    assert f"  x = 3.8 m: highest water {at['elevation']:.2f} m at t = " in text, text
    assert "  x = 99 m: outside the domain's columns" in text
    summary = subprocess.run([sys.executable, "-m", "slidewave", "summary", str(out)],
                             capture_output=True, text=True).stdout
    assert f"  envelope: the water reached {top:.2f} m at most (x = {x_top:.4g} m" in summary
    # Refused before anything is read or written: an --out that is not .csv, a
    # result without an envelope.
    bad = subprocess.run([sys.executable, "-m", "slidewave", "envelope", str(out), "--out",
                          str(tmp_path / "case.json")], capture_output=True, text=True)
    assert bad.returncode == 2 and "--out" in bad.stderr and "must end in .csv" in bad.stderr
    bad = subprocess.run([sys.executable, "-m", "slidewave", "envelope", str(out), "--at", "nan"],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "--at nan: must be a finite x (m)" in bad.stderr
    # Several results: each read as alone, in the order given, one figure of them all;
    # --out takes one.
    p = subprocess.run([sys.executable, "-m", "slidewave", "envelope", str(out), str(out), "--at",
                        "3.8", "--plot", str(tmp_path / "two.png"), "--json"],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    both = json.loads(p.stdout)["results"]
    assert [b["at"] for b in both] == [j["at"][:1], j["at"][:1]]
    assert both[0]["water_level"] == 7.87
    assert (tmp_path / "two.png").stat().st_size > 1000
    bad = subprocess.run([sys.executable, "-m", "slidewave", "envelope", str(out), str(out),
                          "--out", str(tmp_path / "x.csv")], capture_output=True, text=True)
    assert bad.returncode == 2 and "writes one result's columns" in bad.stderr
    old = tmp_path / "old.h5"
    import shutil
    shutil.copy(out, old)
    with h5py.File(old, "a") as f:
        del f["envelope"]
    bad = subprocess.run([sys.executable, "-m", "slidewave", "envelope", str(old)],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "no /envelope" in bad.stderr
    with Result(old) as r:
        assert r.envelope is None


def test_slidewave_report_writes_a_run_as_a_record_for_the_file(run_binary, tmp_path):
    # slidewave report RESULT.h5 --out DIR: report.md (what ran, the summary,
    # the pictures), its figures, and scenario.json, the case that runs it
    # again (the scenario the result recorded).
    from test_client import TINY_RESERVOIR

    out = tmp_path / "tiny.h5"
    p = subprocess.run([run_binary, write_case(tmp_path, TINY_RESERVOIR), "--out", out, "--quiet"],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr + p.stdout
    d = tmp_path / "report"
    p = subprocess.run([sys.executable, "-m", "slidewave", "report", str(out), "--out", str(d),
                        "--json"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    files = json.loads(p.stdout)["files"]
    md = (d / "report.md").read_text()
    assert md.startswith("# Run: tiny-reservoir\n"), md
    assert "- Filling level 7.87 m a.s.l.; ground of 4 points.\n" in md, md
    assert ("- Slide 0: a layer on slide_bank from 7.9 to 8.9 m, 0.6 m3 on a 1 m front; slide, "
            "2000 kg/m3, yield stress 15 Pa, consistency 1 Pa s.") in md, md
    with Result(out) as r:
        from slidewave.results import _summary
        want = _summary(r, None).replace(str(out), "tiny.h5")
        assert json.loads((d / "scenario.json").read_text()) == r.scenario
    assert "```text\n" + want + "\n```" in md
    for f in ("runup.png", "envelope.png", "snapshot-0000.png"):
        assert f"![{f}]({f})" in md and (d / f).stat().st_size > 1000, f
        assert str(d / f) in files
    assert "bodies.png" not in md  # no rigid body
    shots = sorted(x.name for x in d.glob("snapshot-*.png"))
    assert len(shots) == 4, shots
    # The scenario it wrote is a case file that runs as it is.
    v = subprocess.run([run_binary, d / "scenario.json", "--validate"], capture_output=True,
                       text=True)
    assert v.returncode == 0, v.stderr + v.stdout
    bad = subprocess.run([sys.executable, "-m", "slidewave", "report", str(tmp_path / "nope.h5"),
                          "--out", str(d)], capture_output=True, text=True)
    assert bad.returncode == 2 and "nope.h5" in bad.stderr
