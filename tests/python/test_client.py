"""The Python client and command line against a real slidewave-server on 127.0.0.1."""

import copy
import csv
import json
import math
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import grpc
import h5py
import numpy as np
import pytest

from slidewave import Client
from slidewave.__main__ import _job_text as cli_text
from slidewave.errors import AuthenticationError, InvalidScenario, NotFound
from slidewave.results import Result, _summary
from slidewave.scenario import apply_settings, as_message, reservoir, set_path

from test_results import SMALL_DAMBREAK

ROOT = Path(__file__).resolve().parents[2]

# The Pontesei cross-section scaled down 100 times: a few hundred particles,
# about a second of wall time per run.
TINY_RESERVOIR = {
    "name": "tiny-reservoir",
    "materials": [
        {"name": "water", "density": 1000, "terrain_condition": "WALL_FREE_SLIP"},
        {"name": "slide", "density": 2000, "terrain_condition": "WALL_NO_SLIP",
         "rheology": {"model": "RHEOLOGY_HERSCHEL_BULKLEY", "yield_stress": 15, "consistency": 1}}],
    "site": {"ground": [{"x": 0, "z": 9.0}, {"x": 3.0, "z": 7.3}, {"x": 3.4, "z": 7.3},
                        {"x": 5.6, "z": 8.8}],
             "water_level": 7.87, "water_material": "water",
             "banks": [{"name": "slide_bank", "first_point": 0, "last_point": 1},
                       {"name": "opposite_bank", "first_point": 2, "last_point": 3}]},
    "landslides": [{"material": "slide", "layer": {"bank": "slide_bank", "z_bottom": 7.9,
                                                   "z_top": 8.9, "volume": 0.6, "width": 1}}],
    "numerics": {"dx": 0.05, "duration": 1.5},
    "output": {"snapshot_interval": 0.2, "probe_interval": 0.02},
    "probes": {"runup": [{"bank": "opposite_bank"}], "crests": [{"x": 5.55}]},
}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    """slidewave-server on 127.0.0.1 with its own data directory; can be
    killed and restarted on the same port and data."""

    def __init__(self, exe: Path, data: Path, tokens: Path | None = None, env: dict | None = None,
                 args: list[str] | None = None):
        self.exe, self.data, self.tokens, self.env = exe, data, tokens, env
        self.args = args or []
        self.port = free_port()
        self.address = f"127.0.0.1:{self.port}"
        self.proc = None
        self.start()

    def start(self):
        cmd = [str(self.exe), "--listen", self.address, "--metrics", "off", "--data", str(self.data)]
        if self.tokens:
            cmd += ["--tokens", str(self.tokens)]
        cmd += self.args
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                                     env=dict(os.environ, **(self.env or {})))
        line = self.proc.stdout.readline()
        assert "listening on" in line, line

    def kill(self):
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(timeout=30)

    def stop(self):
        if self.proc.poll() is None:
            self.proc.terminate()
            self.proc.wait(timeout=60)


@pytest.fixture()
def server(run_binary, tmp_path):
    s = Server(run_binary.parent / "slidewave-server", tmp_path / "data")
    yield s
    s.stop()


def cli(server, *args, env=None):
    e = dict(os.environ)
    e.update(env or {})
    return subprocess.run([sys.executable, "-m", "slidewave", *args, "--server", server.address],
                          capture_output=True, text=True, env=e, cwd=ROOT)


def test_submit_watch_wait_and_arrays_match_the_hdf5_result(server, tmp_path, monkeypatch):
    c = Client(server.address)
    c.wait_ready(10)
    job = c.submit(TINY_RESERVOIR, request_id="py-1", labels={"site": "test"})
    assert job.state in ("QUEUED", "RUNNING")
    assert c.submit(TINY_RESERVOIR, request_id="py-1").id == job.id  # idempotent
    fractions = []
    done = c.wait(job.id, timeout=300, progress=lambda p: fractions.append(p.fraction))
    assert done.state == "SUCCEEDED" and done.done
    assert fractions and fractions == sorted(fractions)
    events = list(c.watch(job.id))
    assert [e.seq for e in events] == list(range(1, len(events) + 1))
    assert events[-1].kind == "state" and events[-1].state.state == "SUCCEEDED"
    assert [j.id for j in c.list(label="site=test")] == [job.id]

    out = c.download(job.id, tmp_path / "r.h5")
    # With it the XDMF file ParaView opens: the server's own (slidewave's C++
    # writer) to the byte, pointing into the downloaded file by its name.
    served = (server.data / "jobs" / job.id / "result.xdmf").read_text()
    assert "result.h5:/snapshots/000000/position" in served
    assert (tmp_path / "r.xdmf").read_text() == served.replace(">result.h5:/", ">r.h5:/")
    # A directory gets JOB.h5 in it (the whole file was written to DIR.part
    # and then failed to replace the directory); missing parents are made.
    assert c.download(job.id, tmp_path) == tmp_path / f"{job.id}.h5"
    assert (tmp_path / f"{job.id}.xdmf").exists()
    c.download(job.id, tmp_path / "bare.h5", xdmf=False)
    assert not (tmp_path / "bare.xdmf").exists()
    assert c.download(job.id, tmp_path / "a" / "b" / "r.h5").read_bytes() == out.read_bytes()
    # A write that fails at the end leaves neither the file nor its .part.
    def refuse(self, target):
        raise OSError(28, "No space left on device")

    with monkeypatch.context() as m:
        m.setattr(Path, "replace", refuse)
        with pytest.raises(OSError):
            c.download(job.id, tmp_path / "full.h5")
    assert not (tmp_path / "full.h5").exists() and not (tmp_path / "full.h5.part").exists()
    assert not (tmp_path / "full.xdmf").exists()
    series = c.runup(job.id)
    snap = c.snapshot(job.id, -1)
    with h5py.File(out, "r") as f:
        np.testing.assert_array_equal(series.time, f["series/time"][:])
        np.testing.assert_array_equal(series.runup, f["series/runup"][:])
        last = sorted(f["snapshots"].keys())[-1]
        g = f["snapshots"][last]
        np.testing.assert_array_equal(snap["position"], g["position"][:])
        np.testing.assert_array_equal(snap["velocity"], g["velocity"][:])
        np.testing.assert_array_equal(snap["material"], g["material"][:])
        assert snap["time"] == g.attrs["time"]
    # The result says what it ran, as a case file (snake_case): the job's
    # scenario, so that the summary can put the deposit over the site's ground.
    with Result(out) as r:
        assert r.scenario["site"]["water_level"] == TINY_RESERVOIR["site"]["water_level"]
        assert r.scenario["name"] == "tiny-reservoir"
        from slidewave.results import _summary
        text = _summary(r, None)
        assert "above the ground" in text
        # The run-up with the elevation it reached: the filling level plus it.
        peak = float(np.max(r.runup[:, 0]))
        assert f"max {peak:.4g} m above still water ({7.87 + peak:.2f} m)" in text, text
    # The wave reached the opposite bank.
    assert np.nanmax(np.where(np.isfinite(series.runup[:, 0]), series.runup[:, 0], np.nan)) > 0.05
    # The job's rest fields are the result file's series read the same way:
    # the peak of each material's kinetic energy, and the first sample after
    # the last at or above 1 % of it (NaN if that is the last sample).
    with h5py.File(out, "r") as f:
        ke, t = f["series/kinetic_energy"][:], f["series/time"][:]
    s = done.summary
    np.testing.assert_array_equal(s.peak_kinetic_energy, ke.max(axis=0))
    assert len(s.at_rest_since) == 2
    for m in range(2):
        last = np.nonzero((ke[:, m] > 0) & (ke[:, m] >= 0.01 * ke[:, m].max()))[0][-1]
        if last == len(t) - 1:
            assert np.isnan(s.at_rest_since[m])
        else:
            assert s.at_rest_since[m] == t[last + 1]
    assert s.materials == ["water", "slide"]
    assert "  slide: kinetic energy peak" in cli_text(done)
    # The probes by name: the run-up probe by the bank it names, the unnamed crest
    # by kind and index.
    assert s.runup_names == ["opposite_bank"] and s.crest_names == ["crest0"]
    assert s.gauge_names == []
    assert "  run-up on opposite_bank: max " in cli_text(done)
    # ... measured from the site's filling level, and the elevation it reached.
    np.testing.assert_array_equal(s.runup_still_water_level, [7.87])
    assert f"above still water ({7.87 + s.max_runup[0]:.2f} m) at t" in cli_text(done)
    assert "  overtopping past crest0: " in cli_text(done)
    c.delete(job.id)
    with pytest.raises(NotFound):
        c.get(job.id)


def submit_slow(server):
    """A client and a tiny-reservoir job of 6 s (several seconds of wall time,
    checkpoints every 0.5 s): still running when the test disrupts it."""
    c = Client(server.address)
    c.wait_ready(10)
    slow = copy.deepcopy(TINY_RESERVOIR)
    set_path(slow, "numerics.duration", 6.0)
    set_path(slow, "output.checkpoint_interval", 0.5)
    return c, c.submit(slow)


def test_watch_says_where_a_queued_job_stands_and_what_it_waits_for(server):
    # One slot: A runs, B and C wait, C behind B. `watch C` asks after 5 s
    # (WAITING_POLL) and says C's place; a job that starts at once says nothing.
    c = Client(server.address)
    c.wait_ready(10)
    long = apply_settings(copy.deepcopy(TINY_RESERVOIR), ["numerics.duration=60"])
    a, b = c.submit(long), c.submit(long)  # still running when cancelled
    case = copy.deepcopy(TINY_RESERVOIR)
    set_path(case, "numerics.duration", 0.1)
    job = c.submit(case)
    assert c.get(job.id).queue_position == 1
    watcher = subprocess.Popen([sys.executable, "-m", "slidewave", "watch", job.id, "--server",
                                server.address, "--no-progress"], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, cwd=ROOT)
    lines = []  # its stderr as it comes: A and B are cancelled once it has spoken
    reader = threading.Thread(target=lambda: lines.extend(watcher.stderr), daemon=True)
    reader.start()
    deadline = time.time() + 60
    while not any(" is queued: " in ln for ln in lines) and time.time() < deadline:
        time.sleep(0.1)
    assert c.get(job.id).state == "QUEUED"
    c.cancel(a.id)
    c.cancel(b.id)
    watcher.wait(timeout=120)
    reader.join(timeout=10)
    err = "".join(lines)
    assert watcher.returncode == 0, err
    assert f"slidewave: job {job.id} is queued: 1 job starts before it\n" in err, err
    # Its new place (next, once A was cancelled) is not said within a minute
    # (PLACE_EVERY) of the last.
    assert err.count(" is queued: ") == 1, err
    assert " waits: " not in err, err  # nothing holds it back but its place
    assert c.get(job.id).state == "SUCCEEDED"
    # `list --last N`: the newest N.
    last = json.loads(cli(server, "list", "--last", "2", "--json").stdout)
    assert [j["id"] for j in last] == [b.id, job.id]
    bad = cli(server, "list", "--last", "0")
    assert bad.returncode == 2 and "--last 0: must be 1 or more" in bad.stderr


def test_info_waits_for_a_server_starting_and_says_what_it_is(run_binary, tmp_path):
    # A CI job starts the server and, at once, `slidewave info --wait 30`:
    # it waits until the server answers, then prints what it is.
    port = free_port()
    address = f"127.0.0.1:{port}"
    waiting = subprocess.Popen([sys.executable, "-m", "slidewave", "info", "--wait", "30",
                                "--server", address], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, cwd=ROOT)
    time.sleep(1.5)
    assert waiting.poll() is None, waiting.communicate()
    srv = subprocess.Popen([str(run_binary.parent / "slidewave-server"), "--listen", address,
                            "--metrics", "off", "--data", str(tmp_path / "data"), "--slots", "3",
                            "--max-particles", "250000", "--max-queued", "9"],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        out, err = waiting.communicate(timeout=60)
        assert waiting.returncode == 0, err
        lines = out.splitlines()
        assert lines[0].startswith("slidewave-server 0.") and f" at {address}, up " in lines[0]
        assert "  runs jobs: in its own process, 3 at a time, on " in out, out
        assert "  now: 0 running, 0 queued (every client's)\n" in out, out
        assert "250000 particles" in out and "9 queued jobs per client" in out, out
        assert out.endswith("  you are: local\n"), out
        info = json.loads(subprocess.run(
            [sys.executable, "-m", "slidewave", "info", "--json", "--server", address],
            capture_output=True, text=True, cwd=ROOT, check=True).stdout)
        assert info["slots"] == 3 and info["executor"] == "local"
        assert info["max_particles"] == 250000 and info["max_queued_per_client"] == 9
        assert info["data_free_bytes"] > 0 and info["waiting"] == "" and not info["draining"]
        assert Client(address).server_info().build == info["build"]
    finally:
        srv.terminate()
        srv.wait(timeout=60)
    # No server at all: exit 3 once the wait is over.
    p = subprocess.run([sys.executable, "-m", "slidewave", "info", "--wait", "1", "--server",
                        address], capture_output=True, text=True, cwd=ROOT)
    assert p.returncode == 3 and f"no answer from {address} in 1.0 s" in p.stderr, p.stderr


def test_the_ci_example_checks_a_case_against_a_limit_with_a_server_of_its_own(run_binary,
                                                                               tmp_path):
    # docs/examples/ci-check.sh: a server on a free port, `info --wait`,
    # `run --json`, the elevation reached against the limit; exit 0 / 1.
    case = tmp_path / "tiny.json"
    case.write_text(json.dumps(TINY_RESERVOIR))
    env = dict(os.environ, SLIDEWAVE_SERVER_BIN=str(run_binary.parent / "slidewave-server"),
               SLIDEWAVE_PYTHON=sys.executable, TMPDIR=str(tmp_path))
    script = str(ROOT / "docs" / "examples" / "ci-check.sh")
    high = subprocess.run([script, str(case), "100"], capture_output=True, text=True, env=env,
                          timeout=300)
    assert high.returncode == 0, high.stdout + high.stderr
    m = re.search(r"the wave reaches ([0-9.]+) m a.s.l. at t = [0-9.]+ s on opposite_bank: "
                  r"at or below 100 m", high.stdout)
    assert m, high.stdout
    reached = float(m.group(1))
    assert 7.87 < reached <= 8.8 + 0.05  # above the lake, at most a spacing over the bank
    limit = round(reached - 0.1, 2)
    low = subprocess.run([script, str(case), f"{limit:g}"], capture_output=True, text=True,
                         env=env, timeout=300)
    assert low.returncode == 1, low.stdout + low.stderr
    assert f": ABOVE {limit:g} m" in low.stdout, low.stdout
    # Its server and data are gone (TMPDIR: the test's own directory).
    assert [p.name for p in tmp_path.iterdir()] == ["tiny.json"]


def test_run_with_report_downloads_the_result_and_writes_its_record(server, tmp_path):
    # `run CASE --report DIR`: the job followed to its end, its result
    # downloaded into DIR (no --download given) and DIR/report.md written from
    # it, as `slidewave report` writes it; with --download the result goes there.
    case = tmp_path / "tiny.json"
    case.write_text(json.dumps(TINY_RESERVOIR))
    p = cli(server, "run", str(case), "--quiet", "--report", str(tmp_path / "rep"))
    assert p.returncode == 0, p.stderr + p.stdout
    assert f"  report: {tmp_path / 'rep' / 'report.md'}" in p.stdout, p.stdout
    results = list((tmp_path / "rep").glob("j*.h5"))
    assert len(results) == 1, list((tmp_path / "rep").iterdir())
    md = (tmp_path / "rep" / "report.md").read_text()
    assert md.startswith("# Run: tiny-reservoir\n") and "![envelope.png](envelope.png)" in md
    assert "Computed by slidewave 0." in md, md
    p = cli(server, "run", str(case), "--quiet", "--download", str(tmp_path / "r.h5"),
            "--report", str(tmp_path / "rep2"), "--json")
    assert p.returncode == 0, p.stderr
    last = json.loads(p.stdout.strip().splitlines()[-1])
    assert last["result"] == str(tmp_path / "r.h5")
    assert last["report"] == str(tmp_path / "rep2" / "report.md")
    assert not list((tmp_path / "rep2").glob("*.h5"))
    # `report JOB --out DIR`: a job that succeeded, afterwards; its result
    # downloaded into DIR/JOB.h5 and the same report as run --report wrote.
    job = last["job"]["id"]
    p = cli(server, "report", job, "--out", str(tmp_path / "rep3"))
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "rep3" / f"{job}.h5").exists()
    md3 = (tmp_path / "rep3" / "report.md").read_text()
    def strip(text: str, name: str) -> str:
        # Without the lines that name the result file, and the minute each was
        # written in (the two may straddle one: a failure of CI, 2026-12-25).
        return "\n".join(re.sub(r" on \d{4}-\d\d-\d\d \d\d:\d\d UTC\.", " on DATE.",
                                ln.replace(name, "FILE"))
                         for ln in text.splitlines() if "Result:" not in ln)
    assert strip(md3, f"{job}.h5") == strip((tmp_path / "rep2" / "report.md").read_text(),
                                            "r.h5")
    # One that did not succeed is refused, nothing downloaded.
    c = Client(server.address)
    slow = c.submit(dict(TINY_RESERVOIR, numerics=dict(TINY_RESERVOIR["numerics"], duration=30)))
    c.cancel(slow.id)
    c.wait(slow.id)
    p = cli(server, "report", slow.id, "--out", str(tmp_path / "rep4"))
    assert p.returncode == 2 and f"job {slow.id} is CANCELLED: a report is written for a " \
        "job that succeeded" in p.stderr, p.stderr
    assert not (tmp_path / "rep4").exists()


