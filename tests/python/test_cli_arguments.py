"""The command line refuses bad sweep and safe-level arguments with exit 2 and
the flag named, before it prints a plan, connects or submits anything: the
server address here is a closed port, so an argument that got past the checks
would end in exit 3 (server unavailable) instead."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CASE = str(ROOT / "cases" / "pontesei.json")
SAFE = ["safe-level", CASE, "--between", "740:800", "--max-elevation", "880"]


@pytest.mark.parametrize("args, message", [
    (["sweep", CASE, "--vary", "water_level=abc"], "--vary water_level=abc: 'abc' is not a number"),
    (["sweep", CASE, "--vary", "water_level=1,inf"], "'inf' is not a finite number"),
    (["sweep", CASE, "--vary", "water_level=800:780:5"], "needs step > 0 and stop >= start"),
    # A step typed too small: 2e10 values (the client hung building the list).
    (["sweep", CASE, "--vary", "water_level=780:800:1e-9"], "gives 2e+10 values, at most 1000"),
    (["sweep", CASE, "--vary", "water_level=780:800:0.1", "--vary", "slide.volume=1e6:3e6:1e5"],
     "the values make 4221 runs, at most 1000"),
    (["safe-level", CASE, "--between", "740:800", "--max-elevation", "nan"],
     "--max-elevation nan: must be a finite elevation"),  # every level would read unsafe
    (["safe-level", CASE, "--between", "a:800", "--max-elevation", "880"],
     "--between a:800: LO and HI must be numbers"),
    (["safe-level", CASE, "--between", "800:740", "--max-elevation", "880"], "needs lo < hi"),
    (SAFE + ["--grid", "1"], "--grid 1: must be from 2"),
    (SAFE + ["--grid", "100000"], "--grid 100000: must be from 2 (lo and hi) to 200 levels"),
    (SAFE + ["--tolerance", "0"], "--tolerance 0.0: must be a positive number"),
    (SAFE + ["--tolerance", "inf"], "--tolerance inf: must be a positive number"),
])
def test_a_bad_argument_is_refused_before_anything_is_submitted(args, message):
    out = subprocess.run([sys.executable, "-m", "slidewave", *args, "--server", "127.0.0.1:1"],
                         capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert out.returncode == 2, out.stdout + out.stderr
    assert message in out.stderr
    assert out.stdout == ""  # not even the search's plan


@pytest.mark.parametrize("args, message", [
    (["submit", "no-such-case.json"],
     "no-such-case.json: cannot read the case file (No such file or directory)"),
    (["submit", "README.md"], "README.md: not JSON (line 1, column 1"),
    (["validate", str(ROOT / "tests")], "cannot read the case file (Is a directory)"),
])
def test_a_case_file_that_cannot_be_read_is_named(args, message):
    out = subprocess.run([sys.executable, "-m", "slidewave", *args, "--server", "127.0.0.1:1"],
                         capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert out.returncode == 2, out.stdout + out.stderr
    assert message in out.stderr


@pytest.mark.parametrize("width", ["nan", "0", "-1"])
def test_summary_refuses_a_martin_moyce_width_that_is_not_positive(width, tmp_path):
    # Refused before the file is opened (it need not exist): -1 ended in "math
    # domain error", nan and 0 were ignored.
    out = subprocess.run([sys.executable, "-m", "slidewave", "summary", str(tmp_path / "r.h5"),
                          "--martin-moyce", width], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert f"--martin-moyce {width}: the column width A must be a positive number" in out.stderr


def test_the_progress_bar_shows_the_highest_run_up_so_far(monkeypatch):
    # slidewave watch / submit --watch / run: after the bar, the highest
    # run-up on the first bank among the samples seen so far (a lower later
    # sample leaves it; a dry bank shows none), with and without tqdm.
    import io

    import numpy as np

    import slidewave.__main__ as cli
    from slidewave.types import Event, Progress, Sample, StateChange

    def sample(seq, t, ru):
        return Event(seq, 0.0, "sample", sample=Sample(t, seq, 0.0, np.zeros(0), np.zeros(1),
                                                       np.array([ru]), np.zeros(0)))

    events = [Event(1, 0.0, "state", state=StateChange("RUNNING")),
              sample(2, 0.0, -np.inf), sample(3, 0.1, 2.5),
              Event(4, 0.0, "progress", progress=Progress(10, 0.1, 1.0, 0.01, 0.1, 1.0)),
              sample(5, 0.2, 1.0),
              Event(6, 0.0, "progress", progress=Progress(20, 0.2, 1.0, 0.01, 0.2, 1.0)),
              Event(7, 0.0, "state", state=StateChange("SUCCEEDED"))]

    class Fake:
        def watch(self, job_id, **kwargs):  # on_reconnect
            return iter(events)

        def get(self, job_id):
            return "done"

    class Args:
        json, no_progress = False, False

    for tqdm_present in (True, False):
        if not tqdm_present:
            monkeypatch.setitem(sys.modules, "tqdm", None)  # import tqdm fails
        err = io.StringIO()
        monkeypatch.setattr(sys, "stderr", err)
        assert cli._follow(Fake(), "j123456789", Args()) == "done"
        text = err.getvalue()
        assert "run-up so far 2.50 m" in text and "run-up so far 1.00 m" not in text, text


def _polled(answers):
    """A stand-in client whose get / list give `answers` in turn (the last
    one again and again), counting the calls."""
    import threading

    class Fake:
        calls = 0
        lock = threading.Lock()

        def _next(self):
            with self.lock:
                k = min(self.calls, len(answers) - 1)
                self.calls += 1
                return answers[k]

        def get(self, job_id, retry=True):
            assert retry is False  # a poll never blocks on a server that is away
            return self._next()

        def list(self, label="", retry=True):
            assert retry is False and label == "sweep=s1"
            return self._next()

    return Fake()


def _poll_until(fake, n):
    import time

    deadline = time.time() + 10
    while fake.calls < n and time.time() < deadline:
        time.sleep(0.005)
    assert fake.calls >= n


def test_a_followed_job_says_its_place_and_why_it_waits_when_that_changes():
    # watch / run: a queued job's place (its next place not within a minute),
    # then why it waits, said again only when the reason changes (not its
    # numbers); nothing once it runs.
    from types import SimpleNamespace as Job

    import slidewave.__main__ as cli

    answers = [Job(state="QUEUED", waiting="", queue_position=2),
               Job(state="QUEUED", waiting="", queue_position=1),
               Job(state="QUEUED", waiting="the data directory has 100 kB free", queue_position=0),
               Job(state="QUEUED", waiting="the data directory has 90 kB free", queue_position=0),
               Job(state="RUNNING", waiting="its Slurm batch job 7 is pending (for 5 s): Priority",
                   queue_position=0),
               Job(state="RUNNING", waiting="its Slurm batch job 7 is pending (for 3 min): Priority",
                   queue_position=0),
               Job(state="RUNNING", waiting="", queue_position=0)]
    fake, said = _polled(answers), []
    stop = cli._say_waiting(fake, "j1", said.append, every=0.001)
    _poll_until(fake, len(answers) + 3)
    stop()
    assert said == ["slidewave: job j1 is queued: 2 jobs start before it",
                    "slidewave: job j1 waits: the data directory has 100 kB free",
                    "slidewave: job j1 waits: its Slurm batch job 7 is pending (for 5 s): Priority"]


def test_a_sweeps_runs_say_why_they_wait_with_how_many_each_reason_holds():
    from types import SimpleNamespace as Job

    import slidewave.__main__ as cli

    disk = "the data directory has {} kB free"
    slurm = "its Slurm batch job {} is pending (for 0 s): Resources"
    answers = [[Job(state="QUEUED", waiting=disk.format(100)),
                Job(state="QUEUED", waiting=disk.format(100)),
                Job(state="SUCCEEDED", waiting="")],
               [Job(state="QUEUED", waiting=disk.format(90)),
                Job(state="QUEUED", waiting=disk.format(90))],  # the same reason
               [Job(state="RUNNING", waiting=slurm.format(7)), Job(state="RUNNING", waiting="")],
               [Job(state="RUNNING", waiting="")],
               [Job(state="RUNNING", waiting=slurm.format(8))]]
    fake, said = _polled(answers), []
    stop = cli._say_runs_waiting(fake, "sweep=s1", said.append, every=0.001)
    _poll_until(fake, len(answers) + 3)
    stop()
    assert said == [f"slidewave: 2 runs wait: {disk.format(100)}",
                    f"slidewave: 1 run waits: {slurm.format(7)}",
                    f"slidewave: 1 run waits: {slurm.format(8)}"]  # after none waited


def _survey(path: Path, header: str = "station,elevation") -> list[tuple[float, float]]:
    """The Pontesei section as a survey: a point a metre, +-0.3 m of noise
    (a fixed sequence), a comment and a header line."""
    import random

    rnd = random.Random(7)
    pts = []
    for k in range(561):
        x = float(k)
        z = 900 - 170 * x / 300 if x <= 300 else 730 if x <= 340 else 730 + 150 * (x - 340) / 220
        pts.append((x, round(z + (rnd.uniform(-0.3, 0.3) if 0 < k < 560 else 0.0), 2)))
    path.write_text("# Pontesei, a synthetic survey\n" + header + "\n"
                    + "".join(f"{x:.1f},{z:.2f}\n" for x, z in pts))
    return pts


def test_ground_puts_a_case_on_a_surveyed_profile(tmp_path, run_binary):
    # The case's banks keep their x ranges (points 0-1 at x 0-300 m, 2-3 at
    # 340-560 m) on the survey's points; the case then validates, the slide
    # layer lying on the noisy bank (a rough stretch, docs/cases.md).
    pts = _survey(tmp_path / "survey.csv")
    out = subprocess.run([sys.executable, "-m", "slidewave", "ground", CASE,
                          str(tmp_path / "survey.csv"), "--out", str(tmp_path / "case.json")],
                         capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert "slide_bank: points 0-300 (x 0 to 300 m" in out.stdout
    assert "opposite_bank: points 340-560 (x 340 to 560 m" in out.stdout
    case = json.loads((tmp_path / "case.json").read_text())
    assert [(p["x"], p["z"]) for p in case["site"]["ground"]] == pts
    assert case["site"]["banks"] == [
        {"name": "slide_bank", "first_point": 0, "last_point": 300},
        {"name": "opposite_bank", "first_point": 340, "last_point": 560}]
    assert case["landslides"] == json.loads(Path(CASE).read_text())["landslides"]
    check = subprocess.run([str(run_binary), str(tmp_path / "case.json"), "--validate"],
                           capture_output=True, text=True, timeout=120)
    assert check.returncode == 0, check.stdout + check.stderr
    assert "valid; 33" in check.stdout  # about 3,370 fluid particles, as on the smooth section


def test_ground_takes_bank_ranges_and_adds_a_bank(tmp_path):
    _survey(tmp_path / "survey.txt", header="x z")
    text = (tmp_path / "survey.txt").read_text().replace(",", "\t")  # tab-separated
    (tmp_path / "survey.txt").write_text(text)
    out = subprocess.run([sys.executable, "-m", "slidewave", "ground", CASE,
                          str(tmp_path / "survey.txt"), "--bank", "slide_bank=10.4:290.6",
                          "--bank", "floor=300:340", "--json"],
                         capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    case = json.loads(out.stdout)  # without --out the case itself, the banks on stderr
    assert {b["name"]: (b["first_point"], b["last_point"]) for b in case["site"]["banks"]} == {
        "slide_bank": (10, 291), "opposite_bank": (340, 560), "floor": (300, 340)}
    assert "floor: points 300-340" in out.stderr


@pytest.mark.parametrize("lines, args, message", [
    ("x,z\n0,900\n1,abc\n2,880\n", [], "survey.csv line 3: expected two numbers x, z, got '1,abc'"),
    ("0,900\n1,890\n1,890\n2,880\n", [], "survey.csv line 3: repeats the previous point (1, 890)"),
    ("0,900\n1,nan\n2,880\n", [], "survey.csv line 2: x and z must be finite"),
    ("0,900\n1,890\n", [], "survey.csv: a ground profile needs at least 3 points, has 2"),
    ("0,900\n1,890\n2,880\n", ["--bank", "slide_bank=0"], "--bank slide_bank=0: expected NAME=X_FROM:X_TO"),
    ("0,900\n1,890\n2,880\n", ["--bank", "slide_bank=2:0"], "needs x_from < x_to"),
    # The case's opposite bank (x 340-560 m) on a survey that ends at 2 m.
    ("0,900\n1,890\n2,880\n", [], "bank opposite_bank: x 340 to 560 m falls on points 2 and 2"),
    ("0,900\n1,890\n2,880\n", ["--out", "survey.csv"], "is the survey itself"),
    ("0,900\n1,890\n2,880\n", ["--out", "new.csv"], "must end in .json"),
])
def test_ground_refuses_a_bad_profile_naming_the_line(lines, args, message, tmp_path):
    (tmp_path / "survey.csv").write_text(lines)
    out = subprocess.run([sys.executable, "-m", "slidewave", "ground", CASE, "survey.csv", *args],
                         capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert out.returncode == 2, out.stdout + out.stderr
    assert message in out.stderr
    assert out.stdout == ""
    assert sorted(p.name for p in tmp_path.iterdir()) == ["survey.csv"]  # nothing written


def test_simplify_profile_keeps_every_point_dropped_within_the_tolerance():
    import math
    import random

    from slidewave.scenario import simplify_profile

    rnd = random.Random(5)
    pts = [(0.01 * k, 0.5 * math.sin(0.01 * k) + rnd.uniform(-0.02, 0.02)) for k in range(2001)]
    pts[1000] = (10.0, 3.0)  # a spike: kept
    kept = simplify_profile(pts, 0.05)
    assert kept[0] == pts[0] and kept[-1] == pts[-1] and (10.0, 3.0) in kept
    assert 10 < len(kept) < 200
    assert kept == [p for p in pts if p in set(kept)]  # a subset, in order

    def distance(p, a, b):
        (x, z), (xa, za), (xb, zb) = p, a, b
        dx, dz = xb - xa, zb - za
        t = max(0.0, min(1.0, ((x - xa) * dx + (z - za) * dz) / (dx * dx + dz * dz)))
        return math.hypot(x - xa - t * dx, z - za - t * dz)

    worst = max(min(distance(p, kept[k], kept[k + 1]) for k in range(len(kept) - 1)) for p in pts)
    assert worst <= 0.05
    with pytest.raises(ValueError, match="must be a positive number"):
        simplify_profile(pts, 0.0)


def test_ground_refuses_more_points_than_the_server_takes_and_simplifies_them(tmp_path):
    # 20,001 points (a LiDAR profile every 2.8 cm): over the server's 10,000;
    # --simplify 0.1 keeps the section within 0.1 m of it.
    rows = []
    for k in range(20001):
        x = 560 * k / 20000
        z = 900 - 170 * x / 300 if x <= 300 else 730 if x <= 340 else 730 + 150 * (x - 340) / 220
        rows.append(f"{x:.4f},{z + 0.03 * ((k * 7919) % 13 - 6) / 6:.4f}\n")
    (tmp_path / "lidar.csv").write_text("".join(rows))
    base = [sys.executable, "-m", "slidewave", "ground", CASE, "lidar.csv"]
    out = subprocess.run(base, capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert out.returncode == 2
    assert "lidar.csv: 20001 points, the server takes at most 10000: --simplify TOL" in out.stderr
    out = subprocess.run(base + ["--simplify", "0.1", "--out", "case.json"], capture_output=True,
                         text=True, timeout=120, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert "of the 20001 points, each dropped within 0.1 m of the profile kept" in out.stdout
    ground = json.loads((tmp_path / "case.json").read_text())["site"]["ground"]
    assert 3 <= len(ground) <= 10000
    out = subprocess.run(base + ["--simplify", "-1"], capture_output=True, text=True, timeout=60,
                         cwd=tmp_path)
    assert out.returncode == 2 and "--simplify -1: must be a positive length" in out.stderr


def _profile(path: Path, points) -> str:
    path.write_text("x,z\n" + "".join(f"{x!r},{z!r}\n" for x, z in points))
    return str(path)


def _bank(x: float) -> float:  # the Pontesei slide bank
    return 900 - 170 * x / 300


def test_cut_slide_takes_the_slide_out_of_the_ground_along_its_failure_surface():
    from slidewave.scenario import cut_slide

    ground = [(0, 900), (300, 730), (340, 730), (560, 880)]
    # A triangle 30 m deep at x = 100 under 120 m of the bank: 1,800 m2; its
    # left end 0.3 m above the ground, moved onto it.
    surface = [(40, _bank(40) + 0.3), (100, _bank(100) - 30), (160, _bank(160))]
    new, polygon, cut = cut_slide(ground, surface)
    assert new == [(0, 900), (40, _bank(40)), (100, _bank(100) - 30), (160, _bank(160)),
                   (300, 730), (340, 730), (560, 880)]
    assert sorted(polygon) == sorted([(40, _bank(40)), (160, _bank(160)), (100, _bank(100) - 30)])
    assert cut["area"] == pytest.approx(1800.0, rel=1e-12)
    assert cut["moved"][0] == pytest.approx(-0.3) and cut["moved"][1] == 0.0
    # A ground point over the slide stays its top; the surface's bottom is its own.
    new, polygon, cut = cut_slide([(0, 900), (100, _bank(100) + 2), (300, 730), (340, 730),
                                   (560, 880)], surface)
    assert (100, _bank(100) + 2) in polygon and (100, _bank(100) + 2) not in new
    assert cut["area"] == pytest.approx(1800.0 + 0.5 * 120 * 2, rel=1e-12)


@pytest.mark.parametrize("surface, message", [
    ([(40, 877.3), (100, 844.0), (160, 809.3)], "point 1 of the failure surface (x = 100 m, "
                                                "z = 844 m) is not below the ground there"),
    ([(40, 877.3), (30, 800), (160, 809.3)], "must run left to right: point 1 (x = 30 m)"),
    ([(-10, 905), (100, 800), (160, 809.3)], "the failure surface (x = -10 to 160 m) leaves the "
                                             "ground (x = 0 to 560 m)"),
])
def test_cut_slide_refuses_a_surface_that_is_not_below_the_ground(surface, message):
    from slidewave.scenario import cut_slide

    with pytest.raises(ValueError) as e:
        cut_slide([(0, 900), (300, 730), (340, 730), (560, 880)], surface)
    assert message in str(e.value)


def test_ground_cuts_the_slide_out_along_a_failure_surface(tmp_path, run_binary):
    # A rotational slide under the Pontesei bank: a half sine 35 m deep from
    # x = 20 to 180 m (41 points), 3,565 m2; the case's layer becomes this
    # polygon with the layer's material, the ground follows the surface, and
    # the case validates with the slide's particles on the polygon's area.
    import math

    surface = [(20 + 4.0 * k, _bank(20 + 4.0 * k) - 35 * math.sin(math.pi * k / 40))
               for k in range(41)]
    f = _profile(tmp_path / "surface.csv", surface)
    out = subprocess.run([sys.executable, "-m", "slidewave", "ground", CASE, "--failure-surface", f,
                          "--out", str(tmp_path / "case.json")],
                         capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert "slide 0: cut out along" in out.stdout and "from x = 20 to 180 m" in out.stdout
    case = json.loads((tmp_path / "case.json").read_text())
    slide = case["landslides"][0]
    assert slide["material"] == "slide" and "layer" not in slide
    polygon = [(p["x"], p["z"]) for p in slide["polygon"]["vertices"]]
    area = 0.5 * abs(sum(x0 * z1 - x1 * z0 for (x0, z0), (x1, z1)
                         in zip(polygon, polygon[1:] + polygon[:1])))
    expected = sum(0.5 * 4.0 * 35 * (math.sin(math.pi * k / 40) + math.sin(math.pi * (k + 1) / 40))
                   for k in range(40))  # the trapezoids under the chord
    assert area == pytest.approx(expected, rel=1e-9)
    ground = [(p["x"], p["z"]) for p in case["site"]["ground"]]
    assert ground[1:42] == [(x, z) for x, z in surface]  # the ends on the bank already
    assert case["site"]["banks"][0] == {"name": "slide_bank", "first_point": 0, "last_point": 42}
    check = subprocess.run([str(run_binary), str(tmp_path / "case.json"), "--validate"],
                           capture_output=True, text=True, timeout=120)
    assert check.returncode == 0, check.stdout + check.stderr


def test_ground_refuses_a_failure_surface_without_a_slide_to_cut(tmp_path):
    case = json.loads(Path(CASE).read_text())
    del case["landslides"]
    (tmp_path / "case.json").write_text(json.dumps(case))
    f = _profile(tmp_path / "surface.csv", [(40, 877.3), (100, 800), (160, 809.3)])
    out = subprocess.run([sys.executable, "-m", "slidewave", "ground", "case.json",
                          "--failure-surface", f], capture_output=True, text=True, timeout=60,
                         cwd=tmp_path)
    assert out.returncode == 2
    assert "--slide 0: the case has 0 landslides" in out.stderr
    out = subprocess.run([sys.executable, "-m", "slidewave", "ground", "case.json"],
                         capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert out.returncode == 2 and "give a survey, a --failure-surface, or both" in out.stderr


def test_the_surveyed_pontesei_case_is_what_ground_makes_of_its_section():
    # cases/pontesei-surveyed.json is cases/pontesei.json put on
    # cases/pontesei-section.csv: the two stay in step.
    out = subprocess.run([sys.executable, "-m", "slidewave", "ground", CASE,
                          str(ROOT / "cases" / "pontesei-section.csv")],
                         capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    made = json.loads(out.stdout)
    kept = json.loads((ROOT / "cases" / "pontesei-surveyed.json").read_text())
    for key in ("name", "description"):
        made.pop(key), kept.pop(key)
    assert made == kept


@pytest.mark.parametrize("content, encoding", [
    ("\ufeffx;z\n0;900\n12,5;892,75\n25;885\n", "utf-8"),  # Excel, Italian locale, with a BOM
    ('"Progressiva (m)";"Quota (m s.l.m.)"\n"0";"900"\n"12,5";"892,75"\n"25";"885"\n', "utf-8"),
    ("Progressiva\tQuota °\n0\t900\n12,5\t892,75\n25\t885\n", "latin-1"),  # tabs, Latin-1
    ("x, z\n0, 900\n12.5, 892.75\n25, 885\n", "utf-8"),
    ("0 900\n12.5 892.75\n25 885\n", "utf-8"),
])
def test_read_profile_takes_a_spreadsheets_export(content, encoding, tmp_path):
    # A profile saved by a spreadsheet in an Italian locale separates its
    # columns by semicolons and its decimals by commas: "12,5;892,75" split
    # at every comma and semicolon (the first version of read_profile, the
    # same session) read as the point (12, 5), a wrong profile and no error.
    from slidewave.scenario import read_profile

    (tmp_path / "s.csv").write_bytes(content.encode(encoding))
    assert read_profile(tmp_path / "s.csv") == [(0.0, 900.0), (12.5, 892.75), (25.0, 885.0)]


def test_ground_takes_a_survey_from_the_right_bank_in_reverse(tmp_path):
    pts = _survey(tmp_path / "survey.csv")
    (tmp_path / "survey.csv").write_text("".join(f"{x},{z}\n" for x, z in reversed(pts)))
    out = subprocess.run([sys.executable, "-m", "slidewave", "ground", CASE, "survey.csv"],
                         capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert "the survey runs right to left (x from 560 to 0 m): its points taken in reverse" \
        in out.stderr
    assert [(p["x"], p["z"]) for p in json.loads(out.stdout)["site"]["ground"]] == pts


def test_preview_draws_a_site_case_as_given(tmp_path):
    # No server: the ground, the level, the slides (a layer's bank stretch, a
    # polygon filled), the probes; --set and --section apply first.
    out = subprocess.run([sys.executable, "-m", "slidewave", "preview", CASE, "--set",
                          "water_level=800", "--out", str(tmp_path / "p.png")],
                         capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "p.png").stat().st_size > 10000
    import matplotlib.image as mpimg

    assert mpimg.imread(tmp_path / "p.png").shape[:2] == (450, 990)  # 11 x 5 in at 90 dpi
    for args, message in [(["--out", str(tmp_path / "p.json")], "must end in .png"),
                          ([], None)]:
        out = subprocess.run([sys.executable, "-m", "slidewave", "preview",
                              str(ROOT / "cases" / "dambreak.json"), *args],
                             capture_output=True, text=True, timeout=60, cwd=tmp_path)
        assert out.returncode == 2
        assert (message or "the case has no site ground to draw") in out.stderr
    assert list(tmp_path.iterdir()) == [tmp_path / "p.png"]


def test_preview_draws_the_rigid_bodies_where_they_start(tmp_path):
    # The rock slab of cases/pontesei-rockslab.json set down on its bank: the
    # outline the preview fills has its two lower corners on the bank.
    import numpy as np

    from slidewave.plots import body_outlines

    case_file = ROOT / "cases" / "pontesei-rockslab.json"
    out = subprocess.run([sys.executable, "-m", "slidewave", "preview", str(case_file), "--out",
                          str(tmp_path / "slab.png")],
                         capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert "the slides, the bodies, the probes" in out.stdout
    assert (tmp_path / "slab.png").stat().st_size > 10000
    (corners,) = body_outlines(json.loads(case_file.read_text())["bodies"][0])
    n = np.array([170.0, 300.0]) / np.hypot(170.0, 300.0)  # the slide bank's normal, out of it
    above = (corners - [0.0, 900.0]) @ n
    np.testing.assert_allclose(sorted(above), [0, 0, 20, 20], atol=1e-7)
    assert np.hypot(*(corners[1] - corners[0])) == pytest.approx(40.0)
    # A circle and a polygon, as the scenario gives them.
    (circle, polygon) = body_outlines({"shapes": [
        {"circle": {"center": {"x": 1, "z": 2}, "radius": 0.5}},
        {"polygon": {"vertices": [{"x": 0, "z": 0}, {"x": 1, "z": 0}, {"x": 0, "z": 1}]}}]})
    np.testing.assert_allclose(np.hypot(circle[:, 0] - 1, circle[:, 1] - 2), 0.5)
    assert polygon.tolist() == [[0, 0], [1, 0], [0, 1]]


def test_version_names_the_client():
    # No subcommand needed (argparse required one until 2026-12-25).
    from slidewave import __version__
    out = subprocess.run([sys.executable, "-m", "slidewave", "--version"], capture_output=True,
                         text=True, timeout=60, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith(f"slidewave {__version__} (the client")