def test_cancel_and_delete_take_a_whole_sweep_by_its_label(server):
    # One slot: a finished run, a running one and a queued one of sweep "s",
    # and a job of another label. cancel --label stops the two live ones;
    # delete --label removes the three (then finished) and their results; the
    # other job is left alone.
    c = Client(server.address)
    c.wait_ready(10)
    short = apply_settings(copy.deepcopy(TINY_RESERVOIR), ["numerics.duration=0.05"])
    long = apply_settings(copy.deepcopy(TINY_RESERVOIR), ["numerics.duration=60"])
    first = c.wait(c.submit(short, labels={"sweep": "s"}).id)
    assert first.state == "SUCCEEDED"
    running = c.submit(long, labels={"sweep": "s"})
    queued = c.submit(long, labels={"sweep": "s"})
    other = c.submit(short, labels={"sweep": "t"})
    deadline = time.time() + 30
    while c.get(running.id).state != "RUNNING" and time.time() < deadline:
        time.sleep(0.1)
    p = cli(server, "cancel", "--label", "sweep=s")
    assert p.returncode == 0, p.stderr
    assert "cancelled 2 jobs labelled sweep=s (1 queued, 1 running)" in p.stdout, p.stdout
    for j in (running, queued):
        assert c.wait(j.id).state == "CANCELLED"
    assert c.wait(other.id).state == "SUCCEEDED"
    p = cli(server, "delete", "--label", "sweep=s", "--json")
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout)
    assert sorted(r["deleted"]) == sorted([first.id, running.id, queued.id])
    assert r["left_unfinished"] == 0
    assert c.list(label="sweep=s") == [] and [j.id for j in c.list()] == [other.id]
    assert not (server.data / "jobs" / running.id).exists()
    for args, want in ((["cancel"], "give a JOB or --label KEY=VALUE"),
                       (["cancel", other.id, "--label", "sweep=t"], "one of the two"),
                       (["delete", "--label", "sweep"], "--label sweep: expected KEY=VALUE")):
        p = cli(server, *args)
        assert p.returncode == 2 and want in p.stderr, (args, p.stderr)


class SilentProxy:
    """A TCP proxy to 127.0.0.1:`port` whose open connections can go silent:
    after silence() they pass no more bytes either way (read and dropped, as
    by a NAT or firewall that has forgotten them) and are never closed; new
    connections pass."""

    def __init__(self, port: int):
        self.target, self.states = port, []
        self.sock = socket.create_server(("127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]
        threading.Thread(target=self._accept, daemon=True).start()

    def _accept(self):
        while True:
            try:
                a, _ = self.sock.accept()
            except OSError:
                return
            b = socket.create_connection(("127.0.0.1", self.target))
            state = {"silent": False}
            self.states.append(state)
            for src, dst in ((a, b), (b, a)):
                threading.Thread(target=self._pipe, args=(src, dst, state), daemon=True).start()

    @staticmethod
    def _pipe(src, dst, state):
        try:
            while data := src.recv(65536):
                if not state["silent"]:
                    dst.sendall(data)
        except OSError:
            pass

    def silence(self):
        for state in self.states:
            state["silent"] = True

    def close(self):
        self.sock.close()


def test_a_watch_over_a_connection_gone_silent_reconnects_instead_of_hanging(server):
    # The connection under a watch goes silent (no reset, no close). The
    # client's keepalive ping gets no answer, it gives the connection up and
    # reconnects, and the watch goes on from its last event: every seq once.
    # Without keepalive it waited on the dead connection for ever.
    proxy = SilentProxy(server.port)
    try:
        c = Client(f"127.0.0.1:{proxy.port}", keepalive=1.0)
        c.wait_ready(10)
        job = c.submit(apply_settings(copy.deepcopy(TINY_RESERVOIR), ["numerics.duration=60"]))
        direct = Client(server.address)
        seqs, lost = [], []

        def follow():
            for ev in c.watch(job.id, on_reconnect=lambda why, away: lost.append(why)):
                seqs.append(ev.seq)
                if len(seqs) == 30:
                    proxy.silence()
                if lost and len(seqs) == 60:
                    direct.cancel(job.id)  # enough: the watch went on after the silence

        watcher = threading.Thread(target=follow, daemon=True)
        watcher.start()
        watcher.join(timeout=60)
        hung = watcher.is_alive()
        if hung and not direct.get(job.id).done:
            direct.cancel(job.id)
        assert not hung, f"the watch hung after {len(seqs)} events"
        assert lost, "no reconnect: the silence was never noticed"
        assert seqs == list(range(1, len(seqs) + 1))
        assert direct.get(job.id).state == "CANCELLED"
    finally:
        proxy.close()


def test_watch_survives_a_server_restart_and_yields_every_seq_once(server):
    c, job = submit_slow(server)
    seqs = []
    restarted = threading.Event()

    def restart():
        time.sleep(3.0)
        server.kill()  # kill -9 mid-run
        time.sleep(1.0)
        server.start()  # same port, same data: the job is re-queued and resumed
        restarted.set()

    t = threading.Thread(target=restart)
    t.start()
    for ev in Client(server.address).watch(job.id):
        seqs.append(ev.seq)
    t.join()
    assert restarted.is_set()
    assert seqs == list(range(1, len(seqs) + 1))  # every number exactly once, no gap
    assert c.get(job.id).state == "SUCCEEDED"


def test_errors_keep_the_code_and_the_field(server, run_binary, tmp_path):
    c = Client(server.address)
    bad = copy.deepcopy(SMALL_DAMBREAK)
    bad["numerics"]["dx"] = -1
    with pytest.raises(InvalidScenario) as e:
        c.submit(bad)
    assert e.value.code == "INVALID_ARGUMENT"
    assert e.value.field == "scenario.numerics.dx"
    v = c.validate(bad)
    assert not v.valid and v.violations[0][0] == "scenario.numerics.dx"
    # Controlled slip needs its basal layer; the field is named through the stack.
    slip = copy.deepcopy(SMALL_DAMBREAK)
    slip["materials"][0]["terrain_condition"] = "WALL_CONTROLLED_SLIP"
    v = c.validate(slip)
    assert not v.valid
    assert v.violations[0][0] == "scenario.materials[0].wall_stress.layer_thickness"
    slip["materials"][0]["wall_stress"] = {"layer_thickness": 0.01}
    v = c.validate(slip)  # and it needs terrain to act on
    assert not v.valid and v.violations[0][0] == "scenario.materials[0].terrain_condition"
    # The implicit viscous update passes through the client and is checked by the server.
    imp = copy.deepcopy(SMALL_DAMBREAK)
    imp["numerics"]["implicit_viscosity"] = True
    assert c.validate(imp).valid
    imp["numerics"]["laminar_viscosity"] = False
    v = c.validate(imp)
    assert not v.valid and v.violations[0][0] == "scenario.numerics.implicit_viscosity"
    case = tmp_path / "bad.json"
    case.write_text(json.dumps(bad))
    p = cli(server, "submit", str(case))
    assert p.returncode == 2 and "numerics.dx" in p.stderr

    tokens = tmp_path / "tokens"
    tokens.write_text("secret-token alice\n")
    secured = Server(run_binary.parent / "slidewave-server", tmp_path / "data2", tokens)
    try:
        with pytest.raises(AuthenticationError) as e:
            Client(secured.address, token="wrong").list()
        assert e.value.code == "UNAUTHENTICATED"
        assert Client(secured.address, token="secret-token").list() == []
        p = cli(secured, "list", "--token", "wrong")
        assert p.returncode == 4, p.stderr
    finally:
        secured.stop()


def submit_tiny(server, tmp_path, duration):
    """TINY_RESERVOIR through `slidewave submit --watch --json`: its case
    file and the finished job's dict."""
    case = tmp_path / "case.json"
    case.write_text(json.dumps(TINY_RESERVOIR))
    p = cli(server, "submit", str(case), "--set", f"duration={duration}", "--watch", "--json")
    assert p.returncode == 0, p.stderr
    return case, json.loads(p.stdout)


def test_cli_submit_watch_status_plot_render(server, tmp_path):
    _, job = submit_tiny(server, tmp_path, 0.4)
    assert job["state"] == "SUCCEEDED"
    assert abs(job["summary"]["simulated_time"] - 0.4) < 1e-9  # --set took effect
    # The terrain guard's count reaches the client; a reservoir at rest puts none back.
    assert job["summary"]["ground_returns"] == 0
    p = cli(server, "status", job["id"])
    assert p.returncode == 0 and "SUCCEEDED" in p.stdout
    # The build that ran it (slidewave-server --version), in the summary and its text.
    build = subprocess.run([server.exe, "--version"], capture_output=True,
                           text=True).stdout.split()[1]
    assert job["summary"]["build"] == build and f"particle-steps/s), build {build}" in p.stdout
    p = cli(server, "list")
    assert job["id"] in p.stdout
    p = cli(server, "plot", job["id"], "--out", str(tmp_path / "plots"))
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "plots" / "runup.png").stat().st_size > 1000
    # The summary's envelope over the ground (a finished job's).
    assert (tmp_path / "plots" / "envelope.png").stat().st_size > 1000
    assert str(tmp_path / "plots" / "envelope.png") in p.stdout
    p = cli(server, "render", job["id"], "--out", str(tmp_path / "frames"), "--colour", "speed")
    assert p.returncode == 0, p.stderr
    assert len(list((tmp_path / "frames").glob("frame-*.png"))) == job["summary"]["snapshots"]
    p = cli(server, "download", job["id"], "--out", str(tmp_path / "job.h5"))
    assert p.returncode == 0 and (tmp_path / "job.h5").exists()
    p = cli(server, "status", "no-such-job")
    assert p.returncode == 5


def test_cli_submit_continue_runs_a_finished_job_on(server, tmp_path):
    # A reservoir run to 0.4 s, then run on to 0.7 s by a second job; the
    # first job and its result stay as they were.
    case, first = submit_tiny(server, tmp_path, 0.4)
    c = Client(server.address)
    before = c.runup(first["id"])
    # Not the same case otherwise, not longer, not a job: refused, by name.
    p = cli(server, "submit", str(case), "--set", "duration=0.7", "--set", "numerics.dx=0.1",
            "--continue", first["id"])
    assert p.returncode == 2 and "numerics.dx" in p.stderr, p.stderr
    p = cli(server, "submit", str(case), "--set", "duration=0.3", "--continue", first["id"])
    assert p.returncode == 2 and "must be longer than the run's 0.4 s" in p.stderr, p.stderr
    p = cli(server, "submit", str(case), "--set", "duration=0.7", "--continue", "no-such-job")
    assert p.returncode == 5 and "continue_job" in p.stderr, p.stderr
    p = cli(server, "submit", str(case), "--set", "duration=0.7", "--continue", first["id"],
            "--watch", "--json")
    assert p.returncode == 0, p.stderr
    job = c.get(json.loads(p.stdout)["id"])
    assert job.continues == first["id"] and job.state == "SUCCEEDED"
    p = cli(server, "status", job.id)
    assert f"(continues job {first['id']})" in p.stdout, p.stdout
    assert abs(job.summary.simulated_time - 0.7) < 1e-12
    after = c.runup(job.id)
    n = len(before.time)
    np.testing.assert_array_equal(after.time[:n], before.time)
    np.testing.assert_array_equal(after.runup[:n], before.runup)
    assert after.time[-1] == 0.7 and np.all(np.diff(after.time) > 0)
    assert c.get(first["id"]).summary.simulated_time == 0.4
    with h5py.File(c.download(job.id, tmp_path / "on.h5"), "r") as f:
        np.testing.assert_array_equal(f["series/time"][:], after.time)


def test_cli_continue_finishes_a_cancelled_job_without_its_case_file(server, tmp_path):
    # A job cancelled after 0.5 s of its 4 s is finished by `slidewave
    # continue JOB`, which takes the scenario from the server; the series of
    # the new job is the cancelled one's, then its own, to the end.
    c = Client(server.address)
    c.wait_ready(10)
    slow = copy.deepcopy(TINY_RESERVOIR)
    set_path(slow, "numerics.duration", 4.0)
    job = c.submit(slow, labels={"site": "pontesei-small", "case": "slow"})
    reported = False
    for ev in c.watch(job.id):
        if ev.progress is not None and not reported:
            # A running job's status says how far it has got.
            reported = True
            p = cli(server, "status", job.id)
            assert p.returncode == 0 and " of 4 s (" in p.stdout and "to go" in p.stdout, p.stdout
            assert c.get(job.id).progress.duration == 4.0
            p = cli(server, "list", "--state", "RUNNING")
            assert p.returncode == 0 and "/4 s" in p.stdout, p.stdout
        if ev.sample is not None and ev.sample.time >= 0.5 and reported:
            assert cli(server, "cancel", job.id).returncode == 0
            break
    cancelled = c.wait(job.id, timeout=120)
    assert cancelled.state == "CANCELLED", "it ran to its end before the cancel"
    assert cancelled.progress is None and cancelled.to_dict()["progress"] is None
    assert cancelled.summary.simulated_time < 3.5
    before = c.runup(job.id)
    # The scenario as the server holds it: a case file that loads as the submitted one
    # with the numerics options it left out written out as the server's defaults
    # (docs/service.md); those cleared, the two are the same.
    p = cli(server, "scenario", job.id, "--out", str(tmp_path / "back.json"))
    assert p.returncode == 0, p.stderr
    q = cli(server, "scenario", job.id, "--out", str(tmp_path / "back2.json"), "--json")
    assert json.loads(q.stdout) == {"job": job.id, "path": str(tmp_path / "back2.json")}
    back, sent = as_message(tmp_path / "back.json"), as_message(slow)
    assert back != sent and back.numerics.alpha == 0.2 and back.numerics.h_over_dx == 1.5
    assert back.numerics.lone_particles_take_ambient_pressure
    for f in ("h_over_dx", "kernel", "sound_speed_factor", "alpha", "force_coefficient",
              "density_diffusion", "delta", "laminar_viscosity", "gravity", "max_lost_fraction",
              "stretch_below_pressure_floor", "lone_particles_take_ambient_pressure"):
        if f not in ("kernel", "density_diffusion"):  # enums: no presence to ask of
            assert not sent.numerics.HasField(f), f
        back.numerics.ClearField(f)
    assert back == sent
    p = cli(server, "continue", job.id, "--duration", "2")
    assert p.returncode == 2 and "must be at least the run's 4 s" in p.stderr, p.stderr
    p = cli(server, "continue", job.id, "--watch", "--json", "--label", "case=finished")
    assert p.returncode == 0, p.stderr
    done = c.get(json.loads(p.stdout)["id"])
    assert done.state == "SUCCEEDED" and done.continues == job.id
    assert done.labels == {"site": "pontesei-small", "case": "finished"}  # JOB's, then --label
    assert done.summary.simulated_time == 4.0
    # By 4 s the wave has reached the top of the opposite bank (0.93 m above the
    # lake; measured 0.945 m at 1.5 s): status says the run-up is capped there.
    from slidewave.safety import bank_tops, over_the_top
    (top,) = bank_tops(TINY_RESERVOIR)
    assert over_the_top(done.summary.max_runup[0], top, 0.05), done.summary.max_runup
    p = cli(server, "status", done.id)
    assert "the water reached the top of the bank (0.93 m above still water)" in p.stdout, p.stdout
    after = c.runup(done.id)
    n = len(before.time)
    np.testing.assert_array_equal(after.time[:n], before.time)
    np.testing.assert_array_equal(after.runup[:n], before.runup)
    assert after.time[-1] == 4.0 and np.all(np.diff(after.time) > 0)
    # Finished, it runs on only to a longer duration, and says so.
    p = cli(server, "continue", done.id)
    assert p.returncode == 2 and "--duration" in p.stderr and "ran to its end" in p.stderr, p.stderr
    p = cli(server, "continue", done.id, "--duration", "-1")
    assert p.returncode == 2 and "--duration: is -1.0" in p.stderr, p.stderr
    p = cli(server, "continue", "no-such-job")
    assert p.returncode == 5, p.stderr
    # Cancelled while queued (behind a job that holds the server's one slot):
    # nothing to go on from, so `continue` runs it from the start.
    busy = c.submit(slow)
    queued = c.submit(TINY_RESERVOIR)
    assert c.cancel(queued.id).state == "CANCELLED"
    c.cancel(busy.id)
    p = cli(server, "continue", queued.id, "--watch")
    assert p.returncode == 0, p.stderr
    m = re.search(f"job {queued.id} was cancelled before it ran; job (\\S+) runs it", p.stdout)
    assert m, p.stdout
    again = c.get(m.group(1))
    assert again.state == "SUCCEEDED"
    assert again.continues == "" and again.scenario_name == TINY_RESERVOIR["name"]
    assert again.summary.simulated_time == TINY_RESERVOIR["numerics"]["duration"]


def test_cli_plot_and_render_take_what_a_running_job_has_so_far(server, tmp_path):
    # They used to follow a running job to its end before plotting (and then
    # drew no snapshot: the count came from the summary of a running job, 0).
    c = Client(server.address)
    slow = copy.deepcopy(TINY_RESERVOIR)
    set_path(slow, "numerics.duration", 30.0)
    job = c.submit(slow)
    for ev in c.watch(job.id):
        if ev.snapshot is not None and ev.snapshot.index >= 1:
            break
    try:
        deadline = time.monotonic() + 60  # the envelope so far comes with a progress report
        while time.monotonic() < deadline:
            so_far = c.get(job.id).so_far
            if so_far is not None and so_far.envelope is not None:
                break
            time.sleep(0.2)
        p = cli(server, "plot", job.id, "--out", str(tmp_path / "plots"))
        assert p.returncode == 0, p.stderr
        assert f"job {job.id} is RUNNING" in p.stderr and "what it has so far" in p.stderr
        assert (tmp_path / "plots" / "runup.png").stat().st_size > 1000
        assert (tmp_path / "plots" / "envelope.png").stat().st_size > 1000  # so far
        # Four picks out of those written by now (at least 0 and 1, more by the time).
        assert len(list((tmp_path / "plots").glob("snapshot-*.png"))) >= 2, p.stdout
        p = cli(server, "render", job.id, "--out", str(tmp_path / "frames"), "--no-progress")
        assert p.returncode == 0 and "rendering what it has so far" in p.stderr, p.stderr
        assert len(list((tmp_path / "frames").glob("*.png"))) >= 2
        assert c.get(job.id).state == "RUNNING"  # neither waited for the end
        assert c.snapshot_count(job.id) >= 2
        assert len(c.runup(job.id, follow=False).time) > 0
    finally:
        c.cancel(job.id)
    c.wait(job.id, timeout=60)
    assert c.snapshot_count(job.id) == c.get(job.id).summary.snapshots


def test_cli_is_quiet_when_its_reader_goes_away(server, tmp_path):
    # `slidewave watch JOB --events --json | head -c 100`: the pipe closes
    # under the command; it stops with the shell's SIGPIPE code and says
    # nothing (it used to say "[Errno 32] Broken pipe" and exit 2, "invalid input").
    # 400 samples: some 200 kB of events, more than a pipe holds (64 kB), so
    # the command is still writing when the pipe closes.
    case = tmp_path / "case.json"
    case.write_text(json.dumps(TINY_RESERVOIR))
    p = cli(server, "submit", str(case), "--set", "duration=0.4", "--set",
            "output.probe_interval=0.001", "--watch", "--json")
    assert p.returncode == 0, p.stderr
    job = json.loads(p.stdout)
    p = subprocess.Popen([sys.executable, "-m", "slidewave", "watch", job["id"], "--events", "--json",
                          "--server", server.address], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, cwd=ROOT)
    assert len(p.stdout.read(100)) == 100
    p.stdout.close()
    err = p.stderr.read().decode()
    assert p.wait(60) == 141 and err == "", err


def test_status_of_a_running_job_gives_its_maxima_so_far(server, tmp_path):
    # Job.so_far: a RUNNING job's run-up, overtopping and gauges so far, those
    # of its samples up to last_seq; `slidewave status` prints them ("so far,
    # run-up on ...") before the job has ended. Before 2026-12-23 (third
    # session) status gave a running job's progress only.
    c = Client(server.address)
    case = copy.deepcopy(TINY_RESERVOIR)
    case["numerics"]["duration"] = 30.0  # minutes of wall time: it runs while we look
    job = c.submit(case, request_id="so-far")
    try:
        now = None
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            now = c.get(job.id)
            if (now.state == "RUNNING" and now.so_far is not None and len(now.so_far.max_runup)
                    and np.isfinite(now.so_far.max_runup[0])):
                break
            time.sleep(0.2)
        assert now.state == "RUNNING" and now.so_far is not None, now
        samples, last = [], now.last_seq
        for ev in c.watch(job.id):
            if ev.kind == "sample":
                samples.append(ev.sample)
            if ev.seq >= last:
                break
        runup = np.array([s.runup[0] for s in samples])
        k = int(np.argmax(runup))
        assert now.so_far.max_runup[0] == runup[k]
        assert now.so_far.max_runup_time[0] == samples[k].time
        assert list(now.so_far.overtopping) == list(samples[-1].overtopping)
        assert now.so_far.runup_names == ["opposite_bank"] and now.so_far.crest_names == ["crest0"]
        assert now.so_far.steps == 0 and not len(now.summary.max_runup)
        p = cli(server, "status", job.id)
        assert p.returncode == 0, p.stderr
        lines = [ln for ln in p.stdout.splitlines() if ln.startswith("  so far, run-up on ")]
        assert len(lines) == 1 and lines[0].startswith(
            "  so far, run-up on opposite_bank: max "), p.stdout
        assert "  so far, overtopping past crest0: " in p.stdout
        assert json.loads(cli(server, "status", job.id, "--json").stdout)["so_far"] is not None
        # Its envelope so far (an in-process job's, from its progress reports):
        # status gives its highest column; `slidewave envelope JOB` reads it.
        assert "  so far, envelope: the water reached " in p.stdout, p.stdout
        assert now.so_far.envelope is not None and now.so_far.envelope.dx == 0.05
        env = cli(server, "envelope", job.id, "--at", "4.0")
        assert env.returncode == 0, env.stderr
        assert f"{job.id}: the highest surface of the water, columns of 0.05 m, so far (the " \
               "job runs; up to t = " in env.stdout, env.stdout
        # `slidewave list`: the running job's run-up so far in its column.
        row = [ln for ln in cli(server, "list").stdout.splitlines() if ln.startswith(job.id)]
        assert len(row) == 1 and row[0].endswith(" m so far"), row
    finally:
        c.cancel(job.id)
    done = c.wait(job.id, timeout=120)
    assert done.state == "CANCELLED" and done.so_far is None
    assert "so far" not in cli(server, "status", job.id).stdout


def test_cli_sweep_writes_its_table_and_plot(server, tmp_path):
    case = tmp_path / "case.json"
    with_gauge = copy.deepcopy(TINY_RESERVOIR)
    with_gauge["probes"]["gauges"] = [{"name": "shore", "x": 3.8}]
    case.write_text(json.dumps(with_gauge))
    p = cli(server, "sweep", str(case), "--vary", "water_level=7.80,7.95",
            "--vary", "slide.volume=0.5,0.6", "--water-at", "3.4:5.6", "--water-at", "3.8",
            "--out", str(tmp_path / "sw"))
    assert p.returncode == 0, p.stderr + p.stdout
    rows = list(csv.DictReader(open(tmp_path / "sw" / "sweep.csv")))
    assert len(rows) == 4
    assert {r["status"] for r in rows} == {"SUCCEEDED"}
    assert {(float(r["water_level"]), float(r["slide.volume"])) for r in rows} == {
        (7.8, 0.5), (7.8, 0.6), (7.95, 0.5), (7.95, 0.6)}
    assert all(float(r["max_runup"]) > 0 for r in rows)
    # The elevation reached: the run's filling level plus its run-up (the probe's
    # still-water level is the site's).
    for r in rows:
        assert float(r["max_elevation"]) == float(r["water_level"]) + float(r["max_runup"])
        # The gauge's highest surface (safe-level --gauge-below's reading): the
        # shore of the lake, at or above its filling level.
        assert float(r["gauge shore"]) >= float(r["water_level"]) - 0.025, r
        assert float(r["gauge shore"]) <= float(r["max_elevation"]) + 0.05, r
        # --water-at: the job's envelope over the opposite bank is at least the
        # run-up's elevation (the same particles, read over every column of the
        # bank), and at the gauge's x within dx/2 of the gauge's reading (the
        # kernel's surface against the top of the highest particle).
        assert float(r["water x=3.4:5.6"]) >= float(r["max_elevation"]) - 1e-9, r
        assert abs(float(r["water x=3.8"]) - float(r["gauge shore"])) <= 0.025 + 1e-9, r
    assert "reaches" in p.stdout
    # Which run-ups reached the top of the opposite bank (8.8 m: capped there), by
    # the rule of safety.over_the_top, in the table and starred in the text.
    from slidewave.safety import over_the_top
    for r in rows:
        top = 8.8 - float(r["water_level"])
        assert r["at_bank_top"] == str(over_the_top(float(r["max_runup"]), top, 0.05)), r
    capped = [r for r in rows if r["at_bank_top"] == "True"]
    assert ("* the water reached the top of the bank" in p.stdout) == bool(capped), p.stdout
    assert (tmp_path / "sw" / "sweep.png").stat().st_size > 1000
    # The record for the file: what was varied, every run by its job, the build.
    md = (tmp_path / "sw" / "sweep.md").read_text()
    assert md.startswith("# Sweep sweep-") and "- Varied: `--vary water_level=7.80,7.95`; " \
        "`--vary slide.volume=0.5,0.6` (4 runs)." in md, md
    table = [ln for ln in md.splitlines() if ln.startswith("| ") and "`j" in ln]
    assert len(table) == 4 and all(f"`{r['job']}`" in md for r in rows), md
    for r in rows:
        line = [ln for ln in table if r["job"] in ln][0]
        assert f"| {float(r['max_elevation']):.2f} |" in line, line
        assert f"| {float(r['water x=3.4:5.6']):.2f} | {float(r['water x=3.8']):.2f} | `" in line
    assert "| water x=3.4:5.6 (m) | water x=3.8 (m) | job |" in md, md
    # Refused before anything is submitted: off the ground; a case without a site.
    bad = cli(server, "sweep", str(case), "--vary", "water_level=7.8", "--water-at", "6:7")
    assert bad.returncode == 2 and "--water-at 6:7: x must lie on the site's ground, from 0 to " \
        "5.6 m" in bad.stderr, bad.stderr
    assert "![run-up against the varied parameter](sweep.png)" in md
    assert "Computed by slidewave-server 0." in md


def _tiny_sections(tmp_path):
    """Two surveyed cross-sections of TINY_RESERVOIR's valley: its own ground
    every 0.1 m, and one whose opposite bank is 0.6 m lower (its rim at 8.2 m)."""
    def section(name, rim):
        pts = []
        for k in range(57):
            x = 0.1 * k
            z = 9.0 - 1.7 * x / 3.0 if x <= 3.0 else 7.3 if x <= 3.4 else \
                7.3 + (rim - 7.3) * (x - 3.4) / 2.2
            pts.append(f"{x:.2f},{z:.4f}\n")
        (tmp_path / name).write_text("x,z\n" + "".join(pts))
        return str(tmp_path / name)

    return section("a.csv", 8.8), section("b.csv", 8.2)


def test_a_case_on_a_section_with_set_and_errors_that_name_it(tmp_path):
    from slidewave.scenario import apply_settings

    a, b = _tiny_sections(tmp_path)
    s = apply_settings(TINY_RESERVOIR, ["section=1", "site.water_level=7.6"], [a, b])
    assert len(s["site"]["ground"]) == 57 and s["site"]["ground"][-1] == {"x": 5.6, "z": 8.2}
    assert s["site"]["water_level"] == 7.6  # the other settings after the section
    assert s["site"]["banks"] == [{"name": "slide_bank", "first_point": 0, "last_point": 30},
                                  {"name": "opposite_bank", "first_point": 34, "last_point": 56}]
    polygon = json.loads(json.dumps(TINY_RESERVOIR))
    polygon["landslides"][0] = {"material": "slide", "polygon": {"vertices": [
        {"x": 0.5, "z": 8.8}, {"x": 1.5, "z": 8.3}, {"x": 1.0, "z": 9.2}]}}
    with pytest.raises(ValueError, match=r"landslides\[0\] is a polygon, drawn for one section"):
        apply_settings(polygon, ["section=0"], [a, b])
    for value, sections, words in [("2", [a, b], "must be an index 0 to 1 of the 2 --section"),
                                   ("0.5", [a, b], "must be an index 0 to 1"),
                                   ("x", [a, b], "not a number"),
                                   ("inf", [a, b], "must be an index 0 to 1"),
                                   ("nan", [a, b], "must be an index 0 to 1"),
                                   ("0", [], "no --section files are given")]:
        with pytest.raises(ValueError, match=words):
            apply_settings(TINY_RESERVOIR, [f"section={value}"], sections)


def test_a_sweep_over_sections_runs_the_event_on_each(server, tmp_path):
    # One event on each measured section of a valley (the paper's Pontesei
    # has five): --section for each survey, --vary section over them. On the
    # section with the lower rim (8.2 m) the wave overtops it more.
    a, b = _tiny_sections(tmp_path)
    case = tmp_path / "case.json"
    case.write_text(json.dumps(TINY_RESERVOIR))
    p = cli(server, "sweep", str(case), "--section", a, "--section", b, "--vary", "section=0,1",
            "--out", str(tmp_path / "sw"))
    assert p.returncode == 0, p.stderr + p.stdout
    rows = list(csv.DictReader(open(tmp_path / "sw" / "sweep.csv")))
    assert [float(r["section"]) for r in rows] == [0.0, 1.0]
    assert {r["status"] for r in rows} == {"SUCCEEDED"}
    c = Client(server.address)
    grounds = [len(c.scenario(r["job"])["site"]["ground"]) for r in rows]
    assert grounds == [57, 57]
    assert float(rows[1]["overtopping"]) > float(rows[0]["overtopping"])
    md = (tmp_path / "sw" / "sweep.md").read_text()
    assert f"on the sections 0 `{a}`, 1 `{b}`" in md, md
    # Refused before anything is submitted: an index past the files given.
    p = cli(server, "sweep", str(case), "--section", a, "--vary", "section=0,1")
    assert p.returncode == 2 and "section=1.0: must be an index 0 to 0" in p.stderr, p.stderr


def test_a_sweep_with_an_invalid_run_names_it_and_submits_nothing(server, tmp_path):
    # The grid's runs are checked before any is submitted: a level above the
    # rims (9.0 and 8.8 m) and a slide too small for the spacing are named by
    # their grid values with the server's reason, exit 2, and no job of the
    # sweep exists. Before 2026-12-23 (third session) the sweep stopped at the
    # first bad run with the server's message alone, the runs before it left
    # running.
    case = tmp_path / "case.json"
    case.write_text(json.dumps(TINY_RESERVOIR))
    p = cli(server, "sweep", str(case), "--vary", "water_level=7.8,9.5",
            "--vary", "slide.volume=0.6,0.1", "--name", "bad-grid", "--out", str(tmp_path / "sw"))
    assert p.returncode == 2, p.stderr + p.stdout
    err = p.stderr.splitlines()
    assert err[0] == ("slidewave sweep: 3 of 4 runs are not valid scenarios; nothing was "
                      "submitted:"), p.stderr
    assert any(ln.startswith("  water_level=9.5, slide.volume=0.6: scenario.site.water_level: ")
               and "rim" in ln for ln in err), p.stderr
    assert any(ln.startswith("  water_level=7.8, slide.volume=0.1: scenario.landslides[0].layer"
                             ".volume: ") for ln in err), p.stderr
    assert not any(ln.startswith("  water_level=7.8, slide.volume=0.6") for ln in err)
    assert Client(server.address).list(label="sweep=bad-grid") == []
    assert not (tmp_path / "sw").exists()  # nor its output directory


def test_a_sweep_dry_run_prints_the_checked_plan_and_submits_nothing(server, tmp_path):
    # --dry-run: every run checked by the server, its particles and fewest
    # steps as ValidateScenario gives them, the total; no job, no directory.
    case = tmp_path / "case.json"
    case.write_text(json.dumps(TINY_RESERVOIR))
    p = cli(server, "sweep", str(case), "--vary", "water_level=7.8,7.95", "--vary",
            "slide.volume=0.5,0.6", "--name", "dry", "--out", str(tmp_path / "sw"), "--dry-run",
            "--json")
    assert p.returncode == 0, p.stderr + p.stdout
    plan = json.loads(p.stdout)
    c = Client(server.address)
    want = []
    for level in (7.8, 7.95):
        for volume in (0.5, 0.6):
            sc = copy.deepcopy(TINY_RESERVOIR)
            sc["site"]["water_level"] = level
            sc["landslides"][0]["layer"]["volume"] = volume
            v = c.validate(sc)
            want.append({"water_level": level, "slide.volume": volume,
                         "fluid_particles": v.fluid_particles, "estimated_steps": v.estimated_steps})
    assert plan["runs"] == want
    assert plan["particle_steps_at_least"] == sum(r["fluid_particles"] * r["estimated_steps"]
                                                  for r in want)
    # The compute at the median rate of this client's last finished jobs.
    done = [j for j in c.list(state="SUCCEEDED")][-10:]
    rates = sorted(j.summary.particle_steps_per_second for j in done
                   if j.summary.particle_steps_per_second > 0)
    assert plan["recent_jobs"] == len(rates)
    if rates:
        assert plan["rate_of_recent_jobs"] == rates[len(rates) // 2]
        assert plan["compute_seconds_at_least"] == plan["particle_steps_at_least"] / \
            rates[len(rates) // 2]
    else:
        assert plan["rate_of_recent_jobs"] is None and plan["compute_seconds_at_least"] is None
    assert c.list(label="sweep=dry") == [] and not (tmp_path / "sw").exists()
    # And what the runs would queue behind: the server's slots, its jobs now.
    cores = len(os.sched_getaffinity(0))  # as omp_get_num_procs() counts them
    assert plan["server"] == {"executor": "local", "slots": 1, "cores": cores,
                              "running": 0, "queued": 0, "waiting": ""}
    p = cli(server, "sweep", str(case), "--vary", "water_level=7.8,7.95", "--dry-run")
    assert p.returncode == 0 and "2 runs, all valid (dry run: nothing submitted)" in p.stdout
    assert f"\nthe server runs 1 job at a time on {cores} cores, idle now\n" in p.stdout


def test_a_sweep_and_a_search_larger_than_the_queue_limit_are_fed_to_it(run_binary, tmp_path):
    # A server that takes 2 queued jobs per client: a 4-run sweep submits the
    # other runs as queued ones start, says so once, and ends with all 4;
    # so does safe-level's 5-level first pass. Before 2026-12-24 both stopped
    # at the third run, exit 2, with two runs left queued.
    srv = Server(run_binary.parent / "slidewave-server", tmp_path / "data",
                 args=["--max-queued", "2", "--slots", "1"])
    try:
        case = tmp_path / "case.json"
        case.write_text(json.dumps(apply_settings(copy.deepcopy(TINY_RESERVOIR),
                                                  ["numerics.duration=0.3"])))
        p = cli(srv, "sweep", str(case), "--vary", "water_level=7.80,7.85,7.90,7.95",
                "--out", str(tmp_path / "sw"), "--name", "fed")
        assert p.returncode == 0, p.stderr + p.stdout
        rows = list(csv.DictReader(open(tmp_path / "sw" / "sweep.csv")))
        assert [r["status"] for r in rows] == ["SUCCEEDED"] * 4
        said = ("slidewave: the limit of 2 queued jobs per client is reached (the server's "
                "--max-queued): the other runs are submitted as queued ones start")
        assert p.stderr.count(said) == 1, p.stderr
        assert "sweep fed: 4 jobs submitted" in p.stdout
        q = cli(srv, "safe-level", str(case), "--between", "7.6:8.4", "--max-elevation", "9.5",
                "--tolerance", "0.5", "--name", "fed-level", "--json")
        assert q.returncode == 0, q.stderr + q.stdout
        assert len(json.loads(q.stdout)["evaluations"]) == 5 and said in q.stderr
    finally:
        srv.stop()


def test_sweep_rerun_finishes_the_runs_that_were_cancelled(server, tmp_path):
    # One run of a two-run sweep is cancelled halfway (the sweep reports it
    # CANCELLED, exit 1); rerunning the sweep under its name reuses the
    # finished run and finishes the cancelled one from where it stopped.
    slow = copy.deepcopy(TINY_RESERVOIR)
    set_path(slow, "numerics.duration", 3.0)
    case = tmp_path / "case.json"
    case.write_text(json.dumps(slow))
    args = ["sweep", str(case), "--vary", "water_level=7.80,7.95", "--name", "sw-finish",
            "--out", str(tmp_path / "sw"), "--no-progress", "--server", server.address]
    first = subprocess.Popen([sys.executable, "-m", "slidewave", *args], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, cwd=ROOT)
    c = Client(server.address)
    cancelled = None
    deadline = time.monotonic() + 120
    while cancelled is None and time.monotonic() < deadline:
        running = [j for j in c.list(label="sweep=sw-finish") if j.state == "RUNNING"]
        for ev in c.watch(running[0].id) if running else []:
            if ev.sample is not None and ev.sample.time >= 0.5:
                cancelled = c.cancel(running[0].id).id
                break
        time.sleep(0.05)
    out, err = first.communicate(timeout=120)
    assert cancelled is not None and first.returncode == 1, out + err
    rows = list(csv.DictReader(open(tmp_path / "sw" / "sweep.csv")))
    assert sorted(r["status"] for r in rows) == ["CANCELLED", "SUCCEEDED"], rows
    kept = {r["job"] for r in rows if r["status"] == "SUCCEEDED"}
    stopped_at = c.get(cancelled).summary.simulated_time
    assert 0.5 <= stopped_at < 3.0

    p = cli(server, *args[:-2])
    assert p.returncode == 0, p.stderr + p.stdout
    assert f"job {cancelled} was cancelled at t = {stopped_at:.4g} s; job " in p.stdout
    rows = list(csv.DictReader(open(tmp_path / "sw" / "sweep.csv")))
    assert {r["status"] for r in rows} == {"SUCCEEDED"}
    assert kept <= {r["job"] for r in rows}  # the finished run is reused
    (fin,) = [r["job"] for r in rows if r["job"] not in kept]
    job = c.get(fin)
    assert job.continues == cancelled and job.summary.simulated_time == 3.0
    assert all(float(r["max_runup"]) > 0 for r in rows)
    # A third run finds every run done: no new job.
    p = cli(server, *args[:-2])
    assert p.returncode == 0, p.stderr + p.stdout
    assert {r["job"] for r in csv.DictReader(open(tmp_path / "sw" / "sweep.csv"))} == kept | {fin}
    assert len(c.list(label="sweep=sw-finish")) == 3


def test_a_cancelled_run_is_finished_along_a_chain_or_run_again_without_a_checkpoint():
    # What sweep and safe-level do with a run they find CANCELLED, against a
    # stand-in for the server: each cancelled job is continued by the next
    # (request ids RID-finish1, -finish2, ...); one cancelled before it ran has
    # no checkpoint to continue from and is run afresh.
    from types import SimpleNamespace as NS

    from slidewave.__main__ import _finished_if_cancelled
    from slidewave.errors import Conflict

    def job(i, state, t=1.0):
        return NS(id=i, state=state, summary=NS(simulated_time=t))

    class Server:
        def __init__(self, answers):
            self.answers, self.calls = answers, []

        def submit(self, sc, request_id, labels, continue_job=""):
            self.calls.append((request_id, continue_job))
            answer = self.answers.pop(0)
            if isinstance(answer, Exception):
                raise answer
            return answer

    said = []
    srv = Server([job("b", "CANCELLED", 2.0), job("c", "QUEUED")])
    got = _finished_if_cancelled(srv, job("a", "CANCELLED"), {}, "rid", {}, said.append)
    assert got.id == "c"
    assert srv.calls == [("rid-finish1", "a"), ("rid-finish2", "b")]
    assert said == ["job a was cancelled at t = 1 s; job b runs it on from there",
                    "job b was cancelled at t = 2 s; job c runs it on from there"]
    no_checkpoint = Conflict("FAILED_PRECONDITION",
                             "continue_job: job a has no checkpoint in its result to continue from")
    srv = Server([no_checkpoint, job("d", "QUEUED")])
    said = []
    assert _finished_if_cancelled(srv, job("a", "CANCELLED", 0.0), {}, "r" * 64, {},
                                  said.append).id == "d"
    assert srv.calls == [("r" * 54 + "-finish1", "a"), ("r" * 54 + "-again1", "")]
    assert said == ["job a was cancelled before it ran; job d runs it"]
    # Anything else is the caller's to report; a job not cancelled is left alone.
    srv = Server([Conflict("FAILED_PRECONDITION", "continue_job: job a is RUNNING")])
    with pytest.raises(Conflict):
        _finished_if_cancelled(srv, job("a", "CANCELLED"), {}, "rid", {}, said.append)
    srv = Server([])
    assert _finished_if_cancelled(srv, job("e", "SUCCEEDED"), {}, "rid", {}, said.append).id == "e"
    assert srv.calls == []


def test_scenario_helpers():
    base = json.loads(json.dumps(TINY_RESERVOIR))
    s = apply_settings(base, ["site.water_level=7.9", "landslides[0].layer.volume=5e-1"])
    assert s["site"]["water_level"] == 7.9 and s["landslides"][0]["layer"]["volume"] == 0.5
    assert base["site"]["water_level"] == 7.87  # a copy
    r = reservoir(ROOT / "cases/pontesei.json", water_level=795, volume=2e6, width=400,
                  rheology="debris-flow")
    assert r["site"]["water_level"] == 795
    assert r["landslides"][0]["layer"] == {"bank": "slide_bank", "z_bottom": 790, "z_top": 890,
                                           "volume": 2e6, "width": 400}
    assert r["materials"][1]["rheology"]["yield_stress"] == 500
    with pytest.raises(ValueError):
        reservoir(ROOT / "cases/pontesei.json", 795, 2e6, 400, rheology="nonsense")


# A box thrown into a small tank: about a second of wall time.
TINY_BODY = {
    "name": "tiny-body",
    "domain": {"lower": {"x": 0, "z": 0}, "upper": {"x": 1, "z": 1}},
    "materials": [{"name": "water", "density": 1000}],
    "fluids": [{"rectangle": {"lower": {"x": 0, "z": 0}, "upper": {"x": 1, "z": 0.3}}}],
    "bodies": [{"name": "block", "model": "BODY_PARTICLES", "density": 1500,
                "shapes": [{"box": {"center": {"x": 0.3, "z": 0.5}, "width": 0.1, "height": 0.2}}],
                "velocity": {"x": 1, "z": -1}, "spin": 2}],
    "numerics": {"dx": 0.02, "duration": 0.5},
    "output": {"snapshot_interval": 0.25, "probe_interval": 0.01},
}


def test_body_samples_stream_and_match_the_hdf5_series(server, tmp_path):
    c = Client(server.address)
    c.wait_ready(10)
    job = c.submit(TINY_BODY)
    assert c.wait(job.id, timeout=300).state == "SUCCEEDED"
    samples = [e.sample for e in c.watch(job.id) if e.kind == "sample"]
    assert samples and all(s.bodies.shape == (1, 11) for s in samples)
    out = c.download(job.id, tmp_path / "b.h5")
    with Result(out) as r:
        assert r.bodies.shape == (len(samples), 1, 9)
        np.testing.assert_array_equal(r.bodies[:, 0, :], np.array([s.bodies[0, :9] for s in samples]))
        np.testing.assert_array_equal(r.body_kinetic_energy[:, 0], [s.bodies[0, 9] for s in samples])
        # Streamed too (since 2026-12-25, thirteenth session): the box meets the
        # tank's bottom, whose contact takes some of its energy (-16 J/m).
        np.testing.assert_array_equal(r.body_contact_work[:, 0], [s.bodies[0, 10] for s in samples])
        assert r.body_contact_work[-1, 0] < 0
        # It fell: into the water, below its start, and slowed by it.
        assert r.bodies[-1, 0, 1] < 0.3
        assert "body block: from (0.3" in _summary(r, None)
        # The energy budget counts the body and its contacts' work (none until
        # it meets a wall: 0, never NaN).
        assert r.body_contact_work.shape == (len(samples), 1)
        assert np.all(np.isfinite(r.body_contact_work)) and r.body_contact_work[0, 0] == 0
        assert "J/m of kinetic energy at the start" in _summary(r, None)
        assert "taken by the bodies' contacts" in _summary(r, None)
        # The fluid's energy budget streams too (since 2026-12-25, fourteenth
        # session), each value the HDF5 series' to the bit (Client.energy: the
        # samples' series); the box's particles are boundaries whose
        # extrapolated pressure does work.
        from slidewave.types import ENERGY_FIELDS
        energy = c.energy(job.id)
        np.testing.assert_array_equal(energy.time, r.time)
        for name in ("kinetic_energy",) + ENERGY_FIELDS:
            np.testing.assert_array_equal(energy[name], getattr(r, name), err_msg=name)
        assert np.any(r.wall_work != 0) and np.any(r.internal_energy != 0)
        assert "put in by the boundaries' pressure" in _summary(r, None) or \
            "taken out by the boundaries' pressure" in _summary(r, None)
        snap = r.snapshot(-1)
        series = c.bodies(job.id)
        np.testing.assert_array_equal(series.bodies[:, 0, :9], r.bodies[:, 0, :])
        # The lattice points strictly inside the 0.1 x 0.2 m box: 4 x 10 (the
        # columns at x = 0.25 and 0.35 lie on its edges).
        assert (snap.kind == 3).sum() == 40
    # `slidewave watch --events --json` prints them, the bodies' rows too (it
    # failed on the bodies' 2-D array until the fourteenth session of 2026-12-25).
    res = cli(server, "watch", job.id, "--events", "--json")
    assert res.returncode == 0, res.stderr
    printed = [json.loads(line) for line in res.stdout.splitlines()]
    streamed = [e["sample"] for e in printed if e["kind"] == "sample"]
    assert len(streamed) == len(samples)
    assert streamed[-1]["wall_work"] == samples[-1].wall_work.tolist()
    assert streamed[-1]["bodies"] == samples[-1].bodies.tolist()
    res = cli(server, "plot", job.id, "--out", str(tmp_path / "plots"), "--json")
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "plots" / "bodies.png").stat().st_size > 1000


def test_safe_level_grid_then_bisection_finds_the_threshold():
    from slidewave.safety import Evaluation, highest_safe_level

    # Synthetic, monotone: the wave reaches level + 90 m; the crest is at 880 m.
    calls = []

    def evaluate(levels):
        calls.append(list(levels))
        return [Evaluation(z, z + 90.0, 0.0, z + 90.0 <= 880.0) for z in levels]

    r = highest_safe_level(evaluate, 770.0, 800.0, 0.5, 880.0)
    assert calls[0] == [770.0, 777.5, 785.0, 792.5, 800.0]  # the grid, at once
    assert all(len(c) == 1 for c in calls[1:])              # then one by one
    assert r.safe_level <= 790.0 < r.unsafe_level
    assert r.unsafe_level - r.safe_level <= 0.5
    assert len(r.evaluations) == 5 + 4  # 7.5 m between 785 and 792.5, halved to <= 0.5 m
    assert r.monotone
    # The whole range safe, or none of it: the grid alone.
    r = highest_safe_level(evaluate, 700.0, 780.0, 1.0)
    assert r.unsafe_level is None and r.safe_level == 780.0 and len(r.evaluations) == 5
    r = highest_safe_level(evaluate, 795.0, 800.0, 1.0)
    assert r.safe_level is None and r.unsafe_level == 795.0 and len(r.evaluations) == 5
    # Not monotone: safe below 775 m and again in 784-790 m. The grid shows it,
    # and the answer is the conservative one, below the lowest unsafe level.
    odd = highest_safe_level(
        lambda levels: [Evaluation(z, 0.0, 0.0, z < 775.0 or 784.0 <= z <= 790.0) for z in levels],
        770.0, 800.0, 0.5)
    assert not odd.monotone
    assert 774.5 <= odd.safe_level < 775.0 <= odd.unsafe_level <= 775.5
    with pytest.raises(ValueError):
        highest_safe_level(evaluate, 800.0, 770.0, 1.0)
    with pytest.raises(ValueError):
        highest_safe_level(evaluate, 770.0, 800.0, 0.0)


def test_safe_level_rounds_of_several_levels_need_fewer_rounds_for_the_same_answer():
    # --parallel K: after the grid, each round runs up to K levels at once and
    # keeps the part of the bracket between its highest safe and lowest unsafe
    # level. The answer is bisection's to the tolerance, in fewer rounds; K = 1
    # is bisection, level for level.
    from slidewave.safety import (Evaluation, highest_safe_level, refinement_at_most,
                                  round_levels)

    for threshold in (785.3, 786.01, 789.999, 792.4):
        def evaluate(levels, calls):
            calls.append(list(levels))
            return [Evaluation(z, z, 0.0, z <= threshold) for z in levels]

        bis_calls, par_calls = [], []
        bis = highest_safe_level(lambda lv: evaluate(lv, bis_calls), 770.0, 800.0, 0.1, 880.0)
        par = highest_safe_level(lambda lv: evaluate(lv, par_calls), 770.0, 800.0, 0.1, 880.0,
                                 per_round=4)
        for r in (bis, par):
            assert r.safe_level <= threshold < r.unsafe_level
            assert r.unsafe_level - r.safe_level <= 0.1
            assert r.monotone
        assert par_calls[0] == bis_calls[0]  # the same grid
        # 7.5 m to 0.1 m: bisection halves it 7 times (one run each); rounds of
        # 4 cut it into 5 parts: 1.5, 0.3, 0.06 m, three rounds.
        assert (bis.rounds, bis.refined_runs) == (7, 7)
        assert all(len(c) == 1 for c in bis_calls[1:])
        assert par.rounds == 3 and len(par_calls) == 1 + 3
        assert all(len(c) <= 4 for c in par_calls[1:])
        assert par.refined_runs == sum(len(c) for c in par_calls[1:]) == len(par.evaluations) - 5
        # The plan's "at most" bounds what the searches took.
        assert refinement_at_most(770.0, 800.0, 5, 0.1) == (7, 7)
        runs, rounds = refinement_at_most(770.0, 800.0, 5, 0.1, 4)
        assert rounds == 3 and par.refined_runs <= runs
    # The last round takes no more levels than the bracket needs.
    assert round_levels(10.0, 10.25, 0.1, 8) == [10.0 + 0.25 / 3, 10.0 + 0.5 / 3]
    assert round_levels(10.0, 11.0, 0.1, 1) == [10.5]  # the midpoint, as bisection's
    # A round that is not monotone (its first round: unsafe at 786.5 m, safe at
    # 788 m) keeps the conservative part: below its lowest unsafe level.
    odd = highest_safe_level(
        lambda levels: [Evaluation(z, 0.0, 0.0, z < 786.0 or 787.5 <= z <= 788.5)
                        for z in levels], 770.0, 800.0, 0.1, per_round=4)
    assert not odd.monotone
    assert 785.9 <= odd.safe_level < 786.0 <= odd.unsafe_level <= 786.1
    with pytest.raises(ValueError, match="--parallel 0"):
        highest_safe_level(lambda lv: [], 770.0, 800.0, 1.0, per_round=0)


def test_the_run_up_plot_knows_the_top_of_each_bank():
    # slidewave plot draws each bank's top above its still water, so that a run-up
    # flattened by the rim reads as the rim: the site bank's highest ground point,
    # or the probe line's, above the probe's still-water level.
    from slidewave.__main__ import _scenario_names as _material_names
    from slidewave.safety import bank_tops

    case = copy.deepcopy(TINY_RESERVOIR)
    case["probes"]["runup"].append({"line": [{"x": 4, "z": 7}, {"x": 5, "z": 9.5}],
                                    "still_water_level": 7.5})
    case["probes"]["runup"].append({"bank": "slide_bank"})
    assert bank_tops(case) == pytest.approx([8.8 - 7.87, 9.5 - 7.5, 9.0 - 7.87])
    assert bank_tops(SMALL_DAMBREAK) == []
    assert _material_names(case) == ["water", "slide"]
    assert _material_names({"materials": [{"density": 1000}]}) == ["material0"]


def test_the_elevation_reached_is_the_summarys_still_water_plus_the_run_up():
    # sweep and safe-level read it from the job summary; a summary from a server
    # without runup_still_water_level falls back to the scenario's levels.
    from slidewave.safety import reached_elevation
    from slidewave.types import JobSummary

    s = JobSummary(max_runup=np.array([12.5]), runup_still_water_level=np.array([787.0]))
    assert reached_elevation(s, {}) == 799.5
    s.max_runup = np.array([-np.inf])  # the bank stayed dry
    assert reached_elevation(s, {}) == 787.0
    old = JobSummary(max_runup=np.array([12.5]))
    assert reached_elevation(old, TINY_RESERVOIR) == 7.87 + 12.5
    line_probe = {"probes": {"runup": [{"line": [], "still_water_level": 3.0}]}}
    assert reached_elevation(old, line_probe) == 15.5
    assert np.isnan(reached_elevation(JobSummary(), TINY_RESERVOIR))


def test_safe_level_names_a_thin_overtopping_in_particles():
    # At a screening dx one particle thrown over the rim is 16 m2/m (dx = 4 m) while
    # the run-up probe, which reads only water with neighbours, stays below it: the
    # table says how many particles the volume is, when they are few.
    from slidewave.__main__ import _level_line
    from slidewave.safety import Evaluation

    one = Evaluation(770.0, 865.15, 16.0, True, "j1", "SUCCEEDED", 1.0)
    assert "overtopping       16 m2/m (1 particle) -> safe  (j1)" in _level_line(one)
    two = Evaluation(770.0, 865.15, 31.9, True, "j1", "SUCCEEDED", 1.994)
    assert "(2 particles)" in _level_line(two)
    many = Evaluation(800.0, 882.0, 880.0, False, "j2", "SUCCEEDED", 55.0)
    assert "particle" not in _level_line(many) and "UNSAFE" in _level_line(many)
    dry = Evaluation(760.0, 853.0, 0.0, True, "j3", "SUCCEEDED", 0.0)
    assert "particle" not in _level_line(dry)


def test_safe_level_counts_a_run_up_capped_below_the_elevation_asked_as_unsafe():
    # Pontesei at 787 m reaches the 880 m rim (run-up 95.87 m, the bank's top 93 m
    # above the lake): safe against no elevation above the rim, since the section
    # cannot show the wave stays under one; against 870 m it is unsafe anyway.
    from slidewave.__main__ import _level_line
    from slidewave.safety import Evaluation, judge
    assert judge(882.87, 740.0, 95.87, 93.0, 2.0, 890.0) == (False, 880.0, True)
    assert judge(882.87, 740.0, 95.87, 93.0, 2.0, 870.0) == (False, 880.0, False)
    assert judge(866.2, 0.0, 79.2, 100.0, 2.0, 870.0) == (True, None, False)  # 1e6 m3 at 787 m
    assert judge(866.2, 0.0, 79.2, 100.0, 2.0, 860.0) == (False, None, False)
    assert judge(787.0, 0.0, float("-inf"), 93.0, 2.0, 800.0) == (True, None, False)  # dry
    e = Evaluation(787.0, 882.87, 740.0, False, "j", "SUCCEEDED", 185.0, 880.0, True)
    assert "the top of the bank (880.00 m), below the elevation asked: undecided" in _level_line(e)


def test_safe_level_names_a_level_the_server_refuses_and_submits_none_of_its_batch(server,
                                                                                    tmp_path):
    # --between reaching above the rims (8.8 and 9.0 m): the first pass's levels
    # are checked before any is submitted; the search stops naming the level
    # and the reason, exit 2, with no job of it.
    case = copy.deepcopy(TINY_RESERVOIR)
    path = tmp_path / "case.json"
    path.write_text(json.dumps(case))
    p = cli(server, "safe-level", str(path), "--between", "7.6:9.2", "--max-elevation", "8.5",
            "--name", "above-rim", "--no-progress")
    assert p.returncode == 2, p.stderr + p.stdout
    assert "the server refuses the scenario at these levels" in p.stderr, p.stderr
    assert ("  water_level=9.2: scenario.site.water_level: is 9.2 m, above both rims of the "
            "ground (left 9 m, right 8.8 m): it must be below the lower, 8.8 m") in p.stderr, p.stderr
    assert "water_level=7.6" not in p.stderr and "water_level=8.4" not in p.stderr
    assert Client(server.address).list(label="safe-level=above-rim") == []


def test_safe_level_dry_run_prints_the_checked_first_pass_and_submits_nothing(server, tmp_path):
    # --dry-run: the grid's levels checked by the server (particles, fewest
    # steps), the most bisection runs after them (a grid interval of 0.2 m
    # halved until within 0.05 m: 3 in floating point, the interval being
    # 0.20000000000000018 m), and no job. The real search of the same range
    # takes no more (test_cli_safe_level_on_a_still_lake's evaluations).
    path = tmp_path / "case.json"
    path.write_text(json.dumps(TINY_RESERVOIR))
    p = cli(server, "safe-level", str(path), "--between", "7.6:8.4", "--max-elevation", "8.5",
            "--tolerance", "0.05", "--name", "dry-level", "--dry-run", "--json")
    assert p.returncode == 0, p.stderr + p.stdout
    plan = json.loads(p.stdout)
    c = Client(server.address)
    assert [g["water_level"] for g in plan["grid"]] == [7.6, 7.8, 8.0, 8.2, 8.4]
    for g in plan["grid"]:
        sc = copy.deepcopy(TINY_RESERVOIR)
        sc["site"]["water_level"] = g["water_level"]
        v = c.validate(sc)
        assert (g["fluid_particles"], g["estimated_steps"]) == (v.fluid_particles, v.estimated_steps)
    assert plan["bisection_runs_at_most"] == 3
    from slidewave.safety import Evaluation, highest_safe_level
    for threshold in (7.61, 7.75, 7.95, 8.13, 8.39):  # a synthetic wave: safe below it
        runs = highest_safe_level(lambda levels: [Evaluation(lv, lv, 0.0, lv < threshold, "", "")
                                                  for lv in levels], 7.6, 8.4, 0.05, 8.5, 5)
        assert len(runs.evaluations) - 5 <= 3
    assert c.list(label="safe-level=dry-level") == []
    assert plan["server"]["running"] == 0 and plan["server"]["slots"] == 1
    # With a job running, the plan says what its runs would wait behind.
    busy = c.submit(apply_settings(copy.deepcopy(TINY_RESERVOIR), ["numerics.duration=60"]))
    deadline = time.time() + 30
    while c.get(busy.id).state != "RUNNING" and time.time() < deadline:
        time.sleep(0.1)
    p = cli(server, "safe-level", str(path), "--between", "7.6:8.4", "--max-elevation", "8.5",
            "--tolerance", "0.05", "--name", "dry-level", "--dry-run")
    c.cancel(busy.id)
    assert p.returncode == 0, p.stderr + p.stdout
    assert "the server runs 1 job at a time on " in p.stdout, p.stdout
    assert (" cores, 1 running and 0 queued now (every client's; those queued at these runs' "
            "priority or higher start first)") in p.stdout, p.stdout


def test_safe_level_parallel_runs_its_rounds_side_by_side_with_the_same_answer(server, tmp_path):
    # --parallel 3 on the still lake of test_cli_safe_level_on_a_still_lake:
    # the plan says its rounds, the search submits each round's levels at
    # once (their jobs overlap in the queue), and the answer is 8.0 m to
    # within a particle and the tolerance, as bisection's.
    case = copy.deepcopy(TINY_RESERVOIR)
    del case["landslides"]
    case["numerics"]["duration"] = 0.2
    path = tmp_path / "lake.json"
    path.write_text(json.dumps(case))
    common = ["safe-level", str(path), "--between", "7.6:8.4", "--max-elevation", "8.0",
              "--tolerance", "0.05", "--parallel", "3"]
    plan = json.loads(cli(server, *common, "--name", "lake-par", "--dry-run", "--json").stdout)
    assert (plan["levels_per_round"], plan["rounds_at_most"]) == (3, 2)
    assert plan["bisection_runs_at_most"] <= 6  # 0.2 m: 3 levels, then at most 3 more
    p = cli(server, *common, "--name", "lake-par", "--out", str(tmp_path / "sl"))
    assert p.returncode == 0, p.stderr + p.stdout
    assert "round 1: 3 levels side by side (--parallel)" in p.stdout, p.stdout
    r = json.loads(cli(server, *common, "--name", "lake-par", "--json").stdout)  # the same runs
    assert r["per_round"] == 3 and 1 <= r["rounds"] <= 2
    assert r["refined_runs"] == len(r["evaluations"]) - 5
    assert abs(r["safe_level"] - 8.0) <= 0.05 + 0.05 and r["unsafe_level"] - r["safe_level"] <= 0.05
    jobs = Client(server.address).list(label="safe-level=lake-par")
    assert len(jobs) == len(r["evaluations"])
    md = (tmp_path / "sl" / "safe-level.md").read_text()
    assert f"then {r['rounds']} round" in md and "of up to 3 levels side by side" in md, md
    bad = cli(server, *common[:-1], "0")
    assert bad.returncode == 2 and "--parallel 0: must be from 1 (bisection) to 32" in bad.stderr


def test_safe_level_runs_as_many_levels_a_round_as_the_server_runs_jobs_at_once():
    # The default --parallel: the server's slots (in its own process or as
    # Slurm batch jobs), at most 32; bisection where the server does not say.
    from types import SimpleNamespace as NS

    from slidewave.__main__ import _levels_per_round

    asked = NS(parallel=None)
    assert _levels_per_round(asked, None)[0] == 1
    assert _levels_per_round(asked, NS(executor="local", slots=1, cores=32)) == (
        1, "the server runs 1 job at a time")
    assert _levels_per_round(asked, NS(executor="local", slots=2, cores=2)) == (
        2, "the server runs 2 jobs at a time")
    assert _levels_per_round(asked, NS(executor="slurm", slots=12, cores=2)) == (
        12, "the server runs 12 jobs at a time as Slurm batch jobs")
    assert _levels_per_round(asked, NS(executor="slurm", slots=500, cores=2))[0] == 32
    assert _levels_per_round(NS(parallel=5), NS(executor="local", slots=1, cores=2)) == (
        5, "--parallel")


def test_safe_level_judges_by_a_gauge_where_asked():
    # --gauge-below NAME=Z: unsafe where that gauge's highest surface rises
    # above Z (a dry gauge, NaN, is within it); --max-elevation may then be
    # left out (no limit on the run-up bank, and no "undecided" capped run).
    from types import SimpleNamespace as NS

    from slidewave.safety import (gauge_maxima, gauges_over_limits, judge,
                                  parse_gauge_limits)

    names = ["lake", "road", "gauge2"]
    assert parse_gauge_limits(["road=805", "gauge2=790.5"], names) == {"road": 805.0,
                                                                        "gauge2": 790.5}
    for bad, why in (("road", "expected NAME=Z"), ("house=1", "no gauge 'house' in the case "
                     "(its gauges: lake, road, gauge2)"), ("road=x", "'x' is not an elevation"),
                     ("road=inf", "must be finite")):
        with pytest.raises(ValueError, match=re.escape(why)):
            parse_gauge_limits([bad], names)
    with pytest.raises(ValueError, match="given twice"):
        parse_gauge_limits(["road=1", "road=2"], names)
    with pytest.raises(ValueError, match=re.escape("none: the case has no probes.gauges")):
        parse_gauge_limits(["road=1"], [])
    summary = NS(gauge_names=["lake", "road", "gauge2"], max_gauge=[791.0, float("nan"), 792.0])
    limits = {"road": 805.0, "gauge2": 791.5}
    m = gauge_maxima(summary, limits)
    assert math.isnan(m["road"]) and m["gauge2"] == 792.0
    assert gauges_over_limits(m, limits) == ["gauge2"]
    assert gauges_over_limits(m, {"road": 805.0}) == []  # dry: within its limit
    # judge: a run-up capped at the bank's top is undecided only against a bank limit.
    assert judge(880.0, 0.0, 93.0, 93.0, 2.0, None) == (True, 880.0, False)
    assert judge(880.0, 0.0, 93.0, 93.0, 2.0, 890.0) == (False, 880.0, True)
    assert judge(850.0, 0.0, 63.0, 93.0, 2.0, None, gauges_over=True)[0] is False
    assert judge(850.0, 5.0, 63.0, 93.0, 2.0, None, no_overtopping=True)[0] is False
    assert judge(850.0, 0.0, 63.0, 93.0, 2.0, 860.0)[0] is True
    # A dry gauge is null in --json, which stays strict JSON.
    from slidewave.safety import Evaluation, SafeLevelSearch
    search = SafeLevelSearch(770.0, 800.0, None, 1.0, [Evaluation(780.0, 850.0, 0.0, True,
                                                                  gauges={"road": m["road"]})])
    assert json.loads(json.dumps(search.to_dict(), allow_nan=False))["evaluations"][0][
        "gauges"] == {"road": None}
    # In words, as the command prints them.
    from slidewave.__main__ import _limits_text
    assert _limits_text(NS(max_elevation=880.0, gauge_limits={"road": 805.0},
                           no_overtopping=True)) == (
        "the wave at or below 880 m, gauge road at or below 805 m and no overtopping")
    assert _limits_text(NS(max_elevation=None, gauge_limits=None, gauge_below=["road=805"],
                           no_overtopping=False)) == "gauge road at or below 805 m"


def _still_lake_search(tmp_path, name: str, gauges: list | None = None) -> list[str]:
    """safe-level's arguments for TINY_RESERVOIR without its slide (a lake at
    rest for 0.2 s, with `gauges`), searched over 7.6-8.4 m to 0.05 m."""
    case = copy.deepcopy(TINY_RESERVOIR)
    del case["landslides"]
    case["numerics"]["duration"] = 0.2
    if gauges:
        case["probes"]["gauges"] = gauges
    path = tmp_path / "lake.json"
    path.write_text(json.dumps(case))
    return ["safe-level", str(path), "--between", "7.6:8.4", "--tolerance", "0.05", "--name", name]


def _expect_the_still_lakes_answer(server, tmp_path, common, limit, reading, column) -> dict:
    """The still lake's search (_still_lake_search) against 8.0 m by `limit`
    (a flag and its value): the answer is 8.0 m to within the tolerance and a
    particle (dx = 0.05 m), and every run reads the lake at its filling level
    (`reading` of its --json evaluation, `column` of the safe-level.csv its run
    with --out DIR/sl wrote) and is safe where that is at or below 8.0 m.
    Returns the --json result."""
    r = json.loads(cli(server, *common, *limit, "--json").stdout)
    assert abs(r["safe_level"] - 8.0) <= 0.05 + 0.05, r["safe_level"]
    for e in r["evaluations"]:
        assert e["safe"] == (reading(e) <= 8.0)
        assert abs(reading(e) - e["level"]) <= 0.05  # the lake stands at its level
    rows = list(csv.DictReader(open(tmp_path / "sl" / "safe-level.csv")))
    assert all(abs(float(x[column]) - float(x["water_level"])) <= 0.05 for x in rows)
    return r


def test_cli_safe_level_without_overtopping_stops_a_run_at_the_first_water_past_a_crest(
        server, tmp_path):
    # A crest probe on the still lake's opposite bank where the ground is at
    # 8.0 m: water lies past it from the start exactly where the filling is
    # above 8.0 m, so --no-overtopping answers 8.0 m to the tolerance and a
    # particle, each unsafe run stopped at its first sample (since
    # 2026-12-25: before, judged by the end's overtopping, every run whole),
    # and --full-runs gives the same answer from whole runs.
    from slidewave.safety import stop_limits

    common = _still_lake_search(tmp_path, "lake-crest")
    case = json.loads(Path(common[1]).read_text())
    x = 3.4 + (8.0 - 7.3) * 2.2 / 1.5  # the opposite bank's ground at 8.0 m
    case["probes"]["crests"] = [{"x": x, "name": "shore"}]
    Path(common[1]).write_text(json.dumps(case))
    assert stop_limits(case, None, {}, {}, no_overtopping=True) == {
        "overtopping_above": [{"probe": "shore", "volume": 0.0}]}
    assert stop_limits(case, None, {}, {}) is None
    early = json.loads(cli(server, *common, "--no-overtopping", "--json").stdout)
    whole = json.loads(cli(server, *common[:-1], "lake-crest-whole", "--no-overtopping",
                           "--full-runs", "--json").stdout)
    assert early["safe_level"] == whole["safe_level"]
    assert abs(early["safe_level"] - 8.0) <= 0.05 + 0.05, early["safe_level"]
    assert [e["level"] for e in early["evaluations"]] == [e["level"] for e in whole["evaluations"]]
    unsafe = [e for e in early["evaluations"] if not e["safe"]]
    assert unsafe and all(e["stopped_at"] == 0.0 and e["overtopping"] > 0 for e in unsafe)
    assert all(e["stopped_at"] is None and e["overtopping"] == 0.0
               for e in early["evaluations"] if e["safe"])
    assert all(e["stopped_at"] is None for e in whole["evaluations"])
    job = Client(server.address).get(unsafe[0]["job"])
    assert job.summary.stopped.startswith("probes.stop_when.overtopping_above[0]: "), \
        job.summary.stopped
    assert "of water had passed crest 'shore', above probes.stop_when's 0 m2/m, at t = 0 s" in \
        job.summary.stopped
    # The most that was past the crest at any sample, here all there ever was.
    assert list(job.summary.max_overtopping) == list(job.summary.overtopping)
    assert job.summary.max_overtopping[0] > 0 and job.summary.max_overtopping_time[0] == 0.0


def test_a_run_stopped_at_its_first_water_over_a_crest_is_not_called_spray():
    # cases/dam-overtopping.json, measured 2026-12-25: the runs that stopped at
    # the first particle over the dam (16 m2/m) had 403-1,270 m2/m over it
    # whole; the note on thin overtopping (spray?) is for whole runs only.
    from slidewave.__main__ import _thin_overtopping
    from slidewave.safety import Evaluation

    whole = Evaluation(737.5, 796.9, 32.0, False, overtopping_particles=2.0)
    stopped = Evaluation(755.0, 804.0, 16.0, False, overtopping_particles=1.0, stopped_at=39.0)
    lots = Evaluation(790.0, 805.9, 1270.0, False, overtopping_particles=79.4)
    dry = Evaluation(720.0, 775.3, 0.0, True)
    assert _thin_overtopping([stopped, lots, whole, dry]) == ([whole], [stopped])


def test_status_gives_the_most_water_past_a_crest_where_it_flowed_back():
    import numpy as np

    from slidewave.__main__ import _probe_lines
    from slidewave.types import JobSummary

    s = JobSummary(overtopping=np.array([0.0, 5.0]), crest_names=["rim", "dam"],
                   max_overtopping=np.array([12.0, 5.0]),
                   max_overtopping_time=np.array([16.0, 30.0]))
    assert _probe_lines(s, [], 2.0) == ["  overtopping past rim: 0 m2/m, at most 12 m2/m at t = 16 s",
                                        "  overtopping past dam: 5 m2/m"]
    assert s.overtopping_ever() == 17.0
    assert JobSummary(overtopping=np.array([3.0])).overtopping_ever() == 3.0  # an older server
    assert JobSummary().overtopping_ever() == 0.0


def test_cli_safe_level_by_a_gauge_on_a_still_lake(server, tmp_path):
    # No slide: the gauge in the lake reads the filling level, so the highest
    # level whose lake stays at or below 8.0 m there is 8.0 m to within the
    # tolerance and a particle, with no limit on the run-up bank.
    common = _still_lake_search(tmp_path, "lake-gauge", [{"name": "lake", "x": 3.2}])
    p = cli(server, *common, "--gauge-below", "lake=8.0", "--out", str(tmp_path / "sl"))
    assert p.returncode == 0, p.stderr + p.stdout
    assert "with gauge lake at or below 8 m, to 0.05 m" in p.stdout, p.stdout
    assert ", gauge lake 7.6" in p.stdout, p.stdout  # each run's reading
    r = _expect_the_still_lakes_answer(server, tmp_path, common, ["--gauge-below", "lake=8.0"],
                                       lambda e: e["gauges"]["lake"], "gauge lake")
    assert r["max_elevation"] is None
    md = (tmp_path / "sl" / "safe-level.md").read_text()
    assert "- The water's surface at gauge lake must stay at or below 8 m a.s.l.\n" in md, md
    assert "| gauge lake (m) |" in md and "The wave must stay" not in md
    # Refused before anything runs: an unknown gauge, and no criterion at all.
    bad = cli(server, *common, "--gauge-below", "road=805")
    assert bad.returncode == 2 and "no gauge 'road' in the case (its gauges: lake)" in bad.stderr
    bad = cli(server, *common)
    assert bad.returncode == 2 and "say what is safe" in bad.stderr


def test_cli_safe_level_stops_an_unsafe_levels_run_once_it_shows_it(server, tmp_path):
    # A level is unsafe once the lake's surface at the gauge passes 8.0 m: a
    # maximum that only grows, so its run ends at the first sample above it
    # (probes.stop_when), here the first of all, the lake standing at its
    # level. The answer is that of whole runs (--full-runs), and a stopped job
    # is finished by `slidewave continue` without the limit.
    from slidewave.safety import judge, stop_limits

    common = _still_lake_search(tmp_path, "lake-stop", [{"name": "lake", "x": 3.2}])
    early = json.loads(cli(server, *common, "--gauge-below", "lake=8.0", "--json").stdout)
    whole = json.loads(cli(server, *common[:-1], "lake-whole", "--gauge-below", "lake=8.0",
                           "--full-runs", "--json").stdout)
    assert early["safe_level"] == whole["safe_level"]
    assert abs(early["safe_level"] - 8.0) <= 0.1
    assert [e["level"] for e in early["evaluations"]] == [e["level"] for e in whole["evaluations"]]
    assert all(e["stopped_at"] is None for e in whole["evaluations"])
    unsafe = [e for e in early["evaluations"] if not e["safe"]]
    assert unsafe and all(e["stopped_at"] == 0.0 for e in unsafe), early["evaluations"]
    assert all(e["stopped_at"] is None for e in early["evaluations"] if e["safe"])
    c = Client(server.address)
    job = c.get(unsafe[0]["job"])
    assert job.state == "SUCCEEDED" and job.summary.simulated_time == 0.0
    assert "at gauge 'lake', above probes.stop_when's 8 m, at t = 0 s" in job.summary.stopped
    assert job.summary.max_gauge[0] > 8.0
    # Each level's line and the record say so.
    p = cli(server, *common, "--gauge-below", "lake=8.0", "--out", str(tmp_path / "sl"))
    assert p.returncode == 0, p.stderr
    assert "-> UNSAFE (run stopped at t = 0 s, unsafe by then)" in p.stdout, p.stdout
    md = (tmp_path / "sl" / "safe-level.md").read_text()
    assert "runs ended once they showed their level unsafe" in md, md
    rows = list(csv.DictReader(open(tmp_path / "sl" / "safe-level.csv")))
    assert {r["stopped_at"] for r in rows if r["safe"] == "0"} == {"0.0"}
    # slidewave status says why it stopped; continue runs it on without the limit.
    st = cli(server, "status", job.id)
    assert "stopped at t = 0 s of 0.2 s by probes.stop_when.gauge_above[0]: the water's surface reached" in \
        st.stdout, st.stdout
    on = cli(server, "continue", job.id, "--watch", "--json")
    assert on.returncode == 0, on.stderr
    done = json.loads(on.stdout)
    assert done["state"] == "SUCCEEDED" and done["summary"]["stopped"] == ""
    assert done["summary"]["simulated_time"] == pytest.approx(0.2)
    # The limits a search sets: the first run-up probe by its summary name,
    # each gauge and stretch (and each crest with --no-overtopping, below).
    case = json.loads(Path(common[1]).read_text())
    assert stop_limits(case, 8.5, {"lake": 8.0}, {"3:3.4": (3.4, 3.0, 8.1)}) == {
        "runup_above": [{"probe": "opposite_bank", "elevation": 8.5}],
        "gauge_above": [{"probe": "lake", "elevation": 8.0}],
        "water_above": [{"x1": 3.0, "x2": 3.4, "elevation": 8.1}]}
    assert stop_limits(case, None, {}, {}) is None
    # Against an elevation above the bank's 8.8 m top the run-up's limit is the
    # top less dx/2 (dx = 0.05 m): a wave past it is capped, which judge counts
    # unsafe (undecided), and one just below it is not.
    assert stop_limits(case, 9.5, {}, {}) == {
        "runup_above": [{"probe": "opposite_bank", "elevation": 8.775}]}
    still = case["site"]["water_level"]
    assert judge(8.7751, 0.0, 8.7751 - still, 8.8 - still, 0.05, 9.5) == (False, 8.8, True)
    assert judge(8.7749, 0.0, 8.7749 - still, 8.8 - still, 0.05, 9.5)[0]
    # A sweep of a case with its own stop limit: the runs it ended say when.
    case["probes"]["stop_when"] = {"gauge_above": [{"probe": "lake", "elevation": 8.0}]}
    path = tmp_path / "stopping.json"
    path.write_text(json.dumps(case))
    sw = cli(server, "sweep", str(path), "--vary", "water_level=7.9,8.1", "--out",
             str(tmp_path / "sw"))
    assert sw.returncode == 0, sw.stderr + sw.stdout
    assert "1 run ended by the case's stop limits (probes.stop_when)" in sw.stdout, sw.stdout
    rows = {float(r["water_level"]): r["stopped_at"]
            for r in csv.DictReader(open(tmp_path / "sw" / "sweep.csv"))}
    assert rows == {7.9: "", 8.1: "0.0"}, rows


def test_cli_safe_level_stops_a_run_capped_below_the_elevation_asked(server, tmp_path):
    # Against 9.5 m, above the opposite bank's 8.8 m top, a level whose lake
    # reaches the top is undecided (unsafe): its run stops once it gets there
    # (the limit is the top less dx/2), at the first sample for a lake at rest.
    # The answer and the levels run are those of --full-runs.
    common = _still_lake_search(tmp_path, "capped-stop")
    common[common.index("--between") + 1] = "8.3:8.78"
    early = json.loads(cli(server, *common, "--max-elevation", "9.5", "--json").stdout)
    whole = json.loads(cli(server, *common[:-1], "capped-whole", "--max-elevation", "9.5",
                           "--full-runs", "--json").stdout)
    assert early["safe_level"] == whole["safe_level"] and early["safe_level"] is not None
    assert [e["level"] for e in early["evaluations"]] == [e["level"] for e in whole["evaluations"]]
    assert all(e["stopped_at"] is None for e in whole["evaluations"])
    undecided = [e for e in early["evaluations"] if e["undecided"]]
    assert undecided and all(not e["safe"] for e in undecided), early["evaluations"]
    assert any(e["stopped_at"] == 0.0 for e in undecided), early["evaluations"]
    assert all(e["stopped_at"] is None for e in early["evaluations"] if e["safe"])
    job = Client(server.address).get(next(e["job"] for e in undecided if e["stopped_at"] == 0.0))
    assert "above probes.stop_when's 8.775 m, at t = 0 s" in job.summary.stopped, job.summary.stopped


def test_a_stopped_run_judged_safe_runs_again_whole():
    # A run a stop limit ended is unsafe by judge; should the client's reading
    # call one safe all the same (a column at a stretch's very edge), its level
    # runs again whole and that run's evaluation takes its place.
    from slidewave.__main__ import _whole_where_stopped_but_safe
    from slidewave.safety import Evaluation

    out = [Evaluation(750.0, 830.0, 0.0, True, "a"),
           Evaluation(760.0, 841.0, 0.0, False, "b", stopped_at=16.9),
           Evaluation(770.0, 839.0, 0.0, True, "c", stopped_at=17.2)]
    said, asked = [], []

    def whole(levels):
        asked.append(levels)
        return [Evaluation(770.0, 842.5, 0.0, False, "c-whole")]

    got = _whole_where_stopped_but_safe(out, lambda e: said.append(e.job), whole)
    assert asked == [[770.0]] and said == ["a", "b"]
    assert [e.job for e in got] == ["a", "b", "c-whole"] and not got[2].safe
    asked.clear()
    assert _whole_where_stopped_but_safe(out[:2], lambda e: None, whole) == out[:2]
    assert asked == []


def test_safe_level_judges_by_the_water_along_a_stretch_where_asked():
    # --water-below X=Z or X1:X2=Z: unsafe where the job's envelope (the
    # water's highest surface per column) rises above Z in the column holding
    # X, or in any column overlapping [X1, X2]; dry is within it.
    from types import SimpleNamespace as NS

    from slidewave.safety import Evaluation, parse_water_limits, water_maxima
    from slidewave.types import Envelope

    assert parse_water_limits(["400:500=850", "380=836.5", "520:450=900"], (0.0, 560.0)) == {
        "400:500": (400.0, 500.0, 850.0), "380": (380.0, 380.0, 836.5),
        "450:520": (450.0, 520.0, 900.0)}
    for bad, why in (("400:500", "expected X=Z or X1:X2=Z"), ("=850", "expected X=Z"),
                     ("a:b=850", "'a:b' is not X or X1:X2"), ("1:2:3=850", "not X or X1:X2"),
                     ("400=x", "'x' is not an elevation"), ("400=nan", "must be finite"),
                     ("inf=850", "finite"),
                     ("-10:50=850", "x must lie on the site's ground, from 0 to 560 m"),
                     ("500:600=850", "from 0 to 560 m")):
        with pytest.raises(ValueError, match=re.escape(why)):
            parse_water_limits([bad], (0.0, 560.0))
    with pytest.raises(ValueError, match=re.escape("400:500 given twice")):
        parse_water_limits(["400:500=850", "500:400=860"], (0.0, 560.0))
    # Columns of 2 m centred at 401, 403, ...: 10 columns from x = 400 to 420.
    nan = float("nan")
    e = Envelope(400.0 + 2.0 * np.arange(10) + 1.0,
                 np.array([nan, 830, 835, 841, nan, nan, 838, 850.5, nan, nan]),
                 np.zeros(10), 2.0, "water", 0.0)
    assert e.highest_between(400.0, 420.0) == 850.5
    assert e.highest_between(402.0, 407.9) == 841.0   # columns 1, 2 and 3
    assert e.highest_between(406.0, 406.0) == 841.0   # the column holding 406 m
    assert e.highest_between(407.999, 412.0) == 841.0  # column 3 overlaps, 4 and 5 dry
    assert math.isnan(e.highest_between(408.0, 411.9))  # dry columns only
    assert math.isnan(e.highest_between(430.0, 440.0))  # none there
    # Continued dry across a site (slidewave plot JOB draws it so).
    p = e.padded(395.0, 423.0)
    assert np.allclose(p.x, 395.0 + 2.0 * np.arange(15)) and p.x[3] == e.x[0]
    assert np.isnan(p.elevation[:3]).all() and np.isnan(p.elevation[-2:]).all()
    assert np.array_equal(p.elevation[3:13], e.elevation, equal_nan=True)
    assert np.array_equal(e.padded(401.0, 410.0).x, e.x)  # already covered
    limits = parse_water_limits(["402:407.9=840", "408:411=800", "413=850"])
    summary = NS(envelope=e)
    m = water_maxima(summary, limits)
    assert m["402:407.9"] == 841.0 and math.isnan(m["408:411"]) and m["413"] == 838.0
    with pytest.raises(RuntimeError, match=re.escape("the job's summary has no envelope")):
        water_maxima(NS(envelope=None), limits)
    assert water_maxima(NS(envelope=None), {}) == {}
    # Strict JSON: a dry reading is null.
    ev = Evaluation(780.0, 850.0, 0.0, True, water=m)
    assert json.loads(json.dumps(ev.to_dict(), allow_nan=False))["water"] == {
        "402:407.9": 841.0, "408:411": None, "413": 838.0}
    from slidewave.__main__ import _limits_text, _over_text
    args = NS(max_elevation=None, gauge_limits={}, water_limits=limits, no_overtopping=False)
    assert _limits_text(args) == ("the water at x = 402 to 407.9 m at or below 840 m, the water "
                                  "at x = 408 to 411 m at or below 800 m and the water at x = "
                                  "413 m at or below 850 m")
    assert _over_text(args, ev) == ["the water at x = 402 to 407.9 m reaches 841.00 m"]
    assert _limits_text(NS(max_elevation=880.0, gauge_limits=None, gauge_below=None,
                           water_limits=None, water_below=["400:500=850"],
                           no_overtopping=False)) == (
        "the wave at or below 880 m and the water at x = 400 to 500 m at or below 850 m")


def test_envelope_of_a_job_without_one_says_why():
    # A job not started, one running without an envelope so far (before its
    # first progress report, or a Slurm batch job on a server before
    # 2026-12-25), or one from a server before the summary had it.
    from types import SimpleNamespace as NS

    from slidewave.__main__ import _JobEnvelope
    for state, why in (("QUEUED", "it has not started"),
                       ("RUNNING", "it has not yet reported (its envelope so far comes with"),
                       ("SUCCEEDED", "a server before 2026-12-24 (seventh session)")):
        job = NS(state=state, summary=NS(envelope=None), so_far=None, progress=None)
        client = NS(with_scenario=lambda jid, job=job: (job, {}))
        with pytest.raises(ValueError, match=re.escape(f"job j1 ({state}) has no envelope in its "
                                                       f"summary: {why}")):
            _JobEnvelope(client, "j1")


def test_cli_safe_level_by_the_water_along_a_stretch_of_a_still_lake(server, tmp_path):
    # No slide, no gauge: the water over x = 3.0-3.4 m stands at the filling
    # level, so the highest level whose water stays at or below 8.0 m there is
    # 8.0 m to within the tolerance and a particle. Each job's summary carries
    # the envelope of its result file, its wet stretch.
    common = _still_lake_search(tmp_path, "lake-water")
    p = cli(server, *common, "--water-below", "3.0:3.4=8.0", "--out", str(tmp_path / "sl"))
    assert p.returncode == 0, p.stderr + p.stdout
    assert "with the water at x = 3 to 3.4 m at or below 8 m, to 0.05 m" in p.stdout, p.stdout
    assert ", water x=3:3.4 7.60 m" in p.stdout, p.stdout
    r = _expect_the_still_lakes_answer(server, tmp_path, common, ["--water-below", "3.0:3.4=8.0"],
                                       lambda e: e["water"]["3:3.4"], "water x=3:3.4")
    md = (tmp_path / "sl" / "safe-level.md").read_text()
    assert "- The water's surface at x = 3 to 3.4 m must stay at or below 8 m a.s.l." in md, md
    assert "| water x=3:3.4 (m) |" in md
    # The summary's envelope is the result file's, over the stretch it wetted.
    from slidewave.results import Result
    c = Client(server.address)
    job = c.get(r["evaluations"][0]["job"])
    got = job.summary.envelope
    assert got is not None and got.merged == 1 and got.material == "water"
    c.download(job.id, tmp_path / "r.h5")
    want = Result(tmp_path / "r.h5").envelope
    wet = np.nonzero(np.isfinite(want.elevation))[0]
    assert np.allclose(got.x, want.x[wet[0]:wet[-1] + 1], rtol=0, atol=1e-9)
    assert np.array_equal(got.elevation, want.elevation[wet[0]:wet[-1] + 1], equal_nan=True)
    # slidewave envelope JOB reads the same as the downloaded file (the
    # summary's stretch continued dry across the site), a file and a job side
    # by side; a job the server does not have is exit 5.
    by_job = json.loads(cli(server, "envelope", job.id, "--at", "3.2", "--at", "0.5",
                            "--json").stdout)
    by_file = json.loads(cli(server, "envelope", str(tmp_path / "r.h5"), "--at", "3.2", "--at",
                             "0.5", "--json").stdout)
    for key in ("at", "water_level", "material", "dx"):
        assert by_job[key] == by_file[key], key
    for key in ("elevation", "time"):
        assert by_job["highest"][key] == by_file["highest"][key], key
    for got_x, want_x in ((by_job["highest"]["x"], by_file["highest"]["x"]),
                          (by_job["wet_from"], by_file["wet_from"]),
                          (by_job["wet_to"], by_file["wet_to"])):
        assert got_x == pytest.approx(want_x, abs=1e-9)  # column centres, by another sum
    assert by_job["at"][1]["elevation"] is None and by_job["at"][1]["ground"] is not None
    both = cli(server, "envelope", job.id, str(tmp_path / "r.h5"), "--plot",
               str(tmp_path / "both.png"))
    assert both.returncode == 0 and both.stdout.count("the highest surface of the water") == 2
    assert (tmp_path / "both.png").stat().st_size > 1000
    assert cli(server, "envelope", "j0123456789abcdef").returncode == 5
    st = cli(server, "status", job.id)
    assert re.search(r"envelope: the water reached 7\.60 m at most .* wet from x = ", st.stdout), \
        st.stdout
    # Refused before anything runs: off the ground, and a bad form.
    bad = cli(server, *common, "--water-below", "9:10=8")
    assert bad.returncode == 2 and "x must lie on the site's ground, from 0 to 5.6 m" in bad.stderr
    bad = cli(server, *common, "--water-below", "3.2")
    assert bad.returncode == 2 and "expected X=Z or X1:X2=Z" in bad.stderr


def test_safe_level_vary_answers_for_each_slide_volume(server, tmp_path):
    # --vary slide.volume=...: one search per volume (each its own name, label
    # and files under DIR/<value>/), then a table of the answers; each search
    # is the one safe-level runs alone with --set slide.volume=V.
    path = tmp_path / "case.json"
    path.write_text(json.dumps(apply_settings(copy.deepcopy(TINY_RESERVOIR),
                                              ["numerics.duration=0.8"])))
    common = ["--between", "7.6:8.4", "--max-elevation", "8.6", "--tolerance", "0.2",
              "--grid", "3", "--name", "vol"]
    p = cli(server, "safe-level", str(path), *common, "--vary", "slide.volume=0.4,0.6",
            "--out", str(tmp_path / "sl"), "--no-progress")
    assert p.returncode == 0, p.stderr + p.stdout
    assert "== slide.volume=0.4\n" in p.stdout and "== slide.volume=0.6\n" in p.stdout
    assert "highest safe water level by slide.volume (the wave at or below 8.6 m):" in p.stdout
    rows = list(csv.DictReader(open(tmp_path / "sl" / "safe-levels.csv")))
    assert [float(r["slide.volume"]) for r in rows] == [0.4, 0.6]
    for r in rows:
        tag = f"slide.volume{float(r['slide.volume']):g}"
        assert r["search"] == f"vol-{tag}"
        assert (tmp_path / "sl" / tag / "safe-level.md").exists()
        line = f"  slide.volume={float(r['slide.volume']):g}: "
        assert line in p.stdout, p.stdout
        # The same search alone: the same answer, from the same (reused) runs.
        alone = json.loads(cli(server, "safe-level", str(path), *common[:-1], r["search"],
                               "--set", f"slide.volume={r['slide.volume']}", "--json").stdout)
        want = "" if alone["safe_level"] is None else repr(alone["safe_level"])
        assert r["safe_level"] == want, (r, alone["safe_level"])
    j = json.loads(cli(server, "safe-level", str(path), *common, "--vary",
                       "slide.volume=0.4,0.6", "--json").stdout)
    assert [t["slide.volume"] for t in j["table"]] == [0.4, 0.6]
    assert [s_["result"]["search"] for s_ in j["searches"]] == ["vol-slide.volume0.4",
                                                                "vol-slide.volume0.6"]
    bad = cli(server, "safe-level", str(path), *common, "--vary", "water_level=7.7,7.8")
    assert bad.returncode == 2 and "the filling level is what safe-level searches" in bad.stderr


def test_cli_safe_level_on_a_still_lake(server, tmp_path):
    # No slide: the water on the bank stands at the filling level, so the
    # highest level at or below 8.0 m is 8.0 m to within a particle (dx = 0.05 m)
    # and the tolerance.
    case = copy.deepcopy(TINY_RESERVOIR)
    del case["landslides"]
    case["numerics"]["duration"] = 0.2
    path = tmp_path / "lake.json"
    path.write_text(json.dumps(case))
    p = cli(server, "safe-level", str(path), "--between", "7.6:8.4", "--max-elevation", "8.0",
            "--tolerance", "0.05", "--json", "--name", "lake", "--out", str(tmp_path / "sl"))
    assert p.returncode == 0, p.stderr + p.stdout
    r = json.loads(p.stdout)
    # --out: every run in a table by level, and the figure.
    assert r["table"] == str(tmp_path / "sl" / "safe-level.csv")
    rows = list(csv.DictReader(open(r["table"])))
    assert [float(x["water_level"]) for x in rows] == sorted(e["level"] for e in r["evaluations"])
    by_level = {e["level"]: e for e in r["evaluations"]}
    for x in rows:
        e = by_level[float(x["water_level"])]
        assert float(x["max_elevation"]) == e["elevation"] and x["job"] == e["job"]
        assert x["safe"] == str(int(e["safe"]))
    assert (tmp_path / "sl" / "safe-level.png").stat().st_size > 1000
    # ... and the record for the file: what was asked, the answer, every run.
    assert r["report"] == str(tmp_path / "sl" / "safe-level.md")
    md = open(r["report"]).read()
    assert md.startswith("# Highest safe filling level: lake\n"), md
    assert "- The wave must stay at or below 8 m a.s.l. on opposite_bank.\n" in md, md
    assert (f"**Highest safe filling level: {r['safe_level']:.3f} m a.s.l.** (unsafe at "
            f"{r['unsafe_level']:.3f} m).") in md, md
    table = [ln for ln in md.splitlines() if ln.startswith("| ") and "`" in ln]
    assert len(table) == len(r["evaluations"]), md
    assert all(f"`{e['job']}`" in md for e in r["evaluations"])
    assert "![elevation reached against filling level](safe-level.png)" in md
    assert "Not confirmed at a finer spacing (`--confirm-dx`)" in md
    build = subprocess.run([server.exe, "--version"], capture_output=True,
                           text=True).stdout.split()[1]
    assert f"Computed by slidewave-server {build};" in md, md
    assert abs(r["safe_level"] - 8.0) <= 0.05 + 0.05
    assert r["unsafe_level"] - r["safe_level"] <= 0.05
    assert r["monotone"]
    assert len(r["evaluations"]) == 5 + 2  # grid step 0.2 m, halved down to 0.05 m
    for e in r["evaluations"]:
        assert e["status"] == "SUCCEEDED"
        assert abs(e["elevation"] - e["level"]) <= 0.05  # still water: the level itself
        assert e["safe"] == (e["elevation"] <= 8.0)
        assert e["overtopping_particles"] == round(e["overtopping"] / 0.05 ** 2, 3)
    # The same search id reuses the finished runs (idempotent request ids).
    p2 = cli(server, "safe-level", str(path), "--between", "7.6:8.4", "--max-elevation", "8.0",
             "--tolerance", "0.05", "--json", "--name", "lake")
    assert [e["job"] for e in json.loads(p2.stdout)["evaluations"]] == \
        [e["job"] for e in r["evaluations"]]
    # A case without a site cannot vary the filling level.
    dam = tmp_path / "dam.json"
    dam.write_text(json.dumps(SMALL_DAMBREAK))
    p = cli(server, "safe-level", str(dam), "--between", "1:2", "--max-elevation", "3")
    assert p.returncode == 2 and "no site" in p.stderr


def run_tiny_reservoir(run_binary, tmp_path, duration: float):
    """slidewave-run on TINY_RESERVOIR for `duration` s: (result path, stdout)."""
    case = tmp_path / "tiny.json"
    case.write_text(json.dumps(dict(TINY_RESERVOIR, numerics=dict(TINY_RESERVOIR["numerics"],
                                                                  duration=duration))))
    out = tmp_path / "tiny.h5"
    p = subprocess.run([run_binary, case, "--out", out, "--quiet"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    return out, p.stdout


def mirrored_reservoir():
    """TINY_RESERVOIR mirrored about x = 2.8 m: the slide on the right bank,
    running towards -x, the run-up measured on the left bank."""
    c = copy.deepcopy(TINY_RESERVOIR)
    c["name"] = "tiny-reservoir-mirrored"
    c["site"]["ground"] = [{"x": round(5.6 - p["x"], 9), "z": p["z"]}
                           for p in reversed(TINY_RESERVOIR["site"]["ground"])]
    c["site"]["banks"] = [{"name": "opposite_bank", "first_point": 0, "last_point": 1},
                          {"name": "slide_bank", "first_point": 2, "last_point": 3}]
    c["probes"] = {"runup": [{"bank": "opposite_bank"}],
                   "crests": [{"x": 0.05, "downstream_negative": True}]}
    return c


@pytest.mark.parametrize("mirrored", [False, True])
def test_slidewave_run_prints_what_the_probes_measured(run_binary, tmp_path, mirrored):
    # slidewave-run's summary names each probe's maximum as `slidewave summary`
    # does, from the result's series: the run-up (and the elevation reached,
    # and whether it is the top of its bank), the overtopping at the end, the
    # front's farthest position (its smallest x for a slide running towards -x;
    # until 2026-12-23 `slidewave summary` printed the series' largest, for such
    # a slide its start).
    case = mirrored_reservoir() if mirrored else copy.deepcopy(TINY_RESERVOIR)
    case["numerics"]["duration"] = 0.6
    path, out = tmp_path / "case.json", tmp_path / "case.h5"
    path.write_text(json.dumps(case))
    p = subprocess.run([run_binary, path, "--out", out, "--quiet"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    lines = {ln.split()[0]: ln for ln in p.stdout.splitlines() if ln.startswith("  ")}
    with Result(out) as r:
        assert r.front_towards_negative == mirrored
        x, t = r.farthest_front()
        want = r.front.min() if mirrored else r.front.max()
        assert x == want and t == r.time[int(np.argmin(r.front) if mirrored else np.argmax(r.front))]
        if mirrored:
            assert x < r.front[0] - 0.5  # it ran 1 m towards -x (measured 3.5 -> 2.49 m by 0.5 s)
        else:
            assert x > r.front[0] + 0.5
        i = int(np.argmax(r.runup[:, 0]))
        ru, still = r.runup[i, 0], float(np.atleast_1d(r.parameters["still_water_level"])[0])
        col = r.overtopping[:, 0]
        over, k = col[-1], int(np.argmax(col))
        # Past a probe line water can flow back: the most past it, where more.
        most = f"; at most {col[k]:.4g} m2/m at t = {r.time[k]:.4g} s" if col[k] > over else ""
        summary = _summary(r, None)
    side = " (the slide runs towards -x)" if mirrored else ""
    assert lines["front"] == f"  front       farthest at x = {x:.4g} m at t = {t:.4g} s{side}"
    assert f"  front: farthest at x = {x:.4g} m at t = {t:.4g} s{side}" in summary.splitlines()
    assert lines["run-up"].startswith(
        f"  run-up      opposite_bank: max {ru:.4g} m above still water ({still + ru:.2f} m) "
        f"at t = {r.time[i]:.4g} s"), lines["run-up"]
    # The bank ends 0.93 m above the lake: capped where the run-up got there.
    assert ("the run-up is capped there" in lines["run-up"]) == (ru >= 0.93 - 0.025)
    assert lines["overtopping"] == f"  overtopping crest0: {over:.4g} m2/m at the end{most}"
    assert f"  overtopping past crest0: {over:.4g} m2/m at the end{most}" in summary.splitlines()


def test_the_most_water_past_a_crest_is_the_series_largest_where_it_flowed_back(
        server, run_binary, tmp_path):
    # TINY_RESERVOIR's wave for 3 s past a probe line on the opposite bank
    # (its ground at 8.2 m) and past the rim: both times the water flows back
    # (measured 2026-12-25: 0.258 m2/m past the line at 1.86 s, 0.071 at the
    # end). The job summary's max_overtopping (folded from the samples by the
    # server) is the result series' largest, and slidewave-run, summary and
    # status say it beside the end's.
    case = copy.deepcopy(TINY_RESERVOIR)
    case["numerics"]["duration"] = 3.0
    case["probes"]["crests"] = [{"x": 3.4 + (8.2 - 7.3) * 2.2 / 1.5, "name": "bank_line"},
                                {"x": 5.55, "name": "rim"}]
    c = Client(server.address)
    job = c.wait(c.submit(case, request_id="most-past-a-crest").id)
    assert job.state == "SUCCEEDED", job.failure_reason
    path = c.download(job.id, tmp_path / "r.h5")
    with Result(path) as r:
        over, time = r.overtopping, r.time
        summary = _summary(r, None).splitlines()
    for k, name in enumerate(["bank_line", "rim"]):
        i = int(np.argmax(over[:, k]))
        assert job.summary.max_overtopping[k] == over[i, k]
        assert job.summary.max_overtopping_time[k] == time[i]
        assert job.summary.overtopping[k] == over[-1, k]
        most = f"; at most {over[i, k]:.4g} m2/m at t = {time[i]:.4g} s"
        assert f"  overtopping past {name}: {over[-1, k]:.4g} m2/m at the end{most}" in summary
    assert over[:, 0].max() > 2 * over[-1, 0] > 0  # it flowed back, and not all of it
    assert job.summary.overtopping_ever() == pytest.approx(over.max(axis=0).sum())
    st = cli(server, "status", job.id)
    assert (f"overtopping past bank_line: {over[-1, 0]:.4g} m2/m, at most {over[:, 0].max():.4g} "
            "m2/m at t = ") in st.stdout, st.stdout
    (tmp_path / "case.json").write_text(json.dumps(case))
    p = subprocess.run([run_binary, str(tmp_path / "case.json"), "--quiet", "--out",
                        str(tmp_path / "local.h5")], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    line = next(ln for ln in p.stdout.splitlines() if "overtopping bank_line" in ln)
    i = int(np.argmax(over[:, 0]))  # the same run on one machine: the same numbers
    assert line == (f"  overtopping bank_line: {over[-1, 0]:.4g} m2/m at the end; at most "
                    f"{over[i, 0]:.4g} m2/m at t = {time[i]:.4g} s")


def test_the_deposit_profile_is_the_last_snapshot_column_by_column(run_binary, tmp_path):
    # The file's /deposit, read by Result.deposit, is by its definition the top
    # (centre + dx/2) of each material's fluid particles per column of width dx
    # from the domain's left end, in the last snapshot, counting the particles
    # with at least 3 fluid particles of their material within 2h (not the
    # strays): recomputed here by brute force, to the bit.
    out, _ = run_tiny_reservoir(run_binary, tmp_path, 0.02)
    with Result(out) as r:
        d, s = r.deposit, r.snapshot(-1)
        dx, x0 = r.parameters["dx"], r.parameters["domain_lo"][0]
        assert list(d.top) == ["water", "slide"] and d.dx == dx
        support = 2.0 * r.parameters["h"]
        pos = s.position
        dxs = pos[:, None, 0] - pos[None, :, 0]
        dzs = pos[:, None, 1] - pos[None, :, 1]
        same = ((dxs * dxs + dzs * dzs < support * support) & (s.material[:, None] == s.material)
                & s.fluid[None, :] & s.fluid[:, None])
        near = same.sum(axis=1) - s.fluid
        from slidewave.results import same_material_neighbours
        assert np.array_equal(near, same_material_neighbours(pos, s.material, s.fluid, support))
        for m, name in enumerate(d.top):
            want = np.full(len(d.x), np.nan)
            sel = s.fluid & (s.material == m) & (near >= 3)
            for (x, z) in s.position[sel]:
                k = int(np.floor((x - x0) / dx))
                want[k] = np.fmax(want[k], z + 0.5 * dx)
            np.testing.assert_array_equal(d.top[name], want)
        # Just after the start the slide is still the layer of 0.6 m2 on its bank:
        # its thickness over the ground, summed over the columns, is that area to
        # 8 % (the lattice keeps particles off the ground line: +4.6 % measured at
        # this dx on a 0.34 m layer; a ground read one dx off is 16 % out).
        h = d.thickness("slide", r.ground(d.x))
        assert abs(np.nansum(h) * dx - 0.6) <= 0.08 * 0.6
        lo, hi = d.extent("slide")
        assert 0.0 <= lo < hi <= 3.0  # on the slide bank, which ends at x = 3 m
        assert r.ground(np.array([-1.0, 1.5]))[1] == pytest.approx(9.0 - 1.7 * 1.5 / 3.0)
        assert np.isnan(r.ground(np.array([-1.0]))[0])
        from slidewave.results import _summary
        text = _summary(r, None)
    line = [ln for ln in text.splitlines() if ln.startswith("  deposit of slide:")]
    assert line and f"x = {lo:.4g} to {hi:.4g} m, its top up to " in line[0], text
    assert "deposit of water" not in text  # the site's water is not a deposit


def test_the_deposit_of_any_snapshot_follows_the_files_rule(run_binary, tmp_path):
    # Result.deposit_at(i) applies /deposit's rule to snapshot i: at the last
    # snapshot it is the file's /deposit to the bit.
    out, _ = run_tiny_reservoir(run_binary, tmp_path, 0.3)
    with Result(out) as r:
        d, last = r.deposit, r.deposit_at(-1)
        np.testing.assert_array_equal(last.x, d.x)
        for name in d.top:
            np.testing.assert_array_equal(last.top[name], d.top[name])
        assert np.nanmax(r.deposit_at(0).top["slide"]) > np.nanmax(d.top["slide"])  # it fell


def test_slidewave_run_says_since_when_each_material_rests(run_binary, tmp_path):
    # The run's own summary gives the job summary's at_rest_since, from the
    # result file's whole series.
    out, stdout = run_tiny_reservoir(run_binary, tmp_path, 0.6)
    lines = [ln for ln in stdout.splitlines() if ln.startswith("  at rest")]
    assert [ln.split()[2] for ln in lines] == ["water:", "slide:"], stdout
    with h5py.File(out, "r") as f:
        ke, t = f["series/kinetic_energy"][:], f["series/time"][:]
    for m, line in enumerate(lines):
        above = np.nonzero((ke[:, m] > 0) & (ke[:, m] >= 0.01 * ke[:, m].max()))[0][-1]
        if above == len(t) - 1:
            assert "not at the end" in line, line
        else:
            assert f"from t = {t[above + 1]:.4g} s" in line, line


def test_fuzz_cases_sends_mutated_cases_to_a_server_that_answers_every_one(server, tmp_path):
    # scripts/fuzz-cases --server, started on an interpreter that cannot see
    # grpcio (-S: it must re-run itself on .venv/bin/python): a dozen mutated
    # cases validated, submitted, retried, cancelled or run; the server answers
    # each and lives on. With no server at the address it fails, saying so.
    # Its work directory goes under TMPDIR, and is removed when nothing is kept.
    script = str(ROOT / "scripts" / "fuzz-cases")
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    env = dict(os.environ, TMPDIR=str(tmp))
    # (Seed 2: 4 of the 12 accepted. Seed 9, until the mutations took "NaN" and
    # "Infinity" as strings on 2026-12-25, drew other cases and now none passes.)
    p = subprocess.run([sys.executable, "-S", script, "--seed", "2", "--count", "12", "--server",
                        server.address], capture_output=True, text=True, timeout=600, env=env)
    assert p.returncode == 0, p.stdout + p.stderr
    assert not list(tmp.iterdir())
    assert "the server answered every one" in p.stdout and "FAILED" not in p.stdout, p.stdout
    assert Client(server.address).list()  # it accepted some, and still answers
    p = subprocess.run([sys.executable, "-S", script, "--count", "3", "--server",
                        f"127.0.0.1:{free_port()}"], capture_output=True, text=True, timeout=120,
                       env=env)
    assert p.returncode == 1 and "stopped answering" in p.stdout, p.stdout + p.stderr
    kept = list(tmp.glob("slidewave-fuzz-server-*/case-0.json"))
    assert len(kept) == 1 and str(kept[0]) in p.stdout  # the case it stopped at, kept


def test_status_list_submit_and_watch_say_why_jobs_wait_on_a_full_disk(run_binary, tmp_path):
    # The server's data directory reads as having the free space in a file
    # (SLIDEWAVE_FAILPOINT=free-bytes, a test hook of the server): ample while
    # the job runs, then 100 kB, so that its next snapshot does not fit.
    free = tmp_path / "free-bytes"
    free.write_text("1e12\n")
    srv = Server(run_binary.parent / "slidewave-server", tmp_path / "data",
                 env={"SLIDEWAVE_FAILPOINT": f"free-bytes:{free}"})
    try:
        c = Client(srv.address)
        c.wait_ready(10)
        sc = apply_settings(copy.deepcopy(TINY_RESERVOIR), ["numerics.duration=20"])
        job = c.submit(sc, request_id="fills")
        watcher = subprocess.Popen([sys.executable, "-m", "slidewave", "watch", job.id,
                                    "--server", srv.address], stdout=subprocess.PIPE,
                                   stderr=subprocess.PIPE, text=True, cwd=ROOT)
        deadline = time.time() + 60
        while c.get(job.id).progress is None and time.time() < deadline:
            time.sleep(0.1)
        assert c.get(job.id).progress is not None, "the job never reported progress"
        free.write_text("100000\n")
        while not c.get(job.id).waiting and time.time() < deadline:
            time.sleep(0.1)
        held = c.get(job.id)
        held_at = time.time()
        assert held.state == "QUEUED", (held.state, held.failure_reason)
        assert held.waiting.startswith("the server's data directory has 100 kB free"), held.waiting

        status = cli(srv, "status", job.id)
        assert status.returncode == 0, status.stderr
        assert f"\n  waiting: {held.waiting}\n" in status.stdout, status.stdout
        assert "\n  queued: next to start\n" in status.stdout, status.stdout
        assert json.loads(cli(srv, "status", job.id, "--json").stdout)["waiting"] == held.waiting
        case = tmp_path / "tiny.json"
        case.write_text(json.dumps(TINY_RESERVOIR))
        sub = cli(srv, "submit", str(case))
        assert sub.returncode == 0, sub.stderr
        assert "waits: the server's data directory has 100 kB free" in sub.stderr, sub.stderr
        listed = cli(srv, "list").stdout.splitlines()
        assert sum(" QUEUED* " in line for line in listed) == 2, listed
        # Their places in the queue: the stopped job first, then the new one.
        rows = {line.split()[0]: line for line in listed[1:-1]}
        assert rows[job.id].split()[3] == "next", listed
        assert " 1 ahead " in [r for k, r in rows.items() if k != job.id][0], listed
        assert c.get(job.id).queue_position == 0
        assert listed[-1] == f"* {held.waiting}", listed  # said once, for both

        # The watch asks every WAITING_POLL (5) s why the job waits, and says it.
        time.sleep(max(0.0, held_at + 7 - time.time()))
        free.write_text("1e12\n")
        out, err = watcher.communicate(timeout=300)
        assert watcher.returncode == 0, err
        said = [line for line in err.splitlines() if " waits: " in line]
        assert said.count(f"slidewave: job {job.id} waits: {held.waiting}") == 1, err  # once
        # The watch said why the job's progress started again.
        assert f"job {job.id}: back in the queue: the result file could not be written" in err, err
        done = c.get(job.id)
        assert done.state == "SUCCEEDED" and done.waiting == ""
    finally:
        srv.stop()


def test_safe_level_confirm_dx_runs_the_answer_again_finer_and_says_whether_it_holds(server,
                                                                                      tmp_path):
    # The tiny reservoir's slide: the search at dx = 0.05 m finds 7.525 m safe
    # (the wave reaches 8.64 m against a limit of 8.7 m), but at 0.025 m the
    # same filling's wave passes the limit (its run stops there, at 8.72 m):
    # the run-up grows as dx
    # falls, as at Pontesei (docs/validation.md). --confirm-dx says so, exit 8,
    # and names the search to run at the finer spacing. (Until 2026-12-25,
    # thirteenth session, with lighter lone parcels also at the ambient
    # pressure, the search found 7.4625 m at a limit of 8.6 m, the wave there at
    # 8.46 m: the margins in this case are a few centimetres, and move with the
    # model.)
    path = tmp_path / "case.json"
    path.write_text(json.dumps(TINY_RESERVOIR))
    args = ["safe-level", str(path), "--between", "7.4:8.4", "--max-elevation", "8.7",
            "--tolerance", "0.1", "--confirm-dx", "0.025", "--name", "confirm", "--no-progress"]
    p = cli(server, *args)
    assert p.returncode == 8, p.stderr + p.stdout
    assert "highest safe water level: 7.525 m" in p.stdout, p.stdout
    assert "confirming 7.525 m at dx = 0.025 m (the search ran at 0.05 m):" in p.stdout
    assert ("NOT confirmed at dx = 0.025 m: at 7.525 m the wave reaches at least 8.72 m (its "
            "run stopped at t = 1.34 s, past the limit): the answer depends on the resolution; "
            "search again at the finer spacing, e.g. --set numerics.dx=0.025 --between "
            "7.4:7.525") in p.stdout, p.stdout
    r = json.loads(cli(server, *args, "--json").stdout)  # the same runs, reused
    cf = r["confirmation"]
    assert cf["dx"] == 0.025 and cf["level"] == r["safe_level"] and not cf["safe"]
    assert r["safe_level"] == 7.525
    assert cf["elevation"] > 8.7 > max(e["elevation"] for e in r["evaluations"]
                                       if e["level"] <= r["safe_level"])
    c = Client(server.address)
    job, sc = c.with_scenario(cf["job"])
    assert sc["numerics"]["dx"] == 0.025 and sc["site"]["water_level"] == r["safe_level"]
    assert len(c.list(label="safe-level=confirm")) == 7 + 1  # the search's runs and the finer one

    # A still lake reads its own level at any spacing: confirmed, exit 0.
    lake = copy.deepcopy(TINY_RESERVOIR)
    del lake["landslides"]
    lake["numerics"]["duration"] = 0.2
    path.write_text(json.dumps(lake))
    p = cli(server, "safe-level", str(path), "--between", "7.6:8.4", "--max-elevation", "8.0",
            "--tolerance", "0.05", "--confirm-dx", "0.025", "--name", "lake-confirm",
            "--no-progress")
    assert p.returncode == 0, p.stderr + p.stdout
    assert ("confirmed at dx = 0.025 m: the wave reaches 7.95 m at 7.950 m (0.05 m below the "
            "limit)") in p.stdout, p.stdout
    # The plan says what the finer run costs; a spacing not below the case's is refused.
    p = cli(server, "safe-level", str(path), "--between", "7.6:8.4", "--max-elevation", "8.0",
            "--confirm-dx", "0.025", "--dry-run", "--json")
    assert p.returncode == 0, p.stderr
    plan = json.loads(p.stdout)["confirmation"]
    v = c.validate(dict(lake, site=dict(lake["site"], water_level=8.4),
                        numerics=dict(lake["numerics"], dx=0.025)))
    assert plan == {"dx": 0.025, "fluid_particles_at_most": v.fluid_particles,
                    "estimated_steps": v.estimated_steps}
    p = cli(server, "safe-level", str(path), "--between", "7.6:8.4", "--max-elevation", "8.0",
            "--confirm-dx", "0.05")
    assert p.returncode == 2
    assert "--confirm-dx 0.05: must be a spacing below the case's numerics.dx (0.05 m)" in p.stderr


def test_watch_waits_for_a_server_away_longer_than_half_a_minute_and_says_so(server):
    # A server down for 32 s (a restart, an upgrade): `slidewave watch` keeps
    # reconnecting (for up to 300 s), says once on stderr that it lost the
    # server, and follows the job to its end. Before 2026-12-24 it gave up
    # after 8 tries, about 27 s, and so did sweep and safe-level, which wait
    # on their runs the same way.
    c, job = submit_slow(server)
    p = subprocess.Popen([sys.executable, "-m", "slidewave", "watch", job.id, "--events",
                          "--server", server.address], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, cwd=ROOT)
    first = p.stdout.readline()  # it has reached the server (a client that never has
    assert "state QUEUED" in first, first  # gives up after 10 s: FIRST_CONTACT)
    server.kill()
    time.sleep(32)
    server.start()
    # (Not communicate(): it would pass over what readline has buffered.)
    out, err = p.stdout.read(), p.stderr.read()  # a few lines on stderr: no deadlock
    p.wait(timeout=300)
    assert p.returncode == 0, err
    assert err.count("slidewave: lost the server (UNAVAILABLE") == 1, err
    assert "reconnecting, for up to 300 s" in err, err
    assert "state SUCCEEDED" in out.splitlines()[-1], out
    seqs = [int(line[1:6]) for line in [first] + out.splitlines()]
    assert seqs == list(range(1, len(seqs) + 1))  # every event once across the outage
    assert c.get(job.id).state == "SUCCEEDED"

    # The library's window is a parameter: past it, ServerUnavailable, with
    # on_reconnect told before each try how long the server has been away.
    # A client that never reached its server says so within FIRST_CONTACT.
    from slidewave.errors import ServerUnavailable

    server.kill()
    aways = []
    with pytest.raises(ServerUnavailable):
        for _ in c.watch(job.id, reconnect_for=1.0, on_reconnect=lambda why, s: aways.append(s)):
            pass
    assert aways[0] == 0.0 and aways == sorted(aways) and 0.4 < aways[-1] <= 1.0
    fresh = Client(server.address)
    fresh.on_reconnect = lambda why, s: aways.append(-1)
    t0 = time.monotonic()
    with pytest.raises(ServerUnavailable):
        fresh.get(job.id)  # not repeated: never reached
    with pytest.raises(ServerUnavailable):
        list(fresh.watch(job.id))
    assert time.monotonic() - t0 < 20 and -1 not in aways
    server.start()


def test_a_download_that_breaks_off_resumes_from_the_bytes_it_has(server, tmp_path):
    # A result of several 1 MiB chunks, and a stream that breaks off after
    # its first (as when the server restarts or the network drops): the
    # client asks again from the bytes it has (DownloadResult's offset) and
    # the file is the server's to the byte, its SHA-256 checked whole.
    c = Client(server.address)
    c.wait_ready(10)
    big = apply_settings(copy.deepcopy(TINY_RESERVOIR), ["output.snapshot_interval=0.005"])
    job = c.wait(c.submit(big).id, timeout=300)
    served = (server.data / "jobs" / job.id / "result.h5").read_bytes()
    assert len(served) > 3 * 2 ** 20, len(served)
    real, offsets = c.stub.DownloadResult, []

    class Dropped(grpc.RpcError):
        def code(self):
            return grpc.StatusCode.UNAVAILABLE

        def details(self):
            return "the test broke the stream"

    def flaky(req, metadata=None):
        offsets.append(req.offset)
        for k, chunk in enumerate(real(req, metadata=metadata)):
            yield chunk
            if len(offsets) == 1 and k == 0:
                raise Dropped()

    told = []
    c.stub.DownloadResult = flaky
    c.on_reconnect = lambda why, away: told.append(why)
    out = c.download(job.id, tmp_path / "r.h5")
    assert out.read_bytes() == served
    assert offsets == [0, 2 ** 20]  # the second request from the first chunk's end
    assert told == ["UNAVAILABLE: the test broke the stream"]
    assert not (tmp_path / "r.h5.part").exists()
    # An offset past the end is the server's OUT_OF_RANGE, naming the field.
    from slidewave.v1 import service_pb2

    with pytest.raises(grpc.RpcError) as e:
        list(real(service_pb2.DownloadResultRequest(job_id=job.id, offset=len(served) + 1)))
    assert e.value.code() == grpc.StatusCode.OUT_OF_RANGE
    assert e.value.details().startswith(f"offset: is {len(served) + 1}, must be in [0, "
                                        f"{len(served)}]"), e.value.details()
